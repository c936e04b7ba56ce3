// Integer kernels of the fixed-point core on raw integers: binary angles, sin/cos, square
// root, division and reciprocal, atan2, and the half angle of a vector (the Jacobi rotation).
// The Q-format scalar (mpic/fixed/fixed.hpp) wraps them. Their formats and tables are in
// intmath_tables.hpp, their building blocks in intmath_detail.hpp.
//
// Formats (docs/intmath.md has the algorithms, the error bounds and the measured errors):
//   * Binary angle ("turn"): std::uint32_t, a full turn = 2^32 LSB, so one LSB is
//     2 pi / 2^32 rad ~ 1.46e-9 rad and wrapping is the modular arithmetic of uint32.
//     Read as int32 it is the angle in [-pi, pi).
//   * Q(f): a raw std::int32_t with f fraction bits, value = raw / 2^f (0 <= f <= 31).
//   * Q1.30: sin and cos outputs, raw / 2^30, so -1 and +1 (+-2^30) are exact.
//   * Q62: the polynomial coefficients and the Horner sums (unsigned 64-bit).
//   * Q15, Q28..Q32: the Newton-Raphson seeds (uint16 tables) and iterates (internal).
//
// Rules kept by every kernel:
//   * Integers only (no libm, no real-number types), so no soft-FP helper routine
//     (__aeabi_f*, __aeabi_d*) is ever pulled in on Cortex-M.
//   * No heap, no exceptions, noexcept; usable in constant expressions (constexpr).
//   * No signed overflow: the arithmetic is on unsigned integers (modular by definition);
//     a signed value is formed only from a magnitude known to be in range.
//   * Constant time: no loop with a data-dependent trip count (division and square root are
//     straight-line: a CLZ normalisation, a seed from a small table, a FIXED number of
//     Newton-Raphson steps, an exact correction), selections by masks instead of branches.
//     Data-dependent shift counts come only from CLZ (normalisations): register shifts,
//     single-cycle on Cortex-M3/M4, and 64-bit ones that GCC expands without a branch. The
//     seed tables are read at a data-dependent index (no data cache on Cortex-M3/M4).
//   * Products are 32 x 32 -> 64-bit (UMULL, SMULL, UMLAL on Cortex-M3/M4); no division
//     instruction at all: no __aeabi_uldivmod / __aeabi_ldivmod (data-dependent loops on
//     Cortex-M), and no UDIV / SDIV (early-terminating, so not constant time on silicon).
//   * Status outputs (overflow, domain_error) are sticky: a kernel sets them to true when the
//     event happens and otherwise leaves them unchanged (the caller clears them).
#pragma once

#include <cstdint>

#include "mpic/fixed/intmath_detail.hpp"
#include "mpic/fixed/intmath_tables.hpp"

namespace mpic::fx::intmath {

// ------------------------------------------------------------------------------ angles
/// Binary angle [turn LSB] of angle_raw [rad] in Q(frac_bits), 0 <= frac_bits <= 31,
/// rounded to nearest and wrapped modulo a turn (any int32 input).
/// Error <= 0.5 + 2^-(2 + frac_bits) + 2^-(4 + frac_bits) turn LSB (~7.3e-10 rad for
/// frac_bits >= 16): 0.5 from the final rounding, the rest from the 64-bit 1/(2 pi).
/// Computes |angle| 2^32 / (2 pi) = |raw| kRadToTurnQ66 / 2^(34 + f) with one 32 x 64-bit
/// product (two UMULL), rounds, keeps the low 32 bits (the wrap) and restores the sign.
constexpr std::uint32_t rad_to_turn(std::int32_t angle_raw, int frac_bits) noexcept {
  const int f = detail::checked_frac_bits(frac_bits, kMaxFracBits);
  const std::uint32_t mag = detail::magnitude(angle_raw);  // <= 2^31
  // floor(mag kRadToTurnQ66 / 2^32): hi part < 2^32 * 2^31 = 2^63, so no wrap.
  const std::uint64_t scaled = detail::mul_shr<32>(kRadToTurnQ66, mag);
  const int shift = 2 + f;  // the remaining 2^(34 + f) / 2^32; 2..33
  const std::uint64_t half = std::uint64_t{1} << (shift - 1);
  const std::uint32_t turn_mag = static_cast<std::uint32_t>((scaled + half) >> shift);
  const std::uint32_t neg = detail::mask32(angle_raw < 0);
  return (turn_mag ^ neg) - neg;  // -turn_mag modulo 2^32 for a negative angle
}

/// angle_turn [turn LSB] as an angle [rad] in [-pi, pi), Q(frac_bits), 0 <= frac_bits <= 29,
/// rounded to nearest (error <= 0.5 LSB of Q(frac_bits) + 2^-31 LSB).
/// Computes |angle| = |s| kTwoPiQ60 / 2^(92 - f) where s is angle_turn read as int32.
constexpr std::int32_t turn_to_rad(std::uint32_t angle_turn, int frac_bits) noexcept {
  const int f = detail::checked_frac_bits(frac_bits, kMaxAngleFracBits);
  const bool negative = angle_turn >= kTurnHalf;  // [pi, 2 pi) is [-pi, 0)
  const std::uint32_t mag = detail::select32(negative, std::uint32_t{0} - angle_turn, angle_turn);
  // floor(mag kTwoPiQ60 / 2^32): hi part < 2^31 * 2^31 = 2^62 (kTwoPiQ60 < 2^63).
  const std::uint64_t scaled = detail::mul_shr<32>(kTwoPiQ60, mag);
  const int shift = 60 - f;  // the remaining 2^(92 - f) / 2^32; 31..60
  const std::uint64_t half = std::uint64_t{1} << (shift - 1);
  // <= pi 2^29 < 2^31: in range for apply_sign.
  return detail::apply_sign(static_cast<std::uint32_t>((scaled + half) >> shift), negative);
}

// ------------------------------------------------------------------------------ sin/cos
/// sin and cos of angle_turn [turn LSB], in Q1.30 (exact at multiples of pi/2; |out| <= 2^30).
/// Max abs error <= 0.58 LSB of Q1.30 (~5.4e-10) against the exact angle 2 pi angle_turn/2^32:
/// 0.5 LSB output rounding, <= 0.07 LSB from t^2 rounded to Q0.32, < 1e-4 LSB polynomial.
/// Octant reduction by the top 3 bits, reflection of odd octants, then odd/even polynomials
/// on [0, pi/4] in t^2 (Q0.32): 6 + 6 coefficients, 10 Horner steps in Q62 (2 UMULL each)
/// and the product by t.
constexpr void sin_cos(std::uint32_t angle_turn, std::int32_t& sin_q30,
                       std::int32_t& cos_q30) noexcept {
  const std::uint32_t octant = angle_turn >> kOctantShift;  // 0..7
  const std::uint32_t within = angle_turn & (kTurnEighth - 1);  // [turn LSB], < pi/4
  // Distance u [turn LSB] to the nearest even multiple of pi/4 in the octant's direction:
  // the reduced angle is x = (pi/4) t with t = u / 2^29 in [0, 1].
  const std::uint32_t u = detail::select32((octant & 1u) != 0, kTurnEighth - within, within);
  // t^2 in Q0.32, rounded: u^2 / 2^26 (u^2 <= 2^58); t = 1 gives 2^32, kept as 2^32 - 1.
  constexpr int kSquareDrop = 2 * kOctantShift - 32;  // 26
  std::uint64_t z_q32 = (std::uint64_t{u} * u + (std::uint64_t{1} << (kSquareDrop - 1))) >>
                        kSquareDrop;
  z_q32 -= z_q32 >> 32;  // 2^32 -> detail::kSinCosZMaxQ32
  const std::uint32_t z = static_cast<std::uint32_t>(z_q32);
  // sin x = t P(t^2): floor(P u / 2^29), hi part < 2^30 * 2^29 * 2^3 = 2^62 (P < 2^62).
  const std::uint64_t sin_q62 =
      detail::mul_shr<kOctantShift>(detail::horner_alternating(kSinPolyQ62, z), u);
  const std::uint64_t cos_q62 = detail::horner_alternating(kCosPolyQ62, z);
  const std::uint32_t s = detail::round_q62_to_q30(sin_q62);
  const std::uint32_t c = detail::round_q62_to_q30(cos_q62);
  // Octant k: angle = k pi/4 + x (k even) or (k + 1) pi/4 - x (k odd). sin and cos swap in
  // octants 1, 2, 5, 6; sin is negative in 4..7, cos in 2..5.
  const bool swap = ((octant ^ (octant >> 1)) & 1u) != 0;
  const bool sin_negative = (octant & 4u) != 0;
  const bool cos_negative = (((octant >> 1) ^ (octant >> 2)) & 1u) != 0;
  sin_q30 = detail::apply_sign(detail::select32(swap, c, s), sin_negative);
  cos_q30 = detail::apply_sign(detail::select32(swap, s, c), cos_negative);
}

// --------------------------------------------------------------------------- square root
/// round(sqrt(x)) (to nearest; no ties exist for integers). Results that would round to 2^32
/// (x > 2^64 - 2^32) saturate to 2^32 - 1. Fixed steps: an even CLZ normalisation to
/// [2^62, 2^64), detail::sqrt_normalized (a seed, two Newton steps on 1/sqrt, one on sqrt),
/// the rounded shift back, which is within 1 of round(sqrt(x)), then one exact test each way
/// on the integer remainder x - y^2 (one UMULL), by masks.
constexpr std::uint32_t sqrt_u64(std::uint64_t x) noexcept {
  const std::uint64_t xs = x | static_cast<std::uint64_t>(x == 0);  // 0 -> 1, masked below
  const std::uint32_t y = detail::sqrt_estimate(xs);
  // round(sqrt(xs)) = y iff (y - 1/2)^2 < xs < (y + 1/2)^2, i.e. -y < xs - y^2 <= y.
  const auto e = static_cast<std::int64_t>(xs - std::uint64_t{y} * y);  // |e| < 2^35
  const std::int64_t yy = y;
  const std::uint64_t rounded = std::uint64_t{y} + static_cast<std::uint64_t>(e > yy) -
                                static_cast<std::uint64_t>(e <= -yy);  // <= 2^32
  const std::uint64_t saturated = rounded - (rounded >> 32);  // 2^32 -> 2^32 - 1
  return static_cast<std::uint32_t>(saturated) & ~detail::mask32(x == 0);
}

/// round(sqrt(x)) and 1/sqrt(x) from one estimate, for the Cholesky pivots (a factor's
/// diagonal and the reciprocal it multiplies by): the root bit for bit sqrt_u64(x), and
/// inv_q31 = 2^63 / sqrt(x 4^half_shift) (x normalised by an even shift 2 half_shift into
/// [2^62, 2^64)), so that 1/sqrt(x) = inv_q31 2^(half_shift - 63), relative error < 2^-31
/// (detail::refine_rsqrt), saturated to 2^32 - 1. x = 0 is taken as 1 (root 0, as sqrt_u64;
/// inv_q31 = 2^31 with half_shift = 31: 1/sqrt(1)). One sqrt_normalized serves both: the
/// reciprocal costs a Newton step instead of a division.
struct RootAndInverse {
  std::uint32_t root;     ///< round(sqrt(x)), = sqrt_u64(x)
  std::uint32_t inv_q31;  ///< 2^63 / sqrt(x 4^half_shift)
  int half_shift;         ///< half the even normalising shift, 0..31
};
constexpr RootAndInverse sqrt_and_rsqrt_u64(std::uint64_t x) noexcept {
  const std::uint64_t xs = x | static_cast<std::uint64_t>(x == 0);  // 0 -> 1, masked below
  const int shift = detail::clz64(xs) & ~1;  // 0..62
  const int k = shift / 2;
  const detail::RootEstimate est = detail::sqrt_normalized(xs << shift);
  // sqrt_estimate's rounding of est.root / 2^k, then sqrt_u64's exact test.
  const std::uint32_t half_bit = (est.root >> ((k - 1) & 31)) & static_cast<std::uint32_t>(k != 0);
  const std::uint32_t y = (est.root >> k) + half_bit;
  const auto e = static_cast<std::int64_t>(xs - std::uint64_t{y} * y);
  const std::int64_t yy = y;
  const std::uint64_t rounded = std::uint64_t{y} + static_cast<std::uint64_t>(e > yy) -
                                static_cast<std::uint64_t>(e <= -yy);
  const std::uint64_t saturated = rounded - (rounded >> 32);
  const std::uint32_t root = static_cast<std::uint32_t>(saturated) & ~detail::mask32(x == 0);
  return {root, detail::refine_rsqrt(est), k};
}

/// 1/sqrt(x) alone, for a pivot whose root is not needed: sqrt_and_rsqrt_u64's inv_q31 and
/// half_shift bit for bit, without the root's rounding and exact test.
struct InverseRoot {
  std::uint32_t inv_q31;  ///< 2^63 / sqrt(x 4^half_shift)
  int half_shift;         ///< half the even normalising shift, 0..31
};
constexpr InverseRoot rsqrt_u64(std::uint64_t x) noexcept {
  const std::uint64_t xs = x | static_cast<std::uint64_t>(x == 0);  // 0 is taken as 1
  const int shift = detail::clz64(xs) & ~1;  // 0..62
  return {detail::rsqrt_normalized(xs << shift), shift / 2};
}

/// sqrt of x_raw in Q(frac_bits), 0 <= frac_bits <= 31, rounded to nearest (exact rounding,
/// error <= 0.5 LSB): round(sqrt(x_raw 2^frac_bits)), < 2^31. A negative x_raw gives 0 and
/// sets domain_error.
constexpr std::int32_t sqrt_q(std::int32_t x_raw, int frac_bits, bool& domain_error) noexcept {
  const int f = detail::checked_frac_bits(frac_bits, kMaxFracBits);
  const bool negative = x_raw < 0;
  const std::uint32_t x = static_cast<std::uint32_t>(x_raw) & ~detail::mask32(negative);
  // x 2^f < 2^62, so the root < 2^31 and rounds to at most 2^31 - 1.
  const std::uint32_t root = sqrt_u64(std::uint64_t{x} << f);
  domain_error = domain_error | negative;
  return detail::apply_sign(root, false);
}

// ------------------------------------------------------------------------------ division
/// round(num_raw 2^frac_bits / den_raw), half away from zero, saturated to int32: the Q(f)
/// quotient of two Q(f) values (or of any two raw values sharing a scale), 0 <= f <= 31.
/// Exact rounding. Saturation (to INT32_MAX or INT32_MIN) and den_raw == 0 set overflow;
/// x / 0 saturates toward the sign of x, 0 / 0 = 0. Fixed steps: CLZ normalisation of the
/// divisor, its reciprocal (detail::reciprocal_normalized), the 2-by-1 division with its two
/// mask corrections (detail::divide_normalized), the rounding from the exact remainder.
constexpr std::int32_t div_q(std::int32_t num_raw, std::int32_t den_raw, int frac_bits,
                             bool& overflow) noexcept {
  const int f = detail::checked_frac_bits(frac_bits, kMaxFracBits);
  const std::uint32_t num = detail::magnitude(num_raw);  // n = num 2^f <= 2^62
  const std::uint32_t den = detail::magnitude(den_raw);
  // floor(n / 2^32) >= den: the quotient needs more than 32 bits, or den == 0.
  const bool wide = ((num >> 1) >> (31 - f)) >= den;
  // n 2^s in one 64-bit shift (f + s <= 62); it keeps every bit unless the quotient is wide.
  const std::uint32_t den_safe = den | static_cast<std::uint32_t>(den == 0);
  const int s = detail::clz32(den_safe);
  const std::uint64_t rounded =
      detail::div_rounded_normalized(std::uint64_t{num} << (f + s), den_safe << s);
  return detail::finish_quotient(rounded, wide, num == 0, (num_raw < 0) != (den_raw < 0),
                                 overflow);
}

/// round(2^(2 frac_bits) / x_raw), half away from zero, saturated: 1 / x in Q(frac_bits),
/// 0 <= frac_bits <= 31. Exact rounding; saturation and x_raw == 0 (-> INT32_MAX) set overflow.
/// No division: the numerator is a power of two, so the quotient is a shift of the reciprocal
/// word of the normalised x (detail::reciprocal_rounded).
constexpr std::int32_t reciprocal(std::int32_t x_raw, int frac_bits, bool& overflow) noexcept {
  const int f = detail::checked_frac_bits(frac_bits, kMaxFracBits);
  const std::uint32_t x = detail::magnitude(x_raw);
  // 2^(2f) / 2^32 >= x: the quotient needs more than 32 bits, or x == 0 (2f - 32 < 31 here).
  const bool wide = 2 * f >= 32 ? (std::uint32_t{1} << ((2 * f - 32) & 31)) >= x : x == 0;
  return detail::finish_quotient(detail::reciprocal_rounded(2 * f, x), wide, false, x_raw < 0,
                                 overflow);
}

// --------------------------------------------------------------------------------- atan2
/// Binary angle [turn LSB] of the vector (x, y) (any common scale), in [0, 2^32): read as
/// int32 it is atan2(y, x) in [-pi, pi). atan2(0, 0) = 0; the negative x axis gives pi
/// (2^31). Exact at the axes and diagonals; invariant under a common scale of x and y.
/// Max error <= 0.56 turn LSB (~8.2e-10 rad): 0.5 LSB final rounding, <= 2^-34 rad (0.04
/// LSB) from the ratio in Q0.33, <= 0.011 LSB from t^2 in Q0.32, < 2e-4 LSB polynomial.
/// Reduction: by signs to the first quadrant, by swapping to [0, pi/4] (ratio min/max),
/// then above tan(pi/8) atan(r) = pi/4 - atan((1 - r) / (1 + r)), so the ratio t is in
/// [0, tan(pi/8)]; one exact division (detail::div_rounded), then atan(t) / (2 pi) = t R(t^2)
/// (8 terms).
constexpr std::uint32_t atan2_turn(std::int32_t y, std::int32_t x) noexcept {
  // Angles in "fine" units, 2^-62 turn (kFineBits below a turn LSB), modulo 2^62 turns.
  constexpr int kFineBits = kCoeffFracBits - 32;  // 30
  constexpr std::uint64_t kEighthFine = std::uint64_t{kTurnEighth} << kFineBits;
  constexpr std::uint64_t kQuarterFine = std::uint64_t{kTurnQuarter} << kFineBits;
  constexpr std::uint64_t kHalfFine = std::uint64_t{kTurnHalf} << kFineBits;

  const std::uint32_t ax = detail::magnitude(x);
  const std::uint32_t ay = detail::magnitude(y);
  const bool steep = ay > ax;                               // beyond pi/4: use pi/2 - atan
  const std::uint64_t big = detail::select32(steep, ay, ax);    // max(|x|, |y|) <= 2^31
  const std::uint64_t small = detail::select32(steep, ax, ay);  // min(|x|, |y|)
  // small / big > tan(pi/8), exactly: small 2^32 > big kTanPi8Q32 (both < 2^64).
  const bool upper = (small << 32) > big * kTanPi8Q32;
  // The ratio t = num / den in [0, tan(pi/8)]: num < den, num < 2^31, den <= 2^32.
  const std::uint64_t num = detail::select64(upper, big - small, small);
  const std::uint64_t den = detail::select64(upper, big + small, big);
  // t in Q0.33 (num 2^33 < 2^64; t < 0.4143 keeps the quotient below 2^32, i.e.
  // (n >> 32) = 2 num < den as the division needs).
  // den = 2^32 only for x = y = INT32_MIN, where num = 0: clamping it keeps t = 0.
  constexpr int kRatioFracBits = 33;
  const auto den32 = static_cast<std::uint32_t>(den - (den >> 32));
  const auto t_q33 = static_cast<std::uint32_t>(
      detail::div_rounded(num << kRatioFracBits, den32));  // rounded, < 0.4143 2^33
  // t^2 in Q0.32, rounded: t_q33^2 / 2^34 (t_q33^2 < 0.18 2^66 < 2^64).
  constexpr int kSquareDrop = 2 * kRatioFracBits - 32;  // 34
  const std::uint32_t z_q32 = static_cast<std::uint32_t>(
      (std::uint64_t{t_q33} * t_q33 + (std::uint64_t{1} << (kSquareDrop - 1))) >> kSquareDrop);
  // atan(t) / (2 pi) [2^-62 turn] = t R(t^2) = floor(R t_q33 / 2^33): R < 2^62 / 6, so the
  // product stays < 2^62.
  const std::uint64_t atan_fine =
      detail::mul_shr<32>(detail::horner_alternating(kAtanPolyQ62, z_q32), t_q33) >> 1;
  const std::uint64_t octant_fine = detail::select64(upper, kEighthFine - atan_fine, atan_fine);
  const std::uint64_t quadrant_fine =
      detail::select64(steep, kQuarterFine - octant_fine, octant_fine);
  // Quadrants: (+x, +y) a, (-x, +y) pi - a, (-x, -y) pi + a, (+x, -y) -a (modulo a turn).
  const bool x_negative = x < 0;
  const bool mirrored = x_negative != (y < 0);
  const std::uint64_t angle_fine =
      detail::select64(x_negative, kHalfFine, 0) +
      detail::select64(mirrored, std::uint64_t{0} - quadrant_fine, quadrant_fine);
  const std::uint32_t angle_turn = static_cast<std::uint32_t>(
      (angle_fine + (std::uint64_t{1} << (kFineBits - 1))) >> kFineBits);
  return angle_turn & ~detail::mask32((ax | ay) == 0);  // atan2(0, 0) = 0
}

// ------------------------------------------------------------------------- half angle
/// sin and cos of the half angle theta = 1/2 atan2(y, x) of the vector (x, y), x >= 0, in
/// Q1.30: |theta| <= pi/4, cos >= 1/sqrt(2), |sin| <= 1/sqrt(2). x and |y| = y_mag are any
/// unsigned 64-bit magnitudes at a common scale (a power-of-two scale changes nothing, bit for
/// bit); y = 0 (x = 0 included) gives exactly (0, 1). For a Jacobi rotation from the sums
/// alpha, beta, gamma: x = |beta - alpha|, y = 2 gamma sgn(beta - alpha).
/// Max error of each output <= 1.5 LSB of Q1.30 (1.4e-9) against the exact half angle of the
/// exact (x, y): <= 0.7 LSB from truncating the inputs to 31 bits, the roots' 2^-31, the
/// roundings; |sin^2 + cos^2 - 1| <= 2.5 2^-30 (docs/intmath.md; measured 1.25, 0.78, 2.05).
/// No angle is formed: (x', y') = (x, y) scaled by a CLZ shift so that x'^2 + y'^2 is in
/// [2^62, 2^64) (the top 31 or 32 bits of the larger one, truncated); rho' = |(x', y')| and
/// 1/rho' by detail::sqrt_normalized and one refinement; cos 2 theta = x'/rho', sin 2 theta =
/// y'/rho'; cos theta = sqrt((1 + cos 2 theta) / 2) (whose argument is already normalised:
/// detail::sqrt_normalized again) and sin theta = sin 2 theta / (2 cos theta), from the
/// refined reciprocal of that root. Two square roots, no division, no table but the seeds.
constexpr void half_angle_sin_cos(std::uint64_t x, std::uint64_t y_mag, bool y_negative,
                                  std::int32_t& sin_q30, std::int32_t& cos_q30) noexcept {
  // The larger one's leading one to bit 63 (exact), then to bit 30 (truncated).
  constexpr int kDown = 63 - 30;
  const int lz = detail::clz64(x | y_mag) & 63;  // both 0: 64 -> 0, they stay 0
  const auto x30 = static_cast<std::uint32_t>((x << lz) >> kDown);
  const auto y30 = static_cast<std::uint32_t>((y_mag << lz) >> kDown);
  // (0, 0) -> (2^30, 0): the identity, like y = 0. max(x30, y30) in [2^30, 2^31).
  const std::uint32_t xs = x30 | (static_cast<std::uint32_t>((x30 | y30) == 0) << 30);
  // q = x^2 + y^2 in [2^60, 2^63): one more bit for each when q < 2^62 (x, y < 2^31, so
  // x << 1 < 2^32), after which q' = q 4^k is in [2^62, 2^64).
  const std::uint64_t q = std::uint64_t{xs} * xs + std::uint64_t{y30} * y30;
  const int k = static_cast<int>(q < (std::uint64_t{1} << 62));
  const std::uint32_t xn = xs << k;
  const std::uint32_t yn = y30 << k;
  const detail::RootEstimate rho = detail::sqrt_normalized(std::uint64_t{xn} * xn +
                                                           std::uint64_t{yn} * yn);
  const std::uint32_t inv_rho = detail::refine_rsqrt(rho);  // 2^63 / rho', Q31
  // cos 2 theta, sin 2 theta in Q31, rounded: (x' inv) / 2^32 (x' inv < 2^63 (1 + 2^-30)).
  constexpr std::uint64_t kHalfWord = std::uint64_t{1} << 31;
  constexpr std::uint32_t kOneQ31 = std::uint32_t{1} << 31;
  const auto cos2_raw = static_cast<std::uint32_t>((std::uint64_t{xn} * inv_rho + kHalfWord) >> 32);
  const std::uint32_t cos2 = detail::select32(cos2_raw > kOneQ31, kOneQ31, cos2_raw);
  const auto sin2 = static_cast<std::uint32_t>((std::uint64_t{yn} * inv_rho + kHalfWord) >> 32);
  // z = (1 + cos 2 theta) / 2 = cos^2 theta in Q64: 2^63 + cos2 2^32, in [2^63, 2^64]; the
  // end 2^64 (cos2 = 1) is stored as 2^64 - 1 (modular arithmetic: 2^64 wraps to 0, - 1).
  const std::uint64_t z = ((std::uint64_t{1} << 63) + (std::uint64_t{cos2} << 32)) -
                          static_cast<std::uint64_t>(cos2 >> 31);
  const detail::RootEstimate c = detail::sqrt_normalized(z);  // root ~ cos theta 2^32
  const std::uint32_t inv_c = detail::refine_rsqrt(c);        // 1 / cos theta, Q31
  // cos in Q30: root / 4, rounded ((root + 2) >> 2 without the carry out of 32 bits; <= 2^30).
  const std::uint32_t cos_mag = (c.root >> 2) + ((c.root >> 1) & 1u);
  // sin = sin 2 theta / (2 cos): Q31 x Q31 = Q62, halved, to Q30: >> 33, rounded.
  const auto sin_mag = static_cast<std::uint32_t>(
      (std::uint64_t{sin2} * inv_c + (std::uint64_t{1} << 32)) >> 33);
  const bool no_turn = y30 == 0;  // exactly the identity
  cos_q30 = static_cast<std::int32_t>(detail::select32(no_turn, std::uint32_t{kOneQ30}, cos_mag));
  sin_q30 = detail::apply_sign(sin_mag & ~detail::mask32(no_turn), y_negative);
}

}  // namespace mpic::fx::intmath
