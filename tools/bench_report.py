"""Parser of the benchmark images' line protocol (docs/target.md).

Lines of firmware/board/mps2/kernel_bench.cpp and step_bench.cpp, and of the host's
mpic_kernel_bench_host and mpic_step_bench_host:
    out <kernel> <set> <index> <hex>...        outputs (host and target)
    image <cpu> | calib ... | count <kernel> <set> <n> | stack <kernel> <bytes> | error ...
    case <kernel> <scenario> <law> <joints> <virtual points>   (step image: what it measures)
    stack_used <bytes> <size> | done <status>
Standard library only.
"""
from __future__ import annotations

from dataclasses import dataclass, field

# Issue 4, section 8: one control step of six joints with one virtual end-point under the second
# approach within 42,000 instructions (4 kHz at 168 MHz), goal 16,800 (10 kHz). Shared by
# `./tools/mpic target count` (the report) and tests/target/target_checks.py (the test).
STEP_CLOCK_HZ = 168_000_000
STEP_BAR_RATE_HZ = 4_000
STEP_GOAL_RATE_HZ = 10_000
STEP_BAR_CASE = {"law": "second", "joints": 6, "virtual_points": 1}
STEP_BAR_INSTRUCTIONS = STEP_CLOCK_HZ // STEP_BAR_RATE_HZ    # 42,000
STEP_GOAL_INSTRUCTIONS = STEP_CLOCK_HZ // STEP_GOAL_RATE_HZ  # 16,800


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
