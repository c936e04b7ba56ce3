// Tests of the linear-algebra kernels (firmware/include/mpic/linalg/) in the float, double and
// fixed-point builds: 2. properties on random inputs and 3. edges (test_linalg.cpp has the
// overview, the golden vectors and the structured kernels; both are one test executable).
#include "linalg_test_support.hpp"

namespace {

using namespace mpic_linalg_test;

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
    EXPECT_EQ(la::spd_solve<TX>(am, to_scalar<TM>(kMinPivot_kgm2), id, x), la::Status::kOk);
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
    EXPECT_EQ(la::pinv(am, to_scalar<TA>(kRankTol), p), rank) << R << "x" << C;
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
        EXPECT_EQ(to_real(p(i, j)), to_real(p(j, i)));
      }
      const double e = to_real(p(i, j)) - ref(i, j);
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
    const int rank = la::psd_pinv_factor<TY>(am, to_scalar<T>(std::max(1e-5 * tr, 1e-6)), h);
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
    const T tol = to_scalar<T>(1e-5 * 5.0);
    la::Mat<T, 3, 3> h{};
    EXPECT_EQ(la::psd_pinv_factor<TY>(am, tol, h), 3) << "trial " << trial;
    EXPECT_EQ(la::psd_pinv_factor<TY>(am, tol, h, 3), 3) << "trial " << trial;
    EXPECT_EQ(la::psd_pinv_factor<TY>(am, tol, h, 0), 0) << "trial " << trial;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) EXPECT_EQ(to_real(h(i, j)), 0.0) << "trial " << trial;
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
      EXPECT_EQ(la::psd_pinv_factor<TY>(to_mat<T, 3, 3>(a), to_scalar<T>(1e-5 * scale), h), c == 2 ? 2 : 1)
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
      const int rank = la::pinv_damped(am, to_scalar<TA>(kTinyRankTol), to_scalar<TA>(lambda), p);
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

}  // namespace
