// Tests of the Q-format scalar Fixed<F> (firmware/include/mpic/fixed/fixed.hpp): rounding,
// saturation at the edges with the sticky overflow flag, mixed formats, the accumulator's
// headroom, against exact integer / long double references computed here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/fixed_host.hpp"

namespace fx = mpic::fx;

// Exact 128-bit reference arithmetic (a GCC/Clang extension, host tests only).
__extension__ typedef __int128 i128;

namespace {

using Q16 = fx::Fixed<16>;
using Q24 = fx::Fixed<24>;
using Q27 = fx::Fixed<27>;

/// round(num / 2^shift), half towards +infinity, exactly (the rule of fixed.hpp).
std::int64_t ref_round_shift(i128 num, int shift) {
  const i128 half = static_cast<i128>(1) << (shift - 1);
  i128 q = num + half;
  // floor division by 2^shift
  i128 d = static_cast<i128>(1) << shift;
  i128 r = q / d;
  if ((q % d) != 0 && q < 0) r -= 1;
  return static_cast<std::int64_t>(r);
}

std::int64_t ref_sat(std::int64_t v) {
  return v > fx::kRawMax ? fx::kRawMax : (v < -fx::kRawMax ? -fx::kRawMax : v);
}

class FixedTest : public ::testing::Test {
 protected:
  void SetUp() override { fx::clear_overflow(); }
};

TEST_F(FixedTest, MultiplyRoundsToNearestOnce) {
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<std::int32_t> raw(-fx::kRawMax, fx::kRawMax);
  for (int i = 0; i < 200000; ++i) {
    const auto a = Q16::from_raw(raw(rng));
    const auto b = Q16::from_raw(raw(rng) >> (i % 16));  // many magnitudes
    const std::int64_t want = ref_sat(ref_round_shift(static_cast<i128>(a.raw()) * b.raw(), 16));
    ASSERT_EQ((a * b).raw(), want) << a.raw() << " * " << b.raw();
  }
}

TEST_F(FixedTest, TiesRoundTowardsPlusInfinity) {
  // 1.5 LSB * 1.0 = exact; 0.5 LSB: (1 * 2^15) / 2^16 = 0.5 LSB -> rounds up to 1 LSB.
  const auto half_lsb_product = Q16::from_raw(1) * Q16::from_raw(1 << 15);
  EXPECT_EQ(half_lsb_product.raw(), 1);
  const auto neg = Q16::from_raw(-1) * Q16::from_raw(1 << 15);  // -0.5 LSB -> 0 (towards +inf)
  EXPECT_EQ(neg.raw(), 0);
  EXPECT_FALSE(fx::overflowed());
}

TEST_F(FixedTest, AddSubSaturateAtTheEdgesAndFlagIsSticky) {
  const auto big = Q16::max();
  EXPECT_EQ((big - Q16::epsilon()).raw(), fx::kRawMax - 1);
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ((big + Q16::epsilon()).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  // sticky: a later exact operation does not clear it
  EXPECT_EQ((Q16::one() + Q16::one()).raw(), 2 << 16);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ((Q16::lowest() - Q16::one()).raw(), -fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ((-Q16::lowest()).raw(), fx::kRawMax);  // symmetric range: negation exact
  EXPECT_FALSE(fx::overflowed());
}

TEST_F(FixedTest, MultiplyOverflowSaturatesWithTheRightSign) {
  const auto x = Q16::from_int(100);  // 100 * 100 = 1e4 > 2^13 = range of Q16
  EXPECT_EQ((x * x).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ((x * -x).raw(), -fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
}

TEST_F(FixedTest, FromIntAndFromDoubleSaturate) {
  EXPECT_EQ(Q16::from_int(3).raw(), 3 << 16);
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ(Q16::from_int(1 << 14).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(fx::from_double<16>(-1e9).raw(), -fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(fx::from_double<16>(std::nan("")).raw(), 0);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(fx::from_double<16>(0.5 / 65536.0).raw(), 1);  // half LSB rounds up
  EXPECT_EQ(fx::to_double(Q16::from_raw(-3)), -3.0 / 65536.0);
}

TEST_F(FixedTest, FormatConversionRoundsAndSaturates) {
  const auto a = Q27::from_raw(0x3ffffff);  // 0.49999999 in Q27
  EXPECT_EQ(Q16::from(a).raw(), ref_round_shift(0x3ffffff, 11));
  const auto b = Q16::from_int(100);  // 100 does not fit Q27 (range 4)
  EXPECT_EQ(Q27::from(b).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(Q27::from(Q16::from_int(-2)).raw(), -(2 << 27));
  EXPECT_FALSE(fx::overflowed());
}

TEST_F(FixedTest, MixedFormatProductRoundsOnce) {
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<std::int32_t> raw(-fx::kRawMax, fx::kRawMax);
  for (int i = 0; i < 100000; ++i) {
    const auto a = Q27::from_raw(raw(rng));
    const auto b = Q24::from_raw(raw(rng));
    const auto c = fx::mul<16>(a, b);  // Q27 * Q24 = Q51, rounded to Q16
    ASSERT_EQ(c.raw(), ref_sat(ref_round_shift(static_cast<i128>(a.raw()) * b.raw(), 51 - 16)));
  }
}

TEST_F(FixedTest, AccumulatorTakes32FullScaleTermsWithoutOverflow) {
  fx::Accumulator<32> acc;
  const auto m = Q16::max();
  for (int i = 0; i < fx::kMaxDotTerms; ++i) acc.mac(m, m);
  const i128 exact = static_cast<i128>(fx::kMaxDotTerms) * fx::kRawMax * fx::kRawMax;
  EXPECT_EQ(static_cast<i128>(acc.raw), exact);
  EXPECT_LT(exact, static_cast<i128>(INT64_MAX));
  EXPECT_EQ(acc.result<16>().raw(), fx::kRawMax);  // the sum itself saturates in Q16
  EXPECT_TRUE(fx::overflowed());
}

TEST_F(FixedTest, DotProductRoundsOnceAtTheEnd) {
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<std::int32_t> raw(-(1 << 20), 1 << 20);
  for (int trial = 0; trial < 10000; ++trial) {
    fx::Accumulator<48> acc;
    i128 exact = 0;
    for (int k = 0; k < 9; ++k) {
      const auto a = Q24::from_raw(raw(rng));
      const auto b = Q24::from_raw(raw(rng));
      acc.mac(a, b);
      exact += static_cast<i128>(a.raw()) * b.raw();
    }
    ASSERT_EQ(acc.result<24>().raw(), ref_sat(ref_round_shift(exact, 24)));
  }
  EXPECT_FALSE(fx::overflowed());
}

TEST_F(FixedTest, DivisionAndSqrtAgreeWithLongDouble) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> val(-100.0, 100.0);
  for (int i = 0; i < 100000; ++i) {
    const auto a = fx::from_double<16>(val(rng));
    auto b = fx::from_double<16>(val(rng));
    if (b.raw() == 0) continue;
    const long double q = static_cast<long double>(a.raw()) * 65536.0L / b.raw();
    if (std::fabs(q) > fx::kRawMax) continue;
    ASSERT_LE(std::fabs(static_cast<long double>((a / b).raw()) - q), 0.5L) << a.raw() << "/" << b.raw();
    const auto s = fx::sqrt(fx::abs(a));
    const long double sref = std::sqrt(static_cast<long double>(fx::abs(a).raw()) * 65536.0L);
    ASSERT_LE(std::fabs(static_cast<long double>(s.raw()) - sref), 0.5L + 1e-9L);
  }
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ((Q16::one() / Q16()).raw(), fx::kRawMax);  // x / 0 saturates towards sign(x)
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(fx::sqrt(-Q16::one()).raw(), 0);  // sqrt of a negative: 0, flagged
  EXPECT_TRUE(fx::overflowed());
}

}  // namespace
