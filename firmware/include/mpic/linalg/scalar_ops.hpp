// The scalar layer under the linear-algebra kernels: what a kernel may do with an element.
//
// The kernels of mpic/linalg/ are written once, against the names below, and instantiated for
// float, double and the Q-format Fixed<F> (mpic/fixed/fixed.hpp; its specialisations are in
// scalar_ops_fixed.hpp, included by linalg.hpp). For floating point everything is the obvious
// arithmetic; for Fixed<F> it is integer only.
//
//   ScalarOps<T>          zero, one, abs, select (branch-free where the compiler can)
//   Dot<TA, TB>           sum of products TA * TB, exact for Fixed (64-bit, in the format
//                         Fa + Fb), rounded ONCE by result<TC>() (or scaled_result<TC>(f):
//                         sum * f, one rounding; sqrt_result: sqrt(sum), one rounding);
//                         add(x) adds a value exactly
//   mac_rounded(sum, x, y) sum += x y for a product of other formats than the sum's (Fixed:
//                         the exact product rounded once to the sum's format): products of
//                         several formats share one sum, rounded once at the end
//   multiply<TO>(a, b)    one product, rounded once into TO (mixed formats for Fixed)
//   divide<TO>(n, d)      one quotient, rounded once into TO (both through Arith<TO, TA, TB>)
//   reciprocal(dot)       1 / (an exact sum), .times<TO>(n) = n / sum with relative precision
//   Rotation<T>           a plane rotation (cos, sin) from the sums of squares of a Jacobi
//                         step, and the type of orthogonal-matrix entries (UnitOf<T>)
//
// A kernel that needs data-dependent choices uses ScalarOps<T>::select (no branch in the
// kernel's source; see docs/linalg.md for what the target compiler makes of it).
#pragma once

#include <cmath>
#include <type_traits>

namespace mpic::linalg {

/// Element operations for scalar type T; specialised for float and double here and for
/// Fixed<F> in scalar_ops_fixed.hpp.
template <typename T, typename Enable = void>
struct ScalarOps;

/// Floating-point element operations (float, double).
template <typename T>
struct ScalarOps<T, std::enable_if_t<std::is_floating_point_v<T>>> {
  /// Type of the entries of orthogonal matrices (rotations, the V of an SVD), magnitude <= 1.
  using unit_type = T;

  static constexpr T zero() { return T(0); }
  static constexpr T one() { return T(1); }
  static T abs(T x) { return std::fabs(x); }
  /// cond ? a : b.
  static T select(bool cond, T a, T b) { return cond ? a : b; }
  static bool less(T a, T b) { return a < b; }
};

/// Sum of products a_k * b_k, rounded once into the result type. Floating point: the running
/// sum in T (the arithmetic of the target's FPU; no wider type).
template <typename TA, typename TB, typename Enable = void>
struct Dot {
  static_assert(std::is_same_v<TA, TB> && std::is_floating_point_v<TA>,
                "floating-point Dot needs one type; Fixed formats come from scalar_ops_fixed.hpp");
  TA sum = TA(0);  ///< running sum

  /// sum += a * b.
  void mac(TA a, TB b) { sum += a * b; }
  /// sum -= a * b.
  void msub(TA a, TB b) { sum -= a * b; }
  /// sum += x.
  void add(TA x) { sum += x; }
  /// sum -= x.
  void sub(TA x) { sum -= x; }
  /// The sum in TC.
  template <typename TC>
  TC result() const {
    return static_cast<TC>(sum);
  }
  /// sum * factor in TC (for Fixed: the exact sum times the factor, rounded once).
  template <typename TC>
  TC scaled_result(TA factor) const {
    return static_cast<TC>(sum * factor);
  }
  /// sqrt(sum) in TC (sum >= 0: sums of squares).
  template <typename TC>
  TC sqrt_result() const {
    return static_cast<TC>(std::sqrt(sum));
  }
  /// True if sum > x (exact for Fixed).
  bool greater(TA x) const { return sum > x; }
  /// True if sum > other.sum.
  bool greater(const Dot& other) const { return sum > other.sum; }
  /// True if sum < 0.
  bool negative() const { return sum < TA(0); }
  /// True if |sum| > x.
  bool abs_greater(TA x) const { return std::fabs(sum) > x; }
  /// cond ? a : b.
  static Dot select(bool cond, const Dot& a, const Dot& b) { return cond ? a : b; }
};

/// One product or quotient of a TA and a TB, rounded once into TO. Specialised for Fixed in
/// scalar_ops_fixed.hpp (a class template, so that the specialisation may come after the
/// kernels that use it).
template <typename TO, typename TA, typename TB, typename Enable = void>
struct Arith {
  static_assert(std::is_floating_point_v<TA> && std::is_same_v<TA, TB> && std::is_same_v<TA, TO>,
                "floating-point arithmetic needs one type; Fixed formats come from "
                "scalar_ops_fixed.hpp");
  static TO multiply(TA a, TB b) { return a * b; }
  static TO divide(TA num, TB den) { return num / den; }
};

/// 1 / den for an exact sum den (a Dot), to multiply values by: reciprocal(den).times<TO>(x)
/// is x / den rounded into TO. For Fixed the reciprocal is a normalised 30-bit mantissa with an
/// exponent (as in floating point), so a small den (a small determinant) costs no relative
/// precision, and one division serves every element of an inverse.
template <typename TDot, typename Enable = void>
struct Reciprocal {
  using value_type = decltype(TDot::sum);
  value_type value;  ///< 1 / den

  static Reciprocal of(const TDot& den) { return Reciprocal{value_type(1) / den.sum}; }
  /// num / den in TO.
  template <typename TO, typename TN>
  TO times(TN num) const {
    return static_cast<TO>(num * value);
  }
};

/// The reciprocal of an exact sum (see Reciprocal).
template <typename TDot>
Reciprocal<TDot> reciprocal(const TDot& den) {
  return Reciprocal<TDot>::of(den);
}

/// sum += x y for floating point (the Fixed overload is in scalar_ops_fixed.hpp).
template <typename TS, typename TX, typename TY,
          std::enable_if_t<std::is_floating_point_v<TS>, int> = 0>
void mac_rounded(Dot<TS, TS>& sum, TX x, TY y) {
  sum.add(x * y);
}

/// a * b rounded once into TO.
template <typename TO, typename TA, typename TB>
TO multiply(TA a, TB b) {
  return Arith<TO, TA, TB>::multiply(a, b);
}

/// num / den rounded once into TO.
template <typename TO, typename TN, typename TD>
TO divide(TN num, TD den) {
  return Arith<TO, TN, TD>::divide(num, den);
}

/// Plane rotation of a one-sided Jacobi step. For two columns a_p, a_q with
/// alpha = |a_p|^2, beta = |a_q|^2, gamma = a_p . a_q, the angle
///     theta = 1/2 atan2(2 gamma sgn(beta - alpha), |beta - alpha|),  |theta| <= pi/4,
/// makes a_p' = c a_p - s a_q and a_q' = s a_p + c a_q orthogonal (c = cos theta,
/// s = sin theta; tan 2 theta = 2 gamma / (beta - alpha)). Taking the angle from atan2 needs
/// no tan/cot quotient, so a tiny gamma or beta = alpha cannot overflow anything and no
/// convergence test is needed. |theta| <= pi/4 (the "inner" rotation) rather than
/// 1/2 atan2(2 gamma, beta - alpha) (up to pi/2, which also sorts the columns) saves a sweep
/// (docs/linalg.md).
template <typename T, typename Enable = void>
struct Rotation {
  using unit_type = typename ScalarOps<T>::unit_type;
  T c;  ///< cos theta
  T s;  ///< sin theta

  static Rotation from_sums(const Dot<T, T>& alpha, const Dot<T, T>& beta,
                            const Dot<T, T>& gamma) {
    const T two = T(2);
    const T diff = beta.sum - alpha.sum;
    const T y = diff < T(0) ? -gamma.sum : gamma.sum;
    const T theta_rad = std::atan2(two * y, std::fabs(diff)) / two;
    return Rotation{std::cos(theta_rad), std::sin(theta_rad)};
  }
  /// (x, y) <- (c x - s y, s x + c y), each rounded once.
  void apply(T& x, T& y) const {
    const T x0 = x;
    x = c * x0 - s * y;
    y = s * x0 + c * y;
  }
  /// The same on entries of an orthogonal matrix.
  void apply_unit(unit_type& x, unit_type& y) const { apply(x, y); }
};

/// Entry type of orthogonal matrices for scalar T.
template <typename T>
using UnitOf = typename ScalarOps<T>::unit_type;

}  // namespace mpic::linalg
