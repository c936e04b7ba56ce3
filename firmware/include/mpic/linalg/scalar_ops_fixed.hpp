// The scalar layer of scalar_ops.hpp for the Q-format Fixed<F> (mpic/fixed/fixed.hpp):
// integers only, no floating point, no data-dependent branches (selects are masks hidden from
// the optimiser, detail::opaque_mask32/64); data-dependent shift counts come only from CLZ
// normalisations (register shifts: single-cycle on Cortex-M3/M4, branch-free sequences for
// 64-bit values).
//
//   Dot<Fixed<Fa>, Fixed<Fb>>   fx::Accumulator<Fa + Fb>: exact 64-bit sum of exact products,
//                               rounded once (to nearest, saturating) by result<Fixed<Fo>>().
//                               Headroom: fx::kMaxDotTerms full-scale terms (add() counts as
//                               one); the kernels use at most 2 N + 1 <= 19 per sum.
//   sqrt_result, scaled_result  intmath::sqrt_u64 of the exact sum, the exact sum times a
//                               factor (64 x 32 bits): one rounding each.
//   Arith (multiply / divide)   the product rounded once, intmath::div_q: one rounding each.
//                               Every rounding and saturation here is fx::rescale /
//                               fx::saturate bit for bit (cheaper 32-bit or one-test forms;
//                               on ARM one SSAT instruction).
//   Reciprocal                  1 / an exact sum as a normalised mantissa and exponent (CLZ,
//                               intmath::reciprocal), to multiply by with ~30 significant bits.
//   Rotation                    cos and sin in Q1.30 of the half angle of the exact sums,
//                               intmath::half_angle_sin_cos (two Newton square roots, no angle,
//                               no division); applied with exact 64-bit products, one rounding.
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
/// Built from its two words (low: x << d, high: x >> (32 - d), arithmetic): two shifts, and
/// a sum takes it with ADDS + ADC (shifted operand), where the 64-bit shift of the
/// sign-extended x took four instructions.
template <int F, int Fx>
std::int64_t raw_in_format(fx::Fixed<Fx> x) noexcept {
  static_assert(Fx <= F && F - Fx <= 29, "a value joins a sum only in a finer format");
  constexpr int kUp = F - Fx;
  if constexpr (kUp == 0) {
    return std::int64_t{x.raw()};
  } else {
    const std::uint32_t lo = static_cast<std::uint32_t>(x.raw()) << kUp;
    const auto hi = static_cast<std::uint32_t>(x.raw() >> (32 - kUp));
    return static_cast<std::int64_t>((std::uint64_t{hi} << 32) | lo);
  }
}

// The SSAT forms of fx::saturate live with the scalar (mpic/fixed/fixed.hpp), which uses them
// too.
using fx::detail::saturate_narrow;
using fx::detail::saturate_narrow_by;
using fx::detail::saturate_shift_right;
using fx::detail::saturate_shift_right_by;
using fx::detail::saturate_wide;
using fx::detail::saturate_wide_by;
using fx::detail::ssat30_portable;
#if defined(__ARM_FEATURE_SAT)
using fx::detail::ssat30;
#endif

/// fx::rescale(v, Fi, Fo) (round to nearest, half up, then saturate), bit for bit, for an exact
/// 64-bit value v in Q(Fi) -> Q(Fo), Fi >= Fo.
template <int Fi, int Fo>
std::int32_t round_saturate(std::int64_t v) noexcept {
  static_assert(Fi >= Fo, "round_saturate narrows a format");
  return fx::detail::round_saturate_shift<Fi - Fo>(v);
}

}  // namespace detail

/// Element operations of Fixed<F>.
template <int F>
struct ScalarOps<fx::Fixed<F>> {
  using T = fx::Fixed<F>;
  using unit_type = fx::Fixed<kUnitFracBits>;

  static constexpr T zero() { return T(); }
  static constexpr T one() { return T::one(); }
  static T abs(T x) { return fx::abs(x); }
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
    if constexpr (kFrac >= TC::kFracBits) {
      return TC::from_raw_unchecked(detail::round_saturate<kFrac, TC::kFracBits>(acc.raw));
    } else {
      return acc.template result<TC::kFracBits>();
    }
  }
  /// sum * factor rounded once (to nearest, ties towards +infinity for every sign; saturating,
  /// noting an overflow) into Fixed<Fo>, k = kFrac + Ff - Fo >= 33 bits below the product.
  /// Signed form: the sum s = h 2^32 + l with l the low word read as SIGNED (l in [-2^31,
  /// 2^31)) and h = (the high word) + (l < 0), so that floor(s f / 2^32) = h f + floor(l f /
  /// 2^32) exactly (h is an integer); floor(l f / 2^32) is the high word of one signed 32 x 32
  /// product (SMULL), h f + it one SMLAL. |l f| <= 2^31 2^29, so that high word plus the
  /// rounding constant 2^(k-33) (<= 2^30 for k <= 63) fits an int32, and
  ///   round(s f / 2^k) = floor((floor(s f / 2^32) + 2^(k-33)) / 2^(k-32)),
  /// one rounding of the exact product (|s f| < 2^92). h cannot overflow: |s| <= 31 2^58 <
  /// 2^63 - 2^34 (kMaxDotTerms), so the high word is <= 2^31 - 8 before the + 1.
  template <typename TC, int Ff>
  TC scaled_result(fx::Fixed<Ff> factor) const noexcept {
    constexpr int kShift = kFrac + Ff - TC::kFracBits;
    static_assert(kShift >= 33 && kShift <= 63,
                  "scaled_result needs 33 <= kFrac + Ff - Fo <= 63 (formats of a solve or factor)");
    constexpr int kWordBits = 32;
    const auto u = static_cast<std::uint64_t>(acc.raw);
    const auto lo_u = static_cast<std::uint32_t>(u);
    const auto l = static_cast<std::int32_t>(lo_u);  // the low word, signed
    const auto h = static_cast<std::int32_t>(static_cast<std::uint32_t>(u >> kWordBits) + (lo_u >> 31));
    const std::int32_t f = factor.raw();
    // floor(l f / 2^32) + 2^(k-33): |.| <= 2^28 + 2^30, an int32.
    const auto low_part = static_cast<std::int32_t>(
        static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::int64_t{l} * f) >> kWordBits) +
        (std::uint32_t{1} << (kShift - 33)));
    const std::int64_t q32 = std::int64_t{h} * f + low_part;  // floor((s f + 2^(k-1)) / 2^32)
    return TC::from_raw_unchecked(detail::saturate_shift_right<kShift - kWordBits>(q32));
  }
  /// sqrt(sum) rounded once into Fixed<Fo>, Fo = kFrac / 2 (a negative sum gives 0 and
  /// notes an overflow).
  template <typename TC>
  TC sqrt_result() const noexcept {
    static_assert(2 * TC::kFracBits == kFrac, "sqrt of a sum in Q(2F) is in Q(F)");
    const bool negative = acc.raw < 0;
    fx::note_overflow(negative);
    const std::uint64_t mag = static_cast<std::uint64_t>(detail::select_raw64(negative, 0, acc.raw));
    const std::uint32_t root = fx::intmath::sqrt_u64(mag);  // <= 2^32 - 1
    const bool over = root > static_cast<std::uint32_t>(fx::kRawMax);
    fx::note_overflow(over);
    return TC::from_raw_unchecked(detail::select_raw(over, fx::kRawMax, static_cast<std::int32_t>(root)));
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

/// sum += x y for Fixed, x y in a format other than the sum's: the exact product (format
/// Fx + Fy) joins the exact sum rounded once (half up) to the sum's format if it is finer,
/// exactly if it is coarser (by at most 29 bits: |x y| 2^shift < 2^63).
template <int Fa, int Fb, int Fx, int Fy>
void mac_rounded(Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& sum, fx::Fixed<Fx> x,
                 fx::Fixed<Fy> y) noexcept {
  constexpr int kShift = Fx + Fy - (Fa + Fb);
  const std::int64_t product = std::int64_t{x.raw()} * y.raw();
  if constexpr (kShift >= 0) {
    sum.acc.raw += fx::round_shift(product, kShift);
  } else {
    static_assert(-kShift <= 29, "the product is far coarser than the sum");
    sum.acc.raw += product * (std::int64_t{1} << -kShift);
  }
}

/// Products and quotients of Fixed formats, rounded once into Fixed<Fo>.
template <int Fo, int Fa, int Fb>
struct Arith<fx::Fixed<Fo>, fx::Fixed<Fa>, fx::Fixed<Fb>> {
  /// a b rounded once into Fixed<Fo> (saturating, noting an overflow).
  static fx::Fixed<Fo> multiply(fx::Fixed<Fa> a, fx::Fixed<Fb> b) noexcept {
    if constexpr (Fa + Fb >= Fo) {
      const std::int64_t p = std::int64_t{a.raw()} * b.raw();  // exact
      return fx::Fixed<Fo>::from_raw_unchecked(detail::round_saturate<Fa + Fb, Fo>(p));
    } else {
      return fx::mul<Fo>(a, b);
    }
  }
  /// num / den rounded once (half away from zero): round(n 2^(Fo + Fb - Fa) / d) by
  /// intmath::div_q (fixed Newton-Raphson steps); saturates and notes an overflow on overflow
  /// or den = 0.
  static fx::Fixed<Fo> divide(fx::Fixed<Fa> num, fx::Fixed<Fb> den) noexcept {
    constexpr int kShift = Fo + Fb - Fa;
    static_assert(0 <= kShift && kShift <= fx::intmath::kMaxFracBits,
                  "quotient format out of reach of div_q: choose closer formats");
    bool overflow = false;
    const std::int32_t q = fx::intmath::div_q(num.raw(), den.raw(), kShift, overflow);
    fx::note_overflow(overflow);
    return fx::Fixed<Fo>::from_raw_unchecked(detail::saturate_narrow(q));
  }
};

namespace detail {

/// Normalise v to a 31-bit mantissa: v <- v' in [2^30, 2^31) (0 stays 0) with v ~ v' 2^s;
/// returns s = bitlength(v) - 31 in [-30, 33] (0 for v = 0); a right shift drops the low
/// bits. One CLZ and two register shifts: v << clz(v) puts the leading one at bit 63 (exact),
/// >> 33 moves it to bit 30.
inline int normalize_31(std::uint64_t& v_io) noexcept {
  constexpr int kDown = 63 - 30;
  const std::uint64_t v = v_io;
  const int lz = fx::intmath::detail::clz64(v);  // 64 for v = 0
  v_io = (v << (lz & 63)) >> kDown;              // v = 0 stays 0
  return select_raw(v == 0, 0, kDown - lz);
}

/// round((c x + n y) / 2^30) for c, n in Q1.30 with |c| <= 2^30, |n| <= 2^30 / sqrt(2) and
/// |x|, |y| <= 2^29 (a rotation, n = -s or s): the exact sum of the two products plus the
/// rounding constant (SMULL, SMLAL) is below 1.71 2^59, so the rounded value is below 2^30 and
/// its low word is exact.
inline std::int32_t rotate_raw(std::int32_t c_q30, std::int32_t n_q30, std::int32_t x,
                               std::int32_t y) noexcept {
  constexpr int kShift = fx::intmath::kSinCosFracBits;
  const std::int64_t v =
      (std::int64_t{1} << (kShift - 1)) + std::int64_t{c_q30} * x + std::int64_t{n_q30} * y;
  return static_cast<std::int32_t>(v >> kShift);
}


}  // namespace detail

namespace detail {

/// v / 2^r rounded to nearest (half up) for a data-dependent r >= 0 (r > 63 counts as 63),
/// |v| < 2^62: floor(v / 2^(r - 1)) by one register shift, then one rounded halving
/// (round(floor(v / 2^(r-1)) / 2) = round(v / 2^r)).
inline std::int64_t round_shift_right_ct(std::int64_t v, int r) noexcept {
  const int rc = select_raw(r > 63, 63, r);
  const bool any = rc > 0;
  const std::int64_t t = v >> (rc - static_cast<int>(any));  // arithmetic: floor
  return select_raw64(any, (t + 1) >> 1, t);
}

/// v 2^l for a data-dependent 0 <= l <= 31 and |v| <= 2^31: exact (|v 2^l| <= 2^62), one
/// register shift of the two's-complement bits.
inline std::int64_t shift_left_ct(std::int64_t v, int l) noexcept {
  assert(0 <= l && l <= 31);
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(v) << l);
}

}  // namespace detail

/// 1 / den for an exact 64-bit sum den in the format Fden = Fa + Fb, as a mantissa and an
/// exponent: |den| = d 2^s (d in [2^30, 2^31) by one CLZ shift, right or left, so that d keeps
/// 31 significant bits; s in [-30, 33]) and m = round(2^60 / d) in (2^29, 2^30] by
/// intmath::reciprocal (no division). times<Fixed<Fo>>(x) = round(x m 2^(Fo + Fden - Fx - 60
/// - s)): one 32 x 32 -> 64-bit product and a rounded register shift.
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
    // round(2^60 / d) = intmath::reciprocal in Q30 (no division: the seed, two Newton steps,
    // a shift); d = 0 saturates to INT32_MAX with the flag, as a division by zero.
    static_assert(2 * kMantissaBits == kInvFrac, "m = 1 / d in Q(kMantissaBits) of Q(kMantissaBits)");
    const std::int32_t m =
        fx::intmath::reciprocal(static_cast<std::int32_t>(d), kMantissaBits, overflow);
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
    const std::int64_t shifted_left =
        detail::shift_left_ct(clamped, detail::select_raw(left > 31, 31, left));
    return TO::from_raw_unchecked(
        detail::saturate_wide(detail::select_raw64(go_right, shifted_right, shifted_left)));
  }
};

/// Plane rotation of a one-sided Jacobi step in fixed point (see Rotation in scalar_ops.hpp),
/// theta = 1/2 atan2(2 gamma sgn(beta - alpha), |beta - alpha|) from the exact sums, without
/// computing the angle: intmath::half_angle_sin_cos of (|beta - alpha|, 2 gamma sgn(beta -
/// alpha)) (cos 2 theta and sin 2 theta from one Newton square root and its reciprocal, then
/// cos theta = sqrt((1 + cos 2 theta) / 2) and sin theta = sin 2 theta / (2 cos theta); each
/// within 1.5 LSB of Q1.30, |theta| <= pi/4, exactly (1, 0) for gamma = 0). No tan/cot
/// quotient: a tiny gamma or beta = alpha cannot overflow anything.
template <int F>
struct Rotation<fx::Fixed<F>> {
  using T = fx::Fixed<F>;
  using unit_type = fx::Fixed<kUnitFracBits>;
  std::int32_t c_q30;  ///< cos theta, Q1.30
  std::int32_t s_q30;  ///< sin theta, Q1.30

  static Rotation from_sums(const Dot<T, T>& alpha, const Dot<T, T>& beta,
                            const Dot<T, T>& gamma) noexcept {
    const std::int64_t diff = beta.acc.raw - alpha.acc.raw;  // both in [0, 2^63): no overflow
    // x = |beta - alpha| < 2^63, |y| = 2 |gamma| < 2^64 (|gamma| <= sqrt(alpha beta) < 2^63),
    // sgn(y) = sgn(gamma) sgn(beta - alpha) (sgn(0) = +).
    Rotation r{};
    fx::intmath::half_angle_sin_cos(detail::magnitude64(diff),
                                    detail::magnitude64(gamma.acc.raw) << 1,
                                    (gamma.acc.raw < 0) != (diff < 0), r.s_q30, r.c_q30);
    return r;
  }
  /// (x, y) <- (c x - s y, s x + c y), each rounded once (saturating).
  void apply(T& x, T& y) const noexcept { apply_raw(x, y); }
  /// The same on entries of an orthogonal matrix.
  void apply_unit(unit_type& x, unit_type& y) const noexcept { apply_raw(x, y); }

 private:
  template <typename TE>
  void apply_raw(TE& x, TE& y) const noexcept {
    const std::int32_t x0 = x.raw();
    const std::int32_t y0 = y.raw();
    x = TE::from_raw_unchecked(detail::saturate_narrow(detail::rotate_raw(c_q30, -s_q30, x0, y0)));
    y = TE::from_raw_unchecked(detail::saturate_narrow(detail::rotate_raw(c_q30, s_q30, y0, x0)));
  }
};

}  // namespace mpic::linalg
