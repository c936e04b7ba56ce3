// The integer binary64 <-> Q conversion (mpic/fixed/binary64.hpp, which control::convert uses)
// against an exact floating-point reference (v = ldexp(x, F), r = floor(v), + 1 if v - r >= 1/2:
// both steps exact below 2^52) and ldexp: bit for bit, at every edge (+-0, subnormals, the
// smallest normal, the largest finite, Inf, NaNs, the range limits +-kRawMax and the ties
// beside them, every rounding boundary k + 1/2 and its neighbours one ulp away) and over random
// doubles of every exponent. (floor(v + 1/2), the earlier host form, is not exact: v + 1/2
// rounds for the double just below a tie when the sum enters the next binade, e.g.
// 0.49999999999999994 -> 1; test TheDoubleBelowATieRoundsDown.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "mpic/control/types.hpp"
#include "mpic/fixed/binary64.hpp"
#include "mpic/fixed/fixed.hpp"

namespace {

using mpic::fx::Binary64Status;
using mpic::fx::kRawMax;

std::uint64_t bits_of(double x) {
  std::uint64_t b = 0;
  std::memcpy(&b, &x, sizeof b);
  return b;
}
double double_of(std::uint64_t b) {
  double x = 0.0;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

/// The exact reference: round(x 2^F), ties towards +infinity, with the range check.
template <int F>
mpic::fx::Binary64Value host(double x) {
  if (!std::isfinite(x)) return {0, Binary64Status::kNotFinite};
  const double v = std::ldexp(x, F);
  if (!(std::fabs(v) < 0x1p52)) return {0, Binary64Status::kRange};
  double r = std::floor(v);
  if (v - r >= 0.5) r += 1.0;
  if (!(std::fabs(r) <= static_cast<double>(kRawMax))) return {0, Binary64Status::kRange};
  return {static_cast<std::int32_t>(r), Binary64Status::kOk};
}

/// The doubles at and around every edge of Q(F).
template <int F>
std::vector<double> edge_cases() {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> xs = {0.0,
                            -0.0,
                            std::numeric_limits<double>::denorm_min(),
                            -std::numeric_limits<double>::denorm_min(),
                            std::numeric_limits<double>::min() * (1.0 - 0x1p-52),  // largest subnormal
                            std::numeric_limits<double>::min(),
                            -std::numeric_limits<double>::min(),
                            std::numeric_limits<double>::max(),
                            -std::numeric_limits<double>::max(),
                            kInf,
                            -kInf,
                            std::numeric_limits<double>::quiet_NaN(),
                            -std::numeric_limits<double>::quiet_NaN(),
                            std::numeric_limits<double>::signaling_NaN(),
                            double_of(0x7FF0000000000001ull),  // NaN, smallest payload
                            double_of(0xFFFFFFFFFFFFFFFFull),  // NaN, all ones
                            0x1p52,
                            -0x1p52,
                            0x1p53,
                            1e300,
                            -1e-300};
  // Around the range limits and their ties: (kRawMax + t) 2^-F for t in {-1/2, 0, 1/2, 1},
  // each with its neighbours one ulp away.
  const double lsb = std::ldexp(1.0, -F);
  for (double t : {-0.5, 0.0, 0.5, 1.0}) {
    for (double sign : {1.0, -1.0}) {
      const double x = sign * (static_cast<double>(kRawMax) + t) * lsb;
      xs.push_back(x);
      xs.push_back(std::nextafter(x, kInf));
      xs.push_back(std::nextafter(x, -kInf));
    }
  }
  // Every rounding boundary (k + 1/2) 2^-F for small k and for k near powers of two up to
  // the range, and one ulp either side.
  std::vector<std::int64_t> ks;
  for (std::int64_t k = -40; k <= 40; ++k) ks.push_back(k);
  for (int p = 1; p <= 29; ++p) {
    for (std::int64_t off = -2; off <= 1; ++off) {
      ks.push_back((std::int64_t{1} << p) + off);
      ks.push_back(-(std::int64_t{1} << p) - off);
    }
  }
  for (std::int64_t k : ks) {
    const double x = (static_cast<double>(k) + 0.5) * lsb;
    xs.push_back(x);
    xs.push_back(std::nextafter(x, kInf));
    xs.push_back(std::nextafter(x, -kInf));
    xs.push_back(static_cast<double>(k) * lsb);
  }
  // Powers of two from far below the LSB to far beyond the range.
  for (int p = -1100; p <= 1023; p += 7) {
    xs.push_back(std::ldexp(1.0, p));
    xs.push_back(-std::ldexp(1.5, p - 1));
  }
  return xs;
}

template <int F>
void check_from_binary64() {
  int compared = 0;
  for (double x : edge_cases<F>()) {
    const auto want = host<F>(x);
    const auto got = mpic::fx::from_binary64(bits_of(x), F);
    EXPECT_EQ(got.status, want.status) << "F " << F << ", x " << x << " (bits 0x" << std::hex << bits_of(x) << ")";
    EXPECT_EQ(got.raw, want.raw) << "F " << F << ", x " << x;
    ++compared;
  }
  // Random bit patterns (every exponent, NaNs and infinities included) and random values in
  // the format's range and a little beyond, with their neighbours.
  std::uint64_t s = 0x9E3779B97F4A7C15ull ^ static_cast<std::uint64_t>(F);
  const auto next = [&s] {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return s;
  };
  const double span = std::ldexp(static_cast<double>(kRawMax), -F) * 1.01;
  for (int i = 0; i < 200000; ++i) {
    const std::uint64_t b = next();
    const double xs[3] = {double_of(b), span * (static_cast<double>(b >> 11) * 0x1p-53 * 2.0 - 1.0),
                          std::ldexp(static_cast<double>(static_cast<std::int64_t>(b) >> 34) + 0.5, -F)};
    for (double x : xs) {
      const auto want = host<F>(x);
      const auto got = mpic::fx::from_binary64(bits_of(x), F);
      ASSERT_EQ(got.status, want.status) << "F " << F << ", x " << x;
      ASSERT_EQ(got.raw, want.raw) << "F " << F << ", x " << x;
      ++compared;
    }
  }
  EXPECT_GT(compared, 600000);
}

template <int F>
void check_to_binary64() {
  std::vector<std::int32_t> raws = {0, 1, -1, 2, -2, 3, kRawMax, -kRawMax, kRawMax - 1, -kRawMax + 1,
                                    std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::min()};
  for (int p = 0; p <= 30; ++p) {
    for (std::int32_t off : {-1, 0, 1}) {
      const std::int64_t v = (std::int64_t{1} << p) + off;
      if (v <= std::numeric_limits<std::int32_t>::max()) {
        raws.push_back(static_cast<std::int32_t>(v));
        raws.push_back(static_cast<std::int32_t>(-v));
      }
    }
  }
  std::uint32_t s = 2463534242u;
  for (int i = 0; i < 100000; ++i) {
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    raws.push_back(static_cast<std::int32_t>(s));
    raws.push_back(static_cast<std::int32_t>(s) >> (s & 31u));
  }
  for (std::int32_t raw : raws) {
    const double want = std::ldexp(static_cast<double>(raw), -F);
    ASSERT_EQ(mpic::fx::to_binary64(raw, F), bits_of(want)) << "F " << F << ", raw " << raw;
    if (raw >= -kRawMax && raw <= kRawMax) {  // and back, exactly
      const auto back = mpic::fx::from_binary64(mpic::fx::to_binary64(raw, F), F);
      ASSERT_EQ(back.status, Binary64Status::kOk);
      ASSERT_EQ(back.raw, raw);
    }
  }
  EXPECT_EQ(mpic::fx::to_binary64(0, F), 0u);  // +0, never -0
}

TEST(Binary64, FromBinary64IsTheHostConversionBitForBit) {
  check_from_binary64<0>();
  check_from_binary64<1>();
  check_from_binary64<14>();
  check_from_binary64<16>();
  check_from_binary64<20>();
  check_from_binary64<22>();
  check_from_binary64<25>();
  check_from_binary64<28>();
  check_from_binary64<29>();
}

TEST(Binary64, ToBinary64IsExact) {
  check_to_binary64<0>();
  check_to_binary64<14>();
  check_to_binary64<22>();
  check_to_binary64<25>();
  check_to_binary64<29>();
}

TEST(Binary64, ControlConvertIsExact) {
  // The configuration path and the message boundary (control::convert) against the exact
  // reference, at every edge of two formats.
  for (double x : edge_cases<22>()) {
    mpic::fx::Fixed<22> out{};
    const bool ok = mpic::control::convert(x, out);
    const auto want = host<22>(x);
    EXPECT_EQ(ok, want.status == Binary64Status::kOk) << x;
    EXPECT_EQ(out.raw(), want.raw) << x;
  }
  for (double x : edge_cases<16>()) {
    mpic::fx::Fixed<16> out{};
    EXPECT_EQ(mpic::control::convert(x, out), host<16>(x).status == Binary64Status::kOk) << x;
    EXPECT_EQ(out.raw(), host<16>(x).raw) << x;
  }
}

TEST(Binary64, TheDoubleBelowATieRoundsDown) {
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(0.49999999999999994), 0).raw, 0);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(std::nextafter(-0.5, 0.0)), 0).raw, 0);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(std::nextafter(1.5, 0.0)), 0).raw, 1);
}

TEST(Binary64, TiesRoundTowardsPlusInfinity) {
  // 2.5 LSB -> 3, -2.5 LSB -> -2, -0.5 LSB -> 0, 0.5 LSB -> 1 (floor(v + 1/2)).
  constexpr int F = 25;
  const double lsb = std::ldexp(1.0, -F);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(2.5 * lsb), F).raw, 3);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(-2.5 * lsb), F).raw, -2);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(-0.5 * lsb), F).raw, 0);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(0.5 * lsb), F).raw, 1);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of((kRawMax + 0.5) * lsb), F).status, Binary64Status::kRange);
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(-(kRawMax + 0.5) * lsb), F).raw, -kRawMax);  // ties up
  EXPECT_EQ(mpic::fx::from_binary64(bits_of(-(kRawMax + 0.5) * lsb), F).status, Binary64Status::kOk);
}

}  // namespace
