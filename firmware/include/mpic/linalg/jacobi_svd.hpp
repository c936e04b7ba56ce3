// Singular value decomposition by the one-sided (Hestenes) Jacobi method, and the
// pseudo-inverse / damped least-squares inverse built on it, for compile-time sizes up to
// 9 x 9 (the controller's J_c is 6 x 6 or 9 x 6, J_e 2 x N or 3 x N).
//
// Method: rotate pairs of columns of b = a (initially) until they are orthogonal,
// accumulating the rotations in v, so that a v = b = U Sigma with sigma_j = |b_j|. Each pair
// (p, q) takes one plane rotation (Rotation in scalar_ops.hpp: cos and sin of the half angle
// from the exact sums of squares, without forming the angle -- intmath::half_angle_sin_cos in
// fixed point --, no tan/cot quotient, no convergence test); the pairs are visited in cyclic
// row order, a FIXED number of sweeps (jacobi_sweeps(), measured: docs/linalg.md), so the work
// does not depend on the values. One-sided Jacobi works on a itself, not on a^T a, so the
// condition number is not squared (which a Q-format with ~29 bits could not afford).
//
// Pseudo-inverse: a^+ = V diag(g_j) U^T with g_j = 1/sigma_j for sigma_j > rank_tol and 0
// otherwise (rank = the number kept; rank_tol is absolute, in the units of a). Damped
// (Tikhonov, damping lambda): g_j = sigma_j / (sigma_j^2 + lambda^2) for the kept ones, i.e.
// (a^T a + lambda^2 I)^-1 a^T restricted to them. The damped form runs the same Jacobi method
// on the stacked [a; lambda I], whose column norms are sqrt(sigma_j^2 + lambda^2) with the same
// V: no extra quotient or format is needed, and the result is bounded by 1/(2 lambda) and
// 1/rank_tol. A wide a (R < C) is handled through its transpose (a^+ = ((a^T)^+)^T), so the
// rotations act on the min(R, C) columns.
//
// Fixed point: the sums of squares and the dot products of a rotation are exact 64-bit sums;
// sigma_j = sqrt of the exact sum (one rounding); 1/sigma_j one rounded quotient; then
// u_j = b_j / sigma_j (entries of an orthogonal matrix, UnitOf<T>) and a^+ = (v diag 1/sigma) u^T
// with one rounding per product. Formats (the caller's): T must hold the entries of a v, i.e.
// up to sigma_max(a) <= |a|_F (and lambda); TP the entries of a^+ and of v / |b_j|, up to
// 1/rank_tol (undamped) or min(1/rank_tol, 1/lambda) (damped).
#pragma once

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"

namespace mpic::linalg {

/// Sweeps of the one-sided Jacobi method for `cols` columns (after the transpose of a wide
/// matrix), measured on the golden Jacobians (docs/linalg.md, "Jacobi sweeps"): the fixed-
/// point pseudo-inverse reaches its final accuracy after 3 sweeps for 3 columns and 5 for 6,
/// double after 4 and 6; we take the double count, one sweep of margin over fixed point.
constexpr int jacobi_sweeps(int cols) { return cols <= 3 ? 4 : (cols <= 6 ? 6 : 8); }

/// Template argument of jacobi_svd / pinv: take jacobi_sweeps() of the column count.
inline constexpr int kAutoSweeps = 0;

namespace detail {

template <int Sweeps, int Cols>
constexpr int sweeps_for() {
  static_assert(Sweeps >= 0, "a sweep count is positive (or kAutoSweeps)");
  return Sweeps == kAutoSweeps ? jacobi_sweeps(Cols) : Sweeps;
}

/// In place: b <- b v with v the product of the rotations that make b's columns orthogonal.
template <int Sweeps, typename T, int R, int C>
void jacobi_orthogonalize(Mat<T, R, C>& b, Mat<UnitOf<T>, C, C>& v) {
  using UnitOps = ScalarOps<UnitOf<T>>;
  for (int i = 0; i < C; ++i) {
    for (int j = 0; j < C; ++j) v(i, j) = (i == j) ? UnitOps::one() : UnitOps::zero();
  }
  for (int sweep = 0; sweep < Sweeps; ++sweep) {
    for (int p = 0; p < C - 1; ++p) {
      for (int q = p + 1; q < C; ++q) {
        Dot<T, T> alpha{};
        Dot<T, T> beta{};
        Dot<T, T> gamma{};
        for (int i = 0; i < R; ++i) {
          alpha.mac(b(i, p), b(i, p));
          beta.mac(b(i, q), b(i, q));
          gamma.mac(b(i, p), b(i, q));
        }
        const auto rot = Rotation<T>::from_sums(alpha, beta, gamma);
        for (int i = 0; i < R; ++i) rot.apply(b(i, p), b(i, q));
        for (int i = 0; i < C; ++i) rot.apply_unit(v(i, p), v(i, q));
      }
    }
  }
}

/// The pseudo-inverse of a (damped if kDamped) into out; returns the rank found.
template <int Sweeps, bool kDamped, typename TP, typename T, int R, int C>
int pinv_impl(const Mat<T, R, C>& a, T rank_tol, T damping, Mat<TP, C, R>& out) {
  using Ops = ScalarOps<T>;
  using Unit = UnitOf<T>;
  constexpr bool kWide = R < C;
  constexpr int kRows = kWide ? C : R;  // rows of the tall form t = a or a^T
  constexpr int kCols = kWide ? R : C;  // its columns: the rotations act on these
  constexpr int kStackRows = kRows + (kDamped ? kCols : 0);  // [t; lambda I] when damped

  Mat<T, kStackRows, kCols> b{};
  for (int i = 0; i < kRows; ++i) {
    for (int j = 0; j < kCols; ++j) b(i, j) = kWide ? a(j, i) : a(i, j);
  }
  if constexpr (kDamped) {
    for (int j = 0; j < kCols; ++j) b(kRows + j, j) = damping;
  }
  (void)damping;
  Mat<Unit, kCols, kCols> v{};
  jacobi_orthogonalize<sweeps_for<Sweeps, kCols>()>(b, v);

  // Per column: kept iff sigma_j(a) > rank_tol (exact test on the sums of squares); the
  // factor 1/|b_j| (|b_j| = sigma_j, or sqrt(sigma_j^2 + lambda^2) when damped), 0 if dropped.
  Dot<T, T> tol_sq{};
  tol_sq.mac(rank_tol, rank_tol);
  Vec<TP, kCols> inv_norm{};
  int rank = 0;
  for (int j = 0; j < kCols; ++j) {
    Dot<T, T> sum_sq_a{};
    for (int i = 0; i < kRows; ++i) sum_sq_a.mac(b(i, j), b(i, j));
    Dot<T, T> sum_sq = sum_sq_a;
    for (int i = kRows; i < kStackRows; ++i) sum_sq.mac(b(i, j), b(i, j));
    const bool keep = sum_sq_a.greater(tol_sq);
    // A dropped column divides by 1 (its factor is discarded): dividing by rank_tol would
    // overflow TP and raise the sticky saturation flag for a value nobody uses.
    const T norm = Ops::select(keep, sum_sq.template sqrt_result<T>(), Ops::one());
    inv_norm(j) = ScalarOps<TP>::select(keep, divide<TP>(Ops::one(), norm), ScalarOps<TP>::zero());
    rank += static_cast<int>(keep);
  }
  // u = b(0..kRows-1, :) diag(inv_norm): the left singular vectors (0 for dropped columns);
  // w = v diag(inv_norm); t^+ = w u^T (kCols x kRows).
  Mat<Unit, kRows, kCols> u{};
  for (int i = 0; i < kRows; ++i) {
    for (int j = 0; j < kCols; ++j) u(i, j) = multiply<Unit>(b(i, j), inv_norm(j));
  }
  Mat<TP, kCols, kCols> w{};
  for (int i = 0; i < kCols; ++i) {
    for (int j = 0; j < kCols; ++j) w(i, j) = multiply<TP>(v(i, j), inv_norm(j));
  }
  for (int i = 0; i < kCols; ++i) {
    for (int k = 0; k < kRows; ++k) {
      Dot<TP, Unit> acc{};
      for (int j = 0; j < kCols; ++j) acc.mac(w(i, j), u(k, j));
      // t^+ (i, k); a^+ = t^+ for a tall a, (t^+)^T for a wide one.
      if constexpr (kWide) {
        out(k, i) = acc.template result<TP>();
      } else {
        out(i, k) = acc.template result<TP>();
      }
    }
  }
  return rank;
}

}  // namespace detail

/// One-sided Jacobi SVD of a (R x C, best with R >= C): b = a v with orthogonal columns
/// (b_j = sigma_j u_j), v orthogonal (C x C), sigma_j = |b_j| (unsorted). A column of v with
/// sigma_j <= a rank threshold spans the null space of a.
template <int Sweeps = kAutoSweeps, typename T, int R, int C>
void jacobi_svd(const Mat<T, R, C>& a, Mat<T, R, C>& b, Mat<UnitOf<T>, C, C>& v,
                Vec<T, C>& sigma) {
  b = a;
  detail::jacobi_orthogonalize<detail::sweeps_for<Sweeps, C>()>(b, v);
  for (int j = 0; j < C; ++j) {
    Dot<T, T> sum_sq{};
    for (int i = 0; i < R; ++i) sum_sq.mac(b(i, j), b(i, j));
    sigma(j) = sum_sq.template sqrt_result<T>();
  }
}

/// Moore-Penrose pseudo-inverse out = a^+ (C x R) with singular values <= rank_tol (> 0, units
/// of a) treated as zero; returns the rank found (singular values > rank_tol).
template <int Sweeps = kAutoSweeps, typename TP, typename T, int R, int C>
int pinv(const Mat<T, R, C>& a, T rank_tol, Mat<TP, C, R>& out) {
  return detail::pinv_impl<Sweeps, false>(a, rank_tol, ScalarOps<T>::zero(), out);
}

/// Damped least-squares (Tikhonov) inverse out = V diag(sigma_j / (sigma_j^2 + lambda^2)) U^T
/// over the singular values > rank_tol (> 0), lambda = damping (units of a); returns the rank
/// found. |out| <= min(1/rank_tol, 1/(2 damping)) per singular direction.
template <int Sweeps = kAutoSweeps, typename TP, typename T, int R, int C>
int pinv_damped(const Mat<T, R, C>& a, T rank_tol, T damping, Mat<TP, C, R>& out) {
  return detail::pinv_impl<Sweeps, true>(a, rank_tol, damping, out);
}

}  // namespace mpic::linalg
