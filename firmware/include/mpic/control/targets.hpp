// The targets: each task point's desired trajectory and its target impedance (6), (7) in the
// period-average form of docs/discrete_time.md,
//     M_eff (J qdd + J̇q̇) = g,   M_eff = M_t + dt/2 B_t + dt^2/4 K_t,
//     g = M_t Xdd^d_avg - B_t dXd_avg - K_t dX_avg + F,
// with the deviations over the period [t, t + dt]:
//     X^d_avg   = X^d(t) + 1/2 wrap(X^d(t + dt) - X^d(t))
//     dX_avg    = wrap(X - X^d_avg) + dt/2 Xd
//     dXd_avg   = Xd - (Xd^d(t) + Xd^d(t + dt)) / 2
//     Xdd^d_avg = (Xdd^d(t) + Xdd^d(t + dt)) / 2
// (wrap on angular rows). X^d is the hold pose or (55) (trajectory.hpp). The floating-point
// builds take X - X^d_avg from the compensated deviation (precise_deviation.hpp).
//
//   task_deviation  dX_avg, dXd_avg, Xdd^d_avg of every task row the law reads
//   target_accel    a = M_eff^-1 g - J̇q̇, the task acceleration each target wants (the
//                   hierarchical laws; the first approach forms its own g, first_approach.hpp)
// Both take the first point (in [v1, v2, e] order) the law reads, FirstPoint: the conventional
// law (41) regulates the end-effector alone (FirstPoint = kEndEffector<NV>), the other laws
// read every point (0); the rows of the points before it are zero.
#pragma once

#include "mpic/control/params.hpp"
#include "mpic/control/precise_deviation.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"
#include "mpic/control/trajectory.hpp"
#include "mpic/control/types.hpp"

namespace mpic::control {

/// The desired pose x, velocity v and acceleration a of point pp at time t_s [s] (task rows:
/// Cartesian (x, y, phi), polar (phi, r, 0)). With_pose false: v and a only (x untouched).
template <bool WithPose, typename S>
void desired(const PointParams<S>& pp, Time<S> t_s, Vec<S, 3>& x, Vec<TaskVel<S>, 3>& v,
             Vec<TaskAccel<S>, 3>& a) {
  using A = FormatArith<S>;
  if constexpr (WithPose) x = pp.hold_X;
  v = Vec<TaskVel<S>, 3>::zero();
  a = Vec<TaskAccel<S>, 3>::zero();
  if (!pp.quintic) return;
  const QuinticPhase<A> ph = quintic_phase<A>(t_s, pp.inv_tf);
  if constexpr (WithPose) {
    x(model::kPolarPhi) = quintic_phi<A>(pp.quintic_phi0_rad, ph);
    x(model::kPolarR) = pp.quintic_r_m;
  }
  quintic_rates<S>(ph, pp.inv_tf, pp.inv_tf_sq, v(model::kPolarPhi), a(model::kPolarPhi));
}

/// dX_avg, dXd_avg and Xdd^d_avg of the task rows of points FirstPoint.. at the sample's time
/// (reads d.x, d.v); the rows before them zero.
template <int FirstPoint, typename S, int N, int NV>
MPIC_STAGE void task_deviation(const Params<S, N, NV>& p, const Sample<S, N, NV>& in, StepData<S, N, NV>& d) {
  using Ops = linalg::ScalarOps<S>;
  using Precise = PreciseDeviation<S, N, kPoints<NV>>;
  constexpr bool kFormatPose = !Precise::kEnabled;  // X^d in the step's formats (fixed point)
  static_assert(FirstPoint >= 0 && FirstPoint <= kEndEffector<NV>, "a task point");
  for (int i = 0; i < 3 * FirstPoint; ++i) {
    d.dx(i) = Ops::zero();
    d.dxd(i) = linalg::ScalarOps<TaskVel<S>>::zero();
    d.add(i) = linalg::ScalarOps<TaskAccel<S>>::zero();
  }
  for (int j = FirstPoint; j < kPoints<NV>; ++j) {
    const PointParams<S>& pp = p.pts[j];
    Vec<S, 3> x0, x1;  // desired() writes them in full (fixed point)
    Vec<TaskVel<S>, 3> v0, v1;
    Vec<TaskAccel<S>, 3> a0, a1;
    desired<kFormatPose>(pp, in.t_s, x0, v0, a0);
    desired<kFormatPose>(pp, in.t_s + p.dt_s, x1, v1, a1);
    S dev[3] = {};  // X - X^d_avg per row
    if constexpr (kFormatPose) {
      for (int r = 0; r < 3; ++r) {
        S d01 = x1(r) - x0(r);
        S e = d.x(3 * j + r) - x0(r);
        if (pp.angular[r]) d01 = AngleOps<S>::wrap(d01);
        e = e - linalg::multiply<S>(d01, half_unit<S>());
        if (pp.angular[r]) e = AngleOps<S>::wrap(e);
        dev[r] = e;
      }
    } else {
      Precise::deviation(p.precise, j, in.q_rad, in.t_s, dev);  // the same, compensated
    }
    for (int r = 0; r < 3; ++r) {
      const int i = 3 * j + r;
      // dX_avg (rows without a task axis: 0; a branch on the configuration). Each of the
      // three below is one rounding of an exact sum.
      linalg::Dot<Period<S>, TaskVel<S>> dxa{};
      dxa.add(dev[r]);
      dxa.mac(p.half_dt_s, d.v(i));
      d.dx(i) = pp.row_used[r] ? dxa.template result<S>() : Ops::zero();
      linalg::Dot<TaskVel<S>, Unit<S>> dva{};
      dva.mac(d.v(i), one_unit<S>());
      dva.msub(v0(r), half_unit<S>());
      dva.msub(v1(r), half_unit<S>());
      d.dxd(i) = dva.template result<TaskVel<S>>();
      linalg::Dot<TaskAccel<S>, Unit<S>> aa{};
      aa.mac(a0(r), half_unit<S>());
      aa.mac(a1(r), half_unit<S>());
      d.add(i) = aa.template result<TaskAccel<S>>();
    }
  }
}

/// a = M_eff^-1 g - J̇q̇ of points FirstPoint.. (reads d.dx, d.dxd, d.add, d.f_c, d.jdq); the
/// rows before them zero.
template <int FirstPoint, typename S, int N, int NV>
MPIC_STAGE void target_accel(const Params<S, N, NV>& p, StepData<S, N, NV>& d) {
  static_assert(FirstPoint >= 0 && FirstPoint <= kEndEffector<NV>, "a task point");
  for (int i = 0; i < 3 * FirstPoint; ++i) d.a(i) = linalg::ScalarOps<TaskAccel<S>>::zero();
  for (int j = FirstPoint; j < kPoints<NV>; ++j) {
    const PointParams<S>& pp = p.pts[j];
    for (int r = 0; r < 3; ++r) {
      // One sum in the coarsest of the four product formats (M_eff^-1 K_t dX's), rounded
      // once: the finer products join it rounded to its format (2^-39 in fixed point, far
      // below the result's LSB).
      linalg::Dot<GainK<S>, S> sum{};
      MPIC_UNROLL for (int c = 0; c < 3; ++c) {
        linalg::mac_rounded(sum, pp.gain_m(r, c), d.add(3 * j + c));
        linalg::mac_rounded(sum, -pp.gain_b(r, c), d.dxd(3 * j + c));
        sum.msub(pp.gain_k(r, c), d.dx(3 * j + c));
        linalg::mac_rounded(sum, pp.inv_m_eff(r, c), d.f_c(3 * j + c));
      }
      sum.sub(d.jdq(3 * j + r));
      d.a(3 * j + r) = sum.template result<TaskAccel<S>>();
    }
  }
}

}  // namespace mpic::control
