// The MPIC controller: the paper's three control laws in the discrete-time realisation of the
// float64 reference (tools/mpic_ref/controller.py, docs/discrete_time.md), sized at compile
// time (N joints, NV virtual end-points), templated on the scalar (float, double, Fixed).
//
// One control step, from q, qd and the measured forces only (no acceleration measurement):
//   1. kinematics of every task point (X, J, J̇q̇), dynamics M(q), h(q, qd)            (5)
//   2. X = M^-1 J_c^T (Cholesky), S = J_c M^-1 J_c^T (task mobility), Lambda = S_ee^+   (41)
//   3. the dissipation torque tau_d of (51) (conventional, or no virtual end-point) or (52)
//   4. the natural task acceleration nu = J_c qdd_nat, qdd_nat = M^-1 (J_c^T F + tau_d)
//   5. each target as its period-average form: M_eff (J qdd + J̇q̇) = g,
//      M_eff = M_t + dt/2 B_t + dt^2/4 K_t, g = M_t Xdd^d - B_t dXd_avg - K_t dX_avg + F,
//      i.e. the task acceleration a = M_eff^-1 g - J̇q̇ wanted on the target's axes;
//   6. the levels in priority order, each a least-squares problem in the norm M_eff (the
//      paper's (50) and (34)), the remaining freedom closest to qdd_nat in the metric M
//      (Gauss's principle): the level's task-force increment z = C^T G^+ C (a - J qdd),
//      G = C J Q J^T C^T with Q = M^-1 projected on what the levels above left free
//      (C^T C = M_eff). Conventional: the end-effector. Second approach: the end-effector,
//      then the virtual end-points (41)-(48). First approach: all points at once, with the
//      realised impedance (35)-(37) of the optimal joint impedance (17)-(33);
//   7. tau = h + tau_d + J_c^T f_c, the f_c the task forces of the levels (M qdd* + h - J^T F);
//   8. the torque limit and the slew-rate limit, applied last and flagged.
// Every rank decision is a threshold relative to the size of the matrix before projection
// (kRankRelTol); the kernels run the same instructions whatever the data (one fixed sequence
// of operations per configuration).
//
// No heap, no exceptions, no RTTI; all state in the object (static storage on the target).
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "mpic/control/config.hpp"
#include "mpic/control/precise_deviation.hpp"
#include "mpic/control/types.hpp"
#include "mpic/fixed/fixed.hpp"
#include "mpic/linalg/linalg.hpp"
#include "mpic/model/planar_dynamics.hpp"
#include "mpic/model/planar_kinematics.hpp"
#include "mpic/model/polar_task.hpp"

namespace mpic::control {

using linalg::Mat;
using linalg::Vec;

/// Status bits of a Command (also the C ABI's MPIC_CTL_STATUS_*).
enum StatusBit : std::uint32_t {
  kStatusSaturated = 1u << 0,        ///< a fixed-point value saturated in this step
  kStatusTorqueLimit = 1u << 1,      ///< the torque limit clipped the command
  kStatusSlewLimit = 1u << 2,        ///< the slew-rate limit clipped the command
  kStatusNearSingular = 1u << 3,     ///< end-effector level rank-deficient, or M's pivot floor
  kStatusConfigRejected = 1u << 4,   ///< the last configure() was rejected
  kStatusNotConfigured = 1u << 5,    ///< no valid configuration yet: zero torque
  kStatusBadSample = 1u << 6,        ///< NaN/Inf in the sample (floating point): zero torque
};

namespace detail {

/// A compile-time constant of type T (for Fixed: rounded to the format at compile time).
template <typename T>
constexpr T konst(double x) {
  if constexpr (std::is_floating_point_v<T>) {
    return static_cast<T>(x);
  } else {
    const double scaled = x * static_cast<double>(std::int64_t{1} << T::kFracBits);
    return T::from_raw_unchecked(
        static_cast<std::int32_t>(scaled >= 0 ? scaled + 0.5 : scaled - 0.5));
  }
}

template <typename T>
bool finite_value(T x) {
  if constexpr (std::is_floating_point_v<T>) {
    return std::isfinite(x);
  } else {
    (void)x;
    return true;
  }
}

/// Trace of a square matrix, in its own type.
template <typename T, int K>
T trace(const Mat<T, K, K>& a) {
  T s = linalg::ScalarOps<T>::zero();
  for (int i = 0; i < K; ++i) s += a(i, i);
  return s;
}

}  // namespace detail

/// Relative rank threshold of the levels' pseudo-inverses: an eigenvalue of a level's Gram
/// matrix below kRankRelTol times its trace before projection counts as zero (a singular
/// value ratio of ~3e-3). Between the fixed-point noise floor of a structurally singular
/// Gram (~1e-7 relative) and the conditioning of the paper's postures (> 1e-3).
inline constexpr double kRankRelTol = 1e-5;
/// The same for singular values (the SVD of J_c in the first approach): sqrt(kRankRelTol),
/// relative to the Frobenius norm. (52)'s projected mobility Y is judged by the eigenvalues of
/// Y^T Y against kRankRelTol |X_v|_F^2: the same threshold.
inline constexpr double kSigmaRelTol = 3.1622776601683795e-3;

template <typename Scalar, int N, int NV>
class Controller {
  static_assert(model::kMinJoints <= N && N <= model::kMaxJoints, "2..6 joints");
  static_assert(0 <= NV && NV <= kMaxVirtual, "0..2 virtual end-points");

 public:
  using Types = ControlTypes<Scalar>;
  using MTypes = model::ModelTypes<Scalar>;
  using Rate = typename MTypes::rate_type;
  using ModelAccel = typename MTypes::accel_type;
  using Inertia = typename MTypes::inertia_type;
  using Time = typename Types::time_type;
  using Force = typename Types::force_type;
  using TaskVel = typename Types::task_vel_type;
  using TaskAccel = typename Types::task_accel_type;
  using Torque = typename Types::torque_type;
  using Unit = linalg::UnitOf<Scalar>;

  static constexpr int kJoints = N;
  static constexpr int kVirtual = NV;
  static constexpr int kPoints = NV + 1;
  static constexpr int kRows = kPointRows * kPoints;  ///< rows of J_c = [J_v; J_e]
  static constexpr int kVRows = kPointRows * NV;      ///< rows of J_v
  static constexpr int kVR = NV > 0 ? kVRows : 1;     ///< J_v block size (1 if there is none)
  static constexpr int kE = kVRows;                   ///< first row of J_e in J_c
  static constexpr int kEndEffector = NV;             ///< point index of the end-effector

  /// One sample of the arm (the controller's input).
  struct Sample {
    Time t_s;                                ///< trajectory time [s]
    Vec<Scalar, N> q_rad;                    ///< joint angles [rad]
    Vec<Rate, N> qd_radps;                   ///< joint velocities [rad/s]
    Vec<Force, kPointRows> f_e;              ///< measured end-effector force (task axes)
    Vec<Force, kPointRows> f_v[linalg::detail::extent(NV > 0 ? NV : 1)];  ///< measured virtual end-point forces
  };

  /// The controller's output.
  struct Command {
    Vec<Torque, N> tau_Nm;       ///< joint torques [N m]
    std::uint32_t status;        ///< StatusBit flags
    std::int32_t level_rank[2];  ///< rank found per level (diagnostic)
  };

  /// Validate cfg and, if it is valid, make it the configuration of the next step (the step
  /// in progress, if any, finishes with the old one). On error the old one stays in force.
  ConfigError configure(const Config& cfg) {
    ConfigError e = validate_config(cfg, N, NV);
    // Converted into a staging copy first: a conversion that fails part-way (kRange) must not
    // leave half of it in pending_, which may hold an accepted configuration not yet applied.
    // (On the stack: configure() runs outside the control step.)
    Params staged{};
    if (e == ConfigError::kOk) e = convert_config(cfg, staged);
    rejected_ = e != ConfigError::kOk;
    if (!rejected_) {
      pending_ = staged;
      pending_valid_ = true;
    }
    return e;
  }

  /// One control step with the slew-rate memory. Applies a pending configuration first.
  void step(const Sample& s, Command& out) {
    apply_pending();
    compute(s, out, true);
  }

  /// The same computation with no memory carried (no slew-rate limit state).
  void evaluate(const Sample& s, Command& out) {
    apply_pending();
    compute(s, out, false);
  }

  /// Forget the slew-rate memory (the next step is not slew-limited against the past).
  void reset() { have_last_ = false; }

  bool configured() const { return active_valid_ || pending_valid_; }

 private:
  using Ops = linalg::ScalarOps<Scalar>;
  using Precise = PreciseDeviation<Scalar, N, kPoints>;  ///< floating point: step 5's deviation
  using Period = typename Types::period_type;
  using GainM = typename Types::gain_m_type;
  using GainB = typename Types::gain_b_type;
  using GainK = typename Types::gain_k_type;
  using InvMass = typename Types::inv_mass_type;
  using SqrtMass = typename Types::sqrt_mass_type;
  using Mobility = typename Types::mobility_type;
  using HalfMobility = typename Types::half_mobility_type;
  using TaskMobility = typename Types::task_mobility_type;
  using GramWork = typename Types::gram_work_type;
  using GramFactor = typename Types::gram_factor_type;
  using InertiaFactor = typename Types::inertia_factor_type;
  using ProjCoef = typename Types::proj_coef_type;
  using TaskInertia = typename Types::task_inertia_type;
  using WAccel = typename Types::weighted_accel_type;
  using TaskForce = typename Types::task_force_type;
  using Damping = typename Types::damping_type;
  using Svd = typename Types::svd_type;
  using CmpM = typename Types::cmp_m_type;
  using CmpB = typename Types::cmp_b_type;
  using CmpK = typename Types::cmp_k_type;
  using ImpM = typename Types::imp_m_type;
  using ImpB = typename Types::imp_b_type;
  using ImpK = typename Types::imp_k_type;
  using WeightSq = typename Types::weight_sq_type;
  using RelTol = typename Types::rel_tol_type;
  using MobRate = typename Types::mob_rate_type;
  using Momentum = typename Types::momentum_type;
  using Ratio = typename Types::ratio_type;
  using Poly = typename Types::poly_type;
  using InvTime = typename Types::inv_time_type;
  using InvTimeSq = typename Types::inv_time_sq_type;

  struct PointParams {
    model::LinkPoint<Scalar> point;
    bool polar;
    Scalar center_x_m, center_y_m;
    bool angular[kPointRows];          ///< rows whose deviation is an angle (wrapped)
    bool row_used[kPointRows];         ///< rows that are task axes (l = 2: the third is not)
    bool all_axes_used;                ///< no free axis among the dim task axes
    bool quintic;                      ///< (55) rather than hold
    Vec<Scalar, kPointRows> hold_X;    ///< kHold: desired task coordinates
    Scalar quintic_r_m, quintic_phi0_rad;
    InvTime inv_tf;                    ///< 1 / tf [1/s]
    InvTimeSq inv_tf_sq;               ///< 1 / tf^2 [1/s^2]
    Mat<GainM, 3, 3> gain_m;           ///< M_eff^-1 M_t
    Mat<GainB, 3, 3> gain_b;           ///< M_eff^-1 B_t [1/s]
    Mat<GainK, 3, 3> gain_k;           ///< M_eff^-1 K_t [1/s^2]
    Mat<InvMass, 3, 3> inv_m_eff;      ///< M_eff^-1 (0 on free axes)
    Mat<SqrtMass, 3, 3> c;             ///< C: C^T C = M_eff (rows of free axes 0)
    Mat<TaskInertia, 3, 3> m_eff;      ///< M_eff on the used axes (0 elsewhere) [kg]: C^T C
  };

  struct Params {
    model::DynamicsParams<Scalar, N> dyn;
    model::DynamicsConstants<Scalar, N> dyn_constants;  ///< dynamics_constants(dyn), at set-up
    Law law;
    bool use_52;                       ///< dissipation (52) rather than (51)
    Damping d_Nms;
    Time dt_s;                          ///< control period dt [s] (time format: for t + dt)
    typename Types::period_type half_dt_s;  ///< dt / 2 [s], fine format (the targets' M_eff)
    PointParams pts[linalg::detail::extent(kPoints)];          ///< [v1, v2, e]
    Mat<SqrtMass, kVR, kVR> c_v;       ///< block-diagonal C of the virtual end-points
    // First approach constants, in J_c row order: W^2 A^-1 W^2 for A = M_c, B_c, K_c, W^2 and
    // M_c (block diagonal).
    Mat<CmpM, kRows, kRows> q_m;
    Mat<CmpB, kRows, kRows> q_b;
    Mat<CmpK, kRows, kRows> q_k;
    Vec<WeightSq, kRows> w_sq;
    Mat<ImpM, kRows, kRows> m_c;
    Torque tau_max_Nm[linalg::detail::extent(N)];              ///< 0 = none
    Torque slew_max_per_step_Nm[linalg::detail::extent(N)];    ///< slew limit times dt, 0 = none
    /// Floating point: lengths, period and points as hi + lo pairs for the deviation of step
    /// 5 (fixed point: empty, taking no space).
    [[no_unique_address]] typename Precise::Data precise;
  };

  // ------------------------------------------------------------------ configuration
  static ConfigError convert_config(const Config& c, Params& p) {
    bool ok = true;
    const auto cv = [&ok](double x, auto& out) { ok &= convert(x, out); };
    for (int k = 0; k < N; ++k) {
      cv(c.length_m[k], p.dyn.geometry.length_m[k]);
      // The dynamics hold each link as a vector in their own, finer format
      // (model::DynamicsTypes: fixed point +-4 m): a longer link is a range error here, not a
      // saturation in every step.
      typename model::DynamicsTypes<Scalar>::link_vector_type link_vector;
      cv(c.length_m[k], link_vector);
      cv(c.com_m[k], p.dyn.com_m[k]);
      cv(c.mass_kg[k], p.dyn.mass_kg[k]);
      cv(c.inertia_kgm2[k], p.dyn.inertia_kgm2[k]);
      cv(c.friction_Nms[k], p.dyn.friction_Nms[k]);
    }
    cv(c.gravity_mps2, p.dyn.gravity_mps2);
    model::dynamics_constants(p.dyn, p.dyn_constants);
    p.law = c.law;
    p.use_52 = c.law != Law::kConventional && NV > 0;
    cv(c.d_Nms, p.d_Nms);
    const double dt = 1.0 / c.rate_hz;
    cv(dt, p.dt_s);
    cv(0.5 * dt, p.half_dt_s);
    ok &= Precise::configure(c, p.precise);
    for (int j = 0; j < kPoints; ++j) {
      const PointConfig& pc = j == kEndEffector ? c.end_effector : c.virtual_points[j];
      ok &= convert_point(pc, dt, p.pts[j]);
    }
    if constexpr (NV > 0) {
      p.c_v = Mat<SqrtMass, kVR, kVR>::zero();
      for (int j = 0; j < NV; ++j)
        for (int r = 0; r < 3; ++r)
          for (int s = 0; s < 3; ++s) p.c_v(3 * j + r, 3 * j + s) = p.pts[j].c(r, s);
    }
    // First approach: W^2 A^-1 W^2 per block (W diagonal; the configured dims of each point
    // in [v1; v2; e] order; free rows (beyond dim) weight 1, A^-1 = I there: U has no
    // component on them).
    p.q_m = Mat<CmpM, kRows, kRows>::zero();
    p.q_b = Mat<CmpB, kRows, kRows>::zero();
    p.q_k = Mat<CmpK, kRows, kRows>::zero();
    p.m_c = Mat<ImpM, kRows, kRows>::zero();
    bool any_w = false;
    for (double w : c.W_diag) any_w |= w != 0.0;
    int w_index = 0;
    for (int j = 0; j < kPoints; ++j) {
      const PointConfig& pc = j == kEndEffector ? c.end_effector : c.virtual_points[j];
      double w2[3] = {1.0, 1.0, 1.0};
      for (int r = 0; r < pc.dim; ++r, ++w_index)
        w2[r] = any_w ? c.W_diag[w_index] * c.W_diag[w_index] : 1.0;
      for (int r = 0; r < 3; ++r) cv(w2[r], p.w_sq(3 * j + r));
      if (c.law != Law::kFirst) continue;
      double inv[3][3][3];  // inverses of M, B, K blocks (dim x dim, identity beyond)
      const double (*mats[3])[3] = {pc.M, pc.B, pc.K};
      for (int m = 0; m < 3; ++m) invert_block(mats[m], pc.dim, inv[m]);
      for (int r = 0; r < 3; ++r) {
        for (int s = 0; s < 3; ++s) {
          const double ww = w2[r] * w2[s];
          cv(ww * inv[0][r][s], p.q_m(3 * j + r, 3 * j + s));
          cv(ww * inv[1][r][s], p.q_b(3 * j + r, 3 * j + s));
          cv(ww * inv[2][r][s], p.q_k(3 * j + r, 3 * j + s));
          cv(pc.M[r][s], p.m_c(3 * j + r, 3 * j + s));
        }
      }
    }
    for (int k = 0; k < N; ++k) {
      cv(c.tau_max_Nm[k], p.tau_max_Nm[k]);
      cv(c.slew_max_Nm_per_s[k] * dt, p.slew_max_per_step_Nm[k]);
    }
    return ok ? ConfigError::kOk : ConfigError::kRange;
  }

  /// Inverse of the dim x dim block of a (validated PD), identity beyond; Gauss-Jordan in
  /// double (configuration path only).
  static void invert_block(const double (*a)[3], int dim, double (&out)[3][3]) {
    double m[3][6] = {};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] = (i < dim && j < dim) ? a[i][j] : (i == j ? 1.0 : 0.0);
      m[i][3 + i] = 1.0;
    }
    for (int col = 0; col < 3; ++col) {
      const double piv = m[col][col];  // PD: no pivoting needed
      for (int j = 0; j < 6; ++j) m[col][j] /= piv;
      for (int i = 0; i < 3; ++i) {
        if (i == col) continue;
        const double f = m[i][col];
        for (int j = 0; j < 6; ++j) m[i][j] -= f * m[col][j];
      }
    }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) out[i][j] = m[i][3 + j];
  }

  static bool convert_point(const PointConfig& pc, double dt, PointParams& pp) {
    bool ok = true;
    const auto cv = [&ok](double x, auto& out) { ok &= convert(x, out); };
    pp.point.link = pc.link;
    cv(pc.s_m, pp.point.s_m);
    pp.polar = pc.coords == Coords::kPolar;
    cv(pc.center_m[0], pp.center_x_m);
    cv(pc.center_m[1], pp.center_y_m);
    for (int r = 0; r < kPointRows; ++r) {
      pp.angular[r] = pp.polar ? (r == model::kPolarPhi) : (r == model::kAxisPhi && pc.dim == 3);
      pp.row_used[r] = r < pc.dim;
    }
    pp.quintic = pc.trajectory == TrajectoryKind::kPolarQuintic;
    for (int r = 0; r < kPointRows; ++r) cv(r < pc.dim ? pc.hold_X[r] : 0.0, pp.hold_X(r));
    cv(pp.quintic ? pc.quintic_r_m : 0.0, pp.quintic_r_m);
    cv(pp.quintic ? pc.quintic_phi0_rad : 0.0, pp.quintic_phi0_rad);
    const double tf = pp.quintic ? pc.quintic_tf_s : 1.0;
    cv(1.0 / tf, pp.inv_tf);
    cv(1.0 / (tf * tf), pp.inv_tf_sq);
    // Effective inertia of the period-average target on the used axes, its inverse and its
    // Cholesky factor (docs/discrete_time.md); free axes (zero rows and columns) drop out.
    bool used[3];
    detail::used_axes(pc, used);
    pp.all_axes_used = true;
    for (int r = 0; r < pc.dim; ++r) pp.all_axes_used &= used[r];
    double eff[3][3] = {};
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < 3; ++s)
        eff[r][s] = (used[r] && used[s])
                        ? pc.M[r][s] + 0.5 * dt * pc.B[r][s] + 0.25 * dt * dt * pc.K[r][s]
                        : (r == s ? 1.0 : 0.0);
    double inv[3][3];
    invert_block(eff, 3, inv);
    double l[3][3] = {};  // eff = l l^T; C = l^T
    for (int j = 0; j < 3; ++j) {
      double d = eff[j][j];
      for (int k = 0; k < j; ++k) d -= l[j][k] * l[j][k];
      l[j][j] = std::sqrt(d);
      for (int i = j + 1; i < 3; ++i) {
        double s = eff[i][j];
        for (int k = 0; k < j; ++k) s -= l[i][k] * l[j][k];
        l[i][j] = s / l[j][j];
      }
    }
    for (int r = 0; r < 3; ++r) {
      for (int s = 0; s < 3; ++s) {
        const bool u = used[r] && used[s];
        double gm = 0.0, gb = 0.0, gk = 0.0;
        for (int k = 0; k < 3; ++k) {
          const bool uk = used[r] && used[k];
          gm += uk ? inv[r][k] * pc.M[k][s] : 0.0;
          gb += uk ? inv[r][k] * pc.B[k][s] : 0.0;
          gk += uk ? inv[r][k] * pc.K[k][s] : 0.0;
        }
        cv(gm, pp.gain_m(r, s));
        cv(gb, pp.gain_b(r, s));
        cv(gk, pp.gain_k(r, s));
        cv(u ? inv[r][s] : 0.0, pp.inv_m_eff(r, s));
        // C = l^T restricted to the used axes: row r of C is column r of l.
        cv((used[r] && used[s]) ? l[s][r] : 0.0, pp.c(r, s));
        cv(u ? eff[r][s] : 0.0, pp.m_eff(r, s));
      }
    }
    return ok;
  }

  void apply_pending() {
    if (pending_valid_) {  // between two steps: the one place a configuration changes
      active_ = pending_;
      active_valid_ = true;
      pending_valid_ = false;
      have_last_ = false;
    }
  }

  // ------------------------------------------------------------------ the step
  /// Desired (X^d, Xd^d, Xdd^d) of a point at time t.
  static void desired(const PointParams& pp, Time t, Vec<Scalar, 3>& x, Vec<TaskVel, 3>& v,
                      Vec<TaskAccel, 3>& a) {
    x = pp.hold_X;
    v = Vec<TaskVel, 3>::zero();
    a = Vec<TaskAccel, 3>::zero();
    if (!pp.quintic) return;
    using PolyOps = linalg::ScalarOps<Poly>;
    using UnitOps = linalg::ScalarOps<Unit>;
    // s = t / tf clamped to [0, 1]; (55) and its derivatives (zero outside (0, 1)).
    const Unit s_raw = linalg::multiply<Unit>(t, pp.inv_tf);
    const bool before = !(UnitOps::zero() < s_raw);
    const bool after = !(s_raw < UnitOps::one());
    const Unit s = UnitOps::select(before, UnitOps::zero(), UnitOps::select(after, UnitOps::one(), s_raw));
    constexpr Poly k20 = detail::konst<Poly>(20.0), k30 = detail::konst<Poly>(30.0),
                   k12 = detail::konst<Poly>(12.0), k60 = detail::konst<Poly>(60.0),
                   k120 = detail::konst<Poly>(120.0), k1 = detail::konst<Poly>(1.0),
                   k2 = detail::konst<Poly>(2.0), k3 = detail::konst<Poly>(3.0);
    constexpr Scalar kPi = detail::konst<Scalar>(3.14159265358979323846);
    const Poly sp = linalg::multiply<Poly>(s, UnitOps::one());  // s in the polynomial format
    const Unit s2 = linalg::multiply<Unit>(s, s);
    const Unit s3 = linalg::multiply<Unit>(s2, s);
    // phi/pi = s^3 (20 - 30 s + 12 s^2)
    const Poly inner = k20 - linalg::multiply<Poly>(k30, s) + linalg::multiply<Poly>(k12, s2);
    const Poly frac = linalg::multiply<Poly>(inner, s3);
    x(model::kPolarPhi) = pp.quintic_phi0_rad + linalg::multiply<Scalar>(frac, kPi);
    x(model::kPolarR) = pp.quintic_r_m;
    // phidot / (pi / tf) = 60 s^2 (1 - s)^2;  phiddot / (pi / tf^2) = 120 s (1 - s)(1 - 2 s)
    const Poly one_minus = k1 - sp;
    const Poly om2 = linalg::multiply<Poly>(one_minus, one_minus);
    const Poly dfrac = linalg::multiply<Poly>(linalg::multiply<Poly>(k60, s2), om2);
    const Poly one_minus_2s = k1 - linalg::multiply<Poly>(k2, s);
    const Poly ddfrac = linalg::multiply<Poly>(
        linalg::multiply<Poly>(linalg::multiply<Poly>(k120, s), one_minus), one_minus_2s);
    (void)k3;
    const bool moving = !(before | after);  // | and &: no branch on data
    const TaskVel phid = linalg::multiply<TaskVel>(linalg::multiply<Poly>(dfrac, kPi), pp.inv_tf);
    const TaskAccel phidd =
        linalg::multiply<TaskAccel>(linalg::multiply<Poly>(ddfrac, kPi), pp.inv_tf_sq);
    v(model::kPolarPhi) = linalg::ScalarOps<TaskVel>::select(moving, phid, linalg::ScalarOps<TaskVel>::zero());
    a(model::kPolarPhi) =
        linalg::ScalarOps<TaskAccel>::select(moving, phidd, linalg::ScalarOps<TaskAccel>::zero());
    (void)PolyOps::zero();
  }

  /// Copy a Mat block.
  template <int R0, int C0, int R, int C, typename T, int RS, int CS>
  static Mat<T, R, C> block(const Mat<T, RS, CS>& a) {
    Mat<T, R, C> out;  // written in full
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < C; ++j) out(i, j) = a(R0 + i, C0 + j);
    return out;
  }

  /// Rank threshold of a Gram matrix (kRankRelTol) or of singular values (kSigmaRelTol)
  /// times a scale, in the scale's type.
  enum class Tol { kEigen, kSigma };
  template <typename T>
  static T threshold(Tol kind, T scale) {
    constexpr RelTol kEigenTol = detail::konst<RelTol>(kRankRelTol);
    constexpr RelTol kSigmaTol = detail::konst<RelTol>(kSigmaRelTol);
    const RelTol r = kind == Tol::kEigen ? kEigenTol : kSigmaTol;
    const T floor = linalg::ScalarOps<T>::select(scale > linalg::ScalarOps<T>::zero(), scale,
                                                  linalg::ScalarOps<T>::one());
    T tol = linalg::multiply<T>(r, floor);
    // Never 0: a threshold of 0 would keep round-off as rank.
    if constexpr (!std::is_floating_point_v<T>) {
      tol = linalg::ScalarOps<T>::select(tol.raw() < 1, T::epsilon(), tol);
    }
    return tol;
  }

  /// Frobenius norm of a.
  template <typename T, int R, int C>
  static T frobenius(const Mat<T, R, C>& a) {
    linalg::Dot<T, T> s{};
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < C; ++j) s.mac(a(i, j), a(i, j));
    return s.template sqrt_result<T>();
  }

  void compute(const Sample& s, Command& out, bool with_memory) {
    out.status = rejected_ ? std::uint32_t{kStatusConfigRejected} : 0u;
    out.level_rank[0] = out.level_rank[1] = 0;
    out.tau_Nm = Vec<Torque, N>::zero();
    if (!active_valid_) {
      out.status |= kStatusNotConfigured;
      return;
    }
    bool finite = detail::finite_value(s.t_s);
    for (int k = 0; k < N; ++k)
      finite &= detail::finite_value(s.q_rad(k)) && detail::finite_value(s.qd_radps(k));
    for (int r = 0; r < kPointRows; ++r) {
      finite &= detail::finite_value(s.f_e(r));
      for (int j = 0; j < NV; ++j) finite &= detail::finite_value(s.f_v[j](r));
    }
    if (!finite) {
      out.status |= kStatusBadSample;
      return;
    }
    if constexpr (!std::is_floating_point_v<Scalar>) fx::clear_overflow();
    const Params& p = active_;

    // 1. Kinematics of the task points, in J_c order [v1; v2; e] (one pass of the link
    // trigonometry for the points and the dynamics).
    const auto motion = model::arm_motion(s.q_rad, s.qd_radps);
    for (int j = 0; j < kPoints; ++j) {
      const PointParams& pp = p.pts[j];
      const auto pk = model::point_kinematics(p.dyn.geometry, motion, pp.point);
      Vec<Scalar, 3> X = pk.pose;
      Mat<Scalar, 3, N> J = pk.jacobian;
      Vec<ModelAccel, 3> jdq = pk.jdot_qdot;
      if (pp.polar) {
        constexpr Scalar kMinRadius = detail::konst<Scalar>(1e-3);
        const auto pol = model::polar_kinematics(pk, s.qd_radps, pp.center_x_m, pp.center_y_m,
                                                 kMinRadius);
        for (int r = 0; r < 2; ++r) {
          X(r) = pol.pose(r);
          jdq(r) = pol.jdot_qdot(r);
          for (int k = 0; k < N; ++k) J(r, k) = pol.jacobian(r, k);
        }
        X(2) = Ops::zero();
        jdq(2) = linalg::ScalarOps<ModelAccel>::zero();
        for (int k = 0; k < N; ++k) J(2, k) = Ops::zero();
      }
      for (int r = 0; r < 3; ++r) {
        // Rows without a task axis (l = 2: the third) are zero. A branch on the configuration,
        // not on the data: every step of a configuration takes the same path.
        if (pp.row_used[r]) {
          x_[3 * j + r] = X(r);
          jdq_(3 * j + r) = linalg::multiply<TaskAccel>(jdq(r), one_unit());
          for (int k = 0; k < N; ++k) jc_(3 * j + r, k) = J(r, k);
        } else {
          x_[3 * j + r] = Ops::zero();
          jdq_(3 * j + r) = linalg::ScalarOps<TaskAccel>::zero();
          for (int k = 0; k < N; ++k) jc_(3 * j + r, k) = Ops::zero();
        }
      }
    }
    // 2. Dynamics, M^-1 J_c^T, S = J_c M^-1 J_c^T.
    const auto dyn = model::dynamics(p.dyn, p.dyn_constants, motion, s.qd_radps);
    constexpr Inertia kMinPivot = detail::konst<Inertia>(1e-4);
    linalg::CholeskyFactor<Inertia, N> chol;
    const bool m_ok = linalg::cholesky_factor(dyn.mass_matrix, kMinPivot, chol) == linalg::Status::kOk;
    Mat<Scalar, N, kRows> jt;
    linalg::transpose(jc_, jt);
    // Y = L^-1 J_c^T, S = Y^T Y (exactly symmetric, and the error of the factor enters
    // once: cond(L) = sqrt(cond M)), X = L^-T Y = M^-1 J_c^T.
    Mat<HalfMobility, N, kRows> y_half;
    linalg::forward_substitute(chol, jt, y_half);
    linalg::back_substitute(chol, y_half, xm_);
    linalg::gram(y_half, s_);
    // The end-effector level's task inertia P1 = C_e^T G1^+ C_e, G1 = C_e S_ee C_e^T (step 6),
    // and Lambda = S_ee^+ (41): the same matrix when no end-effector axis is free (one
    // pseudo-inverse then serves both).
    const auto s_ee = block<kE, kE, 3, 3>(s_);
    Mat<TaskInertia, 3, 3> p1;
    int rank_e = 0;
    {
      const PointParams& e = p.pts[kEndEffector];
      Mat<GramWork, 3, 3> g1;
      linalg::congruence<TaskMobility>(e.c, s_ee, g1);
      rank_e = task_inertia(e.c, g1, threshold(Tol::kEigen, detail::trace(g1)), p1);
    }
    Mat<TaskInertia, 3, 3> lambda = p1;
    if (!p.pts[kEndEffector].all_axes_used) {
      // Lambda = S_ee^+ (41) = h h^T.
      Mat<GramWork, 3, 3> see;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) see(i, j) = linalg::multiply<GramWork>(s_ee(i, j), one_unit());
      Mat<GramFactor, 3, 3> h;
      (void)linalg::psd_pinv_factor<Unit>(see, threshold(Tol::kEigen, detail::trace(see)), h);
      linalg::gram_a_at<TaskInertia>(h, lambda);
    }

    // Task velocities J qd.
    Vec<TaskVel, kRows> v;
    linalg::matvec(jc_, s.qd_radps, v);

    // 3. Dissipation (51) or (52): tau_d = -d P w, P w = w - J_e^T Lambda J_e M^-1 w.
    Vec<Rate, N> w = s.qd_radps;
    if constexpr (NV > 0) {
      if (p.use_52) {
        // w = [I - Y (Y^T Y)^+ Y^T] qd with Y = P^T M^-1 J_v^T: (52)'s
        // I - (J_v-bar^T P)^+ (J_v-bar^T P), the projector on the null space of J_v-bar^T P
        // (whose row space is that of Y^T).
        Mat<Ratio, 3, kVRows> lam_sev;
        Mat<TaskMobility, 3, kVRows> s_ev = block<kE, 0, 3, kVRows>(s_);
        linalg::matmul(lambda, s_ev, lam_sev);
        Mat<Mobility, N, kVRows> y;
        for (int k = 0; k < N; ++k) {
          for (int c = 0; c < kVRows; ++c) {
            linalg::Dot<Mobility, Ratio> acc{};
            acc.add(xm_(k, c));
            MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(xm_(k, kE + r), lam_sev(r, c));
            y(k, c) = acc.template result<Mobility>();
          }
        }
        // Pi qd = Y (Y^T Y)^+ Y^T qd with (Y^T Y)^+ = h h^T (psd_pinv_factor); the rank
        // threshold kRankRelTol |X_v|_F^2 on the eigenvalues of Y^T Y is kSigmaRelTol |X_v|_F
        // on the singular values of Y.
        Mat<GramWork, kVRows, kVRows> yty;
        linalg::gram(y, yty);
        linalg::Dot<Mobility, Mobility> xv_sq{};
        for (int k = 0; k < N; ++k)
          MPIC_UNROLL for (int c = 0; c < kVRows; ++c) xv_sq.mac(xm_(k, c), xm_(k, c));
        Mat<GramFactor, kVRows, kVRows> h;
        (void)linalg::psd_pinv_factor<Unit>(
            yty, threshold(Tol::kEigen, xv_sq.template result<GramWork>()), h);
        Vec<MobRate, kVRows> u;
        linalg::matvec_t(y, s.qd_radps, u);
        Vec<ProjCoef, kVRows> hu;
        linalg::matvec_t(h, u, hu);
        Vec<Momentum, kVRows> kcoef;
        linalg::matvec(h, hu, kcoef);
        for (int k = 0; k < N; ++k) {
          linalg::Dot<Mobility, Momentum> acc{};  // qd - Pi qd, rounded once
          acc.add(s.qd_radps(k));
          MPIC_UNROLL for (int c = 0; c < kVRows; ++c) acc.msub(y(k, c), kcoef(c));
          w(k) = acc.template result<Rate>();
        }
      }
    }
    Vec<Torque, N> tau_d;
    {
      Vec<MobRate, 3> se;
      for (int r = 0; r < 3; ++r) {
        linalg::Dot<Mobility, Rate> acc{};
        MPIC_UNROLL for (int k = 0; k < N; ++k) acc.mac(xm_(k, kE + r), w(k));
        se(r) = acc.template result<MobRate>();
      }
      Vec<Momentum, 3> pe;
      linalg::matvec(lambda, se, pe);
      for (int k = 0; k < N; ++k) {
        linalg::Dot<Scalar, Momentum> acc{};  // P w, rounded once
        acc.add(w(k));
        MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(jc_(kE + r, k), pe(r));
        const Rate pw = acc.template result<Rate>();
        tau_d(k) = -linalg::multiply<Torque>(p.d_Nms, pw);
      }
    }

    // 4. Natural task acceleration nu = S F_c + (M^-1 J_c^T)^T tau_d.
    Vec<Force, kRows> f_c;
    for (int r = 0; r < kPointRows; ++r) {
      f_c(kE + r) = s.f_e(r);
      for (int j = 0; j < NV; ++j) f_c(3 * j + r) = s.f_v[j](r);
    }
    Vec<TaskAccel, kRows> nu;
    for (int i = 0; i < kRows; ++i) {
      // One sum in the coarser product format, rounded once (S F_c's finer products join it
      // rounded to that format).
      linalg::Dot<Mobility, Torque> acc{};
      MPIC_UNROLL for (int k = 0; k < N; ++k) acc.mac(xm_(k, i), tau_d(k));
      MPIC_UNROLL for (int c = 0; c < kRows; ++c) linalg::mac_rounded(acc, s_(i, c), f_c(c));
      nu(i) = acc.template result<TaskAccel>();
    }

    // 5. Period-average deviations and the targets' task accelerations.
    Vec<Scalar, kRows> dx;  // the loops below write every row
    Vec<TaskVel, kRows> dxd;
    Vec<TaskAccel, kRows> add;
    for (int j = 0; j < kPoints; ++j) {
      const PointParams& pp = p.pts[j];
      Vec<Scalar, 3> x0, x1;  // desired() writes them in full
      Vec<TaskVel, 3> v0, v1;
      Vec<TaskAccel, 3> a0, a1;
      desired(pp, s.t_s, x0, v0, a0);
      desired(pp, s.t_s + p.dt_s, x1, v1, a1);
      Scalar precise_dev[3] = {};
      if constexpr (Precise::kEnabled) {
        Precise::deviation(p.precise, j, s.q_rad, s.t_s, precise_dev);
      }
      for (int r = 0; r < 3; ++r) {
        const int i = 3 * j + r;
        Scalar d01 = x1(r) - x0(r);
        Scalar dev = x_[i] - x0(r);
        if (pp.angular[r]) {
          d01 = AngleOps<Scalar>::wrap(d01);
        }
        // X - X^d_avg, X^d_avg = X^d(t) + 1/2 (X^d(t + dt) - X^d(t))
        dev = dev - linalg::multiply<Scalar>(d01, half_unit());
        if (pp.angular[r]) dev = AngleOps<Scalar>::wrap(dev);
        if constexpr (Precise::kEnabled) dev = precise_dev[r];  // the same, compensated
        // dX_avg = X - X^d_avg + dt/2 Xd (rows without a task axis: 0; a branch on the
        // configuration). Each of the three below is one rounding of an exact sum.
        linalg::Dot<Period, TaskVel> dxa{};
        dxa.add(dev);
        dxa.mac(p.half_dt_s, v(i));
        dx(i) = pp.row_used[r] ? dxa.template result<Scalar>() : Ops::zero();
        // dXd = Xd - Xd^d_avg, Xd^d_avg = (Xd^d(t) + Xd^d(t + dt)) / 2
        linalg::Dot<TaskVel, Unit> dva{};
        dva.mac(v(i), one_unit());
        dva.msub(v0(r), half_unit());
        dva.msub(v1(r), half_unit());
        dxd(i) = dva.template result<TaskVel>();
        // Xdd^d_avg = (Xdd^d(t) + Xdd^d(t + dt)) / 2
        linalg::Dot<TaskAccel, Unit> aa{};
        aa.mac(a0(r), half_unit());
        aa.mac(a1(r), half_unit());
        add(i) = aa.template result<TaskAccel>();
      }
    }
    Vec<TaskForce, kRows> f_task;
    if (p.law == Law::kFirst) {
      out.level_rank[0] = first_approach(p, dx, dxd, add, f_c, nu, f_task);
    } else {
      Vec<TaskAccel, kRows> a;  // every point's rows
      for (int j = 0; j < kPoints; ++j) target_accel(p.pts[j], j, dx, dxd, add, f_c, a);
      hierarchical(p, p1, a, nu, f_task, out.level_rank[1]);
      out.level_rank[0] = rank_e;
    }

    // 7. tau = h + tau_d + J_c^T f.
    for (int k = 0; k < N; ++k) {
      linalg::Dot<Scalar, TaskForce> acc{};  // rounded once
      acc.add(dyn.bias(k));
      acc.add(tau_d(k));
      MPIC_UNROLL for (int i = 0; i < kRows; ++i) acc.mac(jc_(i, k), f_task(i));
      out.tau_Nm(k) = acc.template result<Torque>();
    }
    out.status |= flag(!m_ok | (rank_e < rank_of_end_effector()), kStatusNearSingular);

    // 8. Limits, last: slew rate against the previous command, then the torque limit.
    using TOps = linalg::ScalarOps<Torque>;
    for (int k = 0; k < N; ++k) {
      Torque t = out.tau_Nm(k);
      if constexpr (std::is_floating_point_v<Torque>) {
        if (!std::isfinite(t)) {  // cannot happen with finite inputs; never output NaN
          t = TOps::zero();
          out.status |= kStatusSaturated;
        }
      }
      const Torque slew = p.slew_max_per_step_Nm[k];
      if (with_memory && have_last_) {
        const bool lim_on = TOps::zero() < slew;
        const Torque hi = last_tau_(k) + slew;
        const Torque lo = last_tau_(k) - slew;
        const bool above = lim_on & (hi < t);
        const bool below = lim_on & (t < lo);
        out.status |= flag(above | below, kStatusSlewLimit);
        t = TOps::select(above, hi, TOps::select(below, lo, t));
      }
      const Torque tmax = p.tau_max_Nm[k];
      const bool on = TOps::zero() < tmax;
      const bool above = on & (tmax < t);
      const bool below = on & (t < -tmax);
      out.status |= flag(above | below, kStatusTorqueLimit);
      t = TOps::select(above, tmax, TOps::select(below, -tmax, t));
      out.tau_Nm(k) = t;
    }
    if constexpr (!std::is_floating_point_v<Scalar>) {
      out.status |= flag(fx::overflowed(), kStatusSaturated);
    }
    if (with_memory) {
      last_tau_ = out.tau_Nm;
      have_last_ = true;
    }
  }

  /// A level's task inertia P = C^T G^+ C (step 6) from its Gram matrix G = C (J Q J^T) C^T:
  /// G^+ = h h^T (psd_pinv_factor, eigenvalues of G at or below rank_tol dropped), so
  /// P = n n^T with n = C^T h (exactly symmetric, positive semi-definite). Returns rank G.
  template <int K>
  static int task_inertia(const Mat<SqrtMass, K, K>& c, const Mat<GramWork, K, K>& g,
                          GramWork rank_tol, Mat<TaskInertia, K, K>& p_out) {
    Mat<GramFactor, K, K> h;
    const int rank = linalg::psd_pinv_factor<Unit>(g, rank_tol, h);
    Mat<InertiaFactor, K, K> n;
    linalg::matmul_at_b(c, h, n);
    linalg::gram_a_at<TaskInertia>(n, p_out);
    return rank;
  }

  static Unit one_unit() { return linalg::ScalarOps<Unit>::one(); }
  /// bit if cond, else 0, without a branch.
  static std::uint32_t flag(bool cond, StatusBit bit) {
    return static_cast<std::uint32_t>(cond) * static_cast<std::uint32_t>(bit);
  }
  static Unit half_unit() { return detail::konst<Unit>(0.5); }

  int rank_of_end_effector() const {
    const PointParams& e = active_.pts[kEndEffector];
    return (e.polar || !e.angular[model::kAxisPhi]) ? 2 : 3;
  }

  /// a = M_eff^-1 g - J̇q̇ of point j, g = M_t Xdd^d - B_t dXd - K_t dX + F (step 5).
  void target_accel(const PointParams& pp, int j, const Vec<Scalar, kRows>& dx,
                    const Vec<TaskVel, kRows>& dxd, const Vec<TaskAccel, kRows>& add,
                    const Vec<Force, kRows>& f_c, Vec<TaskAccel, kRows>& a) const {
    for (int r = 0; r < 3; ++r) {
      // One sum in the coarsest of the four product formats (M_eff^-1 K_t dX's), rounded once:
      // the finer products join it rounded to its format (2^-39 in fixed point, far below the
      // result's LSB).
      linalg::Dot<GainK, Scalar> sum{};
      MPIC_UNROLL for (int c = 0; c < 3; ++c) {
        linalg::mac_rounded(sum, pp.gain_m(r, c), add(3 * j + c));
        linalg::mac_rounded(sum, -pp.gain_b(r, c), dxd(3 * j + c));
        sum.msub(pp.gain_k(r, c), dx(3 * j + c));
        linalg::mac_rounded(sum, pp.inv_m_eff(r, c), f_c(3 * j + c));
      }
      sum.sub(jdq_(3 * j + r));
      a(3 * j + r) = sum.template result<TaskAccel>();
    }
  }


  /// Conventional and second approach: the end-effector level, then (second approach) the
  /// virtual end-points in what it leaves free (step 6); rank_v gets the virtual end-points'
  /// rank. p1 is the end-effector level's task inertia C_e^T G1^+ C_e.
  void hierarchical(const Params& p, const Mat<TaskInertia, 3, 3>& p1,
                    const Vec<TaskAccel, kRows>& a, const Vec<TaskAccel, kRows>& nu,
                    Vec<TaskForce, kRows>& f, std::int32_t& rank_v) const {
    // Level 1: z1 = P1 (a_e - nu_e).
    Vec<TaskAccel, 3> de;
    for (int r = 0; r < 3; ++r) de(r) = a(kE + r) - nu(kE + r);
    Vec<TaskForce, 3> z1;
    linalg::matvec(p1, de, z1);
    f = Vec<TaskForce, kRows>::zero();
    for (int r = 0; r < 3; ++r) f(kE + r) = z1(r);
    rank_v = 0;
    if constexpr (NV > 0) {
      if (p.law != Law::kSecond) return;
      const auto s_ve = block<0, kE, kVRows, 3>(s_);
      const auto s_vv = block<0, 0, kVRows, kVRows>(s_);
      // nu_v after level 1: nu_v + S_ve z1; dv = a_v - that.
      Vec<TaskAccel, kVRows> dv;
      for (int i = 0; i < kVRows; ++i) {
        linalg::Dot<TaskMobility, TaskForce> acc{};  // rounded once
        acc.add(a(i));
        acc.sub(nu(i));
        MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(s_ve(i, r), z1(r));
        dv(i) = acc.template result<TaskAccel>();
      }
      // T = S_vv - S_ve P1 S_ev (J_v M^-1 J_v^T in the end-effector's null space);
      // G2 = C_v T C_v^T, its rank judged against C_v S_vv C_v^T.
      Mat<Ratio, kVRows, 3> sp;
      linalg::matmul(s_ve, p1, sp);
      Mat<TaskMobility, kVRows, kVRows> t;
      for (int i = 0; i < kVRows; ++i) {
        for (int j = i; j < kVRows; ++j) {
          linalg::Dot<Ratio, TaskMobility> acc{};
          acc.add(s_vv(i, j));
          MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(sp(i, r), s_ve(j, r));
          t(i, j) = acc.template result<TaskMobility>();
          t(j, i) = t(i, j);
        }
      }
      Mat<GramWork, kVRows, kVRows> g2;
      linalg::congruence<TaskMobility>(p.c_v, t, g2);
      // The rank scale trace(C_v S_vv C_v^T) = sum_j <S_vv,jj, C_j^T C_j>_F with C_j^T C_j =
      // M_eff,j (C_v is block-diagonal): one exact sum, no congruence.
      linalg::Dot<TaskMobility, TaskInertia> tr{};
      for (int j = 0; j < NV; ++j)
        for (int r = 0; r < 3; ++r)
          MPIC_UNROLL for (int c = 0; c < 3; ++c) tr.mac(s_vv(3 * j + r, 3 * j + c), p.pts[j].m_eff(c, r));
      // z2 = P2 dv, P2 = C_v^T G2^+ C_v.
      Mat<TaskInertia, kVRows, kVRows> p2;
      rank_v = task_inertia(p.c_v, g2, threshold(Tol::kEigen, tr.template result<GramWork>()), p2);
      Vec<TaskForce, kVRows> z2;
      linalg::matvec(p2, dv, z2);
      // f_v = z2, f_e = z1 - P1 S_ev z2.
      Vec<TaskAccel, 3> sz;
      for (int r = 0; r < 3; ++r) {
        linalg::Dot<TaskMobility, TaskForce> acc{};
        MPIC_UNROLL for (int i = 0; i < kVRows; ++i) acc.mac(s_ve(i, r), z2(i));
        sz(r) = acc.template result<TaskAccel>();
      }
      Vec<TaskForce, 3> pz;
      linalg::matvec(p1, sz, pz);
      for (int r = 0; r < 3; ++r) f(kE + r) = z1(r) - pz(r);
      for (int i = 0; i < kVRows; ++i) f(i) = z2(i);
    }
  }

  /// First approach (step 6): all points in one level with the realised impedance (35)-(37)
  /// of the optimal joint impedance (17)-(33), in the basis U_p of the range of J_c from its
  /// SVD (J_c = J_ca J_cb with J_ca = U_p): with G = U_p^T W^2 U_p and H_A = U_p^T W^2 A^-1
  /// W^2 U_p, the realised A~ = U_p (G H_A^-1 G) U_p^T (the paper's (27), (30), (32) and
  /// (35)-(37) for that J_ca). The level's p equations U_p^T (J_c qdd + J̇q̇) =
  /// E^-1 U_p^T g (E = U_p^T M~_eff U_p) hold exactly. Returns p = rank J_c.
  int first_approach(const Params& p, const Vec<Scalar, kRows>& dx, const Vec<TaskVel, kRows>& dxd,
                     const Vec<TaskAccel, kRows>& add, const Vec<Force, kRows>& f_c,
                     const Vec<TaskAccel, kRows>& nu, Vec<TaskForce, kRows>& f) const {
    // SVD of J_c: b = J_c V = U Sigma; U_p = the columns with sigma_j above the threshold.
    Mat<Svd, kRows, N> jc{};
    for (int i = 0; i < kRows; ++i)
      for (int k = 0; k < N; ++k) jc(i, k) = linalg::multiply<Svd>(jc_(i, k), one_unit());
    Mat<Svd, kRows, N> b{};
    Mat<linalg::UnitOf<Svd>, N, N> vmat{};
    Vec<Svd, N> sigma{};
    linalg::jacobi_svd(jc, b, vmat, sigma);
    const Svd tol = threshold(Tol::kSigma, frobenius(jc));
    using SOps = linalg::ScalarOps<Svd>;
    using UnitS = linalg::UnitOf<Svd>;
    Mat<UnitS, kRows, N> u{};
    int rank = 0;
    bool keep[linalg::detail::extent(N)] = {};
    for (int j = 0; j < N; ++j) {
      keep[j] = tol < sigma(j);
      rank += static_cast<int>(keep[j]);
      const Svd sj = SOps::select(keep[j], sigma(j), SOps::one());
      for (int i = 0; i < kRows; ++i) {
        const UnitS uij = linalg::divide<UnitS>(b(i, j), sj);
        u(i, j) = linalg::ScalarOps<UnitS>::select(keep[j], uij, linalg::ScalarOps<UnitS>::zero());
      }
    }
    // G = U^T W^2 U; H_A = U^T (W^2 A^-1 W^2) U; A~ (in the basis) = G H_A^+ G.
    Mat<WeightSq, N, N> g{};
    {
      Mat<WeightSq, kRows, kRows> wd = Mat<WeightSq, kRows, kRows>::zero();
      for (int i = 0; i < kRows; ++i) wd(i, i) = p.w_sq(i);
      linalg::congruence_t<WeightSq>(u, wd, g);
    }
    Mat<ImpM, N, N> e_m{};
    Mat<ImpB, N, N> e_b{};
    Mat<ImpK, N, N> e_k{};
    realised(u, p.q_m, g, keep, e_m);
    realised(u, p.q_b, g, keep, e_b);
    realised(u, p.q_k, g, keep, e_k);
    // E = E_M + dt/2 E_B + dt^2/4 E_K = E_M + h (E_B + h E_K), h = dt/2, and its inverse.
    Mat<ImpM, N, N> e_eff{};
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j)
        e_eff(i, j) = e_m(i, j) + linalg::multiply<ImpM>(
                                      p.half_dt_s, e_b(i, j) + linalg::multiply<ImpB>(
                                                                   p.half_dt_s, e_k(i, j)));
    Mat<InvMass, N, N> e_inv{};
    masked_spd_inverse(e_eff, keep, e_inv);
    // U^T g = E_M U^T (Xdd^d + J̇q̇) - E_B U^T dXd - E_K U^T dX + U^T F - U^T M_c J̇q̇
    // (g of (34) with its term (M~ - M_c) J̇q̇).
    Vec<Force, kRows> mc_jdq{};
    linalg::matvec(p.m_c, jdq_, mc_jdq);
    Vec<TaskAccel, N> u_acc{}, u_jdq{}, u_nu{};
    Vec<TaskVel, N> u_vel{};
    Vec<Scalar, N> u_dx{};
    Vec<Force, N> u_f{};
    for (int j = 0; j < N; ++j) {
      linalg::Dot<UnitS, TaskAccel> a1{}, a2{}, a3{};
      linalg::Dot<UnitS, TaskVel> a4{};
      linalg::Dot<UnitS, Scalar> a5{};
      linalg::Dot<UnitS, Force> a6{};
      for (int i = 0; i < kRows; ++i) {
        a1.mac(u(i, j), add(i));
        a2.mac(u(i, j), jdq_(i));
        a3.mac(u(i, j), nu(i));
        a4.mac(u(i, j), dxd(i));
        a5.mac(u(i, j), dx(i));
        a6.mac(u(i, j), f_c(i));
        a6.msub(u(i, j), mc_jdq(i));
      }
      u_acc(j) = a1.template result<TaskAccel>() + a2.template result<TaskAccel>();
      u_jdq(j) = a2.template result<TaskAccel>();
      u_nu(j) = a3.template result<TaskAccel>();
      u_vel(j) = a4.template result<TaskVel>();
      u_dx(j) = a5.template result<Scalar>();
      u_f(j) = a6.template result<Force>();
    }
    Vec<Force, N> ug{};
    for (int i = 0; i < N; ++i) {
      linalg::Dot<ImpM, TaskAccel> am{};
      linalg::Dot<ImpB, TaskVel> ab{};
      linalg::Dot<ImpK, Scalar> ak{};
      for (int j = 0; j < N; ++j) {
        am.mac(e_m(i, j), u_acc(j));
        ab.mac(e_b(i, j), u_vel(j));
        ak.mac(e_k(i, j), u_dx(j));
      }
      ug(i) = am.template result<Force>() - ab.template result<Force>() -
              ak.template result<Force>() + u_f(i);
    }
    // a_p = E^+ U^T g - U^T J̇q̇; the level: U^T J_c qdd = a_p, solved in the metric M:
    // z = (U^T S U)^+ (a_p - U^T nu), f = U z.
    Vec<TaskAccel, N> c{};
    for (int i = 0; i < N; ++i) {
      linalg::Dot<InvMass, Force> acc{};
      for (int j = 0; j < N; ++j) acc.mac(e_inv(i, j), ug(j));
      c(i) = acc.template result<TaskAccel>() - u_jdq(i) - u_nu(i);
    }
    Mat<TaskMobility, N, N> gp{};
    linalg::congruence_t<TaskMobility>(u, s_, gp);
    Mat<TaskInertia, N, N> gp_inv{};
    masked_spd_inverse(gp, keep, gp_inv);
    Vec<TaskForce, N> z{};
    linalg::matvec(gp_inv, c, z);
    linalg::matvec(u, z, f);
    return rank;
  }

  /// G H_A^-1 G with H_A = U^T Q_A U (Q_A = W^2 A^-1 W^2), inverted on the kept columns.
  template <typename TQ, typename TE>
  static void realised(const Mat<linalg::UnitOf<Svd>, kRows, N>& u, const Mat<TQ, kRows, kRows>& q,
                       const Mat<WeightSq, N, N>& g, const bool (&keep)[linalg::detail::extent(N)],
                       Mat<TE, N, N>& out) {
    Mat<TQ, N, N> h{};
    linalg::congruence_t<TQ>(u, q, h);
    Mat<TE, N, N> h_inv{};
    masked_spd_inverse(h, keep, h_inv);
    linalg::congruence<TE>(g, h_inv, out);
  }

  /// The inverse of the SPD block of a on the kept rows and columns (zero elsewhere), by
  /// Cholesky with the dropped rows and columns replaced by the identity: the same
  /// instructions for every rank. A pivot at the floor (not SPD) gives a bounded result.
  template <typename TI, typename T>
  static void masked_spd_inverse(const Mat<T, N, N>& a, const bool (&keep)[linalg::detail::extent(N)],
                                 Mat<TI, N, N>& out) {
    // In one working format for all: it must hold the entries and 1/sqrt of the pivots.
    using W = typename Types::spd_work_type;
    using TOps = linalg::ScalarOps<W>;
    Mat<W, N, N> m{};
    Mat<W, N, N> id{};
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < N; ++j) {
        const W eye = i == j ? TOps::one() : TOps::zero();
        m(i, j) = TOps::select(keep[i] & keep[j], linalg::multiply<W>(a(i, j), one_unit()), eye);
        id(i, j) = eye;
      }
    }
    linalg::CholeskyFactor<W, N> f{};
    constexpr W kFloor = detail::konst<W>(1e-6);
    (void)linalg::cholesky_factor(m, kFloor, f);
    Mat<TI, N, N> inv{};
    linalg::cholesky_solve<typename Types::chol_tmp_type>(f, id, inv);
    using IOps = linalg::ScalarOps<TI>;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) out(i, j) = IOps::select(keep[i] & keep[j], inv(i, j), IOps::zero());
  }

  Params active_{};
  Params pending_{};
  bool active_valid_ = false;
  bool pending_valid_ = false;
  bool rejected_ = false;
  bool have_last_ = false;
  Vec<Torque, N> last_tau_{};
  // Workspace of the step (members: static storage with the object, not the stack).
  Scalar x_[linalg::detail::extent(kRows)]{};
  Vec<TaskAccel, kRows> jdq_{};
  Mat<Scalar, kRows, N> jc_{};
  Mat<Mobility, N, kRows> xm_{};
  Mat<TaskMobility, kRows, kRows> s_{};
};

}  // namespace mpic::control
