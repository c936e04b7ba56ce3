// mpic/text/format.hpp: format_g6 writes what glibc's printf("%.6g") writes, for the edges of
// the binary64 range, every rounding tie and neighbour we can construct, the formats' switch
// points, and random doubles (bit patterns and decimal-looking values); the Writer's bounds;
// control::envelope_text's wording.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "mpic/control/envelope_text.hpp"
#include "mpic/text/format.hpp"

namespace {

std::string ours(double x) {
  char buf[64];
  mpic::text::Writer w(buf, sizeof buf);
  mpic::text::format_g6(w, x);
  return buf;
}

std::string libc(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

double from_bits(std::uint64_t b) {
  double x;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

TEST(FormatG6, EdgesAsPrintf) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> xs = {0.0, -0.0, inf, -inf, std::numeric_limits<double>::quiet_NaN(),
                            -std::numeric_limits<double>::quiet_NaN(),
                            std::numeric_limits<double>::denorm_min(), -std::numeric_limits<double>::denorm_min(),
                            std::numeric_limits<double>::min(), std::numeric_limits<double>::max(),
                            -std::numeric_limits<double>::max(), std::numeric_limits<double>::epsilon(),
                            1.0, -1.0, 10.0, 0.1, 0.5, 25.0, 20.0, 0.05, 1e-5, 5.0, 1e4, 2e4, 1e5,
                            123456.0, 1234567.0, 999999.0, 9999995.0, 999999.5, 0.0001, 0.00001,
                            0.000123456, 0.0000999999, 0.00009999995, 1e-4, 9.999995e-5, 1.0000005,
                            1.0000015, 2.5e-7, 1e300, 1e-300, 1e-320, 4.9e-324, 1.7976931348623157e308};
  for (int e = -330; e <= 310; ++e) {
    const double p = std::pow(10.0, e);
    xs.insert(xs.end(), {p, std::nextafter(p, 0.0), std::nextafter(p, 2 * p), 9.999995 * p, 9.99999 * p,
                         1.000005 * p, 1.000015 * p, 0.5 * p, 2.5 * p});
  }
  for (int e = -1074; e <= 1023; ++e) xs.push_back(std::ldexp(1.0, e));
  int checked = 0;
  for (const double x : xs) {
    ASSERT_EQ(ours(x), libc(x)) << std::hexfloat << x;
    ++checked;
  }
  EXPECT_GT(checked, 7000);
}

TEST(FormatG6, TiesGoToEvenAsPrintf) {
  // Exactly representable ties at the sixth digit: k + 0.5 at 10^5 <= k < 10^6, scaled by powers
  // of two (exact), and their neighbours one ulp away.
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::int64_t> digits(100000, 999999);
  for (int i = 0; i < 20000; ++i) {
    const double tie = std::ldexp(static_cast<double>(digits(rng)) + 0.5, static_cast<int>(i % 7) - 3);
    for (const double x : {tie, std::nextafter(tie, 0.0), std::nextafter(tie, 1e300)})
      ASSERT_EQ(ours(x), libc(x)) << std::hexfloat << x;
  }
}

TEST(FormatG6, RandomDoublesAsPrintf) {
  std::mt19937_64 rng(20261221);
  std::uniform_real_distribution<double> mant(-10.0, 10.0);
  std::uniform_int_distribution<int> exp10(-12, 12);
  for (int i = 0; i < 300000; ++i) {
    const double bits = from_bits(rng());
    ASSERT_EQ(ours(bits), libc(bits)) << std::hexfloat << bits;
    const double nice = mant(rng) * std::pow(10.0, exp10(rng));  // configuration-like values
    ASSERT_EQ(ours(nice), libc(nice)) << std::hexfloat << nice;
  }
}

TEST(Writer, NeverOverrunsAndStaysTerminated) {
  char buf[8];
  std::memset(buf, 'x', sizeof buf);
  mpic::text::Writer w(buf, 5);
  w.str("abcdefgh").dec(-1234);
  EXPECT_STREQ(buf, "abcd");
  EXPECT_EQ(w.size(), 4u);
  EXPECT_EQ(buf[5], 'x');  // beyond the capacity: untouched
  char one[1];
  mpic::text::Writer empty(one, 1);
  empty.str("a");
  EXPECT_STREQ(one, "");
  char d[64];
  mpic::text::Writer n(d, sizeof d);
  n.dec(INT64_MIN).put(' ').dec(0).put(' ').dec(INT64_MAX);
  EXPECT_STREQ(d, "-9223372036854775808 0 9223372036854775807");
}

TEST(EnvelopeText, NamesThePlaceTheParameterTheValueAndTheLimit) {
  using mpic::control::EnvelopeParam;
  using mpic::control::EnvelopeViolation;
  char buf[160];
  EXPECT_EQ(mpic::control::envelope_text(EnvelopeViolation{EnvelopeParam::kNone, 0, -1, 0, 0.0, 0.0, false}, buf,
                                         sizeof buf),
            0u);
  EXPECT_STREQ(buf, "");
  mpic::control::envelope_text(EnvelopeViolation{EnvelopeParam::kMass, 3, -1, 0, 25.0, 20.0, true}, buf, sizeof buf);
  EXPECT_STREQ(buf, "link 3: link mass [kg] = 25 is above the envelope's 20");
  mpic::control::envelope_text(EnvelopeViolation{EnvelopeParam::kTargetMass, 0, 0, 2, 0.001, 0.01, false}, buf,
                               sizeof buf);
  EXPECT_STREQ(buf, "end-effector axis 2: target inertia M [kg | kg m^2] = 0.001 is below the envelope's 0.01");
  mpic::control::envelope_text(EnvelopeViolation{EnvelopeParam::kTargetMass, 0, 2, 1, 1e-5, 1e-4, false}, buf,
                               sizeof buf);
  EXPECT_STREQ(buf, "virtual end-point 2 axis 1: target inertia M [kg | kg m^2] = 1e-05 is below the envelope's 0.0001");
  // kRange: a compiled parameter and its number format's largest magnitude; a matrix column.
  EnvelopeViolation range{EnvelopeParam::kGainB, 0, 0, 1, 1250.0, 512.0, true};
  range.format = true;
  mpic::control::envelope_text(range, buf, sizeof buf);
  EXPECT_STREQ(buf, "end-effector axis 1: target gain M_eff^-1 B_t [1/s] = 1250 is outside its number format's "
                    "range +-512");
  range.point = 2;
  range.axis = 3;
  range.column = 1;
  range.param = EnvelopeParam::kFirstDb;
  mpic::control::envelope_text(range, buf, sizeof buf);
  EXPECT_STREQ(buf, "virtual end-point 2 axis 3, column 1: first approach W B_t^-1 W [m/(N s) | rad/(N m s)] = 1250 "
                    "is outside its number format's range +-512");
  EnvelopeViolation torque{EnvelopeParam::kTorqueLimit, 4, -1, 0, 1e5, 8192.0, true};
  torque.format = true;
  mpic::control::envelope_text(torque, buf, sizeof buf);
  EXPECT_STREQ(buf, "link 4: torque limit [N m] = 100000 is outside its number format's range +-8192");
  EnvelopeViolation valueless{EnvelopeParam::kEffInertiaFactor, 0, 1, 0, 0.0, 0.0, true};
  valueless.format = true;
  mpic::control::envelope_text(valueless, buf, sizeof buf);
  EXPECT_STREQ(buf, "virtual end-point 1: target inertia factor C [kg^1/2] is outside its number format");
}

// The longest text of any parameter at any place, with the longest numbers, fits the image's
// ack buffer (pil_image.cpp: 200 bytes) and the host's (256).
TEST(EnvelopeText, TheLongestTextFitsTheAckBuffers) {
  using mpic::control::EnvelopeParam;
  using mpic::control::EnvelopeViolation;
  std::size_t longest = 0;
  for (int p = 1; p <= static_cast<int>(EnvelopeParam::kDeviationData); ++p) {
    for (bool format : {false, true}) {
      EnvelopeViolation v{static_cast<EnvelopeParam>(p), 0, 2, 3, -1.23456789e-300, -9.87654321e300, false};
      v.column = 2;
      v.format = format;
      char buf[512];
      longest = std::max(longest, mpic::control::envelope_text(v, buf, sizeof buf));
      v.point = -1;
      v.joint = 6;
      longest = std::max(longest, mpic::control::envelope_text(v, buf, sizeof buf));
    }
  }
  EXPECT_LT(longest, 200u);
}

}  // namespace
