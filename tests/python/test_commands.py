"""The command/engine table (tools/mpic_ref/commands.py) that tools/mpic and mpic_ref/cli.py share:
stdlib only, which command lines need the host build, and that both programs read it."""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from mpic_ref import cli, commands
from test_target_tools import load_mpic

REPO = Path(__file__).resolve().parents[2]


def test_the_table_imports_without_numpy():
    """tools/mpic imports it with the system Python, before the venv exists."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import mpic_ref.commands; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'lcm', 'matplotlib')"
            " or (m.startswith('mpic_ref.') and m != 'mpic_ref.commands')); print(bad)")
    r = subprocess.run([sys.executable, "-c", code, str(REPO / "tools")], capture_output=True,
                       text=True, check=True)
    assert r.stdout.strip() == "[]"


def test_tools_mpic_passes_through_the_tables_commands():
    mpic = load_mpic()
    assert mpic.PASS_THROUGH == tuple(commands.COMMANDS)
    sub = next(a for a in mpic.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    for name, cmd in commands.COMMANDS.items():
        assert helps[name] == f"{cmd.help} (`{name} --help` for its options)"


YES = [("accuracy", []), ("bench", ["--realtime"]), ("probe", ["--engine", "firmware"]),
       ("sim", ["--engine=firmware", "--out", "x"]), ("sim", ["--engine", "hil", "--out", "x"]),
       ("sim", ["--eng", "hil"]), ("demo", []), ("demo", ["--engine=hil"])]
NO = [("accuracy", ["--help"]), ("bench", ["-h"]), ("probe", ["--engine", "reference"]),
      ("probe", []), ("sim", ["--out", "firmware"]), ("sim", []), ("demo", ["--engine", "reference"]),
      ("sim", ["--engine", "firmware", "-h"]), ("demo", ["-h"]), ("sim", ["--engine"])]


@pytest.mark.parametrize("command,args", YES)
def test_needs_build(command, args):
    assert commands.needs_build(command, args)


@pytest.mark.parametrize("command,args", NO)
def test_needs_no_build(command, args):
    """The reference engine, --help, and lines cli.py refuses (no engine given to probe, a
    dangling --engine) build nothing."""
    assert not commands.needs_build(command, args)


def _subparsers(parser):
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_cli_takes_engines_and_defaults_from_the_table():
    subs = _subparsers(cli.build_parser())
    assert set(commands.COMMANDS) <= set(subs)
    for name, cmd in commands.COMMANDS.items():
        engine = [a for a in subs[name]._actions if commands.ENGINE_FLAG in a.option_strings]
        if not cmd.engines:
            assert not engine
            continue
        (a,) = engine
        assert a.choices == list(cmd.engines)
        assert a.required == (cmd.default_engine is None)
        if cmd.default_engine is not None:
            assert a.default == cmd.default_engine
        # and the table reads a command line as the CLI's parser does
        for args in (["--engine", cmd.engines[-1]], [f"--engine={cmd.engines[0]}"],
                     ["--eng", cmd.engines[-1]]):
            assert commands.selected_engine(name, args) == args[-1].split("=")[-1]
