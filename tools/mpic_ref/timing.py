"""Timing and jitter of the real-time HIL loop beside the machine's own floor (`bench --jitter`).

Per load (the idle machine, then `stress-ng` on the other CPU) and per rate (1 kHz, 4 kHz):

  * cyclictest (Debian's rt-tests) at the loop's priority, CPU and period, for the same
    duration: the wake-up latency this machine gives a periodic SCHED_FIFO thread;
  * per scenario, a triggered real-time HIL run (hil.run_hil, mode "triggered": the firmware
    ticks on each state's arrival, a watchdog when none came) with both processes at that
    priority on that CPU, read back from the plant's per-period CSV:
      - the plant's wake-up latency at each release (its periodic loop: the same measurement
        as cyclictest's),
      - the firmware's wake-up, from the state's publication to the start of its tick,
      - the period (release to release as the plant woke), the firmware's compute time, and
        the round trip (state published -> its command received),
      - periods without a fresh command (plant), deadline misses and state timeouts (the
        firmware's telemetry);
  * a histogram (PNG) per run.

Wall-clock numbers: a benchmark, never asserted by a test (docs/timing.md).
"""
from __future__ import annotations

import contextlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from . import hil, report, scenarios

SCENARIOS = ("fig7", "fig12")
RATES_HZ = (1000.0, 4000.0)
DURATION_S = 60.0
PRIORITY = 80               # SCHED_FIFO priority of the plant, the node and cyclictest
CPU = "1"                   # the CPU they share; the load runs on the other one
LOAD_CPU = "0"
# The plant's integrator step stays at most this long whatever the rate [s]: 10 RK4 sub-steps
# per period at 1 kHz (sim's default is 2), so that the plant's physics takes its realistic share
# of each period and a command's arrival within the period is resolved to a tenth of it.
MAX_SUBSTEP_S = 1e-4
# cyclictest's histogram: 1-us buckets up to this latency [us] (beyond: counted as overflows,
# their largest value is the reported maximum).
HIST_MAX_US = 5000
PERCENTILES = (50.0, 99.0, 99.9)
# The runs' state timeout [s]: 10 ms (10 periods at 1 kHz, 40 at 4 kHz), so that a stall of
# the machine of a few milliseconds (cyclictest sees them here too) shows as periods without a
# fresh command rather than tripping the latched safe mode for the rest of the run.
TIMEOUT_S = 0.01
NS_PER_US = 1e3


class TimingError(RuntimeError):
    """A failure of the timing benchmark with a message for the user."""


def substeps_for(rate_hz: float) -> int:
    """RK4 sub-steps per control period so that the integrator's step is <= MAX_SUBSTEP_S."""
    return max(1, int(np.ceil(1.0 / (rate_hz * MAX_SUBSTEP_S) - 1e-9)))


def timeout_periods_for(rate_hz: float) -> int:
    """The state timeout of TIMEOUT_S in control periods."""
    return max(hil.TIMEOUT_PERIODS, int(round(TIMEOUT_S * rate_hz)))


def stats_us(values_ns: np.ndarray) -> dict:
    """p50 / p99 / p99.9 / max of values [ns] in [us] (NaN where there are none)."""
    v = np.asarray(values_ns, float)
    v = v[np.isfinite(v)]
    out = {f"p{p:g}": (float(np.percentile(v, p)) / NS_PER_US if v.size else float("nan"))
           for p in PERCENTILES}
    out["max"] = float(v.max()) / NS_PER_US if v.size else float("nan")
    out["count"] = int(v.size)
    return out


def histogram_percentile(counts: np.ndarray, p: float) -> float:
    """The p-th percentile of latencies given as counts per 1-us bucket (bucket i = i us)."""
    total = counts.sum()
    if total == 0:
        return float("nan")
    # The rank of the p-th percentile among the samples (the 1e-9 absorbs the rounding of
    # p / 100 * total, e.g. 0.999 * 1000 = 999.0000000000001), and the bucket holding it.
    rank = max(1, int(np.ceil(p / 100.0 * total - 1e-9)))
    idx = int(np.searchsorted(np.cumsum(counts), rank))
    return float(min(idx, counts.size - 1))


def parse_cyclictest(text: str) -> tuple[dict, np.ndarray]:
    """cyclictest -q -h N output: its histogram (1-us buckets) and summary -> our statistics [us]."""
    counts = np.zeros(HIST_MAX_US + 1, np.int64)
    for line in text.splitlines():
        m = re.match(r"^(\d{6,})\s+(\d+)", line)
        if m and int(m.group(1)) <= HIST_MAX_US:
            counts[int(m.group(1))] += int(m.group(2))
    mx = re.search(r"# Max Latencies:\s+(\d+)", text)
    overflows = re.search(r"# Histogram Overflows:\s+(\d+)", text)
    if mx is None or counts.sum() == 0:
        raise TimingError("cyclictest printed no histogram:\n" + text[-400:])
    out = {f"p{p:g}": histogram_percentile(counts, p) for p in PERCENTILES}
    out["max"] = float(mx.group(1))
    out["count"] = int(counts.sum()) + (int(overflows.group(1)) if overflows else 0)
    return out, counts


def run_cyclictest(rate_hz: float, duration_s: float, priority: int, cpu: str) -> tuple[dict, np.ndarray]:
    """cyclictest at the loop's period, priority and CPU, memory locked (it also holds PM QoS
    at 0 us, as the plant and the node do)."""
    exe = shutil.which("cyclictest")
    if exe is None:
        raise TimingError("cyclictest not found: it comes with Debian's rt-tests "
                          "(`./tools/mpic setup` installs it)")
    interval_us = int(round(1e6 / rate_hz))
    cmd = [exe, "-m", "-q", "-p", str(priority), "-a", cpu, "-i", str(interval_us),
           "-D", f"{int(round(duration_s))}s", "-h", str(HIST_MAX_US)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=duration_s + 60)
    if r.returncode != 0:
        raise TimingError(f"{' '.join(cmd)} failed (exit {r.returncode}): {r.stderr.strip()[-300:]}")
    return parse_cyclictest(r.stdout)


class Load:
    """stress-ng on LOAD_CPU while the context is open (CPU and memory workers)."""

    def __init__(self, duration_s: float):
        self.duration_s = duration_s
        self.proc = None

    def __enter__(self):
        exe = shutil.which("stress-ng")
        if exe is None:
            raise TimingError("stress-ng not found: it comes with Debian's stress-ng "
                              "(`./tools/mpic setup` installs it)")
        self.cmd = [exe, "--cpu", "1", "--vm", "1", "--vm-bytes", "128M", "--taskset", LOAD_CPU,
                    "--timeout", f"{int(self.duration_s) + 5}s", "--quiet"]
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return self

    def __exit__(self, *exc):
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return False


def loop_run(name: str, rate_hz: float, duration_s: float, priority: int, cpu: str, work: Path) -> dict:
    """One triggered real-time HIL run; its per-period timings and counters."""
    sc = scenarios.get(name)
    _, info = hil.run_hil(sc, rate_hz, duration_s, substeps_for(rate_hz), work, mode="triggered",
                          transport="netns", rt_priority=priority, cpus=cpu,
                          timeout_periods=timeout_periods_for(rate_hz))
    cols = hil.read_plant_csv(Path(info["files"]["plant_csv"]), sc.arm.n)
    period_ns = 1e9 / rate_hz
    wake = cols["wake_ns"]
    fresh = cols["fresh"]
    tel = info["telemetry"] or {}
    launcher = (work / "hil" / "launcher.log").read_text()
    refused = [ln for ln in launcher.splitlines() if "not applied" in ln]
    return {
        "scenario": name, "rate_hz": rate_hz, "periods": int(wake.size),
        "periods_without_fresh_command": int(info["plant"].get("periods_without_fresh_command", -1)),
        "deadline_misses": tel.get("overruns"), "timeouts": tel.get("timeouts"),
        "rt_refused": refused,
        "wake_us": stats_us(wake[1:]),
        "node_wake_us": stats_us(cols["node_wake_ns"][fresh]),
        "period_us": stats_us(period_ns + np.diff(wake)),
        "compute_us": stats_us(cols["compute_ns"][fresh]),
        "rtt_us": stats_us(cols["latency_ns"][fresh]),
        "_series": {"wake": wake[1:] / NS_PER_US, "node_wake": cols["node_wake_ns"][fresh] / NS_PER_US,
                    "period": (period_ns + np.diff(wake)) / NS_PER_US,
                    "compute": cols["compute_ns"][fresh] / NS_PER_US,
                    "rtt": cols["latency_ns"][fresh] / NS_PER_US},
    }


def plot_run(run: dict, cyc_counts: np.ndarray, title: str, path: Path) -> None:
    """Histograms of one run (log counts): wake-ups beside cyclictest's, period, compute, round trip."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s = run["_series"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    ax = axes[0][0]
    hi = max(float(np.max(s["wake"], initial=1)), float(np.max(s["node_wake"], initial=1)))
    bins = np.arange(0, min(hi, HIST_MAX_US) + 2, max(1.0, hi / 200))
    ax.hist(s["wake"], bins=bins, histtype="step", label="plant's periodic wake-up")
    ax.hist(s["node_wake"], bins=bins, histtype="step", label="firmware: state published -> tick")
    nz = np.nonzero(cyc_counts)[0]
    if nz.size:
        ax.hist(np.arange(cyc_counts.size), bins=bins, weights=cyc_counts, histtype="step",
                label="cyclictest (same priority, CPU, period)")
    ax.set_xlabel("wake-up latency [us]")
    ax.legend(fontsize=7)
    for a, key, label in ((axes[0][1], "period", "period, release to release [us]"),
                          (axes[1][0], "compute", "firmware compute (validate + step + limits) [us]"),
                          (axes[1][1], "rtt", "round trip, state published -> command received [us]")):
        a.hist(s[key], bins=200, histtype="step")
        a.set_xlabel(label)
    for a in axes.flat:
        a.set_yscale("log")
        a.set_ylabel("periods")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run_bench(out_dir: Path, names=SCENARIOS, rates=RATES_HZ, duration_s=DURATION_S,
              priority=PRIORITY, cpu=CPU, loads=("idle", "loaded"), progress=print) -> dict:
    """The whole benchmark; writes out_dir/jitter.json and the PNGs, returns the results."""
    if not hil.can_make_netns():
        raise TimingError("the real-time HIL runs need a private network namespace (root)")
    out_dir.mkdir(parents=True, exist_ok=True)
    results = {"duration_s": duration_s, "priority": priority, "cpu": cpu, "load_cpu": LOAD_CPU,
               "runs": []}
    for load in loads:
        for rate in rates:
            load_ctx = Load(duration_s * (1 + len(names)) + 30) if load == "loaded" else contextlib.nullcontext()
            with load_ctx:
                progress(f"jitter: {load}, {rate:g} Hz: cyclictest for {duration_s:g} s ...")
                cyc, counts = run_cyclictest(rate, duration_s, priority, cpu)
                for name in names:
                    progress(f"jitter: {load}, {rate:g} Hz: {name}, triggered HIL for {duration_s:g} s ...")
                    r = loop_run(name, rate, duration_s, priority, cpu,
                                 out_dir / f"{load}_{int(rate)}hz_{name}")
                    r["load"] = load
                    r["cyclictest_us"] = cyc
                    r["wake_ratio_p99_9"] = r["wake_us"]["p99.9"] / max(cyc["p99.9"], 1.0)
                    r["node_wake_ratio_p99_9"] = r["node_wake_us"]["p99.9"] / max(cyc["p99.9"], 1.0)
                    png = out_dir / f"jitter_{load}_{int(rate)}hz_{name}.png"
                    plot_run(r, counts, f"{name}, {rate:g} Hz, {load}, {duration_s:g} s, SCHED_FIFO "
                                        f"{priority} on CPU {cpu}", png)
                    r["plot"] = str(png)
                    del r["_series"]
                    results["runs"].append(r)
    (out_dir / "jitter.json").write_text(json.dumps(results, indent=2) + "\n")
    return results


def table(results: dict) -> str:
    """The benchmark's table (docs/timing.md)."""
    rows = []
    for r in results["runs"]:
        c, w, nw, rt = r["cyclictest_us"], r["wake_us"], r["node_wake_us"], r["rtt_us"]
        rows.append([r["load"], f"{r['rate_hz']:g}", r["scenario"], f"{r['periods']}",
                     f"{r['periods_without_fresh_command']}", f"{r['deadline_misses']}", f"{r['timeouts']}",
                     f"{c['p50']:.0f}/{c['p99.9']:.0f}/{c['max']:.0f}",
                     f"{w['p50']:.0f}/{w['p99.9']:.0f}/{w['max']:.0f}",
                     f"{nw['p50']:.0f}/{nw['p99.9']:.0f}/{nw['max']:.0f}",
                     f"{r['wake_ratio_p99_9']:.2f} / {r['node_wake_ratio_p99_9']:.2f}",
                     f"{r['period_us']['p50']:.0f}/{r['period_us']['max']:.0f}",
                     f"{r['compute_us']['p50']:.0f}/{r['compute_us']['p99.9']:.0f}",
                     f"{rt['p50']:.0f}/{rt['p99']:.0f}/{rt['p99.9']:.0f}/{rt['max']:.0f}"])
    return report.table(rows, ["load", "Hz", "scenario", "periods", "no fresh cmd", "misses",
                               "timeouts", "cyclictest p50/p99.9/max", "plant wake p50/p99.9/max",
                               "fw wake p50/p99.9/max", "p99.9 ratio plant / fw", "period p50/max",
                               "compute p50/p99.9", "rtt p50/p99/p99.9/max"])


def main_bench(a) -> int:
    """`bench --jitter`: run, print the table, say where the files are."""
    out = Path(a.out_dir or "results/jitter")
    names = tuple(a.scenario or SCENARIOS)
    rates = tuple(a.jitter_rates or RATES_HZ)
    loads = ("idle",) if a.no_load else ("idle", "loaded")
    try:
        res = run_bench(out, names, rates, a.jitter_duration, a.priority, a.cpu, loads,
                        progress=lambda s: print(s, file=sys.stderr, flush=True))
    except (TimingError, hil.HilError) as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    print(f"Triggered real-time HIL, {a.jitter_duration:g} s per run, SCHED_FIFO {a.priority} on CPU "
          f"{a.cpu} (plant, firmware node and cyclictest); loaded: stress-ng on CPU {LOAD_CPU}. [us]")
    print(table(res))
    print("plant wake: how late the plant's periodic loop woke at each release (cyclictest's "
          "measurement); fw wake: state published -> the firmware's tick started; ratio: p99.9 "
          "over cyclictest's p99.9.")
    for r in res["runs"]:
        if r["rt_refused"]:
            print(f"{r['scenario']}: real-time settings not applied: {'; '.join(r['rt_refused'])}")
    print(f"wrote {out / 'jitter.json'} and {len(res['runs'])} histograms (jitter_*.png) in {out}")
    return 0
