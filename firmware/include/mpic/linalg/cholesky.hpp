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
// per factorisation N square roots, each with its reciprocal from the same estimate
// (detail::root_and_inverse), and no division; none per solve.
#pragma once

#include <cstdint>
#include <type_traits>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/intmath.hpp"
#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"
#include "mpic/linalg/status.hpp"

namespace mpic::linalg {

namespace detail {
/// The magnitude of a Fixed pivot's exact sum (0 if negative), noting a nonpositive one.
template <typename T>
std::uint64_t pivot_magnitude(const Dot<T, T>& sum, bool& nonpositive) noexcept {
  const std::int64_t s_raw = sum.acc.raw;
  nonpositive = s_raw <= 0;
  fx::note_overflow(nonpositive);
  return static_cast<std::uint64_t>(fx::detail::select_raw64(s_raw < 0, 0, s_raw));
}
/// 1/sqrt(s) in Fixed T from intmath's inv_q31 2^(half_shift - 63): inv raw = 2^(2F) / sqrt(s)
/// = inv_q31 2^(2F + half_shift - 63), a rounded right shift by r = 63 - 2F - half_shift >= 1;
/// r <= 0 would make it >= 2^31 (inv_q31 >= 2^31), beyond the range: saturate (also for a
/// nonpositive pivot).
template <typename T>
T inverse_from(std::uint32_t inv_q31, int half_shift, bool nonpositive) noexcept {
  constexpr int kF = T::kFracBits;  // s in Q(2F)
  const int r = 63 - 2 * kF - half_shift;
  const bool fits = r >= 1;
  const std::int64_t shifted = round_shift_right_ct(
      static_cast<std::int64_t>(inv_q31), fx::detail::select_raw(fits, r, 1));
  const std::int64_t v = fx::detail::select_raw64(fits & !nonpositive, shifted,
                                                  std::int64_t{fx::kRawMax} + 1);
  return T::from_raw(v);
}

/// root = sqrt(s) and inv = 1 / sqrt(s), each rounded once into T, for the exact sum s of a
/// Cholesky pivot (a Dot<T, T>; s > 0 after the pivot floor). root is sum.sqrt_result<T>()
/// bit for bit. For Fixed<F>, inv is round(2^(2F) / sqrt(s)) from the same square-root
/// estimate (intmath::sqrt_and_rsqrt_u64: a Newton step instead of a division), within
/// 1/2 LSB + 2^-31 relative of 1/sqrt(s) -- rather than 1/root, which carries root's own
/// rounding as well; saturating with the overflow flag (s <= 0 included). For floating point
/// inv = 1 / root.
template <typename T>
void root_and_inverse(const Dot<T, T>& sum, T& root, T& inv) noexcept {
  if constexpr (fx::is_fixed_v<T>) {
    bool nonpositive = false;
    const fx::intmath::RootAndInverse ri = fx::intmath::sqrt_and_rsqrt_u64(pivot_magnitude(sum, nonpositive));
    const bool over = ri.root > static_cast<std::uint32_t>(fx::kRawMax);
    fx::note_overflow(over);
    root = T::from_raw_unchecked(
        fx::detail::select_raw(over, fx::kRawMax, static_cast<std::int32_t>(ri.root)));
    inv = inverse_from<T>(ri.inv_q31, ri.half_shift, nonpositive);
  } else {
    root = sum.template sqrt_result<T>();
    inv = divide<T>(ScalarOps<T>::one(), root);
  }
}

/// inv = 1/sqrt(s) alone, root_and_inverse's inv bit for bit (intmath::rsqrt_u64: no root),
/// for a pivot that only scales (psd_pinv_factor's f_k).
template <typename T>
void inverse_root(const Dot<T, T>& sum, T& inv) noexcept {
  if constexpr (fx::is_fixed_v<T>) {
    bool nonpositive = false;
    const fx::intmath::InverseRoot ri = fx::intmath::rsqrt_u64(pivot_magnitude(sum, nonpositive));
    inv = inverse_from<T>(ri.inv_q31, ri.half_shift, nonpositive);
  } else {
    inv = divide<T>(ScalarOps<T>::one(), sum.template sqrt_result<T>());
  }
}
}  // namespace detail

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
  MPIC_UNROLL for (int j = 0; j < N; ++j) {
    Dot<T, T> pivot{};
    pivot.add(a(j, j));
    MPIC_UNROLL for (int k = 0; k < j; ++k) pivot.msub(f.l(j, k), f.l(j, k));
    const bool ok = pivot.greater(min_pivot);
    pivot_ok &= ok;  // no short-circuit: the same work for every input
    pivot = Dot<T, T>::select(ok, pivot, floor_acc);
    detail::root_and_inverse(pivot, f.l(j, j), f.inv_diag(j));
    MPIC_UNROLL for (int i = j + 1; i < N; ++i) {
      Dot<T, T> acc{};
      acc.add(a(i, j));
      MPIC_UNROLL for (int k = 0; k < j; ++k) acc.msub(f.l(i, k), f.l(j, k));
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
    MPIC_UNROLL for (int i = 0; i < N; ++i) {
      Dot<T, TY> acc{};
      acc.add(b(i, c));
      MPIC_UNROLL for (int j = 0; j < i; ++j) acc.msub(f.l(i, j), y(j, c));
      y(i, c) = acc.template scaled_result<TY>(f.inv_diag(i));
    }
  }
}

/// Solve l^T x = y for x (back substitution), K right-hand sides at once.
template <typename TX, typename T, typename TY, int N, int K>
void back_substitute(const CholeskyFactor<T, N>& f, const Mat<TY, N, K>& y, Mat<TX, N, K>& x) {
  for (int c = 0; c < K; ++c) {
    MPIC_UNROLL for (int i = N - 1; i >= 0; --i) {
      Dot<T, TX> acc{};
      acc.add(y(i, c));
      MPIC_UNROLL for (int j = i + 1; j < N; ++j) acc.msub(f.l(j, i), x(j, c));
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

/// a^-1 from the factor of a (x = l^-T l^-1, exactly symmetric), the intermediate l^-1 in TY:
/// cholesky_solve of the identity without the work its structure makes unnecessary. l^-1 is
/// lower triangular (forward substitution of column c of the identity is exactly zero above
/// row c and needs only rows c.. of itself), and a^-1 is symmetric: back substitution of
/// column c forms rows c.. (which need only rows below them) and the rows above are the
/// mirror, x(i, c) = x(c, i). About half the multiply-accumulates of the two full solves.
template <typename TY, typename TX, typename T, int N>
void cholesky_inverse(const CholeskyFactor<T, N>& f, Mat<TX, N, N>& x) {
  // Every loop runs 0..N and is unrolled in full, so the bounds below fold at compile time.
  Mat<TY, N, N> y;  // the lower triangle is written; the upper one is never read
  MPIC_UNROLL for (int c = 0; c < N; ++c) {
    MPIC_UNROLL for (int i = 0; i < N; ++i) {
      if (i < c) continue;
      Dot<T, TY> acc{};
      if (i == c) acc.add(ScalarOps<T>::one());
      MPIC_UNROLL for (int j = 0; j < N; ++j) {
        if (c <= j && j < i) acc.msub(f.l(i, j), y(j, c));
      }
      y(i, c) = acc.template scaled_result<TY>(f.inv_diag(i));
    }
  }
  MPIC_UNROLL for (int c = 0; c < N; ++c) {
    MPIC_UNROLL for (int n = 0; n < N; ++n) {
      const int i = N - 1 - n;  // rows from the bottom
      if (i < c) continue;
      Dot<T, TX> acc{};
      acc.add(y(i, c));
      MPIC_UNROLL for (int j = 0; j < N; ++j) {
        if (j > i) acc.msub(f.l(j, i), x(j, c));
      }
      x(i, c) = acc.template scaled_result<TX>(f.inv_diag(i));
    }
    MPIC_UNROLL for (int i = 0; i < N; ++i) {
      if (i < c) x(i, c) = x(c, i);
    }
  }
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
