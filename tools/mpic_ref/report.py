"""What the commands print and the demo's report.md: text tables, criteria lines, the demo's
two tables and its report (engines.Result in, text out)."""
from __future__ import annotations

from pathlib import Path


def table(rows, header) -> str:
    """A plain text table: columns left-aligned, two spaces apart, a dashed rule under the header."""
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths))  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def verdict(passed: bool) -> str:
    return "PASS" if passed else "FAIL"


def criteria_lines(crits) -> list[str]:
    return [f"  {verdict(c.passed)}  {c.name}: {c.text}" for c in crits]


def err_cell(errs, point) -> str:
    """A point's max error / peak per axis (max |deviation| where the axis has no target)."""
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


def sim_lines(res, out: str, plots: bool) -> list[str]:
    """What `sim` prints for a judged run: title, criteria, the engine's lines, the files."""
    from .engines import ENGINES

    sc, eng = res.scenario, ENGINES[res.engine]
    return [f"{sc.name}: {sc.title}{eng.label(res)}", *criteria_lines(res.criteria), *eng.lines(res),
            f"wrote {out}/{eng.files}{', plots' if plots else ''} ({res.run.t.size} rows, "
            f"{res.wall_s:.1f} s)"]


# ---------------------------------------------------------------------------------- demo
def demo_intro(engine: str, settings, count: int) -> str:
    """The demo's first line, before its runs."""
    s = settings
    if engine == "hil":
        return (f"HIL, lockstep: {count} scenarios x {s.duration_s:g} s at {s.rate_hz:g} Hz "
                f"(criteria on the first {s.window_s:g} s), each also against its firmware-engine "
                "run ...")
    return (f"reference engine: {count} scenarios x {s.duration_s:g} s at {s.rate_hz:g} Hz "
            f"(criteria on the first {s.window_s:g} s), {s.jobs} processes ...")


def demo_tables(results: dict) -> tuple[str, str]:
    """The per-scenario table and the per-criterion table of the demo."""
    from .engines import ENGINES

    rows, crit_rows = [], []
    for n, res in results.items():
        rate = ENGINES[res.engine].steps_per_s(res)
        rows.append([n, res.scenario.law, err_cell(res.errs, "xe"), err_cell(res.errs, "xv1"),
                     verdict(res.passed), f"{rate:.0f}"])
        crit_rows += [[n, c.name, c.text, verdict(c.passed)] for c in res.criteria]
    header = ["scenario", "law", "end-effector max error / peak", "virtual end-point max error / peak",
              "result", "steps/s"]
    return table(rows, header), table(crit_rows, ["scenario", "criterion", "measured", "result"])


def demo_report(engine: str, settings, results: dict, t1: str, t2: str) -> str:
    """results/report.md of the demo."""
    s = settings
    names = list(results)
    note = ("Errors are max |deviation - analytic target| / peak |target| per axis over the first "
            f"{s.window_s:g} s; where the target deviation is zero (the circle) "
            "or the axis is free, the max |deviation| is shown instead.")
    if engine == "hil":
        transports = {f"{r.info['transport']} ({r.info['lcm_url']})" for r in results.values()}
        how = (f"host-in-the-loop in lockstep: the plant process (host_sim/plant, RK4 with "
               f"{s.substeps} sub-step(s) per period) and the firmware process (fixed-point "
               f"controller) over LCM, {', '.join(sorted(transports))}; steps/s is the plant's "
               "lockstep throughput (control steps per second of wall time). Each run's LCM log is "
               "`<scenario>/run.lcmlog` (replay inside a private network namespace: lcmtypes/README.md)")
    else:
        how = f"reference engine, RK4 with {s.substeps} sub-step(s) per control period"
    lines = [f"# MPIC demo report ({engine} engine)", "",
             f"Command: `./tools/mpic demo{'' if engine == 'hil' else ' --engine ' + engine}` — "
             f"{len(names)} scenarios, {s.duration_s:g} s each at {s.rate_hz:g} Hz, {how}.", "", note, "",
             "```", t1, "```", "", "```", t2, "```", ""]
    for n, res in results.items():
        sc = res.scenario
        files = f"`{n}/trajectory.csv`, `{n}/target.csv`, `{n}/summary.json`"
        if engine == "hil":
            files += f", `{n}/run.lcmlog`"
        lines += [f"## {n}: {sc.title}", "", f"![stick]({n}/stick.png)",
                  f"![displacements]({n}/displacements.png)", "", f"Files: {files}.", ""]
    return "\n".join(lines)


def demo_pil_report(t3: str) -> str:
    """The demo report's section on the Cortex-M4 image in the loop."""
    return "\n".join([
        "## The Cortex-M4 image in the loop", "",
        "The same experiments over their 2-s criteria windows, controlled by the firmware's "
        "Cortex-M4 image (`firmware/app/`, fixed point) under QEMU (`-icount shift=0`), its UART "
        "bridged to LCM by `mpic_serial_bridge` (processor in the loop, lockstep: docs/link.md). "
        "`trajectory.csv vs HIL` compares `pil/<scenario>/trajectory.csv` with the HIL run's "
        "`<scenario>/trajectory.csv` byte for byte; the tick is the image's instructions per "
        "control tick (SysTick under QEMU's instruction clock, to 40 instructions).", "",
        "```", t3, "```", ""])


def write_demo_report(out: Path, text: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "report.md"
    path.write_text(text)
    return path
