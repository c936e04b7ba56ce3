"""Command line of the engines: `./tools/mpic sim|demo|probe|accuracy|check|bench|tolerance ...`.

  sim  --scenario NAME --engine reference|firmware|hil --out DIR [--scalar S] [--rate HZ] [--duration S]
       one scenario; writes DIR/trajectory.csv, target.csv, summary.json and PNG plots.
  demo [--engine hil|reference] [--out DIR] [--rate HZ] [--jobs N]
       every scenario for 10 s (boundedness), criteria on the paper's 2-s window, a printed
       table, results/<scenario>/ with files and plots, and results/report.md.
  probe --scenario NAME --engine reference|firmware --states IN.csv --out OUT.csv [--time T]
       the controller's torque at every state of IN.csv, written to OUT.csv.
  accuracy [--scenario NAME ...] [--states N] [--seed S] [--out FILE.json]
       torque agreement of the firmware builds with the float64 reference (mpic_ref/accuracy.py).
  bench [--scenario NAME ...] [--realtime] [--out FILE.json]
  bench --jitter [--jitter-duration S] [--jitter-rate HZ ...] [--no-load] [--out-dir DIR]
       host benchmarks of the HIL runs (wall clock); --jitter: mpic_ref/timing.py.
  tolerance [--scenario NAME ...] [--out DIR]
       closed-loop sweeps of latency, loss and rate through the fault link (mpic_ref/tolerance.py).

The commands and their engines: commands.py (shared with tools/mpic); the runs behind sim,
demo and bench: engines.run_scenario; files: runio.py; printed tables and report.md: report.py.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import (accuracy, commands, engines, envelope, firmware, hil, metrics, report, runio,
               scenario_file, scenarios, sim)

SCALARS = engines.SCALARS
DEFAULT_SCALAR = engines.DEFAULT_SCALAR
REPO = Path(__file__).resolve().parents[2]
DEFAULT_RESULTS = REPO / "results"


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


def _error(msg: str, code: int = 2) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def _scenario_of(a):
    """(name, Scenario, None) of --scenario NAME or --config FILE, or (None, None, exit status)
    after an error."""
    if (a.scenario is None) == (a.config is None):
        return None, None, _error("give one of --scenario NAME and --config FILE")
    if a.scenario is not None:
        return a.scenario, scenarios.get(a.scenario), None
    if not scenarios.is_file(a.config):
        return None, None, _error(f"--config takes a scenario file ending in .json, got {a.config!r}")
    try:
        return a.config, scenario_file.load(a.config), None
    except scenario_file.ScenarioFileError as exc:
        return None, None, _error(str(exc))


def cmd_sim(a) -> int:
    """One scenario on the engine (engines.run_scenario): its files, criteria and lines."""
    if a.scalar is not None and a.engine not in ("firmware", "hil"):
        return _error("--scalar applies to --engine firmware and hil only")
    if (a.mode is not None or a.transport is not None or a.timeout_periods is not None
            or a.saturation_steps is not None) and a.engine not in ("hil", "pil"):
        return _error("--mode, --transport, --timeout-periods and --saturation-steps apply to "
                      "--engine hil only (and pil)")
    if a.preset is not None and a.engine != "pil":
        return _error("--preset applies to --engine pil only")
    eng = engines.ENGINES[a.engine]
    name, sc, err = _scenario_of(a)
    if err is not None:
        return err
    settings = engines.Settings(
        rate_hz=a.rate or sc.rate_hz or sim.DEFAULT_RATE_HZ,
        duration_s=a.duration if a.duration is not None else sc.duration_s,
        substeps=a.substeps, scalar=a.scalar or DEFAULT_SCALAR, mode=a.mode or "lockstep",
        transport=a.transport or "auto",
        timeout_periods=a.timeout_periods or sc.timeout_periods or hil.TIMEOUT_PERIODS,
        saturation_steps=a.saturation_steps or sc.saturation_steps or hil.SATURATION_STEPS,
        preset=a.preset or hil.PIL_PRESETS[0], jobs=a.jobs)
    out = Path(a.out)
    try:
        res = engines.run_scenario(a.engine, name, settings, out_dir=out)
    except eng.errors as exc:
        return _error(str(exc))
    extra = {"criteria_window_s": settings.window_s, "wall_time_s": res.wall_s, **res.extra}
    summ = runio.write_run(res.run, out, a.engine, res.criteria, extra=extra, plots=not a.no_plots)
    for line in report.sim_lines(res, str(out) if eng.normalised_out else a.out, not a.no_plots):
        print(line)
    return 0 if summ["passed"] else 1


# ---------------------------------------------------------------------------------- bench
BENCH_SCENARIOS = ("fig7", "fig12")  # 6 joints + 1 VP (the target's bar case); 3 joints, polar


def _pct(x, p):
    return float(np.percentile(x, p)) if len(x) else float("nan")


def _us(x, digits: int) -> str:
    """A telemetry period [us], or "-" when the firmware sent none."""
    return "-" if x is None else f"{x:.{digits}f}"


def cmd_bench(a) -> int:
    """Wall-clock benchmarks of the host: HIL lockstep throughput and command round-trip
    latency, the host controller step's compute time, and with --realtime the firmware loop's
    period jitter on the wall clock. Wall-clock speed is measured here, by the benchmark, and
    never asserted by a test. The runs are engines.run_scenario's, unjudged. --jitter: the
    timing benchmark of timing.py instead."""
    if a.jitter:
        from . import timing
        return timing.main_bench(a)
    transports = ["netns", "inproc"] if hil.can_make_netns() else ["inproc"]
    rows, results = [], []
    out = Path(a.out) if a.out else None
    with tempfile.TemporaryDirectory(prefix="mpic-bench-") as tmp:
        for name in a.scenario or BENCH_SCENARIOS:
            sc = scenarios.get(name)
            for tr in transports:
                settings = engines.Settings(rate_hz=a.rate, duration_s=a.duration,
                                            substeps=a.substeps, transport=tr)
                try:
                    info = engines.run_scenario("hil", name, settings, Path(tmp) / f"{name}-{tr}",
                                                judged=False).info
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
        print(report.table(rows, ["scenario", "N/NV", "transport", "steps", "steps/s", "rtt p50 [us]",
                                  "rtt p99 [us]", "rtt max [us]", "step p50 [us]", "step p99 [us]"]))
        print("rtt: plant publishes state k -> receives its command (steady clock); step: the "
              "firmware's validate + control step + limits on this host (fixed point).")
        if a.realtime:
            if "netns" not in transports:
                return _error("--realtime needs a private network namespace (root)")
            rt_rows = []
            # The host node, and the Cortex-M4 image under QEMU (processor in the loop) when its
            # preset is built: the same loop on its board timer.
            firmwares = [("hil", "host node")]
            try:
                hil.pil_image(hil.PIL_PRESETS[0], 6, 1)
                firmwares.append(("pil", f"{hil.PIL_PRESETS[0]} image"))
            except hil.HilError as exc:
                print(f"mpic: bench: the real-time image is not measured: {exc}", file=sys.stderr)
            for name in a.scenario or BENCH_SCENARIOS:
                sc = scenarios.get(name)
                for engine, label in firmwares:
                    settings = engines.Settings(rate_hz=a.rate, duration_s=a.duration, substeps=a.substeps,
                                                mode="realtime", transport="netns",
                                                timeout_periods=a.timeout_periods)
                    try:
                        info = engines.run_scenario(engine, name, settings, Path(tmp) / f"{name}-rt-{engine}",
                                                    judged=False).info
                    except hil.HilError as exc:
                        return _error(str(exc))
                    tel, p = info["telemetry"] or {}, info["plant"]
                    r = {"scenario": name, "mode": "realtime", "transport": "netns", "firmware": label,
                         "steps": p.get("steps"),
                         "periods_without_fresh_command": p.get("periods_without_fresh_command"),
                         "firmware_overruns": tel.get("overruns"), "firmware_timeouts": tel.get("timeouts"),
                         "firmware_period_us_last_window": {k: tel.get(f"period_{k}_us") for k in
                                                            ("mean", "min", "max", "std")}}
                    results.append(r)
                    w = r["firmware_period_us_last_window"]
                    rt_rows.append([name, label, f"{p.get('steps')}", f"{p.get('periods_without_fresh_command')}",
                                    f"{tel.get('overruns')}", f"{tel.get('timeouts')}", _us(w["mean"], 1),
                                    _us(w["std"], 2), _us(w["min"], 1), _us(w["max"], 1)])
            print(f"\nReal time, {a.duration:g} s at {a.rate:g} Hz (two processes, wall clock):")
            print(report.table(rt_rows, ["scenario", "firmware", "states", "without fresh command",
                                         "fw overruns", "timeouts", "period mean [us]", "std [us]",
                                         "min [us]", "max [us]"]))
            print("period: the firmware loop's tick-to-tick interval over its last telemetry window.")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"rate_hz": a.rate, "duration_s": a.duration, "runs": results},
                                  indent=2) + "\n")
        print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------------------------- probe
def cmd_probe(a) -> int:
    if a.scalar is not None and a.engine != "firmware":
        return _error("--scalar applies to --engine firmware only")
    scalar = a.scalar or DEFAULT_SCALAR
    _, sc, err = _scenario_of(a)
    if err is not None:
        return err
    out = Path(a.out)
    try:
        data = runio.read_probe_states(Path(a.states), sc)
        TAU, status = engines.probe_torques(sc, a.engine, scalar, a.time, data,
                                            rate_hz=sc.rate_hz or sim.DEFAULT_RATE_HZ)
        runio.write_csv_atomic(out, [f"tau{i}" for i in range(1, sc.arm.n + 1)], TAU)
    except (runio.ProbeInputError, firmware.FirmwareLibraryError, ValueError) as exc:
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
    try:
        firmware.load_library()
    except firmware.FirmwareLibraryError as exc:
        return _error(str(exc))
    if a.closed_loop and a.arms is None:
        return _error("--closed-loop needs --arms N")
    if a.arms is not None:
        if a.scenario or a.config:
            return _error("--arms excludes --scenario and --config")
        if a.closed_loop:
            if a.states is not None:
                return _error("--closed-loop runs each configuration closed loop: no --states")
            return _envelope_closed_loop(a)
        return _envelope_accuracy(a)
    a.states = accuracy.DEFAULT_STATES if a.states is None else a.states
    for path in a.config or []:
        try:
            scenario_file.load(path)
        except scenario_file.ScenarioFileError as exc:
            return _error(str(exc))
    names = list(dict.fromkeys((a.scenario or []) + (a.config or []))) or list(scenarios.SCENARIOS)
    print(f"accuracy: {len(names)} scenario(s) x {a.states} states (seed {a.seed}), firmware "
          f"builds {', '.join(accuracy.BUILDS)} vs the float64 reference, {a.jobs} processes ...",
          flush=True)
    t0 = time.perf_counter()
    try:
        results = engines.pool_map(_accuracy_task, [(n, a.states, a.seed) for n in names], a.jobs)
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
    print(report.table(rows, ["scenario", "build", "states", "SNR [dB]", "vs exact state [dB]",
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
        doc = {"states_per_scenario": a.states, "seed": a.seed, "bars_db": accuracy.BARS_DB,
               "goals_db": accuracy.GOALS_DB, "passed": ok, "scenarios": results}
        _write_json(a.out, doc)
    return 0 if ok else 1


WORST_SHOWN = 10


def _envelope_accuracy(a) -> int:
    states = envelope.DEFAULT_STATES if a.states is None else a.states
    print(f"accuracy: {a.arms} random configurations of the envelope x {states} states (seed "
          f"{a.seed}), firmware builds {', '.join(envelope.BUILDS)} vs the double build and the "
          f"float64 reference, {a.jobs} processes ...", flush=True)
    out = envelope.sweep(a.arms, states, a.seed, a.jobs, progress=envelope.progress_line)
    sm = out["summary"]
    rows = []
    for kind, label in (("fixed_vs_double", "fixed vs double build"), ("fixed_vs_ref", "fixed vs reference"),
                        ("float_vs_double", "float vs double build (float32 inputs)"),
                        ("double_vs_ref", "double build vs reference")):
        if kind in sm:
            v = sm[kind]
            rows.append([label, v["n"], _db(v["min_db"]), _db(v["p5_db"]), _db(v["median_db"])])
    print(report.table(rows, ["SNR per configuration", "configurations", "min [dB]", "p5 [dB]",
                              "median [dB]"]))
    ok = True
    for b, bar in envelope.BARS_DB.items():
        below = sm[f"{b}_below_bar"]
        ok &= below == 0 and sm["rejected"][b] == 0
        print(f"{b}: {below} configuration(s) below the {bar:g}-dB bar, {sm['rejected'][b]} rejected")
    ok &= sm["fixed_saturated_configs"] == 0
    print(f"fixed: {sm['fixed_saturated_configs']} configuration(s) with a SATURATED state; "
          f"double: {sm['rejected']['double']} rejected")
    if sm.get("fixed_saturated_by_stage"):
        print("fixed: saturating configurations by the step's stage where most of their states first "
              "saturate: " + ", ".join(f"{name} {n}" for name, n in sm["fixed_saturated_by_stage"].items()))
    if sm["fixed_rejected_by"]:
        print("fixed: rejections by the parameter outside its format (the first found): " +
              ", ".join(f"{name} {n}" for name, n in sm["fixed_rejected_by"].items()))
    worst = sorted(out["cases"], key=lambda r: min(r["snr_db"].values(), default=-math.inf))[:WORST_SHOWN]
    wrows = [[r["case"], r["joints"], r["virtual"], r["law"], " ".join(r["points"]),
              "yes" if r["turn"] else "", r["gravity_mps2"], "yes" if r["friction"] else "",
              "yes" if r["weighted"] else "", r["rate_hz"],
              _db(r["snr_db"]["fixed_vs_double"]) if "fixed_vs_double" in r["snr_db"] else "rejected",
              _db(r["snr_db"].get("float_vs_double", -math.inf)), _db(r["snr_db"].get("double_vs_ref", -math.inf))]
             for r in worst]
    print("\nworst configurations (by their lowest SNR):")
    print(report.table(wrows, ["case", "N", "NV", "law", "points (coords dim @ link)", "turn", "g",
                               "friction", "W", "rate [Hz]", "fixed [dB]", "float [dB]", "double vs ref [dB]"]))
    print(f"\n{'all bars PASS' if ok else 'some bars FAIL'} (goal: fixed median "
          f"{envelope.GOALS_DB['fixed']:g} dB); {out['wall_time_s']:.0f} s")
    if a.out:
        _write_json(a.out, out)
    return 0 if ok else 1


def _envelope_closed_loop(a) -> int:
    from . import envelope_loop as el
    print(f"accuracy --closed-loop: {a.arms} random configurations of the envelope (seed {a.seed}), "
          f"each {a.duration:g} s from rest under step forces of up to +-{el.STEP_FORCE:g} N (N m) "
          f"(a static target deflection F/K of at most {el.DEFLECTION_REACH:.0%} of the reach, "
          f"{el.DEFLECTION_RAD:g} rad; none on an axis without stiffness), "
          f"host-in-the-loop lockstep (memq://) with the firmware's {' and '.join(el.BUILDS)} builds, "
          f"{a.jobs} processes ...", flush=True)
    out = el.sweep(a.arms, a.seed, a.duration, a.jobs, progress=envelope.progress_line)
    sm = out["summary"]
    rows = [[b, sm["cases"], sm[b]["rejected"], sm[b]["stopped"], sm[b]["bounded"],
             sm[b]["criteria_passed"], sm[b]["with_saturated_steps"]] for b in el.BUILDS]
    print(report.table(rows, ["build", "configurations", "rejected", "stopped", "bounded",
                              "meet the criteria", "with saturated steps"]))
    for b in el.BUILDS:
        if sm[b]["stopped_by_rule"]:
            print(f"{b}: why the runs stopped (runs): " +
                  ", ".join(f"{k} {v}" for k, v in sorted(sm[b]["stopped_by_rule"].items())))
    print("stopped: the loop rejected a state (range: beyond the ranges it accepts, |qd| <= 100 "
          "rad/s among them, i.e. the arm diverged; implausible: a jump its plausibility rule "
          "refuses) and answered none, or the plant refused a command (bad_command: beyond its "
          "drives' torque bound, 1e4 N m); the criteria: every controlled point within "
          f"{metrics.REL_ERR_LIMIT:g} of its target impedance's peak response (metrics.generic_criteria).")
    good = [r for r in out["cases"] if r["double"].get("criteria_passed")]
    print(f"\nwhere the double build meets the criteria ({sm['double_meets_criteria']} configurations): "
          f"the fixed build meets them in {sm['fixed_meets_them_too']}, within {metrics.AGREEMENT_LIMIT:g} "
          f"of the double run's excursion in {sm['fixed_within_agreement']}")
    if good:
        grows = [[r["case"], r["joints"], r["virtual"], r["law"], r["rate_hz"],
                  f"{r['double']['worst_error_over_peak']:.2e}",
                  "rejected" if r["fixed"].get("rejected") else
                  ("stopped" if "error" in r["fixed"] else
                   ("meets" if r["fixed"].get("criteria_passed") else "fails")),
                  f"{r['fixed_vs_double_over_peak']:.2e}" if math.isfinite(r["fixed_vs_double_over_peak"]) else "-",
                  el.rejection_parameter(r["fixed"]["error"]) if r["fixed"].get("rejected") else ""]
                 for r in good]
        print(report.table(grows, ["case", "N", "NV", "law", "rate [Hz]", "double error/peak",
                                   "fixed", "fixed vs double / peak", "fixed rejected by"]))
    if sm["fixed_rejections_by_parameter"]:
        print("fixed: rejections by the parameter outside its format (the first found): " +
              ", ".join(f"{name} {n}" for name, n in sorted(sm["fixed_rejections_by_parameter"].items(),
                                                               key=lambda kv: -kv[1])))
    # The acceptance is shown only where there is something to show: a sweep in which the double
    # build meets the criteria nowhere does not pass.
    ok = not sm["acceptance_failures"] and sm["double_meets_criteria"] > 0
    verdict = ("acceptance PASS" if ok else "acceptance FAIL" if sm["acceptance_failures"]
               else "acceptance NOT SHOWN (the double build meets the criteria in none)")
    print(f"\n{verdict} (wherever the double build meets the criteria, the fixed build meets them "
          f"and agrees with it); {out['wall_time_s']:.0f} s")
    if a.out:
        _write_json(a.out, out)
    return 0 if ok else 1


def _write_json(path, doc) -> None:
    """--out: doc as JSON (_json) at path, its directory made if needed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_json(doc), indent=2) + "\n")
    print(f"wrote {path}")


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

--arms N: instead of the scenarios, N random configurations of the firmware's declared
envelope (docs/envelope.md: arms of 2..6 joints, task layouts, targets, gravity, friction,
weights, rates; tools/mpic_ref/envelope.py), --states states each (default
{envelope.DEFAULT_STATES} with --arms), configuration i drawn by default_rng([seed, i]). Printed:
per build the minimum, 5th percentile and median of the per-configuration SNR (fixed and
float against the double build, fixed and double against the reference), the configurations
below each bar, those with a SATURATED state and those a build rejected, and the worst
configurations; a progress line on stderr while it runs.

--arms N --closed-loop [--duration S]: each configuration closed loop instead, from rest at
its hold pose under step forces on every task axis, --duration S (default 2) through the
host-in-the-loop run (the C++ plant and the firmware node, lockstep over memq://) with the
double and the fixed builds (tools/mpic_ref/envelope_loop.py). Printed: per build the
configurations rejected, stopped (the arm diverged and the loop rejects its states), bounded
and meeting the target criteria; and where the double build meets them, whether the fixed
build meets them too and follows the double run within 0.1 % of its excursion.
Exit status: 0 all bars pass (--closed-loop: the acceptance holds, shown on at least one
configuration), 1 a bar fails, 2 bad arguments or no firmware library."""


DEMO_PIL_PRESET = "cortex-m4"


def _demo_pil(out: Path, settings: engines.Settings, names: list[str]):
    """The demo's second part: the same experiments controlled by the Cortex-M4 image under
    QEMU (the 2-s criteria window of each, lockstep), each judged by its criteria and its
    trajectory.csv against the HIL run's byte for byte. Returns
    (table, all passed), or None (said why) where processor in the loop cannot run."""
    import shutil
    why = None
    if not hil.can_make_netns():
        why = "no private network namespace can be made here (root needed)"
    elif shutil.which(hil.QEMU) is None:
        why = f"{hil.QEMU} is not installed"
    else:
        try:
            hil.pil_image(DEMO_PIL_PRESET, 6, 1)
        except hil.HilError as exc:
            why = str(exc)
    if why is not None:
        print(f"\nCortex-M4 image in the loop: skipped ({why})", flush=True)
        return None
    s = engines.Settings(rate_hz=settings.rate_hz, duration_s=settings.window_s, substeps=settings.substeps,
                         scalar=DEFAULT_SCALAR, mode="lockstep", preset=DEMO_PIL_PRESET, jobs=settings.jobs)
    print(f"\nThe same experiments controlled by the {DEMO_PIL_PRESET} image under QEMU (processor in "
          f"the loop, lockstep): {len(names)} scenarios x {s.duration_s:g} s, each against the HIL run's "
          "trajectory ...", flush=True)
    dirs = {n: out / "pil" / n for n in names}
    # Judged by the scenarios' criteria; the agreement is the HIL run's trajectory itself (which
    # the HIL part compared with the firmware engine), so no firmware-engine runs compete here.
    results = engines.run_scenarios("pil", names, s, dirs, compared=False)
    rows, ok = [], True
    for n, res in results.items():
        extra = {"criteria_window_s": s.window_s, "wall_time_s": res.wall_s, **res.extra}
        # No plots: a trajectory identical to the HIL run's has the HIL run's plots.
        runio.write_run(res.window, dirs[n], "pil", res.criteria, plots=False, extra=extra)
        same = (dirs[n] / "trajectory.csv").read_bytes() == (out / n / "trajectory.csv").read_bytes()
        ok = ok and res.passed and same
        tick = (res.info.get("target_timing") or {}).get("tick", {})
        rows.append([n, res.scenario.law, report.verdict(res.passed),
                     "identical" if same else "DIFFERENT",
                     f"{tick.get('min_instructions', 0):,}-{tick.get('max_instructions', 0):,}",
                     f"{engines.ENGINES['pil'].steps_per_s(res):.0f}"])
    t3 = report.table(rows, ["scenario", "law", "criteria", "trajectory.csv vs HIL", "tick [instructions]",
                             "states/s"])
    print(t3)
    return t3, ok


def cmd_demo(a) -> int:
    """Every scenario (10 s for boundedness, criteria on the first 2 s), a table, results/.
    --engine hil (default): through host-in-the-loop in lockstep, each run also compared with
    the firmware-engine run; --engine reference: the float64 engine alone."""
    out = Path(a.out)
    names = list(scenarios.SCENARIOS)
    settings = engines.Settings(rate_hz=a.rate or sim.DEFAULT_RATE_HZ, duration_s=a.duration,
                                substeps=a.substeps, scalar=DEFAULT_SCALAR, mode="lockstep",
                                transport=a.transport, jobs=a.jobs)
    t0 = time.perf_counter()
    print(report.demo_intro(a.engine, settings, len(names)), flush=True)
    try:
        results = engines.run_scenarios(a.engine, names, settings, {n: out / n for n in names})
    except engines.ENGINES[a.engine].errors as exc:
        return _error(str(exc))
    for n, res in results.items():
        extra = {"criteria_window_s": settings.window_s, "bounded_run_s": float(res.run.t[-1]),
                 "wall_time_s": res.wall_s, **res.extra}
        runio.write_run(res.window, out / n, a.engine, res.criteria, plots=not a.no_plots, extra=extra)
    t1, t2 = report.demo_tables(results)
    print(t1 + "\n\n" + t2)
    text = report.demo_report(a.engine, settings, results, t1, t2)
    all_ok = all(res.passed for res in results.values())
    if a.engine == "hil":
        pil = _demo_pil(out, settings, names)
        if pil is not None:
            t3, pil_ok = pil
            all_ok = all_ok and pil_ok
            text += report.demo_pil_report(t3)
    report.write_demo_report(out, text)
    print(f"\n{'all criteria PASS' if all_ok else 'some criteria FAIL'}; "
          f"wrote {out}/report.md and {out}/<scenario>/ in {time.perf_counter() - t0:.0f} s")
    return 0 if all_ok else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="./tools/mpic", description="MPIC reference engine")
    sub = p.add_subparsers(dest="cmd", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--rate", type=_positive(float), default=None, metavar="HZ",
                        help=f"control rate [Hz] (default: the scenario file's, else {sim.DEFAULT_RATE_HZ:g})")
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
    s.add_argument("--scenario", choices=list(scenarios.SCENARIOS), default=None,
                   help="a paper scenario")
    s.add_argument("--config", default=None, metavar="FILE.json",
                   help="or a scenario file: your own arm (docs/scenario_file.md)")
    commands.add_engine_argument(s, "sim")
    s.add_argument("--scalar", choices=SCALARS, default=None,
                   help=f"firmware build (--engine firmware or hil; default {DEFAULT_SCALAR})")
    s.add_argument("--mode", choices=hil.MODES, default=None,
                   help="--engine hil or pil: lockstep (deterministic, as fast as possible; default), "
                        "realtime (wall clock, the firmware runs its own periodic loop) or triggered "
                        "(wall clock, the firmware ticks on each state's arrival, a watchdog when "
                        "none comes; not with pil)")
    s.add_argument("--transport", choices=hil.TRANSPORTS, default=None,
                   help="--engine hil: netns (two processes, UDP multicast inside a private "
                        "network namespace; needs root), inproc (one process over memq://, "
                        "lockstep only), auto (netns if possible; default)")
    s.add_argument("--preset", choices=hil.PIL_PRESETS, default=None,
                   help="--engine pil: the cross preset whose Cortex-M image runs under QEMU "
                        f"(default {hil.PIL_PRESETS[0]}; fixed point; --mode lockstep or realtime)")
    s.add_argument("--timeout-periods", type=_positive(int), default=None, metavar="K",
                   help="--engine hil: no valid state for K control periods -> safe mode "
                        f"(default {hil.TIMEOUT_PERIODS}; a real-time run on a loaded, non-real-time "
                        "host may need more)")
    s.add_argument("--saturation-steps", type=_positive(int), default=None, metavar="K",
                   help="--engine hil: K fixed-point steps in a row flagged SATURATED -> latched "
                        f"safe mode (default {hil.SATURATION_STEPS}; docs/hil.md)")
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
    pr.add_argument("--scenario", choices=list(scenarios.SCENARIOS), default=None)
    pr.add_argument("--config", default=None, metavar="FILE.json", help="or a scenario file")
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
    ac.add_argument("--config", action="append", default=None, metavar="FILE.json",
                    help="a scenario file (repeatable; with --scenario or alone)")
    ac.add_argument("--states", type=_positive(int), default=None, metavar="N",
                    help=f"states per scenario (default {accuracy.DEFAULT_STATES}; with --arms: per "
                         f"configuration, default {envelope.DEFAULT_STATES})")
    ac.add_argument("--arms", type=_positive(int), default=None, metavar="N",
                    help="N random configurations of the envelope instead of the scenarios")
    ac.add_argument("--seed", type=int, default=accuracy.DEFAULT_SEED, metavar="S",
                    help="random seed of the perturbations (default %(default)d)")
    ac.add_argument("--closed-loop", action="store_true",
                    help="with --arms: run each configuration closed loop through the host-in-the-loop "
                         "run (double and fixed builds) instead of evaluating it at states")
    ac.add_argument("--duration", type=_positive(float), default=2.0, metavar="S",
                    help="with --closed-loop: simulated time of each run [s] (default %(default)g)")
    ac.add_argument("--out", default=None, metavar="FILE.json", help="also write the numbers here")
    ac.add_argument("--jobs", type=_positive(int), default=os.cpu_count() or 1,
                    help="parallel processes, one scenario each (default: the number of CPUs)")
    ck = sub.add_parser("check", help="validate a scenario file against the firmware's envelope",
                        description="Read a scenario file (docs/scenario_file.md) and say what the "
                                    "firmware does with it: each build's configure() (accepted, or "
                                    "rejected naming the parameter, its value and the limit), the "
                                    "fixed and float builds against the double build at states "
                                    "around q0, the step's cost; --write-config writes the "
                                    "LCM-encoded controller_config_t for your own host program. "
                                    "Exit 0 every build accepts it, 1 one rejects it, 2 a bad file.")
    ck.add_argument("file", metavar="FILE.json")
    ck.add_argument("--write-config", default=None, metavar="OUT.lcmbin",
                    help="write the configuration message (controller_config_t, encoded) here")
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
    b.add_argument("--realtime", action="store_true",
                   help="also run real time and report jitter: the host node, and the Cortex-M4 PIL image when built")
    b.add_argument("--timeout-periods", type=_positive(int), default=hil.TIMEOUT_PERIODS, metavar="K",
                   help="real time: the firmware's state timeout [control periods] (default %(default)d)")
    b.add_argument("--out", default=None, metavar="FILE.json", help="also write the numbers here")
    j = b.add_argument_group("--jitter: the real-time loop's timing beside cyclictest (docs/timing.md)")
    j.add_argument("--jitter", action="store_true",
                   help="triggered real-time HIL runs (fig7, fig12 unless --scenario) at 1 and 4 kHz, "
                        "idle and with stress-ng on the other CPU, each beside cyclictest at the same "
                        "priority, CPU and period: percentiles, histograms (PNG), misses")
    j.add_argument("--jitter-duration", type=_positive(float), default=60.0, metavar="S",
                   help="wall-clock seconds per run and per cyclictest (default %(default)g)")
    j.add_argument("--jitter-rate", dest="jitter_rates", action="append", type=_positive(float),
                   metavar="HZ", help="a rate (repeatable; default 1000 and 4000)")
    j.add_argument("--priority", type=int, choices=range(1, 100), default=80, metavar="P",
                   help="SCHED_FIFO priority of the plant, the node and cyclictest (default %(default)d)")
    j.add_argument("--cpu", default="1", help="the CPU they share (default %(default)s; the load "
                                               "runs on CPU 0)")
    j.add_argument("--no-load", action="store_true", help="the idle runs only")
    j.add_argument("--out-dir", default=None, metavar="DIR",
                   help="where jitter.json and the histograms go (default results/jitter)")
    t = sub.add_parser("tolerance", help="closed-loop sweeps of latency, loss and rate",
                       description="Closed-loop sweeps on fig7 and fig12 (or --scenario) through "
                                   "the one-process HIL run with the seeded fault link (simulated "
                                   "periods: deterministic): sensor latency 0..5 periods, command jitter "
                                   "0..100 % of the period, states lost 0..20 %, control rate "
                                   "250 Hz..10 kHz, and the fault matrix; each run judged by its "
                                   "scenario's criteria; prints the breaking points, writes "
                                   "tolerance.json and a plot per sweep (docs/timing.md).")
    t.add_argument("--scenario", action="append", choices=list(scenarios.SCENARIOS), metavar="NAME",
                   help="a scenario (repeatable; default fig7, fig12)")
    t.add_argument("--out", default=None, metavar="DIR", help="default results/tolerance")
    return p


# ---------------------------------------------------------------------------------- check
CHECK_STATES = 100
# Instructions of one fixed-point step per preset and shape case n<N>v<NV>_<law>, measured by
# `./tools/mpic target count --shapes --json` (docs/target_step.md, "Every shape and law").
STEP_COUNTS_FILE = Path(__file__).resolve().parent / "step_counts.json"


# The float peer's preset in STEP_COUNTS_FILE (the float step on a Cortex-M4F).
FLOAT_PEER_PRESET = "cortex-m4f"


def measured_step_count(n: int, nv: int, law: str, preset: str = "cortex-m4") -> int | None:
    """The measured instructions of one step of this shape and law (None if not measured)."""
    try:
        doc = json.loads(STEP_COUNTS_FILE.read_text())
    except (OSError, ValueError):
        return None
    return doc.get("instructions", {}).get(preset, {}).get(f"n{n}v{nv}_{law}")


def cmd_check(a) -> int:
    """A scenario file against the firmware: the file's own checks, then configure() in each
    build (accepted, or the rejection with where it left the envelope), the fixed and float
    builds against the double build at states around q0, the step's cost; --write-config."""
    try:
        sc = scenario_file.load(a.file)
    except scenario_file.ScenarioFileError as exc:
        return _error(str(exc))
    try:
        firmware.load_library()
    except firmware.FirmwareLibraryError as exc:
        return _error(str(exc))
    rate = sc.rate_hz or sim.DEFAULT_RATE_HZ
    n, nv = sc.arm.n, len(sc.virtual_points)
    print(f"{a.file}: {sc.name}, {n} joints, {nv} virtual end-point(s), {sc.law} law, {rate:g} Hz")
    accepted = {}
    for scalar in ("fixed", "float", "double"):
        try:
            with firmware.FirmwareController(sc, rate, scalar):
                pass
            accepted[scalar] = True
            print(f"  {scalar}: accepted")
        except ValueError as exc:
            accepted[scalar] = False
            print(f"  {scalar}: REJECTED: {str(exc).split(': ', 1)[1]}")
    if accepted["double"]:
        rng = np.random.default_rng(0)
        q0 = np.asarray(sc.q0, float)
        Q = q0 + rng.uniform(-envelope.Q_SPREAD_RAD, envelope.Q_SPREAD_RAD, (CHECK_STATES, n))
        QD = rng.uniform(-envelope.QD_MAX_RADPS, envelope.QD_MAX_RADPS, (CHECK_STATES, n))
        FE = np.asarray(sc.F_e, float) + rng.uniform(-envelope.F_MAX, envelope.F_MAX, (CHECK_STATES, len(sc.F_e)))
        FV = np.asarray(sc.F_v, float) + rng.uniform(-envelope.F_MAX, envelope.F_MAX, (CHECK_STATES, len(sc.F_v)))
        states = {"fixed": (0.0, Q, QD, FE, FV),  # each build's states, the double build's torques there
                  "float": (0.0, *(accuracy.as_float32(x) for x in (Q, QD, FE, FV)))}
        with firmware.FirmwareController(sc, rate, "double") as fd:
            ref = {b: fd.evaluate_many(*args)[0] for b, args in states.items()}
        print(f"  at {CHECK_STATES} states around q0 (+-{envelope.Q_SPREAD_RAD:g} rad, |qd| <= "
              f"{envelope.QD_MAX_RADPS:g} rad/s, forces +-{envelope.F_MAX:g}):")
        for scalar, bar in (("fixed", envelope.BARS_DB["fixed"]), ("float", envelope.BARS_DB["float"])):
            if not accepted[scalar]:
                continue
            with firmware.FirmwareController(sc, rate, scalar) as fc:
                tau, st = fc.evaluate_many(*states[scalar])
                sat = int(np.count_nonzero(st & firmware.STATUS_SATURATED))
                # Where the fixed step first saturates, per saturated state.
                stages = fc.saturation_stages(*states[scalar]) if scalar == "fixed" and sat else {}
            snr = accuracy.snr_db(ref[scalar], tau)
            where = (" (first in " + ", ".join(f"{name} {k}" for name, k in stages.items()) + ")"
                     if stages else "")
            print(f"    {scalar}: SNR {_db(snr)} dB against the double build (bar {bar:g} dB: "
                  f"{'met' if snr >= bar else 'NOT met'}), {sat} state(s) SATURATED{where}")
    print("  fixed-point formats: the compile-time Q formats of docs/fixed_point.md (they do not "
          "follow the configuration yet: docs/envelope.md)")
    count = measured_step_count(n, nv, sc.law)
    print("  step cost: " + (f"{count:,} Cortex-M4 instructions per step, measured for this shape and "
                             f"law on Table I links with Cartesian dim-3 points (the count depends "
                             f"on the shape, the law and the point types, not on the data: "
                             f"docs/target_step.md)" if count else
                             f"not measured for this shape and law ({STEP_COUNTS_FILE.name})"))
    peer = measured_step_count(n, nv, sc.law, FLOAT_PEER_PRESET)
    if peer:
        print(f"  float peer: {peer:,} instructions per step of the float build on a Cortex-M4F "
              f"(FPU; the largest over the probe states: its count depends a little on the data)")
    if a.write_config:
        out = Path(a.write_config)
        msg = hil.config_message(sc, rate, timeout_periods=sc.timeout_periods or hil.TIMEOUT_PERIODS,
                                 saturation_steps=sc.saturation_steps or hil.SATURATION_STEPS)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(msg.encode())
        print(f"  wrote the LCM-encoded controller_config_t to {out} ({out.stat().st_size} bytes)")
    return 0 if all(accepted.values()) else 1


# ---------------------------------------------------------------------------------- tolerance
def cmd_tolerance(a) -> int:
    from . import tolerance
    return tolerance.main(a)


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    return {"sim": cmd_sim, "demo": cmd_demo, "probe": cmd_probe, "accuracy": cmd_accuracy,
            "bench": cmd_bench, "check": cmd_check, "tolerance": cmd_tolerance}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
