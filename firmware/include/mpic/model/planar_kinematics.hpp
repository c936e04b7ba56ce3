// Kinematics of any point on any link of a planar N-link serial arm.
//
// Conventions (the same as the float64 reference, tools/mpic_ref/arm.py):
//   * Joints and links are numbered 1..N as in the paper; link k rotates about joint k.
//   * q[k-1] [rad] is the angle of link k relative to link k-1 (link 0 = world x axis);
//     the absolute angle of link k is phi_k = q_1 + ... + q_k [rad].
//   * Joint 1 is at the world origin. A point on link k at distance s [m] from joint k has
//     the task coordinates X = (x [m], y [m], phi_k [rad]) in the world frame (l = 3).
//
// Header-only, no heap, sizes fixed at compile time, templated on the scalar type so that
// float and double builds exist. Trigonometry goes through Math<Scalar> so that the
// fixed-point core can supply its own.
#pragma once

#include <cassert>
#include <cmath>
#include <cstddef>

#include "mpic/linalg/mat.hpp"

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

/// Scalar math used by the kinematics; specialise it to swap the trigonometry (e.g. integer
/// trig for the fixed-point core). The default calls std::sin / std::cos.
template <typename Scalar>
struct Math {
  /// sin of angle_rad [rad], dimensionless.
  static Scalar sin(Scalar angle_rad) { return std::sin(angle_rad); }
  /// cos of angle_rad [rad], dimensionless.
  static Scalar cos(Scalar angle_rad) { return std::cos(angle_rad); }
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

/// Per-link terms of a point up to its link (entries 0 .. link-1 are set): absolute angle,
/// its cos/sin, and the lever length of each link toward the point (the link length, or s
/// for the point's own link).
template <typename Scalar, int N>
struct LinkTerms {
  Scalar phi_rad[extent(N)];  ///< absolute angle of link j+1 [rad]
  Scalar cos_phi[extent(N)];  ///< cos(phi_rad[j]), dimensionless
  Scalar sin_phi[extent(N)];  ///< sin(phi_rad[j]), dimensionless
  Scalar lever_m[extent(N)];  ///< length of link j+1 toward the point [m]
};

template <typename Scalar, int N>
constexpr void check_point(const ArmParams<Scalar, N>& arm, const LinkPoint<Scalar>& point) {
  assert(1 <= point.link && point.link <= N);
  assert(Scalar(0) <= point.s_m && point.s_m <= arm.length_m[point.link - 1]);
  (void)arm;
  (void)point;
}

template <typename Scalar, int N>
LinkTerms<Scalar, N> link_terms(const ArmParams<Scalar, N>& arm, const Vec<Scalar, N>& q_rad,
                                const LinkPoint<Scalar>& point) {
  check_point(arm, point);
  LinkTerms<Scalar, N> t{};
  Scalar phi_rad = Scalar(0);
  for (int j = 0; j < point.link; ++j) {
    phi_rad += q_rad(j);
    t.phi_rad[j] = phi_rad;
    t.cos_phi[j] = Math<Scalar>::cos(phi_rad);
    t.sin_phi[j] = Math<Scalar>::sin(phi_rad);
    t.lever_m[j] = (j == point.link - 1) ? point.s_m : arm.length_m[j];
  }
  return t;
}

}  // namespace detail

/// Pose X = (x [m], y [m], phi_k [rad]) of `point` in the world frame at joint angles q_rad
/// [rad]. Index the result with TaskAxis.
template <typename Scalar, int N>
Vec<Scalar, kPoseDim> point_pose(const ArmParams<Scalar, N>& arm, const Vec<Scalar, N>& q_rad,
                                 const LinkPoint<Scalar>& point) {
  const auto t = detail::link_terms(arm, q_rad, point);
  auto pose = Vec<Scalar, kPoseDim>::zero();
  for (int j = 0; j < point.link; ++j) {
    pose(kAxisX) += t.lever_m[j] * t.cos_phi[j];
    pose(kAxisY) += t.lever_m[j] * t.sin_phi[j];
  }
  pose(kAxisPhi) = t.phi_rad[point.link - 1];
  return pose;
}

/// Analytic Jacobian dX/dq of point_pose, 3 x N: rows x [m/rad], y [m/rad], phi [rad/rad].
/// Column j (1-based) for j <= k is z x (p - p_joint_j) stacked over 1; zero for j > k.
template <typename Scalar, int N>
Mat<Scalar, kPoseDim, N> point_jacobian(const ArmParams<Scalar, N>& arm,
                                        const Vec<Scalar, N>& q_rad,
                                        const LinkPoint<Scalar>& point) {
  const auto t = detail::link_terms(arm, q_rad, point);
  auto jac = Mat<Scalar, kPoseDim, N>::zero();
  // r = p - p_joint_j, accumulated from the point back to joint 1.
  Scalar rx_m = Scalar(0);
  Scalar ry_m = Scalar(0);
  for (int j = point.link - 1; j >= 0; --j) {
    rx_m += t.lever_m[j] * t.cos_phi[j];
    ry_m += t.lever_m[j] * t.sin_phi[j];
    jac(kAxisX, j) = -ry_m;
    jac(kAxisY, j) = rx_m;
    jac(kAxisPhi, j) = Scalar(1);
  }
  return jac;
}

/// Jdot(q, qd) qd of the point: its task acceleration at zero joint acceleration,
/// (x [m/s^2], y [m/s^2], phi [rad/s^2]; the phi entry is 0), at joint angles q_rad [rad]
/// and joint velocities qd_radps [rad/s].
template <typename Scalar, int N>
Vec<Scalar, kPoseDim> point_jdot_qdot(const ArmParams<Scalar, N>& arm,
                                      const Vec<Scalar, N>& q_rad,
                                      const Vec<Scalar, N>& qd_radps,
                                      const LinkPoint<Scalar>& point) {
  const auto t = detail::link_terms(arm, q_rad, point);
  auto acc = Vec<Scalar, kPoseDim>::zero();
  Scalar omega_radps = Scalar(0);  // absolute angular velocity of link j [rad/s]
  for (int j = 0; j < point.link; ++j) {
    omega_radps += qd_radps(j);
    const Scalar centripetal_mps2 = omega_radps * omega_radps * t.lever_m[j];
    acc(kAxisX) -= centripetal_mps2 * t.cos_phi[j];
    acc(kAxisY) -= centripetal_mps2 * t.sin_phi[j];
  }
  return acc;
}

}  // namespace mpic::model
