// Tests of mpic/fixed/intmath.hpp against host references computed here: long double libm
// (64-bit mantissa) for sin, cos, atan2 and the angle conversions, exact __int128 integer
// arithmetic for the square root and the divisions. No golden file: libm is the reference.
//
// Every test states its bound (a named constant, derived in docs/intmath.md) and asserts it;
// the measured maxima are printed ("[intmath] ...") and recorded as test properties:
//     ctest --preset host -R intmath -V
#include "mpic/fixed/intmath.hpp"

#include <gtest/gtest.h>

#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

std::uint32_t intmath_no_float_probe();  // intmath_no_float.cpp

namespace {

namespace im = mpic::fx::intmath;

// GCC/Clang extension (exact 128-bit references); __extension__ keeps -Wpedantic quiet.
__extension__ typedef unsigned __int128 u128;
__extension__ typedef __int128 i128;

constexpr long double kPi = 3.141592653589793238462643383279502884L;
constexpr long double kTwoPi = 2.0L * kPi;
constexpr long double kTurnLsb = 4294967296.0L;  // binary angle LSB per turn, 2^32
constexpr long double kRadPerTurnLsb = kTwoPi / kTurnLsb;  // ~1.4629e-9 rad
constexpr long double kQ30 = 1073741824.0L;  // 2^30, Q1.30 LSB per unit
constexpr std::uint64_t kSeed = 20240607u;  // fixed: the random inputs are reproducible

// ---- bounds (docs/intmath.md derives them) ----
/// sin_cos from an exact binary angle: 0.5 LSB rounding + 0.07 LSB from t^2 in Q0.32 +
/// < 1e-4 LSB polynomial [Q1.30 LSB].
constexpr long double kSinCosBoundLsb = 0.58L;
/// atan2_turn: 0.5 LSB rounding + 0.04 LSB from the ratio in Q0.33 + 0.011 LSB from t^2 +
/// < 2e-4 LSB polynomial [turn LSB].
constexpr long double kAtan2BoundLsb = 0.56L;
/// The bound for sin/cos including the angle conversion [1] (docs/intmath.md).
constexpr long double kSinCosBound = 1e-8L;
/// CMSIS-DSP arm_sin_cos_q31, the published mark to compare with [1].
constexpr long double kCmsisSinCosError = 1.9e-9L;

/// rad_to_turn error bound [turn LSB]: 0.5 rounding + the 64-bit 1/(2 pi) and the dropped
/// low product bits, plus the long double reference's own error (2^-63 relative).
long double rad_to_turn_bound_lsb(int frac_bits, long double reference_turn_lsb) {
  return 0.5L + std::ldexp(1.0L, -(2 + frac_bits)) + std::ldexp(1.0L, -(4 + frac_bits)) +
         std::fabs(reference_turn_lsb) * std::ldexp(1.0L, -63);
}

void report(const char* what, long double value, const char* unit) {
  std::printf("[intmath] %-58s %.4Lg %s\n", what, value, unit);
  char text[64];
  std::snprintf(text, sizeof text, "%.6Lg", value);
  ::testing::Test::RecordProperty(what, text);
}

/// The exact angle [rad] of a binary angle, in [0, 2 pi).
long double turn_to_rad_ld(std::uint32_t angle_turn) {
  return static_cast<long double>(angle_turn) * kRadPerTurnLsb;
}

/// x wrapped into [-pi, pi).
long double wrap_pi(long double x) {
  return x - kTwoPi * std::floor((x + kPi) / kTwoPi);
}

/// Binary angle read as int32, in [-2^31, 2^31).
std::int64_t as_signed(std::uint32_t angle_turn) {
  return angle_turn >= im::kTurnHalf ? static_cast<std::int64_t>(angle_turn) - (std::int64_t{1} << 32)
                                     : static_cast<std::int64_t>(angle_turn);
}

struct SinCosMax {
  long double error = 0.0L;  // max |out - exact| [1]
  std::uint32_t where = 0;   // binary angle of the maximum
};

void check_sin_cos(std::uint32_t angle, SinCosMax& worst) {
  std::int32_t s = 0;
  std::int32_t c = 0;
  im::sin_cos(angle, s, c);
  ASSERT_LE(std::abs(s), im::kOneQ30) << angle;
  ASSERT_LE(std::abs(c), im::kOneQ30) << angle;
  const long double x = turn_to_rad_ld(angle);
  const long double e = std::fmax(std::fabs(static_cast<long double>(s) / kQ30 - std::sin(x)),
                                  std::fabs(static_cast<long double>(c) / kQ30 - std::cos(x)));
  if (e > worst.error) {
    worst.error = e;
    worst.where = angle;
  }
}

// ------------------------------------------------------------------------------ sin/cos
TEST(SinCos, ErrorOverTheCircleWithinBound) {
  SinCosMax worst;
  // 2^20 evenly spaced binary angles (step 2^12) ...
  constexpr std::uint32_t kDenseStep = 1u << 12;
  for (std::uint64_t a = 0; a < (std::uint64_t{1} << 32); a += kDenseStep) {
    check_sin_cos(static_cast<std::uint32_t>(a), worst);
  }
  // ... 2^20 random ones ...
  std::mt19937_64 rng(kSeed);
  for (int i = 0; i < (1 << 20); ++i) check_sin_cos(static_cast<std::uint32_t>(rng()), worst);
  // ... and every multiple of pi/4 with its neighbours, and the last angle 2^32 - 1.
  for (std::uint32_t k = 0; k < 8; ++k) {
    for (std::int64_t d = -2; d <= 2; ++d) {
      check_sin_cos(static_cast<std::uint32_t>(
                        (std::int64_t{k} * im::kTurnEighth + d) & 0xFFFFFFFF), worst);
    }
  }
  check_sin_cos(0xFFFFFFFFu, worst);
  report("sin_cos max abs error (exact binary angle)", worst.error, "");
  report("sin_cos max abs error (exact binary angle) [Q1.30 LSB]", worst.error * kQ30, "LSB");
  EXPECT_LE(worst.error * kQ30, kSinCosBoundLsb) << "at binary angle " << worst.where;
  EXPECT_LT(worst.error, kCmsisSinCosError);
}

TEST(SinCos, ExactAtTheAxesAndAtPiOver4) {
  struct Case {
    std::uint32_t angle;
    std::int32_t sin_q30;
    std::int32_t cos_q30;
  };
  // round(sqrt(2)/2 2^30) = 759250125 (sqrt(2)/2 2^30 = 759250124.99...).
  constexpr std::int32_t kHalfSqrt2Q30 = 759250125;
  const Case cases[] = {
      {0, 0, im::kOneQ30},
      {im::kTurnQuarter, im::kOneQ30, 0},
      {im::kTurnHalf, 0, -im::kOneQ30},
      {3 * im::kTurnQuarter, -im::kOneQ30, 0},
      {im::kTurnEighth, kHalfSqrt2Q30, kHalfSqrt2Q30},
      {3 * im::kTurnEighth, kHalfSqrt2Q30, -kHalfSqrt2Q30},
      {5 * im::kTurnEighth, -kHalfSqrt2Q30, -kHalfSqrt2Q30},
      {7 * im::kTurnEighth, -kHalfSqrt2Q30, kHalfSqrt2Q30},
  };
  for (const Case& k : cases) {
    std::int32_t s = 1;
    std::int32_t c = 1;
    im::sin_cos(k.angle, s, c);
    EXPECT_EQ(s, k.sin_q30) << k.angle;
    EXPECT_EQ(c, k.cos_q30) << k.angle;
  }
}

TEST(SinCos, SymmetriesAreExact) {
  // The octant reduction makes sin(-a) = -sin(a), cos(-a) = cos(a), sin(a + pi/2) = cos(a),
  // cos(a + pi/2) = -sin(a) hold bit for bit.
  std::mt19937_64 rng(kSeed + 1);
  for (int i = 0; i < (1 << 16); ++i) {
    const auto a = static_cast<std::uint32_t>(rng());
    std::int32_t s = 0, c = 0, sn = 0, cn = 0, sq = 0, cq = 0;
    im::sin_cos(a, s, c);
    im::sin_cos(0u - a, sn, cn);
    im::sin_cos(a + im::kTurnQuarter, sq, cq);
    ASSERT_EQ(sn, -s) << a;
    ASSERT_EQ(cn, c) << a;
    ASSERT_EQ(sq, c) << a;
    ASSERT_EQ(cq, -s) << a;
  }
}

/// Exhaustive sweep over all 2^32 binary angles (about 30 min on the host): run with
///   build/host/tests/cpp/test_intmath --gtest_also_run_disabled_tests --gtest_filter='*Exhaustive*'
TEST(SinCos, DISABLED_ExhaustiveErrorWithinBound) {
  SinCosMax worst;
  for (std::uint64_t a = 0; a < (std::uint64_t{1} << 32); ++a) {
    check_sin_cos(static_cast<std::uint32_t>(a), worst);
  }
  report("sin_cos max abs error, all 2^32 angles", worst.error, "");
  report("sin_cos max abs error, all 2^32 angles [Q1.30 LSB]", worst.error * kQ30, "LSB");
  EXPECT_LE(worst.error * kQ30, kSinCosBoundLsb) << "at binary angle " << worst.where;
}

// ---------------------------------------------------------------------- angle conversion
TEST(RadToTurn, ErrorWithinBoundForEveryFormat) {
  std::mt19937_64 rng(kSeed + 2);
  long double worst_lsb_q16_up = 0.0L;  // frac_bits >= 16
  for (int f = 0; f <= im::kMaxFracBits; ++f) {
    std::vector<std::int32_t> raws = {0, 1, -1, std::numeric_limits<std::int32_t>::max(),
                                      std::numeric_limits<std::int32_t>::min()};
    for (int i = 0; i < (1 << 14); ++i) raws.push_back(static_cast<std::int32_t>(rng()));
    long double worst = 0.0L;
    for (const std::int32_t raw : raws) {
      const std::uint32_t turn = im::rad_to_turn(raw, f);
      const long double exact = std::ldexp(static_cast<long double>(raw), -f) / kTwoPi * kTurnLsb;
      // exact modulo 2^32, then the difference wrapped into [-2^31, 2^31).
      const long double exact_mod = exact - kTurnLsb * std::floor(exact / kTurnLsb);
      long double d = static_cast<long double>(turn) - exact_mod;
      d -= kTurnLsb * std::floor((d + kTurnLsb / 2) / kTurnLsb);
      ASSERT_LE(std::fabs(d), rad_to_turn_bound_lsb(f, exact)) << "raw " << raw << " f " << f;
      worst = std::fmax(worst, std::fabs(d));
    }
    if (f >= 16) worst_lsb_q16_up = std::fmax(worst_lsb_q16_up, worst);
  }
  report("rad_to_turn max error, frac_bits 16..31 [turn LSB]", worst_lsb_q16_up, "LSB");
  report("rad_to_turn max error, frac_bits 16..31 [rad]", worst_lsb_q16_up * kRadPerTurnLsb,
         "rad");
}

TEST(RadToTurn, WrapsLargeAnglesAndIsOddSymmetric) {
  constexpr int kF = 24;  // Q7.24: up to +-128 rad
  for (const long double turns : {1.0L, 2.0L, 15.0L, -1.0L, -15.0L}) {
    // k full turns plus a quarter turn land on pi/2 (within the rounding of the input).
    const long double angle = (turns + 0.25L) * kTwoPi;
    const auto raw = static_cast<std::int32_t>(std::llround(std::ldexp(angle, kF)));
    const long double expected = std::ldexp(static_cast<long double>(raw), -kF) / kTwoPi;
    const long double frac = expected - std::floor(expected);
    EXPECT_LE(std::fabs(static_cast<long double>(im::rad_to_turn(raw, kF)) - frac * kTurnLsb),
              rad_to_turn_bound_lsb(kF, expected * kTurnLsb))
        << turns;
  }
  std::mt19937_64 rng(kSeed + 3);
  for (int i = 0; i < (1 << 14); ++i) {
    const auto raw = static_cast<std::int32_t>(rng() >> 33);  // >= 0, < 2^31
    ASSERT_EQ(im::rad_to_turn(-raw, kF), 0u - im::rad_to_turn(raw, kF)) << raw;
  }
}

TEST(TurnToRad, ErrorWithinHalfLsb) {
  std::mt19937_64 rng(kSeed + 4);
  // Bound [LSB of Q(f)]: 0.5 rounding + 2^-31 from the 64-bit 2 pi, + the reference's error.
  constexpr long double kBoundLsb = 0.5L + 1e-9L;
  long double worst = 0.0L;
  for (int f = 0; f <= im::kMaxAngleFracBits; ++f) {
    std::vector<std::uint32_t> angles = {0, 1, im::kTurnHalf - 1, im::kTurnHalf,
                                         im::kTurnHalf + 1, 0xFFFFFFFFu};
    for (int i = 0; i < (1 << 14); ++i) angles.push_back(static_cast<std::uint32_t>(rng()));
    for (const std::uint32_t a : angles) {
      const std::int32_t raw = im::turn_to_rad(a, f);
      const long double exact = std::ldexp(static_cast<long double>(as_signed(a)) * kRadPerTurnLsb, f);
      const long double d = std::fabs(static_cast<long double>(raw) - exact);
      ASSERT_LE(d, kBoundLsb) << "angle " << a << " f " << f;
      worst = std::fmax(worst, d);
    }
  }
  report("turn_to_rad max error, frac_bits 0..29 [LSB of Q(f)]", worst, "LSB");
  EXPECT_EQ(im::turn_to_rad(im::kTurnHalf, 29), -1686629713);  // -pi: round(pi 2^29)
}

/// sin/cos of a Q(f) angle in radians, through rad_to_turn: max abs error over `raws`.
long double end_to_end_error(const std::vector<std::int32_t>& raws, int f) {
  long double worst = 0.0L;
  for (const std::int32_t raw : raws) {
    std::int32_t s = 0;
    std::int32_t c = 0;
    im::sin_cos(im::rad_to_turn(raw, f), s, c);
    const long double x = std::ldexp(static_cast<long double>(raw), -f);
    worst = std::fmax(worst, std::fabs(static_cast<long double>(s) / kQ30 - std::sin(x)));
    worst = std::fmax(worst, std::fabs(static_cast<long double>(c) / kQ30 - std::cos(x)));
  }
  return worst;
}

TEST(SinCos, EndToEndFromQRadiansWithinBound) {
  std::mt19937_64 rng(kSeed + 5);
  for (const int f : {16, 24, 27, 29}) {
    // The whole int32 range (+-2^(31 - f) rad: +-32768 rad at Q16, +-128 at Q24,
    // +-16 at Q27, +-4 at Q29), evenly spaced and random; and +-100 rad where representable.
    std::vector<std::int32_t> raws;
    constexpr std::int64_t kSweep = 1 << 18;
    for (std::int64_t i = 0; i < kSweep; ++i) {
      raws.push_back(static_cast<std::int32_t>(std::numeric_limits<std::int32_t>::min() +
                                               i * ((std::int64_t{1} << 32) / kSweep)));
    }
    for (int i = 0; i < (1 << 18); ++i) raws.push_back(static_cast<std::int32_t>(rng()));
    const long double hundred_rad = std::ldexp(100.0L, f);
    if (hundred_rad < 2147483647.0L) {
      const auto lim = static_cast<std::int64_t>(hundred_rad);
      for (std::int64_t i = 0; i < (1 << 18); ++i) {
        raws.push_back(static_cast<std::int32_t>(-lim + i * (2 * lim / (1 << 18))));
      }
      raws.push_back(static_cast<std::int32_t>(lim));
      raws.push_back(static_cast<std::int32_t>(-lim));
    }
    const long double worst = end_to_end_error(raws, f);
    // Bound: sin_cos's bound plus the slope 1 times rad_to_turn's bound [rad].
    const long double bound =
        kSinCosBoundLsb / kQ30 + rad_to_turn_bound_lsb(f, 0.0L) * kRadPerTurnLsb + 1e-15L;
    const std::string what = "sin_cos(rad_to_turn) max abs error, Q" + std::to_string(31 - f) +
                             "." + std::to_string(f) + " radians";
    report(what.c_str(), worst, "");
    EXPECT_LE(worst, bound) << "f " << f;
    EXPECT_LE(worst, kSinCosBound) << "f " << f;
  }
}

// --------------------------------------------------------------------------- square root
/// True if r = round(sqrt(x)): (2r - 1)^2 <= 4x < (2r + 1)^2, or r = 2^32 - 1 saturated.
bool is_rounded_sqrt(std::uint64_t x, std::uint32_t r) {
  const u128 four_x = u128{x} * 4u;
  const u128 below = u128{2u * u128{r}} - 1u;  // r = 0: the lower test is vacuous
  const u128 above = u128{2u * u128{r}} + 1u;
  const bool lower_ok = r == 0 || below * below <= four_x;
  const bool upper_ok = four_x < above * above || r == 0xFFFFFFFFu;
  return lower_ok && upper_ok;
}

/// The reference the brief names: floor(sqrtl(x)) corrected to the exact floor, then rounded.
std::uint32_t reference_sqrt(std::uint64_t x) {
  auto r = static_cast<std::uint64_t>(std::sqrt(static_cast<long double>(x)));
  while (u128{r} * r > x) --r;
  while (u128{r + 1} * (r + 1) <= x) ++r;
  const bool up = x - r * r > r;  // sqrt(x) >= r + 1/2
  return static_cast<std::uint32_t>(r + (up && r < 0xFFFFFFFFu ? 1u : 0u));
}

TEST(Sqrt, RoundedExactlyOnEdgesAndRandomInputs) {
  std::vector<std::uint64_t> xs = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9,
                                   std::numeric_limits<std::uint64_t>::max(),
                                   std::uint64_t{1} << 62, (std::uint64_t{1} << 62) - 1,
                                   std::uint64_t{0xFFFFFFFF} * 0xFFFFFFFF};
  std::mt19937_64 rng(kSeed + 6);
  for (int i = 0; i < (1 << 18); ++i) {
    xs.push_back(rng());                                   // uniform 64-bit
    xs.push_back(rng() >> (rng() % 64));                   // uniform bit length
    const std::uint64_t k = rng() >> 32;                   // around squares and half-squares
    for (const std::uint64_t x : {k * k, k * k - 1, k * k + k, k * k + k + 1}) xs.push_back(x);
  }
  for (const std::uint64_t x : xs) {
    const std::uint32_t r = im::sqrt_u64(x);
    ASSERT_EQ(r, reference_sqrt(x)) << x;
    ASSERT_TRUE(is_rounded_sqrt(x, r)) << x << " -> " << r;
  }
  std::printf("[intmath] sqrt_u64: %zu inputs, all rounded to nearest exactly\n", xs.size());
  EXPECT_EQ(im::sqrt_u64(0), 0u);
  EXPECT_EQ(im::sqrt_u64(1), 1u);
  EXPECT_EQ(im::sqrt_u64(2), 1u);
  EXPECT_EQ(im::sqrt_u64(3), 2u);  // sqrt(3) = 1.73
  // sqrt(2^64 - 1) = 2^32 - 2^-33 would round to 2^32: saturates to 2^32 - 1.
  EXPECT_EQ(im::sqrt_u64(std::numeric_limits<std::uint64_t>::max()), 0xFFFFFFFFu);
  // k^2 + k -> k (sqrt = k + 0.4999...), k^2 + k + 1 -> k + 1, at the top k = 2^32 - 2.
  constexpr std::uint64_t kTop = 0xFFFFFFFEu;
  EXPECT_EQ(im::sqrt_u64(kTop * kTop + kTop), kTop);
  EXPECT_EQ(im::sqrt_u64(kTop * kTop + kTop + 1), kTop + 1);
}

// sqrt_and_rsqrt_u64: the root is sqrt_u64's bit for bit, the reciprocal within 2^-31 relative
// of 1/sqrt(x) (refine_rsqrt's bound) at every scale, including the extremes and x = 0.
TEST(Sqrt, RootAndReciprocalFromOneEstimate) {
  std::vector<std::uint64_t> xs = {0, 1, 2, 3, 4, 5, std::numeric_limits<std::uint64_t>::max(),
                                   std::uint64_t{1} << 62, (std::uint64_t{1} << 62) - 1,
                                   std::uint64_t{1} << 63, std::uint64_t{0xFFFFFFFF} * 0xFFFFFFFF};
  std::mt19937_64 rng(kSeed + 21);
  for (int i = 0; i < (1 << 17); ++i) {
    xs.push_back(rng());
    xs.push_back(rng() >> (rng() % 64));
    const std::uint64_t k = rng() >> 32;
    for (const std::uint64_t x : {k * k, k * k - 1, k * k + k, k * k + k + 1}) xs.push_back(x);
  }
  constexpr long double kRelBound = 1.0L / 2147483648.0L;  // 2^-31
  long double worst = 0.0L;
  for (const std::uint64_t x : xs) {
    const im::RootAndInverse ri = im::sqrt_and_rsqrt_u64(x);
    ASSERT_EQ(ri.root, im::sqrt_u64(x)) << x;
    const im::InverseRoot alone = im::rsqrt_u64(x);  // the reciprocal alone: the same bits
    ASSERT_EQ(alone.inv_q31, ri.inv_q31) << x;
    ASSERT_EQ(alone.half_shift, ri.half_shift) << x;
    ASSERT_GE(ri.half_shift, 0);
    ASSERT_LE(ri.half_shift, 31);
    const long double xe = x == 0 ? 1.0L : static_cast<long double>(x);  // 0 is taken as 1
    const long double inv = std::ldexp(static_cast<long double>(ri.inv_q31), ri.half_shift - 63);
    const long double rel = std::fabs(inv * std::sqrt(xe) - 1.0L);
    worst = std::max(worst, rel);
    ASSERT_LT(rel, kRelBound) << x;
  }
  std::printf("[intmath] sqrt_and_rsqrt_u64: %zu inputs, roots exact, reciprocal rel. error <= %.3Lg "
              "(rsqrt_u64 the same bits)\n",
              xs.size(), worst);
}

TEST(Sqrt, QFormatRoundsExactlyAndFlagsNegatives) {
  std::mt19937_64 rng(kSeed + 7);
  for (int f = 0; f <= im::kMaxFracBits; ++f) {
    for (int i = 0; i < (1 << 13); ++i) {
      const auto x = static_cast<std::int32_t>(rng() >> (33 + rng() % 31));  // >= 0
      bool domain_error = false;
      const std::int32_t r = im::sqrt_q(x, f, domain_error);
      ASSERT_FALSE(domain_error);
      ASSERT_GE(r, 0);
      ASSERT_TRUE(is_rounded_sqrt(std::uint64_t(x) << f, static_cast<std::uint32_t>(r)))
          << x << " f " << f;
    }
  }
  bool domain_error = false;
  EXPECT_EQ(im::sqrt_q(std::int32_t{4} << 16, 16, domain_error), std::int32_t{2} << 16);
  EXPECT_EQ(im::sqrt_q(std::numeric_limits<std::int32_t>::max(), 31, domain_error),
            2147483647);  // sqrt(1 - 2^-31) 2^31 = 2^31 - 0.5 - ..., rounds down
  EXPECT_FALSE(domain_error);
  EXPECT_EQ(im::sqrt_q(-1, 16, domain_error), 0);
  EXPECT_TRUE(domain_error);
  EXPECT_EQ(im::sqrt_q(std::int32_t{9}, 0, domain_error), 3);
  EXPECT_TRUE(domain_error) << "the flag is sticky";
  bool flag2 = false;
  EXPECT_EQ(im::sqrt_q(std::numeric_limits<std::int32_t>::min(), 0, flag2), 0);
  EXPECT_TRUE(flag2);
}

// ------------------------------------------------------------------------------ division
/// Exact reference: round(n / d) half away from zero on magnitudes, signed, saturated.
struct DivExpect {
  std::int32_t value;
  bool overflow;
};
DivExpect reference_div(i128 num, i128 den) {
  constexpr i128 kMax = std::numeric_limits<std::int32_t>::max();
  constexpr i128 kMin = std::numeric_limits<std::int32_t>::min();
  if (den == 0) {
    return {num > 0 ? std::int32_t{std::numeric_limits<std::int32_t>::max()}
                    : (num < 0 ? std::numeric_limits<std::int32_t>::min() : 0),
            true};
  }
  const bool negative = (num < 0) != (den < 0);
  const i128 n = num < 0 ? -num : num;
  const i128 d = den < 0 ? -den : den;
  const i128 q = (2 * n + d) / (2 * d);  // floor(n/d + 1/2)
  const i128 v = negative ? -q : q;
  if (v > kMax) return {std::numeric_limits<std::int32_t>::max(), true};
  if (v < kMin) return {std::numeric_limits<std::int32_t>::min(), true};
  return {static_cast<std::int32_t>(v), false};
}

std::int32_t random_raw(std::mt19937_64& rng) {
  // Uniform sign and bit length, so small and large magnitudes both occur.
  const auto bits = static_cast<unsigned>(rng() % 32);
  const auto mag = static_cast<std::int64_t>(rng() >> (64 - bits - 1) >> 1);
  const std::int64_t v = (rng() & 1u) ? -mag : mag;
  return static_cast<std::int32_t>(v);
}

TEST(Div, ExactRoundingAndSaturationOnRandomInputs) {
  std::mt19937_64 rng(kSeed + 8);
  long long saturated = 0;
  long long ties = 0;
  constexpr int kCases = 1 << 21;
  for (int i = 0; i < kCases; ++i) {
    const int f = static_cast<int>(rng() % (im::kMaxFracBits + 1));
    const std::int32_t num = (i & 1) ? static_cast<std::int32_t>(rng()) : random_raw(rng);
    std::int32_t den = (i & 2) ? static_cast<std::int32_t>(rng()) : random_raw(rng);
    if (i % 64 == 0) den = (den & 0xFF) * 2;  // small even denominators: exact ties occur
    bool overflow = false;
    const std::int32_t got = im::div_q(num, den, f, overflow);
    const DivExpect want = reference_div(i128{num} * (i128{1} << f), den);
    ASSERT_EQ(got, want.value) << num << " / " << den << " f " << f;
    ASSERT_EQ(overflow, want.overflow) << num << " / " << den << " f " << f;
    saturated += want.overflow ? 1 : 0;
    if (den != 0 && ((i128{num} * (i128{1} << f) * 2) % den) == 0 &&
        ((i128{num} * (i128{1} << f)) % den) != 0) {
      ++ties;
    }
  }
  std::printf("[intmath] div_q: %d random cases exact (%lld saturated, %lld exact ties)\n",
              kCases, saturated, ties);
  EXPECT_GT(saturated, 0);
  EXPECT_GT(ties, 0);
}

TEST(Div, EdgeCases) {
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  struct Case {
    std::int32_t num, den;
    int f;
    std::int32_t value;
    bool overflow;
  };
  const Case cases[] = {
      {1, 2, 0, 1, false},     // 0.5 -> 1 (half away from zero)
      {-1, 2, 0, -1, false},   // -0.5 -> -1
      {1, -2, 0, -1, false},
      {3, 2, 0, 2, false},     // 1.5 -> 2
      {5, 2, 0, 3, false},     // 2.5 -> 3 (not to even)
      {-5, 2, 0, -3, false},
      {1, 3, 0, 0, false},
      {2, 3, 0, 1, false},
      {3 << 16, 2 << 16, 16, 98304, false},  // 1.5 in Q16
      {kMin, 1, 0, kMin, false},              // exactly INT32_MIN: representable
      {kMin, -1, 0, kMax, true},              // 2^31: saturates
      {kMax, 1, 0, kMax, false},
      {kMax, -1, 0, -kMax, false},
      {kMin, 2, 1, kMin, false},              // -2^31 exactly at f = 1
      {kMax, 1, 1, kMax, true},               // 2^32 - 2
      {1 << 30, 1, 1, kMax, true},            // exactly 2^31
      {-(1 << 30), 1, 1, kMin, false},        // exactly -2^31
      {7, 0, 16, kMax, true},                 // x / 0 toward the sign of x
      {-7, 0, 16, kMin, true},
      {0, 0, 16, 0, true},                    // 0 / 0 = 0, flagged
      {0, 5, 31, 0, false},
      {0, -5, 31, 0, false},
      {1, kMin, 31, -1, false},               // 2^31 / -2^31 = -1 exactly
      {kMin, kMin, 31, kMax, true},           // 1.0 in Q31: not representable
      {kMin, kMax, 0, -1, false},             // -1.0000000005 -> -1
  };
  for (const Case& k : cases) {
    bool overflow = false;
    EXPECT_EQ(im::div_q(k.num, k.den, k.f, overflow), k.value)
        << k.num << " / " << k.den << " f " << k.f;
    EXPECT_EQ(overflow, k.overflow) << k.num << " / " << k.den << " f " << k.f;
    const DivExpect want = reference_div(i128{k.num} * (i128{1} << k.f), k.den);
    EXPECT_EQ(want.value, k.value) << "the table disagrees with the reference";
  }
  bool overflow = true;
  EXPECT_EQ(im::div_q(6, 3, 0, overflow), 2);
  EXPECT_TRUE(overflow) << "the flag is sticky: never cleared by a kernel";
}

TEST(Reciprocal, ExactRoundingSaturationAndZero) {
  std::mt19937_64 rng(kSeed + 9);
  for (int i = 0; i < (1 << 19); ++i) {
    const int f = static_cast<int>(rng() % (im::kMaxFracBits + 1));
    const std::int32_t x = (i & 1) ? static_cast<std::int32_t>(rng()) : random_raw(rng);
    bool overflow = false;
    const std::int32_t got = im::reciprocal(x, f, overflow);
    const DivExpect want = reference_div(i128{1} << (2 * f), x);
    ASSERT_EQ(got, want.value) << "1 / " << x << " f " << f;
    ASSERT_EQ(overflow, want.overflow) << "1 / " << x << " f " << f;
  }
  std::printf("[intmath] reciprocal: %d random cases exact\n", 1 << 19);
  bool overflow = false;
  EXPECT_EQ(im::reciprocal(1 << 16, 16, overflow), 1 << 16);  // 1 / 1
  EXPECT_EQ(im::reciprocal(-(2 << 16), 16, overflow), -(1 << 15));  // 1 / -2
  EXPECT_EQ(im::reciprocal(3 << 16, 16, overflow), 21845);  // 65536 / 3 = 21845.33
  EXPECT_FALSE(overflow);
  EXPECT_EQ(im::reciprocal(0, 16, overflow), std::numeric_limits<std::int32_t>::max());
  EXPECT_TRUE(overflow);
}

TEST(Reciprocal, EdgesOfEveryFormat) {
  // Around the saturation limits and the powers of two (where the normalised divisor is 2^31
  // and floor(2^64 / d) is the one case the reciprocal word misses by 1), every f.
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  std::vector<std::int32_t> xs = {1, -1, 2, -2, 3, -3, kMax, kMin, kMin + 1, kMax - 1};
  for (int b = 1; b < 31; ++b) {
    for (const std::int32_t d : {-1, 0, 1}) {
      xs.push_back((std::int32_t{1} << b) + d);
      xs.push_back(-((std::int32_t{1} << b) + d));
    }
  }
  for (int f = 0; f <= im::kMaxFracBits; ++f) {
    for (const std::int32_t x : xs) {
      bool overflow = false;
      const std::int32_t got = im::reciprocal(x, f, overflow);
      const DivExpect want = reference_div(i128{1} << (2 * f), x);
      ASSERT_EQ(got, want.value) << "1 / " << x << " f " << f;
      ASSERT_EQ(overflow, want.overflow) << "1 / " << x << " f " << f;
    }
  }
}

// ------------------------------------------------ Newton-Raphson internals (intmath::detail)
namespace imd = mpic::fx::intmath::detail;

TEST(Clz, EveryBitPositionAndZero) {
  EXPECT_EQ(imd::clz32(0), 32);
  EXPECT_EQ(imd::clz64(0), 64);
  for (int b = 0; b < 32; ++b) {
    EXPECT_EQ(imd::clz32(std::uint32_t{1} << b), 31 - b);
    EXPECT_EQ(imd::clz32(0xFFFFFFFFu >> (31 - b)), 31 - b);
  }
  for (int b = 0; b < 64; ++b) {
    EXPECT_EQ(imd::clz64(std::uint64_t{1} << b), 63 - b);
    EXPECT_EQ(imd::clz64(~std::uint64_t{0} >> (63 - b)), 63 - b);
  }
}

/// floor((2^64 - 1) / d) - 2^32 for a normalised d: the reciprocal word of the 2-by-1 division.
std::uint32_t reference_reciprocal_word(std::uint32_t d) {
  return static_cast<std::uint32_t>((((u128{1} << 64) - 1) / d) - (u128{1} << 32));
}

/// Checks reciprocal_normalized for the divisors d (normalised); returns the number checked.
long long check_reciprocal_words(std::uint64_t first, std::uint64_t last, std::uint64_t step) {
  long long n = 0;
  for (std::uint64_t d = first; d <= last; d += step, ++n) {
    const auto d32 = static_cast<std::uint32_t>(d);
    EXPECT_EQ(imd::reciprocal_normalized(d32), reference_reciprocal_word(d32)) << d32;
    if (imd::reciprocal_normalized(d32) != reference_reciprocal_word(d32)) return n;
  }
  return n;
}

TEST(Div, ReciprocalWordExactOnSampledDivisors) {
  // A stride through [2^31, 2^32), both ends of every seed interval (8 bits below the leading
  // one) with their neighbours, and random divisors. The whole range: the disabled test below.
  long long n = check_reciprocal_words(std::uint64_t{1} << 31, (std::uint64_t{1} << 32) - 1, 509);
  for (std::uint64_t i = 0; i < 256; ++i) {
    const std::uint64_t lo = (std::uint64_t{256} + i) << 23;
    n += check_reciprocal_words(lo, lo + 2, 1);
    n += check_reciprocal_words(lo + (std::uint64_t{1} << 23) - 3, lo + (std::uint64_t{1} << 23) - 1, 1);
  }
  std::mt19937_64 rng(kSeed + 20);
  for (int i = 0; i < (1 << 20); ++i) {
    const auto d = static_cast<std::uint32_t>(rng()) | 0x80000000u;
    ASSERT_EQ(imd::reciprocal_normalized(d), reference_reciprocal_word(d)) << d;
    ++n;
  }
  std::printf("[intmath] reciprocal word: %lld normalised divisors exact\n", n);
}

/// All 2^31 normalised divisors (about 20 s on the host):
///   build/host/tests/cpp/test_intmath --gtest_also_run_disabled_tests --gtest_filter='*Exhaustive*'
TEST(Div, DISABLED_ExhaustiveReciprocalWordExactForEveryNormalisedDivisor) {
  const long long n = check_reciprocal_words(std::uint64_t{1} << 31, (std::uint64_t{1} << 32) - 1, 1);
  std::printf("[intmath] reciprocal word: all %lld normalised divisors exact\n", n);
}

TEST(Div, TwoByOneDivisionExactAtItsCorrections) {
  // u = q d + r with the remainders where the two mask corrections act (0, d - 1, d / 2 +- 1)
  // and the extreme quotients; normalised and (through div_rounded) any divisor.
  std::mt19937_64 rng(kSeed + 21);
  long long n = 0;
  for (int i = 0; i < (1 << 18); ++i) {
    const auto d = static_cast<std::uint32_t>(rng() >> (32 + rng() % 32)) | 1u;
    const std::uint32_t dn = d << imd::clz32(d);
    const std::uint32_t q_cases[] = {0, 1, 0xFFFFFFFFu, 0xFFFFFFFEu, static_cast<std::uint32_t>(rng()),
                                     static_cast<std::uint32_t>(rng() >> (32 + rng() % 32))};
    for (const std::uint32_t q : q_cases) {
      for (const std::uint64_t r : {std::uint64_t{0}, std::uint64_t{d} - 1, std::uint64_t{d} / 2,
                                    std::uint64_t{d} / 2 + 1, (std::uint64_t{d} + 1) / 2 - 1,
                                    rng() % d}) {
        if (r >= d) continue;
        const std::uint64_t u = std::uint64_t{q} * d + r;
        // Normalised: the same quotient, the remainder times 2^s.
        const int s = imd::clz32(d);
        const imd::QuotRem qr = imd::divide_normalized(u << s, dn, imd::reciprocal_normalized(dn));
        ASSERT_EQ(qr.quot, q) << u << " / " << d;
        ASSERT_EQ(qr.rem, static_cast<std::uint32_t>(r << s)) << u << " / " << d;
        // Rounded, half up.
        const std::uint64_t want = q + static_cast<std::uint64_t>(2 * r >= d);
        ASSERT_EQ(imd::div_rounded(u, d), want) << u << " / " << d;
        ++n;
      }
    }
  }
  std::printf("[intmath] 2-by-1 division: %lld cases exact (quotient, remainder, rounding)\n", n);
}

/// 1/sqrt(A) for A = a / 2^32, a in [2^30, 2^32): the relative error of sqrt_normalized's
/// inv_q30 (which depends on the leading word a only) over all of [a, a + 1) / 2^32.
struct RsqrtStepError {
  long double low = 0.0L;   // most negative (under-estimate)
  long double high = 0.0L;  // most positive (over-estimate)
  long long count = 0;
};

void check_rsqrt_steps(std::uint64_t first, std::uint64_t last, std::uint64_t step,
                       RsqrtStepError& e) {
  constexpr long double kQ30Unit = 1073741824.0L;
  constexpr long double kWord = 4294967296.0L;
  for (std::uint64_t a = first; a <= last; a += step) {
    const std::uint32_t inv = imd::sqrt_normalized(a << 32).inv_q30;
    const long double r = static_cast<long double>(inv) / kQ30Unit;
    const long double hi = r * std::sqrt(static_cast<long double>(a) / kWord) - 1.0L;
    const long double lo = r * std::sqrt(static_cast<long double>(a + 1) / kWord) - 1.0L;
    e.high = std::fmax(e.high, hi);
    e.low = std::fmin(e.low, lo);
    ++e.count;
  }
}

/// Bounds of that relative error, docs/intmath.md (measured over every a: -1.184e-8, +3.704e-9).
constexpr long double kRsqrtStepLow = -1.2e-8L;
constexpr long double kRsqrtStepHigh = 4e-9L;

TEST(Sqrt, SeedAndNewtonStepsWithinBoundOnSampledLeadingWords) {
  RsqrtStepError e;
  check_rsqrt_steps(std::uint64_t{1} << 30, (std::uint64_t{1} << 32) - 1, 1021, e);
  for (std::uint64_t i = 0; i < 96; ++i) {  // both ends of every seed interval
    const std::uint64_t lo = (std::uint64_t{32} + i) << 25;
    check_rsqrt_steps(lo, lo + 3, 1, e);
    check_rsqrt_steps(lo + (std::uint64_t{1} << 25) - 4, lo + (std::uint64_t{1} << 25) - 1, 1, e);
  }
  report("sqrt_normalized 1/sqrt relative error, sampled a, min", e.low, "");
  report("sqrt_normalized 1/sqrt relative error, sampled a, max", e.high, "");
  EXPECT_GE(e.low, kRsqrtStepLow);
  EXPECT_LE(e.high, kRsqrtStepHigh);
}

/// Every leading word a in [2^30, 2^32) (about 45 s on the host): see the sampled test.
TEST(Sqrt, DISABLED_ExhaustiveSeedAndNewtonStepsWithinBound) {
  RsqrtStepError e;
  check_rsqrt_steps(std::uint64_t{1} << 30, (std::uint64_t{1} << 32) - 1, 1, e);
  report("sqrt_normalized 1/sqrt relative error, all a, min", e.low, "");
  report("sqrt_normalized 1/sqrt relative error, all a, max", e.high, "");
  EXPECT_GE(e.low, kRsqrtStepLow);
  EXPECT_LE(e.high, kRsqrtStepHigh);
}

/// Random normalised inputs xn in [2^62, 2^64), with the ends and the squares near them.
std::vector<std::uint64_t> normalised_inputs(std::uint64_t seed) {
  std::vector<std::uint64_t> xs = {std::uint64_t{1} << 62, (std::uint64_t{1} << 62) + 1,
                                   ~std::uint64_t{0}, ~std::uint64_t{0} - 1,
                                   std::uint64_t{0xFFFFFFFF} * 0xFFFFFFFF,
                                   std::uint64_t{0xFFFFFFFF} * 0xFFFFFFFF + 0xFFFFFFFF};
  std::mt19937_64 rng(seed);
  for (int i = 0; i < (1 << 20); ++i) {
    xs.push_back(rng() | (std::uint64_t{1} << 62) | ((rng() & 1) << 63));
    const std::uint64_t k = (rng() >> 33) | (std::uint64_t{1} << 31);  // in [2^31, 2^32)
    xs.push_back(k * k + (rng() & 1) * k);                              // squares, k^2 + k
  }
  return xs;
}

TEST(Sqrt, NormalisedEstimatesWithinBound) {
  // root within 0.51 of sqrt(xn) (docs/intmath.md: 0.5 rounding + < 1e-5), and the refined
  // 1/sqrt within a relative 2^-31.
  long double worst_root = 0.0L;
  long double worst_rsqrt = 0.0L;
  for (const std::uint64_t xn : normalised_inputs(kSeed + 22)) {
    const long double exact = std::sqrt(static_cast<long double>(xn));
    const imd::RootEstimate est = imd::sqrt_normalized(xn);
    const long double target = std::fmin(exact, 4294967295.0L);  // the clamp at 2^32 - 1
    worst_root = std::fmax(worst_root, std::fabs(static_cast<long double>(est.root) - target));
    // 2^63 / sqrt(xn), saturated at 2^32 - 1 (only xn near 2^62).
    const long double inv = std::fmin(9223372036854775808.0L / exact, 4294967295.0L);
    const long double rel =
        std::fabs(static_cast<long double>(imd::rsqrt_normalized(xn)) / inv - 1.0L);
    worst_rsqrt = std::fmax(worst_rsqrt, rel);
  }
  report("sqrt_normalized root max abs error", worst_root, "");
  report("rsqrt_normalized max relative error [2^-31]", worst_rsqrt * 2147483648.0L, "");
  EXPECT_LE(worst_root, 0.51L);
  EXPECT_LE(worst_rsqrt, 1.0L / 2147483648.0L);
}

TEST(Sqrt, EstimateWithinThreeQuartersForEveryScale) {
  // sqrt_estimate: within 0.76 of sqrt(x) for every even normalisation shift, so within 1 of
  // round(sqrt(x)), which sqrt_u64's exact test needs.
  std::mt19937_64 rng(kSeed + 23);
  long double worst = 0.0L;
  for (int i = 0; i < (1 << 20); ++i) {
    const std::uint64_t x = (rng() >> (rng() % 64)) | 1u;
    const long double exact = std::sqrt(static_cast<long double>(x));
    worst = std::fmax(worst, std::fabs(static_cast<long double>(imd::sqrt_estimate(x)) - exact));
  }
  report("sqrt_estimate max abs error", worst, "");
  EXPECT_LE(worst, 0.76L);
}

// --------------------------------------------------------------------------- half angle
/// sin/cos of 1/2 atan2(y, x) by half_angle_sin_cos against long double on the exact inputs.
struct HalfAngleMax {
  long double sin_lsb = 0.0L;
  long double cos_lsb = 0.0L;
  long double norm_lsb = 0.0L;  // |sin^2 + cos^2 - 1| in units of 2^-30
  long long count = 0;
};

void check_half_angle(std::uint64_t x, std::uint64_t y, bool y_negative, HalfAngleMax& m) {
  std::int32_t s = 0;
  std::int32_t c = 0;
  im::half_angle_sin_cos(x, y, y_negative, s, c);
  const long double yl = y_negative ? -static_cast<long double>(y) : static_cast<long double>(y);
  const long double theta = (x == 0 && y == 0) ? 0.0L : 0.5L * std::atan2(yl, static_cast<long double>(x));
  m.sin_lsb = std::fmax(m.sin_lsb, std::fabs(static_cast<long double>(s) - std::sin(theta) * kQ30));
  m.cos_lsb = std::fmax(m.cos_lsb, std::fabs(static_cast<long double>(c) - std::cos(theta) * kQ30));
  const long double norm = (static_cast<long double>(s) * s + static_cast<long double>(c) * c) / kQ30;
  m.norm_lsb = std::fmax(m.norm_lsb, std::fabs(norm - kQ30));
  ++m.count;
  ASSERT_GE(c, 759250124) << x << ", " << y;  // cos >= 1/sqrt(2), within the rounding
  ASSERT_LE(c, im::kOneQ30) << x << ", " << y;
  ASSERT_LE(std::abs(s), 759250125) << x << ", " << y;  // |sin| <= 1/sqrt(2)
}

/// Bounds (docs/intmath.md): each output 1.5 LSB of Q1.30 (0.7 from the inputs truncated to
/// 31 bits, the rest from the roots and roundings); sin^2 + cos^2 within 2.5 2^-30 of 1.
constexpr long double kHalfAngleBoundLsb = 1.5L;
constexpr long double kHalfAngleNormBound = 2.5L;

TEST(HalfAngle, ErrorWithinBoundOverScalesAndRatios) {
  HalfAngleMax m;
  std::mt19937_64 rng(kSeed + 24);
  for (int i = 0; i < (1 << 20); ++i) {
    std::uint64_t x = rng() >> (rng() % 64);
    std::uint64_t y = rng() >> (rng() % 64);
    if (i % 4 == 1) x = y >> (rng() % 48);  // steep and flat vectors
    if (i % 4 == 2) y = x >> (rng() % 48);
    check_half_angle(x, y, (rng() & 1) != 0, m);
  }
  // A circle of radius 2^40 in the right half plane, and the grid [0, 64] x [-64, 64].
  constexpr int kCircle = 1 << 16;
  for (int i = 0; i <= kCircle; ++i) {
    const long double a = kPi * (static_cast<long double>(i) / kCircle - 0.5L);
    const auto x = static_cast<std::uint64_t>(std::llround(std::ldexp(std::cos(a), 40)));
    const long double yv = std::ldexp(std::sin(a), 40);
    check_half_angle(x, static_cast<std::uint64_t>(std::llround(std::fabs(yv))), yv < 0, m);
  }
  for (std::uint64_t x = 0; x <= 64; ++x) {
    for (std::uint64_t y = 0; y <= 64; ++y) {
      check_half_angle(x, y, false, m);
      check_half_angle(x, y, true, m);
    }
  }
  for (const std::uint64_t x : {std::uint64_t{0}, std::uint64_t{1}, ~std::uint64_t{0}, ~std::uint64_t{0} >> 1}) {
    for (const std::uint64_t y : {std::uint64_t{0}, std::uint64_t{1}, ~std::uint64_t{0}, ~std::uint64_t{0} >> 1}) {
      check_half_angle(x, y, false, m);
      check_half_angle(x, y, true, m);
    }
  }
  report("half_angle_sin_cos max abs error of sin [Q1.30 LSB]", m.sin_lsb, "LSB");
  report("half_angle_sin_cos max abs error of cos [Q1.30 LSB]", m.cos_lsb, "LSB");
  report("half_angle_sin_cos max |sin^2 + cos^2 - 1| [2^-30]", m.norm_lsb, "");
  std::printf("[intmath] half_angle_sin_cos: %lld vectors\n", m.count);
  EXPECT_LE(m.sin_lsb, kHalfAngleBoundLsb);
  EXPECT_LE(m.cos_lsb, kHalfAngleBoundLsb);
  EXPECT_LE(m.norm_lsb, kHalfAngleNormBound);
}

TEST(HalfAngle, ExactCasesAndSymmetries) {
  std::int32_t s = 1;
  std::int32_t c = 1;
  // y = 0 (and 0, 0): exactly no rotation.
  for (const std::uint64_t x : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{12345}, ~std::uint64_t{0}}) {
    im::half_angle_sin_cos(x, 0, false, s, c);
    EXPECT_EQ(s, 0) << x;
    EXPECT_EQ(c, im::kOneQ30) << x;
    im::half_angle_sin_cos(x, 0, true, s, c);
    EXPECT_EQ(s, 0) << x;
    EXPECT_EQ(c, im::kOneQ30) << x;
  }
  // x = 0: theta = +-pi/4, sin = cos = round(2^30 / sqrt(2)).
  for (const std::uint64_t y : {std::uint64_t{1}, std::uint64_t{7}, ~std::uint64_t{0}}) {
    im::half_angle_sin_cos(0, y, false, s, c);
    EXPECT_EQ(s, 759250125) << y;
    EXPECT_EQ(c, 759250125) << y;
    im::half_angle_sin_cos(0, y, true, s, c);
    EXPECT_EQ(s, -759250125) << y;
  }
  // The sign of y only flips sin; a power-of-two scale changes nothing, bit for bit.
  std::mt19937_64 rng(kSeed + 25);
  for (int i = 0; i < (1 << 16); ++i) {
    const std::uint64_t x = rng() >> (8 + rng() % 56);
    const std::uint64_t y = rng() >> (8 + rng() % 56);
    const int k = static_cast<int>(rng() % 8);
    std::int32_t s1 = 0, c1 = 0, s2 = 0, c2 = 0, s3 = 0, c3 = 0;
    im::half_angle_sin_cos(x, y, false, s1, c1);
    im::half_angle_sin_cos(x, y, true, s2, c2);
    im::half_angle_sin_cos(x << k, y << k, false, s3, c3);
    ASSERT_EQ(s2, -s1) << x << ", " << y;
    ASSERT_EQ(c2, c1) << x << ", " << y;
    ASSERT_EQ(s3, s1) << x << ", " << y << " << " << k;
    ASSERT_EQ(c3, c1) << x << ", " << y << " << " << k;
  }
}

// --------------------------------------------------------------------------------- atan2
struct Atan2Max {
  long double error_rad = 0.0L;
  std::int32_t y = 0, x = 0;
  long long count = 0;
};

void check_atan2(std::int32_t y, std::int32_t x, Atan2Max& worst) {
  const std::uint32_t got = im::atan2_turn(y, x);
  ++worst.count;
  if (x == 0 && y == 0) {
    ASSERT_EQ(got, 0u);
    return;
  }
  const long double ref = std::atan2(static_cast<long double>(y), static_cast<long double>(x));
  const long double e =
      std::fabs(wrap_pi(static_cast<long double>(as_signed(got)) * kRadPerTurnLsb - ref));
  if (e > worst.error_rad) {
    worst.error_rad = e;
    worst.y = y;
    worst.x = x;
  }
}

TEST(Atan2, ErrorOverGridsAndRandomInputsWithinBound) {
  Atan2Max worst;
  // Every integer point of [-512, 512]^2 (small integers stress the ratio's rounding).
  constexpr int kGrid = 512;
  for (int y = -kGrid; y <= kGrid; ++y) {
    for (int x = -kGrid; x <= kGrid; ++x) check_atan2(y, x, worst);
  }
  // 2^18 points on a circle of radius 2^30, evenly spaced in angle.
  constexpr int kCircle = 1 << 18;
  for (int i = 0; i < kCircle; ++i) {
    const long double a = kTwoPi * i / kCircle;
    check_atan2(static_cast<std::int32_t>(std::llround(std::ldexp(std::sin(a), 30))),
                static_cast<std::int32_t>(std::llround(std::ldexp(std::cos(a), 30))), worst);
  }
  // 2^20 random pairs: full range, and random common scales.
  std::mt19937_64 rng(kSeed + 10);
  for (int i = 0; i < (1 << 19); ++i) {
    check_atan2(static_cast<std::int32_t>(rng()), static_cast<std::int32_t>(rng()), worst);
    check_atan2(random_raw(rng), random_raw(rng), worst);
  }
  // Axes, diagonals and the extreme values.
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  for (const std::int32_t y : {kMin, kMin + 1, -kMax + 1, -1, 0, 1, kMax - 1, kMax}) {
    for (const std::int32_t x : {kMin, kMin + 1, -kMax + 1, -1, 0, 1, kMax - 1, kMax}) {
      check_atan2(y, x, worst);
    }
  }
  report("atan2_turn max abs error [rad]", worst.error_rad, "rad");
  report("atan2_turn max abs error [turn LSB]", worst.error_rad / kRadPerTurnLsb, "LSB");
  std::printf("[intmath] atan2_turn: %lld points, worst at y = %d, x = %d\n", worst.count,
              worst.y, worst.x);
  EXPECT_LE(worst.error_rad, kAtan2BoundLsb * kRadPerTurnLsb)
      << "at y = " << worst.y << ", x = " << worst.x;
  EXPECT_LE(worst.error_rad, 1e-8L);
}

TEST(Atan2, AxesDiagonalsAndOriginAreExact) {
  constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  EXPECT_EQ(im::atan2_turn(0, 0), 0u);  // documented convention
  for (const std::int32_t r : {1, 7, 1 << 20, kMax}) {
    EXPECT_EQ(im::atan2_turn(0, r), 0u);
    EXPECT_EQ(im::atan2_turn(r, 0), im::kTurnQuarter);
    EXPECT_EQ(im::atan2_turn(0, -r), im::kTurnHalf);  // the negative x axis is +pi
    EXPECT_EQ(im::atan2_turn(-r, 0), 3 * im::kTurnQuarter);
    EXPECT_EQ(im::atan2_turn(r, r), im::kTurnEighth);
    EXPECT_EQ(im::atan2_turn(r, -r), 3 * im::kTurnEighth);
    EXPECT_EQ(im::atan2_turn(-r, -r), 5 * im::kTurnEighth);
    EXPECT_EQ(im::atan2_turn(-r, r), 7 * im::kTurnEighth);
  }
  EXPECT_EQ(im::atan2_turn(0, kMin), im::kTurnHalf);
  EXPECT_EQ(im::atan2_turn(kMin, 0), 3 * im::kTurnQuarter);
  EXPECT_EQ(im::atan2_turn(kMin, kMin), 5 * im::kTurnEighth);
}

TEST(Atan2, ScaleInvariantBitForBit) {
  // The ratio is formed exactly from the integers, so a common scale changes nothing.
  std::mt19937_64 rng(kSeed + 11);
  for (int i = 0; i < (1 << 16); ++i) {
    const auto y = static_cast<std::int32_t>(static_cast<std::int64_t>(rng() % 2001) - 1000);
    const auto x = static_cast<std::int32_t>(static_cast<std::int64_t>(rng() % 2001) - 1000);
    const auto k = static_cast<std::int32_t>(1 + rng() % 2000000);
    ASSERT_EQ(im::atan2_turn(y * k, x * k), im::atan2_turn(y, x)) << y << ", " << x << " * " << k;
  }
}

TEST(Atan2, InvertsSinCos) {
  // atan2 of (cos, sin) of a binary angle returns it within the two error bounds
  // (sin/cos error of 0.58 LSB of Q1.30 moves the angle by at most ~0.58 2^-30 rad).
  std::mt19937_64 rng(kSeed + 12);
  const long double bound_lsb = kAtan2BoundLsb + kSinCosBoundLsb / kQ30 * 2 / kRadPerTurnLsb;
  long double worst = 0.0L;
  for (int i = 0; i < (1 << 16); ++i) {
    const auto a = static_cast<std::uint32_t>(rng());
    std::int32_t s = 0, c = 0;
    im::sin_cos(a, s, c);
    const auto back = static_cast<std::int32_t>(im::atan2_turn(s, c) - a);  // wrapped
    worst = std::fmax(worst, std::fabs(static_cast<long double>(back)));
  }
  report("atan2_turn(sin_cos(a)) - a, max [turn LSB]", worst, "LSB");
  EXPECT_LE(worst, bound_lsb);
}

// ---------------------------------------------------------------- constexpr and integers
constexpr std::int32_t constexpr_sin(std::uint32_t a) {
  std::int32_t s = 0, c = 0;
  im::sin_cos(a, s, c);
  return s;
}
constexpr std::int32_t constexpr_cos(std::uint32_t a) {
  std::int32_t s = 0, c = 0;
  im::sin_cos(a, s, c);
  return c;
}
constexpr std::int32_t constexpr_div(std::int32_t n, std::int32_t d, int f) {
  bool overflow = false;
  return im::div_q(n, d, f, overflow);
}
constexpr bool constexpr_div_overflows(std::int32_t n, std::int32_t d, int f) {
  bool overflow = false;
  (void)im::div_q(n, d, f, overflow);
  return overflow;
}
constexpr std::int32_t constexpr_recip(std::int32_t x, int f) {
  bool overflow = false;
  return im::reciprocal(x, f, overflow);
}
constexpr std::int32_t constexpr_sqrt_q(std::int32_t x, int f) {
  bool domain_error = false;
  return im::sqrt_q(x, f, domain_error);
}

// Every kernel in a constant expression (the header declares them all constexpr).
static_assert(constexpr_sin(0) == 0 && constexpr_cos(0) == im::kOneQ30);
static_assert(constexpr_sin(im::kTurnQuarter) == im::kOneQ30);
static_assert(constexpr_cos(im::kTurnHalf) == -im::kOneQ30);
static_assert(constexpr_sin(im::kTurnEighth) == 759250125);  // round(sqrt(2)/2 2^30)
static_assert(im::rad_to_turn(0, 24) == 0u);
static_assert(im::rad_to_turn(-1, 0) == 0u - im::rad_to_turn(1, 0));
static_assert(im::rad_to_turn(1, 0) == 683565276u);  // 2^32 / (2 pi) = 683565275.58
static_assert(im::turn_to_rad(im::kTurnQuarter, 16) == 102944);  // pi/2 2^16 = 102943.7
static_assert(im::sqrt_u64(0) == 0u && im::sqrt_u64(2) == 1u && im::sqrt_u64(3) == 2u);
static_assert(im::sqrt_u64(0xFFFFFFFFFFFFFFFFu) == 0xFFFFFFFFu);
static_assert(constexpr_sqrt_q(2 << 16, 16) == 92682);  // sqrt(2) 2^16 = 92681.9
static_assert(constexpr_div(1, 2, 0) == 1 && constexpr_div(-1, 2, 0) == -1);
static_assert(constexpr_div(1 << 16, 3 << 16, 16) == 21845);
static_assert(constexpr_div_overflows(1, 0, 16) && !constexpr_div_overflows(1, 3, 16));
static_assert(constexpr_recip(4 << 16, 16) == (1 << 14));
static_assert(constexpr_recip(3 << 16, 16) == 21845);
static_assert(mpic::fx::intmath::detail::reciprocal_normalized(0x80000000u) == 0xFFFFFFFFu);
static_assert(mpic::fx::intmath::detail::reciprocal_normalized(0xFFFFFFFFu) == 1u);
constexpr std::int32_t constexpr_half_angle_cos(std::uint64_t x, std::uint64_t y) {
  std::int32_t s = 0, c = 0;
  im::half_angle_sin_cos(x, y, false, s, c);
  return c;
}
static_assert(constexpr_half_angle_cos(1, 0) == im::kOneQ30);
static_assert(constexpr_half_angle_cos(0, 1) == 759250125);
static_assert(im::atan2_turn(1, 1) == im::kTurnEighth && im::atan2_turn(0, 0) == 0u);
static_assert(im::atan2_turn(0, -1) == im::kTurnHalf);

TEST(Build, HeaderCompilesWithRealNumberTypesPoisoned) {
  // intmath_no_float.cpp includes the header after #pragma GCC poison float double.
  EXPECT_EQ(intmath_no_float_probe(), 1u);
}

}  // namespace
