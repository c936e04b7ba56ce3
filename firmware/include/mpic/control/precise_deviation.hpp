// The task deviation X - X^d_avg of the floating-point builds in compensated arithmetic
// (mpic/model/compensated.hpp: hi + lo pairs of the scalar, no wider type).
//
// The controller's step 5 forms, per task point and row (docs/discrete_time.md),
//     X^d_avg = X^d(t) + 1/2 wrap(X^d(t + dt) - X^d(t)),   dev = wrap(X - X^d_avg)
// (wrap on angular rows). In float, X (~0.5 m, ~pi rad) and X^d (up to 2 pi rad on the
// circle's (55)) each carry roundings of 1e-7 rad / 3e-8 m before they cancel, and the
// circle's light, stiff targets amplify that into a ~5e-4 N m rms torque floor (114 dB,
// bar 120 dB; compensated.hpp). Here X comes from the compensated pose (link angles summed
// exactly, exact products, the configured lengths, centre and targets as hi + lo pairs), X^d
// from (55) evaluated the same way, and the deviation is rounded once, after the
// cancellation; what remains is the rounding of std::cos / std::sin (on the circle's arm
// 4.8e-9 m rms, 5.7e-8 m at worst; tests/cpp/test_compensated.cpp).
//
// PreciseDeviation<Scalar, N, NP> (N joints, NP task points in the controller's order
// [v1, v2, e]) for floating point; for fx::Fixed its Data is empty (kEnabled false; the
// controller holds it [[no_unique_address]], so the fixed-point build's layout and code are
// unchanged) and the controller keeps its integer deviation (Q25 positions, exact binary-angle
// sums).
#pragma once

#include <type_traits>

#include "mpic/control/config.hpp"
#include "mpic/control/trajectory.hpp"
#include "mpic/linalg/mat.hpp"
#include "mpic/model/compensated.hpp"
#include "mpic/model/planar_kinematics.hpp"
#include "mpic/model/polar_task.hpp"

namespace mpic::control {

/// Fixed point: nothing (the controller's own deviation is used).
template <typename Scalar, int N, int NP, typename Enable = void>
struct PreciseDeviation {
  static constexpr bool kEnabled = false;
  struct Data {};
  static bool configure(const Config&, Data&) { return true; }
};

/// Floating point: the deviation in compensated arithmetic.
template <typename Scalar, int N, int NP>
struct PreciseDeviation<Scalar, N, NP, std::enable_if_t<std::is_floating_point_v<Scalar>>> {
  static constexpr bool kEnabled = true;
  using S = model::compensated::Split<Scalar>;

  /// The arm's lengths and the control period as Splits of the configured values.
  struct Arm {
    model::compensated::SplitArm<Scalar, N> geometry;
    S dt_s;  ///< control period [s]
  };

  /// One task point's coordinates and targets as Splits of the configured values.
  struct Point {
    model::compensated::SplitPoint<Scalar> point;
    bool polar;
    bool angular[model::kPoseDim];   ///< rows whose deviation is an angle (wrapped)
    bool quintic;                    ///< (55) rather than hold
    S center_m[2];                   ///< polar centre (x, y) [m]
    S hold_X[model::kPoseDim];       ///< kHold: desired task coordinates
    S quintic_r_m;                   ///< (55): desired radius [m]
    S quintic_phi0_rad;              ///< (55): start angle [rad]
    S inv_tf;                        ///< (55): 1 / tf [1/s]
  };

  /// The arm and the task points [v1, v2, e] of a configuration.
  struct Data {
    Arm arm;
    Point pts[linalg::detail::extent(NP)];  ///< [v1, v2, e]
  };

  /// Data of the (validated) configuration c (configuration path).
  static bool configure(const Config& c, Data& d) {
    configure_arm(c, d.arm);
    for (int j = 0; j < NP; ++j)
      configure_point(j == NP - 1 ? c.end_effector : c.virtual_points[j], d.pts[j]);
    return true;
  }

  static void configure_arm(const Config& c, Arm& a) {
    for (int k = 0; k < N; ++k)
      a.geometry.length_m[k] = model::compensated::from_double<Scalar>(c.length_m[k]);
    a.dt_s = model::compensated::from_double<Scalar>(1.0 / c.rate_hz);
  }

  static void configure_point(const PointConfig& pc, Point& p) {
    using model::compensated::from_double;
    const PointAxes axes = point_axes(pc);
    p.point.link = pc.link;
    p.point.s_m = from_double<Scalar>(pc.s_m);
    p.polar = axes.polar;
    for (int r = 0; r < model::kPoseDim; ++r) {
      p.angular[r] = axes.angular[r];
      p.hold_X[r] = from_double<Scalar>(r < pc.dim ? pc.hold_X[r] : 0.0);
    }
    p.quintic = pc.trajectory == TrajectoryKind::kPolarQuintic;
    for (int i = 0; i < 2; ++i) p.center_m[i] = from_double<Scalar>(pc.center_m[i]);
    p.quintic_r_m = from_double<Scalar>(p.quintic ? pc.quintic_r_m : 0.0);
    p.quintic_phi0_rad = from_double<Scalar>(p.quintic ? pc.quintic_phi0_rad : 0.0);
    p.inv_tf = from_double<Scalar>(p.quintic ? 1.0 / pc.quintic_tf_s : 1.0);
  }

  /// Compensated hi + lo arithmetic as an arithmetic of (55) (trajectory.hpp).
  struct SplitArith {
    using Phase = S;
    using Frac = S;
    using Angle = S;
    static S scaled_time(S t_s, S inv_tf) { return model::compensated::mul(inv_tf, t_s); }
    static bool positive(S s) { return Scalar(0) < s.hi; }
    static bool below_one(S s) { return s.hi < Scalar(1); }
    static S zero() { return model::compensated::exact(Scalar(0)); }
    static S one() { return model::compensated::exact(Scalar(1)); }
    static S select(bool c, S a, S b) { return c ? a : b; }
    static S mul_phase(S a, S b) { return model::compensated::mul(a, b); }
    template <int C>
    static S times(S s) {
      return model::compensated::mul(s, static_cast<Scalar>(C));  // the integer C is exact
    }
    static S neg(S a) { return model::compensated::neg(a); }
    static S add(S a, S b) { return model::compensated::add(a, b); }
    template <int C>
    static S add_constant(S a) {
      return model::compensated::add(a, static_cast<Scalar>(C));
    }
    static S mul_frac(S a, S s) { return model::compensated::mul(a, s); }
    static S turn(S phi0_rad, S f) {
      const S pi = model::compensated::from_double<Scalar>(kPi);
      return model::compensated::add(phi0_rad, model::compensated::mul(pi, f));
    }
  };

  /// X^d(t) of the point (rows as the controller's task rows: Cartesian (x, y, phi), polar
  /// (phi, r, 0)): the hold pose, or (55) (trajectory.hpp) in compensated arithmetic.
  static void desired(const Point& p, S t_s, S (&x)[model::kPoseDim]) {
    using model::compensated::exact;
    for (int r = 0; r < model::kPoseDim; ++r) x[r] = p.hold_X[r];
    if (!p.quintic) return;
    const QuinticPhase<SplitArith> ph = quintic_phase<SplitArith>(t_s, p.inv_tf);
    x[model::kPolarPhi] = quintic_phi<SplitArith>(p.quintic_phi0_rad, ph);
    x[model::kPolarR] = p.quintic_r_m;
    x[2] = exact(Scalar(0));
  }

  /// dev = wrap(X - X^d_avg) per row of task point j at joint angles q_rad [rad] and time t_s
  /// [s], X^d_avg = X^d(t) + 1/2 wrap(X^d(t + dt) - X^d(t)); rounded once per row.
  static void deviation(const Data& d, int j, const linalg::Vec<Scalar, N>& q_rad, Scalar t_s,
                        Scalar (&dev)[model::kPoseDim]) {
    deviation(d.arm, d.pts[j], q_rad, t_s, dev);
  }

  static void deviation(const Arm& a, const Point& p, const linalg::Vec<Scalar, N>& q_rad,
                        Scalar t_s, Scalar (&dev)[model::kPoseDim]) {
    using namespace model::compensated;
    const SplitPose<Scalar> pose = model::compensated::point_pose(a.geometry, q_rad, p.point);
    S x[model::kPoseDim] = {pose.x_m, pose.y_m, pose.phi_rad};
    if (p.polar) {
      polar(sub(pose.x_m, p.center_m[0]), sub(pose.y_m, p.center_m[1]), x[model::kPolarPhi],
            x[model::kPolarR]);
      x[2] = exact(Scalar(0));
    }
    S x0[model::kPoseDim], x1[model::kPoseDim];
    desired(p, exact(t_s), x0);
    desired(p, add(a.dt_s, t_s), x1);
    for (int r = 0; r < model::kPoseDim; ++r) {
      S d01 = sub(x1[r], x0[r]);
      if (p.angular[r]) d01 = wrap_angle(d01);
      S d = sub(sub(x[r], x0[r]), mul(d01, Scalar(0.5)));
      if (p.angular[r]) d = wrap_angle(d);
      dev[r] = value(d);
    }
  }
};

}  // namespace mpic::control
