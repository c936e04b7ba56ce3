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


STEP_SAMPLE = """\
image cortex-m3
case step_fig7 fig7 second 6 1
case step_fig11 fig11 conventional 3 1
out step_fig7 0 0 00000000 00000000 00000003 00000003 00166c44 0002478d
count step_fig7 0 87928
count step_fig7 1 87928
count step_fig11 0 44146
count step_fig11 1 44150
stack step_fig7 2676
stack_used 5184 16384
done 0
"""


def test_parse_reads_the_step_images_case_lines():
    r = bench_report.parse(STEP_SAMPLE)
    assert list(r.cases) == ["step_fig7", "step_fig11"]
    assert r.cases["step_fig7"] == bench_report.StepCase("step_fig7", "fig7", "second", 6, 1)
    assert r.cases["step_fig11"].joints == 3 and r.cases["step_fig11"].law == "conventional"
    assert r.kernels() == ["step_fig7", "step_fig11"] and r.unknown == []


def test_count_cells_mark_data_dependent_counts():
    mpic = load_mpic()
    reports = {"cortex-m3": bench_report.parse(STEP_SAMPLE)}
    cells, worst, dependent = mpic.count_cells(reports, ["step_fig7", "step_fig11"])
    assert cells["step_fig7", "cortex-m3"] == "87,928"
    assert cells["step_fig11", "cortex-m3"] == "44,146/44,150 (!)"
    assert worst["step_fig11", "cortex-m3"] == 44150 and dependent
    # The bar and goal: 168 MHz at 4 kHz and at 10 kHz.
    assert mpic.STEP_CLOCK_HZ // mpic.STEP_BAR_RATE_HZ == 42_000
    assert mpic.STEP_CLOCK_HZ // mpic.STEP_GOAL_RATE_HZ == 16_800


def test_step_cases_write_the_host_tools_configuration_exactly():
    import re

    import gen_step_cases
    from mpic_ref import firmware, scenarios

    sc = scenarios.get("fig12")
    cfg = firmware.make_config(sc, gen_step_cases.RATE_HZ)
    lines = list(gen_step_cases.config_assignments(cfg, "", len(sc.virtual_points)))
    assert "c.law = control::Law::kSecond;" in lines
    assert "c.end_effector.coords = control::Coords::kPolar;" in lines
    assert "c.end_effector.trajectory = control::TrajectoryKind::kPolarQuintic;" in lines
    assert not any(line.startswith("c.virtual_points[1]") for line in lines)  # NV = 1
    # Every double is a hexadecimal literal that reads back as the ctypes field, bit for bit.
    values = {}
    for line in lines:
        m = re.fullmatch(r"c\.(\S+) = (-?0x[0-9a-f.]+p[-+]\d+) /\* .* \*/;", line)
        if m:
            values[m.group(1)] = float.fromhex(m.group(2))
    assert values["end_effector.center_m[0]"] == sc.end_effector.point.center_m[0]
    assert values["end_effector.quintic_tf_s"] == 2.0
    assert values["rate_hz"] == 1000.0
    assert len(values) > 20
