// Symmetric positive definite solve: Cholesky factorisation A = L L^T and the two triangular
// substitutions, compile-time sizes (up to 6 x 6 in the controller; any N works).
//
// Why Cholesky rather than LDL^T (docs/linalg.md has the numbers): in fixed point a format
// must hold every entry of the factor. Cholesky's |L_ij| <= sqrt(A_ii) whatever the
// conditioning, so L fits the format of A (and 1/L_jj <= 1/sqrt(min pivot)); LDL^T's unit
// factor has |L_ij| <= sqrt(A_ii / D_j), which grows like sqrt(cond A). The price is one
// square root per column (N in all), taken from the exact 64-bit pivot so that it is rounded
// once. The controller also needs L itself: it works in the metric of M through u = L^T qdd.
//
// Pivot floor: a pivot d_j = A_jj - sum_k L_jk^2 at or below min_pivot (units of A) sets
// Status::kNotPositiveDefinite and is replaced by min_pivot, so no division by ~0 happens and
// the run continues with the same instructions; the result is then bounded but not a solution.
//
// Fixed point: every entry of L, of l^-1 b and of the solution is one exact 64-bit sum times
// the stored reciprocal 1/L_jj, rounded once (Dot::scaled_result: the exact sum never passes
// through a format, so its size -- L_ii y_i, which can exceed y's range -- does not matter);
// N divisions per factorisation (the reciprocals), none per solve.
#pragma once

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/status.hpp"

namespace mpic::linalg {

/// The Cholesky factor of an N x N SPD matrix: A = l l^T.
template <typename T, int N>
struct CholeskyFactor {
  Mat<T, N, N> l;      ///< lower triangular, positive diagonal, zero above the diagonal
  Vec<T, N> inv_diag;  ///< 1 / l(j, j)
};

/// Factor the SPD matrix a (only its lower triangle is read) into f. Returns kOk, or
/// kNotPositiveDefinite if a pivot was <= min_pivot (then replaced by min_pivot; min_pivot
/// must be > 0, in the units of a).
template <typename T, int N>
Status cholesky_factor(const Mat<T, N, N>& a, T min_pivot, CholeskyFactor<T, N>& f) {
  using Ops = ScalarOps<T>;
  bool pivot_ok = true;
  Dot<T, T> floor_acc{};
  floor_acc.add(min_pivot);
  for (int j = 0; j < N; ++j) {
    Dot<T, T> pivot{};
    pivot.add(a(j, j));
    for (int k = 0; k < j; ++k) pivot.msub(f.l(j, k), f.l(j, k));
    const bool ok = pivot.greater(min_pivot);
    pivot_ok &= ok;  // no short-circuit: the same work for every input
    pivot = Dot<T, T>::select(ok, pivot, floor_acc);
    f.l(j, j) = pivot.template sqrt_result<T>();
    f.inv_diag(j) = divide<T>(Ops::one(), f.l(j, j));
    for (int i = j + 1; i < N; ++i) {
      Dot<T, T> acc{};
      acc.add(a(i, j));
      for (int k = 0; k < j; ++k) acc.msub(f.l(i, k), f.l(j, k));
      f.l(i, j) = acc.template scaled_result<T>(f.inv_diag(j));
      f.l(j, i) = Ops::zero();
    }
  }
  return pivot_ok ? Status::kOk : Status::kNotPositiveDefinite;
}

/// Solve l y = b for y (forward substitution), K right-hand sides at once.
template <typename TY, typename T, typename TB, int N, int K>
void forward_substitute(const CholeskyFactor<T, N>& f, const Mat<TB, N, K>& b, Mat<TY, N, K>& y) {
  for (int c = 0; c < K; ++c) {
    for (int i = 0; i < N; ++i) {
      Dot<T, TY> acc{};
      acc.add(b(i, c));
      for (int j = 0; j < i; ++j) acc.msub(f.l(i, j), y(j, c));
      y(i, c) = acc.template scaled_result<TY>(f.inv_diag(i));
    }
  }
}

/// Solve l^T x = y for x (back substitution), K right-hand sides at once.
template <typename TX, typename T, typename TY, int N, int K>
void back_substitute(const CholeskyFactor<T, N>& f, const Mat<TY, N, K>& y, Mat<TX, N, K>& x) {
  for (int c = 0; c < K; ++c) {
    for (int i = N - 1; i >= 0; --i) {
      Dot<T, TX> acc{};
      acc.add(y(i, c));
      for (int j = i + 1; j < N; ++j) acc.msub(f.l(j, i), x(j, c));
      x(i, c) = acc.template scaled_result<TX>(f.inv_diag(i));
    }
  }
}

/// Solve a x = b with the factor of a (x = l^-T l^-1 b), the intermediate l^-1 b in TY.
template <typename TY, typename TX, typename T, typename TB, int N, int K>
void cholesky_solve(const CholeskyFactor<T, N>& f, const Mat<TB, N, K>& b, Mat<TX, N, K>& x) {
  Mat<TY, N, K> y;  // written in full
  forward_substitute(f, b, y);
  back_substitute(f, y, x);
}

/// Solve the SPD system a x = b (factor in T, intermediate l^-1 b in TY); returns the status
/// of cholesky_factor(a, min_pivot).
template <typename TY, typename TX, typename T, typename TB, int N, int K>
Status spd_solve(const Mat<T, N, N>& a, T min_pivot, const Mat<TB, N, K>& b, Mat<TX, N, K>& x) {
  CholeskyFactor<T, N> f;  // written in full
  const Status status = cholesky_factor(a, min_pivot, f);
  cholesky_solve<TY>(f, b, x);
  return status;
}

}  // namespace mpic::linalg
