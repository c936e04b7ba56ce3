"""The stdlib helpers around the cross images: tools/bench_report.py (the images' line
protocol and the tables of `target count`), tools/qemu_run.py (the QEMU command line) and
tools/mpic's cross-preset handling; and tools/gen_step_cases.py's configuration lines.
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
    assert mpic.cross_presets() == ["cortex-m4", "cortex-m3", "cortex-m4f"]
    assert not mpic.is_cross_preset("host")
    assert mpic.presets_to_build("host") == ["cortex-m4", "cortex-m3", "cortex-m4f", "host"]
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
    reports = {"cortex-m3": bench_report.parse(STEP_SAMPLE)}
    cells, worst, dependent = bench_report.count_cells(reports, ["step_fig7", "step_fig11"])
    assert cells["step_fig7", "cortex-m3"] == "87,928"
    assert cells["step_fig11", "cortex-m3"] == "44,146/44,150 (!)"
    assert worst["step_fig11", "cortex-m3"] == 44150 and dependent
    # The control step's bar and goal: 168 MHz at 4 kHz and at 10 kHz.
    assert bench_report.STEP_BAR_INSTRUCTIONS == 42_000
    assert bench_report.STEP_GOAL_INSTRUCTIONS == 16_800


SHAPE_SAMPLE = """\
image cortex-m4
case step_n2v0_conventional n2v0_conventional conventional 2 0
case step_n2v0_second n2v0_second second 2 0
case step_n2v1_first n2v1_first first 2 1
count step_n2v0_conventional 0 8400
count step_n2v0_conventional 1 8400
count step_n2v0_second 0 8400
count step_n2v0_second 1 8400
count step_n2v1_first 0 28000
count step_n2v1_first 1 28004
stack_used 4000 16384
done 0
"""


def test_shape_count_report_tabulates_sizes_by_law_and_marks_data_dependence():
    report = bench_report.shape_count_report(["cortex-m4"], {"cortex-m4": bench_report.parse(SHAPE_SAMPLE)})
    tables = [text for kind, text in report.blocks if kind == bench_report.TABLE]
    assert len(tables) == 1
    lines = tables[0].splitlines()
    assert [c.strip() for c in lines[0].split("|")[1:-1]] == ["N", "NV", "conventional", "first", "second"]
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in lines[2:]]
    # 168 MHz / 8,400 = 20.0 kHz; the (2, 0) first-approach case is absent: "-".
    assert rows[0] == ["2", "0", "8,400 (20.0)", "-", "8,400 (20.0)"]
    assert rows[1] == ["2", "1", "-", "28,000/28,004 (!) (6.0)", "-"]
    assert report.data_dependent


# Canned QEMU reports of the kernel and step images of two presets, for `target count`.
KERNEL_M4 = """\
image cortex-m4
calib loop5x1000_ticks 5000
calib nops 0 0
calib nops 40 40
calib overhead 7 40
count gemm6 0 1290
count gemm6 1 1290
count chol6 0 2311
count chol6 1 2311
count jacobi_svd6 0 48210
count jacobi_svd6 1 48210
stack gemm6 96
stack chol6 224
stack jacobi_svd6 1184
stack_used 2340 16384
done 0
"""
KERNEL_M3 = """\
image cortex-m3
calib loop5x1000_ticks 5000
count gemm6 0 1402
count gemm6 1 1402
count chol6 0 2590
count chol6 1 2590
count jacobi_svd6 0 51007
count jacobi_svd6 1 51007
stack gemm6 96
stack chol6 232
stack jacobi_svd6 1192
stack_used 2388 16384
done 0
"""
STEP_M4 = """\
image cortex-m4
case step_fig5 fig5 conventional 6 1
case step_fig7 fig7 second 6 1
case step_fig9 fig9 second 6 1
case step_fig12 fig12 second 3 1
count step_fig5 0 14210
count step_fig5 1 14210
count step_fig7 0 26845
count step_fig7 1 26845
count step_fig9 0 27020
count step_fig9 1 27020
count step_fig12 0 9120
count step_fig12 1 9120
stack step_fig5 2100
stack step_fig7 2676
stack step_fig9 2676
stack step_fig12 1540
stack_used 5184 16384
done 0
"""
STEP_M3 = """\
image cortex-m3
case step_fig5 fig5 conventional 6 1
case step_fig7 fig7 second 6 1
case step_fig9 fig9 second 6 1
case step_fig12 fig12 second 3 1
count step_fig5 0 15876
count step_fig5 1 15876
count step_fig7 0 27284
count step_fig7 1 27284
count step_fig9 0 43110
count step_fig9 1 43190
count step_fig12 0 9888
count step_fig12 1 9888
stack step_fig5 2104
stack step_fig7 2680
stack step_fig9 2680
stack step_fig12 1544
stack_used 5200 16384
done 0
"""
# Variant B: the goal met on one preset, a kernel without its case line, one missing on a preset.
STEP_M4_B = STEP_M4.replace("count step_fig9 0 27020\ncount step_fig9 1 27020", "count step_fig9 0 16500\ncount step_fig9 1 16500").replace("stack_used", "count step_extra 0 100\nstack_used")
KERNEL_M3_B = KERNEL_M3.replace("count chol6 0 2590\ncount chol6 1 2590\n", "").replace("stack chol6 232\n", "")


# What `./tools/mpic target count` printed for these reports (tools/mpic formatted the tables
# itself then; now tools/bench_report.py does, and the output is the same).
TARGET_COUNT_OUT = {
    ("both", "cortex-m4,cortex-m3"): (1, """\
mpic: instructions per call under QEMU (-icount shift=0: SysTick deltas over 40 calls, net of an empty call); stack bytes of one call
| kernel      | cortex-m4 | cortex-m3 | stack cortex-m4 [B] | stack cortex-m3 [B] |
|-------------|----------:|----------:|--------------------:|--------------------:|
| gemm6       |     1,290 |     1,402 |                  96 |                  96 |
| chol6       |     2,311 |     2,590 |                 224 |                 232 |
| jacobi_svd6 |    48,210 |    51,007 |               1,184 |               1,192 |
mpic: cortex-m4 (cortex-m4): 5-instruction loop x 1000 = 5000 SysTick ticks; stack used 2340 of 16384 bytes
mpic: cortex-m3 (cortex-m3): 5-instruction loop x 1000 = 5000 SysTick ticks; stack used 2388 of 16384 bytes
mpic: control step: instructions of ONE Controller<Fixed<25>, N, NV>::step() under QEMU (the same counting), for each probe state of the scenario; stack bytes of one step
| scenario | law          | N | NV | cortex-m4 |         cortex-m3 | stack cortex-m4 [B] | stack cortex-m3 [B] |
|----------|--------------|--:|---:|----------:|------------------:|--------------------:|--------------------:|
| fig5     | conventional | 6 |  1 |    14,210 |            15,876 |               2,100 |               2,104 |
| fig7     | second       | 6 |  1 |    26,845 |            27,284 |               2,676 |               2,680 |
| fig9     | second       | 6 |  1 |    27,020 | 43,110/43,190 (!) |               2,676 |               2,680 |
| fig12    | second       | 3 |  1 |     9,120 |             9,888 |               1,540 |               1,544 |
mpic: bar: <= 42,000 instructions per step (4 kHz at 168 MHz), goal <= 16,800 (10 kHz), for 6 joints, 1 virtual end-point, second approach (instructions, not cycles):
mpic:   fig7: cortex-m4 26,845 = 0.64 x bar, 1.60 x goal (bar met, goal not); cortex-m3 27,284 = 0.65 x bar, 1.62 x goal (bar met, goal not)
mpic:   fig9: cortex-m4 27,020 = 0.64 x bar, 1.61 x goal (bar met, goal not); cortex-m3 43,190 = 1.03 x bar, 2.57 x goal (bar NOT met)
mpic: step cost per law (the largest count of the law's scenarios) against its bar and goal (set for the Cortex-M4; other presets for comparison):
| law                    | scenarios  |        cortex-m4 |        cortex-m3 |    bar |   goal |
|------------------------|------------|-----------------:|-----------------:|-------:|-------:|
| second approach        | fig7, fig9 | 27,020 (NOT met) | 43,190 (NOT met) | 21,000 | 16,800 |
| conventional           | fig5       | 14,210 (bar met) | 15,876 (bar met) | 16,800 | 12,000 |
| second approach, N = 3 | fig12      | 9,120 (goal met) | 9,888 (goal met) | 16,800 | 10,000 |
mpic: cortex-m4 step image: stack used 5184 of 16384 bytes
mpic: cortex-m3 step image: stack used 5200 of 16384 bytes
mpic: (!) count differs between input sets: the timing is data-dependent
"""),
    ("both", "cortex-m4"): (0, """\
mpic: instructions per call under QEMU (-icount shift=0: SysTick deltas over 40 calls, net of an empty call); stack bytes of one call
| kernel      | cortex-m4 | stack cortex-m4 [B] |
|-------------|----------:|--------------------:|
| gemm6       |     1,290 |                  96 |
| chol6       |     2,311 |                 224 |
| jacobi_svd6 |    48,210 |               1,184 |
mpic: cortex-m4 (cortex-m4): 5-instruction loop x 1000 = 5000 SysTick ticks; stack used 2340 of 16384 bytes
mpic: control step: instructions of ONE Controller<Fixed<25>, N, NV>::step() under QEMU (the same counting), for each probe state of the scenario; stack bytes of one step
| scenario | law          | N | NV | cortex-m4 | stack cortex-m4 [B] |
|----------|--------------|--:|---:|----------:|--------------------:|
| fig5     | conventional | 6 |  1 |    14,210 |               2,100 |
| fig7     | second       | 6 |  1 |    26,845 |               2,676 |
| fig9     | second       | 6 |  1 |    27,020 |               2,676 |
| fig12    | second       | 3 |  1 |     9,120 |               1,540 |
mpic: bar: <= 42,000 instructions per step (4 kHz at 168 MHz), goal <= 16,800 (10 kHz), for 6 joints, 1 virtual end-point, second approach (instructions, not cycles):
mpic:   fig7: cortex-m4 26,845 = 0.64 x bar, 1.60 x goal (bar met, goal not)
mpic:   fig9: cortex-m4 27,020 = 0.64 x bar, 1.61 x goal (bar met, goal not)
mpic: step cost per law (the largest count of the law's scenarios) against its bar and goal (set for the Cortex-M4; other presets for comparison):
| law                    | scenarios  |        cortex-m4 |    bar |   goal |
|------------------------|------------|-----------------:|-------:|-------:|
| second approach        | fig7, fig9 | 27,020 (NOT met) | 21,000 | 16,800 |
| conventional           | fig5       | 14,210 (bar met) | 16,800 | 12,000 |
| second approach, N = 3 | fig12      | 9,120 (goal met) | 16,800 | 10,000 |
mpic: cortex-m4 step image: stack used 5184 of 16384 bytes
mpic: every count is the same for every input set (data-independent timing)
"""),
    ("B", "cortex-m4,cortex-m3"): (1, """\
mpic: instructions per call under QEMU (-icount shift=0: SysTick deltas over 40 calls, net of an empty call); stack bytes of one call
| kernel      | cortex-m4 | cortex-m3 | stack cortex-m4 [B] | stack cortex-m3 [B] |
|-------------|----------:|----------:|--------------------:|--------------------:|
| gemm6       |     1,290 |     1,402 |                  96 |                  96 |
| chol6       |     2,311 |         - |                 224 |                   - |
| jacobi_svd6 |    48,210 |    51,007 |               1,184 |               1,192 |
mpic: cortex-m4 (cortex-m4): 5-instruction loop x 1000 = 5000 SysTick ticks; stack used 2340 of 16384 bytes
mpic: cortex-m3 (cortex-m3): 5-instruction loop x 1000 = 5000 SysTick ticks; stack used 2388 of 16384 bytes
mpic: control step: instructions of ONE Controller<Fixed<25>, N, NV>::step() under QEMU (the same counting), for each probe state of the scenario; stack bytes of one step
| scenario   | law          | N | NV | cortex-m4 |         cortex-m3 | stack cortex-m4 [B] | stack cortex-m3 [B] |
|------------|--------------|--:|---:|----------:|------------------:|--------------------:|--------------------:|
| fig5       | conventional | 6 |  1 |    14,210 |            15,876 |               2,100 |               2,104 |
| fig7       | second       | 6 |  1 |    26,845 |            27,284 |               2,676 |               2,680 |
| fig9       | second       | 6 |  1 |    16,500 | 43,110/43,190 (!) |               2,676 |               2,680 |
| fig12      | second       | 3 |  1 |     9,120 |             9,888 |               1,540 |               1,544 |
| step_extra | ?            | ? |  ? |       100 |                 - |                   - |                   - |
mpic: bar: <= 42,000 instructions per step (4 kHz at 168 MHz), goal <= 16,800 (10 kHz), for 6 joints, 1 virtual end-point, second approach (instructions, not cycles):
mpic:   fig7: cortex-m4 26,845 = 0.64 x bar, 1.60 x goal (bar met, goal not); cortex-m3 27,284 = 0.65 x bar, 1.62 x goal (bar met, goal not)
mpic:   fig9: cortex-m4 16,500 = 0.39 x bar, 0.98 x goal (goal met); cortex-m3 43,190 = 1.03 x bar, 2.57 x goal (bar NOT met)
mpic: step cost per law (the largest count of the law's scenarios) against its bar and goal (set for the Cortex-M4; other presets for comparison):
| law                    | scenarios  |        cortex-m4 |        cortex-m3 |    bar |   goal |
|------------------------|------------|-----------------:|-----------------:|-------:|-------:|
| second approach        | fig7, fig9 | 26,845 (NOT met) | 43,190 (NOT met) | 21,000 | 16,800 |
| conventional           | fig5       | 14,210 (bar met) | 15,876 (bar met) | 16,800 | 12,000 |
| second approach, N = 3 | fig12      | 9,120 (goal met) | 9,888 (goal met) | 16,800 | 10,000 |
mpic: cortex-m4 step image: stack used 5184 of 16384 bytes
mpic: cortex-m3 step image: stack used 5200 of 16384 bytes
mpic: (!) count differs between input sets: the timing is data-dependent
"""),
}


@pytest.mark.parametrize("variant,presets", list(TARGET_COUNT_OUT))
def test_target_count_prints_the_report_codes_tables(variant, presets, monkeypatch, capsys):
    """tools/mpic target count on canned, parsed QEMU reports: the same text as before the
    tables moved into tools/bench_report.py, and the exit status of the timing verdict."""
    mpic = load_mpic()
    texts = {("cortex-m4", "kernel"): KERNEL_M4, ("cortex-m3", "kernel"): KERNEL_M3,
             ("cortex-m4", "step"): STEP_M4, ("cortex-m3", "step"): STEP_M3}
    if variant == "B":
        texts["cortex-m4", "step"] = STEP_M4_B
        texts["cortex-m3", "kernel"] = KERNEL_M3_B
    built = []
    monkeypatch.setattr(mpic, "step_scalar", lambda preset: "fixed")
    monkeypatch.setattr(mpic, "build_cross", lambda presets, target=None: built.extend(presets))
    monkeypatch.setattr(mpic, "run_reports", lambda ps, timeout_s, image: {
        p: bench_report.parse(texts[p, image]) for p in ps})
    rc = mpic.do_target_count(presets.split(","), 30.0)
    want_rc, want_out = TARGET_COUNT_OUT[variant, presets]
    assert capsys.readouterr().out == want_out
    assert rc == want_rc and built == presets.split(",")


# The float peer's step image (cortex-m4f): counts that vary with the state, its out lines.
STEP_M4F = """\
image cortex-m4
case step_fig5 fig5 conventional 6 1
case step_fig7 fig7 second 6 1
out step_fig5 0 0 00000000 3f800000
out step_fig7 0 0 00000000 bf000000
count step_fig5 0 8129
count step_fig5 1 8091
count step_fig7 0 12995
count step_fig7 1 12995
stack step_fig5 1404
stack step_fig7 1764
stack_used 4304 16384
done 0
"""
PEER_OUT = """\
mpic: float peer cortex-m4f: the float build of the same step (Controller<float, N, NV>::step(), FPv4-SP FPU) under QEMU; its 2 out lines equal the host float build's bit for bit
| scenario | law          | N | NV | cortex-m4 fixed [instr] | cortex-m4f float [instr] | fixed / float | cortex-m4 fixed [cycles] | cortex-m4f float [cycles] | fixed / float cycles | fixed max rate [kHz] | float max rate [kHz] |
|----------|--------------|--:|---:|------------------------:|-------------------------:|--------------:|-------------------------:|--------------------------:|---------------------:|---------------------:|---------------------:|
| fig5     | conventional | 6 |  1 |                  14,210 |              8,091-8,129 |          1.75 |            16,800-21,000 |             11,200-12,000 |            1.50-1.75 |             8.0-10.0 |            14.0-15.0 |
| fig7     | second       | 6 |  1 |                  26,845 |                   12,995 |          2.07 |            33,600-33,600 |             16,800-16,800 |                 2.00 |              5.0-5.0 |            10.0-10.0 |
mpic: cycles: one traced step (the first probe state) priced by the Cortex-M4 TRM's timing, low-high bounds of tools/cycle_estimate.py's model (zero wait states); max rate = 168 MHz / cycles; fixed / float cycles: low / low and high / high; > 1: the float step on the FPU is faster
mpic: cortex-m4f step image: stack used 4304 of 16384 bytes
"""


def peer_setup(monkeypatch, host_lines):
    """tools/mpic with canned reports of cortex-m4 (fixed) and cortex-m4f (float), canned
    cycle estimates and the host float twin's out lines host_lines."""
    import cycle_estimate
    mpic = load_mpic()
    texts = {("cortex-m4", "kernel"): KERNEL_M4, ("cortex-m4", "step"): STEP_M4,
             ("cortex-m4f", "step"): STEP_M4F}
    monkeypatch.setattr(mpic, "step_scalar", lambda p: "float" if p == "cortex-m4f" else "fixed")
    monkeypatch.setattr(mpic, "build_cross", lambda presets, target=None: None)
    monkeypatch.setattr(mpic, "run_reports", lambda ps, timeout_s, image: {
        p: bench_report.parse(texts[p, image]) for p in ps})
    monkeypatch.setattr(mpic, "host_float_twin_out_lines", lambda timeout_s: host_lines)
    cycles = {"cortex-m4": {"step_fig5": (16_800, 21_000), "step_fig7": (33_600, 33_600)},
              "cortex-m4f": {"step_fig5": (11_200, 12_000), "step_fig7": (16_800, 16_800)}}
    monkeypatch.setattr(qemu_run, "load_manifest", lambda path: {"preset": path.parent.name})
    monkeypatch.setattr(cycle_estimate, "step_estimates", lambda manifest, tool: [
        (k, None, cycle_estimate.Estimate(0, lo, hi))
        for k, (lo, hi) in cycles[manifest["preset"]].items()])
    return mpic


def test_target_count_compares_the_float_peer_with_the_fixed_step(monkeypatch, capsys):
    mpic = peer_setup(monkeypatch, bench_report.parse(STEP_M4F).out_lines)
    rc = mpic.do_target_count(["cortex-m4", "cortex-m4f"], 30.0)
    out = capsys.readouterr().out
    assert rc == 0  # the float step's data-dependent counts do not fail the fixed step's verdict
    assert PEER_OUT in out
    assert out.endswith("mpic: every count is the same for every input set (data-independent timing)\n")


def test_target_count_fails_when_the_float_peer_differs_from_the_host_float_build(monkeypatch):
    lines = bench_report.parse(STEP_M4F).out_lines
    mpic = peer_setup(monkeypatch, [lines[0], lines[1].replace("bf000000", "bf000001")])
    with pytest.raises(mpic.MpicError, match=r"differs from the host float build .* in 1 of 2 out lines"):
        mpic.do_target_count(["cortex-m4", "cortex-m4f"], 30.0)


def test_the_shape_table_shows_the_float_peer_without_failing_on_its_data_dependence(monkeypatch, capsys):
    mpic = load_mpic()
    peer = SHAPE_SAMPLE.replace("count step_n2v0_second 1 8400", "count step_n2v0_second 1 8390")
    fixed = SHAPE_SAMPLE.replace("count step_n2v1_first 1 28004", "count step_n2v1_first 1 28000")
    texts = {"cortex-m4": fixed, "cortex-m4f": peer}
    monkeypatch.setattr(mpic, "step_scalar", lambda p: "float" if p == "cortex-m4f" else "fixed")
    monkeypatch.setattr(mpic, "build_cross", lambda presets, target=None: None)
    monkeypatch.setattr(mpic, "run_reports", lambda ps, timeout_s, image: {
        p: bench_report.parse(texts[p]) for p in ps})
    assert mpic.do_target_count(["cortex-m4", "cortex-m4f"], 30.0, shapes=True) == 0
    out = capsys.readouterr().out
    assert "cortex-m4f (the float peer: Controller<float, N, NV>::step()" in out
    assert "8,390-8,400 (20.0)" in out  # the float peer's range, not a (!) failure
    assert out.rstrip().endswith("every count is the same for every input set (data-independent timing)")


def test_step_cases_write_the_host_tools_configuration_exactly():
    import re

    import gen_step_cases
    from mpic_ref import ctl_config, scenarios

    sc = scenarios.get("fig12")
    cfg = ctl_config.from_scenario(sc, gen_step_cases.RATE_HZ)
    lines = list(gen_step_cases.config_assignments(cfg, "", len(sc.virtual_points)))
    assert "c.law = control::Law::kSecond;" in lines
    assert "c.end_effector.coords = control::Coords::kPolar;" in lines
    assert "c.end_effector.trajectory = control::TrajectoryKind::kPolarQuintic;" in lines
    assert not any(line.startswith("c.virtual_points[1]") for line in lines)  # NV = 1
    # Every double is a hexadecimal literal that reads back as the record's field, bit for bit.
    values = {}
    for line in lines:
        m = re.fullmatch(r"c\.(\S+) = (-?0x[0-9a-f.]+p[-+]\d+) /\* .* \*/;", line)
        if m:
            values[m.group(1)] = float.fromhex(m.group(2))
    assert values["end_effector.center_m[0]"] == sc.end_effector.point.center_m[0]
    assert values["end_effector.quintic_tf_s"] == 2.0
    assert values["rate_hz"] == 1000.0
    assert len(values) > 20
