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
    targets = (case.cfg.end_effector, *case.cfg.virtual_points)
    assert forces.size == sum(t.point.dim for t in targets)
    # Each axis's force is within its bound: STEP_FORCE, and a static deflection F/K of the
    # target within DEFLECTION_REACH of the point's reach (DEFLECTION_RAD on angular axes);
    # none on an axis without stiffness, nor on a polar end-effector.
    f_max = np.array([f for t in targets for f in el.step_force_max(case.scenario.arm, t)])
    K = np.concatenate([np.diag(np.asarray(t.impedance.K, float)) for t in targets])
    reach = np.concatenate([[sum(l.length_m for l in case.scenario.arm.links[: t.point.link - 1]) + t.point.s_m]
                            * t.point.dim for t in targets])
    angular = np.concatenate([[ax == "phi" for ax in t.point.axes] for t in targets])
    assert np.all(f_max <= el.STEP_FORCE) and np.all(f_max >= 0.0)
    assert np.all(f_max[K == 0.0] == 0.0) and np.all(f_max[K > 0.0] > 0.0)
    stiff = K > 0.0
    deflection = np.where(angular, el.DEFLECTION_RAD, el.DEFLECTION_REACH * reach)
    assert np.all(np.abs(forces[stiff]) / K[stiff] <= deflection[stiff] * (1 + 1e-12))
    polar = case.cfg.end_effector.point.coords != "cartesian"
    dim_e = case.cfg.end_effector.point.dim
    assert np.all(np.abs(forces) <= f_max)
    if polar:
        assert not any(sc.F_e)
    else:
        assert np.all((forces[:dim_e] != 0.0) == (f_max[:dim_e] > 0.0))
    assert np.all((forces[dim_e:] != 0.0) == (f_max[dim_e:] > 0.0))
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
    r = el.build_run(sc, case.rate_hz, duration_s, "double", tmp_path / "double", el.substeps(case))
    assert not r["rejected"] and r["bounded"] and r["criteria_passed"], r
    ref = sim.simulate(sc, rate_hz=case.rate_hz, duration_s=duration_s, substeps=el.substeps(case))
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
    """Case 31 of seed 0 (a conventional 2-joint arm at 329 Hz whose end-effector target has
    B_t dt / M_t = 85 on its x axis: a viscous time constant M_t / B_t of 36 us against a 3-ms
    period, docs/envelope.md): within a few periods the double build's commands throw the arm
    beyond the loop's joint-rate range; the loop answers no further state, and the run says
    which rule."""
    case = _case(31)
    imp = case.cfg.end_effector.impedance
    assert imp.B[0, 0] / (case.rate_hz * imp.M[0, 0]) > 80.0
    r = el.build_run(el.scenario(case, seed=0), case.rate_hz, 0.5, "double", tmp_path / "double",
                     el.substeps(case))
    assert not r["rejected"] and "error" in r, r
    assert r["stop_rules"].get("range", 0) >= 1, r


def test_the_plant_takes_enough_sub_steps_for_the_friction_of_a_light_arm(tmp_path):
    """Case 68 of seed 0 (six light links, the smallest eigenvalue of M(q0) 7.3e-5 kg m^2, joint
    friction up to 5 N m s/rad, 100 Hz): with SUBSTEPS the plant's RK4 step h b / lambda is far
    beyond its stability limit and the plant itself diverges in the first period; with
    substeps(case) (h b / lambda <= RK4_FRICTION_STEP) the same run stays bounded."""
    case = _case(68)
    arm = case.scenario.arm
    lam = float(np.linalg.eigvalsh(arm.mass_matrix(np.asarray(case.scenario.q0)))[0])
    n = el.substeps(case)
    few_substeps = el.SUBSTEPS
    assert n > few_substeps and n < el.SUBSTEPS_MAX
    assert max(arm.friction_Nms) / (case.rate_hz * n * lam) <= el.RK4_FRICTION_STEP
    assert max(arm.friction_Nms) / (case.rate_hz * (n - 1) * lam) > el.RK4_FRICTION_STEP  # the fewest
    sc = el.scenario(case, seed=0)
    few = el.build_run(sc, case.rate_hz, 0.5, "double", tmp_path / "few", few_substeps)
    assert "error" in few and few["stop_rules"].get("range", 0) >= 1, few
    enough = el.build_run(sc, case.rate_hz, 0.5, "double", tmp_path / "enough", n)
    assert "error" not in enough and enough["bounded"], enough


def test_an_arm_without_friction_takes_the_default_sub_steps():
    frictionless = [c for c in map(_case, range(40)) if not any(c.scenario.arm.friction_Nms)]
    assert frictionless
    assert all(el.substeps(c) == el.SUBSTEPS for c in frictionless)
