"""Torque agreement of the firmware controller builds with the float64 reference.

Per scenario (`./tools/mpic accuracy`, docs/running.md):

1. States. The reference closed loop of the scenario (sim.simulate, its 2 s at 1 kHz, RK4 with
   2 sub-steps) gives T = 2001 states (t, q, qd). n_base = min(T, ceil(N / 5)) of them, evenly
   spaced in time (every k-th), are the base states; the N sampled states are, in turn, the
   base states themselves (the first n_base samples: exactly on the trajectory, with the
   scenario's forces) and random perturbations of them (sample i perturbs base i mod n_base):
       q  + U(-0.1, 0.1) rad,   qd + U(-1, 1) rad/s,   each force axis + U(-2, 2) (N, N m)
   at the base state's time t. The generator is numpy's default_rng([seed, scenario index])
   (scenario index = its position in scenarios.SCENARIOS), so a scenario's states do not
   depend on which other scenarios are run. A perturbed state whose polar end-effector (the
   circle) comes within POLAR_MIN_R_FRAC of its base state's radius of the centre, where the
   polar coordinates are undefined, is drawn again.
2. Torques. The reference tau = controller.Controller.evaluate(t, q, qd, F_e, F_v) (float64,
   the scenario's configuration at 1 kHz, desired pose = q0) and the firmware's
   mpic_ctl_evaluate_many for the builds fixed, float and double (double: for information).
3. Numbers, over all states and joints: SNR = 10 log10(sum tau_ref^2 / sum (tau_fw -
   tau_ref)^2) [dB], max |dtau| [Nm], max |dtau| / rms(tau_ref), and the states whose status has
   NEAR_SINGULAR or SATURATED. Bars: fixed >= 80 dB (goal 100 dB), float >= 120 dB.

   States whose command the build flags SATURATED (a fixed-point value left its format: the
   output is bounded, not exact -- the firmware's declared range limit) are counted and left
   out of the SNR and max |dtau|; the bar also requires them to be at most
   MAX_SATURATED_FRACTION of the states. Along the paper's scenarios none saturate; the few that
   do are fig11's folded-arm perturbations with reference torques near the 2000-N m range edge.

   The float build's inputs are float32: rounding the state (t, q ~ 3 rad, qd, forces) to float32
   alone moves the float64 reference's torque by as much as 119-125 dB (fig11: 119 dB), so no
   float32 controller could meet a 120-dB bar against the exact state. The float build is
   therefore judged against the reference evaluated at the state as the build receives it (each
   input rounded to float32): that isolates the controller's own arithmetic, which is what the
   float build is for (telling quantisation error from algorithm error). Its SNR against the
   exact state and the input-rounding SNR are reported too. The fixed build is judged against the
   exact state (its input formats are finer: q in Q25, 3e-8 rad).

   Operating range: a perturbed state at which the reference itself asks for more than
   metrics.BOUND_TAU_NM (2000 N m, the scenarios' boundedness limit) on some joint -- the circle's
   arm near a singular or near-centre posture -- lies outside the range the controller is built
   for (its torque format saturates there, flagged SATURATED, and the torque limit would clip
   it); such states are left out and counted ("excluded"), and OVERSAMPLE extra states are drawn
   so that N remain.
"""
from __future__ import annotations

import math
import time
import zlib

import numpy as np

from . import controller as ctl
from . import firmware, metrics, scenarios, sim, tasks

RATE_HZ = sim.DEFAULT_RATE_HZ
DEFAULT_STATES = 10_000
DEFAULT_SEED = 0
BASE_FRACTION = 5  # one sample in five is an unperturbed trajectory state
Q_PERTURB_RAD = 0.1
QD_PERTURB_RADPS = 1.0
F_PERTURB = 2.0  # [N | N m] per force axis
POLAR_MIN_R_FRAC = 0.5
MAX_SATURATED_FRACTION = 1e-3
OVERSAMPLE = 1.05  # drawn states per reported state (some leave the operating range)
TAU_RANGE_NM = metrics.BOUND_TAU_NM
BUILDS = ("fixed", "float", "double")
BARS_DB = {"fixed": 80.0, "float": 120.0}  # builds without a bar are reported only
GOALS_DB = {"fixed": 100.0}
# Builds whose inputs are rounded before the reference is evaluated for their bar (see 3.).
def as_float32(x) -> np.ndarray:
    """x rounded to float32 (as the float build receives it), back in float64."""
    return np.asarray(x, dtype=np.float32).astype(np.float64)


INPUT_ROUNDING = {"float": as_float32}


def _stream(name: str) -> int:
    """The random stream of a scenario: its index among the paper's, or for a scenario file
    a number from its path (CRC-32), beyond them."""
    if name in scenarios.SCENARIOS:
        return list(scenarios.SCENARIOS).index(name)
    return len(scenarios.SCENARIOS) + zlib.crc32(name.encode())


def snr_db(ref: np.ndarray, other: np.ndarray) -> float:
    """10 log10(sum ref^2 / sum (other - ref)^2) [dB] (inf when equal)."""
    sig, err = float(np.sum(ref**2)), float(np.sum((other - ref) ** 2))
    return math.inf if err == 0 else (10 * math.log10(sig / err) if sig > 0 else -math.inf)


def _forces(sc: scenarios.Scenario) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(sc.F_e, float), np.asarray(sc.F_v, float)


def sample_states(sc: scenarios.Scenario, run: sim.Run, n: int, rng: np.random.Generator) -> dict:
    """n states (t, Q, QD, FE, FV) around the run's trajectory (module docstring, step 1)."""
    T = run.t.size
    n_base = min(T, max(1, math.ceil(n / BASE_FRACTION)))
    base = np.round(np.linspace(0, T - 1, n_base)).astype(int)
    idx = base[np.arange(n) % n_base]
    F_e, F_v = _forces(sc)
    t = run.t[idx].copy()
    Q, QD = run.q[idx].copy(), run.qd[idx].copy()
    FE = np.tile(F_e, (n, 1))
    FV = np.tile(F_v, (n, 1))
    pert = np.arange(n) >= n_base
    m = int(pert.sum())
    Q[pert] += rng.uniform(-Q_PERTURB_RAD, Q_PERTURB_RAD, (m, Q.shape[1]))
    QD[pert] += rng.uniform(-QD_PERTURB_RADPS, QD_PERTURB_RADPS, (m, QD.shape[1]))
    FE[pert] += rng.uniform(-F_PERTURB, F_PERTURB, (m, FE.shape[1]))
    if FV.shape[1]:
        FV[pert] += rng.uniform(-F_PERTURB, F_PERTURB, (m, FV.shape[1]))
    ee = sc.end_effector.point
    if ee.coords == tasks.POLAR:
        c = np.asarray(ee.center_m, float)
        radius = lambda q: float(np.hypot(*(sc.arm.point_pose(q, ee.link, ee.s_m)[:2] - c)))
        for i in np.flatnonzero(pert):
            r_min = POLAR_MIN_R_FRAC * radius(run.q[idx[i]])
            while radius(Q[i]) < r_min:
                Q[i] = run.q[idx[i]] + rng.uniform(-Q_PERTURB_RAD, Q_PERTURB_RAD, Q.shape[1])
    return {"t": t, "Q": Q, "QD": QD, "FE": FE, "FV": FV, "n_base": n_base}


def reference_torques(sc: scenarios.Scenario, states: dict, rate_hz: float = RATE_HZ) -> np.ndarray:
    c = ctl.Controller(sc.arm, sc.controller_config(rate_hz), np.asarray(sc.q0))
    return np.array([c.evaluate(t, q, qd, fe, fv) for t, q, qd, fe, fv in
                     zip(states["t"], states["Q"], states["QD"], states["FE"], states["FV"])])


def compare(tau_ref: np.ndarray, tau_fw: np.ndarray, status: np.ndarray) -> dict:
    """The agreement numbers of one build (module docstring, step 3)."""
    saturated = (status & firmware.STATUS_SATURATED) != 0
    d_all = tau_fw - tau_ref
    tau_ref, tau_fw = tau_ref[~saturated], tau_fw[~saturated]
    d = tau_fw - tau_ref
    sig, err = float(np.sum(tau_ref**2)), float(np.sum(d**2))
    snr = math.inf if err == 0 else (10 * math.log10(sig / err) if sig > 0 else -math.inf)
    rms = math.sqrt(sig / tau_ref.size)
    absd = np.abs(d)
    worst = int(np.flatnonzero(~saturated)[np.argmax(absd.max(axis=1))]) if d.size else 0
    flagged = (status & (firmware.STATUS_NEAR_SINGULAR | firmware.STATUS_SATURATED)) != 0
    return {"snr_db": snr, "max_abs_dtau_Nm": float(absd.max()), "rms_tau_ref_Nm": rms,
            "max_abs_dtau_over_rms": float(absd.max()) / rms if rms > 0 else math.inf,
            "flagged_states": int(flagged.sum()), "saturated_states": int(saturated.sum()),
            "saturated_fraction": float(saturated.mean()) if saturated.size else 0.0,
            "max_abs_dtau_saturated_Nm": float(np.abs(d_all[saturated]).max()) if saturated.any() else 0.0,
            "status_counts": firmware.status_counts(status), "worst_state": worst}


def scenario_accuracy(name: str, n_states: int = DEFAULT_STATES, seed: int = DEFAULT_SEED,
                      builds=BUILDS, rate_hz: float = RATE_HZ) -> dict:
    """Everything `accuracy` reports for one scenario (runs in a worker process)."""
    t0 = time.perf_counter()
    sc = scenarios.get(name)
    rate_hz = sc.rate_hz or rate_hz  # a scenario file's own rate
    run = sim.simulate(sc, rate_hz=rate_hz)
    if run.diverged:
        raise RuntimeError(f"{name}: the reference run diverged; no trajectory to sample")
    rng = np.random.default_rng([seed, _stream(name)])
    drawn = sample_states(sc, run, int(math.ceil(n_states * OVERSAMPLE)), rng)
    with firmware.FirmwareController(sc, rate_hz, builds[0]):
        pass  # a library or configuration problem shows before the slow reference
    tau_all = reference_torques(sc, drawn, rate_hz)
    inside = np.flatnonzero(np.max(np.abs(tau_all), axis=1) <= TAU_RANGE_NM)
    if inside.size < n_states:
        raise RuntimeError(f"{name}: only {inside.size} of {tau_all.shape[0]} sampled states are "
                           f"within the {TAU_RANGE_NM:g}-N m operating range")
    keep = inside[:n_states]
    excluded = int(np.sum(np.max(np.abs(tau_all[: keep[-1] + 1]), axis=1) > TAU_RANGE_NM))
    st = {k: (v[keep] if isinstance(v, np.ndarray) else v) for k, v in drawn.items()}
    tau_ref = tau_all[keep]
    fw = {}
    for b in builds:
        with firmware.FirmwareController(sc, rate_hz, b) as c:
            fw[b] = c.evaluate_many(st["t"], st["Q"], st["QD"], st["FE"], st["FV"])
    out = {"scenario": name, "states": n_states, "excluded_states": excluded,
           "base_states": st["n_base"], "seed": seed,
           "rate_hz": rate_hz, "builds": {}}
    for b, (tau, status) in fw.items():
        rounding = INPUT_ROUNDING.get(b)
        ref_b = tau_ref
        if rounding is not None:
            st_b = {k: (rounding(v) if k in ("t", "Q", "QD", "FE", "FV") else v) for k, v in st.items()}
            ref_b = reference_torques(sc, st_b, rate_hz)
        r = compare(ref_b, tau, status)
        ok = (status & firmware.STATUS_SATURATED) == 0  # as compare(): saturated states apart
        r["snr_vs_exact_state_db"] = snr_db(tau_ref[ok], tau[ok])
        r["input_rounding_snr_db"] = snr_db(tau_ref, ref_b) if rounding is not None else None
        i = r.pop("worst_state")
        r["worst"] = {"t": st["t"][i], "q": st["Q"][i], "qd": st["QD"][i], "f_e": st["FE"][i],
                      "f_v": st["FV"][i], "tau_ref": tau_ref[i], "tau_fw": tau[i],
                      "status": firmware.status_names(int(status[i]))}
        bar = BARS_DB.get(b)
        r["bar_db"] = bar
        r["goal_db"] = GOALS_DB.get(b)
        r["passed"] = True if bar is None else bool(
            r["snr_db"] >= bar and r["saturated_fraction"] <= MAX_SATURATED_FRACTION)
        out["builds"][b] = r
    out["wall_time_s"] = time.perf_counter() - t0
    return out
