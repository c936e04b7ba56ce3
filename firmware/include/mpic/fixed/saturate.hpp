// The raw int32 arithmetic under Fixed<F> (fixed.hpp): the range (two guard bits), the sticky
// overflow flag, saturation to the range (the SSAT forms of Cortex-M3/M4 and a portable
// twin, bit for bit the same), rounding shifts and rescaling between formats.
//
// The range is SSAT #30's, [kRawMin, kRawMax] = [-2^29, 2^29 - 1]: every saturation is one
// SSAT instruction on ARM. The flag is "some clamp moved its value": on ARM that is the
// sticky Q bit of the APSR, which SSAT sets when it saturates (ARMv7-M ARM, A7.7.134), read
// and cleared by overflowed() and clear_overflow(), so a saturation costs no instruction
// beyond its SSAT; elsewhere (the host) ssat_portable ORs its clamp into a flag word. The
// other overflow sources (a division by zero, the square root of a negative number, a pivot
// that is not positive) note a bool into the word on every target.
#pragma once

#include <cstdint>
#include <limits>
#include <type_traits>

#include "mpic/fixed/select.hpp"

namespace mpic::fx {

/// Largest raw value of every Fixed<F>: 2^29 - 1 (two guard bits below int32's sign bit).
inline constexpr std::int32_t kRawMax = (std::int32_t{1} << 29) - 1;
/// Most negative raw value of every Fixed<F>: -2^29 (SSAT #30's range, two's complement).
inline constexpr std::int32_t kRawMin = -(std::int32_t{1} << 29);
/// Longest dot product the 64-bit accumulator takes without overflow: every product is at
/// most (2^29)^2 = 2^58 in magnitude, and 31 of them sum to at most 2^63 - 2^58 < 2^63.
inline constexpr int kMaxDotTerms = 31;

namespace detail {
/// The sticky overflow word (one per program; the control step is single-threaded): nonzero
/// once an operation noted an overflow into it (on ARM, the saturations note theirs in the Q
/// bit instead). A word rather than a bool so that a portable clamp can note itself by OR-ing
/// in (result ^ input), nonzero exactly when it moved the value. `unsigned int`, not
/// std::uint32_t: on arm-none-eabi std::int32_t (Fixed's raw word) is `long`, and a flag of the
/// same type up to sign could be aliased by every store of a result, so the compiler would
/// reload and store the flag around each one instead of holding it in a register.
using overflow_word = unsigned int;
static_assert(sizeof(overflow_word) * 8 >= 32, "the flag word takes any 32-bit difference");
inline overflow_word& overflow_flag() noexcept {
  static overflow_word flag = 0;
  return flag;
}
}  // namespace detail

#if defined(__ARM_FEATURE_SAT)
namespace detail {
/// The APSR's Q bit (bit 27): sticky, set by an SSAT that saturated.
inline constexpr unsigned int kApsrQ = 1u << 27;
/// The Q bit, read after everything before it (a volatile asm with a memory clobber: every
/// result is stored before it; the SSATs are volatile asm statements too, which the compiler
/// keeps in program order with it, none deleted).
inline bool saturation_occurred() noexcept {
  unsigned int apsr;
  __asm__ volatile("mrs %0, apsr" : "=r"(apsr) : : "memory");
  return (apsr & kApsrQ) != 0;
}
/// Clear the Q bit (MSR APSR_nzcvq also writes the condition flags: the "cc" clobber).
inline void clear_saturation() noexcept {
  __asm__ volatile("msr apsr_nzcvq, %0" : : "r"(0u) : "memory", "cc");
}
}  // namespace detail
#endif

/// True if any fixed-point operation saturated since the last clear_overflow(). On ARM the
/// Q bit is part of the xPSR an exception entry stacks and its return restores: an interrupt
/// between clear_overflow() and overflowed() does not disturb it (an RTOS's context switch
/// saves it the same way).
inline bool overflowed() noexcept {
#if defined(__ARM_FEATURE_SAT)
  return (detail::overflow_flag() != 0) | detail::saturation_occurred();
#else
  return detail::overflow_flag() != 0;
#endif
}
/// Clear the sticky overflow flag.
inline void clear_overflow() noexcept {
  detail::overflow_flag() = 0;
#if defined(__ARM_FEATURE_SAT)
  detail::clear_saturation();
#endif
}
/// Set the sticky overflow flag if `hit` (branch-free: an OR).
inline void note_overflow(bool hit) noexcept { detail::overflow_flag() |= static_cast<detail::overflow_word>(hit); }
/// Set the sticky overflow flag if `bits` is nonzero (branch-free: an OR), e.g. result ^ input
/// of a clamp.
inline void note_overflow_bits(std::uint32_t bits) noexcept {
  detail::overflow_flag() |= static_cast<detail::overflow_word>(bits);
}

namespace detail {

// ---- 32-bit saturations (the SSAT forms; fx::saturate bit for bit, tested against it)

/// v clamped to the N-bit signed range [-2^(N-1), 2^(N-1) - 1], without a branch, noting in
/// the flag word when the clamp moved v, as SSAT sets its Q bit (on the host and any target
/// without SSAT; the tests run the SSAT forms of the saturations with it).
template <int N>
std::int32_t ssat_portable(std::int32_t v) noexcept {
  static_assert(1 <= N && N <= 31, "SSAT saturates to 1..32 bits (32: no clamp)");
  constexpr std::int32_t kHi = static_cast<std::int32_t>((std::uint32_t{1} << (N - 1)) - 1u);
  constexpr std::int32_t kLo = -kHi - 1;
  const std::int32_t r = select_raw(v > kHi, kHi, select_raw(v < kLo, kLo, v));
  note_overflow_bits(static_cast<std::uint32_t>(r) ^ static_cast<std::uint32_t>(v));
  return r;
}
/// The clamp of the SSAT #30 instruction: v to [-2^29, 2^29 - 1] (portable form).
inline std::int32_t ssat30_portable(std::int32_t v) noexcept { return ssat_portable<30>(v); }

#if defined(__ARM_FEATURE_SAT)
/// SSAT #N: v clamped to [-2^(N-1), 2^(N-1) - 1] in one instruction (ARMv6 and later,
/// Cortex-M3 and M4 alike; constant time), setting the sticky Q bit when it saturates: the
/// overflow flag. A volatile asm statement: the compiler neither deletes one whose result is
/// unused (its saturation is still reported, as on the host) nor moves one across the Q bit's
/// read or clear (detail::saturation_occurred); a plain one would let it do both.
template <int N>
std::int32_t ssat(std::int32_t v) noexcept {
  static_assert(1 <= N && N <= 31, "SSAT saturates to 1..32 bits (32: no clamp)");
  std::int32_t r;
  __asm__ volatile("ssat %0, %1, %2" : "=r"(r) : "I"(N), "r"(v));
  return r;
}
/// SSAT #30.
inline std::int32_t ssat30(std::int32_t v) noexcept { return ssat<30>(v); }
#else
/// SSAT #N, portable form.
template <int N>
std::int32_t ssat(std::int32_t v) noexcept {
  return ssat_portable<N>(v);
}
#endif

/// fx::saturate of an int32, bit for bit: the 30-bit signed clamp, [kRawMin, kRawMax], which
/// notes the overflow itself (SSAT #30 and the Q bit on ARM).
template <typename Ssat30>
std::int32_t saturate_narrow_by(std::int32_t v, Ssat30 ssat30_fn) noexcept {
  static_assert(kRawMax == (std::int32_t{1} << 29) - 1 && kRawMin == -kRawMax - 1,
                "[kRawMin, kRawMax] is the 30-bit clamp's range");
  return ssat30_fn(v);
}

/// fx::saturate of an int64, bit for bit, by saturate_narrow_by: a value that does not fit an
/// int32 (its upper word is not the sign of the lower) is first replaced by INT32_MAX or
/// INT32_MIN, which saturate the same way (and note it).
template <typename Ssat30>
std::int32_t saturate_wide_by(std::int64_t v, Ssat30 ssat30_fn) noexcept {
  const auto u = static_cast<std::uint64_t>(v);
  const auto lo = static_cast<std::int32_t>(static_cast<std::uint32_t>(u));
  const auto hi = static_cast<std::int32_t>(static_cast<std::uint32_t>(u >> 32));
  const bool fits = hi == (lo >> 31);  // arithmetic shift: the sign word of lo
  const auto limit = static_cast<std::int32_t>(static_cast<std::uint32_t>(hi >> 31) ^ 0x7FFFFFFFu);
  return saturate_narrow_by(select_raw(fits, lo, limit), ssat30_fn);
}

/// v clamped to [kRawMin, kRawMax], noting an overflow: fx::saturate for an int32 value
/// (32-bit operations instead of 64-bit ones), bit for bit. On ARM: one SSAT instruction.
inline std::int32_t saturate_narrow(std::int32_t v) noexcept {
#if defined(__ARM_FEATURE_SAT)
  // A lambda, not the function pointer: a call the compiler does not inline stays direct.
  return saturate_narrow_by(v, [](std::int32_t x) noexcept { return ssat30(x); });
#else
  return ssat30_portable(v);
#endif
}

/// v clamped to [kRawMin, kRawMax], noting an overflow: fx::saturate, bit for bit. On ARM by
/// saturate_wide_by (one SSAT); elsewhere with one unsigned range test (v - kRawMin <=
/// kRawMax - kRawMin, modulo 2^64) instead of two signed 64-bit compares.
inline std::int32_t saturate_wide(std::int64_t v) noexcept {
#if defined(__ARM_FEATURE_SAT)
  return saturate_wide_by(v, [](std::int32_t x) noexcept { return ssat30(x); });
#else
  constexpr auto kSpan = static_cast<std::uint64_t>(std::int64_t{kRawMax} - kRawMin);
  const auto u = static_cast<std::uint64_t>(v);
  const bool in_range = u - static_cast<std::uint64_t>(std::int64_t{kRawMin}) <= kSpan;
  note_overflow(!in_range);
  const std::uint32_t sign = opaque_mask32(v < 0);
  const std::uint32_t limit = static_cast<std::uint32_t>(kRawMax) ^ sign;  // kRawMax or kRawMin
  return select_raw(in_range, static_cast<std::int32_t>(static_cast<std::uint32_t>(u)),
                    static_cast<std::int32_t>(limit));
#endif
}

/// fx::saturate(w >> S) (arithmetic shift: floor(w / 2^S)), bit for bit, for 0 <= S <= 63,
/// with the clamp and the flag of saturate_narrow_by (`ssat_fn<N>` is the N-bit clamp, SSAT #N
/// or ssat_portable<N>). For 3 <= S <= 31, w = h 2^32 + l (h the signed high word, l the
/// unsigned low word) and floor(w / 2^S) = h 2^(32-S) + floor(l / 2^S); the high word is first
/// clamped to S - 1 bits, hs in [-2^(S-2), 2^(S-2) - 1], and z = hs 2^(32-S) + floor(l / 2^S)
/// (one shift and one OR; |z| <= 2^30, an int32) saturates as floor(w / 2^S) does:
///   hs = h: z = floor(w / 2^S) exactly;
///   h > 2^(S-2) - 1: floor(w / 2^S) >= 2^30 and z >= 2^30 - 2^(32-S) >= 2^29: both kRawMax;
///   h < -2^(S-2): floor(w / 2^S) < -2^30 and z < -2^30 + 2^(32-S) <= -2^29: both kRawMin;
/// and z moves under the clamp iff floor(w / 2^S) does (the flag). One SSAT, one shift and one
/// OR instead of a 64-bit shift and a 64-bit fit test with a select. S >= 32: the high word
/// shifted, an int32. S < 3: saturate_wide_by of the 64-bit shift.
template <int S, typename SsatFn>
std::int32_t saturate_shift_right_by(std::int64_t w, SsatFn ssat_fn) noexcept {
  static_assert(0 <= S && S <= 63, "shift of a 64-bit value");
  const auto u = static_cast<std::uint64_t>(w);
  const auto l = static_cast<std::uint32_t>(u);
  const auto h = static_cast<std::int32_t>(static_cast<std::uint32_t>(u >> 32));
  const auto ssat30_fn = [&ssat_fn](std::int32_t x) noexcept { return ssat_fn.template operator()<30>(x); };
  if constexpr (S >= 32) {
    return saturate_narrow_by(h >> (S - 32), ssat30_fn);
  } else if constexpr (S >= 3) {
    const std::int32_t hs = ssat_fn.template operator()<S - 1>(h);
    const std::uint32_t z = (static_cast<std::uint32_t>(hs) << (32 - S)) | (l >> S);
    return saturate_narrow_by(static_cast<std::int32_t>(z), ssat30_fn);
  } else {
    return saturate_wide_by(w >> S, ssat30_fn);
  }
}

/// The N-bit clamps of the build: SSAT on ARM, ssat_portable elsewhere.
struct BuildSsat {
  template <int N>
  std::int32_t operator()(std::int32_t v) const noexcept {
    return ssat<N>(v);
  }
};
/// The portable N-bit clamps (tests: the ARM algorithm on the host).
struct PortableSsat {
  template <int N>
  std::int32_t operator()(std::int32_t v) const noexcept {
    return ssat_portable<N>(v);
  }
};

/// fx::saturate(w >> S), bit for bit (saturate_shift_right_by with the build's clamps; on a
/// host without SSAT the 64-bit shift and saturate_wide).
template <int S>
std::int32_t saturate_shift_right(std::int64_t w) noexcept {
#if defined(__ARM_FEATURE_SAT)
  return saturate_shift_right_by<S>(w, BuildSsat{});
#else
  return saturate_wide(w >> S);
#endif
}

/// fx::saturate(fx::round_shift(v, S)) (round to nearest, half up, then saturate), bit for
/// bit, for an exact 64-bit v with |v| < 2^63 - 2^(S-1).
template <int S>
std::int32_t round_saturate_shift(std::int64_t v) noexcept {
  static_assert(0 <= S && S <= 63, "shift of a 64-bit value");
  if constexpr (S == 0) {
    return saturate_wide(v);
  } else {
    return saturate_shift_right<S>(v + (std::int64_t{1} << (S - 1)));
  }
}

}  // namespace detail

/// Saturate a 64-bit value to [kRawMin, kRawMax], noting an overflow (branch-free): the
/// definition every faster form above equals bit for bit.
inline std::int32_t saturate(std::int64_t v) noexcept {
  const bool hi = v > kRawMax;
  const bool lo = v < kRawMin;
  note_overflow(hi | lo);
  // Select on 32-bit words (cheaper than 64-bit selects on a 32-bit core): the low word of an
  // out-of-range v (modular conversion) is discarded by the select.
  const auto low = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(v)));
  return detail::select_raw(hi, kRawMax, detail::select_raw(lo, kRawMin, low));
}

/// round(v / 2^shift) for shift >= 0 (half towards +infinity), v an exact 64-bit value.
/// Right shift of a negative int64 is arithmetic on every compiler we use (and C++20).
constexpr std::int64_t round_shift(std::int64_t v, int shift) noexcept {
  return shift <= 0 ? v : (v + (std::int64_t{1} << (shift - 1))) >> shift;
}

/// v * 2^shift for shift >= 0, saturated to the 64-bit range first so the shift cannot
/// overflow (callers saturate the result to kRawMax).
inline std::int64_t saturating_left_shift(std::int64_t v, int shift) noexcept {
  if (shift <= 0) return v;  // shift is a compile-time format difference at every call site
  const std::int64_t lim = std::numeric_limits<std::int64_t>::max() >> shift;
  const std::int64_t c = detail::select_raw64(v > lim, lim, detail::select_raw64(v < -lim, -lim, v));
  return c * (std::int64_t{1} << shift);
}

/// Rescale a raw value from `from_frac` to `to_frac` fractional bits, rounding and saturating.
inline std::int32_t rescale(std::int64_t raw, int from_frac, int to_frac) noexcept {
  return from_frac >= to_frac ? saturate(round_shift(raw, from_frac - to_frac))
                              : saturate(saturating_left_shift(raw, to_frac - from_frac));
}

namespace detail {
/// rescale(raw, From, To) for compile-time formats, bit for bit, by the SSAT forms
/// (round_saturate_shift; saturate_wide of the saturating left shift).
template <int From, int To>
std::int32_t rescale_to(std::int64_t raw) noexcept {
  if constexpr (From >= To) {
    return round_saturate_shift<From - To>(raw);
  } else {
    return saturate_wide(saturating_left_shift(raw, To - From));
  }
}
/// rescale(raw, From, To) of an in-range raw word (kRawMin <= raw <= kRawMax), bit for bit, in
/// 32-bit operations: to a coarser format, (raw + 2^(d-1)) >> d (< 2^29 + 2^28: no overflow;
/// the result is at most 2^28 in magnitude, so it never saturates); to a finer one, raw
/// clamped to 31 - d bits first (SSAT), then shifted: t 2^d in [-2^30, 2^30 - 2^d] fits an
/// int32, is exact when the clamp did not move raw, and is outside [kRawMin, kRawMax]
/// (saturating, with the flag, as raw 2^d does) when it did.
template <int From, int To>
std::int32_t rescale_raw32(std::int32_t raw) noexcept {
  if constexpr (From > To) {
    constexpr int kDown = From - To;
    return (raw + (std::int32_t{1} << (kDown - 1))) >> kDown;
  } else if constexpr (From == To) {
    return raw;
  } else {
    constexpr int kUp = To - From;
    static_assert(kUp <= 29, "formats of Fixed differ by at most 29 bits");
    const std::int32_t t = ssat<31 - kUp>(raw);
    return saturate_narrow(static_cast<std::int32_t>(static_cast<std::uint32_t>(t) << kUp));
  }
}
}  // namespace detail

}  // namespace mpic::fx
