// Tests of the linear-algebra kernels (firmware/include/mpic/linalg/) in the float, double and
// fixed-point builds.
//
// 1. Golden: against float64 outputs of the reference (tools/gen_golden_linalg.py writes them
//    into the build tree at build time): SNR = 10 log10(sum ref^2 / sum err^2) over every
//    element of every case of a kernel, >= 100 dB for products and >= 80 dB for solves,
//    inverses and pseudo-inverses of well-conditioned inputs (cond <= 1e3, the generator's
//    `well`), and an explicit error bound per element or per case (derived below, in LSB of
//    the formats for the fixed-point build, in units of the rounding for float and double).
// 2. Properties on random inputs: A A^-1 ~ I, exact symmetry of the symmetric kernels, the
//    rank of rank-deficient inputs, Penrose conditions, the bound of the damped inverse.
// 3. Edges: saturation of an overflowing product (the sticky fx::overflowed() flag), the
//    status of non-positive-definite and singular inputs, near-singular inputs without
//    NaN/overflow garbage.
// Every test prints its measured numbers as "[ linalg ]" table rows (docs/linalg.md keeps
// them; `ctest --preset host -R linalg -V` shows them).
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

namespace {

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
template <typename T>
T from_d(double v) {
  if constexpr (fx::is_fixed_v<T>) {
    return fx::from_double<T::kFracBits>(v);
  } else {
    return static_cast<T>(v);
  }
}
template <typename T>
double to_d(T x) {
  if constexpr (fx::is_fixed_v<T>) {
    return fx::to_double(x);
  } else {
    return static_cast<double>(x);
  }
}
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

DMat transposed(const DMat& a) {
  DMat t(a.cols, a.rows);
  for (int i = 0; i < a.rows; ++i)
    for (int j = 0; j < a.cols; ++j) t(j, i) = a(i, j);
  return t;
}
DMat mul(const DMat& a, const DMat& b) {
  DMat c(a.rows, b.cols);
  for (int i = 0; i < a.rows; ++i)
    for (int j = 0; j < b.cols; ++j) {
      double s = 0.0;
      for (int k = 0; k < a.cols; ++k) s += a(i, k) * b(k, j);
      c(i, j) = s;
    }
  return c;
}
double frobenius(const DMat& a) {
  double s = 0.0;
  for (double x : a.v) s += x * x;
  return std::sqrt(s);
}
DMat minus(const DMat& a, const DMat& b) {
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
    for (int j = 0; j < C; ++j) out(i, j) = from_d<T>(m(i, j));
  return out;
}
template <typename T, int R, int C>
DMat to_dmat(const la::Mat<T, R, C>& m) {
  DMat out(R, C);
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) out(i, j) = to_d(m(i, j));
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
double norm2_dyn(const DMat& a);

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

double parse_number(const std::string& text, int line) {
  if (text == "inf") return std::numeric_limits<double>::infinity();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') ADD_FAILURE() << "line " << line << ": not a number '" << text << "'";
  return v;
}

const std::vector<Case>& golden() {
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

std::vector<const Case*> cases_of(const std::string& family, const std::string& kind = "") {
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

void print_header() {
  std::cout << "[ linalg ] | kernel                       | build  | cases | SNR dB  | worst dB"
               " | max err LSB | bound use | worst case\n";
}

// Typed over the three builds.
template <typename B>
class LinalgGolden : public ::testing::Test {
 protected:
  void SetUp() override { fx::clear_overflow(); }
};
using Builds = ::testing::Types<FloatBuild, DoubleBuild, FixedBuild>;
/// Test names carry the build's name (float, double, fixed) instead of the type's.
struct BuildNames {
  template <typename T>
  static std::string GetName(int) {
    return T::kName;
  }
};
TYPED_TEST_SUITE(LinalgGolden, Builds, BuildNames);

// ------------------------------------------------------------------------ products
// Bound of one element of c = a b computed with one rounding from stored inputs:
//   |c^ - c| <= e(c) + sum_k (|a_ik| e(b_kj) + |b_kj| e(a_ik) + e(a_ik) e(b_kj)) + K u sum_k |a_ik b_kj|
// e(x) = store_err (1/2 LSB of x's format, or u |x|); the last term is the floating-point
// running sum (K roundings of partial sums of magnitude <= sum |a b|); 0 in fixed point,
// where the sum is exact and rounded once (e(c) = 1/2 LSB of the output).
template <typename TA, typename TB, typename TC>
double product_bound(const DMat& a, const DMat& b, const DMat& c, int i, int j) {
  double s = store_err<TC>(c(i, j));
  const int k_terms = a.cols;
  double abs_sum = 0.0;
  for (int k = 0; k < k_terms; ++k) {
    const double ea = store_err<TA>(a(i, k));
    const double eb = store_err<TB>(b(k, j));
    s += std::abs(a(i, k)) * eb + std::abs(b(k, j)) * ea + ea * eb;
    abs_sum += std::abs(a(i, k) * b(k, j));
  }
  const double u = std::max(unit_roundoff<TA>(), unit_roundoff<TC>());
  return s + (k_terms + 1) * u * abs_sum;
}

template <typename TA, typename TB, typename TC, int R, int K, int C>
void check_product_case(const Case& c, const DMat& a, const DMat& b, const DMat& ref, Stats& st) {
  const auto am = to_mat<TA, R, K>(a);
  const auto bm = to_mat<TB, K, C>(b);
  la::Mat<TC, R, C> out{};
  la::matmul(am, bm, out);
  // The transposed-operand variants sum in the same order: bit-identical.
  la::Mat<TA, K, R> at{};
  la::transpose(am, at);
  la::Mat<TB, C, K> bt{};
  la::transpose(bm, bt);
  la::Mat<TC, R, C> out_atb{}, out_abt{};
  la::matmul_at_b(at, bm, out_atb);
  la::matmul_a_bt(am, bt, out_abt);
  const DMat got = to_dmat(out);
  EXPECT_EQ(to_dmat(out_atb).v, got.v) << "matmul_at_b differs: " << c.where();
  EXPECT_EQ(to_dmat(out_abt).v, got.v) << "matmul_a_bt differs: " << c.where();
  st.add(got, ref, c.where());
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) {
      const double err = std::abs(got(i, j) - ref(i, j));
      st.err_lsb(err, lsb<TC>());
      st.check_bound(err, product_bound<TA, TB, TC>(a, b, ref, i, j), std::abs(ref(i, j)), c.where());
    }
  if constexpr (fx::is_fixed_v<TC>) {
    // One rounding: within 1/2 LSB of the exact product of the stored inputs (long double
    // holds the sums of products of raw values, < 2^63, exactly).
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < C; ++j) {
        long double exact = 0.0L;
        for (int k = 0; k < K; ++k)
          exact += static_cast<long double>(am(i, k).raw()) * static_cast<long double>(bm(k, j).raw());
        const long double exact_out = std::ldexp(exact, TC::kFracBits - TA::kFracBits - TB::kFracBits);
        EXPECT_LE(std::abs(static_cast<long double>(out(i, j).raw()) - exact_out), 0.5L)
            << "not a single rounding: " << c.where();
      }
  }
}

TYPED_TEST(LinalgGolden, ProductsMatchReference) {
  using B = TypeParam;
  print_header();
  struct Kind {
    const char* name;
    const char* kernel;
  };
  for (const Kind kind : {Kind{"JMiJt", "matmul J (M^-1 J^T)"}, Kind{"Mqdd", "matvec M qdd"},
                          Kind{"JtF", "matvec_t J^T F"}, Kind{"MM", "matmul M M' (NxN)"}}) {
    Stats st{kind.kernel, B::kName};
    for (const Case* c : cases_of("product", kind.name)) {
      const DMat& a = c->m("A");
      const DMat& b = c->m("B");
      const DMat& ref = c->m("C");
      const std::string k = kind.name;
      if (k == "JMiJt") {
        with_size<2, 3>(a.rows, [&](auto l) {
          with_size<2, 6>(a.cols, [&](auto n) {
            check_product_case<typename B::Jac, typename B::MassInvJt, typename B::TaskInvInertia,
                               decltype(l)::value, decltype(n)::value, decltype(l)::value>(*c, a, b, ref, st);
          });
        });
      } else if (k == "Mqdd") {
        with_size<2, 6>(a.rows, [&](auto n) {
          check_product_case<typename B::Mass, typename B::Accel, typename B::Torque, decltype(n)::value,
                             decltype(n)::value, 1>(*c, a, b, ref, st);
          // matvec is matmul on a column: same numbers.
          const auto am = to_mat<typename B::Mass, decltype(n)::value, decltype(n)::value>(a);
          const auto xv = to_mat<typename B::Accel, decltype(n)::value, 1>(b);
          la::Vec<typename B::Torque, decltype(n)::value> y{};
          la::matvec(am, xv, y);
          la::Mat<typename B::Torque, decltype(n)::value, 1> y2{};
          la::matmul(am, xv, y2);
          EXPECT_EQ(to_dmat(y).v, to_dmat(y2).v);
        });
      } else if (k == "JtF") {
        with_size<2, 6>(a.rows, [&](auto n) {
          check_product_case<typename B::Jac, typename B::Force, typename B::Torque, decltype(n)::value, 3,
                             1>(*c, a, b, ref, st);
          const auto jm = to_mat<typename B::Jac, 3, decltype(n)::value>(transposed(a));
          const auto fv = to_mat<typename B::Force, 3, 1>(b);
          la::Vec<typename B::Torque, decltype(n)::value> tau{};
          la::matvec_t(jm, fv, tau);
          la::Mat<typename B::Torque, decltype(n)::value, 1> tau2{};
          la::matmul_at_b(jm, fv, tau2);
          EXPECT_EQ(to_dmat(tau).v, to_dmat(tau2).v);
        });
      } else {
        with_size<2, 6>(a.rows, [&](auto n) {
          check_product_case<typename B::Mass, typename B::Mass, typename B::MassSq, decltype(n)::value,
                             decltype(n)::value, decltype(n)::value>(*c, a, b, ref, st);
        });
      }
    }
    st.print();
    EXPECT_GT(st.cases, 50) << kind.name;
    EXPECT_GE(st.snr_db(), kProductSnrBar_dB) << kind.kernel << " " << B::kName;
    EXPECT_FALSE(fx::overflowed()) << kind.kernel;
  }
}

// Bound of c = a^T s a in two rounded stages t = s a (TT), c = a^T t: per element
//   e(t_kj) <= e_T(t) + sum_l (|s_kl| e(a_lj) + |a_lj| e(s_kl)) + (K+1) u sum_l |s_kl a_lj|
//   e(c_ij) <= e_C(c) + sum_k (|a_ki| e(t_kj) + |t_kj| e(a_ki)) + (K+1) u sum_k |a_ki t_kj|
template <typename TA, typename TS, typename TT, typename TC>
DMat congruence_bound(const DMat& a, const DMat& s) {
  const DMat t = mul(s, a);
  DMat et(t.rows, t.cols);
  for (int k = 0; k < t.rows; ++k)
    for (int j = 0; j < t.cols; ++j) et(k, j) = product_bound<TS, TA, TT>(s, a, t, k, j);
  const DMat at = transposed(a);
  const DMat c = mul(at, t);
  const double u = std::max(unit_roundoff<TA>(), unit_roundoff<TC>());
  DMat bound(c.rows, c.cols);
  for (int i = 0; i < c.rows; ++i)
    for (int j = 0; j < c.cols; ++j) {
      double e = store_err<TC>(c(i, j));
      double abs_sum = 0.0;
      for (int k = 0; k < a.rows; ++k) {
        e += std::abs(a(k, i)) * et(k, j) + std::abs(t(k, j)) * store_err<TA>(a(k, i));
        abs_sum += std::abs(a(k, i) * t(k, j));
      }
      bound(i, j) = e + (a.rows + 1) * u * abs_sum;
    }
  return bound;
}

TYPED_TEST(LinalgGolden, SymmetricProductsMatchReferenceAndStaySymmetric) {
  using B = TypeParam;
  print_header();
  {
    Stats st{"congruence_t J^T Lambda J", B::kName};
    for (const Case* c : cases_of("congr", "JtLamJ")) {
      const DMat& a = c->m("A");
      const DMat& s = c->m("S");
      const DMat& ref = c->m("C");
      with_size<2, 3>(a.rows, [&](auto l) {
        with_size<2, 6>(a.cols, [&](auto n) {
          using TA = typename B::Jac;
          using TS = typename B::TaskInertia;
          using TT = typename B::LambdaJ;
          using TC = typename B::Mass;
          const auto am = to_mat<TA, decltype(l)::value, decltype(n)::value>(a);
          const auto sm = to_mat<TS, decltype(l)::value, decltype(l)::value>(s);
          la::Mat<TC, decltype(n)::value, decltype(n)::value> out{};
          la::congruence_t<TT>(am, sm, out);
          EXPECT_TRUE(exactly_symmetric(out)) << c->where();
          const DMat got = to_dmat(out);
          st.add(got, ref, c->where());
          const DMat bound = congruence_bound<TA, TS, TT, TC>(a, s);
          for (int i = 0; i < decltype(n)::value; ++i)
            for (int j = 0; j < decltype(n)::value; ++j) {
              // The lower triangle is the mirror of the upper: its bound is the upper's.
              const double err = std::abs(got(i, j) - ref(i, j));
              st.err_lsb(err, lsb<TC>());
              st.check_bound(err, bound(std::min(i, j), std::max(i, j)), std::abs(ref(i, j)),
                             c->where());
            }
          // congruence (a s a^T) on the transposed operand gives the same numbers.
          la::Mat<TA, decltype(n)::value, decltype(l)::value> at{};
          la::transpose(am, at);
          la::Mat<TC, decltype(n)::value, decltype(n)::value> out2{};
          la::congruence<TT>(at, sm, out2);
          EXPECT_EQ(to_dmat(out2).v, got.v) << c->where();
        });
      });
    }
    st.print();
    EXPECT_GT(st.cases, 50);
    EXPECT_GE(st.snr_db(), kProductSnrBar_dB);
  }
  for (const char* kind : {"JctJc", "J9tJ9"}) {
    Stats st{std::string("gram ") + (std::string(kind) == "JctJc" ? "J_c^T J_c (6xN)" : "J^T J (9x6)"),
             B::kName};
    for (const Case* c : cases_of("gram", kind)) {
      const DMat& a = c->m("A");
      const DMat& ref = c->m("C");
      with_size<6, 9>(a.rows, [&](auto r) {
        with_size<2, 6>(a.cols, [&](auto n) {
          using TA = typename B::Jac;
          using TC = typename B::JacSq;
          const auto am = to_mat<TA, decltype(r)::value, decltype(n)::value>(a);
          la::Mat<TC, decltype(n)::value, decltype(n)::value> out{};
          la::gram(am, out);
          EXPECT_TRUE(exactly_symmetric(out)) << c->where();
          const DMat got = to_dmat(out);
          st.add(got, ref, c->where());
          const DMat at = transposed(a);
          for (int i = 0; i < decltype(n)::value; ++i)
            for (int j = 0; j < decltype(n)::value; ++j) {
              const double err = std::abs(got(i, j) - ref(i, j));
              st.err_lsb(err, lsb<TC>());
              st.check_bound(err, product_bound<TA, TA, TC>(at, a, ref, i, j), std::abs(ref(i, j)),
                             c->where());
            }
        });
      });
    }
    st.print();
    EXPECT_GT(st.cases, 20);
    EXPECT_GE(st.snr_db(), kProductSnrBar_dB);
  }
  EXPECT_FALSE(fx::overflowed());
}

// ----------------------------------------------------------------------------- solves
// Normwise bound of x^ = M^-1 B per column b (first order; e = unit of the stored formats):
//   |x^ - x| <= |M^-1| ( |dM| |x| + |db| ) + |M^-1|^(1/2) |dy| + |dx|
// with (2-norms) |dM| <= N e_M (1 + 2 N g) -- the input rounding of M and a backward error of
// the factorisation, g = max|L_ij| max 1/L_jj bounding the rounding of each factor entry and
// of the reciprocal pivots --, |db| = sqrt(N) e_B, |dy| = sqrt(N) e_Y (1 + g) (each y_i rounded
// twice), |dx| = sqrt(N) e_X (1 + g). For floating point e_* = u |.| and the same expression.
template <typename B, int N, int K>
void check_spd_case(const Case& c, Stats& st, bool well) {
  using TM = typename B::Mass;
  using TB = typename B::Rhs;
  using TY = typename B::SolveMid;
  using TX = typename B::Sol;
  const DMat& m = c.m("M");
  const DMat& b = c.m("B");
  const DMat& ref = c.m("X");
  const auto mm = to_mat<TM, N, N>(m);
  const auto bm = to_mat<TB, N, K>(b);
  la::CholeskyFactor<TM, N> f{};
  const la::Status status = la::cholesky_factor(mm, from_d<TM>(kMinPivot_kgm2), f);
  la::Mat<TX, N, K> x{};
  la::cholesky_solve<TY>(f, bm, x);
  la::Mat<TX, N, K> x2{};
  EXPECT_EQ(la::spd_solve<TY>(mm, from_d<TM>(kMinPivot_kgm2), bm, x2), status);
  EXPECT_EQ(to_dmat(x2).v, to_dmat(x).v) << "spd_solve differs from factor + solve";
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j) EXPECT_TRUE(f.l(i, j) == la::ScalarOps<TM>::zero());
  EXPECT_TRUE(all_finite(x)) << c.where();
  if (!well) return;
  EXPECT_EQ(status, la::Status::kOk) << c.where();
  const DMat got = to_dmat(x);
  st.add(got, ref, c.where());
  // The bound's ingredients from the reference.
  const double norm_m = norm2_dyn(m);
  const double norm_minv = c.key("cond") / norm_m;
  const DMat l = to_dmat(f.l);
  double l_max = 0.0, inv_diag_max = 0.0;
  for (int i = 0; i < N; ++i) {
    inv_diag_max = std::max(inv_diag_max, to_d(f.inv_diag(i)));
    for (int j = 0; j <= i; ++j) l_max = std::max(l_max, std::abs(l(i, j)));
  }
  const double g = l_max * inv_diag_max;
  const double rn = std::sqrt(static_cast<double>(N));
  const double e_m = store_err<TM>(m.max_abs()) + 0.5 * lsb<TM>();
  const double d_m = N * e_m * (1.0 + 2.0 * N * g);
  for (int col = 0; col < K; ++col) {
    double x2n = 0.0, e2 = 0.0, b2n = 0.0;
    for (int i = 0; i < N; ++i) {
      x2n += ref(i, col) * ref(i, col);
      b2n += b(i, col) * b(i, col);
      const double e = got(i, col) - ref(i, col);
      e2 += e * e;
      st.err_lsb(std::abs(e), lsb<TX>());
    }
    const double xn = std::sqrt(x2n);
    const double bn = std::sqrt(b2n);
    const double d_b = rn * (store_err<TB>(bn) + 0.5 * lsb<TB>());
    const double d_y = rn * (store_err<TY>(bn * std::sqrt(norm_minv)) + 0.5 * lsb<TY>()) * (1.0 + g);
    const double d_x = rn * (store_err<TX>(xn) + 0.5 * lsb<TX>()) * (1.0 + g);
    const double bound = norm_minv * (d_m * xn + d_b) + std::sqrt(norm_minv) * d_y + d_x;
    st.check_bound(std::sqrt(e2), bound, xn, c.where() + " column " + std::to_string(col));
  }
}

// 2-norm of a small matrix (largest singular value): power iteration on a^T a in double,
// run to convergence (kPowerIterations is far more than these sizes need for 1e-12).
constexpr int kPowerIterations = 500;
double norm2_dyn(const DMat& a) {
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

TYPED_TEST(LinalgGolden, SpdSolveMatchesReference) {
  using B = TypeParam;
  print_header();
  Stats st{"spd_solve M X = [J^T|tau]", B::kName};
  Stats st_syn{"spd_solve synthetic 6x6", B::kName};
  int not_pd = 0;
  for (const Case* c : cases_of("spd")) {
    const DMat& m = c->m("M");
    const bool well = c->well();
    with_size<2, 6>(m.rows, [&](auto n) {
      Stats& s = c->kind == "M" ? st : st_syn;
      fx::clear_overflow();
      check_spd_case<B, decltype(n)::value, 4>(*c, s, well);
      if (well) {
        EXPECT_FALSE(fx::overflowed()) << c->where();
      }
    });
    if (c->kind == "semidefinite" || c->kind == "indefinite") {
      // Not positive definite: the status says so, the run completes, nothing is NaN.
      const auto mm = to_mat<typename B::Mass, 6, 6>(m);
      la::CholeskyFactor<typename B::Mass, 6> f{};
      EXPECT_EQ(la::cholesky_factor(mm, from_d<typename B::Mass>(kMinPivot_kgm2), f),
                la::Status::kNotPositiveDefinite)
          << c->where();
      ++not_pd;
    }
  }
  st.print();
  st_syn.print();
  EXPECT_GT(st.cases, 50);
  EXPECT_EQ(not_pd, 2);
  EXPECT_GE(st.snr_db(), kSolveSnrBar_dB);
  EXPECT_GE(st_syn.snr_db(), kSolveSnrBar_dB);
}

// ------------------------------------------------------------------- symmetric inverse
// Per-element bound of Lambda^ = adj(S) / det(S) (first order, e = storage error):
//   |dLambda_ij| <= |Lambda|^2 l e_S (input rounding, |dS|_2 <= l e_S)
//                 + e_C / |det| (1 + |Lambda_ij| sum_j |S_0j|)   (rounded cofactors, 3 x 3)
//                 + e(Lambda_ij) + 2^-29 |Lambda_ij| (the normalised quotient)
//                 + 4 u |Lambda|^2 |S| (floating point: the minors and the determinant)
template <typename B, int L>
void check_syminv_case(const Case& c, Stats& st, int& singular_seen) {
  using TS = typename B::TaskInvInertia;
  using TC = typename B::Cofactor;
  using TL = typename B::TaskInertia;
  const DMat& s = c.m("S");
  const DMat& ref = c.m("Sinv");
  const auto sm = to_mat<TS, L, L>(s);
  la::Mat<TL, L, L> out{};
  fx::clear_overflow();
  la::Status status;
  if constexpr (L == 2) {
    status = la::sym_inverse2(sm, det_floor<TS>(kMinAbsDet2), out);
  } else {
    status = la::sym_inverse3<TC>(sm, det_floor<TS>(kMinAbsDet3), out);
  }
  EXPECT_TRUE(exactly_symmetric(out)) << c.where();
  EXPECT_TRUE(all_finite(out)) << c.where();
  const DMat got = to_dmat(out);
  const double cond = c.key("cond");
  if (c.kind == "singular") {
    EXPECT_EQ(status, la::Status::kSingular) << c.where();
    ++singular_seen;
    return;
  }
  if (!c.well()) {
    // Near-singular: either flagged (status, or saturation with the overflow flag) or within
    // the bound below.
    if (status != la::Status::kOk || fx::overflowed()) return;
  }
  EXPECT_EQ(status, la::Status::kOk) << c.where();
  EXPECT_FALSE(fx::overflowed()) << c.where();
  const double norm_inv = norm2_dyn(ref);
  double det = 0.0;
  if constexpr (L == 2) {
    det = s(0, 0) * s(1, 1) - s(0, 1) * s(1, 0);
  } else {
    det = s(0, 0) * (s(1, 1) * s(2, 2) - s(1, 2) * s(2, 1)) - s(0, 1) * (s(1, 0) * s(2, 2) - s(1, 2) * s(2, 0)) +
          s(0, 2) * (s(1, 0) * s(2, 1) - s(1, 1) * s(2, 0));
  }
  double row0 = 0.0;
  for (int j = 0; j < L; ++j) row0 += std::abs(s(0, j));
  const double e_s = store_err<TS>(s.max_abs());
  const double e_c = (L == 3) ? store_err<TC>(s.max_abs() * s.max_abs()) : 0.0;
  const double u = unit_roundoff<TS>();
  const double kQuotientRel = std::ldexp(1.0, -29);
  if (c.well()) st.add(got, ref, c.where());
  for (int i = 0; i < L; ++i)
    for (int j = 0; j < L; ++j) {
      const double lij = std::abs(ref(i, j));
      const double bound = norm_inv * norm_inv * L * e_s + e_c / std::abs(det) * (1.0 + lij * row0) +
                           store_err<TL>(lij) + kQuotientRel * lij + 4.0 * u * norm_inv * cond;
      const double err = std::abs(got(i, j) - ref(i, j));
      if (c.well()) st.err_lsb(err, lsb<TL>());
      st.check_bound(err, bound, lij, c.where());
    }
}

TYPED_TEST(LinalgGolden, SymmetricInverseMatchesReference) {
  using B = TypeParam;
  print_header();
  for (int l : {2, 3}) {
    Stats st{std::string("sym_inverse") + std::to_string(l) + " Lambda", B::kName};
    int singular_seen = 0;
    for (const Case* c : cases_of("syminv")) {
      if (static_cast<int>(c->key("l")) != l) continue;
      if (l == 2) check_syminv_case<B, 2>(*c, st, singular_seen);
      if (l == 3) check_syminv_case<B, 3>(*c, st, singular_seen);
    }
    st.print();
    EXPECT_GT(st.cases, 50);
    EXPECT_EQ(singular_seen, 1);
    EXPECT_GE(st.snr_db(), kSolveSnrBar_dB) << st.kernel;
  }
}

// --------------------------------------------------------------------- pseudo-inverse
// Normwise bound of the pseudo-inverse (first order, rank kept; Wedin: |dA^+|_2 <= mu |A^+|_2^2
// |dA|_2 with mu = sqrt(2) for full rank, (1 + sqrt 5)/2 in general), Frobenius on the left:
//   |P^ - P|_F <= sqrt(r) (mu S |dA| + |P| e_V) + sqrt(R C) e_P
// S = max over the kept singular values of 1 / (sigma^2 + lambda^2) (= |A^+|^2 undamped; for
// the damped inverse |d/dsigma (sigma / (sigma^2 + lambda^2))| <= 1 / (sigma^2 + lambda^2)),
// |dA| <= sqrt(R C) e_A (1 + sweeps (C - 1)): the input rounding and one rounding of every
// entry per rotation; e_V = C (sweeps (C - 1) (2^-29 + 5.4e-10)): the rotations' rounding in
// Q28 and the sin/cos error; e_P the output's rounding, once per element and once per term
// w_ij = v_ij / |b_j| (in the output format), plus u's rounding (Q28) times w <= S^(1/2)
// (floating point: e_A = u |A|, e_V = 4 C sweeps (C - 1) u, e_P = u |P| (1 + C)).
template <typename B, int R, int C>
void check_pinv_case(const Case& c, Stats& st, Stats& st_rank, bool damped) {
  using TA = typename B::Jac;
  using TP = typename B::Pinv;
  const DMat& a = c.m("A");
  const DMat& ref = c.m("P");
  const auto am = to_mat<TA, R, C>(a);
  la::Mat<TP, C, R> out{};
  fx::clear_overflow();
  const TA tol = from_d<TA>(kRankTol);
  const int rank = damped ? la::pinv_damped(am, tol, from_d<TA>(c.key("damping")), out)
                          : la::pinv(am, tol, out);
  EXPECT_EQ(rank, static_cast<int>(c.key("rank"))) << c.where();
  EXPECT_FALSE(fx::overflowed()) << c.where();
  EXPECT_TRUE(all_finite(out)) << c.where();
  const DMat got = to_dmat(out);
  if (static_cast<int>(c.key("rank")) < std::min(R, C)) st_rank.add(got, ref, c.where());
  if (!c.well()) return;
  st.add(got, ref, c.where());
  constexpr int kCols = std::min(R, C);
  const int sweeps = la::jacobi_sweeps(kCols);
  const double rot_per_col = sweeps * (kCols - 1.0);
  // Sensitivity max over the kept j of 1 / (sigma_j^2 + lambda^2): |A^+|^2 undamped; for the
  // damped inverse the derivative of sigma / (sigma^2 + lambda^2), which |P|^2 understates.
  const DMat& sigma = c.m("sigma");
  const double lambda = damped ? c.key("damping") : 0.0;
  double sensitivity = 0.0;
  for (double sj : sigma.v)
    if (sj > kRankTol) sensitivity = std::max(sensitivity, 1.0 / (sj * sj + lambda * lambda));
  const double norm_p = norm2_dyn(ref);
  const double rc = std::sqrt(static_cast<double>(R * C));
  const double u = unit_roundoff<TA>();
  const double e_a = store_err<TA>(a.max_abs()) + 2.0 * u * frobenius(a) / rc;
  const double d_a = rc * e_a * (1.0 + rot_per_col);
  const double e_v = fx::is_fixed_v<TA> ? kCols * rot_per_col * (std::ldexp(1.0, -29) + 5.4e-10)
                                        : 4.0 * kCols * rot_per_col * u;
  // Output: one rounding of each element, plus the rounding of the kCols terms w_ij = v_ij /
  // |b_j| (in the output format) and of u_kj (Q28, times w <= sqrt(sensitivity)).
  const double e_p = (1.0 + kCols) * store_err<TP>(ref.max_abs()) + kCols * u * ref.max_abs() +
                     (fx::is_fixed_v<TA> ? kCols * std::sqrt(sensitivity) * std::ldexp(1.0, -29) : 0.0);
  const double kMu = (1.0 + std::sqrt(5.0)) / 2.0;
  const double r = std::sqrt(c.key("rank"));
  const double bound = r * (kMu * sensitivity * d_a + norm_p * e_v) + rc * e_p;
  const double err = frobenius(minus(got, ref));
  for (std::size_t i = 0; i < got.v.size(); ++i) st.err_lsb(std::abs(got.v[i] - ref.v[i]), lsb<TP>());
  st.check_bound(err, bound, frobenius(ref), c.where());
}

template <typename B>
void run_pinv_family(bool damped) {
  print_header();
  struct Kind {
    const char* name;
    const char* kernel;
  };
  const std::string prefix = damped ? "pinv_damped " : "pinv ";
  for (const Kind kind : {Kind{"Je3", "J_e (3xN)"}, Kind{"Je2", "J_e xy (2xN)"}, Kind{"Jc", "J_c (6xN)"},
                          Kind{"J9", "3 points (9x6)"}, Kind{"J9link6", "3 on link 6 (9x6, rank 3)"}}) {
    Stats st{prefix + kind.kernel, B::kName};
    Stats st_rank{prefix + kind.kernel + " rank-def.", B::kName};
    for (const Case* c : cases_of(damped ? "dpinv" : "pinv", kind.name)) {
      const DMat& a = c->m("A");
      with_size<2, 9>(a.rows, [&](auto r) {
        with_size<2, 6>(a.cols, [&](auto n) {
          constexpr int kR = decltype(r)::value;
          if constexpr (kR == 2 || kR == 3 || kR == 6 || kR == 9) {
            check_pinv_case<B, kR, decltype(n)::value>(*c, st, st_rank, damped);
          }
        });
      });
    }
    st.print();
    if (st_rank.cases > 0) st_rank.print();
    EXPECT_GT(st.cases, 20) << kind.name;
    EXPECT_GE(st.snr_db(), kSolveSnrBar_dB) << st.kernel << " " << B::kName;
  }
}

TYPED_TEST(LinalgGolden, PseudoInverseMatchesReferenceAndFindsRank) { run_pinv_family<TypeParam>(false); }
TYPED_TEST(LinalgGolden, DampedPseudoInverseMatchesReference) { run_pinv_family<TypeParam>(true); }

TEST(LinalgGoldenFixed, SingularMiddleOfLink4HasRank5) {
  // fig8/fig9: J_c with the virtual end-point in the middle of link 4 at Q0_SIX.
  int seen = 0;
  for (const Case* c : cases_of("pinv", "Jc")) {
    if (c->label != "table1_6:q0_fig8_link4") continue;
    ++seen;
    EXPECT_EQ(static_cast<int>(c->key("rank")), 5);
    const auto a = to_mat<FixedBuild::Jac, 6, 6>(c->m("A"));
    la::Mat<FixedBuild::Pinv, 6, 6> p{};
    fx::clear_overflow();
    EXPECT_EQ(la::pinv(a, from_d<FixedBuild::Jac>(kRankTol), p), 5);
    EXPECT_FALSE(fx::overflowed());
    Stats st{"pinv J_c fig8 (rank 5)", "fixed"};
    st.add(to_dmat(p), c->m("P"), c->where());
    print_header();
    st.print();
    EXPECT_GE(st.snr_db(), kSolveSnrBar_dB);
  }
  EXPECT_EQ(seen, 1);
}

TEST(LinalgGoldenSigma, JacobiSvdMatchesReferenceSigma) {
  // The singular values of the double and fixed builds against numpy's.
  Stats st_d{"jacobi_svd sigma", "double"}, st_f{"jacobi_svd sigma", "fixed"};
  for (const Case* c : cases_of("pinv")) {
    const DMat& a = c->m("A");
    if (a.rows < a.cols || (a.rows != 6 && a.rows != 9)) continue;
    DMat ref = c->m("sigma");
    with_size<6, 9>(a.rows, [&](auto r) {
      with_size<2, 6>(a.cols, [&](auto n) {
        const auto s = singular_values<decltype(r)::value, decltype(n)::value>(a);
        DMat got(1, decltype(n)::value);
        for (int j = 0; j < decltype(n)::value; ++j) got(0, j) = s[static_cast<std::size_t>(j)];
        st_d.add(got, ref, c->where());
        const auto af = to_mat<FixedBuild::Jac, decltype(r)::value, decltype(n)::value>(a);
        la::Mat<FixedBuild::Jac, decltype(r)::value, decltype(n)::value> b{};
        la::Mat<la::UnitOf<FixedBuild::Jac>, decltype(n)::value, decltype(n)::value> v{};
        la::Vec<FixedBuild::Jac, decltype(n)::value> sig{};
        la::jacobi_svd(af, b, v, sig);
        std::vector<double> sf;
        for (int j = 0; j < decltype(n)::value; ++j) sf.push_back(to_d(sig(j)));
        std::sort(sf.rbegin(), sf.rend());
        for (int j = 0; j < decltype(n)::value; ++j) got(0, j) = sf[static_cast<std::size_t>(j)];
        st_f.add(got, ref, c->where());
      });
    });
  }
  print_header();
  st_d.print();
  st_f.print();
  EXPECT_GE(st_d.snr_db(), 250.0);
  EXPECT_GE(st_f.snr_db(), kSolveSnrBar_dB);
}

// --------------------------------------------------------------- Jacobi sweep count
/// pinv SNR over the well-conditioned golden cases of one kind at a given sweep count.
template <typename T, typename TP, int Sweeps, int R, int C>
void pinv_sweep_case(const Case& c, Stats& st) {
  const auto am = to_mat<T, R, C>(c.m("A"));
  la::Mat<TP, C, R> out{};
  la::pinv<Sweeps>(am, from_d<T>(kRankTol), out);
  st.add(to_dmat(out), c.m("P"), c.where());
}

/// The six-joint cases (C = 6) of one kind, R rows.
template <typename T, typename TP, int Sweeps, int R>
double pinv_snr_at(const char* kind) {
  Stats st{"", ""};
  for (const Case* c : cases_of("pinv", kind)) {
    if (!c->well() || c->m("A").rows != R || c->m("A").cols != 6) continue;
    pinv_sweep_case<T, TP, Sweeps, R, 6>(*c, st);
  }
  return st.snr_db();
}

template <typename T, typename TP, int R, int... S>
std::vector<double> pinv_snr_by_sweeps(const char* kind, std::integer_sequence<int, S...>) {
  return {pinv_snr_at<T, TP, S, R>(kind)...};
}

TEST(LinalgJacobiSweeps, ChosenCountReachesFullAccuracy) {
  // SNR of the pseudo-inverse of the six-joint Jacobians (3 x 6, 6 x 6, 9 x 6) against
  // float64 for 1..10 sweeps: the chosen jacobi_sweeps()
  // must be within 0.5 dB of 10 sweeps in fixed point, and at full double precision.
  using Sweeps = std::integer_sequence<int, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10>;
  struct Kind {
    const char* name;
    int rows;
    int cols_rotated;  // columns the rotations act on (min(R, C))
  };
  std::cout << "[ linalg ] | sweeps | kind | build | SNR dB at 1..10 sweeps\n";
  for (const Kind kind : {Kind{"Je3", 3, 3}, Kind{"Jc", 6, 6}, Kind{"J9", 9, 6}}) {
    std::vector<double> fixed, dbl;
    with_size<3, 9>(kind.rows, [&](auto r) {
      constexpr int kR = decltype(r)::value;
      if constexpr (kR == 3 || kR == 6 || kR == 9) {
        fixed = pinv_snr_by_sweeps<FixedBuild::Jac, FixedBuild::Pinv, kR>(kind.name, Sweeps{});
        dbl = pinv_snr_by_sweeps<double, double, kR>(kind.name, Sweeps{});
      }
    });
    for (const auto& [name, v] : {std::pair<const char*, const std::vector<double>&>{"fixed", fixed},
                                  std::pair<const char*, const std::vector<double>&>{"double", dbl}}) {
      std::cout << "[ linalg ] | sweeps | " << kind.name << " | " << name << " |";
      for (double x : v) std::printf(" %6.1f", x);
      std::cout << std::endl;
    }
    const int chosen = la::jacobi_sweeps(kind.cols_rotated);
    ASSERT_GE(chosen, 1);
    ASSERT_LE(chosen, 10);
    const std::size_t idx = static_cast<std::size_t>(chosen - 1);
    EXPECT_GE(fixed[idx], fixed.back() - 0.5) << kind.name;
    EXPECT_GE(dbl[idx], 250.0) << kind.name;
    std::cout << "[ linalg ] | sweeps | " << kind.name << " | chosen " << chosen << std::endl;
  }
}

// ------------------------------------------------------------------ random properties
/// Random orthogonal n x n (QR of a Gaussian matrix by modified Gram-Schmidt).
DMat random_orthogonal(std::mt19937_64& rng, int n) {
  std::normal_distribution<double> g(0.0, 1.0);
  DMat q(n, n);
  for (double& x : q.v) x = g(rng);
  for (int j = 0; j < n; ++j) {
    for (int k = 0; k < j; ++k) {
      double d = 0.0;
      for (int i = 0; i < n; ++i) d += q(i, j) * q(i, k);
      for (int i = 0; i < n; ++i) q(i, j) -= d * q(i, k);
    }
    double nn = 0.0;
    for (int i = 0; i < n; ++i) nn += q(i, j) * q(i, j);
    nn = std::sqrt(nn);
    for (int i = 0; i < n; ++i) q(i, j) /= nn;
  }
  return q;
}
/// U diag(sigma) V^T, R x C.
DMat with_singular_values(std::mt19937_64& rng, int r, int c, const std::vector<double>& sigma) {
  const DMat u = random_orthogonal(rng, r);
  const DMat v = random_orthogonal(rng, c);
  DMat a(r, c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) {
      double s = 0.0;
      for (std::size_t k = 0; k < sigma.size(); ++k)
        s += u(i, static_cast<int>(k)) * sigma[k] * v(j, static_cast<int>(k));
      a(i, j) = s;
    }
  return a;
}
/// Log-uniform singular values from smax down to smax / cond.
std::vector<double> spread(std::mt19937_64& rng, int n, double smax, double cond) {
  std::uniform_real_distribution<double> uu(0.0, 1.0);
  std::vector<double> s(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) s[static_cast<std::size_t>(i)] = smax * std::pow(cond, -uu(rng));
  s[0] = smax;
  s[static_cast<std::size_t>(n - 1)] = smax / cond;
  return s;
}

constexpr int kRandomTrials = 200;
// A rank threshold below the smallest singular value (1e-6) of the damping test: 2 LSB of the
// fixed-point Jacobian format, Q25.
constexpr double kTinyRankTol = 6e-8;
constexpr double kPropCondMax = 1e3;  // random property inputs: cond <= 1e3

template <typename B>
class LinalgProperties : public ::testing::Test {
 protected:
  void SetUp() override { fx::clear_overflow(); }
};
TYPED_TEST_SUITE(LinalgProperties, Builds, BuildNames);

// A A^-1 ~ I for SPD A (6 x 6, eigenvalues in [10/cond, 10] kg m^2, cond <= 1e3):
//   |A X^ - I|_max <= |A| |X^ - A^-1| <= cond(A) N^2 (e_A (1 + 2 N g) / |A| + e_X |A|) with the
// storage errors e (1/2 LSB of Mass and Sol, or u |.|), g <= sqrt(cond) the factor growth.
TYPED_TEST(LinalgProperties, SpdSolveInvertsRandomSpd) {
  using B = TypeParam;
  using TM = typename B::Mass;
  using TX = typename B::Sol;
  constexpr int N = 6;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> lc(0.0, 3.0);
  double worst_use = 0.0, worst_resid = 0.0;
  for (int t = 0; t < kRandomTrials; ++t) {
    const double cond = std::pow(10.0, lc(rng));
    DMat sym(N, N);  // Q diag(s) Q^T
    const DMat q = random_orthogonal(rng, N);
    const auto s = spread(rng, N, 10.0, cond);
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) {
        double v = 0.0;
        for (int k = 0; k < N; ++k) v += q(i, k) * s[static_cast<std::size_t>(k)] * q(j, k);
        sym(i, j) = v;
      }
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < i; ++j) sym(i, j) = sym(j, i);
    DMat eye(N, N);
    for (int i = 0; i < N; ++i) eye(i, i) = 1.0;
    const auto am = to_mat<TM, N, N>(sym);
    la::Mat<TX, N, N> x{};
    la::Mat<TM, N, N> id = to_mat<TM, N, N>(eye);
    EXPECT_EQ(la::spd_solve<TX>(am, from_d<TM>(kMinPivot_kgm2), id, x), la::Status::kOk);
    const DMat resid = minus(mul(to_dmat(am), to_dmat(x)), eye);
    const double r = resid.max_abs();
    const double e_a = store_err<TM>(10.0) + 0.5 * lsb<TM>();
    const double e_x = store_err<TX>(10.0 / (10.0 / cond)) + 0.5 * lsb<TX>();
    const double g = std::sqrt(cond);
    const double bound = cond * N * N * (e_a * (1.0 + 2.0 * N * g) / 10.0 + e_x * 10.0);
    EXPECT_LE(r, bound) << "trial " << t << " cond " << cond;
    worst_use = std::max(worst_use, r / bound);
    worst_resid = std::max(worst_resid, r);
  }
  std::printf("[ linalg ] | property | %-6s | spd_solve 6x6: max |A X - I| = %.3g, bound use %.3f\n",
              B::kName, worst_resid, worst_use);
  EXPECT_FALSE(fx::overflowed());
}

// A A^-1 ~ I for symmetric 2 x 2 / 3 x 3 (eigenvalues in [2/cond, 2], cond <= 1e3, some
// indefinite): |A X^ - I|_max <= L |A| max|dX| with the per-element bound of
// check_syminv_case (|A^-1| = cond / 2).
TYPED_TEST(LinalgProperties, SymInverseInvertsRandomSymmetric) {
  using B = TypeParam;
  using TS = typename B::TaskInvInertia;
  using TL = typename B::TaskInertia;
  using TC = typename B::Cofactor;
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> lc(0.0, 3.0);
  std::bernoulli_distribution neg(0.2);
  for (int l : {2, 3}) {
    double worst_use = 0.0, worst_resid = 0.0;
    for (int t = 0; t < kRandomTrials; ++t) {
      const double cond = std::pow(10.0, lc(rng));
      const DMat q = random_orthogonal(rng, l);
      auto s = spread(rng, l, 2.0, cond);
      if (neg(rng)) s[1] = -s[1];
      DMat a(l, l);
      for (int i = 0; i < l; ++i)
        for (int j = 0; j <= i; ++j) {
          double v = 0.0;
          for (int k = 0; k < l; ++k) v += q(i, k) * s[static_cast<std::size_t>(k)] * q(j, k);
          a(i, j) = v;
          a(j, i) = v;
        }
      DMat got, stored_a;
      la::Status status = la::Status::kOk;
      with_size<2, 3>(l, [&](auto lc_) {
        constexpr int L = decltype(lc_)::value;
        const auto am = to_mat<TS, L, L>(a);
        la::Mat<TL, L, L> x{};
        if constexpr (L == 2) {
          status = la::sym_inverse2(am, det_floor<TS>(kMinAbsDet2), x);
        } else {
          status = la::sym_inverse3<TC>(am, det_floor<TS>(kMinAbsDet3), x);
        }
        EXPECT_TRUE(exactly_symmetric(x));
        got = to_dmat(x);
        stored_a = to_dmat(am);
      });
      EXPECT_EQ(status, la::Status::kOk);
      DMat eye(l, l);
      for (int i = 0; i < l; ++i) eye(i, i) = 1.0;
      const double r = minus(mul(stored_a, got), eye).max_abs();
      const double inv_norm = cond / 2.0;
      const double e_s = store_err<TS>(2.0);
      const double e_c = l == 3 ? store_err<TC>(4.0) : 0.0;
      const double det = std::abs(s[0] * s[1] * (l == 3 ? s[2] : 1.0));
      const double dx = inv_norm * inv_norm * l * e_s + e_c / det * (1.0 + inv_norm * 2.0 * l) +
                        store_err<TL>(inv_norm) + std::ldexp(1.0, -29) * inv_norm +
                        4.0 * unit_roundoff<TS>() * inv_norm * inv_norm * 2.0;
      const double bound = l * 2.0 * dx;
      EXPECT_LE(r, bound) << "l " << l << " trial " << t << " cond " << cond;
      worst_use = std::max(worst_use, r / bound);
      worst_resid = std::max(worst_resid, r);
    }
    std::printf("[ linalg ] | property | %-6s | sym_inverse%d: max |A X - I| = %.3g, bound use %.3f\n",
                B::kName, l, worst_resid, worst_use);
  }
  EXPECT_FALSE(fx::overflowed());
}

// Rank of rank-deficient inputs (sigma_{r+1..} = 0 or 1e-7, the others in [0.01, 3]): the
// rank found equals r; Penrose A P A = A and P A P = P within a bound; |P| <= 1/rank_tol.
template <typename B, int R, int C>
void rank_trials(std::mt19937_64& rng, double& worst_penrose) {
  using TA = typename B::Jac;
  using TP = typename B::Pinv;
  constexpr int kMin = std::min(R, C);
  std::uniform_int_distribution<int> rank_dist(1, kMin);
  std::bernoulli_distribution tiny(0.5);
  for (int t = 0; t < kRandomTrials / 4; ++t) {
    const int rank = rank_dist(rng);
    auto s = spread(rng, kMin, 3.0, 300.0);
    std::sort(s.rbegin(), s.rend());
    for (int k = rank; k < kMin; ++k) s[static_cast<std::size_t>(k)] = tiny(rng) ? 1e-7 : 0.0;
    const DMat a = with_singular_values(rng, R, C, s);
    const auto am = to_mat<TA, R, C>(a);
    la::Mat<TP, C, R> p{};
    fx::clear_overflow();
    EXPECT_EQ(la::pinv(am, from_d<TA>(kRankTol), p), rank) << R << "x" << C;
    EXPECT_FALSE(fx::overflowed());
    EXPECT_TRUE(all_finite(p));
    const DMat ad = to_dmat(am);
    const DMat pd = to_dmat(p);
    // A P A - A: first order in the pinv error, |A|^2 |dP| with |dP| <= 1e-4 |A^+| (80 dB).
    const double apa = frobenius(minus(mul(mul(ad, pd), ad), ad));
    const double norm_pinv = 1.0 / s[static_cast<std::size_t>(rank - 1)];
    const double bound = 1e-4 * 9.0 * norm_pinv + 1e-5;
    EXPECT_LE(apa, bound) << R << "x" << C << " rank " << rank;
    worst_penrose = std::max(worst_penrose, apa / bound);
    EXPECT_LE(pd.max_abs(), 1.0 / kRankTol);
  }
}

TYPED_TEST(LinalgProperties, PseudoInverseFindsTheRankOfRankDeficientInputs) {
  using B = TypeParam;
  std::mt19937_64 rng(13);
  double worst = 0.0;
  rank_trials<B, 6, 6>(rng, worst);
  rank_trials<B, 9, 6>(rng, worst);
  rank_trials<B, 3, 6>(rng, worst);
  rank_trials<B, 2, 6>(rng, worst);
  rank_trials<B, 6, 3>(rng, worst);
  std::printf("[ linalg ] | property | %-6s | pinv rank found = true rank (6x6, 9x6, 3x6, 2x6, 6x3); "
              "|A P A - A| bound use %.3f\n", B::kName, worst);
}

// psd_pinv_factor on random symmetric PSD 3 x 3 matrices a = U diag(lambda) U^T (lambda_max
// = 4, cond <= 1e3 on the kept eigenvalues, rank 3, 2, 1 or 0 with the null space in a random,
// not axis-aligned, direction -- the fig9 case of the controller's G2): the rank found is the
// true rank, h h^T is the Moore-Penrose a^+ (from the eigendecomposition) to >= 80 dB over
// all trials and elements, and it is exactly symmetric. Also 6 x 6 (the kernel is generic).
/// The sums of ref^2 and (p - ref)^2 over a K x K p against ref, for p's SNR; with
/// Symmetry::kCheck, every p(i, j) is also expected to equal p(j, i) exactly.
struct SquaredSums {
  double ref = 0.0;
  double err = 0.0;
  double snr_db() const { return Stats::db(ref, err); }
};
enum class Symmetry { kCheck, kIgnore };
template <typename TP, int K>
void add_squared_errors(const la::Mat<TP, K, K>& p, const DMat& ref, Symmetry symmetry, SquaredSums& sums) {
  for (int i = 0; i < K; ++i)
    for (int j = 0; j < K; ++j) {
      if (symmetry == Symmetry::kCheck) {
        EXPECT_EQ(to_d(p(i, j)), to_d(p(j, i)));
      }
      const double e = to_d(p(i, j)) - ref(i, j);
      sums.ref += ref(i, j) * ref(i, j);
      sums.err += e * e;
    }
}

template <typename B, int K>
void psd_pinv_trials(std::mt19937_64& rng, double& worst_snr_db) {
  using T = typename B::Mass;  // Q22 in the fixed-point build: the controller's GramWork
  using TY = la::UnitOf<T>;
  std::uniform_int_distribution<int> rank_of(0, K);
  SquaredSums sums;
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    fx::clear_overflow();
    const int r = trial < 4 ? trial % (K + 1) : rank_of(rng);
    const DMat u = random_orthogonal(rng, K);
    std::vector<double> lam = spread(rng, K, 4.0, kPropCondMax);
    for (int k = r; k < K; ++k) lam[static_cast<std::size_t>(k)] = 0.0;
    DMat a(K, K), ref(K, K);
    for (int i = 0; i < K; ++i)
      for (int j = 0; j < K; ++j)
        for (int k = 0; k < r; ++k) {
          const double l = lam[static_cast<std::size_t>(k)];
          a(i, j) += u(i, k) * l * u(j, k);
          ref(i, j) += u(i, k) * u(j, k) / l;
        }
    double tr = 0.0;
    for (int i = 0; i < K; ++i) tr += a(i, i);
    const auto am = to_mat<T, K, K>(a);
    la::Mat<T, K, K> h{};
    const int rank = la::psd_pinv_factor<TY>(am, from_d<T>(std::max(1e-5 * tr, 1e-6)), h);
    EXPECT_EQ(rank, r) << "trial " << trial;
    EXPECT_FALSE(fx::overflowed()) << "trial " << trial;
    la::Mat<typename B::TaskInertia, K, K> p{};  // a^+ <= 1 / lambda_min = 250: Q18
    la::gram_a_at<typename B::TaskInertia>(h, p);
    EXPECT_FALSE(fx::overflowed()) << "trial " << trial;
    add_squared_errors(p, ref, Symmetry::kCheck, sums);
  }
  const double snr = sums.snr_db();
  worst_snr_db = std::min(worst_snr_db, snr);
  EXPECT_GE(snr, kSolveSnrBar_dB) << K << " x " << K;
}

TYPED_TEST(LinalgProperties, PsdPseudoInverseIsMoorePenroseAndFindsTheRank) {
  using B = TypeParam;
  std::mt19937_64 rng(29);
  double worst = 1e9;
  psd_pinv_trials<B, 3>(rng, worst);
  psd_pinv_trials<B, 6>(rng, worst);
  std::printf("[ linalg ] | property | %-6s | psd_pinv_factor: rank found = true rank (3x3, 6x6, "
              "random null space); h h^T vs Moore-Penrose SNR %.1f dB\n", B::kName, worst);
}

// psd_pinv_factor's rank cap: a = U diag(4, 1, 1e-4) U^T (its third eigenvalue above
// rank_tol: the rounding noise a Gram matrix of more rows than free joints carries) with
// max_rank 2 keeps two pivots, and h h^T is the pseudo-inverse of the rank-2 part to the
// perturbation's order (1e-4 of the second eigenvalue: >= 60 dB); max_rank 0 gives rank 0 and
// h = 0; max_rank 3 keeps the noise (rank 3).
TYPED_TEST(LinalgProperties, PsdPseudoInverseKeepsAtMostMaxRankPivots) {
  using B = TypeParam;
  using T = typename B::Mass;
  using TY = la::UnitOf<T>;
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 50; ++trial) {
    const DMat u = random_orthogonal(rng, 3);
    const double lam[3] = {4.0, 1.0, 1e-4};
    DMat a(3, 3), ref(3, 3);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) {
          a(i, j) += u(i, k) * lam[k] * u(j, k);
          if (k < 2) ref(i, j) += u(i, k) * u(j, k) / lam[k];
        }
    const auto am = to_mat<T, 3, 3>(a);
    const T tol = from_d<T>(1e-5 * 5.0);
    la::Mat<T, 3, 3> h{};
    EXPECT_EQ(la::psd_pinv_factor<TY>(am, tol, h), 3) << "trial " << trial;
    EXPECT_EQ(la::psd_pinv_factor<TY>(am, tol, h, 3), 3) << "trial " << trial;
    EXPECT_EQ(la::psd_pinv_factor<TY>(am, tol, h, 0), 0) << "trial " << trial;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) EXPECT_EQ(to_d(h(i, j)), 0.0) << "trial " << trial;
    ASSERT_EQ(la::psd_pinv_factor<TY>(am, tol, h, 2), 2) << "trial " << trial;
    la::Mat<typename B::TaskInertia, 3, 3> p{};
    la::gram_a_at<typename B::TaskInertia>(h, p);
    SquaredSums sums;
    add_squared_errors(p, ref, Symmetry::kIgnore, sums);
    EXPECT_GE(sums.snr_db(), 60.0) << "trial " << trial;
  }
}

// psd_pinv_factor where the pivots tie and the unit factor's entries reach their bound of 1
// (the 3 x 3 path's W at its largest): a = f f^T for f = (1, 1, 1) and (1, -1, 1) (rank 1,
// a^+ = a / 9, |W|_F^2 = 2) and a = 3 I - 1 1^T (rank 2, null space (1, 1, 1), a^+ = a / 9,
// every pivot a tie), each also scaled by 1/4 and 4: the rank, h h^T = a^+ to >= 80 dB with
// no overflow, exactly symmetric.
TYPED_TEST(LinalgProperties, PsdPseudoInverseOfTiedPivotsIsMoorePenrose) {
  using B = TypeParam;
  using T = typename B::Mass;
  using TY = la::UnitOf<T>;
  const double ones[3] = {1.0, 1.0, 1.0};
  const double alternating[3] = {1.0, -1.0, 1.0};
  double worst = 1e9;
  for (int c = 0; c < 3; ++c) {
    for (double scale : {0.25, 1.0, 4.0}) {
      DMat a(3, 3), ref(3, 3);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          const double v = c == 0 ? ones[i] * ones[j]
                         : c == 1 ? alternating[i] * alternating[j]
                                  : (i == j ? 3.0 : 0.0) - 1.0;
          a(i, j) = scale * v;
          ref(i, j) = v / (9.0 * scale);  // (s a)^+ = a^+ / s, a^+ = a / 9
        }
      fx::clear_overflow();
      la::Mat<T, 3, 3> h{};
      EXPECT_EQ(la::psd_pinv_factor<TY>(to_mat<T, 3, 3>(a), from_d<T>(1e-5 * scale), h), c == 2 ? 2 : 1)
          << "case " << c << " scale " << scale;
      la::Mat<typename B::TaskInertia, 3, 3> p{};
      la::gram_a_at<typename B::TaskInertia>(h, p);
      EXPECT_FALSE(fx::overflowed()) << "case " << c << " scale " << scale;
      SquaredSums sums;
      add_squared_errors(p, ref, Symmetry::kCheck, sums);
      const double snr = sums.snr_db();
      worst = std::min(worst, snr);
      EXPECT_GE(snr, kSolveSnrBar_dB) << "case " << c << " scale " << scale;
    }
  }
  std::printf("[ linalg ] | property | %-6s | psd_pinv_factor of tied pivots (rank 1, 2): h h^T vs "
              "Moore-Penrose SNR %.1f dB\n", B::kName, worst);
}

// Near-singular (sigma_min = 1e-6, below rank_tol) and damped: the damped inverse stays
// within 1/(2 lambda) whatever the conditioning and without the rank threshold doing it.
TYPED_TEST(LinalgProperties, DampingBoundsTheSolution) {
  using B = TypeParam;
  using TA = typename B::Jac;
  using TP = typename B::Pinv;
  std::mt19937_64 rng(14);
  double worst = 0.0;
  for (double lambda : {0.01, 0.1}) {
    for (int t = 0; t < kRandomTrials / 4; ++t) {
      auto s = spread(rng, 6, 3.0, 3e6);  // sigma_min = 1e-6
      const DMat a = with_singular_values(rng, 6, 6, s);
      const auto am = to_mat<TA, 6, 6>(a);
      la::Mat<TP, 6, 6> p{};
      fx::clear_overflow();
      // rank_tol below every sigma: damping, not the threshold, bounds P.
      const int rank = la::pinv_damped(am, from_d<TA>(kTinyRankTol), from_d<TA>(lambda), p);
      EXPECT_GE(rank, 5);
      EXPECT_FALSE(fx::overflowed());
      const double n2 = norm2_dyn(to_dmat(p));
      const double bound = 1.0 / (2.0 * lambda) * (1.0 + 1e-4);
      EXPECT_LE(n2, bound) << "lambda " << lambda;
      worst = std::max(worst, n2 * 2.0 * lambda);
    }
  }
  std::printf("[ linalg ] | property | %-6s | pinv_damped: max |P|_2 2 lambda = %.6f (<= 1)\n", B::kName,
              worst);
}

// ----------------------------------------------------------------------------- edges
TEST(LinalgEdges, OverflowingProductSaturatesAndFlags) {
  using Q = fx::Fixed<20>;  // +-512
  la::Mat<Q, 2, 3> a{};
  la::Mat<Q, 3, 2> b{};
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) {
      a(i, j) = Q::max();
      b(j, i) = (i == 0) ? Q::max() : Q::lowest();
    }
  la::Mat<Q, 2, 2> c{};
  fx::clear_overflow();
  la::matmul(a, b, c);  // 3 * 512^2 >> 512: saturates, sign kept
  EXPECT_TRUE(fx::overflowed());
  EXPECT_EQ(c(0, 0).raw(), fx::kRawMax);
  EXPECT_EQ(c(0, 1).raw(), fx::kRawMin);
  // The same sum into a format that holds it: exact (the accumulator's headroom: 9 full-scale
  // terms, 2^61.2 < 2^63), no flag.
  la::Mat<Q, 1, 9> wa{};
  la::Mat<Q, 9, 1> wb{};
  for (int k = 0; k < 9; ++k) {
    wa(0, k) = Q::max();
    wb(k, 0) = Q::max();
  }
  la::Mat<fx::Fixed<0>, 1, 1> wc{};
  fx::clear_overflow();
  la::matmul(wa, wb, wc);
  EXPECT_FALSE(fx::overflowed());
  const long double exact = 9.0L * std::ldexp(static_cast<long double>(fx::kRawMax), -20) *
                            std::ldexp(static_cast<long double>(fx::kRawMax), -20);
  EXPECT_LE(std::abs(static_cast<long double>(wc(0, 0).raw()) - exact), 0.5L);
  // A product just inside the range does not flag.
  la::Mat<Q, 1, 1> x{}, y{}, z{};
  x(0, 0) = fx::from_double<20>(22.0);
  y(0, 0) = fx::from_double<20>(23.0);
  fx::clear_overflow();
  la::matmul(x, y, z);
  EXPECT_FALSE(fx::overflowed());
  EXPECT_EQ(fx::to_double(z(0, 0)), 506.0);
}

TEST(LinalgEdges, NonPositiveDefiniteReportsStatusAndStaysBounded) {
  using Q = fx::Fixed<22>;
  using QX = fx::Fixed<19>;  // +-1024: holds b / min_pivot = 1000
  la::Mat<Q, 3, 3> a{};
  a(0, 0) = fx::from_double<22>(1.0);
  a(1, 1) = fx::from_double<22>(-1.0);  // indefinite
  a(2, 2) = fx::from_double<22>(0.0);   // and singular
  la::Vec<Q, 3> b{};
  for (int i = 0; i < 3; ++i) b(i) = fx::from_double<22>(1.0);
  la::Vec<QX, 3> x{};
  fx::clear_overflow();
  EXPECT_EQ(la::spd_solve<QX>(a, fx::from_double<22>(kMinPivot_kgm2), b, x), la::Status::kNotPositiveDefinite);
  EXPECT_FALSE(fx::overflowed());
  // Pivots replaced by the floor: x = b / floor in the flagged rows, no garbage.
  EXPECT_EQ(fx::to_double(x(0)), 1.0);
  // 1 / (the stored floor) = 1 / l^2 with l = sqrt(floor) rounded in Q22: relative error
  // 2 (1/2 LSB) / l = 2^-22 / 0.0316 = 7.5e-6, plus the reciprocal's rounding.
  const double inv_floor = 1.0 / fx::to_double(fx::from_double<22>(kMinPivot_kgm2));
  const double rel_tol = std::ldexp(1.0, -22) / std::sqrt(kMinPivot_kgm2) + std::ldexp(1.0, -22);
  EXPECT_NEAR(fx::to_double(x(1)), inv_floor, rel_tol * inv_floor);
  EXPECT_NEAR(fx::to_double(x(2)), inv_floor, rel_tol * inv_floor);
  // Float: the same, and finite.
  la::Mat<float, 3, 3> af{};
  af(0, 0) = 1.0f;
  af(1, 1) = -1.0f;
  la::Vec<float, 3> bf{};
  for (int i = 0; i < 3; ++i) bf(i) = 1.0f;
  la::Vec<float, 3> xf{};
  EXPECT_EQ(la::spd_solve<float>(af, static_cast<float>(kMinPivot_kgm2), bf, xf), la::Status::kNotPositiveDefinite);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(std::isfinite(xf(i)));
}

TEST(LinalgEdges, SingularSymmetricInverseReportsStatusAndStaysBounded) {
  using QS = fx::Fixed<26>;
  using QL = fx::Fixed<18>;
  la::Mat<QS, 3, 3> a{};  // rank 1: all ones
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a(i, j) = QS::one();
  la::Mat<QL, 3, 3> inv{};
  fx::clear_overflow();
  EXPECT_EQ(la::sym_inverse3<fx::Fixed<25>>(a, fx::from_double<29>(kMinAbsDet3), inv), la::Status::kSingular);
  // Cofactors are 0 for a rank-1 matrix: the output is 0, not garbage.
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_EQ(inv(i, j).raw(), 0);
  EXPECT_FALSE(fx::overflowed());
  la::Mat<QS, 2, 2> z{};  // zero matrix
  la::Mat<QL, 2, 2> zi{};
  EXPECT_EQ(la::sym_inverse2(z, fx::from_double<29>(kMinAbsDet2), zi), la::Status::kSingular);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) EXPECT_EQ(zi(i, j).raw(), 0);
}

TEST(LinalgEdges, ZeroMatrixHasRankZeroAndZeroPseudoInverse) {
  la::Mat<fx::Fixed<25>, 3, 6> a{};
  la::Mat<fx::Fixed<19>, 6, 3> p{};
  fx::clear_overflow();
  EXPECT_EQ(la::pinv(a, fx::from_double<25>(kRankTol), p), 0);
  EXPECT_FALSE(fx::overflowed());
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_EQ(p(i, j).raw(), 0);
  la::Mat<double, 9, 6> ad{};
  la::Mat<double, 6, 9> pd{};
  EXPECT_EQ(la::pinv(ad, kRankTol, pd), 0);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 9; ++j) EXPECT_EQ(pd(i, j), 0.0);
}

TEST(LinalgGoldenCoverage, CoversEveryFamily) {
  std::map<std::string, int> n;
  for (const auto& c : golden()) ++n[c.family + "/" + c.kind];
  for (const char* fk : {"product/JMiJt", "product/Mqdd", "product/JtF", "product/MM", "congr/JtLamJ",
                         "gram/JctJc", "gram/J9tJ9", "spd/M", "spd/synthetic", "spd/semidefinite",
                         "spd/indefinite", "syminv/Lambda2", "syminv/Lambda3", "syminv/synthetic",
                         "syminv/singular", "pinv/Je3", "pinv/Je2", "pinv/Jc", "pinv/J9", "pinv/J9link6",
                         "dpinv/Je3", "dpinv/Jc", "dpinv/J9"})
    EXPECT_GT(n[fk], 0) << fk;
  // Near-singular inputs are there: ill-conditioned inverses and rank-deficient Jacobians.
  int ill = 0, rank_def = 0;
  for (const auto& c : golden()) {
    if (c.family == "syminv" && !c.well()) ++ill;
    if (c.family == "pinv" && c.key("rank") < std::min(c.m("A").rows, c.m("A").cols)) ++rank_def;
  }
  EXPECT_GT(ill, 10);
  EXPECT_GT(rank_def, 30);
}

// ------------------------------------------------- structured congruence, Cholesky inverse
/// Fixed-point matrices with seeded random entries in +-range (raw values).
template <typename T, int R, int C>
la::Mat<T, R, C> random_mat(std::mt19937& g, double range) {
  std::uniform_real_distribution<double> u(-range, range);
  la::Mat<T, R, C> m{};
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = fx::from_double<T::kFracBits>(u(g));
  return m;
}

TEST(LinalgStructure, StructuredCongruenceEqualsTheDenseOneBitForBit) {
  // What the first approach feeds it: Q^T D Q with D block diagonal (3 x 3 blocks) and
  // R^T X R with R upper triangular; the structure only skips exact zeros.
  using Q = fx::Fixed<24>;
  using T = fx::Fixed<20>;
  std::mt19937 g(9);
  for (int trial = 0; trial < 50; ++trial) {
    auto q = random_mat<Q, 6, 6>(g, 1.0);
    auto d = random_mat<Q, 6, 6>(g, 2.0);
    auto r = random_mat<Q, 6, 6>(g, 1.5);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        if (i / 3 != j / 3) d(i, j) = Q{};  // block diagonal
        d(j, i) = d(i, j);                  // symmetric
        if (i > j) r(i, j) = Q{};           // upper triangular
      }
    la::Mat<T, 6, 6> dense{}, block{}, dense_r{}, upper{};
    la::congruence_t<T>(q, d, dense);
    la::congruence_t<T, la::BlockDiagonal<3>>(q, d, block);
    la::congruence_t<T>(r, d, dense_r);
    la::congruence_t<T, la::UpperTriangular>(r, d, upper);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        EXPECT_EQ(block(i, j).raw(), dense(i, j).raw()) << trial << ": " << i << "," << j;
        EXPECT_EQ(upper(i, j).raw(), dense_r(i, j).raw()) << trial << ": " << i << "," << j;
      }
  }
  // And in floating point (the float build uses the same code).
  la::Mat<float, 6, 6> qf{}, df{}, out_dense{}, out_block{};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      qf(i, j) = static_cast<float>(std::sin(1.0 + i * 6 + j));
      df(i, j) = (i / 3 == j / 3) ? static_cast<float>(std::cos(1.0 + i + j)) : 0.0f;
    }
  la::congruence_t<float>(qf, df, out_dense);
  la::congruence_t<float, la::BlockDiagonal<3>>(qf, df, out_block);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) EXPECT_EQ(out_block(i, j), out_dense(i, j)) << i << "," << j;
}

TEST(LinalgStructure, CholeskyInverseIsTheSolveOfTheIdentityMirrored) {
  // cholesky_inverse: the lower triangle bit for bit cholesky_solve(f, I)'s, the upper one
  // its mirror (exactly symmetric), and a a^-1 = I to the formats' rounding.
  using W = fx::Fixed<24>;
  using Y = fx::Fixed<24>;
  using X = fx::Fixed<22>;
  std::mt19937 g(4);
  for (int trial = 0; trial < 50; ++trial) {
    const auto b = random_mat<W, 6, 6>(g, 0.5);
    la::Mat<W, 6, 6> a{}, id{};
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) {
        double sum = i == j ? 1.0 : 0.0;  // B B^T + I: SPD, cond <= ~10
        for (int k = 0; k < 6; ++k) sum += fx::to_double(b(i, k)) * fx::to_double(b(j, k));
        a(i, j) = fx::from_double<24>(sum);
      }
      id(i, i) = W::one();
    }
    la::CholeskyFactor<W, 6> f{};
    ASSERT_EQ(la::cholesky_factor(a, fx::from_double<24>(1e-6), f), la::Status::kOk);
    la::Mat<X, 6, 6> solved{}, inv{};
    la::cholesky_solve<Y>(f, id, solved);
    la::cholesky_inverse<Y>(f, inv);
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j <= i; ++j) EXPECT_EQ(inv(i, j).raw(), solved(i, j).raw()) << i << "," << j;
      for (int j = i + 1; j < 6; ++j) EXPECT_EQ(inv(i, j).raw(), inv(j, i).raw()) << i << "," << j;
      for (int j = 0; j < 6; ++j) {
        double sum = 0.0;
        for (int k = 0; k < 6; ++k) sum += fx::to_double(a(i, k)) * fx::to_double(inv(k, j));
        EXPECT_NEAR(sum, i == j ? 1.0 : 0.0, 1e-5) << trial << ": " << i << "," << j;
      }
    }
  }
}

}  // namespace
