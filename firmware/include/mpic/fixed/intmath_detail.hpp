// The integer kernels' building blocks (intmath.hpp): branch-free masks and selects, sign
// handling, 32 x 32 -> 64-bit products, Horner sums of alternating series, CLZ, and the
// normalised reciprocal, division and square-root estimates the public kernels finish.
// Internal (namespace detail): the rules of intmath.hpp hold for every function here.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>

#include "mpic/fixed/intmath_tables.hpp"

namespace mpic::fx::intmath {

namespace detail {

/// All ones if cond, else zero: the mask of a branch-free select.
constexpr std::uint64_t mask64(bool cond) noexcept {
  return std::uint64_t{0} - static_cast<std::uint64_t>(cond);
}
/// All ones if cond, else zero.
constexpr std::uint32_t mask32(bool cond) noexcept {
  return std::uint32_t{0} - static_cast<std::uint32_t>(cond);
}
/// cond ? a : b, without a branch.
constexpr std::uint64_t select64(bool cond, std::uint64_t a, std::uint64_t b) noexcept {
  return b ^ ((a ^ b) & mask64(cond));
}
/// cond ? a : b, without a branch.
constexpr std::uint32_t select32(bool cond, std::uint32_t a, std::uint32_t b) noexcept {
  return b ^ ((a ^ b) & mask32(cond));
}

/// |v| as uint32 (|INT32_MIN| = 2^31 fits), without a branch.
constexpr std::uint32_t magnitude(std::int32_t v) noexcept {
  const std::uint32_t neg = mask32(v < 0);
  return (static_cast<std::uint32_t>(v) ^ neg) - neg;
}

/// negative ? -mag : mag as int32. Precondition: mag <= 2^31 - 1, or mag <= 2^31 if negative.
constexpr std::int32_t apply_sign(std::uint32_t mag, bool negative) noexcept {
  assert(mag <= (std::uint32_t{1} << 31) - static_cast<std::uint32_t>(!negative));
  const std::int64_t value = static_cast<std::int64_t>(mag);
  const std::int64_t neg = -static_cast<std::int64_t>(negative);
  return static_cast<std::int32_t>((value ^ neg) - neg);
}

/// frac_bits checked against [0, max_bits] (an assert), and clamped so that no shift is UB.
constexpr int checked_frac_bits(int frac_bits, int max_bits) noexcept {
  assert(0 <= frac_bits && frac_bits <= max_bits);
  return frac_bits < 0 ? 0 : (frac_bits > max_bits ? max_bits : frac_bits);
}

/// floor(a b / 2^kShift), 0 <= kShift <= 32, from two 32 x 32 -> 64-bit products:
/// a b = hi 2^32 + lo with hi = a_hi b, lo = a_lo b. Precondition (each caller shows it):
/// hi 2^(32 - kShift) + floor(lo / 2^kShift) < 2^64.
template <int kShift>
constexpr std::uint64_t mul_shr(std::uint64_t a, std::uint32_t b) noexcept {
  static_assert(0 <= kShift && kShift <= 32, "mul_shr shifts by 0..32");
  const std::uint64_t hi = static_cast<std::uint64_t>(static_cast<std::uint32_t>(a >> 32)) * b;
  const std::uint64_t lo = static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) * b;
  return (hi << (32 - kShift)) + (lo >> kShift);
}

/// a0 - z (a1 - z (a2 - ... - z a_{N-1})) with z in Q0.32 and the a_k in Q62: Horner on
/// magnitudes of alternating-sign coefficients. When a_k >= a_{k+1} z every partial sum
/// stays in [0, a_k] (induction from the top), so nothing wraps; see coefficients_nest().
template <std::size_t N>
constexpr std::uint64_t horner_alternating(const std::uint64_t (&a)[N],
                                           std::uint32_t z_q32) noexcept {
  std::uint64_t sum = a[N - 1];
  for (std::size_t k = N - 1; k-- > 0;) sum = a[k] - mul_shr<32>(sum, z_q32);
  return sum;
}

/// True if a_k >= a_{k+1} z_max for every k (z_max in Q0.32): the condition under which
/// horner_alternating never wraps for 0 <= z <= z_max.
template <std::size_t N>
constexpr bool coefficients_nest(const std::uint64_t (&a)[N], std::uint32_t z_max_q32) noexcept {
  for (std::size_t k = 0; k + 1 < N; ++k) {
    if (mul_shr<32>(a[k + 1], z_max_q32) > a[k]) return false;
  }
  return true;
}

/// Largest t^2 in Q0.32 that sin_cos forms: t = 1 (2^32) is kept as 2^32 - 1.
inline constexpr std::uint32_t kSinCosZMaxQ32 = 0xFFFFFFFFu;

/// Round a Q62 value in [0, 2^62] to Q1.30 (half up).
constexpr std::uint32_t round_q62_to_q30(std::uint64_t v_q62) noexcept {
  constexpr int kDrop = kCoeffFracBits - kSinCosFracBits;  // 32 bits dropped
  return static_cast<std::uint32_t>((v_q62 + (std::uint64_t{1} << (kDrop - 1))) >> kDrop);
}

/// Leading zero bits of v, 0..32 (32 for v = 0): one CLZ on ARMv7-M (the v | 1 keeps
/// __builtin_clz defined at 0; the top bit, the only one that matters, is unchanged).
constexpr int clz32(std::uint32_t v) noexcept {
  return __builtin_clz(v | 1u) + static_cast<int>(v == 0);
}

/// Leading zero bits of v, 0..64 (64 for v = 0): CLZ of the upper word, or 32 + CLZ of the
/// lower one, chosen by a mask (__builtin_clzll branches on Thumb-2).
constexpr int clz64(std::uint64_t v) noexcept {
  const auto hi = static_cast<std::uint32_t>(v >> 32);
  const auto lo = static_cast<std::uint32_t>(v);
  const bool high_zero = hi == 0;
  return clz32(select32(high_zero, lo, hi)) + static_cast<int>(mask32(high_zero) & 32u);
}

/// v = floor((2^64 - 1) / d) - 2^32 for a normalised divisor d in [2^31, 2^32): the
/// reciprocal of the 2-by-1 division below (N. Moller and T. Granlund, "Improved division by
/// invariant integers", IEEE Trans. Computers 60(2), 2011). Fixed steps, with D = d / 2^32 in
/// [1/2, 1) and x ~ 1/D:
///   x0 = kRecipSeedQ15[8 bits of d below its leading one]        |1 - D x0| <= 2^-8.97
///   x1 = 2 x0 - D x0^2 - 2^-30 (Q30, one UMULL)   1 - D x1 = (1 - D x0)^2 + [0, 2^-30] >= 0
///   x2 = x1 + x1 (1 - D x1) (Q32, two UMULL)       x2 in [2^64/d - 1.2, 2^64/d]: V or V - 1
///   one exact correction: +1 if 2^64 - 1 - x2 d >= d.
/// Every intermediate is proven in range in docs/intmath.md, and the result is checked for all
/// 2^31 normalised d by a disabled exhaustive test.
constexpr std::uint32_t reciprocal_normalized(std::uint32_t d) noexcept {
  constexpr int kSeedIndexShift = 23;     // 8 bits below the leading one (bit 31)
  constexpr std::uint32_t kSeedBase = 256;  // d >> 23 is in [256, 512)
  const std::uint32_t x0 = kRecipSeedQ15[(d >> kSeedIndexShift) - kSeedBase];  // Q15, < 2^16
  const std::uint32_t x0_sq = x0 * x0;                                           // Q30, < 2^32
  // 2 x0 in Q30 is x0 << 16; D x0^2 in Q30 is floor(d x0^2 / 2^32).
  const std::uint32_t x1 =
      (x0 << 16) - static_cast<std::uint32_t>((std::uint64_t{d} * x0_sq) >> 32) - 1u;
  // 1 - D x1 in Q62, exact (d x1 = 2^62 D x1 <= 2^62); <= 2^44.3, so e1 >> 13 < 2^32.
  const std::uint64_t e1 = (std::uint64_t{1} << 62) - std::uint64_t{d} * x1;
  // x2 = 4 x1 + floor(x1 e1 / 2^60) in Q32, in [2^32, 2^33): its low word is x2 - 2^32.
  const std::uint64_t x2 =
      (std::uint64_t{x1} << 2) + ((std::uint64_t{x1} * static_cast<std::uint32_t>(e1 >> 13)) >> 47);
  const auto v2 = static_cast<std::uint32_t>(x2);
  // 2^64 - 1 - x2 d in [0, 2 d): exact in uint64 (x2 d = 2^32 d + v2 d).
  const std::uint64_t rem = ~(std::uint64_t{d} << 32) - std::uint64_t{v2} * d;
  return v2 + static_cast<std::uint32_t>(rem >= d);
}

/// Quotient and remainder of a 64-by-32-bit division.
struct QuotRem {
  std::uint32_t quot;  ///< floor(u / d)
  std::uint32_t rem;   ///< u - quot d, < d
};

/// u / d for a normalised d in [2^31, 2^32) with v = reciprocal_normalized(d), exact when
/// u < d 2^32 (the quotient fits 32 bits); otherwise meaningless but defined. Moller and
/// Granlund's 2-by-1 division: a quotient estimate from one UMLAL, the remainder modulo 2^32
/// from one MLS, then two corrections by masks (-1 if the remainder wrapped, +1 if it is
/// still >= d).
constexpr QuotRem divide_normalized(std::uint64_t u, std::uint32_t d, std::uint32_t v) noexcept {
  const auto u1 = static_cast<std::uint32_t>(u >> 32);
  const auto u0 = static_cast<std::uint32_t>(u);
  const std::uint64_t q = std::uint64_t{v} * u1 + u;  // modulo 2^64
  std::uint32_t q1 = static_cast<std::uint32_t>(q >> 32) + 1u;
  const auto q0 = static_cast<std::uint32_t>(q);
  std::uint32_t r = u0 - q1 * d;  // modulo 2^32
  const std::uint32_t wrapped = mask32(r > q0);
  q1 += wrapped;  // -1
  r += d & wrapped;
  const std::uint32_t still = mask32(r >= d);
  q1 -= still;  // +1
  r -= d & still;
  return {q1, r};
}

/// round(u / dn) half up for a normalised dn in [2^31, 2^32), exact when u < dn 2^32 (the
/// remainder and dn may both carry a common factor 2^s: the rounding test does not mind).
constexpr std::uint64_t div_rounded_normalized(std::uint64_t u, std::uint32_t dn) noexcept {
  const QuotRem qr = divide_normalized(u, dn, reciprocal_normalized(dn));
  // Up iff rem >= d / 2, i.e. rem >= d - rem (rem < d: no wrap).
  return std::uint64_t{qr.quot} + static_cast<std::uint64_t>(qr.rem >= dn - qr.rem);
}

/// round(n / d) half up (which is half away from zero for magnitudes), d != 0, exact when
/// n < d 2^32, i.e. floor(n / d) < 2^32; the result is then <= 2^32. Otherwise (and for
/// d = 0) meaningless but defined. CLZ normalisation (the quotient is unchanged and the
/// remainder scaled), the reciprocal, the division.
constexpr std::uint64_t div_rounded(std::uint64_t n, std::uint32_t d) noexcept {
  const std::uint32_t d_safe = d | static_cast<std::uint32_t>(d == 0);  // no CLZ of 0
  const int s = clz32(d_safe);  // 0..31
  return div_rounded_normalized(n << s, d_safe << s);
}

/// The signed, saturated result of a rounded quotient magnitude: the limit is 2^31 - 1, or
/// 2^31 when negative; `wide` (the quotient needs more than 32 bits, or d == 0) saturates too,
/// a zero numerator gives 0. Sets overflow on saturation.
constexpr std::int32_t finish_quotient(std::uint64_t rounded, bool wide, bool zero_numerator,
                                       bool negative, bool& overflow) noexcept {
  const std::uint64_t limit = (std::uint64_t{1} << 31) - 1 + static_cast<std::uint64_t>(negative);
  const bool saturated = wide | (rounded > limit);
  const std::uint64_t mag = select64(saturated, limit, rounded) & ~mask64(zero_numerator);
  overflow = overflow | saturated;
  return apply_sign(static_cast<std::uint32_t>(mag), negative);
}

/// min(v, 2^32 - 1), without a branch.
constexpr std::uint32_t saturate_u32(std::uint64_t v) noexcept {
  return static_cast<std::uint32_t>(v) | mask32((v >> 32) != 0);
}

/// round(2^k / d) half up for d != 0 and 0 <= k <= 62, exact when the quotient is below 2^32
/// (then k + clz(d) <= 63); otherwise meaningless but defined. No division: with dn = d 2^s
/// normalised, floor(2^64 / dn) = 2^32 + v (+1 only for dn = 2^31, which divides 2^64), and
/// round(2^k / d) = (floor(2^(k+s+1) / dn) + 1) / 2 with floor(2^(k+s+1) / dn) =
/// floor(floor(2^64 / dn) / 2^(63 - k - s)).
constexpr std::uint64_t reciprocal_rounded(int k, std::uint32_t d) noexcept {
  const std::uint32_t d_safe = d | static_cast<std::uint32_t>(d == 0);  // no CLZ of 0
  const int s = clz32(d_safe);
  const std::uint32_t dn = d_safe << s;
  constexpr std::uint32_t kTopBit = std::uint32_t{1} << 31;
  const std::uint64_t floor_2_64 = (std::uint64_t{1} << 32) + reciprocal_normalized(dn) +
                                   static_cast<std::uint64_t>(dn == kTopBit);  // <= 2^33
  const int drop = (63 - k - s) & 63;  // in [0, 63] whenever the quotient fits 32 bits
  return ((floor_2_64 >> drop) + 1) >> 1;
}

/// An estimate of sqrt(xn) and of its reciprocal for a normalised xn in [2^62, 2^64).
struct RootEstimate {
  std::uint32_t root;     ///< sqrt(xn) within 0.51 (an integer <= 2^32 - 1)
  std::uint32_t inv_q30;  ///< 2^62 / sqrt(xn) = 1/sqrt(X) in Q30 (X = xn / 2^64), rel. error < 2^-25
};

/// sqrt(xn) and 1/sqrt(xn) for xn in [2^62, 2^64), in fixed steps (A = floor(xn / 2^32) / 2^32
/// in [1/4, 1), r ~ 1/sqrt(A)):
///   r0 = kRsqrtSeedQ15[a / 2^25 - 32]                    |r0 sqrt(A) - 1| <= 7.7e-3
///   r1 = r0 (3 - A r0^2) / 2 (Q30), r2 = r1 (3 - A r1^2) / 2 (Q30; the square in Q28)
///   y0 = A r2 2^32 ~ sqrt(xn), then one Newton step on the exact residual xn - y0^2:
///   root = y0 + round((xn - y0^2) r2 / 2^63) (SMULL), i.e. y0 + (xn - y0^2) / (2 sqrt(xn)).
/// docs/intmath.md bounds every step; a disabled exhaustive test checks r2 for every a.
constexpr RootEstimate sqrt_normalized(std::uint64_t xn) noexcept {
  constexpr int kSeedIndexShift = 25;    // a / 2^25 in [32, 128)
  constexpr std::uint32_t kSeedBase = 32;
  constexpr std::uint32_t kThreeQ30 = std::uint32_t{3} << 30;
  constexpr std::uint32_t kThreeQ28 = std::uint32_t{3} << 28;
  const auto a = static_cast<std::uint32_t>(xn >> 32);                        // >= 2^30
  const std::uint32_t r0 = kRsqrtSeedQ15[(a >> kSeedIndexShift) - kSeedBase];  // Q15, < 2^16
  const std::uint32_t r0_sq = r0 * r0;                                          // Q30, < 2^32
  const auto t0 = static_cast<std::uint32_t>((std::uint64_t{a} * r0_sq) >> 32);  // A r0^2, Q30
  // r0 (3 - A r0^2) / 2: Q15 x Q30 = Q45, halved: >> 16 to Q30; <= 2^31 (Newton from below).
  const auto r1 = static_cast<std::uint32_t>((std::uint64_t{r0} * (kThreeQ30 - t0)) >> 16);
  const auto r1_sq = static_cast<std::uint32_t>((std::uint64_t{r1} * r1) >> 32);  // Q28
  const auto t1 = static_cast<std::uint32_t>((std::uint64_t{a} * r1_sq) >> 32);  // A r1^2, Q28
  const auto r2 = static_cast<std::uint32_t>((std::uint64_t{r1} * (kThreeQ28 - t1)) >> 29);
  // y0 = a r2 / 2^30 ~ 2^32 sqrt(A) (r2 may exceed 1/sqrt(A) by 4e-9); clamped to 2^32 - 1
  // (sqrt(xn) < 2^32, so the clamp only moves it closer), so y0^2 is one exact UMULL.
  const std::uint64_t y0_wide = (std::uint64_t{a} * r2) >> 30;
  const std::uint32_t y0 = saturate_u32(y0_wide);
  // Residual xn - y0^2: |.| <= 2^33 |y0 - sqrt(xn)| < 2^41 (|y0 - sqrt(xn)| < 2^8), so its
  // modular difference read as int64 is exact and >> 10 fits int32.
  const auto resid = static_cast<std::int64_t>(xn - std::uint64_t{y0} * y0);
  const auto resid_s = static_cast<std::int32_t>(resid >> 10);
  const auto r2_half = static_cast<std::int32_t>(r2 >> 1);  // Q29
  // resid r2 / 2^63 = (resid / 2^10) (r2 / 2) / 2^52, rounded (the shift is arithmetic).
  constexpr int kCorrShift = 52;
  const std::int64_t corr =
      (std::int64_t{resid_s} * r2_half + (std::int64_t{1} << (kCorrShift - 1))) >> kCorrShift;
  const std::uint64_t y1 = std::uint64_t{y0} + static_cast<std::uint64_t>(corr);  // modular
  return {saturate_u32(y1), r2};
}

/// sqrt(x) within 0.75 for any x >= 1: the even CLZ normalisation by 2 k, sqrt_normalized
/// (within 0.51), then round(estimate / 2^k) (0.51 / 2^k + 0.5 <= 0.76 in all; for k = 0 the
/// estimate itself, within 0.51). So it is within 1 of round(sqrt(x)) (sqrt_u64 then corrects
/// it exactly) and within 2^-31 relative: callers that need no exact rounding use it as is.
constexpr std::uint32_t sqrt_estimate(std::uint64_t x) noexcept {
  const int shift = clz64(x) & ~1;  // x >= 1: 0..62
  const int k = shift / 2;          // 0..31
  const std::uint32_t root = sqrt_normalized(x << shift).root;  // <= 2^32 - 1
  // round(root / 2^k) without a carry out of 32 bits: the bit below the kept ones, none for
  // k = 0 (then root is kept whole; for k >= 1 root >> k < 2^31).
  const std::uint32_t half_bit = (root >> ((k - 1) & 31)) & static_cast<std::uint32_t>(k != 0);
  return (root >> k) + half_bit;
}

/// 2^63 / sqrt(xn) in Q31 (1/sqrt(X), X = xn / 2^64 in [1/4, 1)) from sqrt_normalized's
/// estimates of xn: one Newton step for the reciprocal of the root, inv (2 - root inv / 2^62),
/// from the exact product root inv (one UMULL, one SMULL). Relative error < 2^-31
/// (docs/intmath.md); saturated to 2^32 - 1 (1/sqrt(X) = 2 at X = 1/4).
constexpr std::uint32_t refine_rsqrt(const RootEstimate& est) noexcept {
  // e = 2^62 - root inv: |e| <= 2^62 (1.2e-8 + 2^-31.9) < 2^37, exact as int64.
  const auto e = static_cast<std::int64_t>((std::uint64_t{1} << 62) -
                                           std::uint64_t{est.root} * est.inv_q30);
  const auto e_s = static_cast<std::int32_t>(e >> 8);  // |.| < 2^29
  // inv e / 2^62 in Q31 = (inv (e / 2^8)) / 2^53, rounded; inv_q30 < 2^31.
  constexpr int kShift = 53;
  const std::int64_t corr =
      (std::int64_t{static_cast<std::int32_t>(est.inv_q30)} * e_s +
       (std::int64_t{1} << (kShift - 1))) >> kShift;
  const std::uint64_t inv_q31 =
      (std::uint64_t{est.inv_q30} << 1) + static_cast<std::uint64_t>(corr);  // modular
  return saturate_u32(inv_q31);
}

/// 2^63 / sqrt(xn) for a normalised xn in [2^62, 2^64), i.e. 1/sqrt(X) in Q31 (X = xn / 2^64),
/// relative error < 2^-31, saturated to 2^32 - 1.
constexpr std::uint32_t rsqrt_normalized(std::uint64_t xn) noexcept {
  return refine_rsqrt(sqrt_normalized(xn));
}

static_assert(coefficients_nest(kSinPolyQ62, kSinCosZMaxQ32),
              "sin coefficients: a Horner partial sum could wrap");
static_assert(coefficients_nest(kCosPolyQ62, kSinCosZMaxQ32),
              "cos coefficients: a Horner partial sum could wrap");
static_assert(coefficients_nest(kAtanPolyQ62, kAtanZMaxQ32),
              "atan coefficients: a Horner partial sum could wrap");
static_assert(kSinPolyQ62[0] < (std::uint64_t{1} << kCoeffFracBits) &&
                  kCosPolyQ62[0] < (std::uint64_t{1} << kCoeffFracBits) + (std::uint64_t{1} << 31),
              "sin and cos sums must stay <= 1.0 after rounding to Q1.30");

}  // namespace detail

}  // namespace mpic::fx::intmath
