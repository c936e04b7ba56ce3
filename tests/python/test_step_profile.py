"""tools/step_profile.py's attribution of a traced step to the stages of Controller::compute.

A synthetic trace (symbols, addr2line frames and a PC sequence as QEMU would log them) with a
stage inlined into compute, an out-of-line function called from inside that inlined stage, a
second inlined stage and instructions around the step: each instruction must land on the stage
it ran under, inclusive of what the stage calls.
"""
from __future__ import annotations

from array import array

import step_profile

RUN = "mpic::bench::step::StepSlot<6, 1>::run()"
COMPUTE = "mpic::control::Controller<mpic::fx::Fixed<25>, 6, 1>::compute(Sample const&, Command&)"
MOBILITY = "void mpic::control::task_mobility<mpic::fx::Fixed<25>, 6, 1>(Params const&)"
LIMITS = "void mpic::control::apply_limits<mpic::fx::Fixed<25>, 6, 1>(Params const&)"
CHOLESKY = "mpic::linalg::cholesky_factor<mpic::fx::Fixed<22>, 6>(Mat const&)"

SYMS = [(0x100, 0x110, RUN), (0x200, 0x300, COMPUTE), (0x400, 0x420, CHOLESKY)]
STARTS = [s for s, _, _ in SYMS]
FRAMES = {  # innermost first, as addr2line -i prints them
    0x100: [(RUN, "step.hpp", 40)],
    0x200: [(COMPUTE, "controller.hpp", 10)],
    0x210: [(MOBILITY, "task_space.hpp", 72), (COMPUTE, "controller.hpp", 20)],
    0x220: [(MOBILITY, "task_space.hpp", 75), (COMPUTE, "controller.hpp", 20)],  # calls cholesky
    0x400: [(CHOLESKY, "cholesky.hpp", 5)],
    0x230: [(LIMITS, "limits.hpp", 60), (COMPUTE, "controller.hpp", 30)],
}
TRACE = [0x100, 0x200, 0x210, 0x220, 0x400, 0x400, 0x220, 0x230, 0x100]


def test_instructions_land_on_the_stage_they_ran_under():
    by_stage, by_line, by_symbol, innermost, order = step_profile.profile(
        array("L", TRACE), STARTS, SYMS, FRAMES)
    assert order == ["compute", "task_mobility", "apply_limits"]
    assert by_stage == {step_profile.AROUND: 2, "compute": 1, "task_mobility": 5, "apply_limits": 1}
    # The out-of-line Cholesky counts at the line of task_mobility that calls it.
    assert by_line["task_mobility", "task_space.hpp", 75] == 4
    assert by_line["task_mobility", "task_space.hpp", 72] == 1
    assert by_symbol["mpic::linalg::cholesky_factor"] == 2
    assert by_symbol["mpic::control::Controller::compute"] == 5
    assert innermost["mpic::control::task_mobility"] == 3
