"""Acceptance of the reference engine: the paper's experiments, closed loop at 1 kHz.

Every scenario runs once for 10 s (boundedness); the acceptance criteria (metrics.criteria) are
evaluated on the paper's 2-s window, with the limits from metrics.py.
"""
from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from mpic_ref import engines, metrics, scenarios, sim

NAMES = list(scenarios.SCENARIOS)


@pytest.fixture(scope="module")
def runs():
    """(full runs, their criteria windows, the judged engines.Result) of every scenario."""
    settings = engines.Settings(duration_s=scenarios.BOUNDED_DURATION_S, jobs=os.cpu_count() or 1)
    res = engines.run_scenarios("reference", NAMES, settings)
    return {n: r.run for n, r in res.items()}, {n: r.window for n, r in res.items()}, res


def _errs(runs, name):
    return metrics.axis_errors(runs[1][name])


def _rel(errs, point):
    return {e["axis"]: e["error_over_peak"] for e in errs if e["point"] == point}


@pytest.mark.parametrize("name", NAMES)
def test_bounded_for_10_s(runs, name):
    full = runs[0][name]
    assert full.t[-1] == pytest.approx(scenarios.BOUNDED_DURATION_S)
    c = metrics.bounded(full)
    assert c.passed, c.text


@pytest.mark.parametrize("name", ["fig6", "fig7"])
def test_both_points_follow_their_targets_within_1_percent(runs, name):
    errs = _errs(runs, name)
    for point in ("xe", "xv1"):
        rel = _rel(errs, point)
        assert len(rel) == 3 and all(v < metrics.REL_ERR_LIMIT for v in rel.values()), (point, rel)


def test_fig5_end_effector_follows_virtual_point_departs(runs):
    errs = _errs(runs, "fig5")
    assert max(_rel(errs, "xe").values()) < metrics.REL_ERR_LIMIT
    assert max(_rel(errs, "xv1").values()) > metrics.CONVENTIONAL_DEPART_MIN


def test_fig9_end_effector_exact_virtual_point_obeys_50(runs):
    errs = _errs(runs, "fig9")
    assert max(_rel(errs, "xe").values()) < metrics.REL_ERR_LIMIT
    w = runs[1]
    r9 = np.max(metrics.residual_50(w["fig9"]))
    r5 = np.max(metrics.residual_50(w["fig5"], point=w["fig9"].scenario.virtual_points[0].point))
    assert r9 < metrics.RESIDUAL_50_RATIO_LIMIT * r5, (r9, r5)
    # the singular case cannot realise the virtual target: it is not met, only projected
    assert max(_rel(errs, "xv1").values()) > 0.1


def test_fig8_realises_the_first_approachs_impedance(runs):
    """fig8's criterion: the run obeys the realised impedance (35)-(37) of the first approach in
    the range of J_c, to within a fifth of the limit."""
    c = metrics.realised_impedance_criterion(runs[1]["fig8"])
    assert c.passed and c.value < 0.2 * metrics.REALISED_IMPEDANCE_RATIO_LIMIT, c.text
    assert "rank J_c 5 of 6" in c.text
    # and, being singular, the first approach does not realise the end-effector target exactly
    assert max(_rel(_errs(runs, "fig8"), "xe").values()) > metrics.REL_ERR_LIMIT


def test_fig8_criterion_fails_for_runs_of_other_controllers(runs):
    """The same arm, points, impedances and forces under another controller: fig9's second
    approach, and fig8's scenario under the conventional law. Neither obeys the first
    approach's realised impedance: both residuals are of the order of the force."""
    second = metrics.realised_impedance_criterion(runs[1]["fig9"])
    assert [vp.point for vp in runs[1]["fig9"].scenario.virtual_points] == \
        [vp.point for vp in runs[1]["fig8"].scenario.virtual_points]
    sc = dataclasses.replace(scenarios.get("fig8"), law="conventional")
    conventional = metrics.realised_impedance_criterion(sim.simulate(sc, duration_s=2.0))
    for c in (second, conventional):
        assert not c.passed and c.value > 30 * metrics.REALISED_IMPEDANCE_RATIO_LIMIT, c.text


def test_fig8_criterion_of_an_arm_that_does_not_move():
    """An arm held still leaves the whole force unbalanced: the ratio is 1."""
    sc = scenarios.get("fig8")
    T, n = 50, sc.arm.n
    q = np.tile(np.asarray(sc.q0), (T, 1))
    run = sim.Run(scenario=sc, rate_hz=1000.0, substeps=2, t=np.arange(T) * 1e-3, q=q,
                  qd=np.zeros((T, n)), tau=np.zeros((T, n)), xe_world=np.zeros((T, 3)),
                  xv_world=np.zeros((T, 1, 3)))
    c = metrics.realised_impedance_criterion(run)
    assert c.value == pytest.approx(1.0, rel=1e-12) and not c.passed


def test_circle_radial_error_and_joint3_held(runs):
    e11, e12 = _errs(runs, "fig11"), _errs(runs, "fig12")

    def dev(errs, point, axis):
        return next(e["max_abs_deviation"] for e in errs if e["point"] == point and e["axis"] == axis)

    assert dev(e11, "xe", "r") < metrics.RADIAL_ERR_LIMIT_M
    assert dev(e12, "xe", "r") < metrics.RADIAL_ERR_LIMIT_M
    y11, y12 = dev(e11, "xv1", "y"), dev(e12, "xv1", "y")
    assert y12 < metrics.VP_Y_DEV_LIMIT_M
    assert y12 < metrics.VP_Y_RATIO_LIMIT * y11, (y12, y11)
    # the tip really went round: phi_d covers a full turn and the tip followed it
    full = runs[0]["fig12"]
    xe = full.xe_world[:, :2] - np.asarray(scenarios.CIRCLE_CENTER_M)
    ang = np.unwrap(np.arctan2(xe[:, 1], xe[:, 0]))
    assert ang[-1] - ang[0] == pytest.approx(2 * np.pi, abs=1e-3)


@pytest.mark.parametrize("name", NAMES)
def test_criteria_table_agrees(runs, name):
    """The demo's criteria (metrics.criteria, against the baseline's run) pass for every
    scenario, and are those run_scenarios judged the run by (with boundedness)."""
    w = runs[1]
    base = scenarios.baseline(name)
    crits = metrics.criteria(name, w[name], metrics.axis_errors(w[name]),
                             baseline=w[base] if base else None)
    assert crits and all(c.passed for c in crits), [c.text for c in crits if not c.passed]
    judged = runs[2][name].criteria
    assert [c.name for c in judged] == [c.name for c in crits] + ["bounded"]
    assert [c.value for c in judged[:-1]] == [c.value for c in crits]
