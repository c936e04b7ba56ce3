"""Host-in-the-loop over LCM: the launcher, the two processes, the acceptance runs.

Needs the host build (`./tools/mpic build`: mpic_plant, mpic_firmware_node, mpic_hil, the
lcm-gen Python types, libmpic_ctl for the firmware-engine runs compared with). Every run is
made on both transports: netns, the two processes over UDP multicast in a private network
namespace (root, as in CI), and inproc, the one process over memq://. Where no namespace can
be made the netns runs are skipped, each with its reason in pytest's summary, and only the
inproc runs are tested. Nothing here asserts wall-clock speed (wall-clock speed is measured by
the benchmark, `./tools/mpic bench`, never asserted by a test): lockstep runs are
deterministic, and that is what is checked.
"""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from mpic_ref import cli, engines, hil, metrics, scenarios  # noqa: E402
from mpic_ref.tasks import Impedance  # noqa: E402

NETNS = hil.can_make_netns()
NO_NETNS = ("no private network namespace can be made here (not root): the two-process netns "
            "transport is not tested, only the one-process inproc run")
needs_netns = pytest.mark.skipif(not NETNS, reason=NO_NETNS)
TRANSPORTS = [pytest.param("netns", marks=needs_netns), "inproc"]
ALL = list(scenarios.SCENARIOS)
SETTINGS = engines.Settings(rate_hz=1000.0, duration_s=2.0, substeps=2, scalar="fixed",
                            mode="lockstep", jobs=2)


@pytest.fixture(scope="module")
def firmware_runs():
    """The firmware-engine runs (2 s, fixed point) the HIL runs are compared with."""
    return engines.run_scenarios("firmware", ALL, SETTINGS, judged=False)


@pytest.fixture(scope="module", params=TRANSPORTS)
def acceptance(request, tmp_path_factory, firmware_runs):
    """The acceptance runs on one transport: every paper scenario through HIL in lockstep
    (2 s), each judged by its criteria and its agreement with the firmware-engine run."""
    transport = request.param
    out = tmp_path_factory.mktemp(f"hil-{transport}")
    s = dataclasses.replace(SETTINGS, transport=transport)
    res = engines.run_scenarios("hil", ALL, s, {n: out / n for n in ALL}, judged=False)
    for n, r in res.items():
        base = scenarios.baseline(n)
        engines.judge(r, res[base] if base else None, firmware_runs[n].run)
    return transport, out, res


@pytest.mark.parametrize("name", ALL)
def test_lockstep_meets_criteria_and_agrees_with_firmware_engine(acceptance, name):
    """The scenario's criteria hold for the HIL run, and its end-effector and virtual
    end-point trajectories are within 0.1 % of peak of the firmware-engine run's."""
    transport, _, res = acceptance
    r = res[name]
    assert r.info["transport"] == transport
    failed = [f"{c.name}: {c.text}" for c in r.criteria if not c.passed]
    assert not failed
    agree = [c for c in r.criteria if c.name == "agreement with the firmware-engine run"]
    assert len(agree) == 1 and agree[0].value < metrics.AGREEMENT_LIMIT
    assert len(r.agreement) == 3 * (1 + len(scenarios.get(name).virtual_points))


@pytest.mark.parametrize("name", ALL)
def test_every_state_answered_nothing_rejected(acceptance, name):
    _, _, res = acceptance
    run, info = res[name].run, res[name].info
    steps = run.t.size
    assert steps == 2001 and not run.diverged
    p = info["plant"]
    assert p["exit_code"] == 0 and p["steps"] == steps and p["commands"] == steps
    assert p["commands_other"] == 0 and p["commands_bad"] == 0
    tel = info["telemetry"]
    for k in ("rejected_decode", "rejected_size", "rejected_not_finite", "rejected_range",
              "rejected_seq", "timeouts", "configs_rejected"):
        assert tel[k] == 0, k
    assert tel["configs_accepted"] == 1 and tel["faults"] == 0
    assert tel["mode"] == hil.lcmtypes().telemetry_t.MODE_RUN
    assert info["faults_or"] == 0
    # No command of a paper scenario is flagged: no saturation, no limit, full rank (fig8/fig9's
    # singular J_c is the virtual end-point level's, not the end-effector level's).
    assert info["status_or"] == 0


def test_fig8_criterion_sees_the_hil_controller(acceptance, tmp_path):
    """fig8's criterion on HIL runs: the first approach meets it with margin; fig8's scenario
    sent to the firmware with the second approach's law fails it."""
    transport, _, res = acceptance
    c = next(c for c in res["fig8"].criteria if c.name == "(34) realised impedance residual vs force")
    assert c.passed and c.value < 0.2 * metrics.REALISED_IMPEDANCE_RATIO_LIMIT, c.text
    wrong = dataclasses.replace(scenarios.get("fig8"), law="second")
    run, _ = hil.run_hil(wrong, 1000.0, 2.0, 2, tmp_path, transport=transport)
    c = metrics.realised_impedance_criterion(run)
    assert not c.passed and c.value > 30 * metrics.REALISED_IMPEDANCE_RATIO_LIMIT, c.text


def test_lcm_log_replayable(acceptance):
    """The run's LCM log (lcm-logger format) holds every message of the run on our channels."""
    import lcm

    _, out, _ = acceptance
    log_path = out / "fig7" / "run.lcmlog"
    t = hil.lcmtypes()
    counts, seqs = {}, []
    for ev in lcm.EventLog(str(log_path), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
        if ev.channel == "MPIC_COMMAND":
            seqs.append(t.torque_command_t.decode(ev.data).state_seq)
        elif ev.channel == "MPIC_STATE":
            assert t.joint_state_t.decode(ev.data).num_joints == 6
    assert counts["MPIC_STATE"] == counts["MPIC_COMMAND"] == 2001
    assert counts["MPIC_CONFIG_ACK"] >= 1 and counts["MPIC_TELEMETRY"] >= 1
    assert seqs == list(range(1, 2002))
    # lcm-logplayer reads it (playing into its own memq://: nothing reaches any network).
    tool = REPO / ".venv" / "bin" / "lcm-logplayer"
    r = subprocess.run([str(tool), "--lcm-url=memq://", "--speed=1000", str(log_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


@needs_netns
def test_lockstep_is_deterministic_across_transports(tmp_path):
    """Lockstep is deterministic: the two-process run over UDP multicast in the namespace and
    the one-process run over memq:// give the same trajectory bit for bit."""
    sc = scenarios.get("fig12")
    runs = {}
    for transport in ("netns", "inproc"):
        run, info = hil.run_hil(sc, 1000.0, 2.0, 2, tmp_path / transport, transport=transport)
        assert info["transport"] == transport
        assert info["lcm_url"] == (hil.NETNS_LCM_URL if transport == "netns" else "memq://")
        runs[transport] = run
    assert np.array_equal(runs["netns"].q, runs["inproc"].q)
    assert np.array_equal(runs["netns"].tau, runs["inproc"].tau)


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_sim_hil_cli_writes_the_run(tmp_path, transport):
    out = tmp_path / "fig11"
    rc = cli.main(["sim", "--scenario", "fig11", "--engine", "hil", "--out", str(out),
                   "--no-plots", "--transport", transport, "--duration", "0.5"])
    s = json.loads((out / "summary.json").read_text())
    assert rc == 0 and s["engine"] == "hil" and s["transport"] == transport
    assert (out / "trajectory.csv").is_file() and (out / "run.lcmlog").stat().st_size > 0
    assert s["plant"]["steps"] == 501 and s["firmware_telemetry"]["configs_accepted"] == 1
    names = [c["name"] for c in s["criteria"]]
    assert "agreement with the firmware-engine run" in names and "bounded" in names


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_rejected_configuration_is_reported(tmp_path, transport):
    """A configuration the firmware rejects: the run stops with its error name, no trajectory."""
    sc = scenarios.get("fig5")
    bad_imp = Impedance.diag((0.4, 0.25, 0.4), (2.0, 2.5, 4.0), (10.0, -100.0, 10.0))
    bad = dataclasses.replace(sc, end_effector=dataclasses.replace(sc.end_effector, impedance=bad_imp))
    with pytest.raises(hil.HilError, match="negative"):
        hil.run_hil(bad, 1000.0, 0.1, 2, tmp_path, transport=transport)
    assert not (tmp_path / "trajectory.csv").exists()


LIGHT_OUTER_LINKS_D_NMS = 0.5


def _light_outer_links():
    """fig7's layout on an arm with lighter, shorter outer links (masses 2.5 .. 0.4 kg,
    inertias 0.03 .. 0.002 kg m^2) and d = 0.5 N m s/rad (half the stable limit of its explicit
    dissipation at 1 kHz, min_k I_k / (2 dt) = 1: docs/envelope.md): inside the envelope, and
    the fixed-point step saturates from the first state."""
    from mpic_ref.arm import Arm, Link
    sc = scenarios.get("fig7")
    L = np.linspace(0.4, 0.25, 6)
    arm = Arm(tuple(Link(length_m=float(l), mass_kg=float(m), com_m=float(l / 2), inertia_kgm2=float(i))
                    for l, m, i in zip(L, np.geomspace(2.5, 0.4, 6), np.geomspace(0.03, 0.002, 6))))
    ee = dataclasses.replace(sc.end_effector, point=dataclasses.replace(sc.end_effector.point, s_m=float(L[-1])))
    vp = sc.virtual_points[0]
    vp = dataclasses.replace(vp, point=dataclasses.replace(vp.point, s_m=float(L[2] / 2)))
    return dataclasses.replace(sc, name="light-outer-links", arm=arm, end_effector=ee, virtual_points=(vp,),
                               d_Nms=LIGHT_OUTER_LINKS_D_NMS)


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_saturated_steps_enter_latched_safe_mode(tmp_path, transport):
    """Closed loop over LCM: the fixed-point node saturates from the first step on this arm;
    after saturation_steps (3) of them it is in latched safe mode (FAULT_SATURATION), damping
    the arm with bounded torque instead of driving it: the run stays bounded."""
    run, info = hil.run_hil(_light_outer_links(), 1000.0, 0.2, 2, tmp_path, transport=transport)
    tel = info["telemetry"]
    assert tel["mode"] == 2  # MODE_SAFE
    assert tel["faults"] & 16 and tel["faults"] & 1  # FAULT_SATURATION | FAULT_SAFE_MODE
    # Two saturated commands published, then the third step's safe-mode command (flagged too);
    # every later tick is safe mode, where the controller does not run.
    assert tel["saturation_trips"] == 1 and tel["saturated_steps"] == 3
    assert np.all(np.isfinite(run.tau))
    # From the third command on, the safe-mode torque: -d qd within the safe bound.
    assert np.max(np.abs(run.tau[2:])) <= hil.SAFE_TAU_MAX_NM
    assert np.max(np.abs(run.qd)) < 1.0


def test_bad_arguments(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mpic_ref.cli", "sim", "--scenario", "fig7",
                        "--engine", "reference", "--mode", "lockstep", "--out", str(tmp_path / "x")],
                       cwd=REPO / "tools", capture_output=True, text=True)
    assert r.returncode == 2 and "--engine hil only" in r.stderr
    with pytest.raises(hil.HilError, match="lockstep only"):
        hil.run_hil(scenarios.get("fig7"), 1000.0, 0.1, 2, tmp_path, mode="realtime",
                    transport="inproc")
    with pytest.raises(hil.HilError, match="build it with"):
        hil.run_hil(scenarios.get("fig7"), 1000.0, 0.1, 2, tmp_path, build_dir=tmp_path / "nobuild")



def test_a_relative_output_directory_works(tmp_path, monkeypatch):
    """The run spec's paths are absolute: the plant resolves relative ones from the spec's own
    directory, so a relative --out once named its configuration twice."""
    monkeypatch.chdir(tmp_path)
    run, info = hil.run_hil(scenarios.get("fig12"), 1000.0, 0.05, 2, Path("rel/out"), transport="inproc")
    assert info["plant"]["exit_code"] == 0 and run.t.size == 51
    assert (tmp_path / "rel" / "out" / "hil" / "plant.csv").is_file()


@needs_netns
@pytest.mark.parametrize("mode", ["realtime", "triggered"])
def test_realtime_runs(tmp_path, mode):
    """Real time: the firmware runs its own periodic loop on the wall clock (realtime), or ticks
    on each state's arrival with a watchdog (triggered), both processes asking for SCHED_FIFO
    (said and ignored where not permitted). Their timing is not asserted (wall-clock speed is
    measured by `bench --jitter`, never asserted by a test): the run completes, stays bounded,
    commands arrive, and the firmware answers states by their seq (triggered: most of them
    fresh, the watchdog never in safe mode while the plant runs)."""
    run, info = hil.run_hil(scenarios.get("fig7"), 1000.0, 0.3, 2, tmp_path, mode=mode,
                            transport="netns", rt_priority=10)
    assert run.t.size == 301 and not run.diverged
    assert info["plant"]["exit_code"] == 0 and info["plant"]["commands"] > 0
    assert np.all(np.isfinite(run.tau))
    cols = hil.read_plant_csv(tmp_path / "hil" / "plant.csv", 6)
    assert cols["wake_ns"].min() >= 0 and np.all(cols["node_wake_ns"][cols["fresh"]] >= 0)
    launcher = (tmp_path / "hil" / "launcher.log").read_text()
    assert "mpic_plant: real time:" in launcher


@needs_netns
def test_a_killed_firmware_process_is_restarted_and_configured_again(tmp_path):
    """The firmware process killed (SIGKILL) 0.4 s into a triggered real-time run and a new one
    started at 0.6 s: the plant holds its last command meanwhile, the new process answers "not
    configured", the plant sends the configuration again (docs/timing.md), and the loop runs on:
    the last command is a configured one, outside safe mode, and the arm stays bounded. The
    outcome is asserted, not its timing: the state timeout is 50 periods, not the default 3
    (3 ms at 1 kHz, which a scheduling delay on a loaded 2-core VM exceeds now and then: the
    new process then latched safe mode by timeout in about 1 of 8 runs, before and after)."""
    run, info = hil.run_hil(scenarios.get("fig12"), 1000.0, 1.5, 2, tmp_path, mode="triggered",
                            transport="netns", rt_priority=10, node_restart=(0.4, 0.6),
                            timeout_periods=50)
    cols = hil.read_plant_csv(tmp_path / "hil" / "plant.csv", 3)
    assert info["plant"]["exit_code"] == 0
    assert info["plant"]["config_resends"] >= 1
    assert not cols["fresh"].all()  # nothing answered while no firmware ran
    assert cols["fresh"][-1]
    assert not cols["status"][-1] & 32 and not cols["faults"][-1] & 1  # configured, not in safe mode
    assert not run.diverged and np.all(np.isfinite(run.tau))


@needs_netns
def test_a_killed_plant_is_restarted_and_the_firmware_recovers_by_its_configuration_and_a_rearm(tmp_path):
    """The plant killed (SIGKILL) 0.4 s into a triggered real-time run and a new one started at
    0.6 s, its seq and clock from the start (docs/hil.md, "Restarts"): meanwhile the firmware
    times out into safe mode; the new plant's configuration drops the sample gate's
    baselines, its first state is answered in safe mode, it sends one re-arm, and the run goes
    on configured, outside safe mode, every state answered from the re-arm on (the real-time
    schedule's misses aside), the arm bounded. The outcome is asserted, not its timing: the
    state timeout is 50 periods (the 0.2 s without a plant still exceeds it), not the default 3,
    which a scheduling delay on a loaded 2-core VM exceeds now and then (the firmware then
    latched safe mode by timeout again near the run's end, once in a fresh clone's run)."""
    run, info = hil.run_hil(scenarios.get("fig12"), 1000.0, 1.0, 2, tmp_path, mode="triggered",
                            transport="netns", rt_priority=10, plant_restart=(0.4, 0.6),
                            timeout_periods=50)
    cols = hil.read_plant_csv(tmp_path / "hil" / "plant.csv", 3)
    assert info["plant"]["exit_code"] == 0
    assert info["plant"]["rearms_sent"] == 1
    assert cols["faults"][0] & 3 == 3  # the answer to state 1: safe mode by the timeout
    assert not cols["faults"][-1] & 1 and not cols["status"][-1] & 32 and cols["fresh"][-1]
    assert cols["fresh"].mean() > 0.9
    tel = info["telemetry"]
    assert tel["timeouts"] >= 1 and tel["configs_accepted"] >= 2, tel
    assert (tmp_path / "hil" / "plant_before_restart.lcmlog").stat().st_size > 0
    assert not run.diverged and np.all(np.isfinite(run.tau))
