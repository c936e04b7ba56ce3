"""Command line of the engines: `./tools/mpic sim|demo|probe|accuracy ...`.

  sim  --scenario NAME --engine reference|firmware --out DIR [--scalar S] [--rate HZ] [--duration S]
       one scenario; writes DIR/trajectory.csv, target.csv, summary.json and PNG plots.
  demo [--out DIR] [--rate HZ] [--jobs N]
       every scenario for 10 s (boundedness), criteria on the paper's 2-s window, a printed
       table, results/<scenario>/ with files and plots, and results/report.md.
  probe --scenario NAME --engine reference|firmware --states IN.csv --out OUT.csv [--time T]
       the controller's torque at every state of IN.csv, written to OUT.csv.
  accuracy [--scenario NAME ...] [--states N] [--seed S] [--out FILE.json]
       torque agreement of the firmware builds with the float64 reference (mpic_ref/accuracy.py).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import accuracy, commands, firmware, hil, metrics, runio, scenarios, sim
from .controller import Controller

SCALARS = ("fixed", "float", "double")  # builds of the firmware controller (mpic_ctl.h)
DEFAULT_SCALAR = "fixed"
REPO = Path(__file__).resolve().parents[2]
DEFAULT_RESULTS = REPO / "results"
# Scenarios whose criteria compare against another scenario's run.
BASELINES = {"fig9": "fig5", "fig12": "fig11"}


def _positive(kind):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return v

    return parse


def _run(args):
    """One closed-loop run: (name, run, wall seconds, firmware status per step or None)."""
    name, rate_hz, duration_s, substeps, engine, scalar = (tuple(args) + ("reference", None))[:6]
    t0 = time.perf_counter()
    sc = scenarios.get(name)
    statuses = None
    control = None
    if engine == "firmware":
        statuses = []
        fw = firmware.FirmwareController(sc, rate_hz, scalar or DEFAULT_SCALAR)
        control = fw.control_fn(statuses)
    run = sim.simulate(sc, rate_hz=rate_hz, duration_s=duration_s, substeps=substeps, control=control)
    return name, run, time.perf_counter() - t0, statuses


def _map(fn, tasks, jobs):
    if jobs <= 1 or len(tasks) == 1:
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as ex:
        return list(ex.map(fn, tasks))


def run_all(names, rate_hz, duration_s, substeps, jobs):
    """{name: (run, wall seconds)} for the scenarios (reference engine), in parallel processes."""
    results = _map(_run, [(n, rate_hz, duration_s, substeps) for n in names], jobs)
    return {n: (r, dt) for n, r, dt, _ in results}


def judge(name, run_full, runs_window):
    """(window run, axis errors, criteria incl. boundedness of the full run)."""
    run = runs_window[name]
    errs = metrics.axis_errors(run)
    base = {}
    if name == "fig9":
        base["baseline_fig5"] = runs_window.get("fig5")
    if name == "fig12":
        base["baseline_fig11"] = runs_window.get("fig11")
    crits = metrics.criteria(name, run, errs, **base)
    crits.append(metrics.bounded(run_full))
    return run, errs, crits


def _error(msg: str, code: int = 2) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def cmd_sim(a) -> int:
    if a.scalar is not None and a.engine not in ("firmware", "hil"):
        return _error("--scalar applies to --engine firmware and hil only")
    if (a.mode is not None or a.transport is not None or a.timeout_periods is not None) \
            and a.engine != "hil":
        return _error("--mode, --transport and --timeout-periods apply to --engine hil only")
    if a.engine == "firmware":
        return cmd_sim_firmware(a)
    if a.engine == "hil":
        return cmd_sim_hil(a)
    sc = scenarios.get(a.scenario)
    duration = a.duration if a.duration is not None else sc.duration_s
    names = [a.scenario] + ([BASELINES[a.scenario]] if a.scenario in BASELINES else [])
    res = run_all(names, a.rate, duration, a.substeps, jobs=min(a.jobs, len(names)))
    window = min(duration, scenarios.CRITERIA_WINDOW_S)
    runs_w = {n: runio.window(r, window) for n, (r, _) in res.items()}
    run_full, wall = res[a.scenario]
    _, errs, crits = judge(a.scenario, run_full, runs_w)
    summ = runio.write_run(run_full, Path(a.out), "reference", crits,
                           extra={"criteria_window_s": window, "wall_time_s": wall},
                           plots=not a.no_plots)
    print(f"{sc.name}: {sc.title}")
    for c in crits:
        print(f"  {'PASS' if c.passed else 'FAIL'}  {c.name}: {c.text}")
    print(f"wrote {a.out}/trajectory.csv, target.csv, summary.json{'' if a.no_plots else ', plots'} "
          f"({run_full.t.size} rows, {wall:.1f} s)")
    return 0 if summ["passed"] else 1


def cmd_sim_firmware(a) -> int:
    """sim with the firmware controller in the loop: the reference's criteria on the firmware
    run (baselines run with the firmware too), and its agreement with the reference run."""
    scalar = a.scalar or DEFAULT_SCALAR
    try:
        firmware.load_library()
    except firmware.FirmwareLibraryError as exc:
        return _error(str(exc))
    sc = scenarios.get(a.scenario)
    duration = a.duration if a.duration is not None else sc.duration_s
    names = [a.scenario] + ([BASELINES[a.scenario]] if a.scenario in BASELINES else [])
    tasks = [(n, a.rate, duration, a.substeps, "firmware", scalar) for n in names]
    window = min(duration, scenarios.CRITERIA_WINDOW_S)
    tasks.append((a.scenario, a.rate, window, a.substeps, "reference", None))  # for the agreement
    try:
        results = _map(_run, tasks, a.jobs)
    except (ValueError, firmware.FirmwareLibraryError) as exc:
        return _error(str(exc))
    fw = {n: (r, wall, st) for n, r, wall, st in results[:-1]}
    ref_run = results[-1][1]
    runs_w = {n: runio.window(r, window) for n, (r, _, _) in fw.items()}
    run_full, wall, statuses = fw[a.scenario]
    _, errs, crits = judge(a.scenario, run_full, runs_w)
    rows, agree = metrics.trajectory_agreement(run_full, ref_run, window)
    crits.append(agree)
    counts = firmware.status_counts(statuses)
    summ = runio.write_run(run_full, Path(a.out), "firmware", crits, plots=not a.no_plots,
                           extra={"criteria_window_s": window, "wall_time_s": wall, "scalar": scalar,
                                  "firmware_status_counts": counts, "reference_agreement": rows})
    print(f"{sc.name}: {sc.title} (firmware, {scalar})")
    for c in crits:
        print(f"  {'PASS' if c.passed else 'FAIL'}  {c.name}: {c.text}")
    flagged = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
    print(f"firmware status over {len(statuses)} steps: {flagged or 'no bit set'}")
    print(f"wrote {a.out}/trajectory.csv, target.csv, summary.json{'' if a.no_plots else ', plots'} "
          f"({run_full.t.size} rows, {wall:.1f} s)")
    return 0 if summ["passed"] else 1


# ---------------------------------------------------------------------------------- hil
def _firmware_run(args):
    """The firmware-engine run a HIL run is compared with: (name, run)."""
    name, rate_hz, duration_s, substeps, scalar = args
    return name, _run((name, rate_hz, duration_s, substeps, "firmware", scalar))[1]


def hil_runs(names, rate_hz, duration_s, substeps, out_dirs, mode, transport, scalar, jobs,
             timeout_periods=hil.TIMEOUT_PERIODS):
    """HIL runs of the scenarios (one after the other: each is two busy processes), and the
    firmware-engine runs of the criteria window they are compared with (in parallel processes,
    started first). Returns {name: (run, wall s, info)}, {name: firmware run}."""
    window = min(duration_s, scenarios.CRITERIA_WINDOW_S)
    refs_tasks = [(n, rate_hz, window, substeps, scalar) for n in names]
    with ProcessPoolExecutor(max_workers=max(1, min(jobs, len(names)))) as ex:
        futs = ex.map(_firmware_run, refs_tasks)
        res = {}
        for n in names:
            t0 = time.perf_counter()
            run, info = hil.run_hil(scenarios.get(n), rate_hz, duration_s, substeps, out_dirs[n],
                                    mode=mode, transport=transport, scalar=scalar,
                                    timeout_periods=timeout_periods)
            res[n] = (run, time.perf_counter() - t0, info)
        refs = dict(futs)
    return res, refs


def _hil_extra(info, window, wall):
    tel = info.get("telemetry") or {}
    keep = ("utime", "mode", "faults", "steps", "overruns", "rejected_decode", "rejected_size",
            "rejected_not_finite", "rejected_range", "rejected_seq", "timeouts", "saturated_steps",
            "torque_limit_steps", "slew_limit_steps", "near_singular_steps", "configs_accepted",
            "configs_rejected", "compute_mean_ns", "compute_max_ns", "channels")
    return {"criteria_window_s": window, "wall_time_s": wall, "transport": info["transport"],
            "lcm_url": info["lcm_url"], "hil_mode": info["mode"], "scalar": info["scalar"],
            "plant": info["plant"], "firmware_telemetry": {k: tel[k] for k in keep if k in tel},
            "command_status_or": info["status_or"], "command_faults_or": info["faults_or"],
            "lcm_log": info["files"]["log"]}


def judge_hil(name, res, refs, window):
    """Criteria of a HIL run: the reference's (baseline runs via HIL too), boundedness, and the
    agreement with the firmware-engine run."""
    runs_w = {n: runio.window(r, window) for n, (r, _, _) in res.items()}
    run_full = res[name][0]
    run, errs, crits = judge(name, run_full, runs_w)
    rows, agree = metrics.trajectory_agreement(run_full, refs[name], window,
                                               what="the firmware-engine run")
    crits.append(agree)
    return run, errs, crits, rows


def cmd_sim_hil(a) -> int:
    """sim through host-in-the-loop: the plant process and the firmware process over LCM."""
    scalar = a.scalar or DEFAULT_SCALAR
    mode = a.mode or "lockstep"
    transport = a.transport or "auto"
    sc = scenarios.get(a.scenario)
    duration = a.duration if a.duration is not None else sc.duration_s
    window = min(duration, scenarios.CRITERIA_WINDOW_S)
    names = [a.scenario] + ([BASELINES[a.scenario]] if a.scenario in BASELINES else [])
    out = Path(a.out)
    dirs = {n: out if n == a.scenario else out / "hil" / f"baseline_{n}" for n in names}
    try:
        res, refs = hil_runs(names, a.rate, duration, a.substeps, dirs, mode, transport, scalar, a.jobs,
                             a.timeout_periods or hil.TIMEOUT_PERIODS)
    except (hil.HilError, ValueError, firmware.FirmwareLibraryError) as exc:
        return _error(str(exc))
    run_full, wall, info = res[a.scenario]
    _, errs, crits, rows = judge_hil(a.scenario, res, refs, window)
    if mode == "realtime":
        # A real-time run is judged on the criteria, not on agreement: missed periods change it.
        crits = [c for c in crits if not c.name.startswith("agreement")]
    extra = _hil_extra(info, window, wall)
    extra["firmware_engine_agreement"] = rows
    summ = runio.write_run(run_full, out, "hil", crits, plots=not a.no_plots, extra=extra)
    p = info["plant"]
    print(f"{sc.name}: {sc.title} (HIL, {mode}, {info['transport']} on {info['lcm_url']}, {scalar})")
    for c in crits:
        print(f"  {'PASS' if c.passed else 'FAIL'}  {c.name}: {c.text}")
    lat = p.get("latency_ns", {})
    print(f"plant: {p.get('steps', 0)} states, {p.get('steps_per_s', 0):.0f} steps/s, command "
          f"round trip p50 {lat.get('p50', -1) / 1e3:.1f} us, p99 {lat.get('p99', -1) / 1e3:.1f} us, "
          f"max {lat.get('max', -1) / 1e3:.1f} us")
    tel = extra["firmware_telemetry"]
    rejected = sum(int(tel.get(k, 0)) for k in ("rejected_decode", "rejected_size",
                                                 "rejected_not_finite", "rejected_range", "rejected_seq"))
    print(f"firmware (its last logged telemetry, t = {int(tel.get('utime', 0)) / 1e6:g} s): "
          f"{tel.get('steps', '?')} steps, {rejected} states rejected, "
          f"{tel.get('timeouts', '?')} timeouts, faults 0x{int(tel.get('faults', 0)):x}")
    print(f"wrote {out}/trajectory.csv, target.csv, summary.json, run.lcmlog"
          f"{'' if a.no_plots else ', plots'} ({run_full.t.size} rows, {wall:.1f} s)")
    return 0 if summ["passed"] else 1


# ---------------------------------------------------------------------------------- bench
BENCH_SCENARIOS = ("fig7", "fig12")  # 6 joints + 1 VP (the target's bar case); 3 joints, polar


def _pct(x, p):
    return float(np.percentile(x, p)) if len(x) else float("nan")


def cmd_bench(a) -> int:
    """Wall-clock benchmarks of the host (not asserted by any test, DEVELOPERS.md rule 6): HIL
    lockstep throughput and command round-trip latency, the host controller step's compute
    time, and with --realtime the firmware loop's period jitter on the wall clock."""
    transports = ["netns", "inproc"] if hil.can_make_netns() else ["inproc"]
    rows, results = [], []
    out = Path(a.out) if a.out else None
    with tempfile.TemporaryDirectory(prefix="mpic-bench-") as tmp:
        for name in a.scenario or BENCH_SCENARIOS:
            sc = scenarios.get(name)
            for tr in transports:
                try:
                    run, info = hil.run_hil(sc, a.rate, a.duration, a.substeps, Path(tmp) / f"{name}-{tr}",
                                            mode="lockstep", transport=tr)
                    cols = hil.read_plant_csv(Path(tmp) / f"{name}-{tr}" / "hil" / "plant.csv", sc.arm.n)
                except hil.HilError as exc:
                    return _error(str(exc))
                p = info["plant"]
                lat = np.asarray(cols["latency_ns"], float)
                lat = lat[lat >= 0] / 1e3
                comp = np.asarray(cols["compute_ns"], float) / 1e3
                r = {"scenario": name, "joints": sc.arm.n, "virtual_points": len(sc.virtual_points),
                     "mode": "lockstep", "transport": tr, "lcm_url": info["lcm_url"],
                     "steps": int(p["steps"]), "wall_s": p["wall_s"], "steps_per_s": p["steps_per_s"],
                     "latency_us": {"p50": _pct(lat, 50), "p99": _pct(lat, 99), "max": float(lat.max())},
                     "compute_us": {"p50": _pct(comp, 50), "p99": _pct(comp, 99), "max": float(comp.max())}}
                results.append(r)
                rows.append([name, f"{sc.arm.n}/{len(sc.virtual_points)}", tr, f"{r['steps']}",
                             f"{r['steps_per_s']:,.0f}", f"{r['latency_us']['p50']:.1f}",
                             f"{r['latency_us']['p99']:.1f}", f"{r['latency_us']['max']:.1f}",
                             f"{r['compute_us']['p50']:.1f}", f"{r['compute_us']['p99']:.1f}"])
        print(f"HIL lockstep, {a.duration:g} s at {a.rate:g} Hz per run (goal: >= 20,000 steps/s):")
        print(_table(rows, ["scenario", "N/NV", "transport", "steps", "steps/s", "rtt p50 [us]",
                            "rtt p99 [us]", "rtt max [us]", "step p50 [us]", "step p99 [us]"]))
        print("rtt: plant publishes state k -> receives its command (steady clock); step: the "
              "firmware's validate + control step + limits on this host (fixed point).")
        if a.realtime:
            if "netns" not in transports:
                return _error("--realtime needs a private network namespace (root)")
            rt_rows = []
            for name in a.scenario or BENCH_SCENARIOS:
                sc = scenarios.get(name)
                try:
                    run, info = hil.run_hil(sc, a.rate, a.duration, a.substeps, Path(tmp) / f"{name}-rt",
                                            mode="realtime", transport="netns",
                                            timeout_periods=a.timeout_periods)
                except hil.HilError as exc:
                    return _error(str(exc))
                tel, p = info["telemetry"] or {}, info["plant"]
                r = {"scenario": name, "mode": "realtime", "transport": "netns", "steps": p.get("steps"),
                     "periods_without_fresh_command": p.get("periods_without_fresh_command"),
                     "firmware_overruns": tel.get("overruns"), "firmware_timeouts": tel.get("timeouts"),
                     "firmware_period_us_last_window": {k: tel.get(f"period_{k}_us") for k in
                                                        ("mean", "min", "max", "std")}}
                results.append(r)
                w = r["firmware_period_us_last_window"]
                rt_rows.append([name, f"{p.get('steps')}", f"{p.get('periods_without_fresh_command')}",
                                f"{tel.get('overruns')}", f"{tel.get('timeouts')}", f"{w['mean']:.1f}", f"{w['std']:.2f}",
                                f"{w['min']:.1f}", f"{w['max']:.1f}"])
            print(f"\nReal time, {a.duration:g} s at {a.rate:g} Hz (two processes, wall clock):")
            print(_table(rt_rows, ["scenario", "states", "without fresh command", "fw overruns", "timeouts",
                                   "period mean [us]", "std [us]", "min [us]", "max [us]"]))
            print("period: the firmware loop's tick-to-tick interval over its last telemetry window.")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"rate_hz": a.rate, "duration_s": a.duration, "runs": results},
                                  indent=2) + "\n")
        print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------------------------- probe
class ProbeInputError(Exception):
    """Bad probe input: the message is for the user (exit 2)."""


def force_axes(point) -> tuple[str, ...]:
    """Column suffixes of a point's force: x, y (and phi if l = 3), also for polar points."""
    return ("x", "y", "phi")[: point.dim]


def probe_columns(sc: scenarios.Scenario) -> list[str]:
    n = sc.arm.n
    cols = [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)]
    cols += [f"fe_{a}" for a in force_axes(sc.end_effector.point)]
    for j, vp in enumerate(sc.virtual_points, start=1):
        cols += [f"fv{j}_{a}" for a in force_axes(vp.point)]
    return cols


def read_probe_states(path: Path, sc: scenarios.Scenario) -> np.ndarray:
    """(rows, columns in probe_columns order) from IN.csv; ProbeInputError on any problem."""
    want = probe_columns(sc)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ProbeInputError(f"cannot read {path}: {exc}") from None
    if not rows:
        raise ProbeInputError(f"{path} is empty: it needs a header row ({','.join(want)})")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in want if c not in header]
    extra = [h for h in header if h not in want]
    dup = sorted({h for h in header if header.count(h) > 1})
    if missing or extra or dup:
        parts = ([f"missing column(s) {', '.join(missing)}"] if missing else []) + \
                ([f"unexpected column(s) {', '.join(extra)}"] if extra else []) + \
                ([f"duplicate column(s) {', '.join(dup)}"] if dup else [])
        raise ProbeInputError(f"{path}: {'; '.join(parts)}; scenario {sc.name} takes the "
                              f"{len(want)} columns {','.join(want)}")
    order = [header.index(c) for c in want]
    data = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue  # blank line
        if len(row) != len(header):
            raise ProbeInputError(f"{path}, line {line}: {len(row)} values, the header has "
                                  f"{len(header)} columns")
        vals = []
        for i in order:
            text = row[i].strip()
            try:
                v = float(text)
            except ValueError:
                raise ProbeInputError(f"{path}, line {line}, column {header[i]}: not a number: "
                                      f"{row[i]!r}") from None
            if not math.isfinite(v):
                raise ProbeInputError(f"{path}, line {line}, column {header[i]}: not finite: "
                                      f"{row[i]!r}")
            vals.append(v)
        data.append(vals)
    if not data:
        raise ProbeInputError(f"{path}: no data rows after the header")
    return np.array(data, float)


def write_csv_atomic(path: Path, header: list[str], rows) -> None:
    """Write a CSV via a temporary file in the same directory and rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for r in rows:
                w.writerow([repr(float(x)) for x in r])
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def probe_torques(sc: scenarios.Scenario, engine: str, scalar: str, t: float, data: np.ndarray,
                  rate_hz: float = sim.DEFAULT_RATE_HZ):
    """(TAU (rows, N), status per row or None) of the engine's controller at every state."""
    n = sc.arm.n
    de = sc.end_effector.point.dim
    Q, QD, FE, FV = data[:, :n], data[:, n:2 * n], data[:, 2 * n:2 * n + de], data[:, 2 * n + de:]
    if engine == "reference":
        c = Controller(sc.arm, sc.controller_config(rate_hz), np.asarray(sc.q0))
        out = []
        for k in range(data.shape[0]):
            try:
                out.append(c.evaluate(t, Q[k], QD[k], FE[k], FV[k]))
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise ProbeInputError(f"data row {k + 1}: the reference controller cannot "
                                      f"evaluate it: {exc}") from None
        return np.array(out), None
    with firmware.FirmwareController(sc, rate_hz, scalar) as fw:
        TAU, status = fw.evaluate_many(t, Q, QD, FE, FV)
    bad = np.flatnonzero(status & firmware.STATUS_NO_TORQUE)
    if bad.size:
        names = firmware.status_names(int(np.bitwise_or.reduce(status[bad])))
        raise ProbeInputError(f"the firmware ({scalar}) rejected {bad.size} state(s) "
                              f"({', '.join(names)}), first at data row {bad[0] + 1}")
    return TAU, status


def cmd_probe(a) -> int:
    if a.scalar is not None and a.engine != "firmware":
        return _error("--scalar applies to --engine firmware only")
    scalar = a.scalar or DEFAULT_SCALAR
    sc = scenarios.get(a.scenario)
    out = Path(a.out)
    try:
        data = read_probe_states(Path(a.states), sc)
        TAU, status = probe_torques(sc, a.engine, scalar, a.time, data)
        write_csv_atomic(out, [f"tau{i}" for i in range(1, sc.arm.n + 1)], TAU)
    except (ProbeInputError, firmware.FirmwareLibraryError, ValueError) as exc:
        return _error(str(exc))  # bad input, no library, a configuration the firmware rejects
    except OSError as exc:
        return _error(f"cannot write {out}: {exc}")
    what = f"firmware ({scalar})" if a.engine == "firmware" else "reference (float64)"
    print(f"{sc.name}: {what} at t = {a.time:g} s, {TAU.shape[0]} states -> {out}")
    if status is not None:
        counts = firmware.status_counts(status)
        flagged = ", ".join(f"{k} {v}" for k, v in counts.items() if v)
        print(f"firmware status: {flagged or 'no bit set'}")
    return 0


# ---------------------------------------------------------------------------------- accuracy
def _accuracy_task(args):
    return accuracy.scenario_accuracy(*args)


def _db(x: float) -> str:
    return "inf" if x == math.inf else f"{x:.1f}"


def cmd_accuracy(a) -> int:
    names = list(dict.fromkeys(a.scenario or scenarios.SCENARIOS))
    try:
        firmware.load_library()
    except firmware.FirmwareLibraryError as exc:
        return _error(str(exc))
    print(f"accuracy: {len(names)} scenario(s) x {a.states} states (seed {a.seed}), firmware "
          f"builds {', '.join(accuracy.BUILDS)} vs the float64 reference, {a.jobs} processes ...",
          flush=True)
    t0 = time.perf_counter()
    try:
        results = _map(_accuracy_task, [(n, a.states, a.seed) for n in names], a.jobs)
    except (ValueError, RuntimeError) as exc:
        return _error(str(exc))
    rows, ok = [], True
    for r in results:
        for b, v in r["builds"].items():
            ok &= v["passed"]
            bar = "-" if v["bar_db"] is None else f">= {v['bar_db']:g}"
            rows.append([r["scenario"], b, f"{r['states']} (+{r['excluded_states']} out)", _db(v["snr_db"]),
                         _db(v["snr_vs_exact_state_db"]),
                         "-" if v["input_rounding_snr_db"] is None else _db(v["input_rounding_snr_db"]),
                         f"{v['max_abs_dtau_Nm']:.3g}",
                         f"{v['max_abs_dtau_over_rms']:.3g}", v["flagged_states"], bar,
                         "PASS" if v["bar_db"] is not None and v["passed"]
                         else ("FAIL" if not v["passed"] else "info")])
    print(_table(rows, ["scenario", "build", "states", "SNR [dB]", "vs exact state [dB]",
                        "input rounding [dB]", "max|dtau| [Nm]",
                        "max|dtau|/rms(tau_ref)", "NEAR_SINGULAR|SATURATED", "bar [dB]", "result"]))
    print(f"States flagged SATURATED (the output left a fixed-point format: bounded, not exact) are "
          f"left out of the SNR and max|dtau|; the bar allows at most "
          f"{accuracy.MAX_SATURATED_FRACTION:g} of the states.")
    goals = ", ".join(f"{b} {g:g} dB" for b, g in accuracy.GOALS_DB.items())
    print("SNR: against the float64 reference at the state as the build receives it (float: "
          "inputs rounded to float32; fixed: the exact state); 'vs exact state' always against "
          "the exact state; 'input rounding': the reference itself at the float32-rounded state.")
    print(f"\n{'all bars PASS' if ok else 'some bars FAIL'} (goal: {goals}); "
          f"{time.perf_counter() - t0:.0f} s")
    if a.out:
        out = Path(a.out)
        doc = {"states_per_scenario": a.states, "seed": a.seed, "bars_db": accuracy.BARS_DB,
               "goals_db": accuracy.GOALS_DB, "passed": ok, "scenarios": results}
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(_json(doc), indent=2) + "\n")
        print(f"wrote {out}")
    return 0 if ok else 1


def _json(x):
    """JSON-ready: arrays to lists, +-inf SNR to the strings "inf" / "-inf", NaN to null."""
    if isinstance(x, dict):
        return {k: _json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json(x.tolist())
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return None if math.isnan(x) else x
    return x


def _table(rows, header):
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths))
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def _err_cell(errs, point):
    vals = [e for e in errs if e["point"] == point]
    if not vals:
        return "-"
    parts = []
    for e in vals:
        if e["error_over_peak"] == e["error_over_peak"]:  # not NaN
            parts.append(f"{e['axis']} {e['error_over_peak']:.1e}")
        else:
            unit = "mm" if e["axis"] in ("x", "y", "r") else "mrad"
            parts.append(f"{e['axis']} {e['max_abs_deviation'] * 1e3:.3g}{unit}")
    return ", ".join(parts)


def _finite(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return v


PROBE_HELP = """\
Evaluate the controller of a scenario's configuration (1 kHz, desired pose = the scenario's
start pose q0, the circle's quintic trajectory at --time) at every row of IN.csv and write
the joint torques to OUT.csv. Each row is evaluated on its own (no memory: the firmware's
mpic_ctl_evaluate_many, the reference's Controller.evaluate).

IN.csv: a header row naming the columns (any order, no other columns), then one state a row:
  q1..qN [rad], qd1..qdN [rad/s],
  fe_x, fe_y, fe_phi          end-effector force, in its task axes,
  fv{j}_x, fv{j}_y, fv{j}_phi per virtual end-point j = 1.. (its task axes),
with the _phi columns omitted on l = 2 points (fig11, fig12). Six-joint scenarios
(fig5..fig9): q1..q6, qd1..qd6, fe_x, fe_y, fe_phi, fv1_x, fv1_y, fv1_phi [N, N, N m].
Circle (fig11, fig12): q1..q3, qd1..qd3, fe_x, fe_y, fv1_x, fv1_y.
The end-effector of the circle is a polar point (phi, r about the centre): its force
columns keep the names fe_x, fe_y but hold the force in its task axes, as the controller
takes it (controller.Controller.evaluate's F_e, mpic_ctl_sample.f_e): fe_x = F_phi [N m]
(the moment about the centre), fe_y = F_r [N] (radial). No world-to-polar conversion is
made. (The closed-loop sim has world-frame plant forces and therefore refuses a non-zero
force on a polar end-effector: sim.external_joint_torque.)

OUT.csv: header tau1..tauN, one row per state, Python repr floats [N m]. It is written to
a temporary file and renamed: on an error no OUT.csv (nor a partial one) is left.

Exit status: 0 written; 2 bad arguments or input (missing, extra or duplicate column, a row
with the wrong number of values, a non-number, NaN or Inf), no firmware library, or a state
the engine cannot evaluate (firmware status BAD_SAMPLE).
The firmware engine runs the C++ library (build/host/host/ctl_abi/libmpic_ctl.so, or
$MPIC_CTL_LIB); `./tools/mpic probe --engine firmware` builds it first. It prints the number
of states per firmware status bit (NEAR_SINGULAR, SATURATED, ...)."""

_A = accuracy
ACCURACY_HELP = f"""\
Torque agreement of the firmware controller builds (fixed, float; double for information)
with the float64 reference, per scenario (default: all seven), over --states N states.

States: the reference closed loop of the scenario (2 s at 1 kHz) gives the trajectory; one
state in {_A.BASE_FRACTION} is a trajectory state (evenly spaced in time, with the scenario's forces),
the others perturb them at their time t:
  q + U(-{_A.Q_PERTURB_RAD:g}, {_A.Q_PERTURB_RAD:g}) rad, qd + U(-{_A.QD_PERTURB_RADPS:g}, {_A.QD_PERTURB_RADPS:g}) rad/s, each force axis = the scenario's + U(-{_A.F_PERTURB:g}, {_A.F_PERTURB:g})
(N, N m; the circle's polar end-effector in its (phi, r) axes), drawn by numpy's
default_rng([seed, scenario index]); a perturbed state whose polar end-effector comes
within {_A.POLAR_MIN_R_FRAC:g} x its base state's radius of the centre is drawn again.

Printed per scenario and build, over all states and joints: SNR [dB] = 10 log10(sum
tau_ref^2 / sum (tau_fw - tau_ref)^2), max |dtau| [N m], max |dtau| / rms(tau_ref), and the
number of states whose firmware status had NEAR_SINGULAR or SATURATED.
Bars: fixed >= {_A.BARS_DB['fixed']:g} dB (goal {_A.GOALS_DB['fixed']:g} dB), float >= {_A.BARS_DB['float']:g} dB.
--out FILE.json also gets every number, the status counts and each build's worst state.
Exit status: 0 all bars pass, 1 a bar fails, 2 bad arguments or no firmware library."""


def cmd_demo(a) -> int:
    """Every scenario (10 s for boundedness, criteria on the first 2 s), a table, results/.
    --engine hil (default): through host-in-the-loop in lockstep, each run also compared with
    the firmware-engine run; --engine reference: the float64 engine alone."""
    out = Path(a.out)
    names = list(scenarios.SCENARIOS)
    window = min(a.duration, scenarios.CRITERIA_WINDOW_S)
    t0 = time.perf_counter()
    if a.engine == "hil":
        print(f"HIL, lockstep: {len(names)} scenarios x {a.duration:g} s at {a.rate:g} Hz (criteria "
              f"on the first {window:g} s), each also against its firmware-engine run ...", flush=True)
        try:
            res, refs = hil_runs(names, a.rate, a.duration, a.substeps, {n: out / n for n in names},
                                 "lockstep", a.transport, DEFAULT_SCALAR, a.jobs)
        except (hil.HilError, ValueError, firmware.FirmwareLibraryError) as exc:
            return _error(str(exc))
    else:
        print(f"reference engine: {len(names)} scenarios x {a.duration:g} s at {a.rate:g} Hz "
              f"(criteria on the first {window:g} s), {a.jobs} processes ...", flush=True)
        res = {n: (r, wall, None) for n, (r, wall) in
               run_all(names, a.rate, a.duration, a.substeps, a.jobs).items()}
    runs_w = {n: runio.window(r, window) for n, (r, _, _) in res.items()}
    rows, crit_rows, all_ok, transports = [], [], True, set()
    for n in names:
        run_full, wall, info = res[n]
        extra = {"criteria_window_s": window, "bounded_run_s": float(run_full.t[-1]), "wall_time_s": wall}
        if info is None:
            run, errs, crits = judge(n, run_full, runs_w)
            rate = run_full.t.size / wall
        else:
            run, errs, crits, agree_rows = judge_hil(n, res, refs, window)
            extra.update(_hil_extra(info, window, wall), firmware_engine_agreement=agree_rows)
            rate = info["plant"].get("steps_per_s", float("nan"))
            transports.add(f"{info['transport']} ({info['lcm_url']})")
        summ = runio.write_run(run, out / n, a.engine, crits, plots=not a.no_plots, extra=extra)
        ok = summ["passed"]
        all_ok &= ok
        sc = scenarios.get(n)
        rows.append([n, sc.law, _err_cell(errs, "xe"), _err_cell(errs, "xv1"), "PASS" if ok else "FAIL",
                     f"{rate:.0f}"])
        crit_rows += [[n, c.name, c.text, "PASS" if c.passed else "FAIL"] for c in crits]
    header = ["scenario", "law", "end-effector max error / peak", "virtual end-point max error / peak",
              "result", "steps/s"]
    t1 = _table(rows, header)
    t2 = _table(crit_rows, ["scenario", "criterion", "measured", "result"])
    print(t1 + "\n\n" + t2)
    note = ("Errors are max |deviation - analytic target| / peak |target| per axis over the first "
            f"{window:g} s; where the target deviation is zero (the circle) "
            "or the axis is free, the max |deviation| is shown instead.")
    if a.engine == "hil":
        how = (f"host-in-the-loop in lockstep: the plant process (host_sim/plant, RK4 with "
               f"{a.substeps} sub-step(s) per period) and the firmware process (fixed-point "
               f"controller) over LCM, {', '.join(sorted(transports))}; steps/s is the plant's "
               "lockstep throughput (control steps per second of wall time). Each run's LCM log is "
               "`<scenario>/run.lcmlog` (replay inside a private network namespace: lcmtypes/README.md)")
    else:
        how = f"reference engine, RK4 with {a.substeps} sub-step(s) per control period"
    report = [f"# MPIC demo report ({a.engine} engine)", "",
              f"Command: `./tools/mpic demo{'' if a.engine == 'hil' else ' --engine ' + a.engine}` — "
              f"{len(names)} scenarios, {a.duration:g} s each at {a.rate:g} Hz, {how}.", "", note, "",
              "```", t1, "```", "", "```", t2, "```", ""]
    for n in names:
        sc = scenarios.get(n)
        files = f"`{n}/trajectory.csv`, `{n}/target.csv`, `{n}/summary.json`"
        if a.engine == "hil":
            files += f", `{n}/run.lcmlog`"
        report += [f"## {n}: {sc.title}", "", f"![stick]({n}/stick.png)", f"![displacements]({n}/displacements.png)",
                   "", f"Files: {files}.", ""]
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text("\n".join(report))
    print(f"\n{'all criteria PASS' if all_ok else 'some criteria FAIL'}; "
          f"wrote {out}/report.md and {out}/<scenario>/ in {time.perf_counter() - t0:.0f} s")
    return 0 if all_ok else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="./tools/mpic", description="MPIC reference engine")
    sub = p.add_subparsers(dest="cmd", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--rate", type=_positive(float), default=sim.DEFAULT_RATE_HZ, metavar="HZ",
                        help="control rate [Hz] (default %(default)g)")
    common.add_argument("--substeps", type=_positive(int), default=sim.DEFAULT_SUBSTEPS,
                        help="RK4 sub-steps per control period (default %(default)d)")
    common.add_argument("--jobs", type=_positive(int), default=os.cpu_count() or 1,
                        help="parallel processes (default: the number of CPUs)")
    common.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    s = sub.add_parser(
        "sim", parents=[common], help="run one scenario",
        description="One scenario in closed loop with the reference plant (RK4). --engine "
                    "reference: the float64 controller; --engine firmware: the C++ controller "
                    "(libmpic_ctl, build --scalar), with the reference engine's criteria on its "
                    "run (fig9/fig12's baselines fig5/fig11 also run with the firmware) plus its "
                    "agreement with the reference run of the scenario: end-effector and virtual "
                    "end-point world trajectories (x, y, phi) within "
                    f"{metrics.AGREEMENT_LIMIT * 100:g} % of peak, where peak = max |ref(t) - "
                    "ref(0)| per axis over the 2-s window, at least "
                    f"{metrics.AGREEMENT_PEAK_FLOOR_M * 1e3:g} mm / "
                    f"{metrics.AGREEMENT_PEAK_FLOOR_RAD * 1e3:g} mrad. --engine hil: the plant process "
                    "and the firmware process (fixed point) over LCM (--mode, --transport), judged "
                    "also against the firmware-engine run by the same rule; DIR/run.lcmlog holds "
                    "every message. Exit 0 all criteria pass, 1 one fails, 2 bad arguments, no "
                    "build or a rejected configuration.")
    s.add_argument("--scenario", required=True, choices=list(scenarios.SCENARIOS))
    commands.add_engine_argument(s, "sim")
    s.add_argument("--scalar", choices=SCALARS, default=None,
                   help=f"firmware build (--engine firmware or hil; default {DEFAULT_SCALAR})")
    s.add_argument("--mode", choices=hil.MODES, default=None,
                   help="--engine hil: lockstep (deterministic, as fast as possible; default) or "
                        "realtime (wall clock, the firmware runs its own periodic loop)")
    s.add_argument("--transport", choices=hil.TRANSPORTS, default=None,
                   help="--engine hil: netns (two processes, UDP multicast inside a private "
                        "network namespace; needs root), inproc (one process over memq://, "
                        "lockstep only), auto (netns if possible; default)")
    s.add_argument("--timeout-periods", type=_positive(int), default=None, metavar="K",
                   help="--engine hil: no valid state for K control periods -> safe mode "
                        f"(default {hil.TIMEOUT_PERIODS}; a real-time run on a loaded, non-real-time "
                        "host may need more)")
    s.add_argument("--out", required=True, metavar="DIR")
    s.add_argument("--duration", type=_positive(float), default=None, metavar="S",
                   help="simulated time [s] (default: the scenario's, 2 s)")
    d = sub.add_parser("demo", parents=[common], help="all scenarios, table and report")
    d.add_argument("--out", default=str(DEFAULT_RESULTS), metavar="DIR",
                   help="output directory (default: results/ in the repository)")
    d.add_argument("--duration", type=_positive(float), default=scenarios.BOUNDED_DURATION_S, metavar="S",
                   help="simulated time per scenario [s] (default %(default)g; criteria use the first 2 s)")
    commands.add_engine_argument(
        d, "demo", help="hil: host-in-the-loop over LCM, lockstep (default); reference: the float64 engine")
    d.add_argument("--transport", choices=hil.TRANSPORTS, default="auto",
                   help="hil: netns (two processes in a private network namespace, root), inproc "
                        "(one process over memq://), auto (default)")
    pr = sub.add_parser(
        "probe", help="the controller's torque at every state of a CSV file",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=PROBE_HELP)
    pr.add_argument("--scenario", required=True, choices=list(scenarios.SCENARIOS))
    commands.add_engine_argument(pr, "probe")
    pr.add_argument("--states", required=True, metavar="IN.csv", help="the states (see above)")
    pr.add_argument("--out", required=True, metavar="OUT.csv", help="the torques tau1..tauN")
    pr.add_argument("--time", type=_finite, default=0.0, metavar="T",
                    help="trajectory time [s] of every state (default 0)")
    pr.add_argument("--scalar", choices=SCALARS, default=None,
                    help=f"firmware build (--engine firmware only; default {DEFAULT_SCALAR})")
    ac = sub.add_parser(
        "accuracy", help="torque agreement of the firmware builds with the float64 reference",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=ACCURACY_HELP)
    ac.add_argument("--scenario", action="append", choices=list(scenarios.SCENARIOS),
                    metavar="NAME", help="a scenario (repeatable; default: all seven)")
    ac.add_argument("--states", type=_positive(int), default=accuracy.DEFAULT_STATES, metavar="N",
                    help="states per scenario (default %(default)d)")
    ac.add_argument("--seed", type=int, default=accuracy.DEFAULT_SEED, metavar="S",
                    help="random seed of the perturbations (default %(default)d)")
    ac.add_argument("--out", default=None, metavar="FILE.json", help="also write the numbers here")
    ac.add_argument("--jobs", type=_positive(int), default=os.cpu_count() or 1,
                    help="parallel processes, one scenario each (default: the number of CPUs)")
    b = sub.add_parser("bench", help="host benchmarks: HIL lockstep throughput and latency",
                       description="Wall-clock benchmarks on this host (never asserted by a test): "
                                   "HIL lockstep throughput [control steps/s] and command round-trip "
                                   "latency percentiles, per transport; --realtime adds the firmware "
                                   "loop's period jitter in real-time mode. Target instruction counts: "
                                   "`./tools/mpic target count`.")
    b.add_argument("--scenario", action="append", choices=list(scenarios.SCENARIOS), metavar="NAME",
                   help=f"a scenario (repeatable; default {', '.join(BENCH_SCENARIOS)})")
    b.add_argument("--rate", type=_positive(float), default=sim.DEFAULT_RATE_HZ, metavar="HZ",
                   help="control rate [Hz] (default %(default)g)")
    b.add_argument("--substeps", type=_positive(int), default=sim.DEFAULT_SUBSTEPS,
                   help="RK4 sub-steps per control period (default %(default)d)")
    b.add_argument("--duration", type=_positive(float), default=2.0, metavar="S",
                   help="simulated time per run [s] (default %(default)g)")
    b.add_argument("--realtime", action="store_true", help="also run real time and report jitter")
    b.add_argument("--timeout-periods", type=_positive(int), default=hil.TIMEOUT_PERIODS, metavar="K",
                   help="real time: the firmware's state timeout [control periods] (default %(default)d)")
    b.add_argument("--out", default=None, metavar="FILE.json", help="also write the numbers here")
    return p


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    return {"sim": cmd_sim, "demo": cmd_demo, "probe": cmd_probe, "accuracy": cmd_accuracy,
            "bench": cmd_bench}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
