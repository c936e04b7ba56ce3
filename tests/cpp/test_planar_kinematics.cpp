// Tests of mpic/model/planar_kinematics.hpp.
//
// 1. Golden: float and double builds against the float64 reference (tools/mpic_ref/arm.py),
//    whose vectors tools/gen_golden_kinematics.py writes into the build tree at build time.
//    The fixed-point build (Fixed<25> angles, lengths and Jacobians; J̇q̇ in Q18) against the
//    same vectors: pooled SNR >= 100 dB per quantity.
// 2. Oracle: the analytic Jacobian and Jdot*qd against finite differences of point_pose,
//    in double, independent of the Python reference.
#include "mpic/model/planar_kinematics.hpp"

#include "mpic/fixed/fixed_host.hpp"

#include <gtest/gtest.h>

#include "golden_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace {

using mpic::test::split_csv_line;
using mpic::test::parse_double;
using mpic::test::with_joint_count;

namespace mm = mpic::model;

constexpr int kMaxN = mm::kMaxJoints;
constexpr int kDim = mm::kPoseDim;

// The golden file's layout (tools/gen_golden_kinematics.py); checked against its header row.
constexpr int kNumCols = 3 + 3 * kMaxN + kDim + kDim * kMaxN + kDim;
// Fewest cases the generator must write: 12 states per N times sum over N = 2..6 of 3 N
// points per state (s = 0, s = length, one random s on each link).
constexpr int kMinGoldenCases = 12 * 3 * (2 + 3 + 4 + 5 + 6);

/// One golden case: arm, state, point, and the reference's outputs (per-joint arrays padded
/// with 0 beyond n).
struct GoldenCase {
  int n;                       // joints
  int k;                       // point's link, 1..n
  double s_m;                  // point's distance from joint k [m]
  double length_m[kMaxN];      // link lengths [m]
  double q_rad[kMaxN];         // joint angles [rad]
  double qd_radps[kMaxN];      // joint velocities [rad/s]
  double pose[kDim];           // x [m], y [m], phi [rad]
  double jac[kDim][kMaxN];     // rows x [m/rad], y [m/rad], phi [rad/rad]
  double jdot_qdot[kDim];      // x [m/s^2], y [m/s^2], phi [rad/s^2]
  int line;                    // line number in the CSV, for messages
};

std::vector<std::string> expected_header() {
  std::vector<std::string> h = {"n", "k", "s_m"};
  auto per_joint = [&h](const std::string& name) {
    for (int j = 1; j <= kMaxN; ++j) h.push_back(name + "_" + std::to_string(j));
  };
  per_joint("length_m");
  per_joint("q_rad");
  per_joint("qd_radps");
  h.insert(h.end(), {"x_m", "y_m", "phi_rad"});
  per_joint("jac_x");
  per_joint("jac_y");
  per_joint("jac_phi");
  h.insert(h.end(), {"jdqd_x_mps2", "jdqd_y_mps2", "jdqd_phi_radps2"});
  return h;
}



/// Reads the golden CSV once; every parse problem is a test failure.
const std::vector<GoldenCase>& golden_cases() {
  static const std::vector<GoldenCase> cases = [] {
    std::vector<GoldenCase> out;
    std::ifstream in(MPIC_GOLDEN_KINEMATICS_CSV);
    if (!in) {
      ADD_FAILURE() << "cannot open golden file " << MPIC_GOLDEN_KINEMATICS_CSV;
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
      for (const auto& field : f) v.push_back(parse_double(field, line_no));
      GoldenCase c{};
      c.line = line_no;
      auto it = v.cbegin();
      c.n = static_cast<int>(*it++);
      c.k = static_cast<int>(*it++);
      c.s_m = *it++;
      for (double& x : c.length_m) x = *it++;
      for (double& x : c.q_rad) x = *it++;
      for (double& x : c.qd_radps) x = *it++;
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


/// The golden case's arm, state and point in the Scalar build.
template <typename Scalar, int N>
struct Inputs {
  mm::ArmParams<Scalar, N> arm;
  mm::Vec<Scalar, N> q_rad;
  mm::Vec<Scalar, N> qd_radps;
  mm::LinkPoint<Scalar> point;
};

template <typename Scalar, int N>
Inputs<Scalar, N> inputs_of(const GoldenCase& c) {
  Inputs<Scalar, N> in{};
  for (int j = 0; j < N; ++j) {
    in.arm.length_m[j] = static_cast<Scalar>(c.length_m[j]);
    in.q_rad(j) = static_cast<Scalar>(c.q_rad[j]);
    in.qd_radps(j) = static_cast<Scalar>(c.qd_radps[j]);
  }
  in.point = {c.k, static_cast<Scalar>(c.s_m)};
  return in;
}

/// Rounding-error bounds [units of each output] of one case in a build with machine epsilon
/// eps, first order in eps, from the magnitudes of the case:
///   A = sum_{j<=k} |q_j|        bounds every absolute angle phi_j [rad]
///   R = sum_{j<=k} lever_j      bounds every position, lever r and Jacobian entry [m]
///   W = sum_{j<=k} |qd_j|       bounds every absolute angular rate omega_j [rad/s]
/// phi_j: input rounding plus j additions, each within eps * A      -> dphi = k eps A
/// cos/sin: argument error dphi plus one ulp of libm                -> dphi + eps
/// position, Jacobian: k terms lever*cos, each with its own rounding (lever, product) and the
///   k-term sum                                                     -> R (dphi + (k + 3) eps)
/// Jdot*qd: the same with omega^2 * lever, omega^2 relative error (2k + 1) eps
///                                                                  -> R W^2 (dphi + (3k + 5) eps)
/// kSafety covers second-order terms and the reference's own float64 rounding.
struct Tolerance {
  double phi_rad;
  double position_m;
  double jdot_qdot_mps2;
};
constexpr double kSafety = 4.0;

Tolerance tolerance_of(const GoldenCase& c, double eps) {
  double angle_sum_rad = 0.0, reach_m = 0.0, rate_sum_radps = 0.0;
  for (int j = 0; j < c.k; ++j) {
    angle_sum_rad += std::abs(c.q_rad[j]);
    reach_m += (j == c.k - 1) ? c.s_m : c.length_m[j];
    rate_sum_radps += std::abs(c.qd_radps[j]);
  }
  const double k = static_cast<double>(c.k);
  const double dphi_rad = k * eps * angle_sum_rad;
  return {kSafety * dphi_rad, kSafety * reach_m * (dphi_rad + (k + 3.0) * eps),
          kSafety * reach_m * rate_sum_radps * rate_sum_radps * (dphi_rad + (3.0 * k + 5.0) * eps)};
}

/// Largest |error| / tolerance seen, with the case's line, for the report.
struct WorstRatio {
  double ratio = 0.0;
  int line = 0;
  void update(double err, double tol, int line_no) {
    if (!(tol > 0.0)) return;
    const double r = err / tol;
    if (r > ratio) {
      ratio = r;
      line = line_no;
    }
  }
};

template <typename Scalar>
class PlanarKinematicsGolden : public ::testing::Test {};
using ScalarTypes = ::testing::Types<float, double>;
TYPED_TEST_SUITE(PlanarKinematicsGolden, ScalarTypes);

TYPED_TEST(PlanarKinematicsGolden, MatchesFloat64Reference) {
  using Scalar = TypeParam;
  const double eps = static_cast<double>(std::numeric_limits<Scalar>::epsilon());
  const auto& cases = golden_cases();
  ASSERT_GE(static_cast<int>(cases.size()), kMinGoldenCases);
  WorstRatio worst;
  for (const auto& c : cases) {
    const Tolerance tol = tolerance_of(c, eps);
    with_joint_count(c.n, [&](auto n_const) {
      constexpr int N = decltype(n_const)::value;
      const auto in = inputs_of<Scalar, N>(c);
      const auto pose = mm::point_pose(in.arm, in.q_rad, in.point);
      const auto jac = mm::point_jacobian(in.arm, in.q_rad, in.point);
      const auto jdqd = mm::point_jdot_qdot(in.arm, in.q_rad, in.qd_radps, in.point);
      const double tol_of_axis[kDim] = {tol.position_m, tol.position_m, tol.phi_rad};
      for (int a = 0; a < kDim; ++a) {
        const double e_pose = std::abs(static_cast<double>(pose(a)) - c.pose[a]);
        EXPECT_LE(e_pose, tol_of_axis[a]) << "pose axis " << a << ", CSV line " << c.line;
        worst.update(e_pose, tol_of_axis[a], c.line);
        for (int j = 0; j < N; ++j) {
          const double e_jac = std::abs(static_cast<double>(jac(a, j)) - c.jac[a][j]);
          EXPECT_LE(e_jac, tol.position_m)
              << "Jacobian (" << a << ", " << j << "), CSV line " << c.line;
          worst.update(e_jac, tol.position_m, c.line);
        }
        const double e_acc = std::abs(static_cast<double>(jdqd(a)) - c.jdot_qdot[a]);
        EXPECT_LE(e_acc, tol.jdot_qdot_mps2) << "Jdot*qd axis " << a << ", CSV line " << c.line;
        worst.update(e_acc, tol.jdot_qdot_mps2, c.line);
      }
    });
  }
  std::cout << "[ info ] " << cases.size() << " cases, worst |error|/tolerance = " << worst.ratio
            << " (CSV line " << worst.line << ")\n";
}

TEST(PlanarKinematicsGolden, CoversEveryJointCountAndLink) {
  std::set<std::pair<int, int>> seen;  // (n, k)
  for (const auto& c : golden_cases()) seen.insert({c.n, c.k});
  for (int n = mm::kMinJoints; n <= mm::kMaxJoints; ++n)
    for (int k = 1; k <= n; ++k) EXPECT_TRUE(seen.count({n, k})) << "no case n=" << n << " k=" << k;
}

// ----------------------------------------------------------------------------- fixed point
/// Pooled signal-to-noise ratio and the largest error of one quantity.
struct ErrorStats {
  double signal_sq = 0.0;
  double error_sq = 0.0;
  double max_abs = 0.0;
  int values = 0;
  void add(double ref, double got) {
    const double e = got - ref;
    signal_sq += ref * ref;
    error_sq += e * e;
    max_abs = std::max(max_abs, std::abs(e));
    ++values;
  }
  double snr_db() const {
    return error_sq == 0.0 ? std::numeric_limits<double>::infinity()
                           : 10.0 * std::log10(signal_sq / error_sq);
  }
};

using FixedScalar = mpic::fx::Fixed<25>;  // angles [rad], lengths [m], Jacobians
using FixedTypes = mm::ModelTypes<FixedScalar>;
constexpr double kFixedSnrBarDb = 100.0;  // the bar for products and trigonometry (docs/model.md)

TEST(PlanarKinematicsFixed, SnrAgainstFloat64ReferenceAbove100dB) {
  namespace fx = mpic::fx;
  using Rate = FixedTypes::rate_type;
  using Accel = FixedTypes::accel_type;
  const auto& cases = golden_cases();
  ASSERT_GE(static_cast<int>(cases.size()), kMinGoldenCases);
  // phi_k is a saturating sum in Fixed<25> (+-16 rad); cases beyond it are counted, not
  // compared (x, y, J and J̇q̇ use binary angles, which wrap, and are compared everywhere).
  const double phi_range_rad = fx::to_double(FixedScalar::max());
  ErrorStats xy, phi, jac, jdqd;
  int phi_out_of_range = 0;
  for (const auto& c : cases) {
    with_joint_count(c.n, [&](auto n_const) {
      constexpr int N = decltype(n_const)::value;
      mm::ArmParams<FixedScalar, N> arm{};
      mm::Vec<FixedScalar, N> q_rad{};
      mm::Vec<Rate, N> qd_radps{};
      for (int j = 0; j < N; ++j) {
        arm.length_m[j] = fx::from_double<FixedScalar::kFracBits>(c.length_m[j]);
        q_rad(j) = fx::from_double<FixedScalar::kFracBits>(c.q_rad[j]);
        qd_radps(j) = fx::from_double<Rate::kFracBits>(c.qd_radps[j]);
      }
      const mm::LinkPoint<FixedScalar> point{c.k, fx::from_double<FixedScalar::kFracBits>(c.s_m)};
      fx::clear_overflow();
      const auto k = mm::point_kinematics(arm, q_rad, qd_radps, point);
      const bool phi_in_range = std::abs(c.pose[mm::kAxisPhi]) < phi_range_rad;
      EXPECT_EQ(fx::overflowed(), !phi_in_range) << "overflow flag, CSV line " << c.line;
      // The separate functions give the same values as point_kinematics.
      const auto pose = mm::point_pose(arm, q_rad, point);
      const auto jac_only = mm::point_jacobian(arm, q_rad, point);
      const auto jdqd_only = mm::point_jdot_qdot(arm, q_rad, qd_radps, point);
      for (int a = 0; a < kDim; ++a) {
        EXPECT_EQ(pose(a), k.pose(a));
        EXPECT_EQ(jdqd_only(a), k.jdot_qdot(a));
        for (int j = 0; j < N; ++j) EXPECT_EQ(jac_only(a, j), k.jacobian(a, j));
      }
      xy.add(c.pose[mm::kAxisX], fx::to_double(k.pose(mm::kAxisX)));
      xy.add(c.pose[mm::kAxisY], fx::to_double(k.pose(mm::kAxisY)));
      if (phi_in_range) {
        phi.add(c.pose[mm::kAxisPhi], fx::to_double(k.pose(mm::kAxisPhi)));
      } else {
        ++phi_out_of_range;
      }
      for (int a = 0; a < kDim; ++a)
        for (int j = 0; j < N; ++j) jac.add(c.jac[a][j], fx::to_double(k.jacobian(a, j)));
      jdqd.add(c.jdot_qdot[mm::kAxisX], fx::to_double(k.jdot_qdot(mm::kAxisX)));
      jdqd.add(c.jdot_qdot[mm::kAxisY], fx::to_double(k.jdot_qdot(mm::kAxisY)));
    });
  }
  fx::clear_overflow();
  const double lsb = std::ldexp(1.0, -FixedScalar::kFracBits);
  const double accel_lsb = std::ldexp(1.0, -Accel::kFracBits);
  const auto report = [](const char* name, const ErrorStats& e, double lsb_of) {
    std::cout << "[ kinematics ] fixed " << name << ": SNR " << e.snr_db() << " dB, max |err| "
              << e.max_abs / lsb_of << " LSB (" << e.max_abs << "), " << e.values << " values\n";
  };
  report("pose x, y [m] (Q25)", xy, lsb);
  report("pose phi [rad] (Q25)", phi, lsb);
  report("Jacobian (Q25)", jac, lsb);
  report("Jdot qd x, y [m/s^2] (Q18)", jdqd, accel_lsb);
  std::cout << "[ kinematics ] fixed: " << phi_out_of_range
            << " cases with |phi_k| beyond the Q25 range (saturated, flagged) not compared\n";
  EXPECT_GE(xy.snr_db(), kFixedSnrBarDb);
  EXPECT_GE(phi.snr_db(), kFixedSnrBarDb);
  EXPECT_GE(jac.snr_db(), kFixedSnrBarDb);
  EXPECT_GE(jdqd.snr_db(), kFixedSnrBarDb);
}

// ----------------------------------------------------------------------------- oracles
// Central differences of point_pose in double. Magnitudes A, R, W as in tolerance_of; the
// rounding error of one pose is within R eps (k + 3 + k A) for x, y and k eps A for phi.
//   Jacobian, step h [rad]: truncation h^2/6 |d^3 X/dq^3| <= h^2/6 R; rounding <= pose
//   error / h.
//   Jdot*qd = d^2/dt^2 X(q + t qd) at t = 0 (zero joint acceleration): second difference with
//   step dt [s], W dt = kPathAngleStep; truncation (W dt)^2/12 R W^2; rounding
//   <= 4 pose error / dt^2.
constexpr double kAngleStep_rad = 1e-5;      // Jacobian step h, ~ (3 eps)^(1/3)
constexpr double kPathAngleStep_rad = 3e-4;  // W dt of the second difference, ~ (48 eps)^(1/4)
constexpr double kEps = std::numeric_limits<double>::epsilon();

TEST(PlanarKinematicsOracle, JacobianAndJdotQdotMatchFiniteDifferences) {
  const auto& cases = golden_cases();
  ASSERT_GE(static_cast<int>(cases.size()), kMinGoldenCases);
  for (const auto& c : cases) {
    with_joint_count(c.n, [&](auto n_const) {
      constexpr int N = decltype(n_const)::value;
      const auto in = inputs_of<double, N>(c);
      double angle_sum_rad = 0.0, reach_m = 0.0, rate_sum_radps = 0.0;
      for (int j = 0; j < c.k; ++j) {
        angle_sum_rad += std::abs(c.q_rad[j]) + kAngleStep_rad;
        reach_m += (j == c.k - 1) ? c.s_m : c.length_m[j];
        rate_sum_radps += std::abs(c.qd_radps[j]);
      }
      const double k = static_cast<double>(c.k);
      const double xy_err_m = kEps * reach_m * (k + 3.0 + k * angle_sum_rad);
      const double pose_err[kDim] = {xy_err_m, xy_err_m, k * kEps * angle_sum_rad};

      const double h = kAngleStep_rad;
      const auto jac = mm::point_jacobian(in.arm, in.q_rad, in.point);
      for (int j = 0; j < N; ++j) {
        auto q_plus = in.q_rad, q_minus = in.q_rad;
        q_plus(j) += h;
        q_minus(j) -= h;
        const auto x_plus = mm::point_pose(in.arm, q_plus, in.point);
        const auto x_minus = mm::point_pose(in.arm, q_minus, in.point);
        for (int a = 0; a < kDim; ++a) {
          const double truncation = (a == mm::kAxisPhi) ? 0.0 : h * h / 6.0 * reach_m;
          const double tol = kSafety * (truncation + pose_err[a] / h);
          const double fd = (x_plus(a) - x_minus(a)) / (2.0 * h);
          EXPECT_NEAR(jac(a, j), fd, tol) << "dX" << a << "/dq" << j + 1 << ", CSV line "
                                          << c.line;
        }
      }

      if (rate_sum_radps == 0.0) return;
      const double dt_s = kPathAngleStep_rad / rate_sum_radps;
      auto q_plus = in.q_rad, q_minus = in.q_rad;
      for (int j = 0; j < N; ++j) {
        q_plus(j) += dt_s * in.qd_radps(j);
        q_minus(j) -= dt_s * in.qd_radps(j);
      }
      const auto x0 = mm::point_pose(in.arm, in.q_rad, in.point);
      const auto x_plus = mm::point_pose(in.arm, q_plus, in.point);
      const auto x_minus = mm::point_pose(in.arm, q_minus, in.point);
      const auto jdqd = mm::point_jdot_qdot(in.arm, in.q_rad, in.qd_radps, in.point);
      for (int a = 0; a < kDim; ++a) {
        const double truncation =
            (a == mm::kAxisPhi) ? 0.0
                                : kPathAngleStep_rad * kPathAngleStep_rad / 12.0 * reach_m *
                                      rate_sum_radps * rate_sum_radps;
        const double tol = kSafety * (truncation + 4.0 * pose_err[a] / (dt_s * dt_s));
        const double fd = (x_plus(a) - 2.0 * x0(a) + x_minus(a)) / (dt_s * dt_s);
        EXPECT_NEAR(jdqd(a), fd, tol) << "Jdot*qd axis " << a << ", CSV line " << c.line;
      }
    });
  }
}

TEST(PlanarKinematics, ColumnsBeyondThePointsLinkAreZero) {
  mm::ArmParams<double, 4> arm{{0.4, 0.3, 0.2, 0.1}};
  mm::Vec<double, 4> q_rad{{{0.1}, {-0.2}, {0.3}, {-0.4}}};
  const auto jac = mm::point_jacobian(arm, q_rad, mm::LinkPoint<double>{2, 0.15});
  for (int a = 0; a < kDim; ++a)
    for (int j = 2; j < 4; ++j) EXPECT_EQ(jac(a, j), 0.0);
  for (int j = 0; j < 2; ++j) EXPECT_EQ(jac(mm::kAxisPhi, j), 1.0);
}

}  // namespace
