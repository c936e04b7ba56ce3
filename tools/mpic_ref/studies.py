"""Numerical studies quoted in docs/discrete_time.md: `python -m mpic_ref.studies`.

1. Convergence in the control period: fig7 at 250, 500, 1000, 2000 Hz, max error / peak.
2. The literal second approach (41)+(46)+(48)+(52) fed the previous period's measured
   acceleration (the best a sampled controller has) on fig7: how long until it diverges.
"""
from __future__ import annotations

import numpy as np

from . import laws, metrics, scenarios, sim
from .controller import Controller


def convergence(rates=(250.0, 500.0, 1000.0, 2000.0)):
    sc = scenarios.get("fig7")
    out = []
    for rate in rates:
        run = sim.simulate(sc, rate_hz=rate, duration_s=2.0)
        errs = metrics.axis_errors(run)
        out.append((rate, max(e["error_over_peak"] for e in errs)))
    return out


def literal_with_previous_acceleration(duration_s=3.0, rate_hz=1000.0):
    """Seconds until |qd| exceeds sim.DIVERGED_QD_RADPS, or None if it stays bounded."""
    sc = scenarios.get("fig7")
    c = Controller(sc.arm, sc.controller_config(rate_hz, discrete=False), np.asarray(sc.q0))
    imp_e, imp_v = sc.end_effector.impedance, sc.virtual_points[0].impedance
    state = {"qd_prev": None}
    dt = 1.0 / rate_hz

    def control(t, q, qd, F_e, F_v):
        qdd = np.zeros_like(qd) if state["qd_prev"] is None else (qd - state["qd_prev"]) / dt
        state["qd_prev"] = qd.copy()
        M, h = sc.arm.dynamics(q, qd)
        J_c, Jdq_c, _, dX, dXd, Add = c.task_state(t, q, qd)
        nv = 3
        J_e, J_v = J_c[nv:], J_c[:nv]
        t_eff = laws.tau_effector(M, J_e, Jdq_c[nv:], imp_e, dX[nv:], dXd[nv:], Add[nv:], F_e)
        t_add = laws.tau_add(M, J_e, J_v, Jdq_c[:nv], imp_v, dX[:nv], dXd[:nv], Add[:nv], qdd)
        return (t_eff + h + t_add + laws.tau_cancel(M, J_e, J_v, F_v)
                + laws.tau_dissp_52(M, J_e, J_v, qd, sc.d_Nms))

    run = sim.simulate(sc, rate_hz=rate_hz, duration_s=duration_s, control=control)
    return run.t[-1] if run.diverged else None, run


def main() -> None:
    print("fig7, discrete-time realisation: max error / peak over both points and all axes")
    for rate, e in convergence():
        print(f"  {rate:6.0f} Hz  {e:.3e}")
    t_div, run = literal_with_previous_acceleration()
    if t_div is None:
        print("literal second approach with the previous period's acceleration: bounded over 3 s")
    else:
        print(f"literal second approach with the previous period's acceleration: diverged at t = {t_div:.3f} s")


if __name__ == "__main__":
    main()
