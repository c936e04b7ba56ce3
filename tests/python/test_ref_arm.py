"""Tests of the planar arm model mpic_ref.arm (and mpic_ref.tasks polar coordinates).

Every quantity of arm.py is compared with something computed independently of it:
  * M and h against the recursive Newton-Euler derivation mpic_ref.rnea and, for two links,
    against the textbook closed form;
  * Jacobians and Jdot qd against central finite differences of the poses;
  * the dynamics against energy conservation, with the energy computed here from the link
    velocities (not from arm.mass_matrix).
"""
from __future__ import annotations

import numpy as np
import pytest

from mpic_ref.arm import Arm, Link, TABLE_I_LINK
from mpic_ref.rnea import mass_matrix_from_rnea, rnea
from mpic_ref.tasks import POLAR, TaskPoint, polar_map, wrap_angle

NS = range(2, 7)
G = 9.81  # [m/s^2]
# Two float64 evaluations of the same sums (different order of operations) agree to a few
# hundred ulps for N <= 6; 1e-10 relative leaves ample margin but catches any wrong term.
REL_TOL_DYN = 1e-10
# Central differences with step EPS have truncation error ~EPS^2 * |third derivative| ~1e-12
# and round-off ~1e-16/EPS ~1e-10 for these O(1) quantities.
EPS = 1e-6
FD_TOL = 1e-8


def random_arm(rng, n: int, gravity: bool, friction: bool) -> Arm:
    links = []
    for _ in range(n):
        L = rng.uniform(0.2, 0.8)
        links.append(Link(length_m=L, mass_kg=rng.uniform(0.5, 4.0), com_m=rng.uniform(0.0, 1.0) * L,
                          inertia_kgm2=rng.uniform(0.0, 0.3)))
    return Arm(links=tuple(links), gravity_mps2=G if gravity else 0.0,
               friction_Nms=tuple(rng.uniform(0.1, 2.0, n)) if friction else ())


def cases():
    """(seed, n, gravity, friction) for every N and gravity/friction on and off."""
    out = []
    for n in NS:
        for gravity in (False, True):
            for friction in (False, True):
                out.append(pytest.param(1000 * n + 10 * gravity + friction, n, gravity, friction,
                                        id=f"N{n}-g{int(gravity)}-f{int(friction)}"))
    return out


def rel_err(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# ---------------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("seed,n,gravity,friction", cases())
def test_mass_matrix_matches_rnea(seed, n, gravity, friction):
    rng = np.random.default_rng(seed)
    arm = random_arm(rng, n, gravity, friction)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, n)
        M = arm.mass_matrix(q)
        M_rnea = mass_matrix_from_rnea(arm, q)
        assert rel_err(M, M_rnea) < REL_TOL_DYN
        # Symmetric to round-off (exactly symmetric in theory).
        assert np.abs(M - M.T).max() <= 1e-14 * np.abs(M).max()
        assert np.abs(M_rnea - M_rnea.T).max() <= 1e-13 * np.abs(M_rnea).max()
        # Positive definite: Cholesky succeeds and the smallest eigenvalue is clearly > 0.
        np.linalg.cholesky(M)
        assert np.linalg.eigvalsh(M).min() > 1e-8 * np.linalg.eigvalsh(M).max()


@pytest.mark.parametrize("seed,n,gravity,friction", cases())
def test_bias_and_dynamics_match_rnea(seed, n, gravity, friction):
    rng = np.random.default_rng(seed + 1)
    arm = random_arm(rng, n, gravity, friction)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.normal(0.0, 2.0, n)
        qdd = rng.normal(0.0, 5.0, n)
        h = arm.bias(q, qd)
        assert rel_err(h, rnea(arm, q, qd, np.zeros(n))) < REL_TOL_DYN
        M2, h2 = arm.dynamics(q, qd)
        assert rel_err(M2, arm.mass_matrix(q)) < 1e-14  # same arithmetic, documented as equal
        assert rel_err(h2, h) < 1e-14
        tau = rnea(arm, q, qd, qdd)
        assert rel_err(M2 @ qdd + h2, tau) < REL_TOL_DYN
        # forward_dynamics inverts the RNEA torque.
        assert rel_err(arm.forward_dynamics(q, qd, tau), qdd) < 1e-9


def test_rnea_gravity_and_friction_parts():
    """The RNEA gravity and friction parts are the ones asked for (checked on a static arm)."""
    rng = np.random.default_rng(7)
    base = random_arm(rng, 4, gravity=False, friction=False)
    arm = Arm(base.links, gravity_mps2=G, friction_Nms=(0.5, 1.0, 1.5, 2.0))
    q = rng.uniform(-np.pi, np.pi, 4)
    z = np.zeros(4)
    # Static gravity torque: tau_j = sum_k m_k g (x_ck - x_joint_j) for k >= j (moment arm).
    phi = np.cumsum(q)
    P = np.vstack([np.zeros(2), np.cumsum([[l.length_m * np.cos(p), l.length_m * np.sin(p)]
                                           for l, p in zip(arm.links, phi)], axis=0)])
    pc = np.array([P[k] + arm.links[k].com_m * np.array([np.cos(phi[k]), np.sin(phi[k])])
                   for k in range(4)])
    tau_g = np.array([sum(arm.links[k].mass_kg * G * (pc[k, 0] - P[j, 0]) for k in range(j, 4))
                      for j in range(4)])
    assert rel_err(rnea(arm, q, z, z), tau_g) < 1e-12
    qd = rng.normal(size=4)
    arm_nofric = Arm(base.links, gravity_mps2=G)
    assert rel_err(rnea(arm, q, qd, z) - rnea(arm_nofric, q, qd, z),
                   np.array(arm.friction_Nms) * qd) < 1e-12


def test_two_link_closed_form():
    """Textbook two-link M and h (e.g. Spong, Robot Modeling and Control, Sec. 6.4)."""
    l1 = Link(length_m=0.7, mass_kg=2.0, com_m=0.3, inertia_kgm2=0.11)
    l2 = Link(length_m=0.5, mass_kg=1.3, com_m=0.35, inertia_kgm2=0.07)
    b = (0.4, 0.9)
    arm = Arm((l1, l2), gravity_mps2=G, friction_Nms=b)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q1, q2 = rng.uniform(-np.pi, np.pi, 2)
        qd1, qd2 = rng.normal(size=2)
        m1, m2, c1, c2, L1 = l1.mass_kg, l2.mass_kg, l1.com_m, l2.com_m, l1.length_m
        I1, I2 = l1.inertia_kgm2, l2.inertia_kgm2
        M = np.array([[m1 * c1**2 + I1 + m2 * (L1**2 + c2**2 + 2 * L1 * c2 * np.cos(q2)) + I2,
                       m2 * (c2**2 + L1 * c2 * np.cos(q2)) + I2],
                      [0.0, m2 * c2**2 + I2]])
        M[1, 0] = M[0, 1]
        hh = m2 * L1 * c2 * np.sin(q2)
        h = np.array([-hh * (2 * qd1 * qd2 + qd2**2)
                      + G * ((m1 * c1 + m2 * L1) * np.cos(q1) + m2 * c2 * np.cos(q1 + q2)) + b[0] * qd1,
                      hh * qd1**2 + G * m2 * c2 * np.cos(q1 + q2) + b[1] * qd2])
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        assert rel_err(arm.mass_matrix(q), M) < 1e-13
        assert rel_err(mass_matrix_from_rnea(arm, q), M) < 1e-13
        assert rel_err(arm.bias(q, qd), h) < 1e-12
        assert rel_err(rnea(arm, q, qd, np.zeros(2)), h) < 1e-12


def test_rnea_rejects_bad_shapes():
    arm = Arm.table1(3)
    with pytest.raises(ValueError):
        rnea(arm, np.zeros(2), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError):
        rnea(arm, np.zeros(3), np.zeros(3), np.full(3, np.nan))
    with pytest.raises(ValueError):
        mass_matrix_from_rnea(arm, np.zeros(4))


# ---------------------------------------------------------------------------------- kinematics
def fd_jacobian(f, q, eps=EPS):
    cols = []
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = eps
        cols.append((f(q + e) - f(q - e)) / (2 * eps))
    return np.column_stack(cols)


def sample_points(rng, arm):
    """(k, s) for every link: the joint (s = 0), a random interior point and the far end."""
    pts = []
    for k, link in enumerate(arm.links, start=1):
        pts += [(k, 0.0), (k, rng.uniform(0, link.length_m)), (k, link.length_m)]
    return pts


@pytest.mark.parametrize("n", NS)
def test_point_jacobian_and_jdot_vs_finite_differences(n):
    rng = np.random.default_rng(200 + n)
    arm = random_arm(rng, n, gravity=False, friction=False)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.normal(0.0, 1.5, n)
        for k, s in sample_points(rng, arm):
            J = arm.point_jacobian(q, k, s)
            J_fd = fd_jacobian(lambda x: arm.point_pose(x, k, s), q)
            assert np.abs(J - J_fd).max() < FD_TOL, (k, s)
            # Jdot qd = d/dt (J(q(t)) qd) at qdd = 0 = directional derivative of J along qd, times qd.
            a = arm.point_jdot_qdot(q, qd, k, s)
            a_fd = (arm.point_jacobian(q + EPS * qd, k, s) - arm.point_jacobian(q - EPS * qd, k, s)) \
                @ qd / (2 * EPS)
            assert np.abs(a - a_fd).max() < FD_TOL * max(1.0, np.abs(qd).max() ** 2), (k, s)
            # point_kinematics (one pass, used by TaskPoint.evaluate) gives the same three.
            X3, J3, a3 = arm.point_kinematics(q, qd, k, s)
            assert np.array_equal(X3, arm.point_pose(q, k, s))
            assert np.array_equal(J3, J) and np.array_equal(a3, a)
        # point_jacobians (shared kinematics) gives the same matrices.
        pts = sample_points(rng, arm)
        for (k, s), Jk in zip(pts, arm.point_jacobians(q, pts)):
            assert np.array_equal(Jk, arm.point_jacobian(q, k, s))


@pytest.mark.parametrize("n", NS)
def test_polar_task_point_vs_finite_differences(n):
    rng = np.random.default_rng(300 + n)
    arm = random_arm(rng, n, gravity=False, friction=False)
    checked = 0
    for _ in range(4):
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.normal(0.0, 1.5, n)
        for k, s in sample_points(rng, arm)[1::3]:  # interior points of every link
            c = rng.uniform(-0.5, 0.5, 2)
            p = arm.point_pose(q, k, s)[:2]
            if np.hypot(*(p - c)) < 0.05:  # keep away from the polar singularity at the centre
                continue
            tp = TaskPoint(link=k, s_m=s, dim=2, coords=POLAR, center_m=tuple(c))

            def X(x):
                return tp.evaluate(arm, x, np.zeros(n))[0]

            X0, J, a = tp.evaluate(arm, q, qd)
            d = p - c
            assert np.allclose(X0, [np.arctan2(d[1], d[0]), np.hypot(*d)], rtol=0, atol=1e-14)
            J_fd = []
            for i in range(n):
                e = np.zeros(n)
                e[i] = EPS
                dX = X(q + e) - X(q - e)
                dX[0] = wrap_angle(dX[0])  # phi is an angle: difference across the +-pi cut
                J_fd.append(dX / (2 * EPS))
            J_fd = np.column_stack(J_fd)
            r = np.hypot(*d)
            # phi-row entries scale like 1/r; round-off of the FD scales like 1/(r EPS).
            assert np.abs(J - J_fd).max() < FD_TOL / min(r, 1.0) ** 2
            Jq = lambda x: tp.evaluate(arm, x, np.zeros(n))[1]  # noqa: E731
            a_fd = (Jq(q + EPS * qd) - Jq(q - EPS * qd)) @ qd / (2 * EPS)
            assert np.abs(a - a_fd).max() < FD_TOL / min(r, 1.0) ** 3 * max(1.0, np.abs(qd).max() ** 2)
            checked += 1
    assert checked >= 5


def test_polar_map_direct():
    """polar_map on a synthetic point p(q) = A q + quadratic, independent of the arm."""
    rng = np.random.default_rng(11)
    m = 4
    A = rng.normal(size=(2, m))
    Q = rng.normal(size=(2, m, m))
    c = np.array([0.3, -0.2])
    p_of = lambda x: np.array([1.0, 0.5]) + A @ x + 0.5 * np.einsum("aij,i,j->a", Q, x, x)  # noqa: E731
    Jp_of = lambda x: A + 0.5 * (np.einsum("aij,j->ai", Q, x) + np.einsum("aji,j->ai", Q, x))  # noqa: E731
    q = rng.normal(0, 0.2, m)
    qd = rng.normal(size=m)
    ap = 0.5 * np.einsum("aij,i,j->a", Q + Q.transpose(0, 2, 1), qd, qd)  # Jdot_p qd
    X0, J, a = polar_map(p_of(q), Jp_of(q), ap, qd, c)
    f = lambda x: polar_map(p_of(x), Jp_of(x), np.zeros(2), np.zeros(m), c)[0]  # noqa: E731
    assert np.abs(J - fd_jacobian(f, q)).max() < FD_TOL
    Jf = lambda x: polar_map(p_of(x), Jp_of(x), np.zeros(2), np.zeros(m), c)[1]  # noqa: E731
    a_fd = (Jf(q + EPS * qd) - Jf(q - EPS * qd)) @ qd / (2 * EPS)
    assert np.abs(a - a_fd).max() < FD_TOL * 10
    with pytest.raises(ValueError):
        polar_map(c.copy(), A, ap, qd, c)


# ---------------------------------------------------------------------------------- energy
def energy_independent(arm: Arm, q, qd) -> tuple[float, float]:
    """(kinetic, potential) [J] from the link velocities, not from arm.mass_matrix."""
    phi = np.cumsum(q)
    w = np.cumsum(qd)
    p = np.zeros(2)
    v = np.zeros(2)
    T = V = 0.0
    for k, link in enumerate(arm.links):
        e = np.array([np.cos(phi[k]), np.sin(phi[k])])
        e_perp = np.array([-e[1], e[0]])
        pc = p + link.com_m * e
        vc = v + w[k] * link.com_m * e_perp
        T += 0.5 * link.mass_kg * vc @ vc + 0.5 * link.inertia_kgm2 * w[k] ** 2
        V += link.mass_kg * arm.gravity_mps2 * pc[1]
        p = p + link.length_m * e
        v = v + w[k] * link.length_m * e_perp
    return T, V


def rk4_free(arm: Arm, q, qd, dt: float, steps: int):
    """RK4 of M qdd + h = 0 (tau = 0); returns the (steps+1, 2, N) states."""
    def f(x):
        return np.array([x[1], arm.forward_dynamics(x[0], x[1], np.zeros(arm.n))])

    x = np.array([q, qd], dtype=float)
    out = [x]
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    return np.array(out)


def energy_arm(rng, n: int, gravity: bool, friction: bool) -> Arm:
    """Table-I-like random arm (centre of mass mid-link, inertia not tiny).

    random_arm's extreme links (centre of mass at the joint, ~zero inertia) whip to ~100 rad/s
    when they fall under gravity, and then no fixed-step integrator is "small-step"."""
    links = []
    for _ in range(n):
        L = rng.uniform(0.3, 0.6)
        links.append(Link(length_m=L, mass_kg=rng.uniform(1.0, 4.0), com_m=rng.uniform(0.3, 0.7) * L,
                          inertia_kgm2=rng.uniform(0.05, 0.3)))
    return Arm(links=tuple(links), gravity_mps2=G if gravity else 0.0,
               friction_Nms=tuple(rng.uniform(0.5, 2.0, n)) if friction else ())


def initial_state(rng, n: int, gravity: bool):
    """Without gravity any posture; with gravity a swing about the hanging posture (the arm
    exchanges nearly all its kinetic energy with potential energy, at a few rad/s)."""
    if gravity:
        q0 = np.r_[-np.pi / 2, np.zeros(n - 1)] + rng.normal(0.0, 0.6, n)
    else:
        q0 = rng.uniform(-np.pi, np.pi, n)
    return q0, rng.normal(0.0, 1.0, n)


# RK4 step: 2 ms without gravity (measured drift <= 3e-11 for N = 2..6), 1 ms with gravity
# (measured drift <= 1.3e-9; at 2 ms N = 5 reaches 2e-8).  The error scales as dt^4, so the
# bound 1e-8 has a margin of ~8x in the worst case.
DT_FREE_S = 2e-3
DT_GRAVITY_S = 1e-3
T_ENERGY_S = 1.0
ENERGY_TOL = 1e-8


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("gravity", [False, True], ids=["nograv", "grav"])
def test_energy_conserved_in_free_motion(n, gravity):
    rng = np.random.default_rng(400 + n + 10 * gravity)
    arm = energy_arm(rng, n, gravity=gravity, friction=False)
    q0, qd0 = initial_state(rng, n, gravity)
    dt = DT_GRAVITY_S if gravity else DT_FREE_S
    X = rk4_free(arm, q0, qd0, dt, int(round(T_ENERGY_S / dt)))
    TV = np.array([energy_independent(arm, x[0], x[1]) for x in X])
    E = TV.sum(axis=1)
    # Relative to the largest kinetic energy on the run: the energy actually in motion (the
    # potential energy has an arbitrary reference).
    drift = np.abs(E - E[0]).max() / TV[:, 0].max()
    assert drift < ENERGY_TOL, drift
    # Non-trivial motion: with gravity the kinetic energy changes by a large fraction.
    if gravity:
        assert np.ptp(TV[:, 0]) > 0.5 * TV[:, 0].max()
    # The independent energies equal arm.py's 1/2 qd^T M qd and potential_energy.
    for x, (T, V) in zip(X[::100], TV[::100]):
        assert abs(arm.kinetic_energy(x[0], x[1]) - T) <= 1e-12 * T
        assert abs(arm.potential_energy(x[0]) - V) <= 1e-12 * (T + abs(V))


DT_FRICTION_S = 2e-3
T_FRICTION_S = 0.5


@pytest.mark.parametrize("n", [2, 4, 6])
@pytest.mark.parametrize("gravity", [False, True], ids=["nograv", "grav"])
def test_friction_dissipates(n, gravity):
    rng = np.random.default_rng(500 + n + 10 * gravity)
    arm = energy_arm(rng, n, gravity=gravity, friction=True)
    b = np.array(arm.friction_Nms)
    q0, qd0 = initial_state(rng, n, gravity)
    X = rk4_free(arm, q0, qd0, DT_FRICTION_S, int(round(T_FRICTION_S / DT_FRICTION_S)))
    TV = np.array([energy_independent(arm, x[0], x[1]) for x in X])
    E = TV.sum(axis=1)
    dE = np.diff(E)
    # Monotone: every step loses energy, up to the RK4 error of one step (<~1e-12 J here;
    # the energy scale is ~1 J).
    assert np.all(dE <= 1e-11), dE.max()
    assert E[-1] < E[0] - 1e-2 * TV[:, 0].max()
    # The loss equals the friction work int qd^T B qd dt (Simpson's rule on the RK4 samples,
    # O(dt^4): measured <~1e-8 relative; the trapezoid rule would be off by ~1e-4).
    P = np.einsum("ti,i,ti->t", X[:, 1], b, X[:, 1])
    assert P.size % 2 == 1
    work = DT_FRICTION_S / 3 * (P[0] + P[-1] + 4 * P[1:-1:2].sum() + 2 * P[2:-1:2].sum())
    assert abs((E[0] - E[-1]) - work) < 1e-6 * work, ((E[0] - E[-1]) - work) / work


# ---------------------------------------------------------------------------------- bad input
def test_bad_arms_rejected():
    with pytest.raises(ValueError):
        Arm(links=(TABLE_I_LINK,))
    with pytest.raises(ValueError):
        Arm(links=(TABLE_I_LINK,) * 7)
    with pytest.raises(ValueError):
        Arm(links=(TABLE_I_LINK, Link(length_m=0.4, mass_kg=-1.0, com_m=0.2, inertia_kgm2=0.1)))
    with pytest.raises(ValueError):
        Arm(links=(TABLE_I_LINK, Link(length_m=0.4, mass_kg=1.0, com_m=0.41, inertia_kgm2=0.1)))
    with pytest.raises(ValueError):
        Arm(links=(TABLE_I_LINK, Link(length_m=0.4, mass_kg=1.0, com_m=-0.01, inertia_kgm2=0.1)))
    # The boundaries themselves are valid.
    Arm(links=(TABLE_I_LINK,) * 2)
    Arm(links=(TABLE_I_LINK,) * 6)
    Arm(links=(TABLE_I_LINK, Link(length_m=0.4, mass_kg=1.0, com_m=0.4, inertia_kgm2=0.0)))


def test_bad_points_rejected():
    arm = Arm.table1(3)
    q = np.array([0.1, 0.2, 0.3])
    for f in (lambda k, s: arm.point_pose(q, k, s), lambda k, s: arm.point_jacobian(q, k, s),
              lambda k, s: arm.point_jdot_qdot(q, q, k, s)):
        with pytest.raises(ValueError):
            f(2, 0.4 + 1e-6)  # beyond the link length
        with pytest.raises(ValueError):
            f(2, -1e-6)
        with pytest.raises(ValueError):
            f(4, 0.1)  # no link 4
        with pytest.raises(ValueError):
            f(0, 0.1)
        f(3, 0.4)  # the tip is on the link
