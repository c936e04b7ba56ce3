"""What a run is judged by: per-axis errors against the analytic target, the residuals of (50)
and of the first approach's realised impedance (34)-(37), boundedness, agreement of two runs.

Every acceptance criterion lives here, so that the tests, the demo table and summary.json read
the same numbers.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import laws
from .scenarios import CRITERIA_WINDOW_S
from .sim import Run, point_targets
from .targets import step_response
from .tasks import deviation, hold

# Acceptance limits.
REL_ERR_LIMIT = 0.01  # within 1 % of each axis's peak target response
CONVENTIONAL_DEPART_MIN = 0.20  # fig5: the virtual end-point departs by more than 20 % of peak
RESIDUAL_50_RATIO_LIMIT = 0.01  # fig9's (50) residual below 1 % of fig5's
RADIAL_ERR_LIMIT_M = 1e-3
VP_Y_DEV_LIMIT_M = 1e-3
VP_Y_RATIO_LIMIT = 1.0 / 20.0
# "Bounded" over the 10-s run: finite, joint speeds and torques below these limits throughout.
# The speed over the last second is reported, not judged: under fig5's conventional controller
# the virtual end-point force keeps driving the internal motion against the dissipation alone
# (no stiffness there), a slow drift of ~0.1 rad/s towards the posture where it has no
# null-space component; every other scenario comes to rest.  fig11's conventional controller lets the elbow swing near its folded posture: ~23 rad/s and
# ~940 Nm at t = 1.3 s, the same at 8 sub-steps and at 4 kHz, so physical, not numerical.
BOUND_QD_RADPS = 100.0  # [rad/s]
BOUND_TAU_NM = 2000.0  # [Nm]
SETTLE_WINDOW_S = 1.0  # the last second of the run, whose max joint speed is reported
# fig8: the residual of the first approach's realised impedance within 1 % of the force it
# balances (first_approach_residual).
REALISED_IMPEDANCE_RATIO_LIMIT = 0.01


@dataclass
class Criterion:
    name: str
    value: float
    limit: float
    passed: bool
    text: str


def point_forces(run: Run) -> dict[str, np.ndarray]:
    sc = run.scenario
    out, i = {"xe": np.asarray(sc.F_e, float)}, 0
    for j, vp in enumerate(sc.virtual_points, start=1):
        out[f"xv{j}"] = np.asarray(sc.F_v[i:i + vp.point.dim], float)
        i += vp.point.dim
    return out


def target_responses(run: Run) -> dict[str, np.ndarray]:
    """Analytic response of (6), (7) for each point under its step force (NaN on free axes)."""
    forces = point_forces(run)
    return {name: step_response(pt.impedance, forces[name], run.t) for name, pt in point_targets(run.scenario)}


def axis_errors(run: Run, window_s: float = CRITERIA_WINDOW_S, devs=None, tgts=None) -> list[dict]:
    """Per point and axis: peak |target|, max |deviation - target|, their ratio, max |deviation|."""
    devs = run.deviations() if devs is None else devs
    tgts = target_responses(run) if tgts is None else tgts
    w = run.t <= window_s + 1e-9
    rows = []
    for name, pt in point_targets(run.scenario):
        for i, axis in enumerate(pt.point.axes):
            d, g = devs[name][w, i], tgts[name][w, i]
            has_target = bool(np.all(np.isfinite(g)))
            peak = float(np.max(np.abs(g))) if has_target else float("nan")
            err = float(np.max(np.abs(d - g))) if has_target else float("nan")
            rows.append({"point": name, "axis": axis, "peak_target": peak, "max_abs_error": err,
                         "error_over_peak": err / peak if has_target and peak > 0 else float("nan"),
                         "max_abs_deviation": float(np.max(np.abs(d)))})
    return rows


def residual_50(run: Run, vp_index: int = 0, window_s: float = CRITERIA_WINDOW_S, point=None) -> np.ndarray:
    """|(I - J_e^T J_e-bar^T) J_v^T (M_v dXdd + B_v dXd + K_v dX - F_v)| along the run (50).

    point overrides the virtual end-point (e.g. the middle of link 4 along fig5's run); its target
    impedance and force are those of the scenario's virtual end-point vp_index.  The velocities are
    J_v qd from the log; accelerations by central differences of them.
    """
    sc = run.scenario
    arm = sc.arm
    vp = sc.virtual_points[vp_index]
    pt = vp.point if point is None else point
    F_v = point_forces(run)[f"xv{vp_index + 1}"]
    imp = vp.impedance
    ee = sc.end_effector.point
    X0 = pt.evaluate(arm, np.asarray(sc.q0), np.zeros(arm.n))[0]
    X = np.array([pt.evaluate(arm, q, q * 0)[0] for q in run.q])
    V = np.array([pt.evaluate(arm, q, qd)[1] @ qd for q, qd in zip(run.q, run.qd)])
    dt = 1.0 / run.rate_hz
    w = np.flatnonzero(run.t <= window_s + 1e-9)
    w = w[(w > 0) & (w < run.t.size - 1)]
    out = np.empty(w.size)
    for n, i in enumerate(w):
        A = (V[i + 1] - V[i - 1]) / (2 * dt)
        q = run.q[i]
        M = arm.mass_matrix(q)
        J_e = ee.evaluate(arm, q, run.qd[i])[1]
        J_v = pt.evaluate(arm, q, run.qd[i])[1]
        out[n] = np.linalg.norm(laws.residual_50(M, J_e, J_v, imp, A, V[i], deviation(pt, X[i], X0), F_v))
    return out


def first_approach_residual(run: Run, window_s: float = CRITERIA_WINDOW_S, W=None):
    """The run's residual of the impedance the first approach realises, along the window.

    The first approach (Sec. III) realises the joint impedance M_j, B_j, K_j of (20), (27),
    (30)-(33); in task space that is the realised impedance (35)-(37)
        M~_c = (J_c^T)^+ M_j J_c^+,  B~_c = (J_c^T)^+ B_j J_c^+,  K~_c = (J_c^T)^+ K_j J_c^+,
    and its law (34) put into the motion equation (5) leaves the closed loop
        J_c^T r_c = 0,  r_c = M~_c dXdd_c + B~_c dXd_c + K~_c dX_c - F_c - (M~_c - M_c) Jdot_c qd
    (docs/discrete_time.md, Section 2), with J_c = [J_v; J_e], F_c = [F_v; F_e] and the desired
    impedance M_c = diag(M_v, M_e). J_c^T r_c = 0 is U_p^T r_c = 0, U_p the left singular
    vectors of the p = rank J_c non-zero singular values: the realised impedance holds in the
    range of J_c, and that is all the first approach promises where J_c is singular (fig8:
    p = 5 of 6; the rest of F_c is balanced by no impedance).

    Measured from the run, at every logged sample but the first and the last: X_c from q,
    Xd_c = J_c qd, Xdd_c by central differences of J_c qd (as residual_50), the desired
    trajectory of each point (a hold of its pose at q0 unless it has one); M~_c, B~_c, K~_c
    at the logged q with the weight W of (22) (identity unless given).

    Returns (|U_p^T r_c|, |U_p^T F_c|, p) per sample. |U_p^T F_c| is the scale: the part of the
    applied force that the realised impedance must balance. A first-approach run leaves only
    the sampled controller's discretisation (the period-average target of controller.py, the
    held torque, the central differences: first order in the control period); a controller
    that realises another impedance -- the desired one where it can, as the second approach
    does, or the end-effector's alone, as the conventional law -- moves differently by a
    sizeable fraction of the response and leaves a residual of the order of the force itself
    (an arm that does not move at all leaves exactly |U_p^T F_c|).
    """
    sc = run.scenario
    arm = sc.arm
    targets = [*sc.virtual_points, sc.end_effector]  # J_c order [v1; ...; e]
    pts = [pt.point for pt in targets]
    z = np.zeros(arm.n)
    trajs = [pt.trajectory or hold(pt.point.evaluate(arm, np.asarray(sc.q0), z)[0]) for pt in targets]
    imp_c = [laws.block_diag(*(getattr(pt.impedance, a) for pt in targets)) for a in ("M", "B", "K")]
    imp_c = type(sc.end_effector.impedance)(*imp_c)
    W = np.eye(sum(p.dim for p in pts)) if W is None else np.asarray(W, float)
    F_c = np.concatenate([np.asarray(sc.F_v, float), np.asarray(sc.F_e, float)])
    V = np.array([np.concatenate([p.evaluate(arm, q, qd)[1] @ qd for p in pts])
                  for q, qd in zip(run.q, run.qd)])
    dt = 1.0 / run.rate_hz
    w = np.flatnonzero(run.t <= window_s + 1e-9)
    w = w[(w > 0) & (w < run.t.size - 1)]
    res, force = np.empty(w.size), np.empty(w.size)
    rank = 0
    for n, i in enumerate(w):
        q, qd, t = run.q[i], run.qd[i], run.t[i]
        ev = [p.evaluate(arm, q, qd) for p in pts]
        J_c = np.vstack([e[1] for e in ev])
        Jdq_c = np.concatenate([e[2] for e in ev])
        des = [traj(t) for traj in trajs]
        dX = np.concatenate([deviation(p, e[0], d[0]) for p, e, d in zip(pts, ev, des)])
        dXd = V[i] - np.concatenate([d[1] for d in des])
        dXdd = (V[i + 1] - V[i - 1]) / (2 * dt) - np.concatenate([d[2] for d in des])
        Mt, Bt, Kt = (laws.realised_task_matrix(J_c, A)
                      for A in laws.optimal_joint_impedance(J_c, imp_c, W))
        r = Mt @ dXdd + Bt @ dXd + Kt @ dX - F_c - (Mt - imp_c.M) @ Jdq_c
        U, sv, _ = np.linalg.svd(J_c)
        p = int(np.sum(sv > laws.RANK_RTOL * sv.max()))
        rank = max(rank, p)
        res[n] = np.linalg.norm(U[:, :p].T @ r)
        force[n] = np.linalg.norm(U[:, :p].T @ F_c)
    return res, force, rank


def realised_impedance_criterion(run: Run) -> Criterion:
    """max over the window of |U_p^T r_c| / max of |U_p^T F_c| (first_approach_residual)."""
    res, force, p = first_approach_residual(run)
    r, f = float(np.max(res)), float(np.max(force))
    ratio = r / f
    m = sum(pt.point.dim for pt in (*run.scenario.virtual_points, run.scenario.end_effector))
    return Criterion("(34) realised impedance residual vs force", ratio, REALISED_IMPEDANCE_RATIO_LIMIT,
                     bool(ratio < REALISED_IMPEDANCE_RATIO_LIMIT),
                     f"max|U_p^T res| {r:.3g} vs max|U_p^T F_c| {f:.3g} (rank J_c {p} of {m}): "
                     f"ratio {ratio:.2e} < {REALISED_IMPEDANCE_RATIO_LIMIT:g}")


def bounded(run: Run) -> Criterion:
    qd = float(np.max(np.abs(run.qd))) if run.qd.size else float("inf")
    tau = float(np.max(np.abs(run.tau))) if run.tau.size else float("inf")
    late = run.t >= run.t[-1] - SETTLE_WINDOW_S
    qd_end = float(np.max(np.abs(run.qd[late]))) if run.qd.size else float("inf")
    ok = (not run.diverged) and bool(np.all(np.isfinite(run.q)) and np.all(np.isfinite(run.tau))) \
        and qd < BOUND_QD_RADPS and tau < BOUND_TAU_NM
    return Criterion("bounded", qd, BOUND_QD_RADPS, bool(ok),
                     f"{run.t[-1]:.1f} s: max|qd| {qd:.3g} rad/s < {BOUND_QD_RADPS:g}, "
                     f"max|tau| {tau:.3g} Nm < {BOUND_TAU_NM:g} (last {SETTLE_WINDOW_S:g} s: "
                     f"max|qd| {qd_end:.2g} rad/s)")


def _max_rel(errs, point):
    vals = [e["error_over_peak"] for e in errs if e["point"] == point and np.isfinite(e["error_over_peak"])]
    return max(vals) if vals else float("nan")


def _follows_target(what: str, rel: float) -> Criterion:
    """A point follows its target impedance: its largest axis error / peak below REL_ERR_LIMIT."""
    return Criterion(what, rel, REL_ERR_LIMIT, rel < REL_ERR_LIMIT, f"max over axes {rel:.2e} < {REL_ERR_LIMIT:g}")


def _axis(errs, point, axis, key):
    return next(e[key] for e in errs if e["point"] == point and e["axis"] == axis)


def criteria(name: str, run: Run, errs: list[dict], baseline: Run | None = None) -> list[Criterion]:
    """The acceptance criteria of scenario `name`, evaluated on its run (the criteria window).

    baseline: the run of scenarios.baseline(name) (fig9: fig5's, fig12: fig11's) by the same
    engine; without it the criteria that compare with it are left out.
    """
    out: list[Criterion] = []
    ee_rel = _max_rel(errs, "xe")
    if name not in PAPER_SCENARIOS:
        return generic_criteria(run, errs)
    if name in ("fig5", "fig6", "fig7", "fig9"):
        out.append(_follows_target("end-effector error / peak", ee_rel))
    if name in ("fig6", "fig7"):
        out.append(_follows_target("virtual end-point error / peak", _max_rel(errs, "xv1")))
    if name == "fig5":
        v = _max_rel(errs, "xv1")
        out.append(Criterion("virtual end-point departs from target", v, CONVENTIONAL_DEPART_MIN,
                             v > CONVENTIONAL_DEPART_MIN, f"max over axes {v:.3f} > {CONVENTIONAL_DEPART_MIN:g}"))
    base = baseline.scenario.name if baseline is not None else None
    if name == "fig9" and baseline is not None:
        r9 = float(np.max(residual_50(run)))
        r5 = float(np.max(residual_50(baseline, point=run.scenario.virtual_points[0].point)))
        ratio = r9 / r5
        out.append(Criterion(f"(50) residual vs {base}", ratio, RESIDUAL_50_RATIO_LIMIT, ratio < RESIDUAL_50_RATIO_LIMIT,
                             f"max|res| {r9:.3g} N m vs {base}'s {r5:.3g}: ratio {ratio:.2e} < {RESIDUAL_50_RATIO_LIMIT:g}"))
    if name == "fig8":
        out.append(realised_impedance_criterion(run))
    if name in ("fig11", "fig12"):
        r = _axis(errs, "xe", "r", "max_abs_deviation")
        out.append(Criterion("radial error [m]", r, RADIAL_ERR_LIMIT_M, r < RADIAL_ERR_LIMIT_M,
                             f"max|r - r_d| {r * 1e3:.3g} mm < {RADIAL_ERR_LIMIT_M * 1e3:g} mm"))
    if name == "fig12":
        y = _axis(errs, "xv1", "y", "max_abs_deviation")
        out.append(Criterion("joint-3 y deviation [m]", y, VP_Y_DEV_LIMIT_M, y < VP_Y_DEV_LIMIT_M,
                             f"max|dy| {y * 1e3:.3g} mm < {VP_Y_DEV_LIMIT_M * 1e3:g} mm"))
        if baseline is not None:
            y11 = _axis(axis_errors(baseline), "xv1", "y", "max_abs_deviation")
            ratio = y / y11
            out.append(Criterion(f"joint-3 y deviation vs {base}", ratio, VP_Y_RATIO_LIMIT, ratio < VP_Y_RATIO_LIMIT,
                                 f"{y * 1e3:.3g} mm vs {base}'s {y11 * 1e3:.3g} mm: ratio {ratio:.2e} < 1/20"))
    return out


PAPER_SCENARIOS = ("fig5", "fig6", "fig7", "fig8", "fig9", "fig11", "fig12")


def generic_criteria(run: Run, errs: list[dict]) -> list[Criterion]:
    """The criteria of a scenario file (the user's own arm): every point the law controls follows
    its target impedance within REL_ERR_LIMIT of peak (the end-effector always; the virtual
    end-points under the first and the second approach)."""
    sc = run.scenario
    out = [_follows_target("end-effector error / peak", _max_rel(errs, "xe"))]
    if sc.law != "conventional":
        for j in range(len(sc.virtual_points)):
            v = _max_rel(errs, f"xv{j + 1}")
            if np.isfinite(v):  # (every axis free: no target to follow)
                out.append(_follows_target(f"virtual end-point {j + 1} error / peak", v))
    return out


def as_dicts(crits: list[Criterion]) -> list[dict]:
    return [asdict(c) for c in crits]



# Agreement of two engines' closed-loop runs of one scenario (`sim --engine firmware`).
AGREEMENT_LIMIT = 1e-3  # max |fw - ref| within 0.1 % of the axis's peak
# Floors of an axis's peak: an axis the reference holds still (fig12's joint-3 y moves 9 um in
# the 2-s window) would otherwise be judged against its own round-off-sized excursion. The
# floors are the scale of the scenarios' own hold limits (RADIAL_ERR_LIMIT_M, VP_Y_DEV_LIMIT_M).
AGREEMENT_PEAK_FLOOR_M = 1e-3
AGREEMENT_PEAK_FLOOR_RAD = 1e-3
WORLD_AXES = ("x", "y", "phi")


def trajectory_agreement(run: Run, ref: Run, window_s: float = CRITERIA_WINDOW_S,
                         what: str = "the reference run"):
    """(rows, criterion): world trajectories of run (e.g. firmware) against ref (the reference).

    Per point (xe, xv1, ...) and world axis (x, y, phi): max over the window of |run - ref|,
    divided by the axis's peak. The peak is defined as metrics' peak |target| is, for the
    reference's motion: max over the window of |ref(t) - ref(0)|, the axis's excursion, but at
    least AGREEMENT_PEAK_FLOOR_M (x, y) or AGREEMENT_PEAK_FLOOR_RAD (phi). The criterion: the
    largest ratio < AGREEMENT_LIMIT. Runs of different length (a diverged run) fail.
    """
    w_ref = ref.t <= window_s + 1e-9
    w_run = run.t <= window_s + 1e-9
    same = (not run.diverged and w_run.sum() == w_ref.sum()
            and np.allclose(run.t[w_run], ref.t[w_ref], rtol=0, atol=1e-9))
    series = [("xe", run.xe_world, ref.xe_world)] + [
        (f"xv{j + 1}", run.xv_world[:, j], ref.xv_world[:, j]) for j in range(ref.xv_world.shape[1])]
    rows = []
    for point, a, b in series:
        for i, axis in enumerate(WORLD_AXES):
            rb = b[w_ref, i]
            excursion = float(np.max(np.abs(rb - rb[0])))
            floor = AGREEMENT_PEAK_FLOOR_RAD if axis == "phi" else AGREEMENT_PEAK_FLOOR_M
            peak = max(excursion, floor)
            diff = float(np.max(np.abs(a[w_run, i] - rb))) if same else float("inf")
            if not np.isfinite(diff):
                diff = float("inf")
            rows.append({"point": point, "axis": axis, "max_abs_diff": diff, "excursion": excursion,
                         "peak": peak, "diff_over_peak": diff / peak})
    worst = max(rows, key=lambda r: r["diff_over_peak"])
    v = worst["diff_over_peak"]
    crit = Criterion(f"agreement with {what}", v, AGREEMENT_LIMIT, bool(v < AGREEMENT_LIMIT),
                     f"max |run - ref| / peak {v:.2e} < {AGREEMENT_LIMIT:g} (worst "
                     f"{worst['point']}_{worst['axis']}: {worst['max_abs_diff']:.3g} of peak "
                     f"{worst['peak']:.3g})" if same else "runs differ in length (diverged?)")
    return rows, crit
