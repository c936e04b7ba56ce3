"""Faults between the plant and the firmware: each fault type with its asserted behaviour.

The one-process HIL run (mpic_hil --faults) puts a seeded fault link between the plant and the
firmware node (host_sim/hil/fault_link.hpp): the plant runs simulated periods (each period:
its state, every delivery, the latest command held), so every run here is deterministic and
nothing depends on the wall clock. Throughout: the firmware never publishes a non-finite torque
or one beyond the configured limit, and the arm stays bounded. docs/timing.md ("Faults")
lists the behaviour each test asserts.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from mpic_ref import hil, scenarios  # noqa: E402

NAME = "fig12"           # 3 joints: the fastest scenario
RATE_HZ = 1000.0
DURATION_S = 0.8         # 801 periods
SUBSTEPS = 2
TIMEOUT_PERIODS = hil.TIMEOUT_PERIODS
FAULT_SAFE_MODE, FAULT_STATE_TIMEOUT = 1, 2
STATUS_NOT_CONFIGURED = 32


def run(tmp_path: Path, faults: dict, tag: str):
    sc = scenarios.get(NAME)
    r, info = hil.run_hil(sc, RATE_HZ, DURATION_S, SUBSTEPS, tmp_path / tag, faults=faults)
    cols = hil.read_plant_csv(tmp_path / tag / "hil" / "plant.csv", sc.arm.n)
    link = info["fault_link"]
    # Whatever the fault: the firmware's own output is finite and within the limits, and the
    # arm stays bounded.
    assert link["firmware_commands_not_finite"] == 0
    assert link["firmware_commands_beyond_limit"] == 0
    assert not r.diverged and np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.tau))
    return r, info, cols, link


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The run through a link without faults, and the plain lockstep run."""
    tmp = tmp_path_factory.mktemp("clean")
    linked = run(tmp, {"seed": 1}, "linked")
    plain, _ = hil.run_hil(scenarios.get(NAME), RATE_HZ, DURATION_S, SUBSTEPS, tmp / "plain",
                           transport="inproc")
    return linked, plain


def test_a_link_without_faults_is_transparent(clean):
    """Every state answered within its period: the run is the lockstep run, bit for bit."""
    (r, info, cols, link), plain = clean
    assert np.array_equal(r.q, plain.q) and np.array_equal(r.tau, plain.tau)
    assert cols["fresh"].all() and link["states"]["lost"] == 0
    assert link["commands"]["seen"] == r.t.size
    # The link saw the torques the plant applied (the largest of them, to the last bit).
    assert link["firmware_max_abs_tau_Nm"] == float(np.abs(r.tau).max())


def test_duplicates_are_rejected_and_change_nothing(clean, tmp_path):
    """Duplicated states are rejected by the firmware's seq rule (no second command), duplicated
    commands are the same command twice: the trajectory is the fault-free one, bit for bit."""
    (r0, *_), _ = clean
    r, info, cols, link = run(tmp_path, {"seed": 7, "state": {"duplicate": 0.2},
                                         "command": {"duplicate": 0.2}}, "dup")
    assert link["states"]["duplicated"] > 100 and link["commands"]["duplicated"] > 100
    assert info["telemetry"]["rejected_seq"] == link["states"]["duplicated"]
    assert np.array_equal(r.q, r0.q)


def test_a_junk_flood_costs_no_valid_state(clean, tmp_path):
    """1,000 junk messages per period on MPIC_STATE: each counted as a decode failure, none
    evicts the period's state (the trajectory is the fault-free one)."""
    (r0, *_), _ = clean
    r, info, cols, link = run(tmp_path, {"junk": {"channel": "MPIC_STATE", "per_period": 1000}}, "junk")
    assert link["junk_sent"] == 1000 * r.t.size
    assert info["telemetry"]["rejected_decode"] == link["junk_sent"]
    assert cols["fresh"].all() and np.array_equal(r.q, r0.q)


@pytest.mark.parametrize("side", ["state", "command"])
def test_lost_samples_are_tolerated_below_the_timeout(tmp_path, side):
    """5 % of the states (or commands) lost at random: the plant holds the last torque in those
    periods; no run of lost periods reaches the timeout, so the loop never enters safe mode."""
    r, info, cols, link = run(tmp_path, {"seed": 3, side: {"loss": 0.05}}, f"loss-{side}")
    lost = link["states" if side == "state" else "commands"]["lost"]
    assert 20 <= lost <= 70
    assert info["plant"]["periods_without_fresh_command"] == lost
    assert not np.any(cols["faults"] & FAULT_SAFE_MODE)


def test_reordered_states_are_rejected_as_stale(tmp_path):
    """A state held back behind the next arrives after it: the firmware rejects it by its seq,
    answers the newer one, and its period goes without a fresh command."""
    r, info, cols, link = run(tmp_path, {"seed": 5, "state": {"reorder": 0.05}}, "reorder")
    n = link["states"]["reordered"]
    assert n >= 10
    assert info["telemetry"]["rejected_seq"] == n
    assert info["plant"]["periods_without_fresh_command"] == n
    assert not np.any(cols["faults"] & FAULT_SAFE_MODE)


def test_corrupted_messages_never_reach_the_arm_as_nan_or_beyond_the_limit(tmp_path):
    """One byte flipped in 5 % of the states and of the commands: corrupted states are rejected
    (decode, range, NaN/Inf, seq, size) or, where the flip is in a low digit, used; the
    firmware's torques stay finite and within the limit (run() checks), the plant rejects the
    commands that do not decode or carry a non-finite torque."""
    r, info, cols, link = run(tmp_path, {"seed": 11, "state": {"corrupt": 0.05},
                                         "command": {"corrupt": 0.05}}, "corrupt")
    t = info["telemetry"]
    rejected = sum(t[k] for k in ("rejected_decode", "rejected_size", "rejected_not_finite",
                                  "rejected_range", "rejected_seq"))
    assert link["states"]["corrupted"] >= 20 and 0 < rejected <= link["states"]["corrupted"]
    assert info["plant"]["commands_bad"] <= link["commands"]["corrupted"]
    # The firmware's torques were looked at: the bound checked is not vacuous.
    assert link["firmware_max_abs_tau_Nm"] > 0.1


def test_a_burst_beyond_the_timeout_enters_safe_mode_until_a_rearm(tmp_path):
    """States lost over periods 300..319 (20 periods, the timeout is 3): the firmware's timeout
    latches safe mode (the watchdog of the lockstep loop is the next valid state's sample time);
    its commands are then the safe-mode damping, within the safe torque bound, until the
    operator's re-arm at period 400; after it the loop runs again."""
    r, info, cols, link = run(tmp_path, {"drop_states": [[300, 320]], "rearm_at": [400]}, "burst")
    f = cols["faults"]
    k = np.arange(f.size) + 1  # period = state seq
    assert not np.any(f[k < 300] & FAULT_SAFE_MODE)
    safe = (k >= 321) & (k < 400)
    assert np.all(f[safe] & FAULT_SAFE_MODE) and np.all(f[safe] & FAULT_STATE_TIMEOUT)
    assert np.all(np.abs(r.tau[safe]) <= hil.SAFE_TAU_MAX_NM + 1e-9)
    assert not np.any(f[k > 401] & FAULT_SAFE_MODE)
    assert info["telemetry"]["timeouts"] == 1 and link["rearms_sent"] == 1


def test_a_restarted_node_is_configured_again_and_runs(tmp_path):
    """The firmware node stopped at period 300 and a new one started at 320: no command in
    between (the plant holds the last one); the new node answers "not configured" (zero
    torque), and after two such answers the plant sends the configuration again (the documented
    recovery); the loop runs from the period after, with its trajectory time restarted."""
    r, info, cols, link = run(tmp_path, {"node_down": [[300, 320]]}, "restart")
    k = np.arange(r.t.size) + 1
    assert link["node_stops"] == 1 and link["node_starts"] == 1
    assert not cols["fresh"][(k >= 300) & (k < 320)].any()
    assert info["plant"]["config_resends"] == 1
    later = k >= 323
    assert cols["fresh"][later].all()
    assert not np.any(cols["status"][later] & STATUS_NOT_CONFIGURED)
    assert not np.any(cols["faults"][later] & FAULT_SAFE_MODE)


def test_a_delay_of_one_period_runs_on_older_states(clean, tmp_path):
    """Every state one period late: each command answers the previous period's state (none is
    fresh by the plant's rule), the loop still gets a state every period and never times out."""
    (r0, *_), _ = clean
    r, info, cols, link = run(tmp_path, {"state": {"delay_periods": 1}}, "delay")
    assert link["states"]["delayed"] == r.t.size
    assert not np.any(cols["faults"] & FAULT_SAFE_MODE)
    assert not np.array_equal(r.q, r0.q)


def test_command_jitter_holds_the_previous_torque_part_of_the_period(clean, tmp_path):
    """Each command arriving within the first half of its period: every one is still fresh, the
    plant holds the previous torque until it arrives, and the run differs from the fault-free
    one; a jitter of 0 is the fault-free run bit for bit."""
    (r0, *_), _ = clean
    r, info, cols, link = run(tmp_path, {"seed": 2, "command": {"jitter": 0.5}}, "jitter")
    assert cols["fresh"].all() and not np.array_equal(r.q, r0.q)
    r_zero, *_ = run(tmp_path, {"seed": 2, "command": {"jitter": 0.0}}, "jitter0")
    assert np.array_equal(r_zero.q, r0.q)


def test_bad_fault_specs_are_refused_with_the_field(tmp_path):
    for spec, field in (({"state": {"loss": 1.5}}, "state.loss"), ({"bogus": 1}, "bogus"),
                        ({"drop_states": [[5, 3]]}, "drop_states[0]"),
                        ({"state": {"jitter": 0.5}}, "state.jitter")):
        with pytest.raises(hil.HilError, match=field.replace("[", r"\[").replace("]", r"\]")):
            hil.run_hil(scenarios.get(NAME), RATE_HZ, 0.01, SUBSTEPS, tmp_path / "bad", faults=spec)
