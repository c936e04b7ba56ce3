// Tests of the Q-format scalar Fixed<F> (firmware/include/mpic/fixed/fixed.hpp): rounding,
// saturation at the edges with the sticky overflow flag, mixed formats, the accumulator's
// headroom, against exact integer / long double references computed here. Also the scalar
// layer the linear algebra puts on it (mpic/linalg/scalar_ops_fixed.hpp): its 32-bit and
// one-test saturations, products, sums, quotients and roots are those of the scalar bit for
// bit, its CLZ normalisations and register shifts those of the fixed-step versions they
// replaced (ported below as references), and the Jacobi rotation is the half angle.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/fixed_host.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"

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
  return v > fx::kRawMax ? fx::kRawMax : (v < fx::kRawMin ? fx::kRawMin : v);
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
  EXPECT_EQ((Q16::lowest() - Q16::one()).raw(), fx::kRawMin);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(Q16::lowest().raw(), -(std::int32_t{1} << 29));  // SSAT #30's range
  EXPECT_EQ((Q16::lowest() + Q16::epsilon() - Q16::epsilon()).raw(), fx::kRawMin);
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ((-Q16::max()).raw(), -fx::kRawMax);  // negation exact within the range
  EXPECT_EQ(fx::abs(-Q16::max()).raw(), fx::kRawMax);
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ((-Q16::lowest()).raw(), fx::kRawMax);  // the one negation beyond the range
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(fx::abs(Q16::lowest()).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
}

TEST_F(FixedTest, MultiplyOverflowSaturatesWithTheRightSign) {
  const auto x = Q16::from_int(100);  // 100 * 100 = 1e4 > 2^13 = range of Q16
  EXPECT_EQ((x * x).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ((x * -x).raw(), fx::kRawMin);
  EXPECT_TRUE(fx::overflowed());
}

TEST_F(FixedTest, FromIntAndFromDoubleSaturate) {
  EXPECT_EQ(Q16::from_int(3).raw(), 3 << 16);
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ(Q16::from_int(1 << 14).raw(), fx::kRawMax);
  EXPECT_TRUE(fx::overflowed());
  fx::clear_overflow();
  EXPECT_EQ(fx::from_double<16>(-1e9).raw(), fx::kRawMin);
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

// ------------------------------------------------- the scalar layer (scalar_ops_fixed.hpp)
namespace la = mpic::linalg;
namespace lad = mpic::linalg::detail;

/// Random int64 values of every magnitude and sign, with the edges of the Q range.
std::vector<std::int64_t> wide_values(std::uint64_t seed) {
  std::vector<std::int64_t> vs = {0, 1, -1, fx::kRawMax, -fx::kRawMax, fx::kRawMax + 1,
                                  -fx::kRawMax - 1, std::int64_t{fx::kRawMin} - 1,
                                  std::numeric_limits<std::int64_t>::max(),
                                  std::numeric_limits<std::int64_t>::min() + 1,
                                  std::int64_t{1} << 32, -(std::int64_t{1} << 32),
                                  (std::int64_t{1} << 32) + 5, -(std::int64_t{1} << 32) - 5};
  std::mt19937_64 rng(seed);
  for (int i = 0; i < 200000; ++i) {
    const auto mag = static_cast<std::int64_t>(rng() >> (1 + rng() % 63));
    vs.push_back((rng() & 1) ? -mag : mag);
  }
  return vs;
}

TEST_F(FixedTest, ScalarLayerSaturationsAreTheScalarsBitForBit) {
  for (const std::int64_t v : wide_values(5)) {
    fx::clear_overflow();
    const std::int32_t want = fx::saturate(v);
    const bool want_flag = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(lad::saturate_wide(v), want) << v;
    ASSERT_EQ(fx::overflowed(), want_flag) << v;
    if (v >= std::numeric_limits<std::int32_t>::min() && v <= std::numeric_limits<std::int32_t>::max()) {
      fx::clear_overflow();
      ASSERT_EQ(lad::saturate_narrow(static_cast<std::int32_t>(v)), want) << v;
      ASSERT_EQ(fx::overflowed(), want_flag) << v;
    }
  }
  fx::clear_overflow();
  EXPECT_EQ(lad::saturate_narrow(std::numeric_limits<std::int32_t>::min()), fx::kRawMin);
  EXPECT_TRUE(fx::overflowed());
}

TEST_F(FixedTest, ScalarLayerSsatSaturationsAreTheScalarsBitForBit) {
  // The ARM form (one SSAT #30, __ARM_FEATURE_SAT) with the instruction's clamp and Q bit
  // emulated: the same algorithm as the target runs, against fx::saturate (the target's
  // outputs are also compared with the host's by target.<preset>.bit_exact).
  for (const std::int64_t v : wide_values(10)) {
    fx::clear_overflow();
    const std::int32_t want = fx::saturate(v);
    const bool want_flag = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(lad::saturate_wide_by(v, lad::ssat30_portable), want) << v;
    ASSERT_EQ(fx::overflowed(), want_flag) << v;
  }
  for (const std::int64_t v : {std::int64_t{std::numeric_limits<std::int32_t>::min()},
                               std::int64_t{std::numeric_limits<std::int32_t>::max()},
                               -(std::int64_t{1} << 29), std::int64_t{1} << 29,
                               -(std::int64_t{1} << 29) + 1, (std::int64_t{1} << 29) - 1}) {
    fx::clear_overflow();
    const std::int32_t want = fx::saturate(v);
    const bool want_flag = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(lad::saturate_narrow_by(static_cast<std::int32_t>(v), lad::ssat30_portable), want) << v;
    ASSERT_EQ(fx::overflowed(), want_flag) << v;
  }
}

TEST_F(FixedTest, ScalarLayerProductsSumsQuotientsAndRootsAreTheScalars) {
  using Q19 = fx::Fixed<19>;
  using Q22 = fx::Fixed<22>;
  using Q25 = fx::Fixed<25>;
  using Q28 = fx::Fixed<28>;
  std::mt19937_64 rng(6);
  const auto raw = [&rng](int shift) {
    const auto v = static_cast<std::int32_t>(rng() >> 35) >> (shift % 29);  // < 2^29 >> k
    return (rng() & 1) ? -v : v;
  };
  for (int i = 0; i < 100000; ++i) {
    const Q25 a = Q25::from_raw(raw(i));
    const Q19 b = Q19::from_raw(raw(i / 3));
    const Q22 c = Q22::from_raw(raw(i / 7));
    const Q22 d = Q22::from_raw(raw(i / 5));
    fx::clear_overflow();
    const auto want_mul = fx::mul<28>(a, b);
    const bool flag_mul = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(la::multiply<Q28>(a, b).raw(), want_mul.raw());
    ASSERT_EQ(fx::overflowed(), flag_mul);
    // A sum of three products rounded into a coarser format.
    la::Dot<Q25, Q19> dot{};
    fx::Accumulator<44> acc{};
    for (int k = 0; k < 3; ++k) {
      const Q25 x = Q25::from_raw(raw(i + k));
      const Q19 y = Q19::from_raw(raw(i + 2 * k));
      dot.mac(x, y);
      acc.mac(x, y);
    }
    fx::clear_overflow();
    const auto want_sum = acc.result<22>();
    const bool flag_sum = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(dot.result<Q22>().raw(), want_sum.raw());
    ASSERT_EQ(fx::overflowed(), flag_sum);
    // The quotient is Fixed's operator/ (div_q, then saturation), flag included.
    fx::clear_overflow();
    const auto want_div = c / d;
    const bool flag_div = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(la::divide<Q22>(c, d).raw(), want_div.raw()) << c.raw() << " / " << d.raw();
    ASSERT_EQ(fx::overflowed(), flag_div);
    // sqrt of an exact sum: round(sqrt(sum)) saturated to kRawMax (reference: exact integer).
    la::Dot<Q22, Q22> sq{};
    sq.mac(c, c);
    sq.mac(d, d);
    const auto sum = static_cast<std::uint64_t>(std::int64_t{c.raw()} * c.raw() +
                                                std::int64_t{d.raw()} * d.raw());
    std::uint64_t r = static_cast<std::uint64_t>(std::sqrt(static_cast<long double>(sum)));
    while (r * r > sum) --r;
    while ((r + 1) * (r + 1) <= sum) ++r;
    r += (sum - r * r > r) ? 1 : 0;
    fx::clear_overflow();
    ASSERT_EQ(sq.sqrt_result<Q22>().raw(), static_cast<std::int64_t>(ref_sat(static_cast<std::int64_t>(r))));
    ASSERT_EQ(fx::overflowed(), r > static_cast<std::uint64_t>(fx::kRawMax));
  }
}

/// Runs check.template operator()<S>() for S = 0..63.
template <typename Check, int... S>
void for_each_shift(Check& check, std::integer_sequence<int, S...>) {
  (check.template operator()<S>(), ...);
}

/// The checks of ScalarLayerShiftSaturationsAreTheScalarsBitForBit for one shift S.
struct ShiftCheck {
  const std::vector<std::int64_t>& vs;
  template <int S>
  void operator()() const {
    for (std::size_t i = 0; i < vs.size(); i += (S % 7 == 0 ? 1 : 13)) {
      const std::int64_t w = vs[i];
      fx::clear_overflow();
      const std::int32_t want = fx::saturate(w >> S);
      const bool want_flag = fx::overflowed();
      fx::clear_overflow();
      ASSERT_EQ(fx::detail::saturate_shift_right_by<S>(w, fx::detail::PortableSsat{}), want) << w << " >> " << S;
      ASSERT_EQ(fx::overflowed(), want_flag) << w << " >> " << S;
      fx::clear_overflow();
      ASSERT_EQ(fx::detail::saturate_shift_right<S>(w), want) << w << " >> " << S;
      ASSERT_EQ(fx::overflowed(), want_flag) << w << " >> " << S;
      // Rounded: |v| < 2^62 keeps v + 2^(S-1) exact.
      const std::int64_t v = w / 2;
      fx::clear_overflow();
      const std::int32_t want_r = fx::saturate(fx::round_shift(v, S));
      const bool want_r_flag = fx::overflowed();
      fx::clear_overflow();
      ASSERT_EQ(fx::detail::round_saturate_shift<S>(v), want_r) << v << " >> " << S;
      ASSERT_EQ(fx::overflowed(), want_r_flag) << v << " >> " << S;
    }
    // The edges of the high-word clamp: w = (+-2^(S-2) + d) 2^32 + l for small d.
    if constexpr (S >= 3 && S <= 31) {
      for (const std::int64_t hi : {(std::int64_t{1} << (S - 2)), -(std::int64_t{1} << (S - 2)),
                                    (std::int64_t{1} << (S - 3)), -(std::int64_t{1} << (S - 3))}) {
        for (std::int64_t d = -2; d <= 2; ++d) {
          for (const std::uint32_t l : {0u, 1u, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFFu}) {
            const std::int64_t w = static_cast<std::int64_t>(
                (static_cast<std::uint64_t>(hi + d) << 32) | l);
            fx::clear_overflow();
            const std::int32_t want = fx::saturate(w >> S);
            const bool want_flag = fx::overflowed();
            fx::clear_overflow();
            ASSERT_EQ(fx::detail::saturate_shift_right_by<S>(w, fx::detail::PortableSsat{}), want) << w;
            ASSERT_EQ(fx::overflowed(), want_flag) << w;
          }
        }
      }
    }
  }
};

TEST_F(FixedTest, ScalarLayerShiftSaturationsAreTheScalarsBitForBit) {
  // saturate(w >> S) by the high-word clamp (SSAT #(S-1), emulated: the target's algorithm)
  // and by the build's form, and the rounded version, against fx::saturate / fx::round_shift,
  // flag included, for every shift S = 0..63 and values of every magnitude.
  const std::vector<std::int64_t> vs = wide_values(11);
  ShiftCheck check{vs};
  for_each_shift(check, std::make_integer_sequence<int, 64>{});
}

TEST_F(FixedTest, SsatPortableIsTheSignedClamp) {
  for (const std::int64_t v : wide_values(12)) {
    const auto x = static_cast<std::int32_t>(v >> 20);
    const auto clamp = [x](int n) {
      const std::int64_t hi = (std::int64_t{1} << (n - 1)) - 1;
      return static_cast<std::int32_t>(x > hi ? hi : (x < -hi - 1 ? -hi - 1 : x));
    };
    ASSERT_EQ(fx::detail::ssat_portable<1>(x), clamp(1));
    ASSERT_EQ(fx::detail::ssat_portable<11>(x), clamp(11));
    ASSERT_EQ(fx::detail::ssat_portable<30>(x), clamp(30));
    ASSERT_EQ(fx::detail::ssat_portable<31>(x), clamp(31));
    ASSERT_EQ(fx::detail::ssat<17>(x), clamp(17));
  }
}

TEST_F(FixedTest, FixedOperationsAreTheGenericSaturationBitForBit) {
  // operator+, -, *, from<G> and mul<Fo> by the SSAT forms against fx::saturate of the exact
  // values (fx::rescale), flag included, at the edges and at random.
  std::mt19937_64 rng(13);
  std::vector<std::int32_t> raws = {0, 1, -1, fx::kRawMax, -fx::kRawMax, fx::kRawMax - 1, -fx::kRawMax + 1,
                                    1 << 28, -(1 << 28), (1 << 28) - 1, -(1 << 28) + 1};
  for (int i = 0; i < 20000; ++i) {
    const auto v = static_cast<std::int32_t>(rng() >> 35) >> (rng() % 29);
    raws.push_back((rng() & 1) ? -v : v);
  }
  int line = 0;
  // op() against want(), the generic form (fx::saturate or fx::rescale), value and flag.
  const auto expect_same = [&line](auto op, auto want) {
    SCOPED_TRACE(line++);
    fx::clear_overflow();
    const std::int32_t want_raw = want();
    const bool want_flag = fx::overflowed();
    fx::clear_overflow();
    ASSERT_EQ(op(), want_raw);
    ASSERT_EQ(fx::overflowed(), want_flag);
  };
  for (std::size_t i = 0; i < raws.size(); ++i) {
    const Q24 a = Q24::from_raw_unchecked(raws[i]);
    const Q24 b = Q24::from_raw_unchecked(raws[(i * 7 + 3) % raws.size()]);
    line = 0;
    SCOPED_TRACE(::testing::Message() << a.raw() << ", " << b.raw());
    expect_same([&] { return (a + b).raw(); },
                [&] { return fx::saturate(std::int64_t{a.raw()} + b.raw()); });
    expect_same([&] { return (a - b).raw(); },
                [&] { return fx::saturate(std::int64_t{a.raw()} - b.raw()); });
    expect_same([&] { return (a * b).raw(); },
                [&] { return fx::saturate(fx::round_shift(std::int64_t{a.raw()} * b.raw(), 24)); });
    using Q2 = fx::Fixed<2>;  // the narrow shifts (S < 3) of round_saturate_shift
    expect_same([&] { return (Q2::from_raw_unchecked(a.raw()) * Q2::from_raw_unchecked(b.raw())).raw(); },
                [&] { return fx::saturate(fx::round_shift(std::int64_t{a.raw()} * b.raw(), 2)); });
    using Q0 = fx::Fixed<0>;  // S = 0
    expect_same([&] { return (Q0::from_raw_unchecked(a.raw() >> 14) * Q0::from_raw_unchecked(b.raw() >> 14)).raw(); },
                [&] { return fx::saturate(std::int64_t{a.raw() >> 14} * (b.raw() >> 14)); });
    expect_same([&] { return fx::Fixed<27>::from(a).raw(); },
                [&] { return fx::rescale(a.raw(), 24, 27); });
    expect_same([&] { return fx::Fixed<29>::from(fx::Fixed<0>::from_raw_unchecked(a.raw())).raw(); },
                [&] { return fx::rescale(a.raw(), 0, 29); });
    expect_same([&] { return fx::Fixed<25>::from(fx::Fixed<24>::from_raw_unchecked(a.raw())).raw(); },
                [&] { return fx::rescale(a.raw(), 24, 25); });
    expect_same([&] { return fx::Fixed<16>::from(a).raw(); },
                [&] { return fx::rescale(a.raw(), 24, 16); });
    expect_same([&] { return fx::Fixed<0>::from(fx::Fixed<29>::from_raw_unchecked(a.raw())).raw(); },
                [&] { return fx::rescale(a.raw(), 29, 0); });
    expect_same([&] { return fx::mul<20>(a, fx::Fixed<27>::from_raw_unchecked(b.raw())).raw(); },
                [&] { return fx::rescale(std::int64_t{a.raw()} * b.raw(), 51, 20); });
    expect_same([&] { return fx::mul<29>(fx::Fixed<1>::from_raw_unchecked(a.raw()), fx::Fixed<1>::from_raw_unchecked(b.raw())).raw(); },
                [&] { return fx::rescale(std::int64_t{a.raw()} * b.raw(), 2, 29); });
    if (HasFatalFailure()) return;
  }
}

TEST_F(FixedTest, AccumulatorMsubIsTheExactDifference) {
  std::mt19937_64 rng(14);
  for (int i = 0; i < 20000; ++i) {
    fx::Accumulator<49> acc{};
    i128 want = 0;
    for (int k = 0; k < fx::kMaxDotTerms; ++k) {
      const auto x = static_cast<std::int32_t>(static_cast<std::int64_t>(rng() % (2 * std::uint64_t{fx::kRawMax} + 1)) - fx::kRawMax);
      const auto y = static_cast<std::int32_t>(static_cast<std::int64_t>(rng() % (2 * std::uint64_t{fx::kRawMax} + 1)) - fx::kRawMax);
      const auto a = Q24::from_raw_unchecked(i % 3 == 0 ? fx::kRawMax : x);
      const auto b = fx::Fixed<25>::from_raw_unchecked(i % 3 == 0 ? -fx::kRawMax : y);
      if ((k & 1) != 0) {
        acc.mac(a, b);
        want += static_cast<i128>(a.raw()) * b.raw();
      } else {
        acc.msub(a, b);
        want -= static_cast<i128>(a.raw()) * b.raw();
      }
    }
    ASSERT_EQ(static_cast<i128>(acc.raw), want);
  }
}

TEST_F(FixedTest, DotAddAndSubJoinTheSumExactly) {
  // raw_in_format from its two words: x 2^d exactly, for d = 0, 1, 20, 29 and both signs.
  std::mt19937_64 rng(16);
  for (int i = 0; i < 20000; ++i) {
    const auto v = static_cast<std::int32_t>(rng() % (2 * std::uint64_t{fx::kRawMax} + 1)) - fx::kRawMax;
    const std::int32_t x = i == 0 ? fx::kRawMax : (i == 1 ? -fx::kRawMax : v);
    const std::int64_t base = static_cast<std::int64_t>(rng() >> 8) - (std::int64_t{1} << 55);
    la::Dot<fx::Fixed<20>, fx::Fixed<20>> d40{};
    d40.acc.raw = base;
    d40.add(fx::Fixed<11>::from_raw_unchecked(x));  // d = 29
    ASSERT_EQ(d40.acc.raw, base + std::int64_t{x} * (std::int64_t{1} << 29)) << x;
    d40.sub(fx::Fixed<20>::from_raw_unchecked(x));  // d = 20
    ASSERT_EQ(d40.acc.raw, base + std::int64_t{x} * (std::int64_t{1} << 29) - std::int64_t{x} * (std::int64_t{1} << 20)) << x;
    la::Dot<fx::Fixed<10>, fx::Fixed<11>> d21{};
    d21.acc.raw = base;
    d21.add(fx::Fixed<20>::from_raw_unchecked(x));  // d = 1
    d21.add(fx::Fixed<21>::from_raw_unchecked(x));  // d = 0
    ASSERT_EQ(d21.acc.raw, base + 3 * std::int64_t{x}) << x;
    ASSERT_EQ(d21.greater(fx::Fixed<0>::from_raw_unchecked(x >> 9)), d21.acc.raw > std::int64_t{x >> 9} * (std::int64_t{1} << 21));
  }
}

TEST_F(FixedTest, ScaledResultIsTheExactProductRoundedOnce) {
  // Dot::scaled_result (the signed split of the sum, SMULL + SMLAL) against round(s f / 2^k)
  // computed exactly in 128 bits (ties towards +infinity for every sign), saturated, flag
  // included: sums of every magnitude up to kMaxDotTerms full-scale products, both signs of
  // the factor, the word edges of the sum's low word.
  using Q22 = fx::Fixed<22>;
  using Q23 = fx::Fixed<23>;
  std::mt19937_64 rng(15);
  const std::int64_t kSumMax = std::int64_t{fx::kMaxDotTerms} * fx::kRawMax * fx::kRawMax;
  std::vector<std::int64_t> sums = {0, 1, -1, kSumMax, -kSumMax, std::int64_t{1} << 32, -(std::int64_t{1} << 32),
                                    (std::int64_t{1} << 32) - 1, -(std::int64_t{1} << 32) + 1,
                                    (std::int64_t{1} << 31), -(std::int64_t{1} << 31),
                                    (std::int64_t{1} << 31) - 1, -(std::int64_t{1} << 31) - 1};
  for (int i = 0; i < 200000; ++i) {
    const auto mag = static_cast<std::int64_t>((rng() >> 1) % static_cast<std::uint64_t>(kSumMax)) >> (rng() % 63);
    sums.push_back((rng() & 1) ? -mag : mag);
  }
  std::size_t n = 0;
  for (const std::int64_t s : sums) {
    const auto fmag = static_cast<std::int32_t>(rng() % (std::uint64_t{fx::kRawMax} + 1)) >> (rng() % 29);
    const std::int32_t f = (n++ % 2) ? -fmag : fmag;
    const auto check = [&](auto dot, auto factor, auto out, int shift) {
      dot.acc.raw = s;
      fx::clear_overflow();
      const auto got = dot.template scaled_result<decltype(out)>(factor).raw();
      const bool flag = fx::overflowed();
      const std::int64_t exact = ref_round_shift(static_cast<i128>(s) * f, shift);  // < 2^60
      ASSERT_EQ(got, ref_sat(exact)) << s << " * " << f;
      ASSERT_EQ(flag, exact != ref_sat(exact)) << s << " * " << f;
    };
    // forward_substitute's formats: (Q22 x Q23 sum) x Q22 factor -> Q23 (k = 44).
    check(la::Dot<Q22, Q23>{}, Q22::from_raw_unchecked(f), Q23{}, 45 + 22 - 23);
    // the extremes k = 33 and k = 63.
    check(la::Dot<fx::Fixed<20>, fx::Fixed<20>>{}, fx::Fixed<13>::from_raw_unchecked(f), fx::Fixed<20>{}, 33);
    check(la::Dot<fx::Fixed<25>, fx::Fixed<25>>{}, fx::Fixed<20>::from_raw_unchecked(f), fx::Fixed<7>{}, 63);
    if (HasFatalFailure()) return;
  }
}

// The fixed-step versions that the CLZ normalisation and the register shifts replaced.
int reference_normalize_31(std::uint64_t& v) {
  int s = 0;
  for (const int k : {32, 16, 8, 4, 2, 1}) {
    if ((v >> (30 + k)) != 0) {
      v >>= k;
      s += k;
    }
  }
  for (const int k : {16, 8, 4, 2, 1}) {
    if (v != 0 && v < (std::uint64_t{1} << (31 - k))) {
      v <<= k;
      s -= k;
    }
  }
  return s;
}
std::int64_t reference_round_shift_right(std::int64_t v, int r) {
  const int pre = r > 0 ? r - 1 : 0;
  for (const int k : {32, 16, 8, 4, 2, 1}) {
    if ((pre & k) != 0) v >>= k;
  }
  return r > 0 ? (v + 1) >> 1 : v;
}

TEST_F(FixedTest, ScalarLayerNormalisationAndShiftsAreTheFixedStepVersions) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 200000; ++i) {
    std::uint64_t v = rng() >> (rng() % 64);
    if (i == 0) v = 0;
    std::uint64_t want = v;
    const int want_s = reference_normalize_31(want);
    std::uint64_t got = v;
    ASSERT_EQ(lad::normalize_31(got), want_s) << v;
    ASSERT_EQ(got, want) << v;
    const auto p = static_cast<std::int64_t>(rng() >> (4 + rng() % 60)) * ((rng() & 1) ? -1 : 1);
    const int r = static_cast<int>(rng() % 64);
    ASSERT_EQ(lad::round_shift_right_ct(p, r), reference_round_shift_right(p, r)) << p << " " << r;
    const std::int64_t small = static_cast<std::int32_t>(rng());
    const int l = static_cast<int>(rng() % 32);
    ASSERT_EQ(lad::shift_left_ct(small, l), small * (std::int64_t{1} << l)) << small << " " << l;
  }
}

/// The division-based Reciprocal<Dot>::of / times that intmath::reciprocal and the register
/// shifts replaced, for a sum in Q(kDenFrac): the same outputs and flags are required.
template <int kDenFrac, int Fo, int Fx>
std::int32_t reference_reciprocal_times(std::int64_t den, std::int32_t x, bool& overflow) {
  std::uint64_t d = static_cast<std::uint64_t>(den < 0 ? -den : den);
  const int s = reference_normalize_31(d);
  const std::int32_t m = mpic::fx::intmath::div_q(std::int32_t{1} << 30, static_cast<std::int32_t>(d), 30, overflow);
  constexpr int kExp = Fo + kDenFrac - Fx - 60;
  const std::int64_t p = std::int64_t{x} * m;
  const std::int64_t signed_p = den < 0 ? -p : p;
  const int right = s - kExp;
  std::int64_t v = 0;
  if (right >= 0) {
    v = reference_round_shift_right(signed_p, right);
  } else {
    constexpr std::int64_t kClamp = std::int64_t{1} << 31;
    const std::int64_t c = signed_p > kClamp ? kClamp : (signed_p < -kClamp ? -kClamp : signed_p);
    v = c * (std::int64_t{1} << (-right > 31 ? 31 : -right));
  }
  const std::int32_t out = fx::saturate(v);
  overflow = overflow || v > fx::kRawMax || v < -fx::kRawMax;
  return out;
}

TEST_F(FixedTest, ScalarLayerReciprocalIsTheDivisionBasedOneBitForBit) {
  // The formats of sym_inverse3 (det in Q51, cofactors Q25, Lambda Q18) and sym_inverse2
  // (Q52, Q26, Q18); determinants of every magnitude and sign, and 0.
  using Q18 = fx::Fixed<18>;
  using Q25 = fx::Fixed<25>;
  using Q26 = fx::Fixed<26>;
  std::mt19937_64 rng(8);
  for (int i = 0; i < 100000; ++i) {
    const auto mag = static_cast<std::int64_t>(rng() >> (1 + rng() % 63));
    const std::int64_t den = i == 0 ? 0 : ((rng() & 1) ? -mag : mag);
    const auto xr = static_cast<std::int32_t>(static_cast<std::int32_t>(rng() >> 35) >> (rng() % 29));
    {
      la::Dot<Q26, Q25> det{};
      det.acc.raw = den;
      fx::clear_overflow();
      const auto got = la::reciprocal(det).times<Q18>(Q25::from_raw(xr));
      const bool got_flag = fx::overflowed();
      bool want_flag = false;
      const std::int32_t want = reference_reciprocal_times<51, 18, 25>(den, xr, want_flag);
      ASSERT_EQ(got.raw(), want) << den << " " << xr;
      ASSERT_EQ(got_flag, want_flag) << den << " " << xr;
    }
    {
      la::Dot<Q26, Q26> det{};
      det.acc.raw = den;
      fx::clear_overflow();
      const auto got = la::reciprocal(det).times<Q18>(Q26::from_raw(xr));
      const bool got_flag = fx::overflowed();
      bool want_flag = false;
      const std::int32_t want = reference_reciprocal_times<52, 18, 26>(den, xr, want_flag);
      ASSERT_EQ(got.raw(), want) << den << " " << xr;
      ASSERT_EQ(got_flag, want_flag) << den << " " << xr;
    }
  }
}

TEST_F(FixedTest, ScalarLayerRotationIsTheHalfAngleAndRoundsOnce) {
  // theta = 1/2 atan2(2 gamma sgn(beta - alpha), |beta - alpha|) from sums of random columns;
  // the rotated pair rounded once and saturated.
  using Q25 = fx::Fixed<25>;
  constexpr long double kQ30 = 1073741824.0L;
  std::mt19937_64 rng(9);
  long double worst = 0.0L;
  for (int i = 0; i < 20000; ++i) {
    la::Dot<Q25, Q25> alpha{}, beta{}, gamma{};
    const int rows = 2 + static_cast<int>(rng() % 8);
    const int shrink = static_cast<int>(rng() % 20);
    for (int r = 0; r < rows; ++r) {
      const auto p = Q25::from_raw((static_cast<std::int32_t>(rng() >> 35) - (1 << 28)) >> shrink);
      const auto q = Q25::from_raw(static_cast<std::int32_t>(rng() >> 35) - (1 << 28));
      alpha.mac(p, p);
      beta.mac(q, q);
      gamma.mac(p, q);
    }
    if (i % 10 == 0) gamma = la::Dot<Q25, Q25>{};  // already orthogonal: no rotation
    const auto rot = la::Rotation<Q25>::from_sums(alpha, beta, gamma);
    const long double diff = static_cast<long double>(beta.acc.raw) - static_cast<long double>(alpha.acc.raw);
    const long double y = 2.0L * static_cast<long double>(gamma.acc.raw) * (diff < 0 ? -1.0L : 1.0L);
    const long double theta = (y == 0.0L) ? 0.0L : 0.5L * std::atan2(y, std::fabs(diff));
    worst = std::fmax(worst, std::fabs(rot.c_q30 - std::cos(theta) * kQ30));
    worst = std::fmax(worst, std::fabs(rot.s_q30 - std::sin(theta) * kQ30));
    if (gamma.acc.raw == 0) {
      ASSERT_EQ(rot.c_q30, std::int32_t{1} << 30);
      ASSERT_EQ(rot.s_q30, 0);
    }
    // apply: round((c x - s y) / 2^30), round((s x + c y) / 2^30), saturated to kRawMax.
    const std::int32_t xr = static_cast<std::int32_t>(rng() >> 34) - fx::kRawMax;
    const std::int32_t yr = static_cast<std::int32_t>(rng() >> 34) - fx::kRawMax;
    Q25 xa = Q25::from_raw(xr);
    Q25 ya = Q25::from_raw(yr);
    fx::clear_overflow();
    rot.apply(xa, ya);
    const bool flag = fx::overflowed();
    const std::int64_t xw = fx::round_shift(std::int64_t{rot.c_q30} * xr - std::int64_t{rot.s_q30} * yr, 30);
    const std::int64_t yw = fx::round_shift(std::int64_t{rot.s_q30} * xr + std::int64_t{rot.c_q30} * yr, 30);
    ASSERT_EQ(xa.raw(), ref_sat(xw));
    ASSERT_EQ(ya.raw(), ref_sat(yw));
    ASSERT_EQ(flag, xw != ref_sat(xw) || yw != ref_sat(yw));
  }
  std::printf("[fixed] Rotation<Q25>::from_sums: max |c, s - cos, sin theta| = %.3Lf LSB of Q1.30\n", worst);
  EXPECT_LE(worst, 1.5L);
}

}  // namespace
