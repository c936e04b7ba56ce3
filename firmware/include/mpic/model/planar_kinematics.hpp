// Kinematics of any point on any link of a planar N-link serial arm.
//
// Conventions (the same as the float64 reference, tools/mpic_ref/arm.py):
//   * Joints and links are numbered 1..N as in the paper; link k rotates about joint k.
//   * q[k-1] [rad] is the angle of link k relative to link k-1 (link 0 = world x axis);
//     the absolute angle of link k is phi_k = q_1 + ... + q_k [rad].
//   * Joint 1 is at the world origin. A point on link k at distance s [m] from joint k has
//     the task coordinates X = (x [m], y [m], phi_k [rad]) in the world frame (l = 3).
//
// Header-only, no heap, sizes fixed at compile time, templated on the scalar type: float,
// double and the Q-format fx::Fixed<F> come from the same code. The Scalar is the type of
// angles [rad], lengths [m] and Jacobian entries; the other quantities take the types of
// ModelTypes<Scalar> (one type for floating point, a Q format per quantity for Fixed).
// Trigonometry goes through Math<Scalar>: std::sin / std::cos for double, the firmware's own
// float_trig.hpp for float (the same bits on the host and a Cortex-M4F), the integer
// kernels of mpic/fixed/intmath.hpp (binary angles, sin/cos in Q1.30) for Fixed. Every sum of
// products (positions, Jacobian entries, J̇q̇) goes through linalg::Dot: for Fixed an exact
// 64-bit sum, rounded once per output element. The Fixed instantiation is integer-only.
#pragma once

#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/intmath.hpp"
#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"
#include "mpic/model/float_trig.hpp"

namespace mpic::model {

namespace detail {
using linalg::detail::extent;
}  // namespace detail

using linalg::Mat;  // the fixed-size matrix of the core, mpic/linalg/mat.hpp
using linalg::Vec;  // its column vector

/// Fewest joints of a supported arm.
inline constexpr int kMinJoints = 2;
/// Most joints of a supported arm.
inline constexpr int kMaxJoints = 6;
/// Task-space dimension of a point pose X = (x, y, phi) (the paper's l = 3).
inline constexpr int kPoseDim = 3;

/// Row indices of a pose, a Jacobian row or a task acceleration.
enum TaskAxis : int {
  kAxisX = 0,    ///< x [m], or its rates [m/s], [m/s^2]
  kAxisY = 1,    ///< y [m], or its rates [m/s], [m/s^2]
  kAxisPhi = 2,  ///< phi [rad], or its rates [rad/s], [rad/s^2]
};

/// Types of the model's quantities for the scalar Scalar (angles, lengths and Jacobians are
/// Scalar itself). Floating point: every quantity is Scalar. Specialised for fx::Fixed below;
/// an arm whose ranges leave those formats specialises it for its own Scalar.
template <typename Scalar, typename Enable = void>
struct ModelTypes {
  static_assert(std::is_floating_point_v<Scalar>, "ModelTypes: float, double or fx::Fixed<F>");
  using unit_type = Scalar;            ///< sin, cos, dimensionless, |x| <= 1
  using rate_type = Scalar;            ///< joint and link angular velocities [rad/s]
  using rate_sq_type = Scalar;         ///< squared angular velocities [rad^2/s^2]
  using centripetal_type = Scalar;     ///< omega^2 times a length [m/s^2] (one term)
  using velocity_type = Scalar;        ///< point velocities [m/s]
  using accel_type = Scalar;           ///< accelerations [m/s^2], gravity [m/s^2]
  using inv_length_type = Scalar;      ///< reciprocal lengths, polar u_perp / r [1/m]
  using mass_type = Scalar;            ///< link masses [kg]
  using mass_length_type = Scalar;     ///< mass times a lever (m J_c entries) [kg m]
  using inertia_type = Scalar;         ///< inertias, M(q) [kg m^2]
  using damping_type = Scalar;         ///< viscous friction [N m s/rad]
  using torque_type = Scalar;          ///< h(q, qd), torques [N m]
};

/// Q formats of the fixed-point model for positions, angles and Jacobians in Fixed<F>
/// (F = 25 in the firmware: +-16 m, +-16 rad; docs/fixed_point.md). Ranges (two guard bits):
///   unit        Q28  +-2          sin/cos from intmath's Q1.30 (1.0 exact)
///   rate        Q22  +-128 rad/s  joint speeds up to 23 rad/s in the scenarios
///   rate_sq     Q19  +-1024       link rates up to 32 rad/s
///   centripetal Q20  +-512 m/s^2  omega^2 times one link length
///   velocity    Q22  +-128 m/s    point velocities
///   accel       Q18  +-2048 m/s^2 J̇q̇ and link-centre accelerations, gravity
///   inv_length  Q22  +-128 1/m    polar u_perp / r (radius down to 1/128 m)
///   mass        Q22  +-128 kg
///   mass_length Q22  +-128 kg m   m_k times a lever of the centre of link k
///   inertia     Q22  +-128 kg m^2 M(q) (Table I straight arm: 34; heavy arm: 75)
///   damping     Q22  +-128 N m s/rad
///   torque      Q18  +-2048 N m   h (<= 939 N m in the scenarios)
template <int F>
struct ModelTypes<fx::Fixed<F>> {
  using unit_type = fx::Fixed<linalg::kUnitFracBits>;
  using rate_type = fx::Fixed<22>;
  using rate_sq_type = fx::Fixed<19>;
  using centripetal_type = fx::Fixed<20>;
  using velocity_type = fx::Fixed<22>;
  using accel_type = fx::Fixed<18>;
  using inv_length_type = fx::Fixed<22>;
  using mass_type = fx::Fixed<22>;
  using mass_length_type = fx::Fixed<22>;
  using inertia_type = fx::Fixed<22>;
  using damping_type = fx::Fixed<22>;
  using torque_type = fx::Fixed<18>;
};

/// Trigonometry of the kinematics. Angles are summed as `angle_sum_type` (floating point: the
/// angle in rad; Fixed: a binary angle, a full turn = 2^32, so the sum of any number of
/// joint angles wraps instead of saturating) and turned into sin and cos in unit_type.
template <typename Scalar, typename Enable = void>
struct Math {
  using unit_type = typename ModelTypes<Scalar>::unit_type;
  using angle_sum_type = Scalar;  ///< an absolute angle [rad]
  /// The angle angle_rad [rad] as a summand.
  static angle_sum_type angle_of(Scalar angle_rad) { return angle_rad; }
  /// sin and cos of the summed angle, dimensionless.
  static void sin_cos(angle_sum_type angle_rad, unit_type& sin_out, unit_type& cos_out) {
    sin_out = std::sin(angle_rad);
    cos_out = std::cos(angle_rad);
  }
  /// The angle of the vector (x, y) in (-pi, pi] [rad] (x, y in any common unit).
  static Scalar atan2(Scalar y, Scalar x) { return std::atan2(y, x); }
  /// sin of angle_rad [rad], dimensionless.
  static Scalar sin(Scalar angle_rad) { return std::sin(angle_rad); }
  /// cos of angle_rad [rad], dimensionless.
  static Scalar cos(Scalar angle_rad) { return std::cos(angle_rad); }
};

/// Single-precision trigonometry of mpic/model/float_trig.hpp (libm's sinf differs between
/// newlib and glibc; these give the same bits on the host and on a Cortex-M4F). Selected for
/// IEEE single (float) without naming it, so that the fixed-point build's poisoned
/// translation units can include this header.
template <typename Scalar>
struct Math<Scalar, std::enable_if_t<float_trig::kIsSingle<Scalar>>> {
  using unit_type = Scalar;
  using angle_sum_type = Scalar;  ///< an absolute angle [rad]
  static angle_sum_type angle_of(Scalar angle_rad) { return angle_rad; }
  static void sin_cos(angle_sum_type angle_rad, Scalar& sin_out, Scalar& cos_out) {
    float_trig::sin_cos(angle_rad, sin_out, cos_out);
  }
  static Scalar atan2(Scalar y, Scalar x) { return float_trig::atan2(y, x); }
  static Scalar sin(Scalar angle_rad) {
    Scalar s, c;
    float_trig::sin_cos(angle_rad, s, c);
    return s;
  }
  static Scalar cos(Scalar angle_rad) {
    Scalar s, c;
    float_trig::sin_cos(angle_rad, s, c);
    return c;
  }
};

/// Integer trigonometry for angles in Fixed<F> [rad]: intmath::rad_to_turn (one rounding to
/// the binary angle, <= 7.3e-10 rad), binary angles summed modulo a turn (exact), and
/// intmath::sin_cos (Q1.30, <= 5.4e-10) rounded to Q28 (docs/intmath.md).
template <int F>
struct Math<fx::Fixed<F>> {
  using Scalar = fx::Fixed<F>;
  using unit_type = typename ModelTypes<Scalar>::unit_type;
  using angle_sum_type = std::uint32_t;  ///< binary angle, a full turn = 2^32
  static constexpr int kUnitShift = fx::intmath::kSinCosFracBits - unit_type::kFracBits;
  static_assert(kUnitShift >= 0, "sin/cos format finer than intmath's Q1.30");

  /// The angle angle_rad [rad] as a binary angle.
  static angle_sum_type angle_of(Scalar angle_rad) noexcept {
    return fx::intmath::rad_to_turn(angle_rad.raw(), F);
  }
  /// sin and cos of a binary angle in unit_type (one rounding from Q1.30).
  static void sin_cos(angle_sum_type angle_turn, unit_type& sin_out, unit_type& cos_out) noexcept {
    std::int32_t sin_q30 = 0;
    std::int32_t cos_q30 = 0;
    fx::intmath::sin_cos(angle_turn, sin_q30, cos_q30);
    sin_out = unit_type::from_raw(fx::round_shift(sin_q30, kUnitShift));
    cos_out = unit_type::from_raw(fx::round_shift(cos_q30, kUnitShift));
  }
  /// The angle of the vector (x, y) in [-pi, pi) as Fixed<F> [rad]: intmath::atan2_turn
  /// (scale-free, <= 8.2e-10 rad) and turn_to_rad (one rounding). The negative x axis gives
  /// -pi (the reference's atan2 gives +pi: the same angle; task errors are wrapped).
  static Scalar atan2(Scalar y, Scalar x) noexcept {
    return Scalar::from_raw(
        fx::intmath::turn_to_rad(fx::intmath::atan2_turn(y.raw(), x.raw()), F));
  }
};

/// Constant parameters of an N-joint planar arm (the model; it holds no workspace).
template <typename Scalar, int N>
struct ArmParams {
  static_assert(kMinJoints <= N && N <= kMaxJoints, "the arm must have 2..6 joints");
  static constexpr int kJoints = N;  ///< number of joints (and links)

  /// Length of link k (joint k to joint k+1) at length_m[k-1] [m], > 0.
  Scalar length_m[detail::extent(N)];
};

/// A point on the arm: on link `link` (1-based, 1..N), at distance s_m [m] from joint `link`
/// along that link (0 <= s_m <= its length; s_m = length is the next joint or the tip).
template <typename Scalar>
struct LinkPoint {
  int link;    ///< link index k, 1..N
  Scalar s_m;  ///< distance from joint k along link k [m]
};

namespace detail {

/// Absolute angle, cos and sin of every link 1..N (entries 0..N-1).
template <typename Scalar, int N>
struct LinkTrig {
  using Unit = typename Math<Scalar>::unit_type;
  Scalar phi_rad[extent(N)];  ///< absolute angle of link j+1 [rad] (saturating sum for Fixed)
  Unit cos_phi[extent(N)];    ///< cos(phi_rad[j]), dimensionless
  Unit sin_phi[extent(N)];    ///< sin(phi_rad[j]), dimensionless
};

/// Link angles and their sin/cos from the joint angles q_rad [rad]: N fixed steps.
template <typename Scalar, int N>
LinkTrig<Scalar, N> link_trig(const Vec<Scalar, N>& q_rad) {
  using M = Math<Scalar>;
  LinkTrig<Scalar, N> t;  // written in full
  Scalar phi_rad = linalg::ScalarOps<Scalar>::zero();
  typename M::angle_sum_type angle_sum{};
  for (int j = 0; j < N; ++j) {
    phi_rad += q_rad(j);
    angle_sum += M::angle_of(q_rad(j));
    t.phi_rad[j] = phi_rad;
    M::sin_cos(angle_sum, t.sin_phi[j], t.cos_phi[j]);
  }
  return t;
}

template <typename Scalar, int N>
void check_point(const ArmParams<Scalar, N>& arm, const LinkPoint<Scalar>& point) {
  assert(1 <= point.link && point.link <= N);
  assert(!(point.s_m < linalg::ScalarOps<Scalar>::zero()) &&
         !(arm.length_m[point.link - 1] < point.s_m));
  (void)arm;
  (void)point;
}

/// Lever of link j+1 toward the point: its length, or s for the point's own link [m].
template <typename Scalar, int N>
Scalar lever_of(const ArmParams<Scalar, N>& arm, const LinkPoint<Scalar>& point, int j) {
  return (j == point.link - 1) ? point.s_m : arm.length_m[j];
}

/// Pose of `point` from the link trigonometry.
template <typename Scalar, int N>
Vec<Scalar, kPoseDim> pose_from(const ArmParams<Scalar, N>& arm, const LinkTrig<Scalar, N>& t,
                                const LinkPoint<Scalar>& point) {
  using Unit = typename Math<Scalar>::unit_type;
  linalg::Dot<Scalar, Unit> x_m{};
  linalg::Dot<Scalar, Unit> y_m{};
  for (int j = 0; j < point.link; ++j) {
    const Scalar lever_m = lever_of(arm, point, j);
    x_m.mac(lever_m, t.cos_phi[j]);
    y_m.mac(lever_m, t.sin_phi[j]);
  }
  auto pose = Vec<Scalar, kPoseDim>::zero();
  pose(kAxisX) = x_m.template result<Scalar>();
  pose(kAxisY) = y_m.template result<Scalar>();
  pose(kAxisPhi) = t.phi_rad[point.link - 1];
  return pose;
}

/// Jacobian of `point` from the link trigonometry; column j = (-r_y, r_x, 1) with
/// r = p - p_joint_j, every entry one rounding of an exact sum.
template <typename Scalar, int N>
Mat<Scalar, kPoseDim, N> jacobian_from(const ArmParams<Scalar, N>& arm,
                                       const LinkTrig<Scalar, N>& t,
                                       const LinkPoint<Scalar>& point) {
  using Unit = typename Math<Scalar>::unit_type;
  auto jac = Mat<Scalar, kPoseDim, N>::zero();
  // r = p - p_joint_j, accumulated exactly from the point back to joint 1.
  linalg::Dot<Scalar, Unit> rx_m{};
  linalg::Dot<Scalar, Unit> ry_m{};
  for (int j = point.link - 1; j >= 0; --j) {
    const Scalar lever_m = lever_of(arm, point, j);
    rx_m.mac(lever_m, t.cos_phi[j]);
    ry_m.mac(lever_m, t.sin_phi[j]);
    jac(kAxisX, j) = -ry_m.template result<Scalar>();
    jac(kAxisY, j) = rx_m.template result<Scalar>();
    jac(kAxisPhi, j) = linalg::ScalarOps<Scalar>::one();
  }
  return jac;
}

/// Squared absolute angular velocities omega_j^2 of links 1..N [rad^2/s^2].
template <typename Scalar, int N>
void link_rates_sq(const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps,
                   typename ModelTypes<Scalar>::rate_sq_type (&omega_sq)[extent(N)]) {
  using Types = ModelTypes<Scalar>;
  using Rate = typename Types::rate_type;
  using RateSq = typename Types::rate_sq_type;
  Rate omega_radps = linalg::ScalarOps<Rate>::zero();
  for (int j = 0; j < N; ++j) {
    omega_radps += qd_radps(j);
    omega_sq[j] = linalg::multiply<RateSq>(omega_radps, omega_radps);
  }
}

/// J̇q̇ (x, y) of the point at distance s_m on link `link` [m/s^2], the centripetal sum
/// -sum_j omega_j^2 lever_j (cos phi_j, sin phi_j); each element one rounding of an exact sum
/// of the terms omega_j^2 lever_j (centripetal_type, one rounding each) times cos/sin.
template <typename Scalar, int N>
void jdot_qdot_xy(const ArmParams<Scalar, N>& arm, const LinkTrig<Scalar, N>& t,
                  const typename ModelTypes<Scalar>::rate_sq_type (&omega_sq)[extent(N)],
                  const LinkPoint<Scalar>& point, typename ModelTypes<Scalar>::accel_type& ax,
                  typename ModelTypes<Scalar>::accel_type& ay) {
  using Types = ModelTypes<Scalar>;
  using Unit = typename Math<Scalar>::unit_type;
  using Centripetal = typename Types::centripetal_type;
  using Accel = typename Types::accel_type;
  linalg::Dot<Centripetal, Unit> acc_x{};
  linalg::Dot<Centripetal, Unit> acc_y{};
  for (int j = 0; j < point.link; ++j) {
    const Centripetal centripetal_mps2 =
        linalg::multiply<Centripetal>(omega_sq[j], lever_of(arm, point, j));
    acc_x.msub(centripetal_mps2, t.cos_phi[j]);
    acc_y.msub(centripetal_mps2, t.sin_phi[j]);
  }
  ax = acc_x.template result<Accel>();
  ay = acc_y.template result<Accel>();
}

}  // namespace detail

/// Pose X = (x [m], y [m], phi_k [rad]) of `point` in the world frame at joint angles q_rad
/// [rad]. Index the result with TaskAxis. (Fixed: phi_k saturates outside the format's range,
/// noting an overflow; x and y do not depend on it.)
template <typename Scalar, int N>
Vec<Scalar, kPoseDim> point_pose(const ArmParams<Scalar, N>& arm, const Vec<Scalar, N>& q_rad,
                                 const LinkPoint<Scalar>& point) {
  detail::check_point(arm, point);
  return detail::pose_from(arm, detail::link_trig(q_rad), point);
}

/// Analytic Jacobian dX/dq of point_pose, 3 x N: rows x [m/rad], y [m/rad], phi [rad/rad].
/// Column j (1-based) for j <= k is z x (p - p_joint_j) stacked over 1; zero for j > k.
template <typename Scalar, int N>
Mat<Scalar, kPoseDim, N> point_jacobian(const ArmParams<Scalar, N>& arm,
                                        const Vec<Scalar, N>& q_rad,
                                        const LinkPoint<Scalar>& point) {
  detail::check_point(arm, point);
  return detail::jacobian_from(arm, detail::link_trig(q_rad), point);
}

/// Jdot(q, qd) qd of the point: its task acceleration at zero joint acceleration,
/// (x [m/s^2], y [m/s^2], phi [rad/s^2]; the phi entry is 0), at joint angles q_rad [rad]
/// and joint velocities qd_radps [rad/s]. Types: ModelTypes<Scalar>::rate_type in,
/// accel_type out (Scalar itself for floating point).
template <typename Scalar, int N>
Vec<typename ModelTypes<Scalar>::accel_type, kPoseDim> point_jdot_qdot(
    const ArmParams<Scalar, N>& arm, const Vec<Scalar, N>& q_rad,
    const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps,
    const LinkPoint<Scalar>& point) {
  using Types = ModelTypes<Scalar>;
  detail::check_point(arm, point);
  const auto t = detail::link_trig(q_rad);
  typename Types::rate_sq_type omega_sq[detail::extent(N)]{};
  detail::link_rates_sq<Scalar, N>(qd_radps, omega_sq);
  auto acc = Vec<typename Types::accel_type, kPoseDim>::zero();
  detail::jdot_qdot_xy(arm, t, omega_sq, point, acc(kAxisX), acc(kAxisY));
  return acc;
}

/// Pose, Jacobian and J̇q̇ of one point from one pass of the trigonometry (the same values as
/// point_pose, point_jacobian and point_jdot_qdot).
template <typename Scalar, int N>
struct PointKinematics {
  Vec<Scalar, kPoseDim> pose;                                      ///< as point_pose
  Mat<Scalar, kPoseDim, N> jacobian;                               ///< as point_jacobian
  Vec<typename ModelTypes<Scalar>::accel_type, kPoseDim> jdot_qdot;  ///< as point_jdot_qdot
};

/// The link trigonometry and squared link rates of one arm state, computed once and shared
/// by the kinematics of several points and the dynamics (point_kinematics, dynamics).
template <typename Scalar, int N>
struct ArmMotion {
  detail::LinkTrig<Scalar, N> trig;                                   ///< link angles, cos, sin
  typename ModelTypes<Scalar>::rate_sq_type omega_sq[detail::extent(N)];  ///< omega_j^2 [rad^2/s^2]
};

/// ArmMotion at joint angles q_rad [rad] and joint velocities qd_radps [rad/s].
template <typename Scalar, int N>
ArmMotion<Scalar, N> arm_motion(const Vec<Scalar, N>& q_rad,
                                const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps) {
  ArmMotion<Scalar, N> m;  // written in full
  m.trig = detail::link_trig(q_rad);
  detail::link_rates_sq<Scalar, N>(qd_radps, m.omega_sq);
  return m;
}

/// point_kinematics from a shared ArmMotion (bit for bit the same as from q and qd).
template <typename Scalar, int N>
PointKinematics<Scalar, N> point_kinematics(const ArmParams<Scalar, N>& arm,
                                            const ArmMotion<Scalar, N>& motion,
                                            const LinkPoint<Scalar>& point) {
  detail::check_point(arm, point);
  PointKinematics<Scalar, N> out;
  out.pose = detail::pose_from(arm, motion.trig, point);
  out.jacobian = detail::jacobian_from(arm, motion.trig, point);
  detail::jdot_qdot_xy(arm, motion.trig, motion.omega_sq, point, out.jdot_qdot(kAxisX),
                       out.jdot_qdot(kAxisY));
  out.jdot_qdot(kAxisPhi) = typename ModelTypes<Scalar>::accel_type{};
  return out;
}

/// point_pose, point_jacobian and point_jdot_qdot sharing the link trigonometry.
template <typename Scalar, int N>
PointKinematics<Scalar, N> point_kinematics(
    const ArmParams<Scalar, N>& arm, const Vec<Scalar, N>& q_rad,
    const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps,
    const LinkPoint<Scalar>& point) {
  return point_kinematics(arm, arm_motion(q_rad, qd_radps), point);
}

}  // namespace mpic::model
