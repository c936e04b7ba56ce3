#!/usr/bin/env python3
"""Cycles of one control step on a Cortex-M4: the step's traced instruction sequence priced
by the Cortex-M4 TRM's instruction timing.

    tools/cycle_estimate.py [--manifest build/cortex-m4/mpic_target.json] [--scenario fig7 ...]
                            [--clock-mhz 168]

The step executes one fixed instruction sequence per configuration (docs/target_step.md), so
one trace prices it: the profile image (mpic_step_profile.elf: one
Controller<Fixed<25>, N, NV>::step() per scenario between two marker calls) runs under
qemu-system-arm with one instruction per translation block and the execution log
(step_profile.trace_segments); every executed address is looked up in the image's
disassembly (objdump -d) and priced by the TRM's table (ARM DDI 0439 / 100166, "Cortex-M4
instructions", zero wait states). Two prices, a low and a high bound of the model:

  * 1 cycle for every data-processing, saturating, CLZ and bit-field instruction, and for
    MUL, MLA, MLS and the long multiplies SMULL / UMULL / SMLAL / UMLAL (single-cycle on the
    M4; on the M3 they take 3-7 cycles, by the operands: not this model);
  * a load (LDR, LDRB, LDRH, LDRSB, LDRSH) 2, but 1 when it follows a load whose destination
    is not in its address (the TRM's pipelined loads, N + 1 for N loads); a store 1 (low) or
    2 (high), 1 after a load as above;
  * a load or store whose address uses the register the instruction just before wrote
    (a data-processing result) 1 more (no forwarding path to address generation);
  * LDRD, STRD 3; LDM, STM, PUSH, POP 1 + N registers (+ P when PC is loaded);
  * a branch 1 when not taken and 1 + P when taken (B, BL, BX, BLX, CBZ, CBNZ, and any
    instruction that writes PC), P the pipeline refill: 1 (low) to 3 (high); taken = the next
    traced address is not the next instruction's; TBB / TBH 2 + P;
  * IT 0 (folded, low) or 1 (high); an instruction in an IT block whose condition fails is
    priced as if it ran (QEMU logs it; on the M4 it takes 1 cycle, so loads and stores are
    over-priced by one there);
  * SDIV / UDIV 2 (low) to 12 (high): the M4's divider ends early, by the operands (the count
    of them in the step is printed: the step's divisions are integer Newton steps, none
    expected);
  * floating-point instructions (the M4F peer): VADD / VSUB / VMUL / VABS / VNEG / VCVT /
    VMOV / VCMP 1, VMLA / VMLS / VFMA / VFMS 3, VDIV / VSQRT 14, VLDR / VSTR 2, VLDM / VSTM /
    VPUSH / VPOP 1 + N, VMRS 1.

Not modelled: flash wait states and the flash accelerator (an STM32F4 at 168 MHz has 5 wait
states behind its ART cache; the bounds assume zero-wait-state memory, as the TRM's table
does), bus contention with DMA, interrupts. The maximum control rate printed is the clock
divided by the step's cycles, before any transport or the loop around the step.

Standard library only (and the cross build's objdump and QEMU).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
import qemu_run  # noqa: E402
import step_profile  # noqa: E402

DEFAULT_CLOCK_MHZ = 168.0
REFILL_LOW, REFILL_HIGH = 1, 3   # P of the TRM: cycles of a pipeline refill
DIV_LOW, DIV_HIGH = 2, 12        # SDIV / UDIV with early termination

CONDITIONS = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge",
              "lt", "gt", "le", "al")
MULTIPLIES = ("mul", "mla", "mls", "smull", "umull", "smlal", "umlal", "smmul", "smmla",
              "smmls", "smul", "smla", "smls", "smuad", "smusd", "umaal")
VFP_3 = ("vmla", "vmls", "vfma", "vfms", "vnmla", "vnmls")
VFP_14 = ("vdiv", "vsqrt")
NO_DEST = ("cmp", "cmn", "tst", "teq", "it", "nop", "dmb", "dsb", "isb", "wfi", "wfe", "bkpt",
           "svc", "cps", "msr")


@dataclass(frozen=True)
class Insn:
    """One instruction of the disassembly."""
    addr: int
    size: int        # bytes: 2 or 4
    mnemonic: str    # as objdump prints it, lower case, without .w / .n
    operands: str


def parse_objdump(text: str) -> dict[int, Insn]:
    """Address -> instruction from `objdump -d` output (raw halfwords shown)."""
    out: dict[int, Insn] = {}
    pat = re.compile(r"^\s*([0-9a-f]+):\s+([0-9a-f]{4}(?: [0-9a-f]{4})?)\s+(\S+)\s*(.*?)\s*$")
    for line in text.splitlines():
        m = pat.match(line)
        if not m:
            continue
        raw = m.group(2)
        mnem = m.group(3).lower()
        for suffix in (".w", ".n"):
            if mnem.endswith(suffix):
                mnem = mnem[: -len(suffix)]
        ops = m.group(4).split(";")[0].split("@")[0].strip()
        out[int(m.group(1), 16)] = Insn(int(m.group(1), 16), 2 if len(raw) == 4 else 4, mnem, ops)
    return out


def is_it(mnem: str) -> bool:
    """IT, ITT, ITE, ... (the IT instruction and its then/else pattern)."""
    return mnem.startswith("it") and all(ch in "te" for ch in mnem[2:])


def base_mnemonic(mnem: str, in_it: bool = False) -> str:
    """The mnemonic without its condition: inside an IT block the instruction carries one
    (addne -> add, ldrbne -> ldrb); outside, only branches do (bne -> b). A condition is never
    stripped elsewhere: smlal, lsls, movs, adcs end in letters that spell one."""
    if is_it(mnem):
        return "it"
    if in_it:
        for cond in CONDITIONS:
            if mnem.endswith(cond) and len(mnem) > len(cond):
                return mnem[: -len(cond)]
        return mnem
    if mnem[0] == "b" and mnem[1:] in CONDITIONS:
        return "b"
    return mnem


def register_list(ops: str) -> list[str]:
    """Registers of a {...} list, ranges expanded (r4-r7)."""
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return []
    regs: list[str] = []
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.match(r"r(\d+)-r(\d+)", part)
        if r:
            regs += [f"r{k}" for k in range(int(r.group(1)), int(r.group(2)) + 1)]
        elif part:
            regs.append(part)
    return regs


def address_registers(ops: str) -> set[str]:
    m = re.search(r"\[([^\]]*)\]", ops)
    return set(re.findall(r"\b(r\d+|sp|lr|ip|fp|sl|sb)\b", m.group(1))) if m else set()


def destination(ops: str) -> str | None:
    m = re.match(r"\s*(r\d+|sp|lr|ip|fp|sl|sb|pc)\b", ops)
    return m.group(1) if m else None


def kind(insn: Insn, in_it: bool = False) -> str:
    """The price class of an instruction (in_it: it is inside an IT block)."""
    b = base_mnemonic(insn.mnemonic, in_it)
    ops = insn.operands
    if b == "it":
        return "it"
    if b in ("tbb", "tbh"):
        return "table_branch"
    if b in ("b", "bl", "bx", "blx", "cbz", "cbnz"):
        return "branch"
    if b.startswith("v"):
        if b.startswith(VFP_14):
            return "vfp14"
        if b.startswith(VFP_3):
            return "vfp3"
        if b.startswith(("vldm", "vstm", "vpush", "vpop")):
            return "vfp_multiple"
        if b.startswith(("vldr", "vstr")):
            return "vfp_load_store"
        return "vfp1"
    if b in ("ldrd", "strd"):
        return "dual"
    if b.startswith(("ldm", "pop")):
        return "load_multiple"
    if b.startswith(("stm", "push")):
        return "store_multiple"
    if b.startswith("ldr"):
        return "load"
    if b.startswith("str"):
        return "store"
    if b.startswith(("sdiv", "udiv")):
        return "divide"
    if b.startswith(MULTIPLIES):
        return "multiply"
    return "alu"


@dataclass
class Estimate:
    instructions: int = 0
    low: int = 0
    high: int = 0
    counts: dict[str, int] = field(default_factory=dict)


def price(trace, insns: dict[int, Insn]) -> Estimate:
    """Cycles of the traced addresses (the model of the module docstring)."""
    est = Estimate()
    prev: Insn | None = None
    prev_kind = ""
    prev_in_it = False
    it_left = 0  # instructions of the current IT block still to come
    n = len(trace)
    for i in range(n):
        pc = trace[i]
        insn = insns.get(pc)
        if insn is None:
            raise SystemExit(f"cycle_estimate: no instruction at {pc:#x} in the disassembly")
        in_it = it_left > 0
        k = kind(insn, in_it)
        it_left = len(insn.mnemonic) - 1 if k == "it" else max(it_left - 1, 0)
        nxt = trace[i + 1] if i + 1 < n else None
        taken = nxt is not None and nxt != pc + insn.size
        writes_pc = destination(insn.operands) == "pc" or "pc" in register_list(insn.operands)
        lo = hi = 1
        if k == "it":
            lo, hi = 0, 1
        elif k == "branch":
            lo, hi = (1 + REFILL_LOW, 1 + REFILL_HIGH) if taken else (1, 1)
        elif k == "table_branch":
            lo, hi = 2 + REFILL_LOW, 2 + REFILL_HIGH
        elif k in ("load", "store"):
            pipelined = (prev_kind == "load" and prev is not None
                         and destination(prev.operands) not in address_registers(insn.operands))
            if pipelined:
                lo = hi = 1
            elif k == "load":
                lo = hi = 2
            else:
                lo, hi = 1, 2
            if (prev is not None and prev_kind in ("alu", "multiply")
                    and base_mnemonic(prev.mnemonic, prev_in_it) not in NO_DEST
                    and destination(prev.operands) in address_registers(insn.operands)):
                lo, hi = lo + 1, hi + 1
            if k == "load" and writes_pc:
                lo, hi = lo + REFILL_LOW, hi + REFILL_HIGH
        elif k == "dual":
            lo = hi = 3
        elif k in ("load_multiple", "store_multiple", "vfp_multiple"):
            regs = len(register_list(insn.operands))
            lo = hi = 1 + regs
            if k == "load_multiple" and writes_pc:
                lo, hi = lo + REFILL_LOW, hi + REFILL_HIGH
        elif k == "divide":
            lo, hi = DIV_LOW, DIV_HIGH
        elif k == "vfp3":
            lo = hi = 3
        elif k == "vfp14":
            lo = hi = 14
        elif k == "vfp_load_store":
            lo = hi = 2
        elif k == "alu" and writes_pc:
            lo, hi = 1 + REFILL_LOW, 1 + REFILL_HIGH
        est.instructions += 1
        est.low += lo
        est.high += hi
        label = "taken_branch" if k in ("branch", "table_branch") and taken else k
        est.counts[label] = est.counts.get(label, 0) + 1
        prev, prev_kind, prev_in_it = insn, k, in_it
    return est


def disassemble(objdump: str, elf: str) -> dict[int, Insn]:
    proc = subprocess.run([objdump, "-d", elf], capture_output=True, text=True, check=True)
    return parse_objdump(proc.stdout)


def step_estimates(manifest: dict, tool: str = "cycle_estimate"):
    """[(kernel, StepCase or None, Estimate)] of every traced step of the manifest's profile
    image (the first probe state of each scenario)."""
    for key in ("step_profile_elf", "nm", "objdump"):
        if key not in manifest:
            raise SystemExit(f"{tool}: the manifest has no {key!r}: rebuild the preset")
    names, segments, parsed = step_profile.traced_steps(manifest, tool)
    insns = disassemble(manifest["objdump"], manifest["step_profile_elf"])
    return [(name, parsed.cases.get(name), price(seg, insns)) for name, seg in zip(names, segments)]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    step_profile.add_image_arguments(parser)
    parser.add_argument("--clock-mhz", type=float, default=DEFAULT_CLOCK_MHZ,
                        help="core clock for the maximum control rate (default %(default)g)")
    args = parser.parse_args(argv)
    if args.clock_mhz <= 0:
        parser.error("--clock-mhz must be positive")
    manifest = qemu_run.load_manifest(args.manifest)
    if manifest["cpu"] != "cortex-m4":
        print(f"cycle_estimate: note: the model is the Cortex-M4's; {manifest['cpu']}'s "
              "multiplies and divides are priced as the M4's", file=sys.stderr)
    estimates = step_estimates(manifest)
    clock_hz = args.clock_mhz * 1e6
    scalar = manifest.get("step_scalar", "fixed")
    print(f"cycle_estimate: {manifest.get('platform', manifest['cpu'])} ({scalar} step), "
          f"{manifest['step_profile_elf']}; P = {REFILL_LOW}..{REFILL_HIGH}, "
          f"zero wait states, {args.clock_mhz:g} MHz")
    print("| scenario | law | N | NV | instructions | cycles (low-high) | cycles / instruction "
          "| max rate [kHz] (high-low) | loads | stores | multiplies | taken branches | divides "
          "| FP | FP div/sqrt |")
    print("|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for name, case, e in estimates:
        if args.scenario and (case is None or case.scenario not in args.scenario):
            continue
        c = e.counts
        loads = c.get("load", 0) + c.get("load_multiple", 0) + c.get("dual", 0)
        stores = c.get("store", 0) + c.get("store_multiple", 0)
        fp = sum(c.get(k, 0) for k in ("vfp1", "vfp3", "vfp14", "vfp_load_store", "vfp_multiple"))
        print(f"| {case.scenario if case else name} | {case.law if case else '?'} | "
              f"{case.joints if case else '?'} | {case.virtual_points if case else '?'} | {e.instructions:,} | "
              f"{e.low:,}-{e.high:,} | {e.low / e.instructions:.2f}-{e.high / e.instructions:.2f} | "
              f"{clock_hz / e.high / 1e3:.2f}-{clock_hz / e.low / 1e3:.2f} | {loads:,} | "
              f"{stores:,} | {c.get('multiply', 0):,} | {c.get('taken_branch', 0):,} | "
              f"{c.get('divide', 0):,} | {fp:,} | {c.get('vfp14', 0):,} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
