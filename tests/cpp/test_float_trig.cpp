// Tests of mpic/model/float_trig.hpp (the float build's own sin, cos and atan2, and
// nearest_integer) against long double references (x86-64: 64-bit significand) and
// std::nearbyint, over the angles the loop accepts (summed joint angles of six links,
// |x| <= 24 pi) and up to the documented domain.
#include "mpic/model/float_trig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace {

namespace ft = mpic::model::float_trig;
using LD = long double;

constexpr LD kPiL = 3.141592653589793238462643383279502884L;
// One unit in the last place of a float in [0.5, 1): the error unit of sin and cos values.
constexpr LD kUlpOfOne = 5.9604644775390625e-8L;  // 2^-24

struct Worst {
  LD abs_err = 0;
  LD at = 0;
  void add(LD err, LD x) {
    if (err > abs_err) {
      abs_err = err;
      at = x;
    }
  }
};

// |sin x - s|, |cos x - c| over n angles uniform in [-range, range].
void sweep(LD range, int n, Worst& ws, Worst& wc) {
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(-static_cast<double>(range), static_cast<double>(range));
  for (int i = 0; i < n; ++i) {
    const float x = static_cast<float>(u(g));
    float s = 0, c = 0;
    ft::sin_cos(x, s, c);
    ws.add(std::fabs(std::sin(static_cast<LD>(x)) - s), x);
    wc.add(std::fabs(std::cos(static_cast<LD>(x)) - c), x);
  }
}

TEST(FloatTrig, SinCosAreWithinTwoUlpOverTheLoopsAngles) {
  Worst ws, wc;
  sweep(24 * kPiL, 500'000, ws, wc);
  EXPECT_LE(ws.abs_err, 2 * kUlpOfOne) << "sin at x = " << static_cast<double>(ws.at);
  EXPECT_LE(wc.abs_err, 2 * kUlpOfOne) << "cos at x = " << static_cast<double>(wc.at);
}

TEST(FloatTrig, SinCosKeepTheirAccuracyUpToTheDomainBound) {
  Worst ws, wc;
  sweep(static_cast<LD>(ft::kMaxArgRad<float>), 250'000, ws, wc);
  EXPECT_LE(ws.abs_err, 2 * kUlpOfOne) << "sin at x = " << static_cast<double>(ws.at);
  EXPECT_LE(wc.abs_err, 2 * kUlpOfOne) << "cos at x = " << static_cast<double>(wc.at);
}

TEST(FloatTrig, SinOfSmallAnglesIsRelativelyAccurate) {
  // Near 0 sin x ~ x: the error is relative, not absolute.
  for (float x = 1e-30f; x < 0.78f; x *= 1.0137f) {
    float s = 0, c = 0;
    ft::sin_cos(x, s, c);
    const LD ref = std::sin(static_cast<LD>(x));
    EXPECT_LE(std::fabs(ref - s) / ref, 2.0L * std::numeric_limits<float>::epsilon()) << x;
    float sn = 0, cn = 0;
    ft::sin_cos(-x, sn, cn);
    EXPECT_EQ(sn, -s) << x;
    EXPECT_EQ(cn, c) << x;
  }
}

TEST(FloatTrig, QuadrantBoundariesGiveTheRightSigns) {
  for (int k = -64; k <= 64; ++k) {
    const float x = static_cast<float>(k * kPiL / 2);
    float s = 0, c = 0;
    ft::sin_cos(x, s, c);
    EXPECT_NEAR(s, static_cast<double>(std::sin(static_cast<LD>(x))), 1e-6) << "k = " << k;
    EXPECT_NEAR(c, static_cast<double>(std::cos(static_cast<LD>(x))), 1e-6) << "k = " << k;
  }
}

TEST(FloatTrig, Atan2IsWithinTwoUlpOfPiInEveryQuadrant) {
  std::mt19937_64 g(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::uniform_int_distribution<int> e(-40, 40);
  Worst w;
  for (int i = 0; i < 500'000; ++i) {
    const float scale = std::ldexp(1.0f, e(g));
    const float y = u(g) * scale;
    const float x = u(g) * scale;
    const LD ref = std::atan2(static_cast<LD>(y), static_cast<LD>(x));
    w.add(std::fabs(ref - ft::atan2(y, x)), y / x);
  }
  // Angles up to pi, whose ulp is 2^-22 = 4 kUlpOfOne: within 2 ulp of pi.
  EXPECT_LE(w.abs_err, 2 * 4 * kUlpOfOne) << "at y/x = " << static_cast<double>(w.at);
}

TEST(FloatTrig, Atan2OfSmallAnglesIsRelativelyAccurate) {
  for (float t = 1e-30f; t < 0.4f; t *= 1.0219f) {
    const LD ref = std::atan2(static_cast<LD>(t), 1.0L);
    EXPECT_LE(std::fabs(ref - ft::atan2(t, 1.0f)) / ref,
              2.0L * std::numeric_limits<float>::epsilon())
        << t;
  }
}

TEST(FloatTrig, TheTwoPartConstantsSumToPi) {
  using K = ft::detail::Constants<float>;
  // hi + lo is the constant to within lo's own rounding: half an ulp of lo, |lo| 2^-24.
  const auto err = [](float hi, float lo, LD value) {
    return std::fabs(static_cast<LD>(hi) + static_cast<LD>(lo) - value) /
           (std::fabs(static_cast<LD>(lo)) * kUlpOfOne);
  };
  EXPECT_LE(err(K::kPiHi, K::kPiLo, kPiL), 1.0L);
  EXPECT_LE(err(K::kHalfPiHi, K::kHalfPiLo, kPiL / 2), 1.0L);
  EXPECT_LE(err(K::kQuarterPiHi, K::kQuarterPiLo, kPiL / 4), 1.0L);
  EXPECT_EQ(K::kPiHi, static_cast<float>(kPiL));
  EXPECT_EQ(K::kHalfPiHi, static_cast<float>(kPiL / 2));
  // The three parts of pi/2 of the reduction: C3 carries the rest to within its own rounding.
  const LD c123 = static_cast<LD>(K::kHalfPiC1) + static_cast<LD>(K::kHalfPiC2) +
                  static_cast<LD>(K::kHalfPiC3);
  EXPECT_LE(std::fabs(c123 - kPiL / 2), std::fabs(static_cast<LD>(K::kHalfPiC3)) * kUlpOfOne);
}

template <typename T>
void expect_nearest_integer_is_nearbyint() {
  std::mt19937_64 g(3);
  std::uniform_int_distribution<int> e(-30, std::numeric_limits<T>::digits + 4);
  std::uniform_real_distribution<T> u(T(-1), T(1));
  for (int i = 0; i < 200'000; ++i) {
    const T x = std::ldexp(u(g), e(g));
    ASSERT_EQ(ft::nearest_integer(x), std::nearbyint(x)) << static_cast<double>(x);
  }
  for (const T x : {T(0.5), T(1.5), T(2.5), T(-0.5), T(-2.5), T(0), T(-0), T(0.49999997)}) {
    EXPECT_EQ(ft::nearest_integer(x), std::nearbyint(x)) << static_cast<double>(x);  // ties to even
  }
  const T inf = std::numeric_limits<T>::infinity();
  EXPECT_EQ(ft::nearest_integer(inf), inf);
  EXPECT_EQ(ft::nearest_integer(-inf), -inf);
  EXPECT_TRUE(std::isnan(ft::nearest_integer(std::numeric_limits<T>::quiet_NaN())));
}

TEST(FloatTrig, NearestIntegerIsNearbyintInFloatAndDouble) {
  expect_nearest_integer_is_nearbyint<float>();
  expect_nearest_integer_is_nearbyint<double>();
}

TEST(FloatTrig, Atan2OnTheAxesAndAtTheOrigin) {
  EXPECT_EQ(ft::atan2(0.0f, 0.0f), 0.0f);
  EXPECT_EQ(ft::atan2(0.0f, 2.0f), 0.0f);
  EXPECT_FLOAT_EQ(ft::atan2(2.0f, 0.0f), static_cast<float>(kPiL / 2));
  EXPECT_FLOAT_EQ(ft::atan2(-2.0f, 0.0f), -static_cast<float>(kPiL / 2));
  EXPECT_FLOAT_EQ(ft::atan2(0.0f, -2.0f), static_cast<float>(kPiL));
  EXPECT_FLOAT_EQ(ft::atan2(1.0f, 1.0f), static_cast<float>(kPiL / 4));
  EXPECT_FLOAT_EQ(ft::atan2(-1.0f, -1.0f), -static_cast<float>(3 * kPiL / 4));
  EXPECT_TRUE(std::isfinite(ft::atan2(1e-38f, 1e38f)));
  EXPECT_TRUE(std::isfinite(ft::atan2(1e38f, 1e-38f)));
}

}  // namespace
