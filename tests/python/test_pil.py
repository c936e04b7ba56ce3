"""Processor in the loop (docs/link.md, "The image"): the firmware's Cortex-M image under QEMU,
its UART0 bridged to LCM by mpic_serial_bridge, in the loop with mpic_plant (lockstep, udpm://
inside a private network namespace). The image runs the host node's control loop in the same
fixed-point build, so the closed loop must be the host-in-the-loop run bit for bit: every
column of the plant's trajectory CSV but the wall-clock ones (compute_ns, latency_ns, wake_ns,
node_wake_ns), for both cores and both shapes of the paper's scenarios."""
from __future__ import annotations

import csv
import dataclasses
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from mpic_ref import hil, scenarios  # noqa: E402

WALL_CLOCK = ("compute_ns", "latency_ns", "wake_ns", "node_wake_ns")
needs_netns = pytest.mark.skipif(not hil.can_make_netns(), reason="no private network namespace (root needed)")


def rows_without_wall_clock(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    skip = {rows[0].index(c) for c in WALL_CLOCK}
    return [[x for i, x in enumerate(r) if i not in skip] for r in rows]


def telemetry_messages(log: Path) -> list[dict]:
    import lcm
    t = hil.lcmtypes()
    out = []
    ev_log = lcm.EventLog(str(log), "r")
    for ev in ev_log:
        if ev.channel == "MPIC_TELEMETRY":
            m = t.telemetry_t.decode(ev.data)
            out.append({k: getattr(m, k) for k in m.__slots__})
    ev_log.close()
    return out


@needs_netns
@pytest.mark.parametrize("preset", hil.PIL_PRESETS)
@pytest.mark.parametrize("name,duration_s", [("fig12", 0.25), ("fig7", 0.15)])
def test_the_image_closes_the_loop_as_the_host_node_does(tmp_path, preset, name, duration_s):
    sc = scenarios.get(name)
    _, pil = hil.run_hil(sc, 1000.0, duration_s, 2, tmp_path / "pil", target=preset)
    _, host = hil.run_hil(sc, 1000.0, duration_s, 2, tmp_path / "hil", transport="inproc", scalar="fixed")
    assert pil["target"] == preset and host["target"] == "host"
    a = rows_without_wall_clock(tmp_path / "pil" / "hil" / "plant.csv")
    b = rows_without_wall_clock(tmp_path / "hil" / "hil" / "plant.csv")
    assert len(a) == round(duration_s * 1000) + 2  # header + every state
    assert a == b
    bridge = pil["bridge"]
    # Telemetry every 0.1 s of loop time; a command per state and the configuration's ack.
    telemetry = int(duration_s / 0.1 + 1e-9)
    assert pil["telemetry"]["channels"].get("MPIC_TELEMETRY", 0) == telemetry
    assert bridge["packets_to_lcm"] == len(a) - 1 + 1 + telemetry
    assert bridge["bad_crc"] == bridge["bad_cobs"] == bridge["overflows"] == 0
    # The image's first telemetry is the host node's, but for the compute times (wall clock on
    # the host, virtual time on the image).
    first = {k: v for k, v in telemetry_messages(tmp_path / "pil" / "run.lcmlog")[0].items()
             if not k.startswith("compute_")}
    host_first = {k: v for k, v in telemetry_messages(tmp_path / "hil" / "run.lcmlog")[0].items()
                  if not k.startswith("compute_")}
    assert first == host_first
    # compute_ns: the image's tick on SysTick, virtual nanoseconds = instructions under -icount 0.
    with open(tmp_path / "pil" / "hil" / "plant.csv", newline="") as f:
        cols = list(csv.DictReader(f))
    compute = [int(r["compute_ns"]) for r in cols]
    assert all(5_000 < c < 400_000 for c in compute), compute[:5]
    # One instruction count per tick whatever the data: every tick after the first (the one that
    # brings the configuration into force) within two SysTick ticks (80 instructions, 0.3 % of
    # a tick: the 40-instruction tick's quantisation of each end, docs/link.md).
    assert max(compute[1:]) - min(compute[1:]) <= 80, sorted(set(compute))
    # The image's own timing line (instructions) and stack: each part nonzero, the tick within
    # the response, and the painted stack's high-water mark below three quarters of its size.
    timing = pil["target_timing"]
    for part in hil.PIL_TIMING_PARTS:
        if part != "release":  # lockstep: no timer, no release
            assert 0 < timing[part]["min_instructions"] <= timing[part]["max_instructions"], timing
    assert timing["release"]["max_instructions"] == 0
    assert timing["release_period_us"] == 0  # TIMER0 stopped
    assert timing["tick"]["max_instructions"] < timing["response"]["min_instructions"]
    # The tick's parts (the ticks that ran the step): validation, law and limits inside it.
    parts = sum(timing[p]["min_instructions"] for p in ("validate", "step", "limits"))
    assert parts <= timing["tick"]["max_instructions"] <= parts + 3 * 40 + 1_000, timing
    assert timing["step"]["max_instructions"] - timing["step"]["min_instructions"] <= 40, timing
    assert abs(timing["tick"]["max_instructions"] - max(compute)) <= 40  # the same SysTick
    assert 0 < timing["stack_used_bytes"] < 0.75 * timing["stack_size_bytes"]


# The experiments each PIL preset runs closed loop: all seven on the first (the Cortex-M4); on
# the others one per law (conventional, first approach, second approach at a singular point).
# A 2-s experiment is 14-27 s of QEMU, bound by its emulated UART (docs/link.md). The control
# step of both cores is checked bit for bit against the host build on every scenario's and
# shape's step cases by the target tests (ctest: target.<preset>.step.bit_exact), and the images
# of both cores close the loop as the host node does, fig12's three joints in polar coordinates
# included, in test_the_image_closes_the_loop_as_the_host_node_does.
PIL_EXPERIMENTS = {hil.PIL_PRESETS[0]: tuple(scenarios.SCENARIOS),
                   **{p: ("fig5", "fig6", "fig9") for p in hil.PIL_PRESETS[1:]}}


@needs_netns
@pytest.mark.parametrize("preset", hil.PIL_PRESETS)
def test_every_experiment_on_the_image_meets_its_criteria_and_is_the_hil_run_byte_for_byte(tmp_path, preset):
    """The paper's experiments (PIL_EXPERIMENTS) over their 2-s criteria windows: controlled by
    the image, each meets its scenario's criteria, and its trajectory.csv is the lockstep HIL
    run's (the fixed-point host node) byte for byte: the whole loop is bit-exact between target
    and host."""
    from mpic_ref import engines, runio
    names = list(PIL_EXPERIMENTS[preset])
    s = engines.Settings(rate_hz=1000.0, duration_s=2.0, preset=preset, jobs=1)
    pil = engines.run_scenarios("pil", names, s, {n: tmp_path / "pil" / n for n in names}, compared=False)
    s_host = dataclasses.replace(s, transport="inproc")
    host = engines.run_scenarios("hil", names, s_host, {n: tmp_path / "hil" / n for n in names}, compared=False)
    for n in names:
        failed = [c.name for c in pil[n].criteria if not c.passed]
        assert not failed, (n, failed)
        a, b = tmp_path / "pil" / n / "trajectory.csv", tmp_path / "hil" / n / "trajectory.csv"
        runio.write_trajectory(pil[n].window, a)
        runio.write_trajectory(host[n].window, b)
        assert a.read_bytes() == b.read_bytes(), n
        assert len(a.read_text().splitlines()) == 2002  # header + 0 .. 2 s at 1 kHz


@needs_netns
def test_the_image_in_real_time_ticks_on_its_timer_at_the_configured_period(tmp_path):
    """--mode realtime: the image's loop ticks at the releases of its board timer (TIMER0, at the
    configuration's period: 1 kHz before one), with the latest state that came since the last
    tick; the plant runs on the wall clock. The test asserts only what holds whatever the
    machine's load: the run completes, the bridge neither blocks nor loses or corrupts a frame,
    the image takes the configuration, TIMER0's reload register (read back by the image) holds
    the configured period, releases and their latency are reported, and commands come back.
    The periods the loop achieves on the emulator's wall-clock-driven clock, and how many plant
    periods lack a fresh command, are wall-clock quantities: `./tools/mpic bench --realtime`
    measures them (docs/link.md, "Real time")."""
    sc = scenarios.get("fig12")
    rate_hz = 500.0
    _, info = hil.run_hil(sc, rate_hz, 0.5, 2, tmp_path, target="cortex-m4", mode="realtime")
    assert info["mode"] == "realtime"
    bridge = info["bridge"]
    assert bridge["write_errors"] == 0 and bridge["queue_full"] == 0, bridge
    assert bridge["bad_crc"] == bridge["bad_cobs"] == bridge["overflows"] == 0, bridge
    tel = telemetry_messages(tmp_path / "run.lcmlog")
    assert tel, "the image sent telemetry"
    assert tel[-1]["configs_accepted"] == 1 and tel[-1]["configs_rejected"] == 0
    assert tel[-1]["config_seq"] > 0
    timing = info["target_timing"]
    assert timing["release_period_us"] == round(1e6 / rate_hz), timing
    assert timing["release"]["max_instructions"] > 0
    assert info["plant"]["commands"] > 0


@needs_netns
def test_a_configuration_outside_the_envelope_is_rejected_by_the_image_naming_the_parameter(tmp_path):
    """The image's ack of a rejected configuration carries the host node's text of the envelope
    violation (control::envelope_text: the same code, its numbers as printf's %.6g)."""
    from mpic_ref.arm import Arm, TABLE_I_LINK
    sc = scenarios.get("fig7")
    heavy = dataclasses.replace(TABLE_I_LINK, mass_kg=25.0)
    bad = dataclasses.replace(sc, arm=Arm(links=(TABLE_I_LINK, TABLE_I_LINK, heavy) + (TABLE_I_LINK,) * 3))
    with pytest.raises(hil.HilError) as exc:
        hil.run_hil(bad, 1000.0, 0.05, 2, tmp_path, target="cortex-m4")
    assert "outside_envelope" in str(exc.value)
    assert "link 3: link mass [kg] = 25 is above the envelope's 20" in str(exc.value)


@pytest.mark.parametrize("preset", hil.PIL_PRESETS)
def test_the_standalone_board_image_has_no_semihosting_call(preset):
    """The board image (mpic_board_n6_v1.elf: the loop without semihosting, for a board without
    a debugger) has no `bkpt` instruction anywhere, while the emulator's image of the same shape
    has its semihosting trap; both come from the same source."""
    import json
    import subprocess
    tools = json.loads((hil.DEFAULT_BUILD.parent / preset / "mpic_target.json").read_text())

    def bkpts(elf):
        text = subprocess.run([tools["objdump"], "-d", str(elf)], capture_output=True, text=True, check=True).stdout
        return [ln for ln in text.splitlines() if "\tbkpt" in ln]

    board, _ = hil.pil_image(preset, 6, 1, standalone=True)
    emulator, _ = hil.pil_image(preset, 6, 1)
    assert bkpts(board) == []
    assert bkpts(emulator), "the emulator's image traps to the host"
    with pytest.raises(hil.HilError, match="no standalone board image of 3 joints"):
        hil.pil_image(preset, 3, 1, standalone=True)


@needs_netns
def test_the_standalone_board_image_runs_in_real_time_from_reset(tmp_path):
    """The board image under QEMU with no semihosting at all: it starts in real time, takes its
    configuration, sends telemetry and answers; it writes no timing line. (The release period
    it programs is the semihosting image's, from the same source, read back in
    test_the_image_in_real_time_ticks_on_its_timer_at_the_configured_period; the periods it
    achieves on the wall clock are the benchmark's, `./tools/mpic bench --realtime`.)"""
    sc = scenarios.get("fig7")
    rate_hz = 500.0
    with pytest.raises(hil.HilError, match="real time from reset"):
        hil.run_hil(sc, rate_hz, 0.1, 2, tmp_path / "ls", target="cortex-m4", standalone=True)
    # 1 s of wall clock: the image boots in real time from reset, and the configuration comes
    # over the emulated UART (about 45 kB/s: docs/link.md, "Real time").
    _, info = hil.run_hil(sc, rate_hz, 1.0, 2, tmp_path, target="cortex-m4", mode="realtime", standalone=True)
    assert info["target"] == "cortex-m4 (standalone)"
    assert info["target_timing"] is None
    assert (tmp_path / "hil" / "semihost.log").read_text() == ""
    bridge = info["bridge"]
    assert bridge["write_errors"] == 0 and bridge["queue_full"] == 0, bridge
    assert bridge["bad_crc"] == bridge["bad_cobs"] == bridge["overflows"] == 0, bridge
    tel = telemetry_messages(tmp_path / "run.lcmlog")
    assert tel and tel[-1]["configs_accepted"] == 1 and tel[-1]["config_seq"] > 0
    assert info["plant"]["commands"] > 0


@pytest.mark.parametrize("preset", hil.PIL_PRESETS)
def test_every_image_fits_the_ram_budget_and_the_flash_budget_up_to_one_virtual_point(preset):
    """arm-none-eabi-size of every PIL image and of the standalone board image: data + bss
    within hil.PIL_RAM_BUDGET_BYTES for every shape, text + data within
    hil.PIL_FLASH_BUDGET_BYTES for every shape with at most PIL_FLASH_BUDGET_MAX_VIRTUAL
    virtual end-points (docs/link.md, "Measured")."""
    import json
    import subprocess
    tools = json.loads((hil.DEFAULT_BUILD.parent / preset / "mpic_target.json").read_text())
    images = [(n, nv, hil.pil_image(preset, n, nv)[0]) for n in range(2, 7) for nv in range(3)]
    images.append((6, 1, hil.pil_image(preset, 6, 1, standalone=True)[0]))
    over = []
    for n, nv, elf in images:
        out = subprocess.run([tools["size"], str(elf)], capture_output=True, text=True, check=True).stdout
        text, data, bss = (int(x) for x in out.splitlines()[-1].split()[:3])
        assert data + bss <= hil.PIL_RAM_BUDGET_BYTES, (elf.name, data + bss)
        if nv <= hil.PIL_FLASH_BUDGET_MAX_VIRTUAL and text + data > hil.PIL_FLASH_BUDGET_BYTES:
            over.append((elf.name, text + data))
    assert not over, over


@pytest.mark.parametrize("preset", hil.PIL_PRESETS)
def test_the_state_path_of_every_image_is_integer_only(preset):
    """From a received byte to the command's frame (the image's receive_byte and on_state, which
    the image keeps out of line for this check): no soft-float helper, no FP instruction, no
    64-bit division helper and no indirect call is reachable; the configuration and the
    telemetry (soft double by design) are not on it."""
    sys.path.insert(0, str(REPO / "tests" / "target"))
    import target_checks as tc
    manifest = hil.DEFAULT_BUILD.parent / preset / "mpic_target.json"
    tools = __import__("json").loads(manifest.read_text())
    images = [hil.pil_image(preset, n, nv)[0] for n in range(2, 7) for nv in range(3)]
    images.append(hil.pil_image(preset, 6, 1, standalone=True)[0])
    for elf in images:
        code = tc.disassembly(tools["objdump"], str(elf))
        roots = [f for f in code if "8on_state" in f or "12receive_byte" in f or "10on_release" in f]
        assert len(roots) == 3, roots
        reach = tc.reachable_functions(code, roots)
        assert not tc.integer_only_problems(code, reach, "state path"), elf.name
        assert not [f for f in reach if "ldivmod" in f], elf.name
        # The loop's tick (inlined into the image's tick_and_send, or out of line) and the
        # control law's stages are on it.
        tick = [f for f in reach if ("ControlLoop" in f and "4tick" in f) or "13tick_and_send" in f]
        assert tick, "the loop's tick is on the path"
        assert [f for f in reach if "12hierarchical" in f or "14first_approach" in f], "the law is on the path"
        assert not [f for f in reach if "9configure" in f or "telemetry" in f], elf.name


def test_pil_arguments(tmp_path):
    sc = scenarios.get("fig12")
    with pytest.raises(hil.HilError, match="must be one of"):
        hil.run_hil(sc, 1000.0, 0.01, 2, tmp_path, target="cortex-m7")
    with pytest.raises(hil.HilError, match="lockstep or real time, fixed point"):
        hil.run_hil(sc, 1000.0, 0.01, 2, tmp_path, target="cortex-m4", mode="triggered")
    with pytest.raises(hil.HilError, match="lockstep or real time, fixed point"):
        hil.run_hil(sc, 1000.0, 0.01, 2, tmp_path, target="cortex-m4", scalar="float")
    with pytest.raises(hil.HilError, match="no PIL image of 7 joints"):
        hil.pil_image("cortex-m4", 7, 0)
    for n in range(2, 7):  # every shape of the host node has its image
        for nv in range(3):
            assert hil.pil_image("cortex-m3", n, nv)[0].is_file()
