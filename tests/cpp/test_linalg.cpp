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
//
// This file holds 1. and the structured kernels; test_linalg_properties.cpp holds 2. and 3.
// (two translation units of one test executable, so that they compile in parallel); both
// include linalg_test_support.hpp.
#include "linalg_test_support.hpp"

namespace {

using namespace mpic_linalg_test;

// Typed over the three builds.
template <typename B>
class LinalgGolden : public ::testing::Test {
 protected:
  void SetUp() override { fx::clear_overflow(); }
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
  const la::Status status = la::cholesky_factor(mm, to_scalar<TM>(kMinPivot_kgm2), f);
  la::Mat<TX, N, K> x{};
  la::cholesky_solve<TY>(f, bm, x);
  la::Mat<TX, N, K> x2{};
  EXPECT_EQ(la::spd_solve<TY>(mm, to_scalar<TM>(kMinPivot_kgm2), bm, x2), status);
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
    inv_diag_max = std::max(inv_diag_max, to_real(f.inv_diag(i)));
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
      EXPECT_EQ(la::cholesky_factor(mm, to_scalar<typename B::Mass>(kMinPivot_kgm2), f),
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
  const TA tol = to_scalar<TA>(kRankTol);
  const int rank = damped ? la::pinv_damped(am, tol, to_scalar<TA>(c.key("damping")), out)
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
    EXPECT_EQ(la::pinv(a, to_scalar<FixedBuild::Jac>(kRankTol), p), 5);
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
        for (int j = 0; j < decltype(n)::value; ++j) sf.push_back(to_real(sig(j)));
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
  la::pinv<Sweeps>(am, to_scalar<T>(kRankTol), out);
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
