// Task space: the stages that map the arm's state into the stacked task rows, and the
// measured world wrenches into the task axes.
//
//   task_kinematics       X, J_c, J̇_c qd and J_c qd of every task point (Sec. II-B; polar
//                         points through model/polar_task.hpp), rows without a task axis zero
//   task_mobility         M(q), h(q, qd) (5); Y = L^-1 J_c^T (M = L L^T), X = M^-1 J_c^T,
//                         S = J_c M^-1 J_c^T = Y^T Y (the mobility of (41))
//   natural_acceleration  F_c from the sample, nu = S F_c + X^T tau_d = J_c qdd_nat with
//                         qdd_nat = M^-1 (J_c^T F_c + tau_d): the reference of the levels
//   task_force            a world wrench as forces on a point's task axes (for the loop's
//                         sample gate)
#pragma once

#include "mpic/control/params.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"
#include "mpic/model/planar_dynamics.hpp"
#include "mpic/model/planar_kinematics.hpp"
#include "mpic/model/polar_task.hpp"

namespace mpic::control {

/// X, J_c, J̇q̇ and v = J_c qd of the task points, in J_c order [v1; v2; e], from the link
/// trigonometry of `motion` (shared with the dynamics).
template <typename S, int N, int NV>
MPIC_STAGE void task_kinematics(const Params<S, N, NV>& p, const model::ArmMotion<S, N>& motion,
                     const Vec<Rate<S>, N>& qd_radps, StepData<S, N, NV>& d) {
  using Ops = linalg::ScalarOps<S>;
  for (int j = 0; j < kPoints<NV>; ++j) {
    const PointParams<S>& pp = p.pts[j];
    const auto pk = model::point_kinematics(p.dyn.geometry, motion, pp.point);
    Vec<S, 3> X = pk.pose;
    Mat<S, 3, N> J = pk.jacobian;
    Vec<ModelAccel<S>, 3> jdq = pk.jdot_qdot;
    if (pp.polar) {
      constexpr S kMinRadius = detail::konst<S>(kPolarMinRadiusM);
      const auto pol = model::polar_kinematics(pk, qd_radps, pp.center_x_m, pp.center_y_m, kMinRadius);
      for (int r = 0; r < 2; ++r) {
        X(r) = pol.pose(r);
        jdq(r) = pol.jdot_qdot(r);
        for (int k = 0; k < N; ++k) J(r, k) = pol.jacobian(r, k);
      }
      X(2) = Ops::zero();
      jdq(2) = linalg::ScalarOps<ModelAccel<S>>::zero();
      for (int k = 0; k < N; ++k) J(2, k) = Ops::zero();
    }
    for (int r = 0; r < 3; ++r) {
      // Rows without a task axis (l = 2: the third) are zero. A branch on the configuration,
      // not on the data: every step of a configuration takes the same path.
      const int i = 3 * j + r;
      if (pp.row_used[r]) {
        d.x(i) = X(r);
        d.jdq(i) = linalg::multiply<TaskAccel<S>>(jdq(r), one_unit<S>());
        for (int k = 0; k < N; ++k) d.jc(i, k) = J(r, k);
      } else {
        d.x(i) = Ops::zero();
        d.jdq(i) = linalg::ScalarOps<TaskAccel<S>>::zero();
        for (int k = 0; k < N; ++k) d.jc(i, k) = Ops::zero();
      }
    }
  }
  linalg::matvec(d.jc, qd_radps, d.v);
}

/// M(q), h(q, qd), and the mobilities X = M^-1 J_c^T and S = J_c M^-1 J_c^T of the task rows
/// (reads d.jc): Y = L^-1 J_c^T with M = L L^T, S = Y^T Y (exactly symmetric; the factor's
/// error enters once, cond(L) = sqrt(cond M)), X = L^-T Y. The conventional law reads X's
/// end-effector columns only (targets.hpp, FirstPoint): the virtual end-points' are zero.
template <typename S, int N, int NV>
MPIC_STAGE void task_mobility(const Params<S, N, NV>& p, const model::ArmMotion<S, N>& motion,
                   const Vec<Rate<S>, N>& qd_radps, StepData<S, N, NV>& d) {
  constexpr int kRows = kTaskRows<NV>;
  model::dynamics(p.dyn, p.dyn_constants, motion, qd_radps, d.dyn);
  linalg::CholeskyFactor<Inertia<S>, N> chol;
  d.m_ok = linalg::cholesky_factor(d.dyn.mass_matrix, p.min_pivot_kgm2, chol) == linalg::Status::kOk;
  Mat<S, N, kRows> jt;
  linalg::transpose(d.jc, jt);
  Mat<HalfMobility<S>, N, kRows> y_half;
  linalg::forward_substitute(chol, jt, y_half);
  if (NV > 0 && p.law == Law::kConventional) {
    constexpr int kE = kVirtualRows<NV>;
    const Mat<HalfMobility<S>, N, 3> y_e = block<0, kE, N, 3>(y_half);
    Mat<Mobility<S>, N, 3> x_e;
    linalg::back_substitute(chol, y_e, x_e);
    for (int k = 0; k < N; ++k) {
      for (int c = 0; c < kE; ++c) d.xm(k, c) = linalg::ScalarOps<Mobility<S>>::zero();
      for (int r = 0; r < 3; ++r) d.xm(k, kE + r) = x_e(k, r);
    }
  } else {
    linalg::back_substitute(chol, y_half, d.xm);
  }
  linalg::gram(y_half, d.s);
}

/// F_c = [F_v; F_e] from the sample, and nu = S F_c + X^T tau_d (reads d.s, d.xm, d.tau_d)
/// on the rows of points FirstPoint.. (targets.hpp: the points the law reads; the rows before
/// them zero).
template <int FirstPoint, typename S, int N, int NV>
MPIC_STAGE void natural_acceleration(const Sample<S, N, NV>& in, StepData<S, N, NV>& d) {
  constexpr int kRows = kTaskRows<NV>;
  constexpr int kE = kVirtualRows<NV>;
  for (int r = 0; r < kPointRows; ++r) {
    d.f_c(kE + r) = in.f_e(r);
    for (int j = 0; j < NV; ++j) d.f_c(3 * j + r) = in.f_v[j](r);
  }
  static_assert(FirstPoint >= 0 && FirstPoint <= kEndEffector<NV>, "a task point");
  constexpr int kFirstRow = 3 * FirstPoint;  // rows [v1; v2; e], three per point
  for (int i = 0; i < kFirstRow; ++i) d.nu(i) = linalg::ScalarOps<TaskAccel<S>>::zero();
  for (int i = kFirstRow; i < kRows; ++i) {
    // One sum in the coarser product format, rounded once (S F_c's finer products join it
    // rounded to that format).
    linalg::Dot<Mobility<S>, Torque<S>> acc{};
    MPIC_UNROLL for (int k = 0; k < N; ++k) acc.mac(d.xm(k, i), d.tau_d(k));
    MPIC_UNROLL for (int c = 0; c < kRows; ++c) linalg::mac_rounded(acc, d.s(i, c), d.f_c(c));
    d.nu(i) = acc.template result<TaskAccel<S>>();
  }
}

/// The world wrench w = (F_x [N], F_y [N], M_z [N m]) on point pp as forces on its task axes
/// (zero if !valid), at joint angles q_rad. Cartesian: the first dim components. Polar (phi
/// [rad], r [m]) about c, d = p - c from the forward kinematics: by power equivalence
/// J_polar^T F_polar = J_xy^T F_xy with J_phi = u_perp^T J_xy / r and J_r = u^T J_xy
/// (polar_task.hpp), F_xy = F_phi u_perp / r + F_r u, hence
///   F_phi = d_x F_y - d_y F_x [N m],   F_r = (d_x F_x + d_y F_y) / r [N]
/// (the moment M_z has no polar axis and is dropped, as for a Cartesian point of dim 2).
/// False if F_phi or F_r leaves +-limit (formed in the task-force format, which holds more
/// than the force format: F_r reaches sqrt(2) times a component).
template <typename S, int N>
bool task_force(const model::ArmParams<S, N>& arm, const PointParams<S>& pp, const Vec<S, N>& q_rad,
                bool valid, const Force<S> (&w)[kPointRows], TaskForce<S> limit,
                Vec<Force<S>, kPointRows>& f) {
  using FOps = linalg::ScalarOps<Force<S>>;
  f = Vec<Force<S>, kPointRows>::zero();
  if (!valid) return true;
  if (!pp.polar) {
    for (int r = 0; r < kPointRows; ++r) f(r) = pp.row_used[r] ? w[r] : FOps::zero();
    return true;
  }
  const auto pose = model::point_pose(arm, q_rad, pp.point);
  const S dx_m = pose(model::kAxisX) - pp.center_x_m;
  const S dy_m = pose(model::kAxisY) - pp.center_y_m;
  linalg::Dot<S, S> r_sq{};
  r_sq.mac(dx_m, dx_m);
  r_sq.mac(dy_m, dy_m);
  const S r_m = r_sq.template sqrt_result<S>();
  constexpr S kMinR = detail::konst<S>(kPolarMinRadiusM);
  const S r_div_m = linalg::ScalarOps<S>::select(r_m < kMinR, kMinR, r_m);
  linalg::Dot<S, Force<S>> f_phi{};
  f_phi.mac(dx_m, w[model::kAxisY]);
  f_phi.msub(dy_m, w[model::kAxisX]);
  const Unit<S> ux = linalg::divide<Unit<S>>(dx_m, r_div_m);
  const Unit<S> uy = linalg::divide<Unit<S>>(dy_m, r_div_m);
  linalg::Dot<Unit<S>, Force<S>> f_r{};
  f_r.mac(ux, w[model::kAxisX]);
  f_r.mac(uy, w[model::kAxisY]);
  const TaskForce<S> phi_wide = f_phi.template result<TaskForce<S>>();
  const TaskForce<S> r_wide = f_r.template result<TaskForce<S>>();
  if (!within(phi_wide, limit) || !within(r_wide, limit)) return false;
  f(model::kPolarPhi) = f_phi.template result<Force<S>>();
  f(model::kPolarR) = f_r.template result<Force<S>>();
  return true;
}

}  // namespace mpic::control
