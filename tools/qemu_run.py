#!/usr/bin/env python3
"""Run a bare-metal MPS2 image under qemu-system-arm; return its semihosting exit status.

    tools/qemu_run.py --manifest build/cortex-m4/mpic_target.json
    tools/qemu_run.py --machine mps2-an386 --cpu cortex-m4 IMAGE.elf

The guest's semihosting output (SYS_WRITE0) goes to our stdout, QEMU's own messages to
stderr; the exit status is the guest's (SYS_EXIT_EXTENDED), or TIMEOUT_EXIT if QEMU had to be
killed. Deterministic: -icount shift=0 makes the virtual clock advance exactly 1 ns per
instruction (docs/target.md). No network, no display, no serial, no monitor.

Standard library only (tools/mpic and tests/target/target_checks.py import it).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

QEMU = "qemu-system-arm"
DEFAULT_TIMEOUT_S = 30.0
TIMEOUT_EXIT = 124  # as timeout(1)
# -icount shift=N: 2^N ns of virtual time per instruction. 0: SysTick on the 25 MHz processor
# clock ticks every 40 instructions (firmware/board/mps2/include/mpic/board/systick.hpp).
ICOUNT_SHIFT = 0
SEMIHOST_CHARDEV = "semihost"


@dataclass
class RunResult:
    exit_code: int  # the guest's exit status, or TIMEOUT_EXIT
    stdout: str     # the guest's semihosting output
    stderr: str     # QEMU's messages
    timed_out: bool
    command: list[str]


def qemu_command(elf: Path, machine: str, cpu: str) -> list[str]:
    return [
        QEMU, "-M", machine, "-cpu", cpu,
        "-nographic", "-serial", "null", "-monitor", "none",  # no display, UART or monitor
        "-nic", "none",                                      # no network
        # Semihosting console on our stdout (without a chardev QEMU writes it to stderr).
        "-chardev", f"stdio,id={SEMIHOST_CHARDEV}",
        "-semihosting-config", f"enable=on,target=native,chardev={SEMIHOST_CHARDEV}",
        "-icount", f"shift={ICOUNT_SHIFT}",
        "-kernel", str(elf),
    ]


def run_elf(elf: Path, machine: str, cpu: str,
            timeout_s: float = DEFAULT_TIMEOUT_S) -> RunResult:
    """Run elf under QEMU until it exits through semihosting, or timeout_s passes."""
    if not Path(elf).is_file():
        raise FileNotFoundError(f"image not found: {elf}")
    cmd = qemu_command(Path(elf), machine, cpu)
    try:
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired as exc:  # subprocess.run has killed QEMU
        def text(data: bytes | str | None) -> str:
            return data.decode(errors="replace") if isinstance(data, bytes) else data or ""
        return RunResult(TIMEOUT_EXIT, text(exc.stdout), text(exc.stderr), True, cmd)
    return RunResult(proc.returncode, proc.stdout, proc.stderr, False, cmd)


def load_manifest(path: Path) -> dict:
    """The manifest a cross build writes (build/<preset>/mpic_target.json)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found: build the cross preset first, e.g. "
            f"`./tools/mpic build --preset {path.parent.name}`")
    return json.loads(path.read_text())


def run_manifest(manifest: dict, timeout_s: float = DEFAULT_TIMEOUT_S) -> RunResult:
    return run_elf(Path(manifest["elf"]), manifest["qemu_machine"], manifest["qemu_cpu"],
                   timeout_s)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("elf", nargs="?", type=Path, help="image (default: the manifest's)")
    parser.add_argument("--manifest", type=Path, help="build/<preset>/mpic_target.json")
    parser.add_argument("--machine", help="QEMU machine, e.g. mps2-an386 (default: manifest's)")
    parser.add_argument("--cpu", help="QEMU CPU, e.g. cortex-m4 (default: manifest's)")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                        help=f"seconds before QEMU is killed (default {DEFAULT_TIMEOUT_S:g})")
    args = parser.parse_args(argv)
    manifest = load_manifest(args.manifest) if args.manifest else {}
    elf = args.elf or (Path(manifest["elf"]) if manifest else None)
    machine = args.machine or manifest.get("qemu_machine")
    cpu = args.cpu or manifest.get("qemu_cpu")
    if elf is None or machine is None or cpu is None:
        parser.error("give --manifest, or an ELF with --machine and --cpu")
    result = run_elf(elf, machine, cpu, args.timeout)
    sys.stdout.write(result.stdout)
    sys.stderr.write(result.stderr)
    if result.timed_out:
        print(f"qemu_run: timed out after {args.timeout:g} s", file=sys.stderr)
    return result.exit_code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
