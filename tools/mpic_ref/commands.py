"""The commands `./tools/mpic` passes through to `python -m mpic_ref.cli`, and their engines.

One table for both programs: tools/mpic lists these commands in its help and decides from it
whether a command line needs the host build first (the firmware library, the HIL programs);
mpic_ref/cli.py takes each command's `--engine` choices and default from it.

Standard library only: tools/mpic imports this module with the system Python, before the
virtualenv (and numpy) exists. The package's __init__.py imports nothing, so importing
mpic_ref.commands loads this file alone (tests/python/test_commands.py checks it).
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass

ENGINE_FLAG = "--engine"


@dataclass(frozen=True)
class Engine:
    name: str
    needs_build: bool  # runs built programs: the firmware library or the HIL processes
    text: str


ENGINES: dict[str, Engine] = {e.name: e for e in (
    Engine("reference", False, "the float64 controller of mpic_ref"),
    Engine("firmware", True, "the C++ controller in the loop (libmpic_ctl, host preset)"),
    Engine("hil", True, "the plant and firmware processes over LCM (host_sim/, host preset)"),
    Engine("pil", True, "processor in the loop: the plant process and the firmware's Cortex-M "
                        "image under QEMU, over its UART and the serial bridge (docs/link.md)"),
)}


@dataclass(frozen=True)
class Command:
    name: str
    help: str  # one line of tools/mpic's command list
    engines: tuple[str, ...] = ()  # the --engine choices, in the order --help lists them
    default_engine: str | None = None  # None with engines: --engine is required
    always_build: bool = False  # needs the build whatever the engine

    def needs_build(self, engine: str | None) -> bool:
        """True if this command with this engine runs built programs."""
        return self.always_build or (engine in ENGINES and ENGINES[engine].needs_build)


COMMANDS: dict[str, Command] = {c.name: c for c in (
    Command("demo", "the main job: run the paper's experiments through host-in-the-loop, then "
                    "controlled by the Cortex-M4 image under QEMU; print the summary tables, write "
                    "plots and a report under results/",
            engines=("hil", "reference"), default_engine="hil"),
    Command("sim", "run one scenario, e.g. `sim --scenario fig7 --engine reference --out DIR` "
                   "(--engine firmware: the C++ controller in the loop; --engine hil: the plant "
                   "and firmware processes over LCM; --engine pil: the firmware's Cortex-M image "
                   "under QEMU in the loop)",
            engines=("reference", "firmware", "hil", "pil"), default_engine="reference"),
    Command("probe", "the controller's torques at the states of a CSV file, e.g. `probe "
                     "--scenario fig7 --engine firmware --states IN.csv --out OUT.csv`",
            engines=("reference", "firmware")),
    Command("accuracy", "torque agreement of the firmware builds with the float64 reference "
                        "(SNR table, bars)", always_build=True),
    Command("check", "validate a scenario file against the firmware's envelope and say what the "
                     "firmware does with it, e.g. `check my_arm.json [--write-config OUT.lcmbin]`",
            always_build=True),
    Command("bench", "host benchmarks: HIL lockstep throughput, command round-trip latency, "
                     "real-time jitter (--realtime), the real-time loop beside cyclictest (--jitter)",
            always_build=True),
    Command("tolerance", "the controller's tolerance to sensor latency, timing jitter, sample "
                         "loss and the control rate: closed-loop sweeps through the fault link, their plots and "
                         "breaking points", always_build=True),
)}


def add_engine_argument(parser: argparse.ArgumentParser, command: str, **kwargs) -> None:
    """The command's --engine option (choices and default from COMMANDS) on parser."""
    cmd = COMMANDS[command]
    if cmd.default_engine is None:
        kwargs.setdefault("required", True)
    else:
        kwargs.setdefault("default", cmd.default_engine)
    parser.add_argument(ENGINE_FLAG, choices=list(cmd.engines), **kwargs)


class _ArgumentError(Exception):
    pass


class _QuietParser(argparse.ArgumentParser):
    def error(self, message):  # no usage printed, no exit: cli.py's parser reports it
        raise _ArgumentError(message)


def _read(cmd: Command, args: list[str]) -> argparse.Namespace | None:
    """--engine and --help of a command line, read as cli.py's parser reads them
    (abbreviations and --engine=NAME included); None if the line cannot be parsed."""
    p = _QuietParser(add_help=False)
    if cmd.engines:
        p.add_argument(ENGINE_FLAG, default=cmd.default_engine)
    p.add_argument("-h", "--help", action="store_true")
    try:
        return p.parse_known_args(args)[0]
    except _ArgumentError:
        return None


def selected_engine(command: str, args: list[str]) -> str | None:
    """The engine a command line selects (the default if it names none); None if the command
    has no --engine or the line cannot be parsed (cli.py then reports it)."""
    cmd = COMMANDS[command]
    ns = _read(cmd, args)
    return getattr(ns, "engine", None) if ns is not None else None


def needs_build(command: str, args: list[str]) -> bool:
    """True if the pass-through command line runs built programs (the host preset must be
    built first); never for --help, nor for a line cli.py will refuse."""
    cmd = COMMANDS[command]
    ns = _read(cmd, args)
    if ns is None or ns.help:
        return False
    return cmd.needs_build(getattr(ns, "engine", None))
