// Shared by the linear-algebra tests (test_linalg.cpp: the golden vectors, the Jacobi sweeps,
// the structured kernels; test_linalg_properties.cpp: random properties and edges): the
// bars, the builds' number formats, the double-precision helpers, the golden file and the
// statistics. Header-only; every free function is inline.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/fixed_host.hpp"
#include "mpic/linalg/linalg.hpp"

#include "golden_util.hpp"

namespace mpic_linalg_test {

namespace la = mpic::linalg;
namespace fx = mpic::fx;

// ------------------------------------------------------------------------------ bars
constexpr double kProductSnrBar_dB = 100.0;  // products (docs/linalg.md)
constexpr double kSolveSnrBar_dB = 80.0;     // solves, inverses, pseudo-inverses
// Rank threshold [units of J] and Tikhonov dampings: the generator's RANK_TOL, DAMPINGS.
constexpr double kRankTol = 1e-3;
// Pivot floor of the SPD solves [kg m^2]: the smallest inertia the MPIC computation meets
// (the golden data's inertias: 1e-3 .. 20 kg m^2); real mass matrices have pivots >= 0.17.
constexpr double kMinPivot_kgm2 = 1e-3;
// Determinant floors of Lambda^-1 = J M^-1 J^T [1/kg^l]: far below the smallest determinant
// of a well-conditioned one (>= (2.7e-3)^(l-1) 2.7 for cond <= 1e3), far above zero.
constexpr double kMinAbsDet2 = 1e-8;
constexpr double kMinAbsDet3 = 1e-9;
// Slack on a bound for the float64 reference's own rounding (relative to the bound's scale).
constexpr double kRefSlack = 1e-9;
// Format of the determinant floors in the fixed-point build: the finest (Q29, LSB 1.9e-9).
using DetFloor = fx::Fixed<29>;

// ------------------------------------------------------------------------ the builds
/// Floating-point builds: one type for every quantity.
template <typename S>
struct FloatingFormats {
  using Jac = S;             // J [m], [rad/rad]
  using Mass = S;            // M, J^T Lambda J [kg m^2]; the Cholesky factor [sqrt(kg) m]
  using MassInvJt = S;       // M^-1 J^T [1/(kg m)]
  using TaskInvInertia = S;  // J M^-1 J^T [1/kg]
  using TaskInertia = S;     // Lambda [kg]
  using Cofactor = S;        // cofactors of J M^-1 J^T [1/kg^2]
  using LambdaJ = S;         // Lambda J, the intermediate of J^T Lambda J [kg m]
  using Force = S;           // F [N]
  using Accel = S;           // qdd [rad/s^2]
  using Torque = S;          // tau [Nm]
  using MassSq = S;          // M M' [kg^2 m^4]
  using JacSq = S;           // J^T J [m^2]
  using Rhs = S;             // right-hand sides [J^T | tau]
  using SolveMid = S;        // L^-1 B
  using Sol = S;             // M^-1 B
  using Pinv = S;            // J^+ [1/m]
};
struct FloatBuild : FloatingFormats<float> {
  static constexpr const char* kName = "float";
};
struct DoubleBuild : FloatingFormats<double> {
  static constexpr const char* kName = "double";
};
/// The fixed-point build: a Q format per quantity from the ranges the golden inputs meet
/// (docs/linalg.md, "Q formats"); Fixed<F> spans +-2^(29 - F).
struct FixedBuild {
  static constexpr const char* kName = "fixed";
  using Jac = fx::Fixed<25>;             // +-16: |J| <= 2.4, sigma_max(J) <= |J|_F <= 7.3
  using Mass = fx::Fixed<22>;            // +-128: M <= 75 (heavy arm), 34 (Table I)
  using MassInvJt = fx::Fixed<25>;       // +-16: <= 3.3
  using TaskInvInertia = fx::Fixed<26>;  // +-8: <= 2.7
  using TaskInertia = fx::Fixed<18>;     // +-2048: <= 1.9e3 for cond <= 1e3
  using Cofactor = fx::Fixed<25>;        // +-16: <= 2 (2.7)^2
  using LambdaJ = fx::Fixed<19>;         // +-1024: <= 300
  using Force = fx::Fixed<22>;           // +-128 N
  using Accel = fx::Fixed<22>;           // +-128 rad/s^2
  using Torque = fx::Fixed<18>;          // +-2048 Nm: M qdd <= 1.2e3 (heavy arm)
  using MassSq = fx::Fixed<16>;          // +-8192: M M' <= 6.7e3
  using JacSq = fx::Fixed<25>;           // +-16: J^T J <= 11
  using Rhs = fx::Fixed<22>;             // +-128: |tau| <= 50, |J| <= 2.4
  using SolveMid = fx::Fixed<20>;        // +-512: L^-1 B <= 160
  using Sol = fx::Fixed<20>;             // +-512: M^-1 B <= 410
  using Pinv = fx::Fixed<19>;            // +-1024 >= 1 / kRankTol: no J^+ entry can saturate
};

// --------------------------------------------------------------------- scalar helpers
// The scalar conversions of the model's golden tests (golden_util.hpp).
using mpic::test::to_real;
using mpic::test::to_scalar;

/// One LSB of a Fixed format; 0 for floating point.
template <typename T>
constexpr double lsb() {
  if constexpr (fx::is_fixed_v<T>) {
    return std::ldexp(1.0, -T::kFracBits);
  } else {
    return 0.0;
  }
}
/// A determinant floor of value v for a build whose S is of type T: Q29 in fixed point.
template <typename T>
auto det_floor(double v) {
  if constexpr (fx::is_fixed_v<T>) {
    return fx::from_double<DetFloor::kFracBits>(v);
  } else {
    return static_cast<T>(v);
  }
}
/// Unit roundoff of a floating-point type; 0 for Fixed.
template <typename T>
constexpr double unit_roundoff() {
  if constexpr (fx::is_fixed_v<T>) {
    return 0.0;
  } else {
    return static_cast<double>(std::numeric_limits<T>::epsilon()) / 2.0;
  }
}
/// Largest |error| of storing a value v of type T: half an LSB, or a relative unit roundoff.
template <typename T>
double store_err(double v) {
  return 0.5 * lsb<T>() + unit_roundoff<T>() * std::abs(v);
}
template <typename T>
bool finite(T x) {
  if constexpr (fx::is_fixed_v<T>) {
    return true;
  } else {
    return std::isfinite(x);
  }
}

// ------------------------------------------------------------------- dense test matrices
struct DMat {
  int rows = 0;
  int cols = 0;
  std::vector<double> v;
  DMat() = default;
  DMat(int r, int c) : rows(r), cols(c), v(static_cast<std::size_t>(r * c), 0.0) {}
  double& operator()(int i, int j) { return v[static_cast<std::size_t>(i * cols + j)]; }
  double operator()(int i, int j) const { return v[static_cast<std::size_t>(i * cols + j)]; }
  double max_abs() const {
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
  }
};

inline DMat transposed(const DMat& a) {
  DMat t(a.cols, a.rows);
  for (int i = 0; i < a.rows; ++i)
    for (int j = 0; j < a.cols; ++j) t(j, i) = a(i, j);
  return t;
}
inline DMat mul(const DMat& a, const DMat& b) {
  DMat c(a.rows, b.cols);
  for (int i = 0; i < a.rows; ++i)
    for (int j = 0; j < b.cols; ++j) {
      double s = 0.0;
      for (int k = 0; k < a.cols; ++k) s += a(i, k) * b(k, j);
      c(i, j) = s;
    }
  return c;
}
inline double frobenius(const DMat& a) {
  double s = 0.0;
  for (double x : a.v) s += x * x;
  return std::sqrt(s);
}
inline DMat minus(const DMat& a, const DMat& b) {
  DMat c = a;
  for (std::size_t i = 0; i < c.v.size(); ++i) c.v[i] -= b.v[i];
  return c;
}

template <typename T, int R, int C>
la::Mat<T, R, C> to_mat(const DMat& m) {
  EXPECT_EQ(m.rows, R);
  EXPECT_EQ(m.cols, C);
  la::Mat<T, R, C> out{};
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) out(i, j) = to_scalar<T>(m(i, j));
  return out;
}
template <typename T, int R, int C>
DMat to_dmat(const la::Mat<T, R, C>& m) {
  DMat out(R, C);
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) out(i, j) = to_real(m(i, j));
  return out;
}
template <typename T, int R, int C>
bool all_finite(const la::Mat<T, R, C>& m) {
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j)
      if (!finite(m(i, j))) return false;
  return true;
}
template <typename T, int R, int C>
bool exactly_symmetric(const la::Mat<T, R, C>& m) {
  static_assert(R == C, "square");
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < i; ++j)
      if (!(m(i, j) == m(j, i))) return false;
  return true;
}

/// 2-norm singular values of a (double, via the kernel under test in double: it is checked
/// against numpy's singular values in JacobiSvdMatchesReferenceSigma).
template <int R, int C>
std::vector<double> singular_values(const DMat& a) {
  const auto am = to_mat<double, R, C>(a);
  la::Mat<double, R, C> b{};
  la::Mat<double, C, C> v{};
  la::Vec<double, C> s{};
  la::jacobi_svd<12>(am, b, v, s);
  std::vector<double> out;
  for (int j = 0; j < C; ++j) out.push_back(s(j));
  std::sort(out.rbegin(), out.rend());
  return out;
}

// ----------------------------------------------------------------------- golden file
struct Case {
  std::string family, kind, label;
  std::map<std::string, double> keys;
  std::map<std::string, DMat> mats;
  int line = 0;
  const DMat& m(const std::string& name) const {
    static const DMat kEmpty;
    const auto it = mats.find(name);
    if (it == mats.end()) {
      ADD_FAILURE() << "line " << line << ": no matrix " << name;
      return kEmpty;
    }
    return it->second;
  }
  double key(const std::string& name) const {
    const auto it = keys.find(name);
    if (it == keys.end()) {
      ADD_FAILURE() << "line " << line << ": no key " << name;
      return 0.0;
    }
    return it->second;
  }
  bool well() const { return key("well") != 0.0; }
  std::string where() const { return family + "/" + kind + " " + label + " (line " + std::to_string(line) + ")"; }
};

inline double parse_number(const std::string& text, int line) {
  if (text == "inf") return std::numeric_limits<double>::infinity();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') ADD_FAILURE() << "line " << line << ": not a number '" << text << "'";
  return v;
}

inline const std::vector<Case>& golden() {
  static const std::vector<Case> cases = [] {
    std::vector<Case> out;
    std::ifstream in(MPIC_GOLDEN_LINALG_TXT);
    if (!in) {
      ADD_FAILURE() << "cannot open golden file " << MPIC_GOLDEN_LINALG_TXT;
      return out;
    }
    std::string text;
    Case cur;
    bool open = false;
    for (int line = 1; std::getline(in, text); ++line) {
      std::istringstream ss(text);
      std::string head;
      if (!(ss >> head) || head[0] == '#') continue;
      if (head == "case") {
        EXPECT_FALSE(open) << "line " << line << ": case inside a case";
        cur = Case{};
        cur.line = line;
        ss >> cur.family >> cur.kind >> cur.label;
        std::string kv;
        while (ss >> kv) {
          const auto eq = kv.find('=');
          if (eq == std::string::npos) {
            ADD_FAILURE() << "line " << line << ": bad key " << kv;
            continue;
          }
          cur.keys[kv.substr(0, eq)] = parse_number(kv.substr(eq + 1), line);
        }
        open = true;
      } else if (head == "end") {
        EXPECT_TRUE(open) << "line " << line << ": end without case";
        out.push_back(cur);
        open = false;
      } else {
        int r = 0, c = 0;
        ss >> r >> c;
        DMat m(r, c);
        std::string num;
        for (double& x : m.v) {
          if (!(ss >> num)) {
            ADD_FAILURE() << "line " << line << ": matrix " << head << " too short";
            break;
          }
          x = parse_number(num, line);
        }
        cur.mats[head] = m;
      }
    }
    EXPECT_FALSE(open) << "golden file ends inside a case";
    return out;
  }();
  return cases;
}

inline std::vector<const Case*> cases_of(const std::string& family, const std::string& kind = "") {
  std::vector<const Case*> out;
  for (const auto& c : golden())
    if (c.family == family && (kind.empty() || c.kind == kind)) out.push_back(&c);
  return out;
}

/// f(std::integral_constant<int, n>) for a run-time n in [Lo, Hi].
template <int Lo, int Hi, typename F>
void with_size(int n, F&& f) {
  if constexpr (Lo <= Hi) {
    if (n == Lo) {
      f(std::integral_constant<int, Lo>{});
    } else {
      with_size<Lo + 1, Hi>(n, std::forward<F>(f));
    }
  } else {
    ADD_FAILURE() << "unsupported size " << n;
  }
}

// ----------------------------------------------------------------------- statistics
/// Accumulates the SNR of a kernel over cases, the worst case, and the worst use of the
/// error bound; prints one "[ linalg ]" table row.
struct Stats {
  std::string kernel;
  std::string build;
  double ref2 = 0.0;
  double err2 = 0.0;
  double worst_case_db = std::numeric_limits<double>::infinity();
  std::string worst_case;
  double max_err_lsb = 0.0;    // largest |error| in LSB of the output format (fixed build)
  double max_bound_use = 0.0;  // largest |error| / bound
  int cases = 0;

  Stats(std::string kernel_name, std::string build_name)
      : kernel(std::move(kernel_name)), build(std::move(build_name)) {}

  static double db(double ref2_sum, double err2_sum) {
    if (err2_sum == 0.0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10(ref2_sum / err2_sum);
  }
  void add(const DMat& got, const DMat& ref, const std::string& where) {
    double r2 = 0.0, e2 = 0.0;
    for (std::size_t i = 0; i < ref.v.size(); ++i) {
      r2 += ref.v[i] * ref.v[i];
      const double e = got.v[i] - ref.v[i];
      e2 += e * e;
    }
    ref2 += r2;
    err2 += e2;
    ++cases;
    const double case_db = db(r2, e2);
    if (r2 > 0.0 && case_db < worst_case_db) {
      worst_case_db = case_db;
      worst_case = where;
    }
  }
  void err_lsb(double err, double lsb_out) {
    if (lsb_out > 0.0) max_err_lsb = std::max(max_err_lsb, err / lsb_out);
  }
  /// Checks err <= bound (plus the reference's slack) and records the use of the bound.
  void check_bound(double err, double bound, double scale, const std::string& where) {
    const double allowed = bound + kRefSlack * scale;
    EXPECT_LE(err, allowed) << kernel << " " << build << ": " << where;
    if (allowed > 0.0) max_bound_use = std::max(max_bound_use, err / allowed);
  }
  double snr_db() const { return db(ref2, err2); }
  void print() const {
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "[ linalg ] | %-28s | %-6s | %5d | %7.1f | %7.1f | %9.3f | %5.3f | %s\n",
                  kernel.c_str(), build.c_str(), cases, snr_db(), worst_case_db, max_err_lsb,
                  max_bound_use, worst_case.c_str());
    std::cout << buf;
  }
};

inline void print_header() {
  std::cout << "[ linalg ] | kernel                       | build  | cases | SNR dB  | worst dB"
               " | max err LSB | bound use | worst case\n";
}


// 2-norm of a small matrix (largest singular value): power iteration on a^T a in double,
// run to convergence (kPowerIterations is far more than these sizes need for 1e-12).
constexpr int kPowerIterations = 500;
inline double norm2_dyn(const DMat& a) {
  const DMat g = mul(transposed(a), a);
  std::vector<double> x(static_cast<std::size_t>(g.rows), 1.0);
  double lambda = 0.0;
  for (int it = 0; it < kPowerIterations; ++it) {
    std::vector<double> y(x.size(), 0.0);
    for (int i = 0; i < g.rows; ++i)
      for (int j = 0; j < g.cols; ++j) y[static_cast<std::size_t>(i)] += g(i, j) * x[static_cast<std::size_t>(j)];
    double n = 0.0;
    for (double v : y) n += v * v;
    n = std::sqrt(n);
    if (n == 0.0) return 0.0;
    for (std::size_t i = 0; i < y.size(); ++i) x[i] = y[i] / n;
    lambda = n;
  }
  return std::sqrt(lambda);
}

using Builds = ::testing::Types<FloatBuild, DoubleBuild, FixedBuild>;
/// Test names carry the build's name (float, double, fixed) instead of the type's.
struct BuildNames {
  template <typename T>
  static std::string GetName(int) {
    return T::kName;
  }
};

}  // namespace mpic_linalg_test
