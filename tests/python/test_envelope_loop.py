"""The closed loop over the envelope (tools/mpic_ref/envelope_loop.py, `accuracy --arms N
--closed-loop`): the scenario of a case, the host-in-the-loop run of a random arm against the
float64 reference's closed loop, and the sweep's verdict."""
from __future__ import annotations

import numpy as np
import pytest

from mpic_ref import envelope, envelope_loop as el, metrics, sim

# Case 9 of seed 0: three joints, the first approach at 4,180 Hz, no virtual end-point; its
# double build meets the target criteria (docs/envelope.md, "Closed loop").
PASSING_CASE = 9


def _case(i: int) -> envelope.Case:
    return envelope.random_case(np.random.default_rng([0, i]), i, states=1)


@pytest.mark.parametrize("i", range(8))
def test_the_closed_loop_scenario_is_the_cases_configuration_with_step_forces(i):
    case = _case(i)
    sc = el.scenario(case, seed=0)
    cfg = sc.controller_config(case.rate_hz)
    assert cfg.law == case.cfg.law and cfg.d_Nms == case.cfg.d_Nms
    assert cfg.end_effector == case.cfg.end_effector and cfg.virtual_points == case.cfg.virtual_points
    assert (cfg.W is None) == (case.cfg.W is None)
    if cfg.W is not None:
        assert np.array_equal(cfg.W, case.cfg.W)
    forces = np.array(sc.F_e + sc.F_v)
    assert forces.size == case.cfg.end_effector.point.dim + sum(v.point.dim for v in case.cfg.virtual_points)
    assert np.all(np.abs(forces) <= el.STEP_FORCE)
    polar = case.cfg.end_effector.point.coords != "cartesian"
    assert (not any(sc.F_e)) if polar else all(sc.F_e)
    assert el.scenario(case, seed=0) == sc  # reproducible
    if np.any(forces):  # another seed, other forces
        assert el.scenario(case, seed=1).F_e + el.scenario(case, seed=1).F_v != sc.F_e + sc.F_v


def test_a_random_arm_through_the_double_node_follows_the_reference_closed_loop(tmp_path):
    """The host-in-the-loop run of a random arm (C++ plant, the double firmware node) against
    the float64 reference's own closed loop (numpy plant and law): the same trajectory to
    metrics.AGREEMENT_LIMIT of each axis's excursion, and both meet the target criteria."""
    case = _case(PASSING_CASE)
    sc = el.scenario(case, seed=0)
    duration_s = 0.5
    r = el.build_run(sc, case.rate_hz, duration_s, "double", tmp_path / "double")
    assert not r["rejected"] and r["bounded"] and r["criteria_passed"], r
    ref = sim.simulate(sc, rate_hz=case.rate_hz, duration_s=duration_s, substeps=el.SUBSTEPS)
    assert metrics.generic_criteria(ref, metrics.axis_errors(ref))[0].passed
    _, agreement = metrics.trajectory_agreement(r["run"], ref, window_s=duration_s)
    assert agreement.passed, agreement.text


def _result(case, double, fixed, agreement):
    return {"case": case, "double": double, "fixed": fixed, "fixed_vs_double_over_peak": agreement,
            "acceptance": el.acceptance(double, fixed, agreement)}


def test_the_summary_counts_each_outcome_and_names_the_cases_that_fail_the_acceptance():
    met = {"rejected": False, "bounded": True, "criteria_passed": True, "saturated_steps": 0}
    missed = {"rejected": False, "bounded": True, "criteria_passed": False, "saturated_steps": 4}
    stopped = {"rejected": False, "error": "mpic_plant: no torque_command_t answering state seq 3",
               "stop_rules": {"range": 1}}
    rejected = {"rejected": True, "error": "mpic_plant: the firmware rejected configuration seq 1: error 8 "
                "(out_of_range): end-effector axis 1: target gain M_eff^-1 B_t [1/s] = 583 is outside "
                "its number format's range +-512"}
    results = [_result(0, met, met, 1e-5), _result(1, met, rejected, float("inf")),
               _result(2, met, met, 0.2), _result(3, stopped, stopped, float("inf")),
               _result(4, missed, missed, 1e-6)]
    s = el.summarise(results)
    assert s["double"] == {"rejected": 0, "stopped": 1, "stopped_by_rule": {"range": 1}, "bounded": 4,
                           "criteria_passed": 3, "with_saturated_steps": 1}
    assert s["fixed"]["rejected"] == 1 and s["fixed"]["stopped"] == 1 and s["fixed"]["criteria_passed"] == 2
    assert s["double_meets_criteria"] == 3 and s["fixed_meets_them_too"] == 2
    assert s["fixed_within_agreement"] == 1
    assert s["acceptance_failures"] == [1, 2]
    assert s["fixed_rejections_by_parameter"] == {"target gain M_eff^-1 B_t [1/s]": 1}


def test_an_arm_that_diverges_stops_the_loop_by_its_range_rule(tmp_path):
    """Case 68 of seed 0 (a conventional 100-Hz arm whose dissipation d dt is 80 times the
    smallest eigenvalue of its M, docs/envelope.md): the double build's first command throws the
    arm beyond the loop's joint-rate range; the loop answers no further state, and the run says
    which rule."""
    case = _case(68)
    r = el.build_run(el.scenario(case, seed=0), case.rate_hz, 0.5, "double", tmp_path / "double")
    assert not r["rejected"] and "error" in r, r
    assert r["stop_rules"].get("range", 0) >= 1, r
