#!/usr/bin/env python3
"""Where the instructions of one control step go: an instruction-trace profile under QEMU.

    tools/step_profile.py [--manifest build/cortex-m4/mpic_target.json] [--scenario fig7 ...]
                          [--top 12]

Runs the cross build's profile image (mpic_step_profile.elf, firmware/board/mps2/
step_profile.cpp: per scenario one Controller<Fixed<25>, N, NV>::step() on probe state 0
between two marker calls) under qemu-system-arm with one instruction per translation block and
the execution log (-singlestep -d exec,nochain; no -icount: the log then has no re-executed
blocks), reads the log through a FIFO, and attributes every instruction between the markers:

  * by stage: the function Controller::compute calls that the instruction runs under (the
    stages of controller.hpp: task_kinematics, task_mobility, ..., apply_limits), inlined or
    not, through the inline frames of addr2line -i and the calls seen between symbols;
    inclusive (a stage's callees count at the stage);
  * by source line of the stages (inclusive), the heaviest first;
  * by function of the image (its symbols: what was not inlined), exclusive;
  * by innermost function, inlined ones included (addr2line -i: intmath::div_q,
    Accumulator::mac, ...), exclusive.

The counts are the same instructions mpic_step_bench counts (within the few of the call around
run()); docs/target_step.md. QEMU 7.2's -singlestep (newer QEMU: -accel tcg,one-insn-per-tb=on).
Standard library only.
"""
from __future__ import annotations

import argparse
import bisect
import os
import re
import subprocess
import sys
import tempfile
import threading
from array import array
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
import qemu_run  # noqa: E402

BEGIN_MARKER = "mpic_profile_begin"
END_MARKER = "mpic_profile_end"
COMPUTE = "mpic::control::Controller::compute"
AROUND = "(call of run() and step())"
DEFAULT_TOP = 12
TIMEOUT_S = 300.0


def short_name(demangled: str) -> str:
    """mpic::control::Controller<...>::compute(...) -> mpic::control::Controller::compute
    (no template arguments, parameters or return type)."""
    anon = "(anonymous namespace)"
    text = demangled.replace(anon, "{anon}")
    out, depth = [], 0
    for ch in text:
        if ch == "<":
            depth += 1
        elif ch == ">":
            depth -= 1
        elif depth == 0:
            out.append(ch)
    name = "".join(out).split("(")[0].strip()
    return name.split(" ")[-1].replace("{anon}", anon)


def functions(nm: str, elf: str) -> tuple[list[int], list[tuple[int, int, str]]]:
    """Sorted function starts and (start, end, demangled name) of the ELF's code symbols."""
    proc = subprocess.run([nm, "-C", "-S", "--defined-only", elf], capture_output=True,
                          text=True, check=True)
    syms = []
    for line in proc.stdout.splitlines():
        m = re.match(r"^([0-9a-f]+) ([0-9a-f]+) ([tTwW]) (.*)$", line)
        if m:
            start = int(m.group(1), 16) & ~1
            syms.append((start, start + int(m.group(2), 16), m.group(4)))
    syms.sort()
    return [s for s, _, _ in syms], syms


def symbol_address(nm: str, elf: str, name: str) -> int:
    proc = subprocess.run([nm, "--defined-only", elf], capture_output=True, text=True, check=True)
    for line in proc.stdout.splitlines():
        f = line.split()
        if len(f) == 3 and f[2] == name:
            return int(f[0], 16) & ~1
    raise SystemExit(f"step_profile: {name} not found in {elf}")


def trace_segments(manifest: dict, elf: str, begin: int, end: int) -> tuple[list[array], str]:
    """The PCs executed between each begin/end marker pair, and the guest's output."""
    cmd = [c for c in qemu_run.qemu_command(Path(elf), manifest["qemu_machine"],
                                            manifest["qemu_cpu"])]
    i = cmd.index("-icount")
    del cmd[i:i + 2]  # no icount: no blocks cut short and executed again in the log
    with tempfile.TemporaryDirectory() as tmp:
        fifo = os.path.join(tmp, "exec.log")
        os.mkfifo(fifo)
        out_path = os.path.join(tmp, "guest.txt")
        cmd[-2:-2] = ["-singlestep", "-d", "exec,nochain", "-D", fifo]
        with open(out_path, "w") as guest:
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=guest,
                                    stderr=subprocess.DEVNULL)
            timer = threading.Timer(TIMEOUT_S, proc.kill)
            timer.start()
            segments: list[array] = []
            current: array | None = None
            last = -1
            try:
                with open(fifo) as log:
                    for line in log:
                        lb = line.find("[")
                        if lb < 0:
                            continue
                        pc = int(line[lb + 10:lb + 18], 16)  # [cs_base/pc/flags/cflags]
                        if pc == last:
                            continue  # a block logged twice (not executed twice)
                        last = pc
                        if pc == begin:
                            current = array("I")
                        elif pc == end:
                            if current is not None:
                                segments.append(current)
                            current = None
                        elif current is not None:
                            current.append(pc)
            finally:
                proc.wait()
                timer.cancel()
        guest_text = Path(out_path).read_text()
    if proc.returncode != 0:
        raise SystemExit(f"step_profile: {' '.join(cmd)} exited {proc.returncode}\n{guest_text}")
    return segments, guest_text


def resolve(addr2line: str, elf: str, pcs: list[int]) -> dict[int, list[tuple[str, str, int]]]:
    """pc -> inline frames [(function, file, line)], innermost first (addr2line -a -f -i -C)."""
    text = "\n".join(f"{pc:#x}" for pc in pcs) + "\n"
    proc = subprocess.run([addr2line, "-a", "-f", "-i", "-C", "-e", elf], input=text,
                          capture_output=True, text=True, check=True)
    out: dict[int, list[tuple[str, str, int]]] = {}
    lines = proc.stdout.splitlines()
    i, current = 0, None
    while i < len(lines):
        if re.fullmatch(r"0x[0-9a-f]+", lines[i]):
            current = int(lines[i], 16)
            out[current] = []
            i += 1
            continue
        func = lines[i]
        loc = lines[i + 1] if i + 1 < len(lines) else "??:0"
        i += 2
        path, _, line = loc.rpartition(":")
        m = re.match(r"(\d+)", line)
        out[current].append((func, path, int(m.group(1)) if m else 0))
    return out


def profile(pcs: array, starts: list[int], syms: list[tuple[int, int, str]],
            frames: dict[int, list[tuple[str, str, int]]]):
    """Inclusive counts per stage and per (stage, file, line), exclusive counts per symbol and
    per innermost function, and the stages in the order they first ran."""
    def function_of(pc: int) -> str:
        k = bisect.bisect_right(starts, pc) - 1
        if k >= 0 and syms[k][0] <= pc < syms[k][1]:
            return syms[k][2]
        return "?"

    by_stage: Counter = Counter()
    by_line: Counter = Counter()
    by_symbol: Counter = Counter()
    innermost: Counter = Counter()
    order: list[str] = []
    stack: list[str] = []  # the symbols called and not yet returned from, outermost first
    last_frames: dict[str, list] = {}  # symbol -> the inline frames of the pc it last ran at
    for pc in pcs:
        fn = function_of(pc)
        by_symbol[short_name(fn)] += 1
        fr = frames.get(pc) or [(fn, "?", 0)]
        innermost[short_name(fr[0][0])] += 1
        if not (stack and stack[-1] == fn):
            if fn in stack:
                while stack[-1] != fn:
                    stack.pop()
            else:
                stack.append(fn)
        last_frames[fn] = fr
        # The call chain, outermost first: each calling symbol's inline frames at its call
        # (so that a stage inlined into compute shows), then the inline frames of pc.
        chain = [f for caller in stack[:-1] for f in reversed(last_frames.get(caller, []))]
        chain += list(reversed(fr))
        k = next((i for i, f in enumerate(chain) if short_name(f[0]) == COMPUTE), None)
        if k is None:
            by_stage[AROUND] += 1
            continue
        func, path, line = chain[k + 1] if k + 1 < len(chain) else chain[k]
        stage = short_name(func).rsplit("::", 1)[-1]
        if stage not in order:
            order.append(stage)
        by_stage[stage] += 1
        by_line[stage, path, line] += 1
    return by_stage, by_line, by_symbol, innermost, order


def lines_in_file(pcs: array, frames, name: str) -> Counter:
    """Instructions per line of the source file `name` (its outermost frame in that file, so
    inclusive of what the line inlines; not of the out-of-line functions it calls)."""
    out: Counter = Counter()
    for pc in pcs:
        hits = [(f, line) for _, f, line in (frames.get(pc) or []) if f.endswith(name)]
        if hits:
            out[hits[-1]] += 1
    return out


def source_line(path: str, line: int) -> str:
    """The source text of path:line, shortened for a table cell."""
    text = Path(path).read_text().splitlines() if path and Path(path).is_file() else []
    code = text[line - 1].strip() if 0 < line <= len(text) else ""
    code = code.replace("|", "\\|")
    return code if len(code) <= 70 else code[:67] + "..."


def report(name: str, case, pcs: array, starts, syms, frames, top: int,
           files: list[str] | None = None) -> None:
    by_stage, by_line, by_symbol, innermost, order = profile(pcs, starts, syms, frames)
    total = len(pcs)
    what = (f"{case.scenario}, {case.law}, N = {case.joints}, NV = {case.virtual_points}"
            if case else name)
    print(f"\n## {name} ({what}): {total:,} instructions traced between the markers")
    print("\nby stage of Controller::compute, in the order they run (inclusive):\n")
    print("| stage | instructions | share |")
    print("|---|---:|---:|")
    for stage in order + [AROUND]:
        n = by_stage.get(stage, 0)
        print(f"| {stage} | {n:,} | {100 * n / total:.1f} % |")
    print(f"\nheaviest source lines of the stages (inclusive, top {top}):\n")
    print("| stage:line | code | instructions | share |")
    print("|---|---|---:|---:|")
    for (stage, path, line), n in by_line.most_common(top):
        print(f"| {stage}:{line} | `{source_line(path, line)}` | {n:,} | {100 * n / total:.1f} % |")
    print(f"\nfunctions of the image (not inlined; exclusive, top {top}):\n")
    print("| function | instructions | share |")
    print("|---|---:|---:|")
    for fn, n in by_symbol.most_common(top):
        print(f"| {fn} | {n:,} | {100 * n / total:.1f} % |")
    print(f"\ninnermost functions, inlined ones included (exclusive, top {top}):\n")
    print("| function | instructions | share |")
    print("|---|---:|---:|")
    for fn, n in innermost.most_common(top):
        print(f"| {fn} | {n:,} | {100 * n / total:.1f} % |")
    for fname in files or []:
        counts = lines_in_file(pcs, frames, fname)
        print(f"\nlines of {fname} (inclusive of what they inline, top {top}):\n")
        print("| line | code | instructions | share |")
        print("|---|---|---:|---:|")
        for (path, line), n in counts.most_common(top):
            print(f"| {line} | `{source_line(path, line)}` | {n:,} | {100 * n / total:.1f} % |")


def add_image_arguments(parser: argparse.ArgumentParser) -> None:
    """--manifest and --scenario, for the tools that trace the profile image."""
    parser.add_argument("--manifest", type=Path, default=REPO / "build" / "cortex-m4" /
                        "mpic_target.json", help="a cross build's manifest (default: cortex-m4)")
    parser.add_argument("--scenario", action="append",
                        help="only this scenario (repeatable; default: all)")


def traced_steps(manifest: dict, tool: str):
    """Run the profile image traced: the kernel names, the PCs of each one's step and the
    parsed image output (bench_report.BenchReport, its `case` lines)."""
    import bench_report  # tools/, stdlib only

    elf, nm = manifest["step_profile_elf"], manifest["nm"]
    begin, end = symbol_address(nm, elf, BEGIN_MARKER), symbol_address(nm, elf, END_MARKER)
    segments, guest = trace_segments(manifest, elf, begin, end)
    parsed = bench_report.parse(guest)
    names = [line.split()[1] for line in parsed.unknown if line.startswith("profile ")]
    if len(names) != len(segments):
        raise SystemExit(f"{tool}: {len(segments)} traced steps for {len(names)} cases")
    return names, segments, parsed


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_image_arguments(parser)
    parser.add_argument("--top", type=int, default=DEFAULT_TOP, help="rows of the top lists")
    parser.add_argument("--file", action="append", default=[],
                        help="also list the heaviest lines of this source file (a name such "
                             "as psd_pinv.hpp; repeatable)")
    args = parser.parse_args(argv)
    manifest = qemu_run.load_manifest(args.manifest)
    for key in ("step_profile_elf", "nm", "addr2line"):
        if key not in manifest:
            raise SystemExit(f"step_profile: {args.manifest} has no {key!r}: rebuild the preset")
    elf, nm, addr2line = manifest["step_profile_elf"], manifest["nm"], manifest["addr2line"]
    names, segments, parsed = traced_steps(manifest, "step_profile")
    starts, syms = functions(nm, elf)
    wanted = [(n, s) for n, s in zip(names, segments)
              if not args.scenario or parsed.cases.get(n) and parsed.cases[n].scenario in args.scenario]
    pcs = sorted({pc for _, s in wanted for pc in s})
    frames = resolve(addr2line, elf, pcs)
    print(f"step_profile: {manifest['cpu']}, {elf}")
    for name, seg in wanted:
        report(name, parsed.cases.get(name), seg, starts, syms, frames, args.top, args.file)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
