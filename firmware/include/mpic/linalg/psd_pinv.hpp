// Moore-Penrose pseudo-inverse of a small symmetric positive semi-definite matrix (the
// controller's 3 x 3 Gram matrices: a level's G = C J Q J^T C^T, the Y^T Y of (52)) as a
// factor, a^+ = h h^T, from a rank-revealing Cholesky factorisation -- the same instructions
// for every input and every rank, no SVD.
//
// Method (docs/linalg.md, "PSD pseudo-inverse"):
//   1. Cholesky with diagonal pivoting, in the original coordinates: K steps; step k takes the
//      largest remaining diagonal d = r(p, p) of the residual r (initially a) among the rows
//      not taken yet (branch-free selects), keeps it iff d > rank_tol, and then
//      f_k = r(:, p) / sqrt(d) (zero if dropped) and r <- r - f_k f_k^T. Since the pivot is
//      the largest diagonal left, what is dropped is the whole residual, whose trace is at most
//      K rank_tol: a ~ F F^T with F = [f_0 .. f_{K-1}] of full column rank on the kept columns
//      (a permuted lower-trapezoidal factor).
//   2. a^+ = F (F^T F)^-2 F^T (Moore-Penrose for a = F F^T with F of full column rank:
//      the four Penrose conditions hold), i.e. a^+ = h h^T with h = F (F^T F)^-1. For a
//      full-rank a, h = F^-T (h h^T = a^-1). Two ways to h, by K:
//      K <= 3, no further square root and one reciprocal: in pivot order F = P [L1; L2] (P the
//      pivots' permutation, L1 the r x r lower-triangular kept block, L2 the dropped pivots'
//      rows), L1 = U1 Delta1 (U1 unit lower triangular, |U1| <= 1 since each pivot is the
//      largest diagonal left; Delta1 = diag(sqrt(d_k))) and W = L2 L1^-1, so F^T F =
//      L1^T (I + W^T W) L1 and h = P [I; W] (I + W^T W)^-1 L1^-T. With K <= 3, W
//      ((K - r) x r) has rank <= 1, so (I + W^T W)^-1 = I - s W^T W, s = 1 / (1 + |W|_F^2)
//      (Sherman-Morrison), and [I; W] (I + W^T W)^-1 = [I - s W^T W; s W]. The unit-padded
//      factor [U1 0; L2 Delta1^-1 I] has the inverse V = [U1^-1 0; -W I] (forward
//      substitution, products only), so W and L1^-1 = Delta1^-1 U1^-1 are V's blocks; all
//      of it is dimensionless (|V| <= 2, [I - s W^T W; s W] <= 1) until the kept columns are
//      scaled by 1/sqrt(d_k), the inverse roots of step 1.
//      K > 3: F^T F is factored by Cholesky with the dropped rows and columns replaced by
//      the identity (F's dropped columns are zero, so they stay zero in h): h^T =
//      (F^T F)^-1 F^T by one cholesky_solve with K right-hand sides.
// A pivot is also dropped once max_rank pivots are kept: a caller that knows a bound on the
// rank from the problem's dimensions (a Gram matrix of K rows over fewer free joints) keeps
// rounding noise out of the inverse that way, whatever its size relative to rank_tol.
// Returns the rank (kept pivots). rank_tol is absolute, in the units of a (an eigenvalue-like
// threshold: every kept pivot is >= the smallest eigenvalue, and a pivot at or below rank_tol
// means the residual's largest diagonal, hence its eigenvalues, are at most rank_tol).
//
// Fixed point: F and F^T F in T (a's format: |F_ij| <= sqrt(a_ii), (F^T F)_jj <= trace a);
// each f_k entry is one product with the rounded 1/sqrt(d); each residual update one exact
// product rounded once; for K > 3 the intermediate l^-1 F^T (orthonormal rows: |.| <= 1) in TY; h in TH
// (|h| <= 1/sqrt(smallest kept eigenvalue of a)); for K <= 3, V, s W^T W and the
// dimensionless h Delta1 in a Q26 (detail::RatioOf: |V| <= 2 and the entries of h Delta1 <= 4).
#pragma once

#include <cstdint>
#include <limits>
#include <type_traits>

#include "mpic/fixed/intmath.hpp"
#include "mpic/fixed/select.hpp"
#include "mpic/linalg/cholesky.hpp"
#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/products.hpp"
#include "mpic/linalg/scalar_ops.hpp"

namespace mpic::linalg {

namespace detail {
/// cond ? a : b for indices, without a branch (an opaque mask, mpic/fixed/select.hpp).
inline int select_index(bool cond, int a, int b) noexcept {
  return fx::detail::select_raw(cond, a, b);
}
/// The dimensionless working type of psd_pinv_factor's K <= 3 path: Q26 (+-8) in fixed
/// point, T itself in floating point.
template <typename T, typename Enable = void>
struct RatioOf {
  using type = T;
};
template <typename T>
struct RatioOf<T, std::enable_if_t<fx::is_fixed_v<T>>> {
  using type = fx::Fixed<kUnitFracBits - 2>;
};
/// 1 / den for an exact sum den >= 1 (psd_pinv_factor's 1 + |W|_F^2 <= 6), rounded once into
/// TR from den rounded to TR: intmath::reciprocal (a seed, Newton steps, no division, exact
/// rounding; 1 / 1 = 1 exactly) in fixed point.
template <typename TR>
TR inverse_of_sum_at_least_one(const Dot<TR, TR>& den) {
  if constexpr (fx::is_fixed_v<TR>) {
    bool overflow = false;
    const std::int32_t raw = fx::intmath::reciprocal(den.template result<TR>().raw(), TR::kFracBits, overflow);
    fx::note_overflow(overflow);
    return TR::from_raw_unchecked(raw);
  } else {
    return TR(1) / den.template result<TR>();
  }
}
/// The smallest positive value of T (the pivot floor of a Cholesky that cannot need one).
template <typename T>
constexpr T smallest_positive() {
  if constexpr (std::is_floating_point_v<T>) {
    return std::numeric_limits<T>::min();
  } else {
    return T::epsilon();
  }
}
}  // namespace detail

/// a^+ = h h^T for a symmetric PSD K x K matrix a (its upper triangle is read); returns the
/// rank (pivots > rank_tol, units of a, at most max_rank of them). T (a's type) is the working
/// type of the residual, F, F^T F and its Cholesky factor with 1/diagonal: it must hold
/// trace(a) and 1/sqrt of the smallest kept pivot. TY: the intermediate l^-1 F^T (|.| <= 1);
/// TH: h.
template <typename TY, typename TH, typename T, int K>
int psd_pinv_factor(const Mat<T, K, K>& a, T rank_tol, Mat<TH, K, K>& h, int max_rank = K) {
  using Ops = ScalarOps<T>;
  Mat<T, K, K> r;  // the residual, symmetric
  MPIC_UNROLL for (int i = 0; i < K; ++i)
    MPIC_UNROLL for (int j = i; j < K; ++j) r(i, j) = r(j, i) = a(i, j);
  Mat<T, K, K> f;  // column k written at step k
  bool taken[detail::extent(K)] = {};
  bool kept[detail::extent(K)] = {};
  int piv[detail::extent(K)] = {};      // the row taken at step k
  T inv_root[detail::extent(K)] = {};   // 1/sqrt(d) of step k (1 for a dropped pivot)
  int rank = 0;
  MPIC_UNROLL for (int k = 0; k < K; ++k) {
    // The pivot: the largest diagonal among the rows not taken (the first of equal ones).
    T best = Ops::zero();
    bool found = false;
    int p = 0;
    MPIC_UNROLL for (int j = 0; j < K; ++j) {
      const bool open = !taken[j];
      const bool first = !found;
      const bool better = open & (first | (best < r(j, j)));
      best = Ops::select(better, r(j, j), best);
      p = detail::select_index(better, j, p);
      found |= better;
    }
    const bool keep = (rank_tol < best) & (rank < max_rank);
    kept[k] = keep;
    piv[k] = p;
    rank += static_cast<int>(keep);
    // Column p of the residual, without indexing by p (selects over the columns).
    T col[detail::extent(K)];
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      T c = r(i, 0);
      MPIC_UNROLL for (int j = 1; j < K; ++j) c = Ops::select(p == j, r(i, j), c);
      col[i] = c;
    }
    MPIC_UNROLL for (int j = 0; j < K; ++j) taken[j] |= p == j;
    // f_k = col / sqrt(d): each entry col times 1/sqrt(d) (rounded once, from the reciprocal
    // square root's estimate: detail::inverse_root), the product rounded once; a dropped pivot
    // divides by 1 (its column is discarded).
    Dot<T, T> d{};
    d.add(Ops::select(keep, best, Ops::one()));
    detail::inverse_root(d, inv_root[k]);  // only 1/sqrt(d) scales f_k
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      f(i, k) = Ops::select(keep, multiply<T>(col[i], inv_root[k]), Ops::zero());
    }
    if (k == K - 1) break;  // the last residual is not needed (K is a compile-time size)
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      MPIC_UNROLL for (int j = i; j < K; ++j) {
        Dot<T, T> acc{};
        acc.add(r(i, j));
        acc.msub(f(i, k), f(j, k));
        r(i, j) = acc.template result<T>();
        r(j, i) = r(i, j);
      }
    }
  }
  if constexpr (K <= 3) {
    using TR = typename detail::RatioOf<T>::type;
    using ROps = ScalarOps<TR>;
    // u(k, m) = f_m(p_k) / sqrt(d_m), m < k: the strictly lower part of U (zero in a dropped
    // column m, whose f_m is zero). f_m(p_k) is gathered by selects over the rows.
    Mat<TR, K, K> u;
    MPIC_UNROLL for (int k = 0; k < K; ++k) {
      MPIC_UNROLL for (int m = 0; m < K; ++m) {
        if (m < k) {
          T g = f(0, m);
          MPIC_UNROLL for (int j = 1; j < K; ++j) g = Ops::select(piv[k] == j, f(j, m), g);
          u(k, m) = multiply<TR>(g, inv_root[m]);
        }
      }
    }
    // The strictly lower part of V = (I + u)^-1 (forward substitution; V is the identity in
    // the dropped columns). w = -W: V's dropped rows; den = 1 + |W|_F^2.
    Mat<TR, K, K> v;
    Mat<TR, K, K> w;
    Dot<TR, TR> den{};
    den.add(ROps::one());
    MPIC_UNROLL for (int k = 0; k < K; ++k) {
      MPIC_UNROLL for (int m = 0; m < K; ++m) {
        if (m < k) {
          Dot<TR, TR> acc{};
          acc.sub(u(k, m));
          MPIC_UNROLL for (int j = 0; j < K; ++j) {
            if (m < j && j < k) acc.msub(u(k, j), v(j, m));
          }
          v(k, m) = acc.template result<TR>();
          w(k, m) = ROps::select(kept[k], ROps::zero(), v(k, m));
          den.mac(w(k, m), w(k, m));
        }
      }
    }
    const TR s = detail::inverse_of_sum_at_least_one(den);  // (0, 1]
    // b = [I - s W^T W, 0; s W, 0] = D - s (w + w^T w), D the kept pivots' identity.
    Mat<TR, K, K> b;
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      MPIC_UNROLL for (int j = 0; j < K; ++j) {
        Dot<TR, TR> e{};
        if (j < i) e.add(w(i, j));
        MPIC_UNROLL for (int k = 0; k < K; ++k) {
          if (k > i && k > j) e.mac(w(k, i), w(k, j));
        }
        const TR eye = ROps::select(kept[i] && i == j, ROps::one(), ROps::zero());
        b(i, j) = eye - e.template scaled_result<TR>(s);
      }
    }
    // Pivot order: h_p = b V^T Delta^-1 on the kept columns (V^T unit upper triangular);
    // h = P h_p: row p_k of h is row k of h_p (selects over the steps).
    Mat<TH, K, K> hp;
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      MPIC_UNROLL for (int c = 0; c < K; ++c) {
        Dot<TR, TR> z{};
        MPIC_UNROLL for (int m = 0; m < K; ++m) {
          if (m < c) z.mac(b(i, m), v(c, m));
        }
        z.add(b(i, c));
        hp(i, c) = ScalarOps<TH>::select(kept[c], z.template scaled_result<TH>(inv_root[c]),
                                         ScalarOps<TH>::zero());
      }
    }
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      MPIC_UNROLL for (int c = 0; c < K; ++c) {
        TH x = hp(0, c);
        MPIC_UNROLL for (int k = 1; k < K; ++k) x = ScalarOps<TH>::select(piv[k] == i, hp(k, c), x);
        h(i, c) = x;
      }
    }
  } else {
    // F^T F with the dropped rows and columns replaced by the identity; h^T = (F^T F)^-1 F^T.
    Mat<T, K, K> ftf;
    MPIC_UNROLL for (int i = 0; i < K; ++i) {
      MPIC_UNROLL for (int j = i; j < K; ++j) {
        Dot<T, T> acc{};
        MPIC_UNROLL for (int m = 0; m < K; ++m) acc.mac(f(m, i), f(m, j));
        const T eye = i == j ? Ops::one() : Ops::zero();
        ftf(i, j) = Ops::select(kept[i] & kept[j], acc.template result<T>(), eye);
        ftf(j, i) = ftf(i, j);
      }
    }
    Mat<T, K, K> ft;
    transpose(f, ft);
    CholeskyFactor<T, K> chol;
    (void)cholesky_factor(ftf, detail::smallest_positive<T>(), chol);
    Mat<TH, K, K> ht;
    cholesky_solve<TY>(chol, ft, ht);
    transpose(ht, h);
  }
  return rank;
}

}  // namespace mpic::linalg
