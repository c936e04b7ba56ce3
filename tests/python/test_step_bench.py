"""The control-step benchmark (docs/target_step.md) against the host tools' controller.

tests/target/ shows that the Cortex-M images print the same `out` lines as the host twin
mpic_step_bench_host; this closes the chain: the twin's torques and status at the generated
probe states (tools/gen_step_cases.py) are those of the C ABI's fixed-point build
(build/host/host/ctl_abi/libmpic_ctl.so, which probe, accuracy and sim --engine firmware use),
bit for bit. Both come from `./tools/mpic build`; without them the test fails with the command
to run (it is never skipped).
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

import bench_report
import gen_step_cases
from mpic_ref import firmware, scenarios

REPO = Path(__file__).resolve().parents[2]
HOST_TWIN = REPO / "build" / "host" / "firmware" / "bench" / "mpic_step_bench_host"
TORQUE_FRAC_BITS = 16  # ControlTypes<Fixed>::torque_type, Q16: the ABI returns raw * 2^-16
# Output words of a state (firmware/bench/step_cases.cpp): configure() result, status, two
# ranks, then the N torques of the steady step.
WORD_STATUS, WORD_RANK0, WORD_RANK1, WORD_TAU = 1, 2, 3, 4


def _s32(x: int) -> int:
    return x - (1 << 32) if x >= 1 << 31 else x


def test_step_twin_equals_the_c_abi_fixed_build():
    assert HOST_TWIN.is_file(), f"{HOST_TWIN} not found: build it with `./tools/mpic build`"
    firmware.load_library()  # fails with the build command if it is missing
    run = subprocess.run([str(HOST_TWIN)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr
    words: dict[tuple[str, int], list[int]] = {}
    for line in bench_report.parse(run.stdout).out_lines:
        f = line.split()
        words.setdefault((f[1], int(f[2])), []).extend(int(x, 16) for x in f[4:])
    checked = 0
    for index, (name, sc) in enumerate(scenarios.SCENARIOS.items()):
        n = sc.arm.n
        dims_v = [vp.point.dim for vp in sc.virtual_points]
        for k, st in enumerate(gen_step_cases.scenario_states(index, sc)):
            w = words[f"step_{name}", k]
            fw = firmware.FirmwareController(sc, gen_step_cases.RATE_HZ, "fixed")
            f_e = st["f_e"][:sc.end_effector.point.dim]
            f_v = np.concatenate([st["f_v"][j][:d] for j, d in enumerate(dims_v)])
            args = (st["t"], st["q"][:n], st["qd"][:n], f_e, f_v)
            fw.step(*args)  # the twin's first step (applies the configuration)
            tau = fw.step(*args)  # the steady step the images count
            want = np.ldexp(np.array([_s32(x) for x in w[WORD_TAU:WORD_TAU + n]], float),
                            -TORQUE_FRAC_BITS)
            assert np.array_equal(tau, want), (name, st["name"], tau, want)
            assert fw.last_status == w[WORD_STATUS], (name, st["name"])
            assert fw.last_level_rank == (_s32(w[WORD_RANK0]), _s32(w[WORD_RANK1]))
            fw.close()
            checked += 1
    assert checked == len(scenarios.SCENARIOS) * gen_step_cases.STATES_PER_SCENARIO


def test_shape_cases_cover_every_size_and_law_and_meet_their_state_expectations():
    """The shape image's cases (gen_step_cases.py --shapes, `./tools/mpic target count --shapes`,
    built on demand, not by the tests): every N = 2..6, NV = 0..min(2, N - 1) and law once; the
    C ABI's fixed build (bit-exact with the images: the test above and tests/target) accepts
    each configuration and, at the generated states, raises the status bits each state is built
    for and none it must not, as the image's check() requires."""
    cases = gen_step_cases.shape_scenarios()
    want = {(n, nv, law) for n in range(2, 7) for nv in range(0, min(2, n - 1) + 1)
            for law in ("conventional", "first", "second")}
    got = {(sc.arm.n, len(sc.virtual_points), sc.law) for sc in cases.values()}
    assert got == want and len(cases) == len(want) == 42
    for index, (name, sc) in enumerate(cases.items()):
        assert name == f"n{sc.arm.n}v{len(sc.virtual_points)}_{sc.law}"
        n = sc.arm.n
        dims_v = [vp.point.dim for vp in sc.virtual_points]
        states = gen_step_cases.scenario_states(index, sc, singular_flag=False)
        with firmware.FirmwareController(sc, gen_step_cases.RATE_HZ, "fixed") as fw:
            for st in states:
                f_e = st["f_e"][:sc.end_effector.point.dim]
                f_v = np.concatenate([st["f_v"][j][:d] for j, d in enumerate(dims_v)]) if dims_v else []
                fw.evaluate(st["t"], st["q"][:n], st["qd"][:n], f_e, f_v)
                status = fw.last_status
                assert status & st["set"] == st["set"], (name, st["name"], hex(status))
                assert status & st["clear"] == 0, (name, st["name"], hex(status))


def test_the_committed_shape_counts_cover_every_shape_on_both_cores():
    """tools/mpic_ref/step_counts.json (`./tools/mpic target count --shapes --json`, read by
    `check`): a count for every shape case on both fixed-point cross presets, rising with N
    within a law and NV (the step's work grows with the joints), and the float peer's."""
    import json

    from mpic_ref import cli

    doc = json.loads(cli.STEP_COUNTS_FILE.read_text())
    names = set(gen_step_cases.shape_scenarios())
    for preset in ("cortex-m4", "cortex-m3"):
        counts = doc["instructions"][preset]
        assert set(counts) == names, preset
        for law in gen_step_cases.SHAPE_LAWS:
            for nv in range(3):
                series = [counts[f"n{n}v{nv}_{law}"] for n in range(max(2, nv + 1), 7)]
                assert series == sorted(series) and len(set(series)) == len(series), (preset, law, nv)
    assert doc["command"] == bench_report.SHAPE_COUNTS_COMMAND
    # The float peer (the float step on a Cortex-M4F): every shape, each cheaper than the
    # fixed-point step of the same shape on the M4.
    peer, fixed = doc["instructions"][cli.FLOAT_PEER_PRESET], doc["instructions"]["cortex-m4"]
    assert set(peer) == names
    assert all(peer[k] < fixed[k] for k in names), {k: (peer[k], fixed[k]) for k in names}
