// Fixed-size matrices for the firmware core: row-major, value semantics, no heap.
//
// Mat<Scalar, R, C> is a plain aggregate of R x C scalars (a C array, no pointers), so it can
// live in static storage, be copied, and be passed by reference to the kernels of
// mpic/linalg/ (products.hpp, cholesky.hpp, sym_inverse.hpp, jacobi_svd.hpp). Sizes are
// compile-time constants; every kernel loop runs a fixed number of times.
#pragma once

#include <cassert>
#include <cstddef>

/// Unroll the next loop completely: the kernels' loops have compile-time trip counts (at most
/// the matrix sizes, <= 9), and the cross build is -O2, which does not peel them by itself
/// (docs/target.md, "Why Release -O2"): unrolled, a term of an exact dot product is two loads
/// and one SMLAL instead of ~10 instructions with the loop's counter and branch. On the
/// innermost loop of a product; on the outer loops too where an inner bound depends on them
/// (triangular loops), so that the whole nest unrolls.
#if defined(__GNUC__) && !defined(__clang__)
#define MPIC_UNROLL _Pragma("GCC unroll 16")
#elif defined(__clang__)
#define MPIC_UNROLL _Pragma("unroll")
#else
#define MPIC_UNROLL
#endif

namespace mpic::linalg {

namespace detail {
/// Array extent from a signed compile-time size (which -Wsign-conversion rejects directly).
constexpr std::size_t extent(int size) { return static_cast<std::size_t>(size); }
}  // namespace detail

/// Fixed-size R x C matrix, row-major, value semantics, no heap. Units are those of the
/// quantity it holds (stated where it is used).
template <typename Scalar, int R, int C>
struct Mat {
  static_assert(R > 0 && C > 0, "Mat needs positive compile-time sizes");
  using scalar_type = Scalar;      ///< element type
  static constexpr int kRows = R;  ///< number of rows
  static constexpr int kCols = C;  ///< number of columns

  Scalar data[detail::extent(R)][detail::extent(C)];  ///< elements, data[row][col]

  /// Matrix with every element zero.
  static constexpr Mat zero() {
    Mat m{};
    return m;
  }
  /// Element (row, col), 0-based.
  constexpr Scalar& operator()(int row, int col) {
    assert(0 <= row && row < R && 0 <= col && col < C);
    return data[row][col];
  }
  /// Element (row, col), 0-based.
  constexpr const Scalar& operator()(int row, int col) const {
    assert(0 <= row && row < R && 0 <= col && col < C);
    return data[row][col];
  }
  /// Element i of a column vector (C == 1), 0-based.
  constexpr Scalar& operator()(int i) {
    static_assert(C == 1, "single-index access is for column vectors");
    return (*this)(i, 0);
  }
  /// Element i of a column vector (C == 1), 0-based.
  constexpr const Scalar& operator()(int i) const {
    static_assert(C == 1, "single-index access is for column vectors");
    return (*this)(i, 0);
  }
};

/// Fixed-size column vector.
template <typename Scalar, int N>
using Vec = Mat<Scalar, N, 1>;

}  // namespace mpic::linalg
