// Dynamics of a planar N-link serial arm: the inertia matrix M(q) and the bias torques
// h(q, qd) of the paper's motion equation (5), M(q) qdd + h(q, qd) = tau + J^T F.
//
// The same construction as the float64 reference (tools/mpic_ref/arm.py, Kane's form), from
// the Jacobians J_c,k (rows x, y) of the centre of mass of every link k and its acceleration
// at zero joint acceleration a_c,k = J̇_c,k q̇:
//     M = sum_k m_k J_c,k^T J_c,k + I_k J_w,k^T J_w,k   (J_w,k = [1 .. 1 0 .. 0], k ones)
//     h = sum_k m_k J_c,k^T (a_c,k - g_world) + b .* qd  (g_world = (0, -g): gravity along -y)
// so that M_ij = sum_{k >= max(i,j)} m_k (J_c,k[:, i] . J_c,k[:, j]) + I_k.
//
// Header-only C++17, no heap, N = 2..6 fixed at compile time, templated on the scalar
// (float, double, fx::Fixed<F>; quantities in the types of ModelTypes<Scalar>,
// planar_kinematics.hpp). Fixed point: the weighted Jacobian m_k J_c,k is rounded once into
// mass_length_type, then every element of M and of h is ONE rounding of an exact 64-bit sum
// (linalg::Dot; the friction product joins it at 2^-40 N m, far below the torque LSB). The
// loops run a fixed number of times for a given N; no data-dependent branch.
#pragma once

#include <cstdint>
#include <type_traits>

#include "mpic/fixed/fixed.hpp"
#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace mpic::model {

/// Rows of a link-centre Jacobian used by the dynamics (x, y; phi is J_w).
inline constexpr int kPlanarDim = 2;

/// Constant dynamic parameters of an N-joint planar arm (the model; no workspace).
template <typename Scalar, int N>
struct DynamicsParams {
  using Types = ModelTypes<Scalar>;
  ArmParams<Scalar, N> geometry;  ///< link lengths [m]
  /// Distance of the centre of mass of link k from joint k, com_m[k-1] [m], 0..length.
  Scalar com_m[detail::extent(N)];
  /// Mass of link k, mass_kg[k-1] [kg], > 0.
  typename Types::mass_type mass_kg[detail::extent(N)];
  /// Moment of inertia of link k about its centre of mass, inertia_kgm2[k-1] [kg m^2], >= 0.
  typename Types::inertia_type inertia_kgm2[detail::extent(N)];
  /// Magnitude of gravity along world -y [m/s^2], >= 0 (0: the arm moves in a horizontal
  /// plane).
  typename Types::accel_type gravity_mps2;
  /// Viscous friction of joint k, friction_Nms[k-1] [N m s/rad], >= 0.
  typename Types::damping_type friction_Nms[detail::extent(N)];
};

/// M(q) [kg m^2] (symmetric) and h(q, qd) [N m].
template <typename Scalar, int N>
struct Dynamics {
  using Types = ModelTypes<Scalar>;
  Mat<typename Types::inertia_type, N, N> mass_matrix;  ///< M(q) [kg m^2], symmetric
  Vec<typename Types::torque_type, N> bias;             ///< h(q, qd) [N m]
};

namespace detail {

/// sum += b r for floating point.
template <typename TR, std::enable_if_t<std::is_floating_point_v<TR>, int> = 0>
void add_product(linalg::Dot<TR, TR>& sum, TR b, TR r) {
  sum.add(b * r);
}

/// sum += b r for Fixed: the exact product (format Fb + Fr) joins the exact sum rounded once
/// to the sum's format (Fb + Fr >= the sum's fraction bits).
template <int Fa, int Fb, int Fx, int Fy>
void add_product(linalg::Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& sum, fx::Fixed<Fx> b,
                 fx::Fixed<Fy> r) noexcept {
  constexpr int kShift = Fx + Fy - (Fa + Fb);
  static_assert(kShift >= 0, "the product must be at least as fine as the sum");
  sum.acc.raw += fx::round_shift(std::int64_t{b.raw()} * r.raw(), kShift);
}

/// Centre-of-mass Jacobians (rows x, y) of every link, with the mass-weighted copies m_k J_c,k,
/// and the centre accelerations J̇_c,k q̇ minus gravity.
template <typename Scalar, int N>
struct CentreTerms {
  using Types = ModelTypes<Scalar>;
  Mat<Scalar, kPoseDim, N> jac[extent(N)];  ///< J of the centre of link k+1 (row phi unused)
  Mat<typename Types::mass_length_type, kPlanarDim, N> mass_jac[extent(N)];  ///< m_k J_c,k [kg m]
  typename Types::accel_type accel_x[extent(N)];  ///< x of J̇_c q̇ [m/s^2]
  typename Types::accel_type accel_y[extent(N)];  ///< y of J̇_c q̇ + g [m/s^2]
};

template <typename Scalar, int N>
void centre_terms(const DynamicsParams<Scalar, N>& p, const LinkTrig<Scalar, N>& t,
                  const typename ModelTypes<Scalar>::rate_sq_type (&omega_sq)[extent(N)],
                  CentreTerms<Scalar, N>& c) {
  using MassLength = typename ModelTypes<Scalar>::mass_length_type;
  for (int k = 0; k < N; ++k) {
    const LinkPoint<Scalar> centre{k + 1, p.com_m[k]};
    c.jac[k] = jacobian_from(p.geometry, t, centre);
    c.mass_jac[k] = Mat<MassLength, kPlanarDim, N>::zero();
    for (int a = 0; a < kPlanarDim; ++a)
      for (int j = 0; j <= k; ++j)
        c.mass_jac[k](a, j) = linalg::multiply<MassLength>(p.mass_kg[k], c.jac[k](a, j));
    jdot_qdot_xy(p.geometry, t, omega_sq, centre, c.accel_x[k], c.accel_y[k]);
    c.accel_y[k] += p.gravity_mps2;  // - g_world_y
  }
}

template <typename Scalar, int N>
void mass_matrix_from(const DynamicsParams<Scalar, N>& p, const CentreTerms<Scalar, N>& c,
                      Mat<typename ModelTypes<Scalar>::inertia_type, N, N>& m) {
  using Types = ModelTypes<Scalar>;
  using Inertia = typename Types::inertia_type;
  for (int i = 0; i < N; ++i) {
    for (int j = i; j < N; ++j) {
      // Links k >= j (>= i) move with joints i and j.
      linalg::Dot<typename Types::mass_length_type, Scalar> sum{};
      for (int k = j; k < N; ++k) {
        sum.mac(c.mass_jac[k](kAxisX, i), c.jac[k](kAxisX, j));
        sum.mac(c.mass_jac[k](kAxisY, i), c.jac[k](kAxisY, j));
        sum.add(p.inertia_kgm2[k]);
      }
      m(i, j) = sum.template result<Inertia>();
    }
    for (int j = 0; j < i; ++j) m(i, j) = m(j, i);
  }
}

template <typename Scalar, int N>
void bias_from(const DynamicsParams<Scalar, N>& p, const CentreTerms<Scalar, N>& c,
               const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps,
               Vec<typename ModelTypes<Scalar>::torque_type, N>& h) {
  using Types = ModelTypes<Scalar>;
  for (int i = 0; i < N; ++i) {
    linalg::Dot<typename Types::mass_length_type, typename Types::accel_type> sum{};
    for (int k = i; k < N; ++k) {
      sum.mac(c.mass_jac[k](kAxisX, i), c.accel_x[k]);
      sum.mac(c.mass_jac[k](kAxisY, i), c.accel_y[k]);
    }
    add_product(sum, p.friction_Nms[i], qd_radps(i));
    h(i) = sum.template result<typename Types::torque_type>();
  }
}

}  // namespace detail

/// M(q) [kg m^2] and h(q, qd) [N m] from a shared ArmMotion of (q, qd) (bit for bit the same
/// as from q and qd); qd_radps [rad/s] for the friction term.
template <typename Scalar, int N>
Dynamics<Scalar, N> dynamics(const DynamicsParams<Scalar, N>& p, const ArmMotion<Scalar, N>& motion,
                             const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps) {
  detail::CentreTerms<Scalar, N> c;
  detail::centre_terms(p, motion.trig, motion.omega_sq, c);
  Dynamics<Scalar, N> out;
  detail::mass_matrix_from(p, c, out.mass_matrix);
  detail::bias_from(p, c, qd_radps, out.bias);
  return out;
}

/// M(q) [kg m^2] and h(q, qd) [N m] at joint angles q_rad [rad] and joint velocities
/// qd_radps [rad/s], from one pass of the trigonometry.
template <typename Scalar, int N>
Dynamics<Scalar, N> dynamics(const DynamicsParams<Scalar, N>& p, const Vec<Scalar, N>& q_rad,
                             const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps) {
  return dynamics(p, arm_motion(q_rad, qd_radps), qd_radps);
}

/// M(q) [kg m^2] alone (no velocity terms).
template <typename Scalar, int N>
Mat<typename ModelTypes<Scalar>::inertia_type, N, N> mass_matrix(
    const DynamicsParams<Scalar, N>& p, const Vec<Scalar, N>& q_rad) {
  const auto t = detail::link_trig(q_rad);
  typename ModelTypes<Scalar>::rate_sq_type omega_sq[detail::extent(N)]{};  // q̇ = 0
  detail::CentreTerms<Scalar, N> c{};
  detail::centre_terms(p, t, omega_sq, c);
  Mat<typename ModelTypes<Scalar>::inertia_type, N, N> m{};
  detail::mass_matrix_from(p, c, m);
  return m;
}

}  // namespace mpic::model
