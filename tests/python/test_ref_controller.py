"""The discrete-time realisation (controller.py) against the paper's literal laws (laws.py).

With dt = 0 the realisation must be a fixed point of the literal formulas: feeding the literal
law the acceleration that the realised torque produces on the plant gives back the same torque.
With dt > 0 the closed loop over one control period must satisfy the period-average target.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mpic_ref import laws, scenarios, sim
from mpic_ref.controller import Controller, ControllerConfig, PointTarget
from mpic_ref.tasks import Impedance, TaskPoint

# Torques here are O(1..100) Nm and every step is a few dense solves in float64: agreement to
# 1e-9 relative leaves six orders of magnitude of margin over round-off and still catches any
# missing term (the smallest physical term, Jdot qd at 0.5 rad/s, is ~1e-2 relative).
REL_TOL = 1e-9


def _rand_state(sc, rng, spread_rad=0.3, speed_radps=0.5):
    q = np.asarray(sc.q0) + rng.uniform(-spread_rad, spread_rad, sc.arm.n)
    qd = rng.uniform(-speed_radps, speed_radps, sc.arm.n)
    F_e = rng.uniform(-3, 3, len(sc.F_e))
    F_v = rng.uniform(-3, 3, len(sc.F_v))
    return q, qd, F_e, F_v


def _setup(sc, d_Nms=None, discrete=False):
    if d_Nms is not None:
        sc = dataclasses.replace(sc, d_Nms=d_Nms)
    c = Controller(sc.arm, sc.controller_config(1000.0, discrete=discrete), np.asarray(sc.q0))
    return sc, c


def _terms(sc, c, t, q, qd, F_e, F_v):
    """Everything the literal laws need at one state."""
    arm = sc.arm
    M, h = arm.dynamics(q, qd)
    J_c, Jdq_c, _, dX, dXd, Add = c.task_state(t, q, qd)
    nv = c._slices[-2]
    return dict(M=M, h=h, J_c=J_c, Jdq_c=Jdq_c, dX=dX, dXd=dXd, Add=Add,
                J_e=J_c[nv:], J_v=J_c[:nv], Jdq_e=Jdq_c[nv:], Jdq_v=Jdq_c[:nv], nv=nv)


def _plant_qdd(sc, q, qd, tau, F_e, F_v):
    return sc.arm.forward_dynamics(q, qd, tau + sim.external_joint_torque(sc, q, F_e, F_v))


def _close(a, b, scale):
    assert np.max(np.abs(a - b)) <= REL_TOL * scale, (a, b)


def test_conventional_equals_41_51_and_cancellation():
    sc, c = _setup(scenarios.get("fig5"))
    rng = np.random.default_rng(5)
    for _ in range(10):
        q, qd, F_e, F_v = _rand_state(sc, rng)
        tau = c.evaluate(0.0, q, qd, F_e, F_v)
        T = _terms(sc, c, 0.0, q, qd, F_e, F_v)
        e = slice(T["nv"], None)
        lit = (laws.tau_effector(T["M"], T["J_e"], T["Jdq_e"], sc.end_effector.impedance, T["dX"][e],
                                 T["dXd"][e], T["Add"][e], F_e)
               + T["h"] + laws.tau_dissip_51(T["M"], T["J_e"], qd, sc.d_Nms)
               + laws.tau_cancel(T["M"], T["J_e"], T["J_v"], F_v))
        _close(tau, lit, np.abs(lit).max())


@pytest.mark.parametrize("name,d_Nms", [("fig7", 10.0), ("fig9", 0.0)])
def test_second_approach_is_fixed_point_of_41_46_48(name, d_Nms):
    """Redundant case with (52), singular case without it (there the literal law is ill-posed)."""
    sc, c = _setup(scenarios.get(name), d_Nms=d_Nms)
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, qd, F_e, F_v = _rand_state(sc, rng)
        tau = c.evaluate(0.0, q, qd, F_e, F_v)
        qdd = _plant_qdd(sc, q, qd, tau, F_e, F_v)
        T = _terms(sc, c, 0.0, q, qd, F_e, F_v)
        nv = T["nv"]
        imp_v = sc.virtual_points[0].impedance
        t_eff = laws.tau_effector(T["M"], T["J_e"], T["Jdq_e"], sc.end_effector.impedance, T["dX"][nv:],
                                  T["dXd"][nv:], T["Add"][nv:], F_e)
        t_add = laws.tau_add(T["M"], T["J_e"], T["J_v"], T["Jdq_v"], imp_v, T["dX"][:nv], T["dXd"][:nv],
                             T["Add"][:nv], qdd)
        lit = (t_eff + T["h"] + t_add + laws.tau_cancel(T["M"], T["J_e"], T["J_v"], F_v)
               + laws.tau_dissp_52(T["M"], T["J_e"], T["J_v"], qd, sc.d_Nms))
        _close(tau, lit, np.abs(lit).max())


def test_singular_second_approach_internal_motion_is_natural_with_52():
    """fig9: in null(J_e) and null(J_v) the arm keeps its natural inertia, driven only by (52)."""
    sc, c = _setup(scenarios.get("fig9"))
    rng = np.random.default_rng(9)
    for _ in range(10):
        q, qd, F_e, F_v = _rand_state(sc, rng)
        tau, info = c.evaluate(0.0, q, qd, F_e, F_v, return_info=True)
        T = _terms(sc, c, 0.0, q, qd, F_e, F_v)
        _, s, Vt = np.linalg.svd(T["J_c"])
        assert s[-1] < 1e-12 * s[0]  # structurally singular: one internal direction n
        n = Vt[-1]
        lhs = n @ (T["M"] @ info.qdd)
        rhs = n @ info.tau_dissip
        assert abs(rhs) > 1e-6  # (52) does act there
        assert abs(lhs - rhs) <= REL_TOL * np.abs(T["M"] @ info.qdd).max()
        # and the end-effector still obeys (6) exactly (the second approach's promise)
        e = slice(T["nv"], None)
        imp = sc.end_effector.impedance
        Xdd = T["J_e"] @ info.qdd + T["Jdq_e"]
        want = T["Add"][e] + np.linalg.solve(imp.M, F_e - imp.B @ T["dXd"][e] - imp.K @ T["dX"][e])
        _close(Xdd, want, np.abs(want).max())


@pytest.mark.parametrize("name,d_Nms", [("fig6", 10.0), ("fig8", 0.0)])
def test_first_approach_is_fixed_point_of_34(name, d_Nms):
    sc, c = _setup(scenarios.get(name), d_Nms=d_Nms)
    rng = np.random.default_rng(11)
    imp_c = c.imp_c
    for _ in range(10):
        q, qd, F_e, F_v = _rand_state(sc, rng)
        tau = c.evaluate(0.0, q, qd, F_e, F_v)
        qdd = _plant_qdd(sc, q, qd, tau, F_e, F_v)
        T = _terms(sc, c, 0.0, q, qd, F_e, F_v)
        Mj, Bj, Kj = laws.optimal_joint_impedance(T["J_c"], imp_c, np.eye(T["J_c"].shape[0]))
        real = Impedance(*(laws.realised_task_matrix(T["J_c"], A) for A in (Mj, Bj, Kj)))
        lit = (laws.tau_imp_34(T["M"], T["J_c"], T["Jdq_c"], imp_c, real, T["dX"], T["dXd"], T["Add"], qdd)
               + T["h"] + laws.tau_dissp_52(T["M"], T["J_e"], T["J_v"], qd, sc.d_Nms))
        _close(tau, lit, np.abs(lit).max())
        if name == "fig6":  # redundant: (38) with the desired impedance itself
            lit38 = laws.tau_imp_38(T["M"], T["J_c"], T["Jdq_c"], imp_c, T["dX"], T["dXd"], T["Add"], qdd) + T["h"]
            _close(tau, lit38, np.abs(lit38).max())


def test_discrete_converges_to_continuous_at_first_order_in_dt():
    sc = scenarios.get("fig7")
    rng = np.random.default_rng(13)
    q, qd, F_e, F_v = _rand_state(sc, rng)
    tau0 = Controller(sc.arm, sc.controller_config(1.0, discrete=False), np.asarray(sc.q0)).evaluate(0, q, qd, F_e, F_v)
    diffs = []
    for rate in (1e3, 1e4, 1e5):
        c = Controller(sc.arm, sc.controller_config(rate, discrete=True), np.asarray(sc.q0))
        diffs.append(np.abs(c.evaluate(0, q, qd, F_e, F_v) - tau0).max())
    # The period-average terms are dt/2 B and dt^2/4 K: the difference scales as dt.
    assert 8 < diffs[0] / diffs[1] < 12 and 8 < diffs[1] / diffs[2] < 12, diffs


def _one_period(sc, q, qd, tau, F_e, F_v, dt, substeps=50):
    """Plant state after one control period with tau held (fine RK4)."""
    h = dt / substeps

    def f(x, v):
        return v, _plant_qdd(sc, x, v, tau, F_e, F_v)

    for _ in range(substeps):
        k1 = f(q, qd)
        k2 = f(q + h / 2 * k1[0], qd + h / 2 * k1[1])
        k3 = f(q + h / 2 * k2[0], qd + h / 2 * k2[1])
        k4 = f(q + h * k3[0], qd + h * k3[1])
        q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return q, qd


def test_one_period_meets_the_period_average_target():
    """Closed loop over one control period on the real plant: the trapezoid form of (6), (7) holds.

    From rest at displaced postures (so that only the target, not the arm's own velocity-dependent
    change of acceleration within the period, matters), the residual
        M (V1 - V0)/dt + B (V0 + V1)/2 + K ((X0 + X1)/2 - X^d) - F
    of the realisation must be far below that of the continuous law (dt = 0) held over the period,
    whose residual is the dt/2 B Xdd + dt/2 K Xd + dt^2/4 K Xdd the realisation accounts for.
    What remains is the change of the arm's own acceleration within the period under the held
    torque (M(q) and Jdot qd move with the state), which no held torque can cancel.
    """
    sc = scenarios.get("fig7")
    rng = np.random.default_rng(17)

    def residual(q, F_e, F_v, rate, discrete):
        dt = 1.0 / rate
        qd = np.zeros(sc.arm.n)
        c = Controller(sc.arm, sc.controller_config(rate, discrete=discrete), np.asarray(sc.q0))
        tau = c.evaluate(0.0, q, qd, F_e, F_v)
        q1, qd1 = _one_period(sc, q, qd, tau, F_e, F_v, dt)
        r = []
        for pt, Fp in ((sc.end_effector, F_e), (sc.virtual_points[0], F_v)):
            P, imp = pt.point, pt.impedance
            Xd = P.evaluate(sc.arm, np.asarray(sc.q0), qd)[0]
            X0, J0, _ = P.evaluate(sc.arm, q, qd)
            X1, J1, _ = P.evaluate(sc.arm, q1, qd1)
            V0, V1 = J0 @ qd, J1 @ qd1
            r.append(imp.M @ (V1 - V0) / dt + imp.B @ (V0 + V1) / 2 + imp.K @ ((X0 + X1) / 2 - Xd) - Fp)
        return np.abs(np.concatenate(r)).max()

    for _ in range(5):
        q, _, F_e, F_v = _rand_state(sc, rng, spread_rad=0.05)
        r1k, r2k = residual(q, F_e, F_v, 1000.0, True), residual(q, F_e, F_v, 2000.0, True)
        c1k = residual(q, F_e, F_v, 1000.0, False)
        assert r1k < 0.05 * c1k, (r1k, c1k)
        # second order: halving dt quarters what is left (the continuous law's residual only halves)
        assert 3.5 < r1k / r2k < 4.5, (r1k, r2k)


def test_free_axes_give_no_target_row():
    M_eff = np.diag([0.0, 0.2])
    J = np.arange(6.0).reshape(2, 3)
    A, b = Controller.weighted_rows(M_eff, J, np.zeros(2), np.array([5.0, 1.0]))
    assert A.shape == (1, 3)
    assert np.allclose(A, np.sqrt(0.2) * J[1:]) and np.allclose(b, [1.0 / np.sqrt(0.2)])


def test_circle_free_x_axis_force_does_not_break_the_law():
    """fig12: a force on the free x axis of joint 3 moves joint 3 freely; the tip still obeys (6)."""
    sc, c = _setup(scenarios.get("fig12"), discrete=False)  # continuous: Xdd^d(0) = 0 exactly
    q, qd = np.asarray(sc.q0), np.zeros(3)
    tau, info = c.evaluate(0.0, q, qd, np.zeros(2), np.array([3.0, 0.0]), return_info=True)
    assert np.all(np.isfinite(tau))
    J_e = sc.end_effector.point.evaluate(sc.arm, q, qd)[1]
    assert np.allclose(J_e @ info.qdd, 0.0, atol=1e-9)


def test_bad_configuration_and_input_are_rejected():
    sc = scenarios.get("fig7")
    bad = Impedance(np.array([[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]]), np.eye(3), np.eye(3))
    with pytest.raises(ValueError, match="symmetric"):
        Controller(sc.arm, dataclasses.replace(sc.controller_config(1000.0),
                   end_effector=PointTarget(sc.end_effector.point, bad)), np.asarray(sc.q0))
    neg = Impedance.diag((1.0, -1.0, 1.0), (1, 1, 1), (1, 1, 1))
    with pytest.raises(ValueError, match="positive"):
        Controller(sc.arm, dataclasses.replace(sc.controller_config(1000.0),
                   end_effector=PointTarget(sc.end_effector.point, neg)), np.asarray(sc.q0))
    with pytest.raises(ValueError, match="link"):
        Controller(sc.arm, dataclasses.replace(sc.controller_config(1000.0),
                   virtual_points=(PointTarget(TaskPoint(3, 0.5), sc.end_effector.impedance),)),
                   np.asarray(sc.q0))
    with pytest.raises(ValueError, match="law"):
        Controller(sc.arm, dataclasses.replace(sc.controller_config(1000.0), law="fourth"), np.asarray(sc.q0))
    c = Controller(sc.arm, sc.controller_config(1000.0), np.asarray(sc.q0))
    q = np.asarray(sc.q0).copy()
    q[2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        c.evaluate(0.0, q, np.zeros(6), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="positive definite"):
        ControllerConfig(law="first", end_effector=PointTarget(TaskPoint(6, 0.4), Impedance.diag((0, 1, 1), (1, 1, 1), (1, 1, 1)))).validate(sc.arm)


def _one_step_map(m, b, k, dt, k_factor=0.25):
    """[x; v] -> [x'; v'] of a scalar target realised with the acceleration held over dt."""
    D = m + 0.5 * dt * b + k_factor * dt**2 * k
    # a = -(b v + k (x + dt/2 v)) / D ; x' = x + dt v + dt^2/2 a ; v' = v + dt a
    a_x, a_v = -k / D, -(b + 0.5 * dt * k) / D
    return np.array([[1 + 0.5 * dt**2 * a_x, dt + 0.5 * dt**2 * a_v], [dt * a_x, 1 + dt * a_v]])


def test_period_average_target_is_stable_for_any_target_and_period():
    """docs/discrete_time.md, Sec. 3: spectral radius <= 1 for every m, b, k >= 0 and dt."""
    from mpic_ref.tasks import Impedance as Imp

    rng = np.random.default_rng(19)
    for _ in range(2000):
        m, b, k = rng.choice([0.0, 1.0], 3) * 10.0 ** rng.uniform(-3, 3, 3)
        dt = 10.0 ** rng.uniform(-5, 0)
        if m == 0 and b == 0:
            continue  # no inertia, no damping: the degenerate pure spring is marginal (Jordan -1)
        # the map uses the same effective inertia as the controller
        assert Imp.diag([m], [b], [k]).discrete(dt)[0, 0] == pytest.approx(m + dt / 2 * b + dt**2 / 4 * k)
        rho = np.max(np.abs(np.linalg.eigvals(_one_step_map(m, b, k, dt))))
        assert rho <= 1 + 1e-9, (m, b, k, dt, rho)
    # whereas the midpoint variant (dt^2/8 K) is unstable for a stiff undamped target
    rho_mid = np.max(np.abs(np.linalg.eigvals(_one_step_map(1.0, 0.0, 9.0 / 1e-6, 1e-3, k_factor=0.125))))
    assert rho_mid > 1.5


@pytest.mark.parametrize("link,s_m,dim", [(6, 0.2, 3), (6, 0.4, 2)])
def test_virtual_point_that_adds_nothing_to_the_end_effector(link, s_m, dim):
    """A virtual end-point whose Jacobian lies in the row space of J_e gets no rank.

    With l = 3 on the last link, or at the tip itself, (I - J_e^T J_e-bar^T) J_v^T is zero up to
    round-off; the level must have rank 0, not divide by round-off (once gave ~1e19 Nm).  The
    law then is the conventional one: (52) reduces to (51) and nothing else acts.
    """
    base = scenarios.get("fig7")
    imp = Impedance.diag(np.full(dim, 0.3), np.full(dim, 3.0), np.full(dim, 30.0))
    vp = PointTarget(TaskPoint(link, s_m, dim=dim), imp)
    sc = dataclasses.replace(base, virtual_points=(vp,), F_v=tuple(np.full(dim, 1.0)))
    c = Controller(sc.arm, sc.controller_config(1000.0), np.asarray(sc.q0))
    q = np.asarray(sc.q0) + 0.05
    tau, info = c.evaluate(0.0, q, np.full(6, 0.1), np.array(sc.F_e), np.array(sc.F_v), return_info=True)
    assert info.level_ranks == [3, 0]
    conv = Controller(sc.arm, dataclasses.replace(sc.controller_config(1000.0), law="conventional"),
                      np.asarray(sc.q0))
    tau_conv = conv.evaluate(0.0, q, np.full(6, 0.1), np.array(sc.F_e), np.array(sc.F_v))
    assert np.max(np.abs(tau - tau_conv)) < 1e-9 * np.abs(tau_conv).max()
