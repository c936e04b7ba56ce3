// Tests of mpic/model/planar_dynamics.hpp: M(q) and h(q, qd) in the double, float and
// fixed-point builds against the float64 reference (tools/mpic_ref/arm.py), whose vectors
// tools/gen_golden_dynamics.py writes into the build tree at build time.
#include "mpic/model/planar_dynamics.hpp"

#include <gtest/gtest.h>

#include "golden_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "mpic/fixed/fixed_host.hpp"

std::uint32_t planar_model_no_float_probe();  // planar_model_no_float.cpp

namespace {

using mpic::test::split_csv_line;
using mpic::test::parse_double;
using mpic::test::with_joint_count;
using mpic::test::to_scalar;
using mpic::test::to_real;

namespace mm = mpic::model;
namespace fx = mpic::fx;

constexpr int kMaxN = mm::kMaxJoints;
constexpr int kPerJointCols = 7;  // length, com, mass, inertia, friction, q, qd
constexpr int kNumCols = 3 + kPerJointCols * kMaxN + kMaxN * kMaxN + kMaxN;
// Fewest cases the generator must write: 5 joint counts x 3 arms x 2 gravity x 2 friction
// x 6 states.
constexpr int kMinGoldenCases = 5 * 3 * 2 * 2 * 6;

/// One golden case (per-joint arrays padded with 0 beyond n).
struct GoldenCase {
  int n;                        // joints
  bool table1;                  // Table I links (else random)
  double gravity_mps2;          // along world -y [m/s^2]
  double length_m[kMaxN];       // link lengths [m]
  double com_m[kMaxN];          // centre of mass from joint k [m]
  double mass_kg[kMaxN];        // [kg]
  double inertia_kgm2[kMaxN];   // about the centre of mass [kg m^2]
  double friction_Nms[kMaxN];   // viscous [N m s/rad]
  double q_rad[kMaxN];          // joint angles [rad]
  double qd_radps[kMaxN];       // joint velocities [rad/s]
  double m[kMaxN][kMaxN];       // M(q) [kg m^2]
  double h_Nm[kMaxN];           // h(q, qd) [N m]
  int line;                     // line number in the CSV, for messages
};

std::vector<std::string> expected_header() {
  std::vector<std::string> h = {"n", "table1", "gravity_mps2"};
  for (const char* name : {"length_m", "com_m", "mass_kg", "inertia_kgm2", "friction_Nms",
                           "q_rad", "qd_radps"})
    for (int j = 1; j <= kMaxN; ++j) h.push_back(std::string(name) + "_" + std::to_string(j));
  for (int i = 1; i <= kMaxN; ++i)
    for (int j = 1; j <= kMaxN; ++j) h.push_back("M_" + std::to_string(i) + "_" + std::to_string(j));
  for (int j = 1; j <= kMaxN; ++j) h.push_back("h_Nm_" + std::to_string(j));
  return h;
}



/// Reads the golden CSV once; every parse problem is a test failure.
const std::vector<GoldenCase>& golden_cases() {
  static const std::vector<GoldenCase> cases = [] {
    std::vector<GoldenCase> out;
    std::ifstream in(MPIC_GOLDEN_DYNAMICS_CSV);
    if (!in) {
      ADD_FAILURE() << "cannot open golden file " << MPIC_GOLDEN_DYNAMICS_CSV;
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
      c.table1 = *it++ != 0.0;
      c.gravity_mps2 = *it++;
      for (double* arr : {c.length_m, c.com_m, c.mass_kg, c.inertia_kgm2, c.friction_Nms,
                          c.q_rad, c.qd_radps})
        for (int j = 0; j < kMaxN; ++j) arr[j] = *it++;
      for (auto& row : c.m)
        for (double& x : row) x = *it++;
      for (double& x : c.h_Nm) x = *it++;
      out.push_back(c);
    }
    return out;
  }();
  return cases;
}



template <typename Scalar, int N>
struct Inputs {
  using Types = mm::ModelTypes<Scalar>;
  mm::DynamicsParams<Scalar, N> params;
  mm::Vec<Scalar, N> q_rad;
  mm::Vec<typename Types::rate_type, N> qd_radps;
};

template <typename Scalar, int N>
Inputs<Scalar, N> inputs_of(const GoldenCase& c) {
  using Types = mm::ModelTypes<Scalar>;
  Inputs<Scalar, N> in{};
  for (int j = 0; j < N; ++j) {
    in.params.geometry.length_m[j] = to_scalar<Scalar>(c.length_m[j]);
    in.params.com_m[j] = to_scalar<Scalar>(c.com_m[j]);
    in.params.mass_kg[j] = to_scalar<typename Types::mass_type>(c.mass_kg[j]);
    in.params.inertia_kgm2[j] = to_scalar<typename Types::inertia_type>(c.inertia_kgm2[j]);
    in.params.friction_Nms[j] = to_scalar<typename Types::damping_type>(c.friction_Nms[j]);
    in.q_rad(j) = to_scalar<Scalar>(c.q_rad[j]);
    in.qd_radps(j) = to_scalar<typename Types::rate_type>(c.qd_radps[j]);
  }
  in.params.gravity_mps2 = to_scalar<typename Types::accel_type>(c.gravity_mps2);
  return in;
}

/// Magnitude scales of one case, from which the floating-point bounds are relative:
///   M: max |M_ij| (the diagonal dominates: M is SPD);
///   h: sum_k m_k R_k (R_k W_k^2 + g) + max_i b_i |qd_i|, a bound of every term of h
///      (R_k = reach of the centre of link k, W_k = sum_{j<=k} |qd_j|).
struct Scales {
  double m;
  double h;
};
Scales scales_of(const GoldenCase& c) {
  Scales s{0.0, 0.0};
  for (int i = 0; i < c.n; ++i)
    for (int j = 0; j < c.n; ++j) s.m = std::max(s.m, std::abs(c.m[i][j]));
  double reach_m = 0.0, rate_radps = 0.0, friction_Nm = 0.0;
  for (int k = 0; k < c.n; ++k) {
    rate_radps += std::abs(c.qd_radps[k]);
    const double centre_reach_m = reach_m + c.com_m[k];
    s.h += c.mass_kg[k] * centre_reach_m * (centre_reach_m * rate_radps * rate_radps + c.gravity_mps2);
    reach_m += c.length_m[k];
    friction_Nm = std::max(friction_Nm, c.friction_Nms[k] * std::abs(c.qd_radps[k]));
  }
  s.h += friction_Nm;
  return s;
}

/// Pooled signal-to-noise ratio and the largest error.
struct ErrorStats {
  double signal_sq = 0.0;
  double error_sq = 0.0;
  double max_abs = 0.0;
  double max_rel_to_scale = 0.0;
  int values = 0;
  void add(double ref, double got, double scale) {
    const double e = got - ref;
    signal_sq += ref * ref;
    error_sq += e * e;
    max_abs = std::max(max_abs, std::abs(e));
    if (scale > 0.0) max_rel_to_scale = std::max(max_rel_to_scale, std::abs(e) / scale);
    ++values;
  }
  double snr_db() const {
    return error_sq == 0.0 ? std::numeric_limits<double>::infinity()
                           : 10.0 * std::log10(signal_sq / error_sq);
  }
};

/// Runs the Scalar build over every golden case.
template <typename Scalar>
void run_golden(ErrorStats& m_stats, ErrorStats& h_stats) {
  const auto& cases = golden_cases();
  ASSERT_GE(static_cast<int>(cases.size()), kMinGoldenCases);
  for (const auto& c : cases) {
    const Scales s = scales_of(c);
    with_joint_count(c.n, [&](auto n_const) {
      constexpr int N = decltype(n_const)::value;
      const auto in = inputs_of<Scalar, N>(c);
      const auto d = mm::dynamics(in.params, in.q_rad, in.qd_radps);
      const auto m_only = mm::mass_matrix(in.params, in.q_rad);
      for (int i = 0; i < N; ++i) {
        for (int j = 0; j < N; ++j) {
          m_stats.add(c.m[i][j], to_real(d.mass_matrix(i, j)), s.m);
          EXPECT_EQ(to_real(d.mass_matrix(i, j)), to_real(d.mass_matrix(j, i)))
              << "M not symmetric, CSV line " << c.line;
          EXPECT_EQ(to_real(d.mass_matrix(i, j)), to_real(m_only(i, j)))
              << "mass_matrix() differs from dynamics(), CSV line " << c.line;
        }
        h_stats.add(c.h_Nm[i], to_real(d.bias(i)), s.h);
      }
    });
  }
}

// Floating-point bounds, relative to the case's scale (Scales): every element is a sum of
// at most 3 N + 1 <= 19 products of inputs rounded once each, the trigonometry adds a few ulp
// per angle and the angles sum up to N inputs: first order, (c N + c') eps with small c.
// The bound below is 16 eps; the measured maximum is printed (2.7 eps when written).
constexpr double kFloatBoundEps = 16.0;
constexpr double kDoubleBoundRel = 1e-12;  // double: within ~1e-12 relative of the reference

TEST(PlanarDynamicsGolden, DoubleMatchesFloat64Reference) {
  ErrorStats m, h;
  run_golden<double>(m, h);
  std::cout << "[ dynamics ] double: M SNR " << m.snr_db() << " dB, max |dM| " << m.max_abs
            << " kg m^2, max |dM|/max|M| " << m.max_rel_to_scale << "; h SNR " << h.snr_db()
            << " dB, max |dh| " << h.max_abs << " N m, max |dh|/scale " << h.max_rel_to_scale
            << " (" << m.values << " M and " << h.values << " h values)\n";
  EXPECT_LE(m.max_rel_to_scale, kDoubleBoundRel);
  EXPECT_LE(h.max_rel_to_scale, kDoubleBoundRel);
}

TEST(PlanarDynamicsGolden, FloatMatchesFloat64Reference) {
  ErrorStats m, h;
  run_golden<float>(m, h);
  const double bound = kFloatBoundEps * static_cast<double>(std::numeric_limits<float>::epsilon());
  std::cout << "[ dynamics ] float: M SNR " << m.snr_db() << " dB, max |dM| " << m.max_abs
            << " kg m^2, max |dM|/max|M| " << m.max_rel_to_scale << "; h SNR " << h.snr_db()
            << " dB, max |dh| " << h.max_abs << " N m, max |dh|/scale " << h.max_rel_to_scale
            << "; bound " << bound << " relative\n";
  EXPECT_LE(m.max_rel_to_scale, bound);
  EXPECT_LE(h.max_rel_to_scale, bound);
}

// Fixed point: positions, angles and Jacobians in Fixed<25>, the rest in the formats of
// ModelTypes<Fixed<F>> (M in Q22, h in Q18). The bar for products is 100 dB (docs/model.md).
using FixedScalar = fx::Fixed<25>;
constexpr double kFixedSnrBarDb = 100.0;

TEST(PlanarDynamicsGolden, FixedSnrAbove100dB) {
  using Types = mm::ModelTypes<FixedScalar>;
  fx::clear_overflow();
  ErrorStats m, h;
  run_golden<FixedScalar>(m, h);
  EXPECT_FALSE(fx::overflowed()) << "a fixed-point value saturated";
  const double m_lsb = std::ldexp(1.0, -Types::inertia_type::kFracBits);
  const double h_lsb = std::ldexp(1.0, -Types::torque_type::kFracBits);
  std::cout << "[ dynamics ] fixed (Fixed<25> q/J, M Q" << Types::inertia_type::kFracBits
            << ", h Q" << Types::torque_type::kFracBits << "): M SNR " << m.snr_db()
            << " dB, max |dM| " << m.max_abs / m_lsb << " LSB (" << m.max_abs << " kg m^2); h SNR "
            << h.snr_db() << " dB, max |dh| " << h.max_abs / h_lsb << " LSB (" << h.max_abs
            << " N m); " << m.values << " M and " << h.values << " h values\n";
  EXPECT_GE(m.snr_db(), kFixedSnrBarDb);
  EXPECT_GE(h.snr_db(), kFixedSnrBarDb);
}

TEST(PlanarDynamicsGolden, CoversEveryJointCountAndConfiguration) {
  std::set<std::pair<int, int>> seen;  // (n, table1 + 2 gravity + 4 friction)
  for (const auto& c : golden_cases()) {
    bool friction = false;
    for (double b : c.friction_Nms) friction = friction || b != 0.0;
    seen.insert({c.n, int{c.table1} + 2 * int{c.gravity_mps2 != 0.0} + 4 * int{friction}});
  }
  for (int n = mm::kMinJoints; n <= mm::kMaxJoints; ++n)
    for (int cfg = 0; cfg < 8; ++cfg) EXPECT_TRUE(seen.count({n, cfg})) << "n=" << n << " cfg=" << cfg;
}

// Oracle independent of the reference: with qd = 0 and no gravity, h = 0 exactly, and
// M qd . qd / 2 is the kinetic energy sum_k m_k |v_c,k|^2 / 2 + I_k omega_k^2 / 2 (double).
TEST(PlanarDynamics, KineticEnergyMatchesLinkCentreVelocities) {
  constexpr int N = 4;
  mm::DynamicsParams<double, N> p{};
  const double lengths[N] = {0.4, 0.3, 0.5, 0.2};
  for (int k = 0; k < N; ++k) {
    p.geometry.length_m[k] = lengths[k];
    p.com_m[k] = 0.4 * lengths[k];
    p.mass_kg[k] = 1.0 + k;
    p.inertia_kgm2[k] = 0.01 * (k + 1);
  }
  const mm::Vec<double, N> q{{{0.3}, {-1.1}, {0.7}, {2.0}}};
  const mm::Vec<double, N> qd{{{1.5}, {-0.5}, {2.5}, {-1.0}}};
  const auto m = mm::mass_matrix(p, q);
  double e_matrix = 0.0;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) e_matrix += 0.5 * qd(i) * m(i, j) * qd(j);
  double e_links = 0.0, omega = 0.0;
  for (int k = 0; k < N; ++k) {
    omega += qd(k);
    const auto jac = mm::point_jacobian(p.geometry, q, mm::LinkPoint<double>{k + 1, p.com_m[k]});
    double vx = 0.0, vy = 0.0;
    for (int j = 0; j < N; ++j) {
      vx += jac(mm::kAxisX, j) * qd(j);
      vy += jac(mm::kAxisY, j) * qd(j);
    }
    e_links += 0.5 * p.mass_kg[k] * (vx * vx + vy * vy) + 0.5 * p.inertia_kgm2[k] * omega * omega;
  }
  EXPECT_NEAR(e_matrix, e_links, 1e-13 * e_links);
  const auto d = mm::dynamics(p, q, mm::Vec<double, N>::zero());
  for (int i = 0; i < N; ++i) EXPECT_EQ(d.bias(i), 0.0);
}

// The helpers of the fixed-point recursions against 128-bit integer arithmetic: add_scaled is
// ONE rounding (half up) of the exact product of a Fixed and an exact 64-bit sum, and
// linalg::mac_rounded joins a product coarser than the sum exactly.
__extension__ typedef __int128 Int128;  // GCC/Clang, for the exact reference products

TEST(PlanarDynamics, AddScaledIsOneRoundingOfTheExactProduct) {
  using Sum = mpic::linalg::Dot<fx::Fixed<22>, fx::Fixed<18>>;  // Q40: forces, moments
  std::uint64_t state = 0x9E3779B97F4A7C15u;
  const auto next = [&state] {  // splitmix64
    state += 0x9E3779B97F4A7C15u;
    std::uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
  };
  for (int n = 0; n < 20000; ++n) {
    // |f| < 2^58 (a sum of six products of 29-bit raws), |l| < 2^29, |start| < 2^60.
    const int f_bits = 1 + static_cast<int>(next() % 58);
    const std::int64_t f_raw = static_cast<std::int64_t>(next()) >> (64 - f_bits);
    const std::int32_t l_raw = static_cast<std::int32_t>(static_cast<std::int64_t>(next()) >> 35);
    const std::int64_t start = static_cast<std::int64_t>(next()) >> 4;
    Sum f{};
    f.acc.raw = f_raw;
    Sum sum{};
    sum.acc.raw = start;
    mm::detail::add_scaled(sum, fx::Fixed<25>::from_raw(l_raw), f);  // Q25 x Q40 -> Q40
    const Int128 exact = static_cast<Int128>(f_raw) * l_raw;  // Q65
    const Int128 expected = static_cast<Int128>(start) + ((exact + (Int128{1} << 24)) >> 25);
    ASSERT_EQ(sum.acc.raw, static_cast<std::int64_t>(expected)) << "f " << f_raw << " l " << l_raw;
  }
  // A product coarser than the sum (friction Q22 x Q22 = Q44 into h's Q46) joins exactly.
  mpic::linalg::Dot<fx::Fixed<28>, fx::Fixed<18>> h_sum{};
  mpic::linalg::mac_rounded(h_sum, fx::Fixed<22>::from_raw(-123457), fx::Fixed<22>::from_raw(98765));
  EXPECT_EQ(h_sum.acc.raw, std::int64_t{-123457} * 98765 * 4);
}

// The straight six-joint Table I arm (at 0.3 rad) spinning fast (link rates up to 24 rad/s, centre
// accelerations up to 1.3e3 m/s^2, the outboard forces up to 7.6e3 N): the link moments
// G_j = l_j F_{j+1} + a_j m_j A_j reach 3e3 N m, beyond the torque format (Q18, +-2048 N m),
// while h itself is small (the centripetal forces are radial: h = b qd). The recursion keeps
// G as an exact sum, so nothing saturates and h and M match the double build.
TEST(PlanarDynamics, FixedStraightArmSpinningFastKeepsItsRange) {
  constexpr int N = 6;
  using Fixed = fx::Fixed<25>;
  using Types = mm::ModelTypes<Fixed>;
  mm::DynamicsParams<Fixed, N> pf{};
  mm::DynamicsParams<double, N> pd{};
  mm::Vec<Fixed, N> qf = mm::Vec<Fixed, N>::zero();
  mm::Vec<double, N> q_d = mm::Vec<double, N>::zero();
  q_d(0) = 0.3;  // straight, but along neither axis
  qf(0) = to_scalar<Fixed>(q_d(0));
  mm::Vec<typename Types::rate_type, N> qdf{};
  mm::Vec<double, N> qd_d = mm::Vec<double, N>::zero();
  for (int k = 0; k < N; ++k) {
    pd.geometry.length_m[k] = 0.4;
    pd.com_m[k] = 0.2;
    pd.mass_kg[k] = 3.0;
    pd.inertia_kgm2[k] = 0.32;
    pd.friction_Nms[k] = 0.5;
    qd_d(k) = 4.0;
    pf.geometry.length_m[k] = to_scalar<Fixed>(0.4);
    pf.com_m[k] = to_scalar<Fixed>(0.2);
    pf.mass_kg[k] = to_scalar<typename Types::mass_type>(3.0);
    pf.inertia_kgm2[k] = to_scalar<typename Types::inertia_type>(0.32);
    pf.friction_Nms[k] = to_scalar<typename Types::damping_type>(0.5);
    qdf(k) = to_scalar<typename Types::rate_type>(4.0);
  }
  pf.gravity_mps2 = to_scalar<typename Types::accel_type>(0.0);
  // Worst-case bounds (measured when written: 1 LSB of h, 1.9 LSB of M).
  // h (Q18 LSB): each centre acceleration A_k carries its rounding to Q18 (2^-19 m/s^2) and
  // up to six centripetal terms rounded to Q20 (2^-21 each): |dA| <= 2.5 sqrt(2) 2^-19; times
  // sum_k m_k |c_k - p_i| <= 3 kg * 7.2 m: 76 2^-19 = 38 LSB. The unit vectors (Q28, 2^-29 per
  // component) times |G_j| <= 3.1e3 N m over six links: 13 LSB. The sums are exact (2^-34).
  constexpr double kBiasBoundLsb = 52.0;
  // M (Q22 LSB): w_j rounded to Q27 (2^-28 per component) times |s| <= 21.6 kg m in up to 15
  // products w.s: 7 LSB; s_j (up to seven roundings of 2^-23 per component) times the levers
  // sum |w| <= 4.8 m: 24 LSB; m a and M+ l (2^-23) times levers <= 0.4 m, twelve: 2.4 LSB.
  constexpr double kMassBoundLsb = 34.0;
  fx::clear_overflow();
  const auto df = mm::dynamics(pf, qf, qdf);
  EXPECT_FALSE(fx::overflowed()) << "a fixed-point value saturated";
  const auto dd = mm::dynamics(pd, q_d, qd_d);
  const double h_lsb = std::ldexp(1.0, -Types::torque_type::kFracBits);
  const double m_lsb = std::ldexp(1.0, -Types::inertia_type::kFracBits);
  for (int i = 0; i < N; ++i) {
    EXPECT_NEAR(dd.bias(i), 0.5 * 4.0, 1e-9);  // h = b qd on the straight arm
    EXPECT_NEAR(to_real(df.bias(i)), dd.bias(i), kBiasBoundLsb * h_lsb) << "i=" << i;
    for (int j = 0; j < N; ++j)
      EXPECT_NEAR(to_real(df.mass_matrix(i, j)), dd.mass_matrix(i, j), kMassBoundLsb * m_lsb)
          << "i=" << i << " j=" << j;
  }
}

TEST(PlanarDynamics, FixedPathCompilesWithRealNumberTypesPoisoned) {
  // planar_model_no_float.cpp includes the model after #pragma GCC poison float double.
  EXPECT_EQ(planar_model_no_float_probe(), 1u);
}

}  // namespace
