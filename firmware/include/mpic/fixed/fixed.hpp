// Signed Q-format fixed-point scalar over int32 with 64-bit intermediates.
//
// Fixed<F> holds a real number x as the integer raw = round(x * 2^F) in an int32_t.  Every
// operation rounds to nearest (ties towards +infinity, the usual "add half, shift") and
// saturates; a saturation sets the sticky overflow flag (overflowed(), clear_overflow()).
// Nothing wraps around and no operation has signed-overflow undefined behaviour.
//
// Range: kRawMin <= raw <= kRawMax, [-2^29, 2^29 - 1] (SSAT #30's: one instruction per
// saturation on Cortex-M3/M4), i.e. two guard bits are kept free in every word.  They make a
// dot product of up to kMaxDotTerms = 31 full-scale products fit the 64-bit accumulator
// without any check (|sum| <= 31 * 2^58 < 2^63), so the linear-algebra kernels accumulate
// with one multiply-accumulate per term (SMLAL on Cortex-M3/M4) and round once. The price is
// two bits of range per format; docs/fixed_point.md has the error budget. The raw arithmetic
// (flag, saturation, rounding shifts) is saturate.hpp.
//
// There is no implicit conversion to or from floating point.  Host-only helpers for tests
// are in fixed_host.hpp.
#pragma once

#include <cstdint>
#include <limits>
#include <type_traits>

#include "mpic/fixed/intmath.hpp"
#include "mpic/fixed/saturate.hpp"
#include "mpic/fixed/select.hpp"

namespace mpic::fx {

/// Q-format number with F fractional bits: value = raw / 2^F, kRawMin <= raw <= kRawMax.
/// Q<F> covers [-2^(29-F), 2^(29-F)) with a resolution of 2^-F.
template <int F>
class Fixed {
  static_assert(0 <= F && F <= 29, "Fixed<F> needs 0 <= F <= 29 fractional bits");

 public:
  using raw_type = std::int32_t;
  static constexpr int kFracBits = F;  ///< fractional bits of the format
  static constexpr raw_type kOneRaw = raw_type{1} << F;  ///< raw value of 1.0

  /// Trivial: value-initialisation (`Fixed<F>{}`, `Fixed<F>()`, a `Mat<...> m{}`) gives
  /// zero; a plain declaration (`Fixed<F> x;`, `Mat<...> m;`) leaves the value unspecified,
  /// for workspaces that are written in full before they are read (no zeroing cost).
  Fixed() noexcept = default;

  /// From a raw integer, saturated to the range (noting an overflow).
  static Fixed from_raw(std::int64_t raw) noexcept { return Fixed(detail::saturate_wide(raw)); }
  /// From a raw integer known to be in range (compile-time constants).
  static constexpr Fixed from_raw_unchecked(raw_type raw) noexcept { return Fixed(raw); }
  /// The integer i, saturated.
  static Fixed from_int(std::int32_t i) noexcept {
    return Fixed(detail::saturate_wide(saturating_left_shift(i, F)));
  }
  /// num / den as a rounded constant, e.g. from_ratio(1, 3); den > 0.
  static Fixed from_ratio(std::int32_t num, std::int32_t den) noexcept {
    bool ovf = false;
    const std::int32_t r = intmath::div_q(num, den, F, ovf);
    note_overflow(ovf);
    return Fixed(detail::saturate_narrow(r));
  }
  /// From another format, rounding and saturating (explicit: formats never mix silently).
  template <int G>
  static Fixed from(Fixed<G> x) noexcept {
    return Fixed(detail::rescale_raw32<G, F>(x.raw()));
  }

  /// The raw integer.
  constexpr raw_type raw() const noexcept { return raw_; }

  /// Largest value, kRawMax / 2^F.
  static constexpr Fixed max() noexcept { return Fixed(kRawMax); }
  /// Most negative value, kRawMin / 2^F = -2^(29-F) (one LSB beyond -max(): its negation
  /// saturates to max()).
  static constexpr Fixed lowest() noexcept { return Fixed(kRawMin); }
  /// One LSB, 2^-F: the resolution.
  static constexpr Fixed epsilon() noexcept { return Fixed(1); }
  /// 1.0 (saturated for formats that cannot hold it, F = 29).
  static constexpr Fixed one() noexcept { return Fixed(kOneRaw > kRawMax ? kRawMax : kOneRaw); }

  // ---- arithmetic: round to nearest, saturate, note overflow (the SSAT forms of saturate)
  /// |a + b| <= 2^30 < 2^31: the sum is exact in 32 bits, saturate_narrow clamps it.
  friend Fixed operator+(Fixed a, Fixed b) noexcept {
    return Fixed(detail::saturate_narrow(a.raw_ + b.raw_));
  }
  friend Fixed operator-(Fixed a, Fixed b) noexcept {
    return Fixed(detail::saturate_narrow(a.raw_ - b.raw_));
  }
  /// Negation, exact except for lowest(), whose negation saturates to max() (noting it).
  friend Fixed operator-(Fixed a) noexcept { return Fixed(detail::saturate_narrow(-a.raw_)); }
  friend Fixed operator*(Fixed a, Fixed b) noexcept {
    return Fixed(detail::round_saturate_shift<F>(std::int64_t{a.raw_} * b.raw_));
  }
  /// Constant-time division (no library call); x / 0 saturates towards the sign of x.
  friend Fixed operator/(Fixed a, Fixed b) noexcept {
    bool ovf = false;
    const std::int32_t r = intmath::div_q(a.raw_, b.raw_, F, ovf);
    note_overflow(ovf);
    return Fixed(detail::saturate_narrow(r));
  }
  Fixed& operator+=(Fixed b) noexcept { return *this = *this + b; }
  Fixed& operator-=(Fixed b) noexcept { return *this = *this - b; }
  Fixed& operator*=(Fixed b) noexcept { return *this = *this * b; }
  Fixed& operator/=(Fixed b) noexcept { return *this = *this / b; }

  // ---- comparisons (exact)
  friend constexpr bool operator==(Fixed a, Fixed b) noexcept { return a.raw_ == b.raw_; }
  friend constexpr bool operator!=(Fixed a, Fixed b) noexcept { return a.raw_ != b.raw_; }
  friend constexpr bool operator<(Fixed a, Fixed b) noexcept { return a.raw_ < b.raw_; }
  friend constexpr bool operator<=(Fixed a, Fixed b) noexcept { return a.raw_ <= b.raw_; }
  friend constexpr bool operator>(Fixed a, Fixed b) noexcept { return a.raw_ > b.raw_; }
  friend constexpr bool operator>=(Fixed a, Fixed b) noexcept { return a.raw_ >= b.raw_; }

 private:
  constexpr explicit Fixed(raw_type raw) noexcept : raw_(raw) {}
  raw_type raw_;
};

/// a * b in another format Fo, with one rounding (the product is exact in 64 bits).
template <int Fo, int Fa, int Fb>
Fixed<Fo> mul(Fixed<Fa> a, Fixed<Fb> b) noexcept {
  return Fixed<Fo>::from_raw_unchecked(detail::rescale_to<Fa + Fb, Fo>(std::int64_t{a.raw()} * b.raw()));
}

/// |x| (exact except for lowest(), which saturates to max(); branch-free).
template <int F>
Fixed<F> abs(Fixed<F> x) noexcept {
  return Fixed<F>::from_raw_unchecked(
      detail::saturate_narrow(detail::select_raw(x.raw() < 0, -x.raw(), x.raw())));
}

/// Square root, rounded; sqrt of a negative number is 0 with the overflow flag set.
template <int F>
Fixed<F> sqrt(Fixed<F> x) noexcept {
  bool neg = false;
  const std::int32_t r = intmath::sqrt_q(x.raw(), F, neg);
  note_overflow(neg);
  return Fixed<F>::from_raw_unchecked(detail::saturate_narrow(r));
}

/// 64-bit multiply-accumulate in the format Fa + Fb of the exact products; up to
/// kMaxDotTerms full-scale terms without overflow (see kRawMax).
template <int F>
struct Accumulator {
  static_assert(0 <= F && F <= 58, "accumulator format out of range");
  std::int64_t raw = 0;  ///< value * 2^F

  /// acc += a * b (exact).
  template <int Fa, int Fb>
  void mac(Fixed<Fa> a, Fixed<Fb> b) noexcept {
    static_assert(Fa + Fb == F, "product format must match the accumulator");
    raw += std::int64_t{a.raw()} * b.raw();
  }
  /// acc -= a * b (exact), as acc += (-a) * b: the negation is exact in int32 (|a| <= 2^29),
  /// and the sum is one multiply-accumulate (ARM has SMLAL but no 64-bit multiply-subtract:
  /// RSB + SMLAL instead of SMULL + SUBS + SBC).
  template <int Fa, int Fb>
  void msub(Fixed<Fa> a, Fixed<Fb> b) noexcept {
    static_assert(Fa + Fb == F, "product format must match the accumulator");
    raw += std::int64_t{-a.raw()} * b.raw();
  }
  /// The sum rounded once into format Fo.
  template <int Fo>
  Fixed<Fo> result() const noexcept {
    return Fixed<Fo>::from_raw_unchecked(detail::rescale_to<F, Fo>(raw));
  }
};

template <typename T>
struct is_fixed : std::false_type {};
template <int F>
struct is_fixed<Fixed<F>> : std::true_type {};
/// True for Fixed<F>.
template <typename T>
inline constexpr bool is_fixed_v = is_fixed<T>::value;

}  // namespace mpic::fx
