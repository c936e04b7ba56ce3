"""Host-in-the-loop over LCM (issue 5): the launcher, the two processes, the acceptance runs.

Needs the host build (`./tools/mpic build`: mpic_plant, mpic_firmware_node, mpic_hil, the
lcm-gen Python types, libmpic_ctl for the firmware-engine runs compared with). The two-process
runs need a private network namespace (root, as in CI); where none can be made they are
skipped and the one-process run (memq://) is tested instead. Nothing here asserts wall-clock
speed (DEVELOPERS.md rule 6): lockstep runs are deterministic, and that is what is checked.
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

from mpic_ref import cli, hil, metrics, scenarios  # noqa: E402
from mpic_ref.tasks import Impedance  # noqa: E402

NETNS = hil.can_make_netns()
TRANSPORT = "netns" if NETNS else "inproc"
needs_netns = pytest.mark.skipif(not NETNS, reason="no private network namespace (not root)")
ALL = list(scenarios.SCENARIOS)


@pytest.fixture(scope="module")
def acceptance(tmp_path_factory):
    """The acceptance runs: every paper scenario through HIL in lockstep (2 s), and the
    firmware-engine runs they are compared with."""
    out = tmp_path_factory.mktemp("hil")
    res, refs = cli.hil_runs(ALL, 1000.0, 2.0, 2, {n: out / n for n in ALL}, "lockstep",
                             TRANSPORT, "fixed", jobs=2)
    return out, res, refs


@pytest.mark.parametrize("name", ALL)
def test_lockstep_meets_criteria_and_agrees_with_firmware_engine(acceptance, name):
    """Issue 5 acceptance: the reference issue's criteria hold for the HIL run, and its
    end-effector and virtual end-point trajectories are within 0.1 % of peak of the
    firmware-engine run's."""
    _, res, refs = acceptance
    run, errs, crits, rows = cli.judge_hil(name, res, refs, scenarios.CRITERIA_WINDOW_S)
    failed = [f"{c.name}: {c.text}" for c in crits if not c.passed]
    assert not failed
    agree = [c for c in crits if c.name == "agreement with the firmware-engine run"]
    assert len(agree) == 1 and agree[0].value < metrics.AGREEMENT_LIMIT
    assert len(rows) == 3 * (1 + len(scenarios.get(name).virtual_points))


@pytest.mark.parametrize("name", ALL)
def test_every_state_answered_nothing_rejected(acceptance, name):
    _, res, _ = acceptance
    run, _, info = res[name]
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


def test_lcm_log_replayable(acceptance):
    """The run's LCM log (lcm-logger format) holds every message of the run on our channels."""
    import lcm

    out, res, _ = acceptance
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
def test_lockstep_is_deterministic_across_transports(acceptance, tmp_path):
    """Lockstep is deterministic: the two-process run over UDP multicast in the namespace and
    the one-process run over memq:// give the same trajectory bit for bit."""
    out, res, _ = acceptance
    sc = scenarios.get("fig12")
    run, info = hil.run_hil(sc, 1000.0, 2.0, 2, tmp_path / "inproc", transport="inproc")
    assert info["transport"] == "inproc" and info["lcm_url"] == "memq://"
    ref = res["fig12"][0]
    assert np.array_equal(run.q, ref.q) and np.array_equal(run.tau, ref.tau)


def test_sim_hil_cli_writes_the_run(tmp_path):
    out = tmp_path / "fig11"
    rc = cli.main(["sim", "--scenario", "fig11", "--engine", "hil", "--out", str(out),
                   "--no-plots", "--transport", TRANSPORT, "--duration", "0.5"])
    s = json.loads((out / "summary.json").read_text())
    assert rc == 0 and s["engine"] == "hil" and s["transport"] == TRANSPORT
    assert (out / "trajectory.csv").is_file() and (out / "run.lcmlog").stat().st_size > 0
    assert s["plant"]["steps"] == 501 and s["firmware_telemetry"]["configs_accepted"] == 1
    names = [c["name"] for c in s["criteria"]]
    assert "agreement with the firmware-engine run" in names and "bounded" in names


def test_rejected_configuration_is_reported(tmp_path):
    """A configuration the firmware rejects: the run stops with its error name, no trajectory."""
    sc = scenarios.get("fig5")
    bad_imp = Impedance.diag((0.4, 0.25, 0.4), (2.0, 2.5, 4.0), (10.0, -100.0, 10.0))
    bad = dataclasses.replace(sc, end_effector=dataclasses.replace(sc.end_effector, impedance=bad_imp))
    with pytest.raises(hil.HilError, match="negative"):
        hil.run_hil(bad, 1000.0, 0.1, 2, tmp_path, transport=TRANSPORT)
    assert not (tmp_path / "trajectory.csv").exists()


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


@needs_netns
def test_realtime_runs(tmp_path):
    """Real time: the firmware runs its own periodic loop on the wall clock. Timing is not
    asserted (rule 6): the run completes, stays bounded, and commands arrive."""
    run, info = hil.run_hil(scenarios.get("fig7"), 1000.0, 0.3, 2, tmp_path, mode="realtime",
                            transport="netns")
    assert run.t.size == 301 and not run.diverged
    assert info["plant"]["exit_code"] == 0 and info["plant"]["commands"] > 0
    assert np.all(np.isfinite(run.tau))
