"""Random configurations inside the firmware's declared envelope, and the sweep that compares the
firmware builds on them with the float64 reference (`./tools/mpic accuracy --arms N`).

The envelope (docs/envelope.md) is what the firmware declares it serves: the arms, task layouts,
targets and rates below. random_case(rng) draws one configuration from it and states around a
random posture; sweep() evaluates many such cases:

    out = envelope.sweep(arms=100, states=100, seed=0)

Per case, the torques of the fixed, float and double firmware builds (C ABI, every shape) and of
the reference controller.Controller.evaluate at the same states, and the SNRs
    fixed  vs double build and vs reference     (the quantisation error of the fixed build)
    float  vs double build at the float32-rounded state (its own arithmetic; accuracy.py, 3.)
    double vs reference                          (the algorithm: the C++ law against numpy)
with SNR = 10 log10(sum tau_ref^2 / sum (tau - tau_ref)^2) over the case's states and joints;
and where the fixed build saturates, its saturated states by the stage of the step where each
first saturates (firmware.FirmwareController.saturation_stages).

The draw (every range is log-uniform unless it says otherwise; a "corner" is an end value drawn
with probability CORNER_P):
  * arm: N in 2..6; link lengths in [0.05, 1] m, at most 20:1 within the arm; masses in
    [0.05, 20] kg, at most 50:1; centre of mass uniform on the link; inertia about the centre in
    [1e-5, min(5, m L^2)] kg m^2; gravity 0 or uniform [0, 9.81] m/s^2 (half each); friction 0
    or uniform [0, 5] N m s/rad per joint (half each);
  * law: conventional, first or second approach (uniform); NV in 0..min(2, N - 1) virtual
    end-points on random links below N, at a uniform distance on the link, dim 2 or 3;
  * end-effector at the tip of link N: Cartesian dim 2 or 3, or (POLAR_P) polar (phi, r) about a
    centre placed at radius [0.2, 0.6] of the reach from the start pose, then with probability
    one half the turn (55) of duration [0.5, 5] s from the start angle;
  * targets per axis: M in [0.01, 20] kg ([1e-4, 2] kg m^2 on angular axes), B 0 (ZERO_P) or in
    [0.1, 2000], K 0 (ZERO_P) or in [1, 20000] (N, m, rad units); a virtual end-point axis free
    (M = B = K = 0) with FREE_P, except for the first approach (which needs M, B, K positive
    definite: B and K are then never 0); W the identity or (half) diagonal in [0.2, 5];
    rate in [100, 10000] Hz; d of (51)/(52) in [0.01, d_max] N m s/rad with d_max =
    dissipation_max_Nms(arm, rate) = min(10, min_k I_k rate / 2), the explicit dissipation's
    stable limit ([d_max / 1000, d_max] where d_max < 0.01);
  * states: the start posture q0 uniform in [-pi, pi)^N (redrawn while a polar end-effector is
    within POLAR_MIN_R of its centre); per state q0 + U(-Q_SPREAD, Q_SPREAD) rad, qd uniform in
    +-QD_MAX_RADPS, every force axis uniform in +-F_MAX; the first CORNER_STATES states at the
    corners (qd_k = +-QD_MAX_RADPS, forces +-F_MAX); t uniform over 1.5 turns for a turn, else 0.
Targets without a trajectory hold the pose at q0 (ctl_config.from_scenario).
"""
from __future__ import annotations

import math
import re
import sys
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np

from . import accuracy, firmware, tasks
from . import controller as ctl
from .arm import Arm, Link
from .scenarios import Scenario

# The envelope (docs/envelope.md).
JOINTS = (2, 6)
LENGTH_M = (0.05, 1.0)
LENGTH_RATIO = 20.0  # implied by LENGTH_M: the firmware checks the range
MASS_KG = (0.05, 20.0)
MASS_RATIO = 50.0
INERTIA_KGM2 = (1e-5, 5.0)
GRAVITY_MPS2 = 9.81
FRICTION_NMS = 5.0
TARGET_M_KG = (0.01, 20.0)
TARGET_M_KGM2 = (1e-4, 2.0)
TARGET_B = (0.1, 2000.0)
TARGET_K = (1.0, 20000.0)
D_NMS = (0.01, 10.0)
DISSIPATION_STEP_MAX = 2.0  # d dt / lambda_min(M) of the explicit dissipation (51)/(52), at most
INERTIA_BOUND_FRAC = 0.25   # lambda_min(M(q)) >= min_k I_k / 4 at every posture
RATE_HZ = (100.0, 10000.0)
WEIGHT = (0.2, 5.0)
MAX_VIRTUAL = 2

# The draw.
CORNER_P = 0.1
ZERO_P = 0.2
FREE_P = 0.15
POLAR_P = 0.25
POLAR_CENTRE_FRAC = (0.2, 0.6)
POLAR_MIN_R = 0.5  # of the target radius
TURN_TF_S = (0.5, 5.0)
Q_SPREAD_RAD = 0.1
QD_MAX_RADPS = 2.0
F_MAX = 5.0  # [N | N m]
CORNER_STATES = 4

DEFAULT_ARMS = 1000
DEFAULT_STATES = 100
BUILDS = ("fixed", "float", "double")
BARS_DB = {"fixed": 80.0, "float": 120.0}
GOALS_DB = {"fixed": 100.0}


D_DRAW_SPAN = 1000.0  # where d's stable limit is below D_NMS[0], d is drawn from limit / 1000


def dissipation_max_Nms(arm: Arm, rate_hz: float) -> float:
    """The largest d of (51)/(52) the envelope admits for the arm at the rate [N m s/rad]:
    min(D_NMS[1], 2 lambda / dt) with lambda = min_k I_k / 4, a lower bound on the smallest
    eigenvalue of M(q) at every posture (docs/envelope.md, "Closed loop"; the firmware's
    envelope.hpp, in the same order of operations)."""
    lam_rate = DISSIPATION_STEP_MAX * INERTIA_BOUND_FRAC * min(l.inertia_kgm2 for l in arm.links) * rate_hz
    return min(D_NMS[1], lam_rate)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _ranged(rng, lo: float, hi: float) -> float:
    """Log-uniform in [lo, hi], an end value with probability CORNER_P."""
    u = rng.uniform()
    if u < CORNER_P / 2:
        return lo
    if u < CORNER_P:
        return hi
    return _log_uniform(rng, lo, hi)


@dataclass(frozen=True)
class Case:
    """One configuration of the envelope and the states to evaluate it at."""
    index: int
    scenario: Scenario
    rate_hz: float
    cfg: ctl.ControllerConfig
    t: np.ndarray
    Q: np.ndarray
    QD: np.ndarray
    FE: np.ndarray
    FV: np.ndarray

    def describe(self) -> dict:
        sc, cfg = self.scenario, self.cfg
        arm = sc.arm
        pts = (cfg.end_effector, *cfg.virtual_points)
        return {
            "case": self.index, "joints": arm.n, "virtual": len(cfg.virtual_points), "law": cfg.law,
            "points": [f"{p.point.coords[:5]}{p.point.dim}@{p.point.link}" for p in pts],
            "turn": isinstance(cfg.end_effector.trajectory, tasks.PolarQuintic),
            "length_m": [round(l.length_m, 4) for l in arm.links],
            "mass_kg": [round(l.mass_kg, 4) for l in arm.links],
            "inertia_kgm2": [float(f"{l.inertia_kgm2:.3g}") for l in arm.links],
            "gravity_mps2": round(arm.gravity_mps2, 3), "friction": any(b > 0 for b in arm.friction_Nms),
            "weighted": cfg.W is not None, "rate_hz": round(self.rate_hz, 1), "d_Nms": round(cfg.d_Nms, 4),
        }


def _arm(rng) -> Arm:
    n = int(rng.integers(JOINTS[0], JOINTS[1] + 1))
    l_max = _ranged(rng, *LENGTH_M)
    m_max = _ranged(rng, *MASS_KG)
    links = []
    for _ in range(n):
        L = _ranged(rng, max(LENGTH_M[0], l_max / LENGTH_RATIO), l_max)
        m = _ranged(rng, max(MASS_KG[0], m_max / MASS_RATIO), m_max)
        c = float(rng.uniform(0.0, L))
        I = _ranged(rng, INERTIA_KGM2[0], min(INERTIA_KGM2[1], m * L * L))
        links.append(Link(length_m=L, mass_kg=m, com_m=c, inertia_kgm2=I))
    g = 0.0 if rng.uniform() < 0.5 else (GRAVITY_MPS2 if rng.uniform() < CORNER_P else float(rng.uniform(0, GRAVITY_MPS2)))
    fr = (0.0,) * n if rng.uniform() < 0.5 else tuple(float(rng.uniform(0, FRICTION_NMS)) for _ in range(n))
    return Arm(links=tuple(links), gravity_mps2=g, friction_Nms=fr)


def _impedance(rng, axes: tuple[str, ...], law: str, may_free: bool) -> tasks.Impedance:
    m, b, k = [], [], []
    for ax in axes:
        if may_free and law != ctl.FIRST and rng.uniform() < FREE_P:
            m.append(0.0), b.append(0.0), k.append(0.0)
            continue
        m.append(_ranged(rng, *(TARGET_M_KGM2 if ax == "phi" else TARGET_M_KG)))
        pd = law == ctl.FIRST
        b.append(_ranged(rng, *TARGET_B) if pd or rng.uniform() >= ZERO_P else 0.0)
        k.append(_ranged(rng, *TARGET_K) if pd or rng.uniform() >= ZERO_P else 0.0)
    return tasks.Impedance.diag(m, b, k)


def random_case(rng: np.random.Generator, index: int = 0, states: int = DEFAULT_STATES) -> Case:
    """One configuration of the envelope and its states (module docstring)."""
    arm = _arm(rng)
    n = arm.n
    law = (ctl.CONVENTIONAL, ctl.FIRST, ctl.SECOND)[int(rng.integers(0, 3))]
    nv = int(rng.integers(0, min(MAX_VIRTUAL, n - 1) + 1))
    reach = float(sum(l.length_m for l in arm.links))
    polar = rng.uniform() < POLAR_P
    ee_dim = 2 if polar else int(rng.integers(2, 4))
    q0 = rng.uniform(-math.pi, math.pi, n)
    traj = None
    centre = (0.0, 0.0)
    if polar:
        tip = arm.point_pose(q0, n, arm.links[-1].length_m)[:2]
        r = float(rng.uniform(*POLAR_CENTRE_FRAC)) * reach
        th = float(rng.uniform(-math.pi, math.pi))
        centre = (float(tip[0] - r * math.cos(th)), float(tip[1] - r * math.sin(th)))
        if rng.uniform() < 0.5:
            traj = tasks.PolarQuintic(r_m=r, tf_s=_log_uniform(rng, *TURN_TF_S), phi0_rad=th)
    ee_point = tasks.TaskPoint(link=n, s_m=arm.links[-1].length_m, dim=ee_dim,
                               coords=tasks.POLAR if polar else tasks.CARTESIAN, center_m=centre)
    ee = ctl.PointTarget(ee_point, _impedance(rng, ee_point.axes, law, may_free=False), traj)
    vps = []
    for _ in range(nv):
        k = int(rng.integers(1, n))
        p = tasks.TaskPoint(link=k, s_m=float(rng.uniform(0, arm.links[k - 1].length_m)),
                            dim=int(rng.integers(2, 4)))
        vps.append(ctl.PointTarget(p, _impedance(rng, p.axes, law, may_free=True)))
    rows = ee_dim + sum(v.point.dim for v in vps)
    W = None if rng.uniform() < 0.5 else np.diag([_log_uniform(rng, *WEIGHT) for _ in range(rows)])
    rate = _ranged(rng, *RATE_HZ)
    d_max = dissipation_max_Nms(arm, rate)
    d = _ranged(rng, min(D_NMS[0], d_max / D_DRAW_SPAN), d_max)
    cfg = ctl.ControllerConfig(law=law, end_effector=ee, virtual_points=tuple(vps), d_Nms=d, W=W,
                               rate_hz=rate)
    sc = Scenario(name=f"envelope-{index}", title=f"envelope case {index}", law=law, arm=arm,
                  q0=tuple(float(x) for x in q0), end_effector=ee, virtual_points=tuple(vps),
                  F_e=(0.0,) * ee_dim, F_v=(0.0,) * sum(v.point.dim for v in vps), d_Nms=d,
                  center_m=centre if polar else None)
    # States around q0; a polar end-effector kept away from its centre.
    Q = q0 + rng.uniform(-Q_SPREAD_RAD, Q_SPREAD_RAD, (states, n))
    if polar:
        r_min = POLAR_MIN_R * float(np.hypot(*(arm.point_pose(q0, n, arm.links[-1].length_m)[:2] - centre)))
        for i in range(states):
            while np.hypot(*(arm.point_pose(Q[i], n, arm.links[-1].length_m)[:2] - centre)) < r_min:
                Q[i] = q0 + rng.uniform(-Q_SPREAD_RAD, Q_SPREAD_RAD, n)
    QD = rng.uniform(-QD_MAX_RADPS, QD_MAX_RADPS, (states, n))
    nfv = sum(v.point.dim for v in vps)
    FE = rng.uniform(-F_MAX, F_MAX, (states, ee_dim))
    FV = rng.uniform(-F_MAX, F_MAX, (states, nfv))
    c = min(CORNER_STATES, states)
    QD[:c] = QD_MAX_RADPS * np.where(rng.uniform(size=(c, n)) < 0.5, -1.0, 1.0)
    FE[:c] = F_MAX * np.where(rng.uniform(size=(c, ee_dim)) < 0.5, -1.0, 1.0)
    FV[:c] = F_MAX * np.where(rng.uniform(size=(c, nfv)) < 0.5, -1.0, 1.0)
    t = (rng.uniform(0, 1.5 * traj.tf_s, states) if traj is not None else np.zeros(states))
    return Case(index=index, scenario=sc, rate_hz=rate, cfg=cfg, t=t, Q=Q, QD=QD, FE=FE, FV=FV)


def cases(arms: int, states: int = DEFAULT_STATES, seed: int = 0):
    """The sweep's cases: case i from numpy's default_rng([seed, i]) (independent of arms)."""
    for i in range(arms):
        yield random_case(np.random.default_rng([seed, i]), i, states)


def evaluate_case(case: Case) -> dict:
    """The builds and the reference at the case's states (module docstring)."""
    out = case.describe()
    sc, cfg = case.scenario, case.cfg
    ref = ctl.Controller(sc.arm, cfg, np.asarray(sc.q0))
    tau_ref = np.array([ref.evaluate(t, q, qd, fe, fv) for t, q, qd, fe, fv in
                        zip(case.t, case.Q, case.QD, case.FE, case.FV)])
    args = (case.t, case.Q, case.QD, case.FE, case.FV)
    tau, status, rejected = {}, {}, {}
    stages: dict[str, int] = {}
    for b in BUILDS:
        try:
            with firmware.FirmwareController(sc, case.rate_hz, b, cfg=cfg) as fc:
                tau[b], status[b] = fc.evaluate_many(*args)
                if b == "double":
                    tau["double@f32"], _ = fc.evaluate_many(*(accuracy.as_float32(a) for a in args))
                if b == "fixed" and np.any(status[b] & firmware.STATUS_SATURATED):
                    stages = fc.saturation_stages(*args)
        except ValueError as exc:
            rejected[b] = str(exc)
    out["rejected"] = rejected
    out["tau_ref_rms_Nm"] = float(np.sqrt(np.mean(tau_ref**2)))
    snr = {}
    if "double" in tau:
        snr["double_vs_ref"] = accuracy.snr_db(tau_ref, tau["double"])
        if "fixed" in tau:
            snr["fixed_vs_double"] = accuracy.snr_db(tau["double"], tau["fixed"])
            snr["fixed_vs_ref"] = accuracy.snr_db(tau_ref, tau["fixed"])
        if "float" in tau:
            snr["float_vs_double"] = accuracy.snr_db(tau["double@f32"], tau["float"])
    out["snr_db"] = snr
    out["saturated_states"] = {b: int(np.count_nonzero(s & firmware.STATUS_SATURATED)) for b, s in status.items()}
    # The fixed build's saturated states by the stage of the step where each first saturates.
    out["fixed_saturation_stages"] = stages
    return out


def _evaluate_index(args) -> dict:
    i, states, seed = args
    return evaluate_case(random_case(np.random.default_rng([seed, i]), i, states))


def sweep(arms: int = DEFAULT_ARMS, states: int = DEFAULT_STATES, seed: int = 0, jobs: int = 1,
          progress=None) -> dict:
    """Evaluate `arms` cases; progress(done, arms, elapsed_s) after each (if given)."""
    from . import engines  # the process pool; engines imports the simulators

    t0 = time.perf_counter()
    results = []
    work = [(i, states, seed) for i in range(arms)]
    for r in engines.pool_imap(_evaluate_index, work, jobs):
        results.append(r)
        if progress is not None:
            progress(len(results), arms, time.perf_counter() - t0)
    results.sort(key=lambda r: r["case"])
    return {"arms": arms, "states_per_arm": states, "seed": seed, "cases": results,
            "summary": summarise(results), "wall_time_s": time.perf_counter() - t0}


# "... rejected the configuration of X: <error> (code N): [<place>: ]<parameter> = <value> ..."
_REJECTION = re.compile(r"\(code \d+\): (?:[^:]*: )?(?P<param>.+?)(?: = | is outside)")


def rejection_parameter(message: str) -> str:
    """The parameter a rejection message names (the firmware's EnvelopeViolation text), or its
    error name if it names none."""
    m = _REJECTION.search(message)
    if m:
        return m.group("param")
    e = re.search(r": (\w+) \(code \d+\)", message)
    return e.group(1) if e else message


def summarise(results: list[dict]) -> dict:
    """Per SNR kind: min, 5th percentile, median over the cases; configurations below each bar;
    configurations with a saturated state; rejections per build, and the fixed build's by the
    parameter they name."""
    out = {"cases": len(results)}
    for kind in ("fixed_vs_double", "fixed_vs_ref", "float_vs_double", "double_vs_ref"):
        v = np.array([r["snr_db"][kind] for r in results if kind in r["snr_db"]], float)
        if v.size == 0:
            continue
        finite = np.where(np.isinf(v), 400.0, v)
        out[kind] = {"min_db": float(v.min()), "p5_db": float(np.percentile(finite, 5)),
                     "median_db": float(np.median(finite)), "n": int(v.size)}
    for b, bar in BARS_DB.items():
        kind = f"{b}_vs_double"
        out[f"{b}_below_bar"] = int(sum(1 for r in results if kind in r["snr_db"] and r["snr_db"][kind] < bar))
    out["fixed_saturated_configs"] = int(sum(1 for r in results if r["saturated_states"].get("fixed", 0)))
    # Saturating configurations by the stage where most of their saturated states first saturate.
    out["fixed_saturated_by_stage"] = dict(Counter(
        max(r["fixed_saturation_stages"].items(), key=lambda kv: kv[1])[0]
        for r in results if r.get("fixed_saturation_stages")).most_common())
    out["rejected"] = {b: int(sum(1 for r in results if b in r["rejected"])) for b in BUILDS}
    out["fixed_rejected_by"] = dict(Counter(rejection_parameter(r["rejected"]["fixed"])
                                            for r in results if "fixed" in r["rejected"]).most_common())
    return out


PROGRESS_STEPS = 50  # progress lines over a sweep


def progress_line(done: int, total: int, elapsed_s: float) -> None:
    """A progress report on stderr, about PROGRESS_STEPS times over the sweep (a carriage return
    rewrites the line; a newline at the end)."""
    if done != total and done % max(1, total // PROGRESS_STEPS) != 0:
        return
    eta = elapsed_s / done * (total - done) if done else 0.0
    end = "\n" if done == total else ""
    print(f"\r  {done}/{total} configurations, {elapsed_s:.0f} s, ~{eta:.0f} s left   ", end=end,
          file=sys.stderr, flush=True)
