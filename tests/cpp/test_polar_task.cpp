// Tests of mpic/model/polar_task.hpp: polar task coordinates (phi, r) of a point about a
// centre, with Jacobian and J̇q̇, in the double, float and fixed-point builds against the
// float64 reference (tools/mpic_ref/tasks.py, polar_map), whose vectors
// tools/gen_golden_polar.py writes into the build tree at build time.
#include "mpic/model/polar_task.hpp"

#include <gtest/gtest.h>

#include "golden_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "mpic/fixed/fixed_host.hpp"

namespace {

using mpic::test::split_csv_line;
using mpic::test::with_joint_count;
using mpic::test::to_scalar;
using mpic::test::to_real;

namespace mm = mpic::model;
namespace fx = mpic::fx;

constexpr int kMaxN = mm::kMaxJoints;
constexpr int kDim = mm::kPolarDim;
constexpr int kNumCols = 3 + 3 * kMaxN + 4 + kDim * kMaxN + kDim;
constexpr int kMinGoldenCases = 5 * 60;  // 60 cases per joint count N = 2..6
constexpr double kPi = 3.14159265358979323846;

struct GoldenCase {
  int n, k;                  // joints, the point's link (1..n)
  double s_m;                // the point's distance from joint k [m]
  double length_m[kMaxN];    // link lengths [m]
  double q_rad[kMaxN];       // joint angles [rad]
  double qd_radps[kMaxN];    // joint velocities [rad/s]
  double center_m[2];        // polar centre (x, y) [m]
  double pose[kDim];         // phi [rad], r [m]
  double jac[kDim][kMaxN];   // rows phi [rad/rad], r [m/rad]
  double jdot_qdot[kDim];    // phi [rad/s^2], r [m/s^2]
  int line;
};


std::vector<std::string> expected_header() {
  std::vector<std::string> h = {"n", "k", "s_m"};
  auto per_joint = [&h](const std::string& name) {
    for (int j = 1; j <= kMaxN; ++j) h.push_back(name + "_" + std::to_string(j));
  };
  per_joint("length_m");
  per_joint("q_rad");
  per_joint("qd_radps");
  h.insert(h.end(), {"center_x_m", "center_y_m", "phi_rad", "r_m"});
  per_joint("jac_phi");
  per_joint("jac_r");
  h.insert(h.end(), {"jdqd_phi_radps2", "jdqd_r_mps2"});
  return h;
}

const std::vector<GoldenCase>& golden_cases() {
  static const std::vector<GoldenCase> cases = [] {
    std::vector<GoldenCase> out;
    std::ifstream in(MPIC_GOLDEN_POLAR_CSV);
    if (!in) {
      ADD_FAILURE() << "cannot open golden file " << MPIC_GOLDEN_POLAR_CSV;
      return out;
    }
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(split_csv_line(line), expected_header()) << "golden CSV layout changed";
    for (int line_no = 2; std::getline(in, line); ++line_no) {
      const auto f = split_csv_line(line);
      if (static_cast<int>(f.size()) != kNumCols) {
        ADD_FAILURE() << "line " << line_no << ": " << f.size() << " fields, want " << kNumCols;
        continue;
      }
      std::vector<double> v;
      for (const auto& field : f) {
        char* end = nullptr;
        v.push_back(std::strtod(field.c_str(), &end));
        if (end == field.c_str() || *end != '\0') ADD_FAILURE() << "line " << line_no << ": " << field;
      }
      GoldenCase c{};
      c.line = line_no;
      auto it = v.cbegin();
      c.n = static_cast<int>(*it++);
      c.k = static_cast<int>(*it++);
      c.s_m = *it++;
      for (double* arr : {c.length_m, c.q_rad, c.qd_radps})
        for (int j = 0; j < kMaxN; ++j) arr[j] = *it++;
      for (double& x : c.center_m) x = *it++;
      for (double& x : c.pose) x = *it++;
      for (auto& row : c.jac)
        for (double& x : row) x = *it++;
      for (double& x : c.jdot_qdot) x = *it++;
      out.push_back(c);
    }
    return out;
  }();
  return cases;
}



/// Pooled SNR and the largest error of one quantity.
struct ErrorStats {
  double signal_sq = 0.0, error_sq = 0.0, max_abs = 0.0;
  void add(double ref, double err) {
    signal_sq += ref * ref;
    error_sq += err * err;
    max_abs = std::max(max_abs, std::abs(err));
  }
  double snr_db() const {
    return error_sq == 0.0 ? std::numeric_limits<double>::infinity()
                           : 10.0 * std::log10(signal_sq / error_sq);
  }
};

/// An angle difference wrapped to (-pi, pi] [rad] (phi = -pi and +pi are the same angle).
double wrapped(double d_rad) { return std::remainder(d_rad, 2.0 * kPi); }

struct PolarStats {
  ErrorStats phi, r, jac, jdqd;
  int near_centre = 0;
};

constexpr double kMinRadiusM = 0.05;  // below the file's 0.3 m: no case is near the centre

template <typename Scalar>
PolarStats run_golden() {
  using Types = mm::ModelTypes<Scalar>;
  PolarStats st;
  const auto& cases = golden_cases();
  EXPECT_GE(static_cast<int>(cases.size()), kMinGoldenCases);
  for (const auto& c : cases) {
    with_joint_count(c.n, [&](auto n_const) {
      constexpr int N = decltype(n_const)::value;
      mm::ArmParams<Scalar, N> arm{};
      mm::Vec<Scalar, N> q{};
      mm::Vec<typename Types::rate_type, N> qd{};
      for (int j = 0; j < N; ++j) {
        arm.length_m[j] = to_scalar<Scalar>(c.length_m[j]);
        q(j) = to_scalar<Scalar>(c.q_rad[j]);
        qd(j) = to_scalar<typename Types::rate_type>(c.qd_radps[j]);
      }
      const mm::LinkPoint<Scalar> point{c.k, to_scalar<Scalar>(c.s_m)};
      const auto cart = mm::point_kinematics(arm, q, qd, point);
      const auto pol = mm::polar_kinematics(cart, qd, to_scalar<Scalar>(c.center_m[0]),
                                            to_scalar<Scalar>(c.center_m[1]),
                                            to_scalar<Scalar>(kMinRadiusM));
      st.near_centre += pol.near_centre ? 1 : 0;
      st.phi.add(c.pose[mm::kPolarPhi], wrapped(to_real(pol.pose(mm::kPolarPhi)) - c.pose[mm::kPolarPhi]));
      st.r.add(c.pose[mm::kPolarR], to_real(pol.pose(mm::kPolarR)) - c.pose[mm::kPolarR]);
      for (int a = 0; a < kDim; ++a) {
        for (int j = 0; j < N; ++j) st.jac.add(c.jac[a][j], to_real(pol.jacobian(a, j)) - c.jac[a][j]);
        st.jdqd.add(c.jdot_qdot[a], to_real(pol.jdot_qdot(a)) - c.jdot_qdot[a]);
      }
    });
  }
  return st;
}

void report(const char* build, const PolarStats& s) {
  std::cout << "[ kinematics ] polar " << build << ": SNR phi " << s.phi.snr_db() << " dB (max "
            << s.phi.max_abs << " rad), r " << s.r.snr_db() << " dB (max " << s.r.max_abs
            << " m), J " << s.jac.snr_db() << " dB (max " << s.jac.max_abs << "), Jdot qd "
            << s.jdqd.snr_db() << " dB (max " << s.jdqd.max_abs << ")\n";
}

// Bars: double within its rounding (>= 240 dB, ~1e-12 relative), float >= 100 dB (its SNR
// floor is ~140 dB; polar J̇q̇ divides by r twice), fixed point >= 100 dB (the bar for
// products and trigonometry).
constexpr double kDoubleBarDb = 240.0;
constexpr double kFloatBarDb = 100.0;
constexpr double kFixedBarDb = 100.0;

void expect_all_above(const PolarStats& s, double bar_db) {
  EXPECT_EQ(s.near_centre, 0);
  EXPECT_GE(s.phi.snr_db(), bar_db);
  EXPECT_GE(s.r.snr_db(), bar_db);
  EXPECT_GE(s.jac.snr_db(), bar_db);
  EXPECT_GE(s.jdqd.snr_db(), bar_db);
}

TEST(PolarTaskGolden, DoubleMatchesFloat64Reference) {
  const auto s = run_golden<double>();
  report("double", s);
  expect_all_above(s, kDoubleBarDb);
}

TEST(PolarTaskGolden, FloatMatchesFloat64Reference) {
  const auto s = run_golden<float>();
  report("float", s);
  expect_all_above(s, kFloatBarDb);
}

TEST(PolarTaskGolden, FixedSnrAbove100dB) {
  fx::clear_overflow();
  const auto s = run_golden<fx::Fixed<25>>();
  EXPECT_FALSE(fx::overflowed());
  report("fixed (Q25 pose/J, Q18 Jdot qd)", s);
  expect_all_above(s, kFixedBarDb);
}

TEST(PolarTask, AtTheCentreFlagsAndStaysFinite) {
  using S = fx::Fixed<25>;
  mm::ArmParams<double, 2> arm_d{{0.4, 0.3}};
  mm::ArmParams<S, 2> arm_f{{fx::from_double<25>(0.4), fx::from_double<25>(0.3)}};
  const mm::Vec<double, 2> q_d{{{0.5}, {-0.7}}};
  const mm::Vec<double, 2> qd_d{{{1.0}, {2.0}}};
  const mm::LinkPoint<double> tip_d{2, 0.3};
  const auto cart_d = mm::point_kinematics(arm_d, q_d, qd_d, tip_d);
  const auto pol_d = mm::polar_kinematics(cart_d, qd_d, cart_d.pose(mm::kAxisX),
                                          cart_d.pose(mm::kAxisY), kMinRadiusM);
  EXPECT_TRUE(pol_d.near_centre);
  for (int a = 0; a < kDim; ++a) {
    EXPECT_TRUE(std::isfinite(pol_d.jdot_qdot(a)));
    for (int j = 0; j < 2; ++j) EXPECT_TRUE(std::isfinite(pol_d.jacobian(a, j)));
  }
  mm::Vec<S, 2> q_f{};
  mm::Vec<mm::ModelTypes<S>::rate_type, 2> qd_f{};
  for (int j = 0; j < 2; ++j) {
    q_f(j) = fx::from_double<25>(q_d(j));
    qd_f(j) = fx::from_double<22>(qd_d(j));
  }
  const auto cart_f = mm::point_kinematics(arm_f, q_f, qd_f, mm::LinkPoint<S>{2, arm_f.length_m[1]});
  const auto pol_f = mm::polar_kinematics(cart_f, qd_f, cart_f.pose(mm::kAxisX),
                                          cart_f.pose(mm::kAxisY), fx::from_double<25>(kMinRadiusM));
  EXPECT_TRUE(pol_f.near_centre);
  fx::clear_overflow();
}

}  // namespace
