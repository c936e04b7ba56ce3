// libFuzzer target: binary64 <-> Q by integer operations (mpic/fixed/binary64.hpp). Input: the
// double's 8 bytes and a format byte (F = byte mod 30). from_binary64 must give the exact
// round(x 2^F), ties towards +inf, kNotFinite for NaN/Inf and kRange beyond +-kRawMax, against
// the floating-point reference (ldexp is exact here, floor and the fraction too); to_binary64
// of an accepted raw must be raw / 2^F exactly.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "mpic/fixed/binary64.hpp"
#include "mpic/fixed/saturate.hpp"

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}
constexpr int kFormats = 30;  // F = 0..29
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 9) return 0;
  std::uint64_t bits = 0;
  std::memcpy(&bits, data, sizeof bits);
  const int F = data[8] % kFormats;
  double x;
  std::memcpy(&x, &bits, sizeof x);
  const mpic::fx::Binary64Value got = mpic::fx::from_binary64(bits, F);
  if (!std::isfinite(x)) {
    check(got.status == mpic::fx::Binary64Status::kNotFinite && got.raw == 0);
    return 0;
  }
  const double v = std::ldexp(x, F);  // exact (or +-inf, far beyond the range)
  const double r = std::floor(v);
  const double expected = r + (v - r >= 0.5 ? 1.0 : 0.0);
  if (!(std::fabs(expected) <= static_cast<double>(mpic::fx::kRawMax))) {
    check(got.status == mpic::fx::Binary64Status::kRange && got.raw == 0);
    return 0;
  }
  check(got.status == mpic::fx::Binary64Status::kOk && static_cast<double>(got.raw) == expected);
  const std::uint64_t back = mpic::fx::to_binary64(got.raw, F);
  double y;
  std::memcpy(&y, &back, sizeof y);
  check(y == std::ldexp(static_cast<double>(got.raw), -F) && (got.raw != 0 || back == 0));
  return 0;
}
