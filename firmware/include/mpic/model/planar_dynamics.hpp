// Dynamics of a planar N-link serial arm: the inertia matrix M(q) and the bias torques
// h(q, qd) of the paper's motion equation (5), M(q) qdd + h(q, qd) = tau + J^T F.
//
// The specification is the float64 reference (tools/mpic_ref/arm.py, Kane's form), from the
// Jacobians J_c,k (rows x, y) of the centre of mass c_k of every link k and its acceleration
// at zero joint acceleration a_c,k = J̇_c,k q̇:
//     M = sum_k m_k J_c,k^T J_c,k + I_k J_w,k^T J_w,k   (J_w,k = [1 .. 1 0 .. 0], k ones)
//     h = sum_k m_k J_c,k^T (a_c,k - g_world) + b .* qd  (g_world = (0, -g): gravity along -y)
// Column i of J_c,k is z x (c_k - p_i) (p_i the position of joint i), so
//     M_ij = sum_{k >= max(i,j)} m_k (c_k - p_i) . (c_k - p_j) + I_k,
//     h_i  = sum_{k >= i} (c_k - p_i) x f_k + b_i qd_i,  f_k = m_k (a_c,k - g_world),
// with the 2-D cross product r x f = r_x f_y - r_y f_x. This header evaluates the same algebra
// in O(N^2) for M and O(N) for h by the planar composite-rigid-body recursions (derivation:
// docs/model.md, "Recursions"); with u_j = (cos phi_j, sin phi_j), w_j = l_j u_j the vector
// from joint j to joint j+1 and a_j the distance of c_j from joint j:
//   mu_j    = m_j a_j + (sum_{k>j} m_k) l_j                     constant [kg m]
//   s_j     = sum_{k>=j} m_k (c_k - p_j) = sum_{m>=j} mu_m u_m   first moment [kg m]
//   Ibar_j  = sum_{k>=j} I_k + m_k |c_k - p_j|^2                 [kg m^2]
//           = Ibar_{j+1} + I_j + m_j a_j^2 + (sum_{k>j} m_k) l_j^2 + 2 w_j . s_{j+1}
//   M_ij    = Ibar_j + (p_j - p_i) . s_j = Ibar_j + sum_{m=i}^{j-1} w_m . s_j   (i <= j)
//   A_k     = a_c,k - g_world = -sum_{j<k} omega_j^2 l_j u_j - omega_k^2 a_k u_k + (0, g)
//   F_j     = sum_{k>=j} m_k A_k                                 force [N]
//   G_j     = l_j F_{j+1} + a_j m_j A_j = sum_{k>=j} m_k (lever of link j toward c_k) A_k  [N m]
//   h_i     = sum_{j>=i} u_j x G_j + b_i qd_i
// (omega_j = qd_1 + .. + qd_j, the absolute rate of link j.)
//
// Header-only C++17, no heap, N = 2..6 fixed at compile time, templated on the scalar
// (float, double, fx::Fixed<F>; quantities in the types of ModelTypes<Scalar>,
// planar_kinematics.hpp, and DynamicsTypes<Scalar> below). Fixed point: every element of M
// and h is ONE rounding of an exact 64-bit sum (linalg::Dot) whose inputs are rounded once
// each: for M w_j, mu_j, s_j (the running exact sum of mu_m u_m, rounded per j), m_j a_j and
// (sum m) l_j; for h the centre accelerations A_k (bit for bit point_jdot_qdot's, plus
// gravity) — the forces F_j, m_j A_j and the moments G_j stay 64-bit sums (add_scaled
// multiplies a 32-bit factor into a 64-bit sum with one rounding, at 2^-34 N m for G and
// 2^-30 N m for h). The loops run a fixed number of times for a given N; no data-dependent
// branch. The paper's (5) itself is unchanged: the recursions are the same sums regrouped.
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

/// Types of the dynamics' own intermediate quantities (in addition to ModelTypes<Scalar>).
/// Floating point: Scalar (and sums of it). Fixed point (docs/model.md):
///   link_vector Q27 +-4 m  w_j = l_j u_j, the vector of one link (links shorter than 4 m;
///                          Table I 0.4 m): 2 bits finer than the Scalar's Q25, so that its
///                          rounding, times first moments |s| up to ~30 kg m, stays near
///                          half an LSB of M (Q22)
///   force_sum   Q40        F_j, m_j A_j [N]: exact sums of mass (Q22) x accel (Q18) products
///   moment_sum  Q(F+8)     G_j [N m] (Q33, +-2^30 N m): a lever (Q F) times a force sum,
///                          one 32-bit word below the product (add_scaled's cheapest shift)
///   torque_sum  Q(F+4)     h's sum [N m] (Q29): a unit (Q28) times a moment sum, likewise
template <typename Scalar, typename Enable = void>
struct DynamicsTypes {
  static_assert(std::is_floating_point_v<Scalar>, "DynamicsTypes: float, double or fx::Fixed<F>");
  using link_vector_type = Scalar;  ///< w_j = l_j u_j [m]
  using force_sum_type = linalg::Dot<Scalar, Scalar>;   ///< F_j, m_j A_j [N]
  using moment_sum_type = linalg::Dot<Scalar, Scalar>;  ///< G_j [N m]
  using torque_sum_type = linalg::Dot<Scalar, Scalar>;  ///< h [N m]
};

template <int F>
struct DynamicsTypes<fx::Fixed<F>> {
 private:
  using Types = ModelTypes<fx::Fixed<F>>;
  template <int K>  // an exact sum in Q(K)
  using SumOf = linalg::Dot<fx::Fixed<K / 2>, fx::Fixed<K - K / 2>>;
  static constexpr int kWordBits = 32;
  static constexpr int kForceFrac =
      Types::mass_type::kFracBits + Types::accel_type::kFracBits;  // 40
  static constexpr int kMomentFrac = F + kForceFrac - kWordBits;    // 33
  static constexpr int kTorqueFrac =
      Types::unit_type::kFracBits + kMomentFrac - kWordBits;  // 29

 public:
  using link_vector_type = fx::Fixed<27>;
  using force_sum_type = linalg::Dot<typename Types::mass_type, typename Types::accel_type>;
  using moment_sum_type = SumOf<kMomentFrac>;
  using torque_sum_type = SumOf<kTorqueFrac>;
};

/// The configuration constants of the recursions, per link j (0-based), with
/// M+_j = sum_{k>j} m_k [kg]: mass_com[j] = m_j a_j (one rounding), mass_len[j] = M+_j l_j
/// and mu[j] = m_j a_j + M+_j l_j (each one rounding of the exact sum of the products m_k l_j,
/// m_j a_j) [kg m]. They depend on DynamicsParams alone (N (N + 3) / 2 products): a caller
/// that evaluates one arm every period computes them once, at set-up (the controller's
/// configure()), and passes them to dynamics().
template <typename Scalar, int N>
struct DynamicsConstants {
  using Types = ModelTypes<Scalar>;
  typename Types::mass_length_type mass_com[detail::extent(N)];
  typename Types::mass_length_type mass_len[detail::extent(N)];
  typename Types::mass_length_type mu[detail::extent(N)];
};

template <typename Scalar, int N>
void dynamics_constants(const DynamicsParams<Scalar, N>& p, DynamicsConstants<Scalar, N>& c) {
  using Types = ModelTypes<Scalar>;
  using MassLength = typename Types::mass_length_type;
  MPIC_UNROLL for (int j = 0; j < N; ++j) {
    c.mass_com[j] = linalg::multiply<MassLength>(p.mass_kg[j], p.com_m[j]);
    linalg::Dot<typename Types::mass_type, Scalar> moment{};
    MPIC_UNROLL for (int k = j + 1; k < N; ++k) moment.mac(p.mass_kg[k], p.geometry.length_m[j]);
    c.mass_len[j] = moment.template result<MassLength>();
    moment.mac(p.mass_kg[j], p.com_m[j]);
    c.mu[j] = moment.template result<MassLength>();
  }
}

namespace detail {

/// sum += l f for floating point (f a sum).
template <typename TR, std::enable_if_t<std::is_floating_point_v<TR>, int> = 0>
void add_scaled(linalg::Dot<TR, TR>& sum, TR l, const linalg::Dot<TR, TR>& f) {
  sum.add(l * f.template result<TR>());
}

/// sum += l f for Fixed, f an EXACT sum (a Dot, format Fa + Fb) and l a Fixed<Fl>: the exact
/// product l f (format Fl + Fa + Fb) rounded once (half up) to the sum's format, s = kShift
/// bits coarser (1 <= s <= 32; 32 is the cheapest: no shifts), without first rounding f to 32
/// bits. With f = h 2^32 + lo, lo the low word read as SIGNED (lo in [-2^31, 2^31)) and
/// h = (the high word) + (lo < 0):
///     round(l f / 2^s) = l h 2^(32 - s) + round(l lo / 2^s)     exactly,
/// two signed 32 x 32 -> 64 products (SMULL, SMLAL; |l lo| <= 2^60). The sum is formed in
/// unsigned (modular) arithmetic: exact whenever the contribution fits the sum's format
/// (2^30 N m for the moments G_j in Q33, 2^34 N m for h's Q29).
template <int Fs, int Ft, int Fl, int Fa, int Fb>
void add_scaled(linalg::Dot<fx::Fixed<Fs>, fx::Fixed<Ft>>& sum, fx::Fixed<Fl> l,
                const linalg::Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& f) noexcept {
  constexpr int kShift = Fl + Fa + Fb - (Fs + Ft);
  constexpr int kWordBits = 32;
  static_assert(1 <= kShift && kShift <= kWordBits, "add_scaled: the product must be finer");
  const std::int64_t v = f.acc.raw;
  const std::int32_t lo = static_cast<std::int32_t>(static_cast<std::uint32_t>(v));
  const std::int32_t hi = static_cast<std::int32_t>(v >> kWordBits) +
                          static_cast<std::int32_t>(static_cast<std::uint32_t>(lo) >> 31);
  const std::int64_t lo_part = fx::round_shift(std::int64_t{lo} * l.raw(), kShift);
  const std::int64_t hi_part = std::int64_t{hi} * l.raw();  // |hi l| < 2^60
  sum.acc.raw = static_cast<std::int64_t>(
      static_cast<std::uint64_t>(sum.acc.raw) +
      (static_cast<std::uint64_t>(hi_part) << (kWordBits - kShift)) +
      static_cast<std::uint64_t>(lo_part));
}

/// into += from for floating-point sums.
template <typename TR, std::enable_if_t<std::is_floating_point_v<TR>, int> = 0>
void add_sum(linalg::Dot<TR, TR>& into, const linalg::Dot<TR, TR>& from) {
  into.add(from.template result<TR>());
}

/// into += from for exact Fixed sums of one format (exact).
template <int Fa, int Fb>
void add_sum(linalg::Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& into,
             const linalg::Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& from) noexcept {
  into.acc.raw += from.acc.raw;
}

/// into += 2 from for floating-point sums (the doubling exact, one rounding).
template <typename TR, std::enable_if_t<std::is_floating_point_v<TR>, int> = 0>
void add_twice(linalg::Dot<TR, TR>& into, const linalg::Dot<TR, TR>& from) {
  const TR x = from.template result<TR>();
  into.add(x + x);
}

/// into += 2 from for exact Fixed sums of one format (exact).
template <int Fa, int Fb>
void add_twice(linalg::Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& into,
               const linalg::Dot<fx::Fixed<Fa>, fx::Fixed<Fb>>& from) noexcept {
  into.acc.raw += from.acc.raw * 2;
}

/// M(q) by the composite-rigid-body recursion from the tip (header comment): per j (N-1 .. 0)
/// s_j, Ibar_j as a running exact sum, then column j of M from Ibar_j by adding w_i . s_j for
/// i = j-1 .. 0. Every element one rounding of an exact sum (format mass_length x link_vector,
/// Q49 for Fixed: room for 2^14 kg m^2; the partial sums are bounded by
/// sum_j (I_j + m_j a_j^2 + M+_j l_j^2 + 2 l_j |s_{j+1}|) + L |s| <= sum I + 4 L^2 sum m, L the
/// reach: 417 kg m^2 for Table I).
template <typename Scalar, int N>
void mass_matrix_from(const DynamicsParams<Scalar, N>& p, const DynamicsConstants<Scalar, N>& c,
                      const LinkTrig<Scalar, N>& t,
                      Mat<typename ModelTypes<Scalar>::inertia_type, N, N>& m) {
  using Types = ModelTypes<Scalar>;
  using MassLength = typename Types::mass_length_type;
  using LinkVector = typename DynamicsTypes<Scalar>::link_vector_type;
  using Unit = typename Math<Scalar>::unit_type;
  using Inertia = typename Types::inertia_type;
  using MomentSum = linalg::Dot<MassLength, LinkVector>;

  // w_j = l_j u_j [m], one rounding each.
  LinkVector wx_m[extent(N)];
  LinkVector wy_m[extent(N)];
  MPIC_UNROLL for (int j = 0; j < N; ++j) {
    wx_m[j] = linalg::multiply<LinkVector>(p.geometry.length_m[j], t.cos_phi[j]);
    wy_m[j] = linalg::multiply<LinkVector>(p.geometry.length_m[j], t.sin_phi[j]);
  }

  linalg::Dot<MassLength, Unit> sx_sum{};  // exact s_j = sum_{m>=j} mu_m u_m
  linalg::Dot<MassLength, Unit> sy_sum{};
  MassLength sx_kgm = linalg::ScalarOps<MassLength>::zero();  // s_{j+1}, rounded
  MassLength sy_kgm = linalg::ScalarOps<MassLength>::zero();
  MomentSum ibar{};  // Ibar_j, exact
  // (Fixed: every sum below is exact, so their grouping changes no bit; floating point: each
  // step of Ibar and each (p_j - p_i) . s_j is summed on its own before it joins the larger
  // Ibar_j, which keeps float's M as accurate as the Jacobian form's: docs/model.md.)
  MPIC_UNROLL for (int j = N - 1; j >= 0; --j) {
    // Ibar_j = Ibar_{j+1} + [I_j + m_j a_j^2 + M+_j l_j^2 + 2 w_j . s_{j+1}].
    MomentSum step{};
    step.add(p.inertia_kgm2[j]);
    linalg::mac_rounded(step, c.mass_com[j], p.com_m[j]);
    linalg::mac_rounded(step, c.mass_len[j], p.geometry.length_m[j]);
    MomentSum lever{};  // w_j . s_{j+1}
    lever.mac(sx_kgm, wx_m[j]);
    lever.mac(sy_kgm, wy_m[j]);
    add_twice(step, lever);
    add_sum(ibar, step);
    sx_sum.mac(c.mu[j], t.cos_phi[j]);
    sy_sum.mac(c.mu[j], t.sin_phi[j]);
    sx_kgm = sx_sum.template result<MassLength>();
    sy_kgm = sy_sum.template result<MassLength>();
    // Column j: M_ij = Ibar_j + (p_j - p_i) . s_j, (p_j - p_i) . s_j = sum_{m=i}^{j-1} w_m . s_j.
    m(j, j) = ibar.template result<Inertia>();
    MomentSum offset{};
    MPIC_UNROLL for (int i = j - 1; i >= 0; --i) {
      offset.mac(sx_kgm, wx_m[i]);
      offset.mac(sy_kgm, wy_m[i]);
      MomentSum element = ibar;
      add_sum(element, offset);
      m(i, j) = element.template result<Inertia>();
      m(j, i) = m(i, j);
    }
  }
}

/// h(q, qd): the centre accelerations A_k by a forward recursion (the exact running sum of
/// the centripetal terms, as jdot_qdot_xy's, plus gravity), then from the tip the exact
/// forces F_{j+1} and m_j A_j, the link moments G_j (sums, never rounded) and
/// h_j = sum_{j'>=j} u_j' x G_j' + b_j qd_j (one rounding of an exact sum).
template <typename Scalar, int N>
void bias_from(const DynamicsParams<Scalar, N>& p, const LinkTrig<Scalar, N>& t,
               const typename ModelTypes<Scalar>::rate_sq_type (&omega_sq)[extent(N)],
               const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps,
               Vec<typename ModelTypes<Scalar>::torque_type, N>& h) {
  using Types = ModelTypes<Scalar>;
  using Unit = typename Math<Scalar>::unit_type;
  using Centripetal = typename Types::centripetal_type;
  using Accel = typename Types::accel_type;
  using Torque = typename Types::torque_type;
  using ForceSum = typename DynamicsTypes<Scalar>::force_sum_type;    // [N]
  using MomentSum = typename DynamicsTypes<Scalar>::moment_sum_type;  // [N m]
  using TorqueSum = typename DynamicsTypes<Scalar>::torque_sum_type;  // [N m]

  // A_k = a_c,k - g_world [m/s^2]: -sum_{j<k} omega_j^2 l_j u_j - omega_k^2 a_k u_k + (0, g).
  // (Fixed: g joins the exact sum exactly, round(x + g) = round(x) + g for g on the grid:
  // bit for bit jdot_qdot_xy + g without a saturating add.)
  Accel ax_mps2[extent(N)];
  Accel ay_mps2[extent(N)];
  linalg::Dot<Centripetal, Unit> joint_ax{};  // acceleration of joint k, exact
  linalg::Dot<Centripetal, Unit> joint_ay{};
  MPIC_UNROLL for (int k = 0; k < N; ++k) {
    const Centripetal to_centre_mps2 = linalg::multiply<Centripetal>(omega_sq[k], p.com_m[k]);
    linalg::Dot<Centripetal, Unit> centre_ax = joint_ax;
    linalg::Dot<Centripetal, Unit> centre_ay = joint_ay;
    centre_ax.msub(to_centre_mps2, t.cos_phi[k]);
    centre_ay.msub(to_centre_mps2, t.sin_phi[k]);
    linalg::mac_rounded(centre_ay, p.gravity_mps2, linalg::ScalarOps<Unit>::one());  // - g_world_y
    ax_mps2[k] = centre_ax.template result<Accel>();
    ay_mps2[k] = centre_ay.template result<Accel>();
    const Centripetal to_joint_mps2 =
        linalg::multiply<Centripetal>(omega_sq[k], p.geometry.length_m[k]);
    joint_ax.msub(to_joint_mps2, t.cos_phi[k]);
    joint_ay.msub(to_joint_mps2, t.sin_phi[k]);
  }

  ForceSum fx_out{};  // F_{j+1} = sum_{k>j} m_k A_k [N], exact
  ForceSum fy_out{};
  TorqueSum moment{};  // sum_{j'>=j} u_j' x G_j' [N m]
  MPIC_UNROLL for (int j = N - 1; j >= 0; --j) {
    ForceSum fx_own{};  // m_j A_j [N], exact
    ForceSum fy_own{};
    fx_own.mac(p.mass_kg[j], ax_mps2[j]);
    fy_own.mac(p.mass_kg[j], ay_mps2[j]);
    // G_j = l_j F_{j+1} + a_j m_j A_j [N m], kept as a sum (never rounded to 32 bits: on a
    // straight arm spinning fast G_j is large while u_j x G_j, and h, are small).
    MomentSum gx{};
    MomentSum gy{};
    add_scaled(gx, p.geometry.length_m[j], fx_out);
    add_scaled(gx, p.com_m[j], fx_own);
    add_scaled(gy, p.geometry.length_m[j], fy_out);
    add_scaled(gy, p.com_m[j], fy_own);
    add_sum(fx_out, fx_own);
    add_sum(fy_out, fy_own);
    add_scaled(moment, t.cos_phi[j], gy);  // u_j x G_j = cos G_y - sin G_x
    add_scaled(moment, -t.sin_phi[j], gx);
    TorqueSum h_sum = moment;
    linalg::mac_rounded(h_sum, p.friction_Nms[j], qd_radps(j));  // b_j qd_j (Q44 -> Q29)
    h(j) = h_sum.template result<Torque>();
  }
}

}  // namespace detail

/// M(q) [kg m^2] and h(q, qd) [N m] into out, from a shared ArmMotion of (q, qd) (bit for bit
/// the same as from q and qd) and the arm's constants c = dynamics_constants(p), computed once
/// at set-up; qd_radps [rad/s] for the friction term.
template <typename Scalar, int N>
void dynamics(const DynamicsParams<Scalar, N>& p, const DynamicsConstants<Scalar, N>& c,
              const ArmMotion<Scalar, N>& motion,
              const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps, Dynamics<Scalar, N>& out) {
  detail::mass_matrix_from(p, c, motion.trig, out.mass_matrix);
  detail::bias_from(p, motion.trig, motion.omega_sq, qd_radps, out.bias);
}

/// The same, returned.
template <typename Scalar, int N>
Dynamics<Scalar, N> dynamics(const DynamicsParams<Scalar, N>& p, const DynamicsConstants<Scalar, N>& c,
                             const ArmMotion<Scalar, N>& motion,
                             const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps) {
  Dynamics<Scalar, N> out;
  dynamics(p, c, motion, qd_radps, out);
  return out;
}

/// The same, the constants computed on the way.
template <typename Scalar, int N>
Dynamics<Scalar, N> dynamics(const DynamicsParams<Scalar, N>& p, const ArmMotion<Scalar, N>& motion,
                             const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps) {
  DynamicsConstants<Scalar, N> c;
  dynamics_constants(p, c);
  return dynamics(p, c, motion, qd_radps);
}

/// M(q) [kg m^2] and h(q, qd) [N m] at joint angles q_rad [rad] and joint velocities
/// qd_radps [rad/s], from one pass of the trigonometry.
template <typename Scalar, int N>
Dynamics<Scalar, N> dynamics(const DynamicsParams<Scalar, N>& p, const Vec<Scalar, N>& q_rad,
                             const Vec<typename ModelTypes<Scalar>::rate_type, N>& qd_radps) {
  return dynamics(p, arm_motion(q_rad, qd_radps), qd_radps);
}

/// M(q) [kg m^2] alone (no velocity terms; bit for bit dynamics().mass_matrix).
template <typename Scalar, int N>
Mat<typename ModelTypes<Scalar>::inertia_type, N, N> mass_matrix(
    const DynamicsParams<Scalar, N>& p, const Vec<Scalar, N>& q_rad) {
  DynamicsConstants<Scalar, N> c;
  dynamics_constants(p, c);
  Mat<typename ModelTypes<Scalar>::inertia_type, N, N> m{};
  detail::mass_matrix_from(p, c, detail::link_trig(q_rad), m);
  return m;
}

}  // namespace mpic::model
