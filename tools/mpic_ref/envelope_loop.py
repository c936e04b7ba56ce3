"""The closed loop over the envelope: random configurations of envelope.random_case, each driven
by step forces from rest at its hold pose, through the host-in-the-loop run (hil.run_hil: the
C++ plant and the firmware node in one process over memq://, lockstep) with the firmware's
double and fixed builds (`./tools/mpic accuracy --arms N --closed-loop`).

    out = envelope_loop.sweep(arms=20, seed=0, duration_s=2.0)

Per case (docs/envelope.md, "Closed loop"):
  * the scenario: envelope.random_case(default_rng([seed, i]))'s arm, task points, targets,
    weight, d and rate, started at rest at q0 (where its targets hold the pose), with a step
    force from t = 0 on every task axis, uniform in +-F_max (N, N m; drawn by
    default_rng([seed, i, STEP_STREAM])), F_max = min(STEP_FORCE, DEFLECTION K) with the
    axis's stiffness K and DEFLECTION the point's reach times DEFLECTION_REACH (linear axes)
    or DEFLECTION_RAD (angular): the target's own static deflection F/K stays a small part of
    the workspace, and an axis without stiffness, whose target drifts without bound under a
    constant force, gets none; none on a polar end-effector either (the plants apply
    world-axis forces); the plant's RK4 sub-steps (substeps()) enough for its joint friction:
    a light link under viscous friction b is a stiff ODE, h b / lambda_min(M) at most
    RK4_FRICTION_STEP per sub-step h (at least SUBSTEPS, at most SUBSTEPS_MAX);
  * per build (double, fixed): the run, or why there is none (the configuration rejected, or
    the run stopped: the loop rejects states beyond its ranges once the arm diverges);
    bounded (metrics.bounded); the target criteria of a scenario file
    (metrics.generic_criteria: every controlled point follows its target impedance within
    REL_ERR_LIMIT of its peak over the criteria window); the safe-mode and saturation counters
    of the node's telemetry;
  * the fixed build's trajectory against the double build's (metrics.trajectory_agreement:
    every point's world axes within AGREEMENT_LIMIT of the double run's excursion).
The acceptance (docs/envelope.md, "Closed loop"): wherever the double build meets the criteria, the
fixed build meets them too and is within AGREEMENT_LIMIT of it.
"""
from __future__ import annotations

import dataclasses
import math
import re
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from . import envelope, hil, metrics, tasks

BUILDS = ("double", "fixed")
# The loop's state-rejection counters (telemetry_t): why a run stopped (docs/hil.md).
REJECTION_COUNTERS = ("rejected_decode", "rejected_size", "rejected_not_finite", "rejected_range",
                      "rejected_seq", "rejected_implausible")
STEP_FORCE = 2.0  # the largest step force on a task axis [N | N m]
DEFLECTION_REACH = 0.05  # the target's static deflection F/K on a linear axis, of the point's reach
DEFLECTION_RAD = 0.05  # on an angular axis [rad]
STEP_STREAM = 1  # the step forces' random stream: default_rng([seed, i, STEP_STREAM])
SUBSTEPS = 2  # plant RK4 sub-steps per control period, at least
SUBSTEPS_MAX = 1000  # the plant's largest (host_sim/plant/run_spec.cpp)
RK4_FRICTION_STEP = 1.0  # h b_k / lambda_min(M(q0)) per sub-step (RK4 is stable to 2.78 on the real axis)
DEFAULT_DURATION_S = 2.0  # the paper's criteria window
DEFAULT_ARMS = 20


def step_force_max(arm, target) -> list[float]:
    """Per task axis of a point target, the largest step force [N | N m] (module docstring):
    min(STEP_FORCE, K * deflection), 0 where the axis has no stiffness."""
    p = target.point
    reach = sum(l.length_m for l in arm.links[: p.link - 1]) + p.s_m
    K = np.diag(np.asarray(target.impedance.K, float))
    return [min(STEP_FORCE, float(k) * (DEFLECTION_RAD if ax == "phi" else DEFLECTION_REACH * reach))
            for ax, k in zip(p.axes, K)]


def substeps(case: envelope.Case) -> int:
    """The plant's RK4 sub-steps per control period for the case (module docstring)."""
    arm = case.scenario.arm
    b_max = max(arm.friction_Nms, default=0.0)
    lam = float(np.linalg.eigvalsh(arm.mass_matrix(np.asarray(case.scenario.q0)))[0])
    need = math.ceil(b_max / (case.rate_hz * lam * RK4_FRICTION_STEP)) if b_max > 0 else 0
    return int(min(SUBSTEPS_MAX, max(SUBSTEPS, need)))


def scenario(case: envelope.Case, seed: int):
    """The closed-loop scenario of an envelope case: its configuration (the weight included),
    at rest at q0, with step forces on every task axis."""
    sc, cfg = case.scenario, case.cfg
    rng = np.random.default_rng([seed, case.index, STEP_STREAM])
    F_e = tuple(float(u * f) for u, f in zip(rng.uniform(-1.0, 1.0, len(sc.F_e)),
                                             step_force_max(sc.arm, cfg.end_effector)))
    f_v = [f for vp in cfg.virtual_points for f in step_force_max(sc.arm, vp)]
    F_v = tuple(float(u * f) for u, f in zip(rng.uniform(-1.0, 1.0, len(sc.F_v)), f_v))
    if sc.end_effector.point.coords != tasks.CARTESIAN:
        # The plants apply forces in world axes: a polar end-effector gets none.
        F_e = (0.0,) * len(F_e)
    return dataclasses.replace(sc, F_e=F_e, F_v=F_v, W=cfg.W)


def build_run(sc, rate_hz: float, duration_s: float, scalar: str, work: Path,
              substeps: int = SUBSTEPS) -> dict:
    """One host-in-the-loop run of the scenario with a firmware build: what it showed (the
    module docstring's items; "error" the plant's last line if there is no run) and the
    sim.Run as "run"."""
    out: dict = {"scalar": scalar}
    try:
        run, info = hil.run_hil(sc, rate_hz, duration_s, substeps, work, transport="inproc",
                                scalar=scalar)
    except hil.HilError as exc:
        text = str(exc)
        out["error"] = text.strip().splitlines()[-1] if text.strip() else "failed"
        out["rejected"] = "rejected configuration" in text or "rejected the configuration" in text
        # Why the loop stopped answering: its state-rejection counters in the last telemetry.
        log = work / "run.lcmlog"
        tel = hil.last_telemetry(log) if log.is_file() else None
        out["stop_rules"] = {k[len("rejected_"):]: int(tel[k]) for k in REJECTION_COUNTERS
                             if tel and int(tel.get(k, 0) or 0) > 0}
        # The plant's own refusal: a command beyond its drives' torque bound (host_sim/plant).
        bad = re.search(r"\((?:\w+; )?(\d+) bad commands in the meantime\)", text)
        if bad and int(bad.group(1)) > 0:
            out["stop_rules"]["bad_command"] = int(bad.group(1))
        return out
    tel = info.get("telemetry") or {}
    out.update(run=run, rejected=False, bounded=bool(metrics.bounded(run).passed),
               diverged=bool(run.diverged),
               safe_mode_trips=int(tel.get("saturation_trips", 0) or 0) + int(tel.get("timeouts", 0) or 0),
               saturated_steps=int(tel.get("saturated_steps", 0) or 0),
               rejected_states=sum(int(tel.get(k, 0) or 0) for k in REJECTION_COUNTERS))
    crits = metrics.generic_criteria(run, metrics.axis_errors(run))
    out["criteria_passed"] = bool(out["bounded"] and all(c.passed for c in crits))
    out["worst_error_over_peak"] = max((float(c.value) for c in crits if math.isfinite(c.value)),
                                       default=float("nan"))
    return out


def run_case(args) -> dict:
    """One case (module docstring): its description and per build what the run showed."""
    i, seed, duration_s = args
    case = envelope.random_case(np.random.default_rng([seed, i]), i, states=1)
    sc = scenario(case, seed)
    out = case.describe()
    out["duration_s"] = duration_s
    out["substeps"] = substeps(case)
    runs = {}
    with tempfile.TemporaryDirectory(prefix=f"mpic-envelope-loop-{i}-") as tmp:
        for b in BUILDS:
            r = build_run(sc, case.rate_hz, duration_s, b, Path(tmp) / b, out["substeps"])
            runs[b] = r.pop("run", None)
            out[b] = r
    d, f = runs.get("double"), runs.get("fixed")
    if d is not None and f is not None:
        _, crit = metrics.trajectory_agreement(f, d, window_s=min(duration_s, metrics.CRITERIA_WINDOW_S),
                                               what="the double build")
        out["fixed_vs_double_over_peak"] = float(crit.value)
    else:
        out["fixed_vs_double_over_peak"] = float("inf")
    out["acceptance"] = acceptance(out["double"], out["fixed"], out["fixed_vs_double_over_peak"])
    return out


def acceptance(double: dict, fixed: dict, fixed_vs_double_over_peak: float) -> bool:
    """Where the double build's run meets the criteria, the fixed build's meets them too and is
    within AGREEMENT_LIMIT of it (elsewhere there is nothing to accept: True)."""
    if not double.get("criteria_passed", False):
        return True
    return bool(fixed.get("criteria_passed", False)
                and fixed_vs_double_over_peak < metrics.AGREEMENT_LIMIT)


def rejection_parameter(message: str) -> str:
    """The parameter the plant's rejection message names ("... rejected configuration seq 1:
    error 8 (out_of_range): <place>: <parameter> = <value> ..."): envelope.rejection_parameter
    of the same text in the C ABI's form ("out_of_range (code 8): ...")."""
    return envelope.rejection_parameter(re.sub(r"error (\d+) \((\w+)\)", r"\2 (code \1)", message))


def summarise(results: list[dict]) -> dict:
    """Counts over the cases: per build rejected, stopped, bounded, meeting the criteria; the
    cases where the double build meets them, and of those the fixed build's agreement."""
    s: dict = {"cases": len(results)}
    for b in BUILDS:
        rs = [r[b] for r in results]
        s[b] = {"rejected": sum(1 for r in rs if r.get("rejected")),
                "stopped": sum(1 for r in rs if "error" in r and not r.get("rejected")),
                "stopped_by_rule": dict(Counter(rule for r in rs if "error" in r and not r.get("rejected")
                                                for rule in r.get("stop_rules", {}))),
                "bounded": sum(1 for r in rs if r.get("bounded")),
                "criteria_passed": sum(1 for r in rs if r.get("criteria_passed")),
                "with_saturated_steps": sum(1 for r in rs if r.get("saturated_steps", 0) > 0)}
    good = [r for r in results if r["double"].get("criteria_passed")]
    s["double_meets_criteria"] = len(good)
    s["fixed_meets_them_too"] = sum(1 for r in good if r["fixed"].get("criteria_passed"))
    s["fixed_within_agreement"] = sum(1 for r in good if r["fixed_vs_double_over_peak"] < metrics.AGREEMENT_LIMIT)
    s["acceptance_failures"] = [r["case"] for r in results if not r["acceptance"]]
    s["fixed_rejections_by_parameter"] = dict(Counter(
        rejection_parameter(r["fixed"]["error"]) for r in results if r["fixed"].get("rejected")))
    return s


def sweep(arms: int = DEFAULT_ARMS, seed: int = 0, duration_s: float = DEFAULT_DURATION_S,
          jobs: int = 1, progress=None) -> dict:
    """Run `arms` cases; progress(done, arms, elapsed_s) after each (if given)."""
    from . import engines  # the process pool

    t0 = time.perf_counter()
    results = []
    for r in engines.pool_imap(run_case, [(i, seed, duration_s) for i in range(arms)], jobs):
        results.append(r)
        if progress is not None:
            progress(len(results), arms, time.perf_counter() - t0)
    results.sort(key=lambda r: r["case"])
    return {"arms": arms, "seed": seed, "duration_s": duration_s, "cases": results,
            "summary": summarise(results), "wall_time_s": time.perf_counter() - t0}
