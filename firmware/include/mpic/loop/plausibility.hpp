// The sample gate's plausibility rule on consecutive samples: a joint angle cannot move
// further than its velocities allow under a bounded acceleration (docs/hil.md, "Plausibility").
//
// With q', qd' the last accepted sample's and dt its age at the new sample,
//   r_k = q_k - q'_k - (qd_k + qd'_k) dt / 2          (the trapezoid of the velocities)
// |q̈_k| <= a gives |r_k| <= a dt^2 / 4 for a sensor with exact velocities, and a sensor whose
// velocity is the backward difference of its angles has r_k = (qd_k - qd'_k) dt / 2, so
// |r_k| <= a dt^2 / 2. The rule
//   |r_k| <= a dt^2 / 2 + tol                          (every joint)
// covers both; tol is the angle sensor's resolution (an encoder's quantisation moves each
// angle by up to half a count). A sample that breaks it is rejected (Reject::kImplausible): a
// corrupted angle or velocity within the documented ranges, an encoder glitch. Checked for
// 0 < dt <= kPlausibilityGapMaxUs (beyond, a dt^2 bound says nothing useful and is skipped);
// a = 0 switches the rule off.
//
// Fixed point: exact int64 arithmetic on the raw values, scaled so that no division is needed
// (no Q-format operation, so nothing saturates and the overflow flag is never touched);
// floating point: the formula in the controller's scalar.
#pragma once

#include <cstdint>
#include <type_traits>

#include "mpic/control/types.hpp"
#include "mpic/fixed/fixed.hpp"
#include "mpic/loop/types.hpp"

namespace mpic::loop {

/// The largest sample gap the rule is applied to [us] (2^16 us = 65.5 ms).
inline constexpr std::int64_t kPlausibilityGapMaxUs = std::int64_t{1} << 16;

/// The rule's compiled settings, in the loop's scalar S (angle type S, rate type Rate).
template <typename S, typename Enable = void>
struct Plausibility {
  bool enabled = false;
  S accel_radps2{};  ///< a [rad/s^2]
  S tol_rad{};       ///< tol [rad]

  /// From the loop settings (range-checked by the caller: a in {0} u [1, 1e7], tol in [0, 1]).
  static Plausibility compile(double accel_radps2, double tol_rad) {
    return Plausibility{accel_radps2 > 0.0, static_cast<S>(accel_radps2), static_cast<S>(tol_rad)};
  }

  /// Every joint within the rule (or the rule off, or dt outside (0, kPlausibilityGapMaxUs]).
  template <typename Rate, int N>
  bool plausible(const S* q, const S* q_last, const Rate* qd, const Rate* qd_last, std::int64_t dt_us) const {
    if (!enabled || dt_us <= 0 || dt_us > kPlausibilityGapMaxUs) return true;
    const S dt_s = static_cast<S>(dt_us) * static_cast<S>(1e-6);
    const S bound = static_cast<S>(0.5) * accel_radps2 * dt_s * dt_s + tol_rad;
    bool ok = true;
    for (int k = 0; k < N; ++k) {
      const S r = (q[k] - q_last[k]) - static_cast<S>(0.5) * (qd[k] + qd_last[k]) * dt_s;
      ok &= r <= bound && -r <= bound;
    }
    return ok;
  }
};

template <int F>
struct Plausibility<fx::Fixed<F>> {
  using S = fx::Fixed<F>;
  /// Everything is compared multiplied by 2e6 (u = dt in whole us, so that no division by
  /// 10^6 is needed), in units of S's LSB (2^-F rad):
  ///   X = 2e6 (Q - Q') - 2^(F - Fr) (V + V') u           (Q angles' raw, V rates' raw, Fr <= F)
  ///   B = a' u^2 + 2e6 tol_raw,  a' = a 2^F / 1e6 held with kAccelFrac fractional bits
  /// Bounds (a <= 1e7 rad/s^2, u <= 2^16 us, |Q - Q'| < 2^30, |V + V'| < 2^30):
  ///   a' <= 10 2^(F + kAccelFrac) < 2^(F + 19.33); a' u^2 as one product would reach
  ///   2^(F + 51.33), so it is two partial products with u^2 split at kAccelFrac bits, each
  ///   < 2^(F + 35.33), and B < 2^(F + 36.33) + 2e6 2^F < 2^(F + 36.34): < 2^63 for F <= 26
  ///   (2^61.34 for the loop's F = 25); |X| < 2^50.9 + 2^(46 + F - Fr) < 2^63 for F - Fr <= 15.
  /// Roundings: a' (to 2^-kAccelFrac, relative < 2^-kAccelFrac / a') and the floor of the low
  /// partial product (< 1 unit); X is exact.
  static constexpr int kAccelFrac = 16;
  static constexpr std::int64_t kScale = 2000000;  ///< 2 dt [us] / dt [s]
  bool enabled = false;
  std::int64_t accel_raw = 0;  ///< a' = a 2^F / 1e6, with kAccelFrac fractional bits
  std::int64_t tol_scaled = 0; ///< 2e6 tol_raw

  static_assert(F <= 26, "the bound a' u^2 + 2e6 tol must stay below 2^63 (see above)");

  static Plausibility compile(double accel_radps2, double tol_rad) {
    Plausibility p{};
    p.enabled = accel_radps2 > 0.0;
    p.accel_raw = static_cast<std::int64_t>(
        accel_radps2 * static_cast<double>(std::int64_t{1} << (F + kAccelFrac)) / 1e6 + 0.5);
    p.tol_scaled = kScale * static_cast<std::int64_t>(tol_rad * static_cast<double>(std::int64_t{1} << F) + 0.5);
    return p;
  }

  template <typename Rate, int N>
  bool plausible(const S* q, const S* q_last, const Rate* qd, const Rate* qd_last, std::int64_t dt_us) const {
    static_assert(fx::is_fixed_v<Rate>, "the fixed-point loop's rates are fixed point");
    constexpr int kShift = F - Rate::kFracBits;
    static_assert(kShift >= 0 && kShift <= 15, "the angles' and rates' formats: 0 <= F - Fr <= 15");
    if (!enabled || dt_us <= 0 || dt_us > kPlausibilityGapMaxUs) return true;
    const std::int64_t u2 = dt_us * dt_us;  // <= 2^32
    constexpr std::int64_t kLow = (std::int64_t{1} << kAccelFrac) - 1;
    const std::int64_t bound =
        accel_raw * (u2 >> kAccelFrac) + ((accel_raw * (u2 & kLow)) >> kAccelFrac) + tol_scaled;
    bool ok = true;
    for (int k = 0; k < N; ++k) {
      const std::int64_t v = (std::int64_t{qd[k].raw()} + qd_last[k].raw()) * (std::int64_t{1} << kShift);
      const std::int64_t x = kScale * (std::int64_t{q[k].raw()} - q_last[k].raw()) - v * dt_us;
      ok &= x <= bound && -x <= bound;
    }
    return ok;
  }
};

}  // namespace mpic::loop
