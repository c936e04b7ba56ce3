"""The stdlib helpers around the cross images: tools/bench_report.py (the images' line
protocol), tools/qemu_run.py (the QEMU command line) and tools/mpic's cross-preset handling.
The images themselves are tested under QEMU by CTest (tests/target/, docs/target.md)."""
from __future__ import annotations

import importlib.machinery
import importlib.util
from pathlib import Path

import pytest

import bench_report
import qemu_run

REPO = Path(__file__).resolve().parents[2]

SAMPLE = """\
image cortex-m4
calib loop5x1000_ticks 125
calib nops 0 0
calib nops 40 40
calib wrap_nops 97 97
calib overhead 5 40
out k_a 0 0 0000000000000001
out k_a 1 0 fffffffffffffffe
count k_a 0 329
count k_a 1 329
count k_b 0 12
count k_b 1 13
stack k_a 48
stack k_b 8
stack_used 452 16384
done 0
"""


def load_mpic():
    loader = importlib.machinery.SourceFileLoader("mpic_cli", str(REPO / "tools" / "mpic"))
    spec = importlib.util.spec_from_loader("mpic_cli", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def test_parse_reads_every_line_kind():
    r = bench_report.parse(SAMPLE)
    assert r.cpu == "cortex-m4"
    assert r.loop5x1000_ticks == 125
    assert r.nops == {0: 0, 40: 40} and r.wrap_nops == {97: 97} and r.overhead_ticks == 5
    assert r.out_lines == ["out k_a 0 0 0000000000000001", "out k_a 1 0 fffffffffffffffe"]
    assert r.counts == {("k_a", 0): 329, ("k_a", 1): 329, ("k_b", 0): 12, ("k_b", 1): 13}
    assert r.kernels() == ["k_a", "k_b"]
    assert r.stacks == {"k_a": 48, "k_b": 8}
    assert (r.stack_used, r.stack_size, r.done_status) == (452, 16384, 0)
    assert r.errors == [] and r.unknown == []


def test_parse_keeps_errors_and_unknown_lines():
    r = bench_report.parse("error k run() is not idempotent\nfault 3\n")
    assert r.errors == ["error k run() is not idempotent"]
    assert r.unknown == ["fault 3"]
    assert r.done_status is None


def test_qemu_command_is_deterministic_and_offline():
    cmd = qemu_run.qemu_command(Path("x.elf"), "mps2-an386", "cortex-m4")
    joined = " ".join(cmd)
    assert "-icount shift=0" in joined
    assert "-nic none" in joined
    assert "-M mps2-an386 -cpu cortex-m4" in joined
    assert "chardev=semihost" in joined and cmd[-2:] == ["-kernel", "x.elf"]


def test_missing_manifest_names_the_build_command(tmp_path):
    with pytest.raises(FileNotFoundError, match="--preset cortex-m4"):
        qemu_run.load_manifest(tmp_path / "cortex-m4" / "mpic_target.json")


def test_host_presets_build_the_cross_presets_first():
    mpic = load_mpic()
    assert mpic.cross_presets() == ["cortex-m4", "cortex-m3"]
    assert not mpic.is_cross_preset("host")
    assert mpic.presets_to_build("host") == ["cortex-m4", "cortex-m3", "host"]
    assert mpic.presets_to_build("cortex-m3") == ["cortex-m3"]
