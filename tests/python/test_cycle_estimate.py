"""tools/cycle_estimate.py's pricing of a traced instruction sequence by the Cortex-M4 TRM's
timing: a synthetic disassembly and trace with one instance of every rule (a pipelined and a
dependent load, a store after a load, a taken and a not-taken branch, an IT block with its
conditional instructions, a POP that loads PC, a long multiply, a divide) priced by hand; and
the tool on the cross build's profile image, its instructions equal to the step's."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import cycle_estimate as ce

REPO = Path(__file__).resolve().parents[2]

OBJDUMP = """
    1000:\t6808      \tldr\tr0, [r1, #0]
    1002:\t684a      \tldr\tr2, [r1, #4]
    1004:\t6010      \tstr\tr0, [r2, #0]
    1006:\t3104      \tadds\tr1, #4
    1008:\t680b      \tldr\tr3, [r1, #0]
    100a:\tfb81 2300 \tsmlal\tr2, r3, r1, r0
    100e:\tbf18      \tit\tne
    1010:\t2001      \tmovne\tr0, #1
    1012:\tfb91 f0f2 \tsdiv\tr0, r1, r2
    1016:\td001      \tbeq.n\t101c <x+0x1c>
    1018:\te000      \tb.n\t101c <x+0x1c>
    101a:\tbf00      \tnop
    101c:\te8bd 8010 \tldmia.w\tsp!, {r4, pc}
"""
TRACE = [0x1000, 0x1002, 0x1004, 0x1006, 0x1008, 0x100A, 0x100E, 0x1010, 0x1012, 0x1016,
         0x1018, 0x101C]
# (instruction, low, high): the TRM's rules as the module docstring states them.
PRICED = [
    ("ldr r0", 2, 2),        # a load
    ("ldr r2", 1, 1),        # pipelined after a load (r0 not in its address)
    ("str r0,[r2]", 1, 2),   # after a load, but its address is that load's r2: not
                             # pipelined, a store's 1 (low) or 2 (high)
    ("adds r1", 1, 1),
    ("ldr r3,[r1]", 3, 3),   # 2, + 1: its address is the adds result just before
    ("smlal", 1, 1),         # single-cycle on the M4
    ("it ne", 0, 1),         # folded (low) or not
    ("movne", 1, 1),         # a conditional ALU instruction in the IT block
    ("sdiv", 2, 12),         # early termination
    ("beq", 1, 1),           # not taken (the next address is 0x1018)
    ("b", 2, 4),             # taken: 1 + P
    ("ldmia {r4, pc}", 4, 6),  # 1 + 2 registers + P (loads PC)
]


def test_the_model_prices_every_rule_as_the_trm_states_it():
    insns = ce.parse_objdump(OBJDUMP)
    assert insns[0x100A].size == 4 and insns[0x1000].size == 2
    assert ce.base_mnemonic("smlal") == "smlal" and ce.base_mnemonic("lsls") == "lsls"
    assert ce.base_mnemonic("movne", in_it=True) == "mov" and ce.base_mnemonic("bne") == "b"
    e = ce.price(TRACE, insns)
    assert e.instructions == len(PRICED)
    assert e.low == sum(lo for _, lo, _ in PRICED)
    assert e.high == sum(hi for _, _, hi in PRICED)
    assert e.counts["taken_branch"] == 1 and e.counts["branch"] == 1
    assert e.counts["multiply"] == 1 and e.counts["divide"] == 1 and e.counts["it"] == 1


def test_an_address_missing_from_the_disassembly_is_an_error():
    with pytest.raises(SystemExit, match="no instruction at 0x2000"):
        ce.price([0x1000, 0x2000], ce.parse_objdump(OBJDUMP))


@pytest.mark.skipif(shutil.which("qemu-system-arm") is None, reason="needs qemu-system-arm")
def test_the_tool_prices_the_profile_images_steps():
    manifest = REPO / "build" / "cortex-m4" / "mpic_target.json"
    if not manifest.exists():
        pytest.skip("the cortex-m4 preset is not built")
    out = subprocess.run([sys.executable, str(REPO / "tools" / "cycle_estimate.py"),
                          "--manifest", str(manifest), "--scenario", "fig7"],
                         capture_output=True, text=True, check=True, timeout=300).stdout
    rows = [r for r in out.splitlines() if r.startswith("| fig7 ")]
    assert len(rows) == 1, out
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    instructions = int(cells[4].replace(",", ""))
    low, high = (int(x.replace(",", "")) for x in cells[5].split("-"))
    assert 20_000 < instructions < 42_000  # the six-joint second-approach step
    assert instructions <= low <= high <= 2 * instructions
    assert cells[12] == "0"  # no divide instruction in the step


@pytest.mark.skipif(shutil.which("qemu-system-arm") is None, reason="needs qemu-system-arm")
def test_the_float_peers_step_is_priced_with_the_fpu_instructions():
    """The cortex-m4f profile image (the float step): FP instructions priced, no integer
    multiply-accumulate left of the fixed-point arithmetic, cheaper than the fixed step."""
    fixed, peer = (REPO / "build" / p / "mpic_target.json" for p in ("cortex-m4", "cortex-m4f"))
    if not (fixed.exists() and peer.exists()):
        pytest.skip("the cortex-m4 and cortex-m4f presets are not built")

    def fig7_row(manifest):
        out = subprocess.run([sys.executable, str(REPO / "tools" / "cycle_estimate.py"),
                              "--manifest", str(manifest), "--scenario", "fig7"],
                             capture_output=True, text=True, check=True, timeout=300).stdout
        rows = [r for r in out.splitlines() if r.startswith("| fig7 ")]
        assert len(rows) == 1, out
        return [c.strip() for c in rows[0].strip("|").split("|")]

    f, p = fig7_row(fixed), fig7_row(peer)
    number = lambda cell: int(cell.replace(",", ""))  # noqa: E731
    assert number(f[13]) == 0 and number(p[13]) > number(p[4]) // 2  # FP: none / most of them
    assert number(p[14]) > 0  # VDIV / VSQRT (14 cycles each) are there and priced
    assert number(p[10]) == 0  # no integer multiply in the float step
    fixed_low = number(f[5].split("-")[0])
    float_low, float_high = (number(x) for x in p[5].split("-"))
    assert number(p[4]) <= float_low <= float_high < fixed_low
