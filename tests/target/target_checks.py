#!/usr/bin/env python3
"""Checks of a cross-built benchmark image under QEMU; one CTest test per check, image and
preset (tests/target/CMakeLists.txt). Standard library only.

    target_checks.py CHECK --manifest build/cortex-m4/mpic_target.json [--image kernel|step]
                     [--host-bench EXE]

Images (--image; the manifest names both): `kernel`, the linear-algebra kernels
(mpic_kernel_bench.elf, its objects `kernel_objects`, host twin mpic_kernel_bench_host), and
`step`, the controller's control step per scenario (mpic_step_bench.elf, `step_elf`, its
objects `step_objects`, host twin mpic_step_bench_host; docs/target_step.md).

CHECK:
  bit_exact      the image's `out` lines equal the host build's (the image's host twin)
  deterministic  two QEMU runs print exactly the same; every kernel's count is the same for
                 every input set (data-independent timing)
  symbols        the ELF has no heap, operator new/delete, __cxa_*, unwinder or RTTI symbol;
                 no soft-float helper, FP instruction or indirect call is reachable from the
                 functions of the image's measured objects (step: from the controllers' step();
                 their configure() may use double and is not a root). A float step image (the
                 manifest's step_scalar, the cortex-m4f preset) may use single-precision FP
                 instructions; a double-precision one or a soft-float helper is still a failure
  calibration    5 instructions x 1000 iterations read 125 SysTick ticks; count_instructions
                 of M nops reads M (also across a forced counter wrap); kernel image only
  budget         every scenario of the bar's case (second approach, six joints, one virtual
                 end-point) takes at most bench_report.STEP_BAR_INSTRUCTIONS (42,000) in one
                 step, for every probe state (tools/bench_report.py), and the scenarios of
                 every per-law bar (bench_report.ASSERTED_COST_BARS) at most theirs;
                 step image only. Instruction
                 counts under QEMU -icount are deterministic: this asserts no wall-clock time.
"""
from __future__ import annotations

import argparse
import difflib
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
import bench_report  # noqa: E402  (tools/, stdlib only)
import qemu_run  # noqa: E402

# ---- calibration constants (firmware/board/mps2/include/mpic/board/systick.hpp) -------------
PROCESSOR_CLOCK_HZ = 25_000_000   # MPS2 SYSCLK; SysTick CLKSOURCE = processor clock
NS_PER_INSTRUCTION = 1            # QEMU -icount shift=0
INSTRUCTIONS_PER_TICK = 1_000_000_000 // PROCESSOR_CLOCK_HZ // NS_PER_INSTRUCTION  # 40
CALIBRATION_LOOP_INSTRUCTIONS = 5  # nop, nop, nop, subs, bne
CALIBRATION_LOOP_ITERATIONS = 1000
# The calibration's claim and what we measure: 5000 instructions = 125 ticks.
EXPECTED_LOOP_TICKS = CALIBRATION_LOOP_INSTRUCTIONS * CALIBRATION_LOOP_ITERATIONS \
    // INSTRUCTIONS_PER_TICK
MIN_CALIBRATION_POINTS = 10       # nops sizes the image reports (it has 15)
# Input sets per kernel (firmware/bench/include/mpic/bench/kernel.hpp, kInputSets): two
# well-conditioned ones and one that drives the kernel into its degenerate branch.
MIN_INPUT_SETS = 3
HOST_BENCH_TIMEOUT_S = 60

# The images a manifest describes: the ELF's key and the key of the objects whose functions are
# the roots of the symbol check (firmware/board/mps2/CMakeLists.txt writes the manifest).
IMAGES = {
    "kernel": {"elf": "elf", "objects": "kernel_objects", "what": "kernels"},
    "step": {"elf": "step_elf", "objects": "step_objects", "what": "control step"},
}
# The step image's roots must reach the controller's step (a mangled-name test: the member
# functions step, step_marked<Marks>, compute<Marks> of mpic::control::Controller<...>).
CONTROLLER_STEP = re.compile(r"^_ZN4mpic7control10ControllerI.*E(4step|11step_marked|7compute)[EI]")

# ---- symbols the image must not contain ----------------------------------------------------
FORBIDDEN_SYMBOLS = [
    (re.compile(r"^(_?_?malloc|free|calloc|realloc|memalign|posix_memalign|aligned_alloc|"
                r"valloc|pvalloc)(_r)?$"), "heap allocation"),
    (re.compile(r"^_(malloc|free|calloc|realloc|memalign)_r$"), "heap allocation (reentrant)"),
    (re.compile(r"^_?_sbrk(_r)?$"), "heap growth (_sbrk)"),
    (re.compile(r"^_Zn[wa]"), "operator new / new[]"),
    (re.compile(r"^_Zd[la]"), "operator delete / delete[]"),
    (re.compile(r"^__cxa_"), "C++ ABI runtime (exceptions, guards, atexit, pure virtual)"),
    (re.compile(r"^__aeabi_atexit$"), "static destructor registration"),
    (re.compile(r"^__gxx_personality"), "exception personality"),
    (re.compile(r"^(_Unwind_|__aeabi_unwind_cpp_pr|__gnu_unwind)"), "unwinder"),
    (re.compile(r"^_ZT[IS]"), "RTTI (typeinfo)"),
]
# Soft-float helpers of libgcc: the AEABI names and the generic GCC names.
SOFT_FLOAT = re.compile(
    r"^(__aeabi_(f|d|u?[il]2[fd]$)"
    r"|__(add|sub|mul|div|neg)[sdt]f3$"
    r"|__(eq|ne|lt|le|gt|ge|unord|cmp)[sdt]f2$"
    r"|__float(un)?[sdt]i[sdt]f$"
    r"|__fix(uns)?[sdt]f[sdt]i$"
    r"|__(extend|trunc)[sdt]f[sdt]f2$"
    r"|__powi[sdt]f2$)")
FUNCTION_TYPES = set("TtWw")

# objdump -d lines: "00000274 <name>:" and "     27c:\tldr\tr2, [r3, #24]"
FUNC_START = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
INSN = re.compile(r"^\s+[0-9a-f]+:\s+([a-z][a-z0-9.]*)\s*(.*)$")
BRANCH_TARGET = re.compile(r"<([^>+]+)(\+0x[0-9a-f]+)?>\s*$")
BRANCH_MNEMONIC = re.compile(r"^(b|bl|blx|cbz|cbnz)(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt"
                             r"|gt|le|al)?(\.[nw])?$")
INDIRECT_CALL = re.compile(r"^(blx|bx)(\.[nw])?$")


class CheckFailed(Exception):
    pass


def say(msg: str) -> None:
    print(msg, flush=True)


def image_manifest(manifest: dict, image: str) -> dict:
    """The manifest with `elf` and `objects` of the chosen image."""
    keys = IMAGES[image]
    missing = [keys[k] for k in ("elf", "objects") if keys[k] not in manifest]
    if missing:
        raise CheckFailed(f"the manifest has no {', '.join(missing)}: rebuild the cross preset "
                          f"(`./tools/mpic build --preset {manifest.get('cpu', 'cortex-m4')}`)")
    return dict(manifest, elf=manifest[keys["elf"]], objects=manifest[keys["objects"]],
                image=image)


def run_image(manifest: dict, timeout_s: float) -> tuple[str, bench_report.BenchReport]:
    result = qemu_run.run_manifest(manifest, timeout_s)
    report = bench_report.parse(result.stdout)
    problems = []
    if result.timed_out:
        problems.append(f"QEMU timed out after {timeout_s:g} s")
    elif result.exit_code != 0:
        problems.append(f"image exit status {result.exit_code} (expected 0)")
    if report.done_status != 0:
        problems.append(f"no `done 0` line (got {report.done_status})")
    problems += report.errors
    if problems:
        raise CheckFailed("; ".join(problems) + "\n--- command: " + " ".join(result.command)
                          + "\n--- guest output (tail):\n" + tail(result.stdout)
                          + "\n--- QEMU stderr:\n" + tail(result.stderr))
    return result.stdout, report


def tail(text: str, lines: int = 40) -> str:
    return "\n".join(text.splitlines()[-lines:])


def tool(manifest: dict, key: str) -> str:
    path = manifest.get(key)
    if not path or not Path(path).is_file():
        raise CheckFailed(f"manifest has no usable {key!r}: {path!r}")
    return path


# ---- checks ---------------------------------------------------------------------------------
def check_bit_exact(manifest: dict, args: argparse.Namespace) -> None:
    if args.host_bench is None or not args.host_bench.is_file():
        raise CheckFailed(f"host bench executable not found: {args.host_bench}")
    host = subprocess.run([str(args.host_bench)], stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=HOST_BENCH_TIMEOUT_S)
    if host.returncode != 0:
        errors = "\n".join(bench_report.parse(host.stdout).errors)
        raise CheckFailed(f"{args.host_bench} exited {host.returncode}:\n{errors}\n{host.stderr}")
    host_out = bench_report.parse(host.stdout).out_lines
    _, report = run_image(manifest, args.timeout)
    target_out = report.out_lines
    if not host_out:
        raise CheckFailed("the host bench printed no `out` line")
    if target_out != host_out:
        diff = difflib.unified_diff(host_out, target_out, "host",
                                    manifest.get("platform", manifest["cpu"]), lineterm="")
        raise CheckFailed("outputs differ between host and target:\n"
                          + "\n".join(list(diff)[:60]))
    kernels = sorted({line.split()[1] for line in host_out})
    say(f"bit-exact: {len(target_out)} `out` lines of {len(kernels)} kernels equal "
        f"({', '.join(kernels)})")


def check_deterministic(manifest: dict, args: argparse.Namespace) -> None:
    first, report = run_image(manifest, args.timeout)
    second, _ = run_image(manifest, args.timeout)
    if first != second:
        diff = difflib.unified_diff(first.splitlines(), second.splitlines(), "run 1", "run 2",
                                    lineterm="")
        raise CheckFailed("two runs of the same image differ:\n" + "\n".join(list(diff)[:60]))
    kernels = report.kernels()
    if not kernels:
        raise CheckFailed("the image printed no `count` line")
    bad = []
    for kernel in kernels:
        per_set = {s: n for (k, s), n in report.counts.items() if k == kernel}
        if len(per_set) < MIN_INPUT_SETS:
            bad.append(f"{kernel}: counts for {len(per_set)} input set(s), "
                       f"need at least {MIN_INPUT_SETS}")
        elif len(set(per_set.values())) != 1:
            bad.append(f"{kernel}: data-dependent count {per_set}")
        elif kernel not in report.stacks:
            bad.append(f"{kernel}: no `stack` line")
        else:
            say(f"{kernel}: {next(iter(per_set.values()))} instructions for every one of "
                f"{len(per_set)} input sets; stack {report.stacks[kernel]} bytes")
    if bad:
        if manifest["image"] == "step":
            bad.append("(the branches that did it: docs/target_step.md, 'Data independence'; "
                       "tools/step_profile.py and a trace diff find new ones)")
        raise CheckFailed("\n".join(bad))
    say(f"deterministic: two runs print the same {len(first.splitlines())} lines")


def check_budget(manifest: dict, args: argparse.Namespace) -> None:
    if manifest["image"] != "step":
        raise CheckFailed("the budget is the control step's: use --image step")
    _, report = run_image(manifest, args.timeout)
    bar = bench_report.STEP_BAR_INSTRUCTIONS
    case = tuple(bench_report.STEP_BAR_CASE.values())
    measured = [k for k, c in report.cases.items()
                if (c.law, c.joints, c.virtual_points) == case]
    if not measured:
        raise CheckFailed(f"the image measures no scenario of the bar's case {case}")
    bad = []
    for kernel in measured:
        counts = [n for (k, _), n in report.counts.items() if k == kernel]
        if not counts:
            bad.append(f"{kernel}: no `count` line")
            continue
        worst = max(counts)
        scenario = report.cases[kernel].scenario
        if worst > bar:
            bad.append(f"{scenario}: {worst:,} instructions per step > the bar {bar:,} "
                       f"(docs/target_step.md: tools/step_profile.py shows where they go)")
        else:
            say(f"{scenario}: {worst:,} instructions per step <= the bar {bar:,} "
                f"({len(counts)} probe states)")
    # The per-law step-cost bars (bench_report.ASSERTED_COST_BARS), on every core.
    for law, joints, nv in bench_report.ASSERTED_COST_BARS:
        what, cost_bar, _ = bench_report.STEP_COST_BARS[law, joints, nv]
        kernels = [k for k, c in report.cases.items()
                   if (c.law, c.joints, c.virtual_points) == (law, joints, nv)]
        if not kernels:
            bad.append(f"the image measures no scenario of the {what} bar's case")
        for kernel in kernels:
            worst = max(n for (k, _), n in report.counts.items() if k == kernel)
            scenario = report.cases[kernel].scenario
            if worst > cost_bar:
                bad.append(f"{scenario} ({what}): {worst:,} instructions per step > its bar {cost_bar:,}")
            else:
                say(f"{scenario} ({what}): {worst:,} instructions per step <= its bar {cost_bar:,}")
    if bad:
        raise CheckFailed("\n".join(bad))


def nm_symbols(nm: str, path: str, *flags: str) -> list[tuple[str, str]]:
    """(type, name) of the symbols of an object or ELF."""
    proc = subprocess.run([nm, *flags, path], capture_output=True, text=True, check=True)
    symbols = []
    for line in proc.stdout.splitlines():
        fields = line.split()
        if len(fields) >= 2:
            symbols.append((fields[-2], fields[-1]))
    return symbols


def disassembly(objdump: str, elf: str) -> dict[str, list[tuple[str, str]]]:
    """Function name -> [(mnemonic, operands)] of the ELF's code."""
    proc = subprocess.run([objdump, "-d", "--no-show-raw-insn", elf], capture_output=True,
                          text=True, check=True)
    functions: dict[str, list[tuple[str, str]]] = {}
    current = None
    for line in proc.stdout.splitlines():
        m = FUNC_START.match(line)
        if m:
            current = m.group(1)
            functions.setdefault(current, [])
            continue
        m = INSN.match(line)
        if m and current is not None:
            functions[current].append((m.group(1), m.group(2)))
    return functions


def reachable_functions(code: dict[str, list[tuple[str, str]]], roots) -> set[str]:
    """The functions reachable from roots by direct branches in the disassembly (soft-float
    helpers included by name, even where the image holds no code for them)."""
    reachable, todo = set(), sorted(roots)
    while todo:
        fn = todo.pop()
        if fn in reachable:
            continue
        reachable.add(fn)
        for mnemonic, operands in code.get(fn, []):
            if BRANCH_MNEMONIC.match(mnemonic):
                m = BRANCH_TARGET.search(operands)
                # objdump names a target by the nearest symbol before it, which can be an
                # absolute one (the linker script's STACK_SIZE = 0x4000 labels code past
                # 0x4000): follow functions only (and flag any soft-float name).
                if m and m.group(1) != fn and (m.group(1) in code or SOFT_FLOAT.search(m.group(1))):
                    todo.append(m.group(1))
    return reachable


def integer_only_problems(code: dict[str, list[tuple[str, str]]], reachable: set[str], what: str,
                          single_fpu: bool = False) -> list[str]:
    """What breaks integer-only, verifiable code among the reachable functions: a soft-float
    helper, an FP/SIMD instruction, an indirect branch. single_fpu (the float step on a
    Cortex-M4F): single-precision FP instructions are the point, a double-precision one (none
    exists on FPv4-SP) or a soft-float helper (a double computed in software) is not."""
    problems = []
    for fn in sorted(reachable):
        if SOFT_FLOAT.search(fn):
            problems.append(f"soft-float helper {fn} is reachable from the {what}")
        for mnemonic, operands in code.get(fn, []):
            if mnemonic.startswith("v") and (not single_fpu or ".f64" in mnemonic):
                problems.append(f"{fn}: FP/SIMD instruction `{mnemonic} {operands}`")
            if INDIRECT_CALL.match(mnemonic) and operands.strip() != "lr":
                problems.append(f"{fn}: indirect branch `{mnemonic} {operands}` (unverifiable)")
    return problems


def check_symbols(manifest: dict, args: argparse.Namespace) -> None:
    nm, objdump, elf = tool(manifest, "nm"), tool(manifest, "objdump"), tool(manifest, "elf")
    # 1. Whole image: nothing of the heap, the C++ runtime or the unwinder.
    found = []
    elf_symbols = nm_symbols(nm, elf)
    for _, name in elf_symbols:
        for pattern, what in FORBIDDEN_SYMBOLS:
            if pattern.search(name):
                found.append(f"{name} ({what})")
    undefined = [name for kind, name in elf_symbols if kind == "U"]
    if found or undefined:
        raise CheckFailed("forbidden symbols in " + elf + ":\n  " + "\n  ".join(found)
                          + ("\nundefined: " + ", ".join(undefined) if undefined else ""))
    say(f"image: {len(elf_symbols)} symbols, none of heap / new / delete / __cxa_* / "
        f"unwinder / RTTI")

    # 2. The measured code: call graph from every function defined in the image's objects
    # (kernel: the kernel objects; step: step_kernels.cpp, the controllers' step()).
    what = IMAGES[manifest["image"]]["what"]
    roots = set()
    for obj in manifest["objects"]:
        for kind, name in nm_symbols(nm, tool({"o": obj}, "o"), "--defined-only"):
            if kind in FUNCTION_TYPES:
                roots.add(name)
    code = disassembly(objdump, elf)
    roots &= set(code)
    if not roots:
        raise CheckFailed(f"none of the functions of the {what} objects is in the image")
    reachable = reachable_functions(code, roots)
    single_fpu = manifest["image"] == "step" and manifest.get("step_scalar") == "float"
    problems = integer_only_problems(code, reachable, what, single_fpu)
    steps = sorted(fn for fn in reachable if CONTROLLER_STEP.search(fn))
    if manifest["image"] == "step" and not steps:
        problems.append("no Controller<...>::step/compute function is reachable from the roots")
    if problems:
        raise CheckFailed(f"{what}:\n  " + "\n  ".join(sorted(set(problems))))
    outside = sorted(reachable - roots)
    say(f"{what}: {len(roots)} functions of its objects, {len(reachable)} reachable; "
        f"no soft-float helper, {'double-precision ' if single_fpu else ''}FP instruction or "
        f"indirect call "
        f"(outside callees: {', '.join(outside) or 'none'})")
    if steps:
        say(f"{what}: the controllers' step functions among them: {', '.join(steps)}")
    if manifest["image"] == "step":
        # configure() converts doubles: the helpers are in the image, just not reachable above.
        helpers = sorted({name for _, name in elf_symbols if SOFT_FLOAT.search(name)})
        say(f"{what}: soft-float helpers in the image (configure() only): {len(helpers)}"
            + (f" ({', '.join(helpers[:6])}, ...)" if helpers else ""))


def check_calibration(manifest: dict, args: argparse.Namespace) -> None:
    _, report = run_image(manifest, args.timeout)
    bad = []
    if report.loop5x1000_ticks != EXPECTED_LOOP_TICKS:
        bad.append(f"{CALIBRATION_LOOP_INSTRUCTIONS}-instruction loop x "
                   f"{CALIBRATION_LOOP_ITERATIONS}: {report.loop5x1000_ticks} ticks, "
                   f"expected {EXPECTED_LOOP_TICKS}")
    if len(report.nops) < MIN_CALIBRATION_POINTS:
        bad.append(f"only {len(report.nops)} nops calibration points")
    bad += [f"{m} nops counted {n}" for m, n in sorted(report.nops.items()) if n != m]
    if not report.wrap_nops:
        bad.append("no wrap_nops line")
    bad += [f"{m} nops across a wrap counted {n}" for m, n in report.wrap_nops.items() if n != m]
    if bad:
        raise CheckFailed("\n".join(bad))
    say(f"calibration: {CALIBRATION_LOOP_INSTRUCTIONS} x {CALIBRATION_LOOP_ITERATIONS} "
        f"instructions = {report.loop5x1000_ticks} ticks ({INSTRUCTIONS_PER_TICK} per tick); "
        f"nops {sorted(report.nops)} all exact; across a wrap "
        f"{sorted(report.wrap_nops)} exact; loop+call overhead {report.overhead_ticks} ticks "
        f"per 40 calls")


CHECKS = {
    "bit_exact": check_bit_exact,
    "deterministic": check_deterministic,
    "symbols": check_symbols,
    "calibration": check_calibration,
    "budget": check_budget,
}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("check", choices=sorted(CHECKS))
    parser.add_argument("--manifest", type=Path, required=True)
    parser.add_argument("--image", choices=sorted(IMAGES), default="kernel",
                        help="which image of the manifest (default: kernel)")
    parser.add_argument("--preset", help="the cross preset (for messages)")
    parser.add_argument("--host-bench", type=Path,
                        help="the image's host twin, mpic_kernel_bench_host or "
                             "mpic_step_bench_host (bit_exact)")
    parser.add_argument("--timeout", type=float, default=qemu_run.DEFAULT_TIMEOUT_S)
    args = parser.parse_args(argv)
    try:
        manifest = image_manifest(qemu_run.load_manifest(args.manifest), args.image)
        CHECKS[args.check](manifest, args)
    except (CheckFailed, FileNotFoundError) as exc:
        print(f"FAILED {args.check} ({args.preset or args.manifest}, {args.image} image): {exc}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
