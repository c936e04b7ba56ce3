// IEEE-754 binary64 <-> Q formats by integer operations only: the boundary between a message's
// doubles (LCM carries binary64) and the fixed-point loop, on a core without an FPU.
//
// from_binary64(bits, F): the raw value round(x 2^F) of the double x with bit pattern `bits`,
// rounding to nearest with ties towards +infinity, exactly (control::convert, the host's and
// the target's conversion, is this function; docs/fixed_point.md says why not
// floor(ldexp(x, F) + 0.5), which rounds twice for the double just below a tie):
//   NaN, +-Inf                   -> kNotFinite, raw 0
//   |round(x 2^F)| > kRawMax     -> kRange, raw 0
//   +-0, subnormals, tiny values -> 0 (x 2^F < 2^-993 for F <= 29: rounds to zero)
// to_binary64(raw, F): the bit pattern of raw / 2^F (exact: |raw| < 2^31 has at most 31
// significant bits of binary64's 53).
//
// Fixed steps: CLZ, shifts by amounts clamped to 0..63 and selects; no loop, no table, no
// floating point, no library call (the host and the target run the same instructions).
#pragma once

#include <cstdint>

#include "mpic/fixed/intmath_detail.hpp"
#include "mpic/fixed/saturate.hpp"
#include "mpic/fixed/select.hpp"

namespace mpic::fx {

/// What from_binary64 found.
enum class Binary64Status : std::uint8_t {
  kOk = 0,
  kNotFinite,  ///< NaN or +-Inf
  kRange,      ///< beyond the format's +-kRawMax / 2^F
};

/// A converted value: raw (0 unless kOk) and what the conversion found.
struct Binary64Value {
  std::int32_t raw;
  Binary64Status status;
};

namespace detail {
inline constexpr int kB64MantBits = 52;
inline constexpr int kB64ExpMask = 0x7FF;
inline constexpr int kB64Bias = 1023;
inline constexpr std::uint64_t kB64FracMask = (std::uint64_t{1} << kB64MantBits) - 1u;
inline constexpr std::uint64_t kB64Hidden = std::uint64_t{1} << kB64MantBits;
}  // namespace detail

/// round(x 2^F) of the double whose bits are `bits` (0 <= F <= 29), as control::convert.
constexpr Binary64Value from_binary64(std::uint64_t bits, int F) noexcept {
  using namespace detail;
  const bool negative = (bits >> 63) != 0u;
  const int e = static_cast<int>((bits >> kB64MantBits) & static_cast<std::uint64_t>(kB64ExpMask));
  const bool not_finite = e == kB64ExpMask;
  const bool normal = e != 0;
  // x = m 2^(e' - 1075), e' = e for normal numbers, 1 for subnormals (no hidden bit).
  const std::uint64_t m = (bits & kB64FracMask) | (normal ? kB64Hidden : 0u);
  const int sh = (normal ? e : 1) - (kB64Bias + kB64MantBits) + F;  // x 2^F = m 2^sh
  // sh >= 0: |x 2^F| >= 2^52 (m has its hidden bit), far beyond the range.
  const bool huge = normal && sh >= 0;
  // sh < 0: drop d = -sh bits, rounded; d >= 63 leaves 0 either way (m < 2^53).
  const int d = sh >= 0 ? 1 : (-sh > 63 ? 63 : -sh);
  const std::uint64_t half = std::uint64_t{1} << (d - 1);
  const std::uint64_t up = (m + half) >> d;           // |x| 2^F rounded, ties up (x > 0)
  const std::uint64_t down = (m + half - 1u) >> d;    // ties down: -x 2^F rounded up (x < 0)
  const std::uint64_t mag = negative ? down : up;
  const bool range = !not_finite && (huge || mag > static_cast<std::uint64_t>(kRawMax));
  const bool ok = !not_finite && !range;
  const auto r = static_cast<std::int32_t>(mag & 0x7FFFFFFFu);
  return Binary64Value{ok ? (negative ? -r : r) : 0,
                       not_finite ? Binary64Status::kNotFinite
                                  : (range ? Binary64Status::kRange : Binary64Status::kOk)};
}

/// The bits of raw / 2^F (0 <= F <= 29) as a binary64, exact; 0 gives +0.
constexpr std::uint64_t to_binary64(std::int32_t raw, int F) noexcept {
  using namespace detail;
  const bool negative = raw < 0;
  const std::uint32_t mag = negative ? 0u - static_cast<std::uint32_t>(raw) : static_cast<std::uint32_t>(raw);
  const bool zero = mag == 0u;
  const int top = 31 - intmath::detail::clz32(mag);  // index of the leading one, -1 for 0
  const int lift = kB64MantBits - (zero ? 0 : top);  // 21..52
  const std::uint64_t frac = (static_cast<std::uint64_t>(mag) << lift) & kB64FracMask;
  const auto exponent = static_cast<std::uint64_t>(top - F + kB64Bias);
  const std::uint64_t body = zero ? 0u : ((exponent << kB64MantBits) | frac);
  return (negative ? (std::uint64_t{1} << 63) : 0u) | body;
}

}  // namespace mpic::fx
