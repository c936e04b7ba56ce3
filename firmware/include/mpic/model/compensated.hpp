// Compensated (double-word) floating-point arithmetic for the task deviations of the floating-
// point builds, and the pose of a task point in it.
//
// Why: the stiff, light targets of the circle (Fig. 10-12: 31.25 N m/rad on 0.0135 kg m^2,
// 500 N/m on 0.2 kg) turn a task deviation X - X^d into torque with a gain of
// Lambda M_eff^-1 K (the float64 reference's torque moves by 1.2e-4 N m rms per 1e-7 rad of
// the desired polar angle, 4e-5 N m rms per 1e-8 m of the radius, over the accuracy states);
// X and X^d are ~0.5 m and up to 2 pi rad, and in float each carries roundings of ~3e-8 m or
// ~1e-7 rad (the link angles' sums, products and sums of the pose, the rounded lengths and
// centre, (55) evaluated in float), so the deviation formed from them in float left a floor
// of ~5e-4 N m rms: 114-115 dB where 120 dB is wanted (docs/running.md, Firmware agreement).
// Here the deviation is formed from values carried as hi + lo pairs of the scalar itself (no
// wider type: a Cortex-M4F has single precision only), i.e. ~48 significant bits in float,
// and rounded to the scalar once, after the cancellation.
//
// Error-free transformations (Knuth's TwoSum; TwoProduct through std::fma, exact by its
// specification: VFMA.F32 on a Cortex-M4F, libm's fmaf on the host); a Split is hi + lo with
// |lo| <= ulp(hi). Floating point only; the fixed-point build does not use this header (its
// Q25 positions and binary angles already carry the deviation exactly enough).
#pragma once

#include <cmath>
#include <type_traits>

#include "mpic/model/float_trig.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace mpic::model::compensated {

/// The value hi + lo (a double-word number).
template <typename T>
struct Split {
  static_assert(std::is_floating_point_v<T>, "compensated arithmetic is for float and double");
  T hi;  ///< leading part
  T lo;  ///< trailing part, |lo| <= ulp(hi)
};

/// The configuration value x (double) as a Split of T: hi = x rounded, lo = the rest
/// (configuration path; the step never converts a double).
template <typename T>
Split<T> from_double(double x) {
  const T hi = static_cast<T>(x);
  return {hi, static_cast<T>(x - static_cast<double>(hi))};
}

/// a as a Split (lo = 0).
template <typename T>
Split<T> exact(T a) {
  return {a, T(0)};
}

/// a + b exactly as hi + lo (Knuth's TwoSum, no condition on the magnitudes).
template <typename T>
Split<T> two_sum(T a, T b) {
  const T s = a + b;
  const T bb = s - a;
  return {s, (a - (s - bb)) + (b - bb)};
}

/// a + b exactly, for |a| >= |b| or a = 0 (Dekker's FastTwoSum).
template <typename T>
Split<T> fast_two_sum(T a, T b) {
  const T s = a + b;
  return {s, b - (s - a)};
}

/// a * b exactly as hi + lo (TwoProduct through a fused multiply-add).
template <typename T>
Split<T> two_prod(T a, T b) {
  const T p = a * b;
  return {p, std::fma(a, b, -p)};
}

/// The Split rounded to T.
template <typename T>
T value(Split<T> a) {
  return a.hi + a.lo;
}

template <typename T>
Split<T> neg(Split<T> a) {
  return {-a.hi, -a.lo};
}

/// a + b (relative error ~ulp^2 of the operands' size).
template <typename T>
Split<T> add(Split<T> a, Split<T> b) {
  const Split<T> s = two_sum(a.hi, b.hi);
  return fast_two_sum(s.hi, s.lo + (a.lo + b.lo));
}

template <typename T>
Split<T> add(Split<T> a, T b) {
  const Split<T> s = two_sum(a.hi, b);
  return fast_two_sum(s.hi, s.lo + a.lo);
}

template <typename T>
Split<T> sub(Split<T> a, Split<T> b) {
  return add(a, neg(b));
}

/// a * b.
template <typename T>
Split<T> mul(Split<T> a, Split<T> b) {
  const Split<T> p = two_prod(a.hi, b.hi);
  return fast_two_sum(p.hi, p.lo + (a.hi * b.lo + a.lo * b.hi));
}

template <typename T>
Split<T> mul(Split<T> a, T b) {
  const Split<T> p = two_prod(a.hi, b);
  return fast_two_sum(p.hi, p.lo + a.lo * b);
}

/// sqrt(a), a >= 0 (one Newton correction of the rounded root; sqrt(0) = 0).
template <typename T>
Split<T> sqrt(Split<T> a) {
  const T r = std::sqrt(a.hi);
  const Split<T> r2 = two_prod(r, r);
  const T resid = ((a.hi - r2.hi) - r2.lo) + a.lo;  // a - r^2, its leading part exact
  return fast_two_sum(r, r > T(0) ? resid / (r + r) : T(0));
}

/// a - 2 pi k, k = round(a / 2 pi): the angle a [rad] wrapped to [-pi, pi] (k exact, 2 pi
/// as a Split to ~1e-15 relative).
template <typename T>
Split<T> wrap_angle(Split<T> a) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  constexpr T kHi = static_cast<T>(kTwoPi);
  constexpr T kLo = static_cast<T>(kTwoPi - static_cast<double>(kHi));
  const T k = float_trig::nearest_integer(a.hi / kHi);
  return sub(a, mul(Split<T>{kHi, kLo}, k));
}

/// Link lengths of an N-link arm as Splits of the configured values (the model's ArmParams
/// holds them rounded to T).
template <typename T, int N>
struct SplitArm {
  Split<T> length_m[linalg::detail::extent(N)];  ///< link k's length at [k-1] [m]
};

/// A point at distance s_m on link `link` (1..N), s_m as a Split.
template <typename T>
struct SplitPoint {
  int link;        ///< link index k, 1..N
  Split<T> s_m;    ///< distance from joint k along link k [m]
};

/// World-frame position (x, y) [m] and absolute angle phi_k [rad] of a point, as Splits.
template <typename T>
struct SplitPose {
  Split<T> x_m, y_m, phi_rad;
};

/// The pose of `point` at the joint angles q_rad [rad] (planar_kinematics.hpp's point_pose
/// in compensated arithmetic): the link angles summed exactly, their cos and sin corrected by
/// the sums' trailing parts to first order, every product lever * cos exact and the sums
/// compensated. What is left is the rounding of Math<T>::sin_cos (~1 ulp of each).
template <typename T, int N>
SplitPose<T> point_pose(const SplitArm<T, N>& arm, const Vec<T, N>& q_rad,
                        const SplitPoint<T>& point) {
  SplitPose<T> out{{T(0), T(0)}, {T(0), T(0)}, {T(0), T(0)}};
  Split<T> phi{T(0), T(0)};
  for (int j = 0; j < point.link; ++j) {
    phi = add(phi, q_rad(j));
    T c, s;
    Math<T>::sin_cos(phi.hi, s, c);
    const Split<T> cos_phi{c, -phi.lo * s};  // cos(hi + lo) = cos hi - lo sin hi + O(lo^2)
    const Split<T> sin_phi{s, phi.lo * c};
    const Split<T> lever = (j == point.link - 1) ? point.s_m : arm.length_m[j];
    out.x_m = add(out.x_m, mul(lever, cos_phi));
    out.y_m = add(out.y_m, mul(lever, sin_phi));
  }
  out.phi_rad = phi;
  return out;
}

/// Polar coordinates (phi [rad] in (-pi, pi], r [m]) of the vector (dx, dy) [m] as Splits:
/// phi = atan2 rounded, corrected by the residual angle of the vector turned back by it.
/// The zero vector gives (0, 0), finite.
template <typename T>
void polar(Split<T> dx_m, Split<T> dy_m, Split<T>& phi_rad, Split<T>& r_m) {
  r_m = sqrt(add(mul(dx_m, dx_m), mul(dy_m, dy_m)));
  const T phi0 = Math<T>::atan2(dy_m.hi, dx_m.hi);
  T c, s;
  Math<T>::sin_cos(phi0, s, c);
  // (dx, dy) turned by -phi0: (along, across) = (c dx + s dy, c dy - s dx); the residual
  // angle across / along is ~1e-7 rad, so its own rounding is negligible.
  const Split<T> across = sub(mul(dy_m, c), mul(dx_m, s));
  const Split<T> along = add(mul(dx_m, c), mul(dy_m, s));
  const T along_m = value(along);
  const T residual_rad = along_m > T(0) ? value(across) / along_m : T(0);  // 0 at the centre
  phi_rad = fast_two_sum(phi0, residual_rad);
}

}  // namespace mpic::model::compensated
