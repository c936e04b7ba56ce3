// Compiles mpic/fixed/intmath.hpp with the real-number types poisoned: any use of them in
// the header (a literal's type aside) is a compile error here. The probe below is called by
// test_intmath.cpp so that this translation unit is built and run with the tests.
#include <cassert>
#include <cstddef>
#include <cstdint>

#if defined(__GNUC__)
#pragma GCC poison float double
#endif

#include "mpic/fixed/intmath.hpp"

/// A few kernel results, computed in this poisoned translation unit (exact values).
std::uint32_t intmath_no_float_probe() {
  namespace im = mpic::fx::intmath;
  std::int32_t sin_q30 = 0;
  std::int32_t cos_q30 = 0;
  im::sin_cos(im::kTurnQuarter, sin_q30, cos_q30);
  bool overflow = false;
  const bool ok = sin_q30 == im::kOneQ30 && cos_q30 == 0 && im::sqrt_u64(144) == 12u &&
                  im::div_q(3, 2, 0, overflow) == 2 && !overflow &&
                  im::atan2_turn(1, 1) == im::kTurnEighth;
  return ok ? 1u : 0u;
}
