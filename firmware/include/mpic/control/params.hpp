// The compiled configuration of a controller (Pinocchio's Model): every constant the control
// step reads, in the controller's scalar, and compile_params(), which makes it from a
// validated Config (config.hpp) on the configuration path (double arithmetic, outside the
// step).
//
// Per task point: its link point, task axes (config.hpp's point_axes), desired trajectory
// (hold or (55)) and the period-average target of docs/discrete_time.md,
//     M_eff = M_t + dt/2 B_t + dt^2/4 K_t on the targeted axes (free axes drop out),
// as the gains M_eff^-1 M_t, M_eff^-1 B_t, M_eff^-1 K_t, M_eff^-1, M_eff and its factor C
// (C^T C = M_eff). For the first approach, W A^-1 W of A = M_c, B_c, K_c, |W| and M_c (the
// paper's (22)-(37)). A parameter that does not fit its fixed-point format is a range error
// (ConfigError::kRange, with the first such parameter, where it is, its value and the
// format's largest magnitude in an EnvelopeViolation), never a saturation in every step.
#pragma once

#include <cmath>
#include <limits>
#include <type_traits>

#include "mpic/control/block3.hpp"
#include "mpic/control/config.hpp"
#include "mpic/control/precise_deviation.hpp"
#include "mpic/control/step_types.hpp"
#include "mpic/control/types.hpp"
#include "mpic/model/planar_dynamics.hpp"

namespace mpic::control {

/// One task point's constants.
template <typename S>
struct PointParams {
  model::LinkPoint<S> point;
  bool polar;                        ///< polar task coordinates (phi, r) about the centre
  S center_x_m, center_y_m;          ///< polar centre, world frame [m]
  bool angular[kPointRows];          ///< rows whose deviation is an angle (wrapped)
  bool row_used[kPointRows];         ///< rows that are task axes (l = 2: the third is not)
  bool all_axes_used;                ///< no free axis among the dim task axes
  bool quintic;                      ///< (55) rather than hold
  Vec<S, kPointRows> hold_X;         ///< hold: desired task coordinates
  S quintic_r_m, quintic_phi0_rad;   ///< (55): radius [m], start angle [rad]
  InvTime<S> inv_tf;                 ///< (55): 1 / tf [1/s]
  InvTimeSq<S> inv_tf_sq;            ///< (55): 1 / tf^2 [1/s^2]
  Mat<GainM<S>, 3, 3> gain_m;        ///< M_eff^-1 M_t
  Mat<GainB<S>, 3, 3> gain_b;        ///< M_eff^-1 B_t [1/s]
  Mat<GainK<S>, 3, 3> gain_k;        ///< M_eff^-1 K_t [1/s^2]
  Mat<InvMass<S>, 3, 3> inv_m_eff;   ///< M_eff^-1 (0 on free axes)
  Mat<SqrtMass<S>, 3, 3> c;          ///< C: C^T C = M_eff (rows of free axes 0)
  Mat<TaskInertia<S>, 3, 3> m_eff;   ///< M_eff on the used axes (0 elsewhere) [kg]: C^T C
};

/// The whole compiled configuration of a Controller<S, N, NV>.
template <typename S, int N, int NV>
struct Params {
  static constexpr int kRows = kTaskRows<NV>;
  static constexpr int kVR = kVirtualBlock<NV>;
  model::DynamicsParams<S, N> dyn;
  model::DynamicsConstants<S, N> dyn_constants;  ///< dynamics_constants(dyn)
  Inertia<S> min_pivot_kgm2;         ///< Cholesky pivot floor of M(q): min_pivot_of(config)
  Law law;
  bool use_52;                       ///< dissipation (52) rather than (51)
  Damping<S> d_Nms;                  ///< d of (51), (52) [N m s/rad]
  Time<S> dt_s;                      ///< control period dt [s] (time format: for t + dt)
  Period<S> half_dt_s;               ///< dt / 2 [s], fine format (the targets' M_eff)
  PointParams<S> pts[linalg::detail::extent(kPoints<NV>)];  ///< [v1, v2, e]
  Mat<SqrtMass<S>, kVR, kVR> c_v;    ///< block-diagonal C of the virtual end-points
  // First approach, in J_c row order: D_A = W A^-1 W for A = M_c, B_c, K_c; |W|'s diagonal;
  // M_c.
  Mat<CmpM<S>, kRows, kRows> d_m;
  Mat<CmpB<S>, kRows, kRows> d_b;
  Mat<CmpK<S>, kRows, kRows> d_k;
  Vec<Weight<S>, kRows> w;
  Mat<ImpM<S>, kRows, kRows> m_c;
  Torque<S> tau_max_Nm[linalg::detail::extent(N)];            ///< |tau_k| limit, 0 = none
  Torque<S> slew_max_per_step_Nm[linalg::detail::extent(N)];  ///< slew limit times dt, 0 = none
  /// Floating point: lengths, period and points as hi + lo pairs for the precise deviation
  /// (fixed point: empty, taking no space).
  [[no_unique_address]] typename PreciseDeviation<S, N, kPoints<NV>>::Data precise;
};

namespace detail {

/// The largest magnitude of the number format T (a Q format's kRawMax 2^-F, a float's max).
template <typename T>
double format_max() {
  if constexpr (std::is_floating_point_v<T>) {
    return static_cast<double>(std::numeric_limits<T>::max());
  } else {
    return std::ldexp(static_cast<double>(fx::kRawMax), -T::kFracBits);
  }
}

/// The configuration path's conversions double -> parameter format (convert): ok stays true
/// while every value fits; the first that does not is recorded in `first` (param, joint 1..N
/// or point 0..2 (0 the end-effector) with axis 1..3 and an off-diagonal column, the value,
/// the format's largest magnitude).
struct RangeCheck {
  bool ok = true;
  EnvelopeViolation first{EnvelopeParam::kNone, 0, -1, 0, 0.0, 0.0, false};

  template <typename T>
  void operator()(double x, T& out, EnvelopeParam param, int joint = 0, int point = -1, int axis = 0,
                  int column = 0) {
    if (convert(x, out)) return;
    if (ok) first = EnvelopeViolation{param, joint, point, axis, x, format_max<T>(), true, column, true};
    ok = false;
  }
  /// A check without a value of its own (the compensated deviation's constants).
  void fail(EnvelopeParam param) {
    if (ok) first = EnvelopeViolation{param, 0, -1, 0, 0.0, 0.0, true, 0, true};
    ok = false;
  }
};

/// The point configuration pc (validated), point `place` of the messages (0 the end-effector,
/// 1..2 the virtual end-points), as a PointParams for the period dt_s [s].
template <typename S>
void compile_point(const PointConfig& pc, int place, double dt_s, PointParams<S>& pp, RangeCheck& cv) {
  using P = EnvelopeParam;
  const PointAxes axes = point_axes(pc);
  pp.point.link = pc.link;
  cv(pc.s_m, pp.point.s_m, P::kPointDistance, 0, place);
  pp.polar = axes.polar;
  cv(pc.center_m[0], pp.center_x_m, P::kPolarCentre, 0, place, 1);
  cv(pc.center_m[1], pp.center_y_m, P::kPolarCentre, 0, place, 2);
  for (int r = 0; r < kPointRows; ++r) {
    pp.angular[r] = axes.angular[r];
    pp.row_used[r] = axes.row_used[r];
  }
  pp.all_axes_used = axes.all_targeted;
  pp.quintic = pc.trajectory == TrajectoryKind::kPolarQuintic;
  for (int r = 0; r < kPointRows; ++r)
    cv(r < pc.dim ? pc.hold_X[r] : 0.0, pp.hold_X(r), P::kHoldTarget, 0, place, r + 1);
  cv(pp.quintic ? pc.quintic_r_m : 0.0, pp.quintic_r_m, P::kTurn, 0, place);
  cv(pp.quintic ? pc.quintic_phi0_rad : 0.0, pp.quintic_phi0_rad, P::kTurn, 0, place);
  const double tf = pp.quintic ? pc.quintic_tf_s : 1.0;
  cv(1.0 / tf, pp.inv_tf, P::kTurn, 0, place);
  cv(1.0 / (tf * tf), pp.inv_tf_sq, P::kTurn, 0, place);
  // M_eff on the targeted axes, the identity on the free ones (which then drop out of its
  // inverse and factor); C = l^T of its Cholesky factor l.
  const bool (&used)[3] = axes.target;
  double eff[3][3] = {};
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s)
      eff[r][s] = (used[r] && used[s]) ? block3::effective_inertia(pc.M, pc.B, pc.K, dt_s, r, s)
                                       : (r == s ? 1.0 : 0.0);
  double inv[3][3];
  block3::invert(eff, 3, inv);
  double l[3][3];
  if (!block3::cholesky(eff, used, l)) cv.fail(P::kEffInertiaFactor);
  for (int r = 0; r < 3; ++r) {
    for (int s = 0; s < 3; ++s) {
      const bool u = used[r] && used[s];
      const int axis = r + 1, column = s == r ? 0 : s + 1;
      double gm = 0.0, gb = 0.0, gk = 0.0;
      for (int k = 0; k < 3; ++k) {
        const bool uk = used[r] && used[k];
        gm += uk ? inv[r][k] * pc.M[k][s] : 0.0;
        gb += uk ? inv[r][k] * pc.B[k][s] : 0.0;
        gk += uk ? inv[r][k] * pc.K[k][s] : 0.0;
      }
      cv(gm, pp.gain_m(r, s), P::kGainM, 0, place, axis, column);
      cv(gb, pp.gain_b(r, s), P::kGainB, 0, place, axis, column);
      cv(gk, pp.gain_k(r, s), P::kGainK, 0, place, axis, column);
      cv(u ? inv[r][s] : 0.0, pp.inv_m_eff(r, s), P::kInvEffInertia, 0, place, axis, column);
      cv(u ? l[s][r] : 0.0, pp.c(r, s), P::kEffInertiaFactor, 0, place, axis, column);  // row r of C is column r of l
      cv(u ? eff[r][s] : 0.0, pp.m_eff(r, s), P::kEffInertia, 0, place, axis, column);
    }
  }
}

}  // namespace detail

/// The pivot floor of M(q)'s Cholesky factor [kg m^2], a quarter of a rigorous lower bound
/// on every pivot at every posture. Every pivot of M is at least its smallest eigenvalue, and
/// M(q) >= M_rot = sum_j I_j w_j w_j^T (the links' rotational energy about their centres, w_j
/// the row of ones up to link j: the translational energy only adds a PSD term), whose
/// inverse is tridiagonal, U^-1 diag(1 / I) U^-T with U^-1 bidiagonal (1, -1), with absolute
/// row sums at most 4 / min_j I_j (Gershgorin): lambda_min(M(q)) >= min_j I_j / 4. A pivot at
/// the floor therefore means a numerically broken factor, never a light arm. Positive: an arm
/// with a link of zero inertia gets the smallest positive value of the type (its M can be
/// singular).
template <typename S, int N>
Inertia<S> min_pivot_of(const Config& c) {
  double i_min = c.inertia_kgm2[0];
  for (int k = 1; k < N; ++k) i_min = std::fmin(i_min, c.inertia_kgm2[k]);
  Inertia<S> floor{};
  const bool fits = convert(i_min / 16.0, floor);
  if constexpr (std::is_floating_point_v<Inertia<S>>) {
    return fits && floor > Inertia<S>(0) ? floor : std::numeric_limits<Inertia<S>>::min();
  } else {
    return fits && floor.raw() > 0 ? floor : Inertia<S>::epsilon();
  }
}

/// Compile the validated configuration c (validate_config) into p: kOk, or kRange if a
/// parameter does not fit its format, the first such in *why if given (p is then partly
/// written: compile into a staging copy).
template <typename S, int N, int NV>
ConfigError compile_params(const Config& c, Params<S, N, NV>& p, EnvelopeViolation* why = nullptr) {
  using P = EnvelopeParam;
  constexpr int kRows = kTaskRows<NV>;
  detail::RangeCheck cv;
  for (int k = 0; k < N; ++k) {
    cv(c.length_m[k], p.dyn.geometry.length_m[k], P::kLength, k + 1);
    // The dynamics hold each link as a vector in their own, finer format
    // (model::DynamicsTypes: fixed point +-4 m): a longer link is a range error here, not a
    // saturation in every step.
    typename model::DynamicsTypes<S>::link_vector_type link_vector;
    cv(c.length_m[k], link_vector, P::kLinkVector, k + 1);
    cv(c.com_m[k], p.dyn.com_m[k], P::kCentreOfMass, k + 1);
    cv(c.mass_kg[k], p.dyn.mass_kg[k], P::kMass, k + 1);
    cv(c.inertia_kgm2[k], p.dyn.inertia_kgm2[k], P::kInertia, k + 1);
    cv(c.friction_Nms[k], p.dyn.friction_Nms[k], P::kFriction, k + 1);
  }
  cv(c.gravity_mps2, p.dyn.gravity_mps2, P::kGravity);
  model::dynamics_constants(p.dyn, p.dyn_constants);
  p.min_pivot_kgm2 = min_pivot_of<S, N>(c);
  p.law = c.law;
  p.use_52 = c.law != Law::kConventional && NV > 0;
  cv(c.d_Nms, p.d_Nms, P::kDissipation);
  const double dt = 1.0 / c.rate_hz;
  cv(dt, p.dt_s, P::kPeriod);
  cv(0.5 * dt, p.half_dt_s, P::kPeriod);
  if (!PreciseDeviation<S, N, kPoints<NV>>::configure(c, p.precise)) cv.fail(P::kDeviationData);
  // Point j of pts ([v1, v2, e]) is point `place` of the messages: 0 the end-effector.
  const auto place_of = [](int j) { return j == kEndEffector<NV> ? 0 : j + 1; };
  for (int j = 0; j < kPoints<NV>; ++j) {
    const PointConfig& pc = j == kEndEffector<NV> ? c.end_effector : c.virtual_points[j];
    detail::compile_point(pc, place_of(j), dt, p.pts[j], cv);
  }
  if constexpr (NV > 0) {
    p.c_v = Mat<SqrtMass<S>, kVirtualBlock<NV>, kVirtualBlock<NV>>::zero();
    for (int j = 0; j < NV; ++j)
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s) p.c_v(3 * j + r, 3 * j + s) = p.pts[j].c(r, s);
  }
  // First approach: W A^-1 W per block (W diagonal; the configured dims of each point in
  // [v1; v2; e] order; free rows (beyond dim) weight 1, A^-1 = I there: U has no component
  // on them).
  p.d_m = Mat<CmpM<S>, kRows, kRows>::zero();
  p.d_b = Mat<CmpB<S>, kRows, kRows>::zero();
  p.d_k = Mat<CmpK<S>, kRows, kRows>::zero();
  p.m_c = Mat<ImpM<S>, kRows, kRows>::zero();
  bool any_w = false;
  for (double w : c.W_diag) any_w |= w != 0.0;
  int w_index = 0;
  for (int j = 0; j < kPoints<NV>; ++j) {
    const PointConfig& pc = j == kEndEffector<NV> ? c.end_effector : c.virtual_points[j];
    double w[3] = {1.0, 1.0, 1.0};
    for (int r = 0; r < pc.dim; ++r, ++w_index) w[r] = any_w ? std::fabs(c.W_diag[w_index]) : 1.0;
    for (int r = 0; r < 3; ++r) cv(w[r], p.w(3 * j + r), P::kWeight, 0, place_of(j), r + 1);
    if (c.law != Law::kFirst) continue;
    double inv[3][3][3];  // inverses of the M, B, K blocks (dim x dim, identity beyond)
    block3::invert(pc.M, pc.dim, inv[0]);
    block3::invert(pc.B, pc.dim, inv[1]);
    block3::invert(pc.K, pc.dim, inv[2]);
    for (int r = 0; r < 3; ++r) {
      for (int s = 0; s < 3; ++s) {
        const double ww = w[r] * w[s];
        const int place = place_of(j), axis = r + 1, column = s == r ? 0 : s + 1;
        cv(ww * inv[0][r][s], p.d_m(3 * j + r, 3 * j + s), P::kFirstDm, 0, place, axis, column);
        cv(ww * inv[1][r][s], p.d_b(3 * j + r, 3 * j + s), P::kFirstDb, 0, place, axis, column);
        cv(ww * inv[2][r][s], p.d_k(3 * j + r, 3 * j + s), P::kFirstDk, 0, place, axis, column);
        cv(pc.M[r][s], p.m_c(3 * j + r, 3 * j + s), P::kTargetMass, 0, place, axis, column);
      }
    }
  }
  for (int k = 0; k < N; ++k) {
    cv(c.tau_max_Nm[k], p.tau_max_Nm[k], P::kTorqueLimit, k + 1);
    cv(c.slew_max_Nm_per_s[k] * dt, p.slew_max_per_step_Nm[k], P::kSlewLimit, k + 1);
  }
  if (why != nullptr) *why = cv.first;
  return cv.ok ? ConfigError::kOk : ConfigError::kRange;
}

}  // namespace mpic::control
