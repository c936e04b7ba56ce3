// Host-only conversions between Fixed<F> and double, for tests and tools.
// The firmware never converts to or from floating point; on the target this header refuses
// to compile.
#pragma once

#if defined(__arm__) || defined(__thumb__)
#error "fixed_host.hpp is for host tests only: the firmware does not use floating point"
#endif

#include <cmath>
#include <cstdint>

#include "mpic/fixed/fixed.hpp"

namespace mpic::fx {

/// The value of x as a double (exact: |raw| < 2^53).
template <int F>
double to_double(Fixed<F> x) {
  return std::ldexp(static_cast<double>(x.raw()), -F);
}

/// round(v * 2^F) saturated to the range (noting an overflow); NaN maps to 0 with overflow.
template <int F>
Fixed<F> from_double(double v) {
  if (std::isnan(v)) {
    note_overflow(true);
    return Fixed<F>();
  }
  const double scaled = std::floor(std::ldexp(v, F) + 0.5);  // half towards +infinity
  if (scaled > static_cast<double>(kRawMax)) return Fixed<F>::from_raw(std::int64_t{kRawMax} + 1);
  if (scaled < static_cast<double>(kRawMin)) return Fixed<F>::from_raw(std::int64_t{kRawMin} - 1);
  return Fixed<F>::from_raw(static_cast<std::int64_t>(scaled));
}

}  // namespace mpic::fx
