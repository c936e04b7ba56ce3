// Inverse of a symmetric 2 x 2 or 3 x 3 matrix by adjugate / determinant (e.g. the
// operational-space inertia Lambda = (J_e M^-1 J_e^T)^-1 of the laws, l = 2 or 3).
//
// The unique cofactors (3 for 2 x 2, 6 for 3 x 3) are exact sums of products, rounded once
// into TCof for 3 x 3 (for 2 x 2 they are entries of a); the determinant is an exact sum
// (entries times cofactors) and is NOT rounded: its reciprocal (Reciprocal in scalar_ops.hpp,
// one division; in fixed point a normalised mantissa and an exponent, as in floating point,
// so a small determinant -- an ill-conditioned or small matrix -- costs no relative
// precision) multiplies each cofactor, rounded once. The lower triangle mirrors the upper, so the
// result is exactly symmetric. Only the upper triangle of a is read.
//
// Determinant threshold: |det| <= min_abs_det (units of det a: a^2 for 2 x 2, a^3 for 3 x 3)
// sets Status::kSingular and the determinant is replaced by +-min_abs_det (its sign kept,
// + for 0), so the output stays bounded by |cofactor| / min_abs_det and the run takes the
// same instructions.
#pragma once

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/status.hpp"

namespace mpic::linalg {

namespace detail {
/// The determinant sum with its magnitude raised to at least min_abs_det; ok = it already was
/// above it.
template <typename TDot, typename TThr>
TDot floor_determinant(const TDot& det, TThr min_abs_det, bool& ok) {
  ok = det.abs_greater(min_abs_det);
  TDot floor_pos{};
  floor_pos.add(min_abs_det);
  TDot floor_neg{};
  floor_neg.sub(min_abs_det);
  const TDot floored = TDot::select(det.negative(), floor_neg, floor_pos);
  return TDot::select(ok, det, floored);
}
}  // namespace detail

/// out = a^-1 for a symmetric 2 x 2 a; min_abs_det in the units of a^2.
template <typename TO, typename TA, typename TThr>
Status sym_inverse2(const Mat<TA, 2, 2>& a, TThr min_abs_det, Mat<TO, 2, 2>& out) {
  Dot<TA, TA> det_acc{};
  det_acc.mac(a(0, 0), a(1, 1));
  det_acc.msub(a(0, 1), a(0, 1));
  bool ok = true;
  const auto inv_det = reciprocal(detail::floor_determinant(det_acc, min_abs_det, ok));
  out(0, 0) = inv_det.template times<TO>(a(1, 1));
  out(0, 1) = inv_det.template times<TO>(-a(0, 1));
  out(1, 1) = inv_det.template times<TO>(a(0, 0));
  out(1, 0) = out(0, 1);
  return ok ? Status::kOk : Status::kSingular;
}

/// out = a^-1 for a symmetric 3 x 3 a, cofactors in TCof (units of a^2); min_abs_det in the
/// units of a^3.
template <typename TCof, typename TO, typename TA, typename TThr>
Status sym_inverse3(const Mat<TA, 3, 3>& a, TThr min_abs_det, Mat<TO, 3, 3>& out) {
  // Cofactor (i, j) of a symmetric matrix from its upper triangle: rows {i1, i2} and columns
  // {j1, j2} are those left after deleting row i and column j.
  const auto sym = [&a](int r, int c) { return r <= c ? a(r, c) : a(c, r); };
  const auto cofactor = [&sym](int i, int j) {
    const int i1 = i == 0 ? 1 : 0;
    const int i2 = i == 2 ? 1 : 2;
    const int j1 = j == 0 ? 1 : 0;
    const int j2 = j == 2 ? 1 : 2;
    Dot<TA, TA> acc{};
    acc.mac(sym(i1, j1), sym(i2, j2));
    acc.msub(sym(i1, j2), sym(i2, j1));
    const TCof minor = acc.template result<TCof>();
    return ((i + j) % 2 == 0) ? minor : -minor;
  };
  Mat<TCof, 3, 3> cof{};
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) cof(i, j) = cofactor(i, j);
  }
  Dot<TA, TCof> det_acc{};
  for (int j = 0; j < 3; ++j) det_acc.mac(a(0, j), cof(0, j));
  bool ok = true;
  const auto inv_det = reciprocal(detail::floor_determinant(det_acc, min_abs_det, ok));
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      out(i, j) = inv_det.template times<TO>(cof(i, j));
      out(j, i) = out(i, j);
    }
  }
  return ok ? Status::kOk : Status::kSingular;
}

}  // namespace mpic::linalg
