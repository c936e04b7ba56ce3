// Single-precision sin, cos and atan2 owned by the firmware: the float build's trigonometry
// (and nearest_integer, the floating-point builds' rounding to an integer).
//
// Why not libm: the float step runs on a Cortex-M4F (newlib's sinf) and on the host (glibc's
// sinf), and the two libraries round differently, so the same step would give different bits
// on the two machines. These functions use only float +, -, *, / and comparisons, in a fixed
// order, which IEEE 754 rounds identically everywhere (built without FMA contraction, i.e.
// -ffp-contract=off on an FPU with VFMA: cmake/platforms/cortex-m4f.cmake), so the M4F step
// and the host float build agree bit for bit (docs/target_step.md, "The float peer").
//
// Method (Cody and Waite; the polynomials are Cephes' sinf/cosf/atanf minimax fits):
//   sin_cos  k = nearest integer to x 2/pi, r = x - k pi/2 with pi/2 in three parts (the
//            products k C1, k C2 exact for |k| < 2^13) and the subtractions' rounding errors
//            kept (r = y0 + y1), then sin r and cos r on |r| <= pi/4 by odd/even polynomials
//            in r^2 evaluated as fdlibm's float kernels do (the leading term rounded once,
//            last), and the pair rotated by the quadrant k mod 4. Domain |x| <= kMaxArgRad
//            (the loop's joint angles, |q_k| <= 4 pi, summed over six links stay below
//            76 rad); error within an ulp of the result (tests/cpp/test_float_trig).
//   atan2    t = min(|x|, |y|) / max(|x|, |y|) in [0, 1]; atan t on [0, tan pi/8] directly,
//            on (tan pi/8, 1] as pi/4 + atan((t - 1) / (t + 1)); then the octant and quadrant
//            by pi/2 - a, pi - a (pi in two parts), -a. (0, 0) gives 0.
// Both functions evaluate every branch's arithmetic and select (no data-dependent loop).
// Templates on the scalar (instantiable for IEEE single only): the fixed-point build's
// translation units, which poison the real types, can include this header.
#pragma once

#include <cstdint>
#include <limits>

namespace mpic::model::float_trig {

/// True for IEEE 754 single precision (float), the one type these functions are made for.
template <typename T>
inline constexpr bool kIsSingle =
    std::numeric_limits<T>::is_iec559 && std::numeric_limits<T>::digits == 24;

/// Largest |x| [rad] for which sin_cos keeps its accuracy (k pi/2 exact in three parts).
template <typename T>
inline constexpr T kMaxArgRad = T(8192);

namespace detail {

template <typename T>
struct Constants {
  static_assert(kIsSingle<T>, "float_trig is written for IEEE single precision");
  // pi/2 in three parts (Cephes' DP1..DP3 times 2): C1, C2 have few significant bits, so k C1
  // and k C2 are exact for |k| < 2^13.
  static constexpr T kHalfPiC1 = T(1.5703125);
  static constexpr T kHalfPiC2 = T(4.837512969970703125e-4);
  static constexpr T kHalfPiC3 = T(7.54978995489188216e-8);
  static constexpr T kTwoOverPi = T(0.636619772367581343);
  // 1.5 * 2^23: adding and subtracting it rounds a value of magnitude < 2^22 to an integer
  // (round to nearest even; exact in IEEE single arithmetic without contraction).
  static constexpr T kRoundMagic = T(12582912.0);
  // sin r = r + r z (S1 + z (S2 + z S3)), cos r = 1 - z/2 + z^2 (C1 + z (C2 + z C3)), z = r^2,
  // |r| <= pi/4.
  static constexpr T kSin1 = T(-1.6666654611e-1);
  static constexpr T kSin2 = T(8.3321608736e-3);
  static constexpr T kSin3 = T(-1.9515295891e-4);
  static constexpr T kCos1 = T(4.166664568298827e-2);
  static constexpr T kCos2 = T(-1.388731625493765e-3);
  static constexpr T kCos3 = T(2.443315711809948e-5);
  // atan t = t + t z (A1 + z (A2 + z (A3 + z A4))), z = t^2, |t| <= tan(pi/8).
  static constexpr T kAtan1 = T(-3.33329491539e-1);
  static constexpr T kAtan2 = T(1.99777106478e-1);
  static constexpr T kAtan3 = T(-1.38776856032e-1);
  static constexpr T kAtan4 = T(8.05374449538e-2);
  static constexpr T kTanPiOver8 = T(0.414213562373095049);
  // pi/4, pi/2 and pi, each as the nearest single (hi) plus the single nearest to the rest
  // (lo = value - hi, from a 50-digit pi; test_float_trig checks hi + lo in long double).
  static constexpr T kQuarterPiHi = T(0.785398185253143310546875);
  static constexpr T kQuarterPiLo = T(-2.1855695000931213e-08);
  static constexpr T kHalfPiHi = T(1.57079637050628662109375);
  static constexpr T kHalfPiLo = T(-4.3711390001862426e-08);
  static constexpr T kPiHi = T(3.1415927410125732421875);
  static constexpr T kPiLo = T(-8.742278000372485e-08);
};

template <typename T>
T select(bool c, T a, T b) {
  return c ? a : b;
}

/// a + b rounded, and its rounding error in err (Knuth's TwoSum: exact, any magnitudes).
template <typename T>
T two_sum(T a, T b, T& err) {
  const T s = a + b;
  const T bb = s - a;
  err = (a - (s - bb)) + (b - bb);
  return s;
}

}  // namespace detail

/// x rounded to the nearest integer, ties to even (std::nearbyint in the default rounding
/// mode) without libm, for any IEEE binary type: |x| + 2^(p-1) - 2^(p-1) with p the
/// significand's bits rounds |x| < 2^(p-1) exactly; larger values are integers already.
/// newlib's rintf branches on the exponent (a data-dependent count); this does not.
template <typename T>
T nearest_integer(T x) {
  static_assert(std::numeric_limits<T>::is_iec559, "IEEE binary floating point");
  constexpr T kBig = T(std::uint64_t{1} << (std::numeric_limits<T>::digits - 1));
  using detail::select;
  const T ax = select(x < T(0), -x, x);
  const T rounded = select(ax < kBig, (ax + kBig) - kBig, ax);
  return select(x < T(0), -rounded, rounded);
}

/// sin x and cos x of x [rad], |x| <= kMaxArgRad.
template <typename T>
void sin_cos(T x_rad, T& sin_out, T& cos_out) {
  using K = detail::Constants<T>;
  using detail::select;
  using detail::two_sum;
  // x = k pi/2 + r, r = y0 + y1 (y1 below an ulp of y0): k C1 and k C2 are exact, x - k C1
  // too (Sterbenz), and the two subtractions keep their rounding errors (TwoSum), so r is
  // carried to ~2^-48 and only the final additions round.
  const T k = (x_rad * K::kTwoOverPi + K::kRoundMagic) - K::kRoundMagic;
  const T a = x_rad - k * K::kHalfPiC1;
  T e1, e2;
  const T t = two_sum(a, -(k * K::kHalfPiC2), e1);
  const T y0_rough = two_sum(t, -(k * K::kHalfPiC3), e2);
  const T y0 = y0_rough + (e1 + e2);
  const T y1 = (e1 + e2) - (y0 - y0_rough);
  // sin r = y0 + (y1 (1 - z/2) + y0 z (S1 + z (S2 + z S3))),
  // cos r = w + (((1 - w) - z/2) + (z^2 (C1 + z (C2 + z C3)) - y0 y1)), w = 1 - z/2, z = y0^2
  // (fdlibm's __kernel_sinf/__kernel_cosf with the tail y1: the leading term is exact up to
  // the last addition; (1 - w) - z/2 is the rounding error of w, exact).
  const T z = y0 * y0;
  const T half_z = T(0.5) * z;
  const T s = y0 + ((y1 - half_z * y1) + (y0 * z) * (K::kSin1 + z * (K::kSin2 + z * K::kSin3)));
  const T w = T(1) - half_z;
  const T c = w + (((T(1) - w) - half_z) +
                   ((z * z) * (K::kCos1 + z * (K::kCos2 + z * K::kCos3)) - y0 * y1));
  // Quadrant k mod 4 (two's complement: -1 mod 4 = 3): (sin, cos) of x = r + k pi/2 is
  // (s, c), (c, -s), (-s, -c), (-c, s).
  const unsigned quadrant = static_cast<unsigned>(static_cast<int>(k)) & 3u;
  const bool odd = (quadrant & 1u) != 0u;
  const T sin_abs = select(odd, c, s);
  const T cos_abs = select(odd, s, c);
  sin_out = select(quadrant >= 2u, -sin_abs, sin_abs);
  cos_out = select(quadrant == 1u || quadrant == 2u, -cos_abs, cos_abs);
}

/// The angle of (x, y) in [-pi, pi] [rad]; (0, 0) gives 0.
template <typename T>
T atan2(T y, T x) {
  using K = detail::Constants<T>;
  using detail::select;
  const T ax = select(x < T(0), -x, x);
  const T ay = select(y < T(0), -y, y);
  const bool steep = ay > ax;
  const T num = select(steep, ax, ay);
  const T den = select(steep, ay, ax);
  const T t = select(den > T(0), num / select(den > T(0), den, T(1)), T(0));  // [0, 1]
  const bool upper = t > K::kTanPiOver8;
  const T u = select(upper, (t - T(1)) / (t + T(1)), t);  // |u| <= tan(pi/8)
  const T z = u * u;
  const T poly = u * z * (K::kAtan1 + z * (K::kAtan2 + z * (K::kAtan3 + z * K::kAtan4)));
  // a = atan t in [0, pi/4]: (pi/4 + lo) + (u + poly) for the upper half.
  const T a = select(upper, K::kQuarterPiHi + ((u + poly) + K::kQuarterPiLo), u + poly);
  const T octant = select(steep, K::kHalfPiHi + (K::kHalfPiLo - a), a);        // [0, pi/2]
  const T angle = select(x < T(0), K::kPiHi + (K::kPiLo - octant), octant);    // [0, pi]
  return select(y < T(0), -angle, angle);
}

}  // namespace mpic::model::float_trig
