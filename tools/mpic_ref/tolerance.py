"""The controller's tolerance to the link and the rate (`./tools/mpic tolerance`).

Closed-loop sweeps on the paper's scenarios through the one-process HIL run with the fault
link (hil.run_hil with faults: the plant on simulated periods, so every run is deterministic):

  * sensor latency: every state delivered 0..5 periods late (the link's state delay);
  * timing jitter: each command arriving uniformly within the first 0..100 % of its period
    (the plant holding the previous torque until then, to a tenth of the period at 1 kHz);
  * sample loss: 0..20 % of the states lost at random (seeded), the plant holding the last
    command in those periods;
  * control rate: 250 Hz .. 10 kHz (the plant's integrator step kept at most 0.1 ms);

each run judged by the scenario's criteria (metrics.criteria, the 2-s window) and by the 1 %-of-
peak criterion of every point with a target (the end-effector and the virtual end-points of
the approaches: error / peak response < 1 %, which fig11 and fig12's own criteria do not
include; where no point has a force response, as in fig12, the scenario's own accuracy
criteria stand in). A sweep's breaking point is its first value at which one of these fails.
The real-time runs of `bench --jitter` measure how much latency and jitter a host gives.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from . import hil, metrics, runio, scenarios, timing

SCENARIOS = ("fig7", "fig12")
LATENCY_PERIODS = (0, 1, 2, 3, 4, 5)
LOSS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)
JITTER = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0)
RATES_HZ = (250.0, 500.0, 1000.0, 2000.0, 4000.0, 10000.0)
DURATION_S = 2.0            # the criteria window
BASE_RATE_HZ = 1000.0
SEED = 1
# The sweeps' state timeout [periods]: long enough that random losses are tolerated as lost
# samples, so that the law's tolerance is measured rather than the timeout's (the fault matrix
# keeps the default, where a run of hil.TIMEOUT_PERIODS lost states enters safe mode by design).
TIMEOUT_PERIODS = 10
SWEEPS = {"latency_periods": LATENCY_PERIODS, "jitter": JITTER, "loss": LOSS, "rate_hz": RATES_HZ}
# The fault matrix (docs/timing.md): each fault of the link at these rates, on states and on
# commands, with the loop's default state timeout (hil.TIMEOUT_PERIODS).
MATRIX_FAULTS = ("loss", "duplicate", "reorder", "corrupt")
MATRIX_RATES = (0.01, 0.05, 0.2)
MATRIX_SCENARIO = "fig7"


def one_run(name: str, sweep: str, value: float, work: Path) -> dict:
    """One run of a sweep: its criteria (value, limit, passed) and the safe-mode entries."""
    sc = scenarios.get(name)
    rate = value if sweep == "rate_hz" else BASE_RATE_HZ
    faults = {"seed": SEED}
    if sweep == "latency_periods":
        faults["state"] = {"delay_periods": int(value)}
    elif sweep == "jitter":
        faults["command"] = {"jitter": float(value)}
    elif sweep == "loss":
        faults["state"] = {"loss": float(value)}
    run, info = hil.run_hil(sc, rate, DURATION_S, timing.substeps_for(rate), work, faults=faults,
                            timeout_periods=TIMEOUT_PERIODS)
    win = runio.window(run, DURATION_S)
    errs = metrics.axis_errors(win)
    crits = metrics.criteria(name, win, errs) + [metrics.bounded(run)]
    # The 1 %-of-peak criterion per point where it is defined (a point with a force response);
    # else (fig12: no force on its targets) the scenario's own accuracy criteria.
    one_pct = [c for c in metrics.generic_criteria(win, errs) if np.isfinite(c.value)]
    one_pct = one_pct or [c for c in crits if c.name != "bounded"]
    tel = info["telemetry"] or {}
    return {"scenario": name, "sweep": sweep, "value": value,
            "passed": all(c.passed for c in one_pct),
            "scenario_criteria_passed": all(c.passed for c in crits),
            "one_percent": [{"what": c.name, "value": float(c.value), "limit": float(c.limit),
                             "passed": bool(c.passed)} for c in one_pct],
            "criteria": [{"what": c.name, "value": float(c.value), "limit": float(c.limit),
                          "passed": bool(c.passed)} for c in crits],
            "timeouts": tel.get("timeouts"), "states_lost": info["fault_link"]["states"]["lost"]}


def matrix_run(fault: str, side: str, rate: float, work: Path) -> dict:
    """One cell of the fault matrix: what the loop and the plant did."""
    sc = scenarios.get(MATRIX_SCENARIO)
    try:
        run, info = hil.run_hil(sc, BASE_RATE_HZ, DURATION_S, timing.substeps_for(BASE_RATE_HZ), work,
                                faults={"seed": SEED, side: {fault: rate}})
    except hil.HilError as exc:  # the run stopped (the plant's arm blew up): that is the outcome
        return {"fault": fault, "side": side, "rate": rate, "failed": str(exc).splitlines()[-1]}
    win = runio.window(run, DURATION_S)
    one_pct = metrics.generic_criteria(win, metrics.axis_errors(win))
    tel, link, plant = info["telemetry"] or {}, info["fault_link"], info["plant"]
    faults = np.bitwise_or.reduce(hil.read_plant_csv(work / "hil" / "plant.csv", sc.arm.n)["faults"])
    return {"fault": fault, "side": side, "rate": rate,
            "affected": link["states" if side == "state" else "commands"][
                {"loss": "lost", "duplicate": "duplicated", "reorder": "reordered", "corrupt": "corrupted"}[fault]],
            "rejected": {k: tel.get(k) for k in ("rejected_decode", "rejected_size", "rejected_not_finite",
                                                 "rejected_range", "rejected_seq", "rejected_implausible") if tel.get(k)},
            "periods_without_fresh_command": plant.get("periods_without_fresh_command"),
            "plant_commands_bad": plant.get("commands_bad"), "timeouts": tel.get("timeouts"),
            "safe_mode": bool(faults & 1), "config_resends": plant.get("config_resends"),
            "firmware_max_abs_tau_Nm": link["firmware_max_abs_tau_Nm"],
            "firmware_not_finite": link["firmware_commands_not_finite"],
            "firmware_beyond_limit": link["firmware_commands_beyond_limit"],
            "worst_error_over_peak": max(c.value for c in one_pct),
            "criteria_passed": all(c.passed for c in one_pct)}


def matrix_table(cells: list[dict]) -> str:
    from . import report
    rows = [[c["side"], c["fault"], f"{c['rate']:g}", "run stopped: " + c["failed"]] + [""] * 9
            if "failed" in c else
            [c["side"], c["fault"], f"{c['rate']:g}", f"{c['affected']}",
             ", ".join(f"{k[9:]} {v}" for k, v in c["rejected"].items()) or "-",
             f"{c['periods_without_fresh_command']}", f"{c['plant_commands_bad']}", f"{c['timeouts']}",
             "yes" if c["safe_mode"] else "no", f"{c['firmware_max_abs_tau_Nm']:.2f}",
             f"{c['firmware_not_finite']}/{c['firmware_beyond_limit']}",
             f"{c['worst_error_over_peak'] * 100:.3g} %", "pass" if c["criteria_passed"] else "FAIL"]
            for c in cells]
    return report.table(rows, ["on", "fault", "rate", "messages hit", "firmware rejected", "no fresh cmd",
                               "plant rejected", "timeouts", "safe mode", "fw max|tau| [N m]",
                               "fw NaN/beyond", "worst error/peak", "1 % criterion"])


def breaking_point(runs: list[dict]):
    """The first swept value at which a 1 %-of-peak criterion fails (None: none fails)."""
    for r in sorted(runs, key=lambda r: r["value"]):
        if not r["passed"]:
            return r["value"]
    return None


def plot_sweep(runs: list[dict], name: str, sweep: str, path: Path) -> None:
    """Each 1 %-of-peak criterion's value over its limit against the swept value (pass below 1)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    runs = sorted(runs, key=lambda r: r["value"])
    xs = [r["value"] for r in runs]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    whats = [c["what"] for c in runs[0]["one_percent"]]
    for w in whats:
        ys = []
        for r in runs:
            c = next(c for c in r["one_percent"] if c["what"] == w)
            ys.append(max(c["value"] / c["limit"], 1e-6) if np.isfinite(c["value"]) else np.nan)
        ax.plot(xs, ys, "o-", label=w)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_yscale("log")
    if sweep == "rate_hz":
        ax.set_xscale("log")
    ax.set_xlabel({"latency_periods": "sensor latency [control periods]",
                   "jitter": "command arrival jitter [fraction of the period]",
                   "loss": "states lost [fraction]", "rate_hz": "control rate [Hz]"}[sweep])
    ax.set_ylabel("error / peak response, over 1 % (pass < 1)")
    bp = breaking_point(runs)
    ax.set_title(f"{name}: {sweep} sweep; breaking point: {bp if bp is not None else 'none in range'}",
                 fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run_sweeps(out_dir: Path, names=SCENARIOS, progress=print) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    res = {"duration_s": DURATION_S, "seed": SEED, "timeout_periods": TIMEOUT_PERIODS, "sweeps": []}
    for name in names:
        for sweep, values in SWEEPS.items():
            runs = []
            for v in values:
                progress(f"tolerance: {name}, {sweep} = {v:g} ...")
                runs.append(one_run(name, sweep, v, out_dir / "runs" / f"{name}_{sweep}_{v:g}"))
            png = out_dir / f"tolerance_{name}_{sweep}.png"
            plot_sweep(runs, name, sweep, png)
            res["sweeps"].append({"scenario": name, "sweep": sweep, "breaking_point": breaking_point(runs),
                                  "plot": str(png), "runs": runs})
    cells = []
    for side in ("state", "command"):
        for fault in MATRIX_FAULTS:
            for rate in MATRIX_RATES:
                progress(f"tolerance: fault matrix, {side} {fault} {rate:g} ...")
                cells.append(matrix_run(fault, side, rate, out_dir / "matrix" / f"{side}_{fault}_{rate:g}"))
    res["fault_matrix"] = {"scenario": MATRIX_SCENARIO, "timeout_periods": hil.TIMEOUT_PERIODS, "cells": cells}
    (out_dir / "tolerance.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def table(res: dict) -> str:
    from . import report
    rows = []
    for s in res["sweeps"]:
        cells = []
        scen = []
        for r in sorted(s["runs"], key=lambda r: r["value"]):
            worst = max((c["value"] / c["limit"] for c in r["one_percent"] if np.isfinite(c["value"])),
                        default=float("nan"))
            cells.append(f"{r['value']:g}:{worst:.2f}{'' if r['passed'] else '!'}")
            if not r["scenario_criteria_passed"]:
                scen.append(f"{r['value']:g}")
        bp = s["breaking_point"]
        rows.append([s["scenario"], s["sweep"], "none" if bp is None else f"{bp:g}", "  ".join(cells),
                     ", ".join(scen) or "none"])
    return report.table(rows, ["scenario", "sweep", "breaks at", "value: worst error/peak over 1 % (! fails)",
                               "scenario criteria fail at"])


def main(a) -> int:
    out = Path(a.out or "results/tolerance")
    try:
        res = run_sweeps(out, tuple(a.scenario or SCENARIOS),
                         progress=lambda s: print(s, file=sys.stderr, flush=True))
    except hil.HilError as exc:
        print(f"tolerance: {exc}", file=sys.stderr)
        return 2
    print(f"Closed-loop tolerance, {DURATION_S:g} s per run through the fault link (simulated "
          f"periods, seed {SEED}; a {TIMEOUT_PERIODS}-period state timeout):")
    print(table(res))
    print(f"\nThe fault matrix: {MATRIX_SCENARIO}, {DURATION_S:g} s at {BASE_RATE_HZ:g} Hz, each fault alone on "
          f"the states or the commands, state timeout {hil.TIMEOUT_PERIODS} periods:")
    print(matrix_table(res["fault_matrix"]["cells"]))
    print(f"wrote {out / 'tolerance.json'} and the plots tolerance_*.png in {out}")
    return 0
