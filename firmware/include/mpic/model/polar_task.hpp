// Polar task coordinates X = (phi [rad], r [m]) of a point about a centre c (the paper's
// Fig. 10; the float64 reference is tools/mpic_ref/tasks.py, polar_map), with the Jacobian
// and J̇q̇, from the point's Cartesian kinematics (planar_kinematics.hpp):
//     d = p - c, r = |d|, phi = atan2(d_y, d_x), u = d / r, u_perp = (-u_y, u_x),
//     J_phi = u_perp^T J_p / r,  J_r = u^T J_p,
//     rdot = J_r qd,  phidot = J_phi qd,
//     (J̇q̇)_phi = (u_perp . a_p - 2 rdot phidot) / r,  (J̇q̇)_r = u . a_p + r phidot^2,
// with a_p = J̇_p q̇ the point's acceleration at zero joint acceleration.
//
// Polar coordinates are undefined at the centre: below min_radius_m the radius used in the
// divisions is clamped to min_radius_m (outputs stay finite, never NaN) and near_centre is set.
// Header-only, no heap, templated on the scalar (fx::Fixed: integer only, atan2 and sqrt of
// mpic/fixed/intmath.hpp, divisions by intmath::div_q in fixed steps; no data-dependent branch).
#pragma once

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"
#include "mpic/model/planar_dynamics.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace mpic::model {

/// Task dimension of polar coordinates (l = 2).
inline constexpr int kPolarDim = 2;

/// Row indices of polar task coordinates.
enum PolarAxis : int {
  kPolarPhi = 0,  ///< phi [rad] about the centre, or its rates [rad/s], [rad/s^2]
  kPolarR = 1,    ///< r [m] from the centre, or its rates [m/s], [m/s^2]
};

/// Polar pose, Jacobian and J̇q̇ of a point.
template <typename Scalar, int N>
struct PolarKinematics {
  using Types = ModelTypes<Scalar>;
  Vec<Scalar, kPolarDim> pose;              ///< (phi [rad], r [m])
  Mat<Scalar, kPolarDim, N> jacobian;       ///< rows phi [rad/rad], r [m/rad]
  Vec<typename Types::accel_type, kPolarDim> jdot_qdot;  ///< (phi [rad/s^2], r [m/s^2])
  bool near_centre;                         ///< r < min_radius_m: divisions used min_radius_m
};

/// Polar coordinates about centre (center_x_m, center_y_m) [m] of the point whose Cartesian
/// kinematics `point` (point_kinematics) were taken at joint velocities qd_radps [rad/s].
template <typename Scalar, int N>
PolarKinematics<Scalar, N> polar_kinematics(
    const PointKinematics<Scalar, N>& point,
    const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps, Scalar center_x_m,
    Scalar center_y_m, Scalar min_radius_m) {
  using Types = ModelTypes<Scalar>;
  using Unit = typename Math<Scalar>::unit_type;
  using InvLength = typename Types::inv_length_type;
  using Rate = typename Types::rate_type;
  using Velocity = typename Types::velocity_type;
  using Accel = typename Types::accel_type;
  using Ops = linalg::ScalarOps<Scalar>;

  const Scalar dx_m = point.pose(kAxisX) - center_x_m;
  const Scalar dy_m = point.pose(kAxisY) - center_y_m;
  linalg::Dot<Scalar, Scalar> r_sq{};
  r_sq.mac(dx_m, dx_m);
  r_sq.mac(dy_m, dy_m);
  const Scalar r_m = r_sq.template sqrt_result<Scalar>();  // one rounding of sqrt(exact sum)
  const bool near_centre = r_m < min_radius_m;
  const Scalar r_div_m = Ops::select(near_centre, min_radius_m, r_m);

  PolarKinematics<Scalar, N> out{};
  out.near_centre = near_centre;
  out.pose(kPolarPhi) = Math<Scalar>::atan2(dy_m, dx_m);
  out.pose(kPolarR) = r_m;

  // u = d / r (dimensionless), w = u_perp / r [1/m].
  const Unit ux = linalg::divide<Unit>(dx_m, r_div_m);
  const Unit uy = linalg::divide<Unit>(dy_m, r_div_m);
  const InvLength wx_pm = linalg::divide<InvLength>(-uy, r_div_m);
  const InvLength wy_pm = linalg::divide<InvLength>(ux, r_div_m);

  // Jacobian rows and the polar rates, each entry one rounding of an exact sum.
  linalg::Dot<Scalar, Rate> rdot_sum{};
  linalg::Dot<Scalar, Rate> phidot_sum{};
  for (int j = 0; j < N; ++j) {
    linalg::Dot<Unit, Scalar> jr{};
    jr.mac(ux, point.jacobian(kAxisX, j));
    jr.mac(uy, point.jacobian(kAxisY, j));
    linalg::Dot<InvLength, Scalar> jphi{};
    jphi.mac(wx_pm, point.jacobian(kAxisX, j));
    jphi.mac(wy_pm, point.jacobian(kAxisY, j));
    out.jacobian(kPolarR, j) = jr.template result<Scalar>();
    out.jacobian(kPolarPhi, j) = jphi.template result<Scalar>();
    rdot_sum.mac(out.jacobian(kPolarR, j), qd_radps(j));
    phidot_sum.mac(out.jacobian(kPolarPhi, j), qd_radps(j));
  }
  const Velocity rdot_mps = rdot_sum.template result<Velocity>();
  const Rate phidot_radps = phidot_sum.template result<Rate>();
  const Rate rdot_over_r_ps = linalg::divide<Rate>(rdot_mps, r_div_m);  // [1/s]

  // (J̇q̇)_phi = w . a_p - 2 phidot (rdot / r): one rounding of an exact sum.
  linalg::Dot<InvLength, Accel> a_phi{};
  a_phi.mac(wx_pm, point.jdot_qdot(kAxisX));
  a_phi.mac(wy_pm, point.jdot_qdot(kAxisY));
  linalg::mac_rounded(a_phi, -phidot_radps, rdot_over_r_ps);
  linalg::mac_rounded(a_phi, -phidot_radps, rdot_over_r_ps);
  out.jdot_qdot(kPolarPhi) = a_phi.template result<Accel>();

  // (J̇q̇)_r = u . a_p + r phidot^2 (two roundings: the sum, and r phidot^2).
  linalg::Dot<Unit, Accel> a_r{};
  a_r.mac(ux, point.jdot_qdot(kAxisX));
  a_r.mac(uy, point.jdot_qdot(kAxisY));
  const auto phidot_sq = linalg::multiply<typename Types::rate_sq_type>(phidot_radps, phidot_radps);
  out.jdot_qdot(kPolarR) =
      a_r.template result<Accel>() + linalg::multiply<Accel>(r_m, phidot_sq);
  return out;
}

}  // namespace mpic::model
