// The scalar layer of scalar_ops.hpp for the Q-format Fixed<F> (mpic/fixed/fixed.hpp):
// integers only, no floating point, no data-dependent branches or shift counts (selects are
// masks hidden from the optimiser, detail::opaque_mask32/64; data-dependent shifts are fixed
// sequences of conditional constant shifts).
//
//   Dot<Fixed<Fa>, Fixed<Fb>>   fx::Accumulator<Fa + Fb>: exact 64-bit sum of exact products,
//                               rounded once (to nearest, saturating) by result<Fixed<Fo>>().
//                               Headroom: fx::kMaxDotTerms full-scale terms (add() counts as
//                               one); the kernels use at most 2 N + 1 <= 19 per sum.
//   sqrt_result, scaled_result  intmath::sqrt_u64 of the exact sum, the exact sum times a
//                               factor (64 x 32 bits): one rounding each.
//   Arith (multiply / divide)   fx::mul and intmath::div_q: one rounding each.
//   Reciprocal                  1 / an exact sum as a normalised mantissa and exponent (one
//                               division), to multiply by with ~30 significant bits.
//   Rotation                    cos and sin in Q1.30 from intmath::sin_cos of half the
//                               intmath::atan2_turn angle of the exact sums, normalised to
//                               31 bits by fixed-step shifts; applied with exact 64-bit
//                               products and one rounding.
//   unit_type                   Fixed<kUnitFracBits> = Q28 (|x| < 2; 1.0 exact) for the
//                               entries of orthogonal matrices.
#pragma once

#include <cassert>
#include <cstdint>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/intmath.hpp"
#include "mpic/linalg/scalar_ops.hpp"

namespace mpic::linalg {

/// Fraction bits of the entries of orthogonal matrices in the fixed-point build: Q28 holds
/// 1.0 exactly (Q29 would saturate it) and leaves room for rounding above 1.
inline constexpr int kUnitFracBits = 28;

namespace detail {

// Branch-free selects (opaque masks) live with the scalar: mpic/fixed/select.hpp.
using fx::detail::magnitude64;
using fx::detail::opaque_mask32;
using fx::detail::opaque_mask64;
using fx::detail::select_raw;
using fx::detail::select_raw64;
using fx::detail::select_u64;

/// Raw value of x (format Fx) in the format F >= Fx, exactly (|x| 2^(F - Fx) < 2^58 for
/// F - Fx <= 29).
template <int F, int Fx>
std::int64_t raw_in_format(fx::Fixed<Fx> x) noexcept {
  static_assert(Fx <= F && F - Fx <= 29, "a value joins a sum only in a finer format");
  return std::int64_t{x.raw()} * (std::int64_t{1} << (F - Fx));
}

}  // namespace detail

/// Element operations of Fixed<F>.
template <int F>
struct ScalarOps<fx::Fixed<F>> {
  using T = fx::Fixed<F>;
  using unit_type = fx::Fixed<kUnitFracBits>;

  static constexpr T zero() { return T(); }
  static constexpr T one() { return T::one(); }
  static T abs(T x) { return T::from_raw_unchecked(detail::select_raw(x.raw() < 0, -x.raw(), x.raw())); }
  /// cond ? a : b, without a branch.
  static T select(bool cond, T a, T b) {
    return T::from_raw_unchecked(detail::select_raw(cond, a.raw(), b.raw()));
  }
  static bool less(T a, T b) { return a < b; }
};

/// Exact sum of products of Fixed<Fa> and Fixed<Fb> in the format Fa + Fb.
template <int Fa, int Fb>
struct Dot<fx::Fixed<Fa>, fx::Fixed<Fb>> {
  static constexpr int kFrac = Fa + Fb;  ///< fraction bits of the sum
  fx::Accumulator<kFrac> acc{};          ///< the exact sum

  /// sum += a b (exact).
  void mac(fx::Fixed<Fa> a, fx::Fixed<Fb> b) noexcept { acc.mac(a, b); }
  /// sum -= a b (exact).
  void msub(fx::Fixed<Fa> a, fx::Fixed<Fb> b) noexcept { acc.msub(a, b); }
  /// sum += x (exact; x in a format no finer than the sum's).
  template <int Fx>
  void add(fx::Fixed<Fx> x) noexcept {
    acc.raw += detail::raw_in_format<kFrac>(x);
  }
  /// sum -= x (exact).
  template <int Fx>
  void sub(fx::Fixed<Fx> x) noexcept {
    acc.raw -= detail::raw_in_format<kFrac>(x);
  }
  /// The sum rounded once into Fixed<Fo> (saturating, noting an overflow).
  template <typename TC>
  TC result() const noexcept {
    return acc.template result<TC::kFracBits>();
  }
  /// sum * factor rounded once (to nearest, half up; saturating) into Fixed<Fo>: the exact
  /// 64 x 32-bit product (two 32 x 32 -> 64-bit multiplies; |sum| < 2^63, |f| < 2^29, so
  /// the product < 2^92) shifted by s = kFrac + Ff - Fo >= 33 bits, the rounding constant
  /// 2^(s-1) added in the high word, where it is exact.
  template <typename TC, int Ff>
  TC scaled_result(fx::Fixed<Ff> factor) const noexcept {
    constexpr int kShift = kFrac + Ff - TC::kFracBits;
    static_assert(kShift >= 33 && kShift <= 32 + 63,
                  "scaled_result needs kFrac + Ff - Fo >= 33 (formats of a solve or factor)");
    constexpr int kWordBits = 32;
    const bool negative = (acc.raw < 0) != (factor.raw() < 0);
    const std::uint64_t s_mag = detail::magnitude64(acc.raw);
    const std::uint64_t f_mag = detail::magnitude64(factor.raw());  // < 2^29
    const std::uint64_t hi = (s_mag >> kWordBits) * f_mag;                  // < 2^60
    const std::uint64_t lo = (s_mag & 0xFFFFFFFFu) * f_mag;                 // < 2^61
    // floor((|s| |f| + 2^(s-1)) / 2^32) = hi + floor(lo / 2^32) + 2^(s-33), exactly.
    const std::uint64_t q32 = hi + (lo >> kWordBits) + (std::uint64_t{1} << (kShift - 33));
    const std::uint64_t mag = q32 >> (kShift - kWordBits);  // < 2^61
    const std::int64_t value = static_cast<std::int64_t>(mag);
    const std::int64_t sign_mask = static_cast<std::int64_t>(detail::opaque_mask64(negative));
    return TC::from_raw((value ^ sign_mask) - sign_mask);  // +-value without a branch
  }
  /// sqrt(sum) rounded once into Fixed<Fo>, Fo = kFrac / 2 (a negative sum gives 0 and
  /// notes an overflow).
  template <typename TC>
  TC sqrt_result() const noexcept {
    static_assert(2 * TC::kFracBits == kFrac, "sqrt of a sum in Q(2F) is in Q(F)");
    const bool negative = acc.raw < 0;
    fx::note_overflow(negative);
    const std::uint64_t mag = static_cast<std::uint64_t>(detail::select_raw64(negative, 0, acc.raw));
    return TC::from_raw(std::int64_t{fx::intmath::sqrt_u64(mag)});
  }
  /// True if sum > x (exact).
  template <int Fx>
  bool greater(fx::Fixed<Fx> x) const noexcept {
    return acc.raw > detail::raw_in_format<kFrac>(x);
  }
  /// True if sum > other (exact).
  bool greater(const Dot& other) const noexcept { return acc.raw > other.acc.raw; }
  /// True if sum < 0.
  bool negative() const noexcept { return acc.raw < 0; }
  /// True if |sum| > x (exact; x >= 0).
  template <int Fx>
  bool abs_greater(fx::Fixed<Fx> x) const noexcept {
    const std::int64_t lim = detail::raw_in_format<kFrac>(x);
    return (acc.raw > lim) | (acc.raw < -lim);
  }
  /// cond ? a : b, without a branch.
  static Dot select(bool cond, const Dot& a, const Dot& b) noexcept {
    Dot out{};
    out.acc.raw = detail::select_raw64(cond, a.acc.raw, b.acc.raw);
    return out;
  }
};

/// Products and quotients of Fixed formats, rounded once into Fixed<Fo>.
template <int Fo, int Fa, int Fb>
struct Arith<fx::Fixed<Fo>, fx::Fixed<Fa>, fx::Fixed<Fb>> {
  /// a b rounded once into Fixed<Fo> (saturating, noting an overflow).
  static fx::Fixed<Fo> multiply(fx::Fixed<Fa> a, fx::Fixed<Fb> b) noexcept {
    return fx::mul<Fo>(a, b);
  }
  /// num / den rounded once (half away from zero): round(n 2^(Fo + Fb - Fa) / d) by
  /// intmath::div_q (32 fixed steps); saturates and notes an overflow on overflow or den = 0.
  static fx::Fixed<Fo> divide(fx::Fixed<Fa> num, fx::Fixed<Fb> den) noexcept {
    constexpr int kShift = Fo + Fb - Fa;
    static_assert(0 <= kShift && kShift <= fx::intmath::kMaxFracBits,
                  "quotient format out of reach of div_q: choose closer formats");
    bool overflow = false;
    const std::int32_t q = fx::intmath::div_q(num.raw(), den.raw(), kShift, overflow);
    fx::note_overflow(overflow);
    return fx::Fixed<Fo>::from_raw(std::int64_t{q});
  }
};

namespace detail {

/// Shift the non-negative pair (a, b) right by the same amount s, the least that makes both
/// < 2^31, so that their ratio keeps >= 30 significant bits; returns s (0..33). Six fixed
/// steps (32, 16, 8, 4, 2, 1: a binary decomposition of the excess length), each a mask
/// select: no data-dependent branch or shift count.
inline int normalize_pair_31(std::uint64_t& a_io, std::uint64_t& b_io) noexcept {
  constexpr int kKeepBits = 30;  // a shift by k is taken while (a | b) >= 2^(30 + k)
  std::uint64_t a = a_io;  // locals: no aliasing through the references between steps
  std::uint64_t b = b_io;
  int s = 0;
  const auto step = [&a, &b, &s](auto k_const) {
    constexpr int k = decltype(k_const)::value;
    const bool take = ((a | b) >> (kKeepBits + k)) != 0;
    a = select_u64(take, a >> k, a);
    b = select_u64(take, b >> k, b);
    s += select_raw(take, k, 0);
  };
  step(std::integral_constant<int, 32>{});
  step(std::integral_constant<int, 16>{});
  step(std::integral_constant<int, 8>{});
  step(std::integral_constant<int, 4>{});
  step(std::integral_constant<int, 2>{});
  step(std::integral_constant<int, 1>{});
  a_io = a;
  b_io = b;
  return s;
}

/// Normalise v to a 31-bit mantissa: v <- v' in [2^30, 2^31) (0 stays 0) with
/// v ~ v' 2^s; returns s in [-30, 33]. Right by fixed steps 32..1 (the low bits are dropped),
/// then left by fixed steps 16..1; each step a mask select.
inline int normalize_31(std::uint64_t& v_io) noexcept {
  std::uint64_t unused = 0;
  std::uint64_t v = v_io;
  int s = normalize_pair_31(v, unused);  // now v < 2^31
  constexpr int kTopBit = 30;
  const auto step = [&v, &s](auto k_const) {
    constexpr int k = decltype(k_const)::value;
    const bool take = (v != 0) & (v < (std::uint64_t{1} << (kTopBit + 1 - k)));
    v = select_u64(take, v << k, v);
    s -= select_raw(take, k, 0);
  };
  step(std::integral_constant<int, 16>{});
  step(std::integral_constant<int, 8>{});
  step(std::integral_constant<int, 4>{});
  step(std::integral_constant<int, 2>{});
  step(std::integral_constant<int, 1>{});
  v_io = v;
  return s;
}

/// round((c x - s y) / 2^30) for c, s in Q1.30: exact 64-bit products, one rounding.
inline std::int64_t rotate_raw(std::int32_t c_q30, std::int32_t s_q30, std::int32_t x,
                               std::int32_t y) noexcept {
  const std::int64_t v = std::int64_t{c_q30} * x - std::int64_t{s_q30} * y;  // < 2^60
  return fx::round_shift(v, fx::intmath::kSinCosFracBits);
}

}  // namespace detail

namespace detail {

/// v / 2^r rounded to nearest (half up) for a data-dependent 0 <= r <= 63, by fixed steps:
/// floor(v / 2^(r - 1)) by six conditional shifts (32, 16, ..., 1), then one rounded halving
/// (round(floor(v / 2^(r-1)) / 2) = round(v / 2^r)).
inline std::int64_t round_shift_right_ct(std::int64_t v, int r) noexcept {
  const bool any = r > 0;
  const int pre = r - static_cast<int>(any);  // r - 1, or 0
  const auto step = [&v, pre](auto k_const) {
    constexpr int k = decltype(k_const)::value;
    v = select_raw64((pre & k) != 0, v >> k, v);
  };
  step(std::integral_constant<int, 32>{});
  step(std::integral_constant<int, 16>{});
  step(std::integral_constant<int, 8>{});
  step(std::integral_constant<int, 4>{});
  step(std::integral_constant<int, 2>{});
  step(std::integral_constant<int, 1>{});
  return select_raw64(any, (v + 1) >> 1, v);
}

/// v 2^l for a data-dependent 0 <= l <= 31 and |v| <= 2^31, by fixed steps; the result is
/// exact (|v 2^l| <= 2^62) and saturated by the caller.
inline std::int64_t shift_left_ct(std::int64_t v, int l) noexcept {
  assert(0 <= l && l <= 31);
  const auto step = [&v, l](auto k_const) {
    constexpr int k = decltype(k_const)::value;
    v = select_raw64((l & k) != 0, v * (std::int64_t{1} << k), v);
  };
  step(std::integral_constant<int, 16>{});
  step(std::integral_constant<int, 8>{});
  step(std::integral_constant<int, 4>{});
  step(std::integral_constant<int, 2>{});
  step(std::integral_constant<int, 1>{});
  return v;
}

}  // namespace detail

/// 1 / den for an exact 64-bit sum den in the format Fden = Fa + Fb, as a mantissa and an
/// exponent: |den| = d 2^s (d in [2^30, 2^31) by fixed-step shifts, right or left, so that
/// d keeps 31 significant bits; s in [-30, 33]) and m = round(2^60 / d) in (2^29, 2^30] by
/// intmath::div_q (one 32-step division). times<Fixed<Fo>>(x) = round(x m 2^(Fo + Fden -
/// Fx - 60 - s)): one 32 x 32 -> 64-bit product and a rounded shift by fixed steps.
/// Error of x / den: <= 1/2 LSB of Fo plus a relative 2^-29 (d's truncation, m's rounding).
/// den = 0 saturates (with the overflow flag) as a division by zero.
template <int Fa, int Fb>
struct Reciprocal<Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>> {
  using Den = Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>;
  static constexpr int kDenFrac = Den::kFrac;
  static constexpr int kMantissaBits = 30;  // d in [2^30, 2^31)
  static constexpr int kInvFrac = 60;       // m = 2^60 / d in (2^29, 2^30]

  std::int32_t inv_mantissa;  ///< m = round(2^60 / d)
  int exponent;               ///< s: |den| = d 2^s
  bool negative;              ///< den < 0

  static Reciprocal of(const Den& den) noexcept {
    std::uint64_t d = detail::magnitude64(den.acc.raw);
    const int s = detail::normalize_31(d);
    bool overflow = false;
    const std::int32_t m = fx::intmath::div_q(std::int32_t{1} << kMantissaBits,
                                              static_cast<std::int32_t>(d),
                                              kInvFrac - kMantissaBits, overflow);
    fx::note_overflow(overflow);
    return Reciprocal{m, s, den.acc.raw < 0};
  }

  /// x / den rounded into Fixed<Fo> (saturating, noting an overflow).
  template <typename TO, int Fx>
  TO times(fx::Fixed<Fx> x) const noexcept {
    constexpr int kExp = TO::kFracBits + kDenFrac - Fx - kInvFrac;
    static_assert(-64 < kExp && kExp < 31, "formats too far apart for a quotient");
    const std::int64_t p = std::int64_t{x.raw()} * inv_mantissa;  // |p| < 2^29 2^30
    const std::int64_t sign_mask = static_cast<std::int64_t>(detail::opaque_mask64(negative));
    const std::int64_t signed_p = (p ^ sign_mask) - sign_mask;
    // raw = p 2^(kExp - s): right by s - kExp if that is >= 0, else left by kExp - s (<= 60).
    const int right = exponent - kExp;
    const bool go_right = right >= 0;
    const std::int64_t shifted_right =
        detail::round_shift_right_ct(signed_p, detail::select_raw(go_right, right, 0));
    // A left shift only grows |p|: clamp it to 2^31 first (anything that large saturates
    // anyway), then the shift by <= 31 stays exact below 2^62; more than 31 saturates too.
    constexpr std::int64_t kClamp = std::int64_t{1} << 31;
    const std::int64_t clamped = detail::select_raw64(
        signed_p > kClamp, kClamp, detail::select_raw64(signed_p < -kClamp, -kClamp, signed_p));
    const int left = detail::select_raw(go_right, 0, -right);
    const bool huge = left > 31;
    const std::int64_t shifted_left = detail::shift_left_ct(
        detail::select_raw64(huge, clamped * 2, clamped), detail::select_raw(huge, 30, left));
    return TO::from_raw(detail::select_raw64(go_right, shifted_right, shifted_left));
  }
};

/// Plane rotation of a one-sided Jacobi step in fixed point (see Rotation in scalar_ops.hpp):
/// theta = 1/2 atan2(gamma sgn(beta - alpha), |beta - alpha| / 2) from the exact sums.
template <int F>
struct Rotation<fx::Fixed<F>> {
  using T = fx::Fixed<F>;
  using unit_type = fx::Fixed<kUnitFracBits>;
  std::int32_t c_q30;  ///< cos theta, Q1.30
  std::int32_t s_q30;  ///< sin theta, Q1.30

  static Rotation from_sums(const Dot<T, T>& alpha, const Dot<T, T>& beta,
                            const Dot<T, T>& gamma) noexcept {
    const std::int64_t diff = beta.acc.raw - alpha.acc.raw;  // both in [0, 2^63): no overflow
    std::uint64_t y_mag = detail::magnitude64(gamma.acc.raw);
    std::uint64_t x_mag = detail::magnitude64(diff) >> 1;  // |beta - alpha| / 2
    (void)detail::normalize_pair_31(y_mag, x_mag);
    // sgn(y) = sgn(gamma) sgn(beta - alpha); both magnitudes are now < 2^31.
    const bool y_negative = (gamma.acc.raw < 0) != (diff < 0);
    const std::int32_t y = fx::intmath::detail::apply_sign(static_cast<std::uint32_t>(y_mag), y_negative);
    const std::int32_t x = static_cast<std::int32_t>(x_mag);
    // 2 theta in [-pi/2, pi/2] (x >= 0); halve the binary angle read as int32.
    const std::int32_t two_theta = static_cast<std::int32_t>(fx::intmath::atan2_turn(y, x));
    const std::uint32_t theta_turn = static_cast<std::uint32_t>(two_theta / 2);
    Rotation r{};
    fx::intmath::sin_cos(theta_turn, r.s_q30, r.c_q30);
    return r;
  }
  /// (x, y) <- (c x - s y, s x + c y), each rounded once (saturating).
  void apply(T& x, T& y) const noexcept {
    const std::int64_t x_new = detail::rotate_raw(c_q30, s_q30, x.raw(), y.raw());
    const std::int64_t y_new = detail::rotate_raw(c_q30, -s_q30, y.raw(), x.raw());
    x = T::from_raw(x_new);
    y = T::from_raw(y_new);
  }
  /// The same on entries of an orthogonal matrix.
  void apply_unit(unit_type& x, unit_type& y) const noexcept {
    const std::int64_t x_new = detail::rotate_raw(c_q30, s_q30, x.raw(), y.raw());
    const std::int64_t y_new = detail::rotate_raw(c_q30, -s_q30, y.raw(), x.raw());
    x = unit_type::from_raw(x_new);
    y = unit_type::from_raw(y_new);
  }
};

}  // namespace mpic::linalg
