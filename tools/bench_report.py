"""Parser of the benchmark images' line protocol (docs/target.md).

Lines of firmware/board/mps2/kernel_bench.cpp and step_bench.cpp, and of the host's
mpic_kernel_bench_host and mpic_step_bench_host:
    out <kernel> <set> <index> <hex>...        outputs (host and target)
    image <cpu> | calib ... | count <kernel> <set> <n> | stack <kernel> <bytes> | error ...
    case <kernel> <scenario> <law> <joints> <virtual points>   (step image: what it measures)
    stack_used <bytes> <size> | done <status>
It also formats what `./tools/mpic target count` prints from the parsed reports (the
kernel and control-step count tables and the step's bar verdicts): tools/mpic runs the images
and prints these blocks. Standard library only.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from types import SimpleNamespace

# The bar of the control step: one step of six joints with one virtual end-point under the
# second approach within 42,000 instructions (4 kHz at 168 MHz), goal 16,800 (10 kHz). The one
# definition, for `./tools/mpic target count` (the report below) and tests/target/target_checks.py
# (the test).
STEP_CLOCK_HZ = 168_000_000
STEP_BAR_RATE_HZ = 4_000
STEP_GOAL_RATE_HZ = 10_000
STEP_BAR_CASE = {"law": "second", "joints": 6, "virtual_points": 1}
STEP_BAR_INSTRUCTIONS = STEP_CLOCK_HZ // STEP_BAR_RATE_HZ    # 42,000
STEP_GOAL_INSTRUCTIONS = STEP_CLOCK_HZ // STEP_GOAL_RATE_HZ  # 16,800
# The step-cost bars and goals per law and controller size (law, N, NV) -> (what, bar, goal)
# [instructions of one step]: the control rate each allows at 168 MHz (first approach 2 kHz /
# 4 kHz, second 8 kHz / 10 kHz, conventional 10 kHz / 14 kHz, the three-joint second approach
# 10 kHz / 16.8 kHz), measured against the worst probe state of each scenario of that size.
STEP_COST_BARS = {
    ("first", 6, 1): ("first approach", STEP_CLOCK_HZ // 2_000, STEP_CLOCK_HZ // 4_000),
    ("second", 6, 1): ("second approach", STEP_CLOCK_HZ // 8_000, STEP_CLOCK_HZ // 10_000),
    ("conventional", 6, 1): ("conventional", STEP_CLOCK_HZ // 10_000, STEP_CLOCK_HZ // 14_000),
    ("second", 3, 1): ("second approach, N = 3", STEP_CLOCK_HZ // 10_000, STEP_CLOCK_HZ // 16_800),
}


# The STEP_COST_BARS asserted by tests/target's budget test on every fixed-point core: all
# of them (the step meets every bar; a bar not met would be reported by `target count` only).
ASSERTED_COST_BARS = tuple(STEP_COST_BARS)


@dataclass(frozen=True)
class StepCase:
    """A `case` line of the step image: the scenario a step kernel runs."""
    kernel: str
    scenario: str
    law: str
    joints: int
    virtual_points: int


@dataclass
class BenchReport:
    cpu: str | None = None
    out_lines: list[str] = field(default_factory=list)
    # (kernel, input set) -> instructions per call, in the order printed
    counts: dict[tuple[str, int], int] = field(default_factory=dict)
    # kernel -> stack bytes of one call (deepest over its input sets)
    stacks: dict[str, int] = field(default_factory=dict)
    loop5x1000_ticks: int | None = None
    nops: dict[int, int] = field(default_factory=dict)       # M -> count of M nops
    wrap_nops: dict[int, int] = field(default_factory=dict)  # the same across a counter wrap
    overhead_ticks: int | None = None
    errors: list[str] = field(default_factory=list)
    # step image: kernel -> its scenario, in the order printed
    cases: dict[str, StepCase] = field(default_factory=dict)
    stack_used: int | None = None
    stack_size: int | None = None
    done_status: int | None = None
    unknown: list[str] = field(default_factory=list)

    def kernels(self) -> list[str]:
        """Kernel names in the order their counts were printed."""
        return list(dict.fromkeys(k for k, _ in self.counts))


def parse(text: str) -> BenchReport:
    r = BenchReport()
    for line in text.splitlines():
        f = line.split()
        if not f:
            continue
        tag = f[0]
        if tag == "out":
            r.out_lines.append(" ".join(f))
        elif tag == "image" and len(f) == 2:
            r.cpu = f[1]
        elif tag == "count" and len(f) == 4:
            r.counts[(f[1], int(f[2]))] = int(f[3])
        elif tag == "stack" and len(f) == 3:
            r.stacks[f[1]] = int(f[2])
        elif tag == "calib" and len(f) == 3 and f[1] == "loop5x1000_ticks":
            r.loop5x1000_ticks = int(f[2])
        elif tag == "calib" and len(f) == 4 and f[1] == "nops":
            r.nops[int(f[2])] = int(f[3])
        elif tag == "calib" and len(f) == 4 and f[1] == "wrap_nops":
            r.wrap_nops[int(f[2])] = int(f[3])
        elif tag == "calib" and len(f) == 4 and f[1] == "overhead":
            r.overhead_ticks = int(f[2])
        elif tag == "case" and len(f) == 6:
            r.cases[f[1]] = StepCase(f[1], f[2], f[3], int(f[4]), int(f[5]))
        elif tag == "error":
            r.errors.append(line)
        elif tag == "stack_used" and len(f) == 3:
            r.stack_used, r.stack_size = int(f[1]), int(f[2])
        elif tag == "done" and len(f) == 2:
            r.done_status = int(f[1])
        else:
            r.unknown.append(line)
    return r


# ---------------------------------------------------------------------------------- target count
# A block of the `target count` output: a NOTE line (tools/mpic prints it as its own message,
# "mpic: ...") or a TABLE (printed as it is).
NOTE = "note"
TABLE = "table"


@dataclass
class CountReport:
    blocks: list[tuple[str, str]] = field(default_factory=list)
    data_dependent: bool = False  # some count differs between the input sets of a kernel

    def note(self, text: str) -> None:
        self.blocks.append((NOTE, text))

    def table(self, text: str) -> None:
        self.blocks.append((TABLE, text))


def markdown_table(header: list[str], rows: list[list[str]], text_columns: int = 1) -> str:
    """A Markdown table: the first text_columns left-aligned, the rest right-aligned."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) if i < text_columns else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(cells, widths))) + " |"

    rule = "|" + "|".join("-" * (w + 1) + ("-" if i < text_columns else ":")
                          for i, w in enumerate(widths)) + "|"
    return "\n".join([line(header), rule, *(line(row) for row in rows)])


def count_cells(reports: dict[str, BenchReport], kernels: list[str]) -> tuple[
        dict[tuple[str, str], str], dict[tuple[str, str], int], bool]:
    """Per (kernel, preset): the table cell ("a/b/c (!)" if the input sets differ), the largest
    count, and whether any kernel's count is data-dependent."""
    cells: dict[tuple[str, str], str] = {}
    worst: dict[tuple[str, str], int] = {}
    data_dependent = False
    for preset, report in reports.items():
        for kernel in kernels:
            per_set = [n for (k, _), n in sorted(report.counts.items()) if k == kernel]
            if not per_set:
                cells[kernel, preset] = "-"
                continue
            worst[kernel, preset] = max(per_set)
            if len(set(per_set)) == 1:
                cells[kernel, preset] = f"{per_set[0]:,}"
            else:
                cells[kernel, preset] = "/".join(f"{n:,}" for n in per_set) + " (!)"
                data_dependent = True
    return cells, worst, data_dependent


def range_cell(counts: list[int]) -> str:
    """The cell of a count that may depend on the data (the float peer's): "hi", or "lo-hi"."""
    lo, hi = min(counts), max(counts)
    return f"{hi:,}" if lo == hi else f"{lo:,}-{hi:,}"


def stack_cell(report: BenchReport, kernel: str) -> str:
    return f"{report.stacks[kernel]:,}" if kernel in report.stacks else "-"


def kernel_count_report(presets: list[str], reports: dict[str, BenchReport]) -> CountReport:
    """The kernel image's table: instructions and stack bytes per call, per preset."""
    out = CountReport()
    kernels = list(dict.fromkeys(k for r in reports.values() for k in r.kernels()))
    cells, _, out.data_dependent = count_cells(reports, kernels)
    out.note("instructions per call under QEMU (-icount shift=0: SysTick deltas over 40 calls, "
             "net of an empty call); stack bytes of one call")
    out.table(markdown_table(["kernel", *presets, *(f"stack {p} [B]" for p in presets)],
                             [[k, *(cells[k, p] for p in presets),
                               *(stack_cell(reports[p], k) for p in presets)] for k in kernels]))
    for preset, report in reports.items():
        out.note(f"{preset} ({report.cpu}): 5-instruction loop x 1000 = {report.loop5x1000_ticks} "
                 f"SysTick ticks; stack used {report.stack_used} of {report.stack_size} bytes")
    return out


def step_verdict(n: int) -> str:
    """A step's instruction count against the bar and the goal."""
    return ("goal met" if n <= STEP_GOAL_INSTRUCTIONS else
            "bar met, goal not" if n <= STEP_BAR_INSTRUCTIONS else "bar NOT met")


def step_cases_and_cells(reports: dict[str, BenchReport], out: CountReport) -> tuple[
        dict[str, StepCase], list[str], dict[tuple[str, str], str], dict[tuple[str, str], int]]:
    """A step image's cases (kernel -> StepCase) and kernels over all presets, with
    count_cells' cells and largest counts; sets out.data_dependent."""
    cases: dict[str, StepCase] = {}
    for report in reports.values():
        cases.update(report.cases)
    kernels = list(dict.fromkeys(k for r in reports.values() for k in r.kernels()))
    cells, worst, out.data_dependent = count_cells(reports, kernels)
    return cases, kernels, cells, worst


def step_count_report(presets: list[str], steps: dict[str, BenchReport]) -> CountReport:
    """The step image's table (one control step per scenario) and the bar case's verdicts."""
    out = CountReport()
    cases, kernels, cells, worst = step_cases_and_cells(steps, out)
    out.note("control step: instructions of ONE Controller<Fixed<25>, N, NV>::step() under QEMU "
             "(the same counting), for each probe state of the scenario; stack bytes of one step")
    rows = []
    for k in kernels:
        c = cases.get(k)
        rows.append([c.scenario if c else k, c.law if c else "?", str(c.joints) if c else "?",
                     str(c.virtual_points) if c else "?", *(cells[k, p] for p in presets),
                     *(stack_cell(steps[p], k) for p in presets)])
    out.table(markdown_table(["scenario", "law", "N", "NV", *presets,
                              *(f"stack {p} [B]" for p in presets)], rows, text_columns=2))
    bar, goal = STEP_BAR_INSTRUCTIONS, STEP_GOAL_INSTRUCTIONS
    out.note(f"bar: <= {bar:,} instructions per step ({STEP_BAR_RATE_HZ // 1000} kHz at "
             f"{STEP_CLOCK_HZ // 1_000_000} MHz), goal <= {goal:,} ({STEP_GOAL_RATE_HZ // 1000} kHz), "
             f"for {STEP_BAR_CASE['joints']} joints, {STEP_BAR_CASE['virtual_points']} virtual "
             f"end-point, {STEP_BAR_CASE['law']} approach (instructions, not cycles):")
    for k in kernels:
        c = cases.get(k)
        if c is None or (c.law, c.joints, c.virtual_points) != tuple(STEP_BAR_CASE.values()):
            continue
        parts = []
        for p in presets:
            n = worst.get((k, p))
            if n is not None:
                parts.append(f"{p} {n:,} = {n / bar:.2f} x bar, {n / goal:.2f} x goal "
                             f"({step_verdict(n)})")
        out.note(f"  {c.scenario}: " + "; ".join(parts))
    cost_rows = []
    for (law, n, nv), (what, cost_bar, cost_goal) in STEP_COST_BARS.items():
        ks = [k for k in kernels if (c := cases.get(k)) is not None and (c.law, c.joints, c.virtual_points) == (law, n, nv)]
        if not ks:
            continue
        row = [what, ", ".join(cases[k].scenario for k in ks)]
        for p in presets:
            counts = [worst[k, p] for k in ks if (k, p) in worst]
            if not counts:
                row.append("-")
                continue
            m = max(counts)
            row.append(f"{m:,} ({'goal met' if m <= cost_goal else 'bar met' if m <= cost_bar else 'NOT met'})")
        cost_rows.append(row + [f"{cost_bar:,}", f"{cost_goal:,}"])
    if cost_rows:
        out.note("step cost per law (the largest count of the law's scenarios) against its bar and goal "
                 "(set for the Cortex-M4; other presets for comparison):")
        out.table(markdown_table(["law", "scenarios", *presets, "bar", "goal"], cost_rows, text_columns=2))
    for preset, report in steps.items():
        out.note(f"{preset} step image: stack used {report.stack_used} of {report.stack_size} bytes")
    return out


SHAPE_LAWS = ("conventional", "first", "second")


def shape_counts_data_dependent(shapes: dict[str, BenchReport]) -> bool:
    """True if some shape case's count differs between its probe states (count_cells)."""
    kernels = list(dict.fromkeys(k for r in shapes.values() for k in r.kernels()))
    return count_cells(shapes, kernels)[2]


def shape_count_report(presets: list[str], shapes: dict[str, BenchReport],
                       float_presets: set[str] = frozenset()) -> CountReport:
    """The shape image's tables: per preset, the instructions of one control step for every
    controller size (N, NV) by law, the largest over the probe states ("a/b/c (!)" if they
    differ; for float_presets, the float peer whose count may depend on the data, "min-max"),
    and the control rate that count allows at one instruction per cycle at STEP_CLOCK_HZ (an
    upper bound: cycles >= instructions)."""
    out = CountReport()
    cases, _, cells, worst = step_cases_and_cells(shapes, out)
    for preset in float_presets & set(shapes):
        for k in {k for k, _ in shapes[preset].counts}:
            cells[k, preset] = range_cell([n for (kk, _), n in shapes[preset].counts.items() if kk == k])
    out.note("control step per controller size and law: instructions of ONE "
             "Controller<Fixed<25>, N, NV>::step() under QEMU on Table I links with the six-joint "
             "scenarios' targets (tools/gen_step_cases.py --shapes), the same for every probe "
             "state unless marked (!); in brackets the rate [kHz] at one instruction per cycle at "
             f"{STEP_CLOCK_HZ // 1_000_000} MHz (an upper bound)")
    sizes = list(dict.fromkeys((c.joints, c.virtual_points) for c in cases.values()))
    by_shape = {(c.joints, c.virtual_points, c.law): c.kernel for c in cases.values()}
    for preset in presets:
        rows = []
        for n, nv in sizes:
            row = [str(n), str(nv)]
            for law in SHAPE_LAWS:
                k = by_shape.get((n, nv, law))
                if k is None or (k, preset) not in worst:
                    row.append("-")
                    continue
                row.append(f"{cells[k, preset]} ({STEP_CLOCK_HZ / worst[k, preset] / 1000:.1f})")
            rows.append(row)
        out.note(f"{preset}:" if preset not in float_presets else
                 f"{preset} (the float peer: Controller<float, N, NV>::step() on the FPv4-SP FPU; "
                 "min-max over the probe states):")
        out.table(markdown_table(["N", "NV", *SHAPE_LAWS], rows, text_columns=2))
    for preset, report in shapes.items():
        out.note(f"{preset} shape image: stack used {report.stack_used} of {report.stack_size} bytes")
    return out


SHAPE_COUNTS_COMMAND = "./tools/mpic target count --shapes --json tools/mpic_ref/step_counts.json"


def shape_counts_json(shapes: dict[str, BenchReport]) -> str:
    """The shape image's counts as JSON text (sorted, so a rerun writes the same bytes): per
    preset, case name n<N>v<NV>_<law> -> the largest count over its probe states."""
    counts = {}
    for preset, report in shapes.items():
        per = {}
        for kernel, case in report.cases.items():
            n = [c for (k, _), c in report.counts.items() if k == kernel]
            if n:
                per[case.scenario] = max(n)
        counts[preset] = per
    doc = {"command": SHAPE_COUNTS_COMMAND,
           "what": "instructions of one Controller<Fixed<25>, N, NV>::step() under QEMU (-icount "
                   "shift=0), the largest over the probe states, for Table I links with the "
                   "six-joint scenarios' targets (Cartesian dim-3 points; tools/gen_step_cases.py "
                   "--shapes); on cortex-m4f the float peer, Controller<float, N, NV>::step() on "
                   "the FPU",
           "instructions": counts}
    return json.dumps(doc, indent=2, sort_keys=True) + "\n"


def ratio_range(a: float, b: float) -> str:
    """Two ratios as "a" if they round alike, else "min-max"."""
    lo, hi = f"{min(a, b):.2f}", f"{max(a, b):.2f}"
    return lo if lo == hi else f"{lo}-{hi}"


def peer_report(fixed: dict[str, BenchReport], peers: dict[str, BenchReport],
                cycles: dict[str, dict], out_lines: int) -> CountReport:
    """The float peer against the fixed-point step: per scenario, the instructions of one step
    of each (the float step's range over the probe states: its code branches on the data),
    the estimated cycles of one traced step (cycle_estimate.step_estimates: preset -> kernel
    -> Estimate, low..high) and the rate they allow at STEP_CLOCK_HZ; the fixed-point step is
    the one on the same core (the peer's `image` cpu), and out_lines is the number of `out`
    lines checked equal to the host float build."""
    out = CountReport()
    mhz = STEP_CLOCK_HZ // 1_000_000
    for peer, report in peers.items():
        ref = next((p for p, r in fixed.items() if r.cpu == report.cpu), None)
        out.note(f"float peer {peer}: the float build of the same step (Controller<float, N, NV>"
                 f"::step(), FPv4-SP FPU) under QEMU; its {out_lines} out lines equal the host "
                 "float build's bit for bit")
        def span(e) -> str:
            return f"{e.low:,}-{e.high:,}" if e else "-"

        def rate(e) -> str:
            return f"{STEP_CLOCK_HZ / e.high / 1e3:.1f}-{STEP_CLOCK_HZ / e.low / 1e3:.1f}" if e else "-"

        # (header, needs the fixed-point step, the cell from a row's values)
        columns = [
            (f"{ref} fixed [instr]", True, lambda v: f"{v.f_hi:,}" if v.f_hi else "-"),
            (f"{peer} float [instr]", False, lambda v: v.float_cell),
            ("fixed / float", True, lambda v: f"{v.f_hi / v.hi:.2f}" if v.f_hi else "-"),
            (f"{ref} fixed [cycles]", True, lambda v: span(v.e_fixed)),
            (f"{peer} float [cycles]", False, lambda v: span(v.e_float)),
            ("fixed / float cycles", True,
             lambda v: ratio_range(v.e_fixed.low / v.e_float.low, v.e_fixed.high / v.e_float.high)
             if v.e_fixed and v.e_float else "-"),
            ("fixed max rate [kHz]", True, lambda v: rate(v.e_fixed)),
            ("float max rate [kHz]", False, lambda v: rate(v.e_float)),
        ]
        columns = [c for c in columns if ref or not c[1]]
        header = ["scenario", "law", "N", "NV"] + [name for name, _, _ in columns]
        rows = []
        for kernel, case in report.cases.items():
            counts = [n for (k, _), n in report.counts.items() if k == kernel]
            if not counts:
                continue
            fixed_counts = [n for (k, _), n in fixed[ref].counts.items() if k == kernel] if ref else []
            values = SimpleNamespace(
                hi=max(counts), float_cell=range_cell(counts),
                f_hi=max(fixed_counts) if fixed_counts else None,
                e_fixed=cycles.get(ref, {}).get(kernel) if ref else None,
                e_float=cycles.get(peer, {}).get(kernel))
            rows.append([case.scenario, case.law, str(case.joints), str(case.virtual_points)] +
                        [cell(values) for _, _, cell in columns])
        out.table(markdown_table(header, rows, text_columns=2))
        out.note(f"cycles: one traced step (the first probe state) priced by the Cortex-M4 TRM's "
                 f"timing, low-high bounds of tools/cycle_estimate.py's model (zero wait states); "
                 f"max rate = {mhz} MHz / cycles; fixed / float cycles: low / low and high / "
                 "high; > 1: the float step on the FPU is faster")
        out.note(f"{peer} step image: stack used {report.stack_used} of {report.stack_size} bytes")
    return out


def timing_verdict(data_dependent: bool) -> str:
    """The last line of `target count`."""
    return ("(!) count differs between input sets: the timing is data-dependent" if data_dependent
            else "every count is the same for every input set (data-independent timing)")
