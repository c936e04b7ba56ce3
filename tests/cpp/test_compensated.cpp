// Tests of mpic/model/compensated.hpp (double-word arithmetic in float, the compensated pose
// and polar coordinates) and mpic/control/precise_deviation.hpp (the floating-point builds'
// task deviation), against long double references computed in the test itself (x86-64:
// 64-bit significand) from the configuration's double values.
#include "mpic/model/compensated.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <type_traits>

#include "mpic/control/precise_deviation.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace {

namespace mm = mpic::model;
namespace mc = mpic::model::compensated;
using mpic::linalg::Vec;
using LD = long double;

constexpr LD kPiL = 3.141592653589793238462643383279502884L;

LD as_ld(mc::Split<float> a) { return static_cast<LD>(a.hi) + static_cast<LD>(a.lo); }

LD wrap_ld(LD a) { return a - 2 * kPiL * std::nearbyint(a / (2 * kPiL)); }

TEST(Compensated, TwoSumAndTwoProductAreExact) {
  std::mt19937_64 g(7);
  std::uniform_real_distribution<float> mant(-1.0f, 1.0f);
  std::uniform_int_distribution<int> expo(-20, 20);
  for (int i = 0; i < 100000; ++i) {
    const float a = std::ldexp(mant(g), expo(g));
    const float b = std::ldexp(mant(g), expo(g));
    const mc::Split<float> s = mc::two_sum(a, b);
    const mc::Split<float> p = mc::two_prod(a, b);
    ASSERT_EQ(as_ld(s), static_cast<LD>(a) + static_cast<LD>(b)) << a << " + " << b;
    ASSERT_EQ(as_ld(p), static_cast<LD>(a) * static_cast<LD>(b)) << a << " * " << b;
    ASSERT_EQ(s.hi, a + b);  // the leading part is the rounded result
  }
}

TEST(Compensated, FromDoubleKeepsTheConfiguredValue) {
  for (double x : {0.4, 0.35, 0.45, 1e-3, 2.0 / 3.0, -3.0e-7, 6.283185307179586}) {
    const mc::Split<float> s = mc::from_double<float>(x);
    EXPECT_EQ(s.hi, static_cast<float>(x));
    EXPECT_NEAR(static_cast<double>(as_ld(s)), x, std::fabs(x) * 0x1p-46) << x;
  }
}

TEST(Compensated, SqrtAndWrap) {
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> u(1e-6, 4.0);
  std::uniform_real_distribution<double> ang(-20.0, 20.0);
  for (int i = 0; i < 10000; ++i) {
    const mc::Split<float> a = mc::from_double<float>(u(g));
    const LD root = std::sqrt(as_ld(a));
    ASSERT_NEAR(static_cast<double>(as_ld(mc::sqrt(a)) - root), 0.0, static_cast<double>(root) * 0x1p-44);
    const mc::Split<float> b = mc::from_double<float>(ang(g));
    const LD w = as_ld(mc::wrap_angle(b));
    ASSERT_LE(std::fabs(static_cast<double>(w)), 3.1415927);
    ASSERT_NEAR(static_cast<double>(w - wrap_ld(as_ld(b))), 0.0, 1e-12);
  }
}

// Link lengths of the test arms [m] (the configuration's doubles; 0.4 is Table I's).
constexpr double kLengths[6] = {0.4, 0.3, 0.35, 0.45, 0.25, 0.4};

template <int N>
void pose_errors(std::mt19937_64& g, double& max_c, double& sq_c, double& sq_f, int& count) {
  std::uniform_real_distribution<double> angle(-3.14159, 3.14159);
  std::uniform_real_distribution<double> frac(0.0, 1.0);
  mc::SplitArm<float, N> split_arm{};
  mm::ArmParams<float, N> float_arm{};
  for (int k = 0; k < N; ++k) {
    split_arm.length_m[k] = mc::from_double<float>(kLengths[k]);
    float_arm.length_m[k] = static_cast<float>(kLengths[k]);
  }
  for (int it = 0; it < 2000; ++it) {
    Vec<float, N> q{};
    for (int k = 0; k < N; ++k) q(k) = static_cast<float>(angle(g));
    const int link = 1 + static_cast<int>(g() % N);
    const double s_m = kLengths[link - 1] * frac(g);
    const mc::SplitPose<float> pc =
        mc::point_pose(split_arm, q, mc::SplitPoint<float>{link, mc::from_double<float>(s_m)});
    const auto pf = mm::point_pose(float_arm, q, mm::LinkPoint<float>{link, static_cast<float>(s_m)});
    LD x = 0, y = 0, phi = 0;
    for (int j = 0; j < link; ++j) {
      phi += static_cast<LD>(q(j));
      const LD lever = (j == link - 1) ? static_cast<LD>(s_m) : static_cast<LD>(kLengths[j]);
      x += lever * std::cos(phi);
      y += lever * std::sin(phi);
    }
    ASSERT_EQ(as_ld(pc.phi_rad), phi);  // the angle sum is exact
    const double ex = static_cast<double>(as_ld(pc.x_m) - x);
    const double ey = static_cast<double>(as_ld(pc.y_m) - y);
    const double fx = static_cast<double>(static_cast<LD>(pf(mm::kAxisX)) - x);
    const double fy = static_cast<double>(static_cast<LD>(pf(mm::kAxisY)) - y);
    max_c = std::fmax(max_c, std::fmax(std::fabs(ex), std::fabs(ey)));
    sq_c += ex * ex + ey * ey;
    sq_f += fx * fx + fy * fy;
    count += 2;
  }
}

TEST(Compensated, PointPoseAgainstLongDouble) {
  // 10,000 random postures of 2..6-link arms: what is left is the rounding of std::cos and
  // std::sin (measured: max 3.8e-8 m, rms 7.3e-9 m; the float model: rms 3.4e-8 m).
  std::mt19937_64 g(1);
  double max_c = 0, sq_c = 0, sq_f = 0;
  int count = 0;
  pose_errors<2>(g, max_c, sq_c, sq_f, count);
  pose_errors<3>(g, max_c, sq_c, sq_f, count);
  pose_errors<4>(g, max_c, sq_c, sq_f, count);
  pose_errors<5>(g, max_c, sq_c, sq_f, count);
  pose_errors<6>(g, max_c, sq_c, sq_f, count);
  const double rms_c = std::sqrt(sq_c / count);
  const double rms_f = std::sqrt(sq_f / count);
  EXPECT_LT(max_c, 6e-8);
  EXPECT_LT(rms_c, 1.2e-8);
  EXPECT_LT(rms_c, 0.3 * rms_f) << "compensated " << rms_c << " m, float " << rms_f << " m";
}

TEST(Compensated, PolarAgainstLongDouble) {
  // phi: the rounded atan2 (up to 2.5e-7 rad) corrected to the rounding of cos/sin (measured
  // max 4.2e-8 rad); r: one Newton step on the double-word r^2.
  std::mt19937_64 g(2);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  double max_phi = 0, max_r = 0;
  for (int i = 0; i < 20000; ++i) {
    const double dx = u(g), dy = u(g);
    if (std::hypot(dx, dy) < 1e-3) continue;
    const mc::Split<float> sx = mc::from_double<float>(dx), sy = mc::from_double<float>(dy);
    mc::Split<float> phi{}, r{};
    mc::polar(sx, sy, phi, r);
    const LD xl = as_ld(sx), yl = as_ld(sy);
    max_phi = std::fmax(max_phi, std::fabs(static_cast<double>(as_ld(phi) - std::atan2(yl, xl))));
    max_r = std::fmax(max_r, std::fabs(static_cast<double>(as_ld(r) - std::sqrt(xl * xl + yl * yl))));
  }
  EXPECT_LT(max_phi, 8e-8);
  EXPECT_LT(max_r, 1e-12);
  // The centre itself: finite (the controller's polar kinematics flag it near_centre).
  mc::Split<float> phi{}, r{};
  mc::polar(mc::exact(0.0f), mc::exact(0.0f), phi, r);
  EXPECT_EQ(mc::value(phi), 0.0f);
  EXPECT_EQ(mc::value(r), 0.0f);
}

// The circle of Fig. 10-12: the 3-link Table I arm, polar end-effector about (0.35, 0.45) m,
// (55) with r = 0.25 m, tf = 2 s, at 1 kHz.
mpic::control::PointConfig circle_point() {
  mpic::control::PointConfig pc{};
  pc.link = 3;
  pc.s_m = 0.4;
  pc.dim = 2;
  pc.coords = mpic::control::Coords::kPolar;
  pc.center_m[0] = 0.35;
  pc.center_m[1] = 0.45;
  pc.trajectory = mpic::control::TrajectoryKind::kPolarQuintic;
  pc.quintic_r_m = 0.25;
  pc.quintic_tf_s = 2.0;
  pc.quintic_phi0_rad = 0.0;
  return pc;
}

LD quintic_phi(LD t) {
  const LD s = std::fmin(std::fmax(t / 2.0L, 0.0L), 1.0L);
  return kPiL * (20 * s * s * s - 30 * s * s * s * s + 12 * s * s * s * s * s);
}

TEST(PreciseDeviation, CirclePolarDeviationAgainstLongDouble) {
  using PD = mpic::control::PreciseDeviation<float, 3, 2>;
  static_assert(PD::kEnabled, "floating point uses the compensated deviation");
  static_assert(!mpic::control::PreciseDeviation<mpic::fx::Fixed<25>, 3, 2>::kEnabled,
                "fixed point keeps its own");
  static_assert(std::is_empty_v<mpic::control::PreciseDeviation<mpic::fx::Fixed<25>, 3, 2>::Data>,
                "and holds nothing for it");
  mpic::control::Config cfg{};
  cfg.num_joints = 3;
  for (int k = 0; k < 3; ++k) cfg.length_m[k] = 0.4;
  cfg.rate_hz = 1000.0;
  PD::Arm arm{};
  PD::Point pt{};
  PD::configure_arm(cfg, arm);
  PD::configure_point(circle_point(), pt);
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> angle(-3.14159, 3.14159);
  std::uniform_real_distribution<double> time(-0.1, 2.2);
  // Errors along the circle's tangent (phi error times r) and radius [m] beyond the rounding
  // of the result.
  double max_tan = 0, max_r = 0, sq = 0;
  int count = 0;
  for (int i = 0; i < 20000; ++i) {
    Vec<float, 3> q{};
    for (int k = 0; k < 3; ++k) q(k) = static_cast<float>(angle(g));
    const float t = static_cast<float>(time(g));
    LD x = -0.35L, y = -0.45L, phi = 0;
    for (int j = 0; j < 3; ++j) {
      phi += static_cast<LD>(q(j));
      x += 0.4L * std::cos(phi);
      y += 0.4L * std::sin(phi);
    }
    const LD r = std::sqrt(x * x + y * y);
    if (r < 0.01L) continue;
    const LD phi_d0 = quintic_phi(t), phi_d1 = quintic_phi(static_cast<LD>(t) + 1e-3L);
    const LD phi_avg = phi_d0 + 0.5L * wrap_ld(phi_d1 - phi_d0);
    const LD dev_phi = wrap_ld(std::atan2(y, x) - phi_avg);
    const LD dev_r = r - 0.25L;
    float dev[3] = {};
    PD::deviation(arm, pt, q, t, dev);
    // Beyond the deviation's own rounding to float (half an ulp of it; up to 1.2e-7 rad for a
    // deviation of pi at these random postures).
    const auto beyond = [](float got, LD want) {
      const float w = static_cast<float>(want);
      const LD half_ulp = 0.5L * static_cast<LD>(std::nextafter(std::fabs(w), 1e30f) - std::fabs(w));
      return static_cast<double>(std::fmax(std::fabs(static_cast<LD>(got) - want) - half_ulp, 0.0L));
    };
    const double e_tan = beyond(dev[mm::kPolarPhi], dev_phi) * static_cast<double>(r);
    const double e_r = beyond(dev[mm::kPolarR], dev_r);
    max_tan = std::fmax(max_tan, std::fabs(e_tan));
    max_r = std::fmax(max_r, std::fabs(e_r));
    sq += e_tan * e_tan + e_r * e_r;
    count += 2;
    ASSERT_EQ(dev[2], 0.0f);
  }
  // Measured: 5.7e-8 m tangential, 3.1e-8 m radial at worst, 4.8e-9 m rms (the roundings of
  // cos/sin on the 1.2-m arm).
  EXPECT_LT(max_tan, 1e-7);
  EXPECT_LT(max_r, 6e-8);
  EXPECT_LT(std::sqrt(sq / count), 1e-8);
}

}  // namespace
