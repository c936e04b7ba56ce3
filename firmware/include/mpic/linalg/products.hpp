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

#include <type_traits>

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"

namespace mpic::linalg {

template <int B>
struct BlockDiagonal;

struct Dense;
struct UpperTriangular;

namespace detail {
/// B of BlockDiagonal<B>; 0 for the other structures.
template <typename Structure>
struct BlockSize {
  static constexpr int value = 0;
};
template <int B>
struct BlockSize<BlockDiagonal<B>> {
  static constexpr int value = B;
};
/// False where the product s(k, m) a(m, j) of congruence_t is zero by Structure.
template <typename Structure>
constexpr bool structural_nonzero(int k, int m, int j) {
  if constexpr (std::is_same_v<Structure, UpperTriangular>) {
    return m <= j;  // a(m, j) = 0 for m > j
  } else if constexpr (std::is_same_v<Structure, Dense>) {
    return true;
  } else {
    constexpr int kB = BlockSize<Structure>::value;
    return k / kB == m / kB;  // s(k, m) = 0 off the diagonal blocks
  }
}
}  // namespace detail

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

/// Zero structure of congruence_t's operands, known at compile time. The products it skips are
/// exact zeros, so the result is the same, bit for bit, as the dense product's (a Fixed sum is
/// exact; a floating-point sum gains nothing from a +-0 term) in fewer instructions.
struct Dense {};
/// a is square and upper triangular: a(k, j) = 0 for k > j (R of a QR factorisation).
struct UpperTriangular {};
/// s is block diagonal with B x B blocks: s(k, m) = 0 unless k / B == m / B (per-point blocks).
template <int B>
struct BlockDiagonal {};

/// out = a^T s a for a symmetric s (a is K x C, s is K x K; out is C x C, exactly symmetric),
/// e.g. J^T Lambda J. Stages as congruence(): t = s a into TT, then the upper triangle of
/// a^T t, mirrored. Structure (Dense, UpperTriangular, BlockDiagonal<B>) skips the products
/// that are zero by construction.
template <typename TT, typename Structure = Dense, typename TC, typename TA, typename TS, int K,
          int C>
void congruence_t(const Mat<TA, K, C>& a, const Mat<TS, K, K>& s, Mat<TC, C, C>& out) {
  constexpr bool kUpper = std::is_same_v<Structure, UpperTriangular>;
  static_assert(!kUpper || K == C, "an upper triangular a is square");
  constexpr int kBlock = detail::BlockSize<Structure>::value;
  static_assert(kBlock == 0 || (kBlock > 0 && K % kBlock == 0),
                "a block-diagonal s is made of whole B x B blocks");
  // The loops are unrolled in full, so the structure's tests below fold at compile time.
  Mat<TT, K, C> t;  // written in full
  MPIC_UNROLL for (int k = 0; k < K; ++k) {  // t = s a
    MPIC_UNROLL for (int j = 0; j < C; ++j) {
      Dot<TS, TA> acc{};
      MPIC_UNROLL for (int m = 0; m < K; ++m) {
        if (detail::structural_nonzero<Structure>(k, m, j)) acc.mac(s(k, m), a(m, j));
      }
      t(k, j) = acc.template result<TT>();
    }
  }
  MPIC_UNROLL for (int i = 0; i < C; ++i) {
    MPIC_UNROLL for (int j = i; j < C; ++j) {
      Dot<TA, TT> acc{};
      MPIC_UNROLL for (int k = 0; k < K; ++k) {
        if (!kUpper || k <= i) acc.mac(a(k, i), t(k, j));  // a(k, i) = 0 for k > i
      }
      out(i, j) = acc.template result<TC>();
      out(j, i) = out(i, j);
    }
  }
}

}  // namespace mpic::linalg
