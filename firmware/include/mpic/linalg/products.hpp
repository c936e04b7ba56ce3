// Matrix products, transposes and matrix-vector products with compile-time sizes.
//
// Every output element is one Dot (scalar_ops.hpp): for Fixed<F> the products are summed
// exactly in 64 bits in the format Fa + Fb and rounded once into the output's format, so an
// element of a product is within 1/2 LSB of the output format of the exact product of the
// stored inputs (saturating, with the overflow flag, if it does not fit). Inputs and output
// may have different scalar types (formats). The output must not alias an input.
//
// Loops run a fixed number of times given the sizes: the instruction count does not depend
// on the values.
#pragma once

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"

namespace mpic::linalg {

/// out = a b (R x K times K x C).
template <typename TC, typename TA, typename TB, int R, int K, int C>
void matmul(const Mat<TA, R, K>& a, const Mat<TB, K, C>& b, Mat<TC, R, C>& out) {
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) {
      Dot<TA, TB> acc{};
      MPIC_UNROLL for (int k = 0; k < K; ++k) acc.mac(a(i, k), b(k, j));
      out(i, j) = acc.template result<TC>();
    }
  }
}

/// out = a^T b (a is K x R, b is K x C), without forming a^T.
template <typename TC, typename TA, typename TB, int R, int K, int C>
void matmul_at_b(const Mat<TA, K, R>& a, const Mat<TB, K, C>& b, Mat<TC, R, C>& out) {
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) {
      Dot<TA, TB> acc{};
      MPIC_UNROLL for (int k = 0; k < K; ++k) acc.mac(a(k, i), b(k, j));
      out(i, j) = acc.template result<TC>();
    }
  }
}

/// out = a b^T (a is R x K, b is C x K), without forming b^T.
template <typename TC, typename TA, typename TB, int R, int K, int C>
void matmul_a_bt(const Mat<TA, R, K>& a, const Mat<TB, C, K>& b, Mat<TC, R, C>& out) {
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) {
      Dot<TA, TB> acc{};
      MPIC_UNROLL for (int k = 0; k < K; ++k) acc.mac(a(i, k), b(j, k));
      out(i, j) = acc.template result<TC>();
    }
  }
}

/// out = a^T (exact: a copy).
template <typename T, int R, int C>
void transpose(const Mat<T, R, C>& a, Mat<T, C, R>& out) {
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) out(j, i) = a(i, j);
  }
}

/// y = a x (R x C times C).
template <typename TY, typename TA, typename TX, int R, int C>
void matvec(const Mat<TA, R, C>& a, const Vec<TX, C>& x, Vec<TY, R>& y) {
  matmul(a, x, y);
}

/// y = a^T x (a is R x C, x has R entries), without forming a^T.
template <typename TY, typename TA, typename TX, int R, int C>
void matvec_t(const Mat<TA, R, C>& a, const Vec<TX, R>& x, Vec<TY, C>& y) {
  matmul_at_b(a, x, y);
}

/// out = a^T a (C x C, symmetric): the upper triangle is computed and mirrored, so the result
/// is exactly symmetric.
template <typename TC, typename TA, int R, int C>
void gram(const Mat<TA, R, C>& a, Mat<TC, C, C>& out) {
  for (int i = 0; i < C; ++i) {
    for (int j = i; j < C; ++j) {
      Dot<TA, TA> acc{};
      MPIC_UNROLL for (int k = 0; k < R; ++k) acc.mac(a(k, i), a(k, j));
      out(i, j) = acc.template result<TC>();
      out(j, i) = out(i, j);
    }
  }
}

/// out = a a^T (R x R, symmetric): the upper triangle is computed and mirrored.
template <typename TC, typename TA, int R, int C>
void gram_a_at(const Mat<TA, R, C>& a, Mat<TC, R, R>& out) {
  for (int i = 0; i < R; ++i) {
    for (int j = i; j < R; ++j) {
      Dot<TA, TA> acc{};
      MPIC_UNROLL for (int k = 0; k < C; ++k) acc.mac(a(i, k), a(j, k));
      out(i, j) = acc.template result<TC>();
      out(j, i) = out(i, j);
    }
  }
}

/// out = a s a^T for a symmetric s (a is R x K, s is K x K; out is R x R, exactly symmetric).
/// Two stages, each rounded once: t = s a^T into TT (K x R, the caller's choice of type for
/// the intermediate), then the upper triangle of a t, mirrored. e.g. J M^-1 J^T from
/// s = M^-1, or from a = J and the solve's M^-1 J^T through matmul() instead.
template <typename TT, typename TC, typename TA, typename TS, int R, int K>
void congruence(const Mat<TA, R, K>& a, const Mat<TS, K, K>& s, Mat<TC, R, R>& out) {
  Mat<TT, K, R> t;  // written in full
  matmul_a_bt(s, a, t);  // t = s a^T
  for (int i = 0; i < R; ++i) {
    for (int j = i; j < R; ++j) {
      Dot<TA, TT> acc{};
      MPIC_UNROLL for (int k = 0; k < K; ++k) acc.mac(a(i, k), t(k, j));
      out(i, j) = acc.template result<TC>();
      out(j, i) = out(i, j);
    }
  }
}

/// out = a^T s a for a symmetric s (a is K x C, s is K x K; out is C x C, exactly symmetric),
/// e.g. J^T Lambda J. Stages as congruence(): t = s a into TT, then the upper triangle of
/// a^T t, mirrored.
template <typename TT, typename TC, typename TA, typename TS, int K, int C>
void congruence_t(const Mat<TA, K, C>& a, const Mat<TS, K, K>& s, Mat<TC, C, C>& out) {
  Mat<TT, K, C> t;  // written in full
  matmul(s, a, t);  // t = s a
  for (int i = 0; i < C; ++i) {
    for (int j = i; j < C; ++j) {
      Dot<TA, TT> acc{};
      MPIC_UNROLL for (int k = 0; k < K; ++k) acc.mac(a(k, i), t(k, j));
      out(i, j) = acc.template result<TC>();
      out(j, i) = out(i, j);
    }
  }
}

}  // namespace mpic::linalg
