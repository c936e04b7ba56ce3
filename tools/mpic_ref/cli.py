"""Command line of the reference engine: `./tools/mpic sim ...` and `./tools/mpic demo`.

  sim  --scenario NAME --engine reference --out DIR [--rate HZ] [--duration S]
       one scenario; writes DIR/trajectory.csv, target.csv, summary.json and PNG plots.
  demo [--out DIR] [--rate HZ] [--jobs N]
       every scenario for 10 s (boundedness), criteria on the paper's 2-s window, a printed
       table, results/<scenario>/ with files and plots, and results/report.md.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from . import metrics, runio, scenarios, sim

ENGINES = ("reference",)
LATER_ENGINES = {"firmware": "the fixed-point controller (issue 4)", "hil": "host-in-the-loop over LCM (issue 5)"}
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
    name, rate_hz, duration_s, substeps = args
    t0 = time.perf_counter()
    run = sim.simulate(scenarios.get(name), rate_hz=rate_hz, duration_s=duration_s, substeps=substeps)
    return name, run, time.perf_counter() - t0


def run_all(names, rate_hz, duration_s, substeps, jobs):
    """{name: (run, wall seconds)} for the scenarios, in parallel processes."""
    tasks = [(n, rate_hz, duration_s, substeps) for n in names]
    if jobs <= 1 or len(tasks) == 1:
        results = [_run(t) for t in tasks]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            results = list(ex.map(_run, tasks))
    return {n: (r, dt) for n, r, dt in results}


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


def cmd_sim(a) -> int:
    if a.engine in LATER_ENGINES:
        print(f"error: engine {a.engine!r} ({LATER_ENGINES[a.engine]}) is not built yet; use --engine reference",
              file=sys.stderr)
        return 2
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


def cmd_demo(a) -> int:
    out = Path(a.out)
    names = list(scenarios.SCENARIOS)
    print(f"reference engine: {len(names)} scenarios x {a.duration:g} s at {a.rate:g} Hz "
          f"(criteria on the first {scenarios.CRITERIA_WINDOW_S:g} s), {a.jobs} processes ...", flush=True)
    t0 = time.perf_counter()
    res = run_all(names, a.rate, a.duration, a.substeps, a.jobs)
    runs_w = {n: runio.window(r, scenarios.CRITERIA_WINDOW_S) for n, (r, _) in res.items()}
    rows, crit_rows, all_ok = [], [], True
    for n in names:
        run_full, wall = res[n]
        run, errs, crits = judge(n, run_full, runs_w)
        summ = runio.write_run(run, out / n, "reference", crits, plots=not a.no_plots,
                               extra={"criteria_window_s": scenarios.CRITERIA_WINDOW_S,
                                      "bounded_run_s": float(run_full.t[-1]), "wall_time_s": wall})
        ok = summ["passed"]
        all_ok &= ok
        sc = scenarios.get(n)
        rows.append([n, sc.law, _err_cell(errs, "xe"), _err_cell(errs, "xv1"), "PASS" if ok else "FAIL",
                     f"{run_full.t.size / wall:.0f}"])
        crit_rows += [[n, c.name, c.text, "PASS" if c.passed else "FAIL"] for c in crits]
    header = ["scenario", "law", "end-effector max error / peak", "virtual end-point max error / peak",
              "result", "steps/s"]
    t1 = _table(rows, header)
    t2 = _table(crit_rows, ["scenario", "criterion", "measured", "result"])
    print(t1 + "\n\n" + t2)
    note = ("Errors are max |deviation - analytic target| / peak |target| per axis over the first "
            f"{scenarios.CRITERIA_WINDOW_S:g} s; where the target deviation is zero (the circle) "
            "or the axis is free, the max |deviation| is shown instead.")
    report = [f"# MPIC demo report (reference engine)", "",
              f"Command: `./tools/mpic demo` — {len(names)} scenarios, {a.duration:g} s each at {a.rate:g} Hz, "
              f"RK4 with {a.substeps} sub-step(s) per control period.", "", note, "", "```", t1, "```", "",
              "```", t2, "```", ""]
    for n in names:
        sc = scenarios.get(n)
        report += [f"## {n}: {sc.title}", "", f"![stick]({n}/stick.png)", f"![displacements]({n}/displacements.png)",
                   "", f"Files: `{n}/trajectory.csv`, `{n}/target.csv`, `{n}/summary.json`.", ""]
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text("\n".join(report))
    print(f"\n{'all criteria PASS' if all_ok else 'some criteria FAIL'}; "
          f"wrote {out}/report.md and {out}/<scenario>/ in {time.perf_counter() - t0:.0f} s")
    return 0 if all_ok else 1


def main(argv=None) -> int:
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
    s = sub.add_parser("sim", parents=[common], help="run one scenario")
    s.add_argument("--scenario", required=True, choices=list(scenarios.SCENARIOS))
    s.add_argument("--engine", default="reference", choices=list(ENGINES) + list(LATER_ENGINES))
    s.add_argument("--out", required=True, metavar="DIR")
    s.add_argument("--duration", type=_positive(float), default=None, metavar="S",
                   help="simulated time [s] (default: the scenario's, 2 s)")
    d = sub.add_parser("demo", parents=[common], help="all scenarios, table and report")
    d.add_argument("--out", default=str(DEFAULT_RESULTS), metavar="DIR",
                   help="output directory (default: results/ in the repository)")
    d.add_argument("--duration", type=_positive(float), default=scenarios.BOUNDED_DURATION_S, metavar="S",
                   help="simulated time per scenario [s] (default %(default)g; criteria use the first 2 s)")
    a = p.parse_args(argv)
    return {"sim": cmd_sim, "demo": cmd_demo}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
