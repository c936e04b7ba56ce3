// The controller's configuration: one plain struct (arm, law, impedances, W, d, virtual
// end-points, limits, trajectory), and its validation.
//
// The configuration arrives from outside (a host, a message) in SI units as double, is
// checked by validate_config() and only then compiled into the controller's scalar
// (compile_params, params.hpp). Validation and compilation run outside the control
// step; the step itself never touches a double in the fixed-point build.
//
// Task axes of a point (Sec. II-B; the float64 reference is tools/mpic_ref/tasks.py):
//   cartesian, dim 3: (x [m], y [m], phi [rad]) in the world frame;
//   cartesian, dim 2: (x [m], y [m]);
//   polar,     dim 2: (phi [rad], r [m]) about center_m (Fig. 10).
// Every point occupies 3 rows of the controller's task vectors; the rows beyond dim are free.
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>

#include "mpic/control/block3.hpp"
#include "mpic/control/envelope.hpp"
#include "mpic/model/planar_kinematics.hpp"
#include "mpic/model/polar_task.hpp"

namespace mpic::control {

/// Most virtual end-points a configuration may have.
inline constexpr int kMaxVirtual = 2;
/// Rows per task point (x, y, phi), used or free.
inline constexpr int kPointRows = model::kPoseDim;
/// Most rows of the stacked task vector J_c = [J_v1; J_v2; J_e].
inline constexpr int kMaxTaskRows = kPointRows * (kMaxVirtual + 1);

enum class Law : std::int32_t {
  kConventional = 0,  ///< (41) + (51): end-effector impedance, null-space damping
  kFirst = 1,         ///< first approach (17)-(38): optimal joint impedance
  kSecond = 2,        ///< second approach (41), (45)-(48), (52): hierarchical
};

enum class Coords : std::int32_t { kCartesian = 0, kPolar = 1 };

enum class TrajectoryKind : std::int32_t {
  kHold = 0,          ///< X^d = hold_X, zero desired velocity and acceleration
  kPolarQuintic = 1,  ///< (55): phi_d = phi0 + pi (20 s^3 - 30 s^4 + 12 s^5), s = t / tf; r_d = r
};

/// Why a configuration was rejected (the previous one stays in force). Values are part of
/// the C ABI (host/ctl_abi/mpic_ctl.h) and of config_ack_t (lcmtypes/).
enum class ConfigError : std::int32_t {
  kOk = 0,
  kSize = 1,             ///< num_joints / num_virtual differ from the compile-time sizes
  kNotFinite = 2,        ///< a NaN or Inf
  kNegative = 3,         ///< a value that must be >= 0 is negative
  kPoint = 4,            ///< link outside 1..N, or s_m outside 0..length (beyond its link)
  kTask = 5,             ///< unsupported dim / coords / trajectory combination
  kNotSymmetric = 6,     ///< a target matrix is not symmetric
  kNotPositive = 7,      ///< a target matrix is not PSD, or not PD where the law needs it
  kRange = 8,            ///< a (derived) parameter does not fit its number format: an EnvelopeViolation says which
  kLaw = 9,              ///< unknown law
  kRate = 10,            ///< rate_hz not > 0
  kWeight = 11,          ///< W_diag has zeros among non-zero entries
  kModel = 12,           ///< a link length or mass <= 0, or a centre of mass off its link
  kEnvelope = 13,        ///< outside the declared envelope (envelope.hpp): an EnvelopeViolation says where
};

/// Name of an error code, for messages.
constexpr const char* config_error_name(ConfigError e) {
  switch (e) {
    case ConfigError::kOk: return "ok";
    case ConfigError::kSize: return "size";
    case ConfigError::kNotFinite: return "not_finite";
    case ConfigError::kNegative: return "negative";
    case ConfigError::kPoint: return "point_beyond_link";
    case ConfigError::kTask: return "task";
    case ConfigError::kNotSymmetric: return "not_symmetric";
    case ConfigError::kNotPositive: return "not_positive_definite";
    case ConfigError::kRange: return "out_of_range";
    case ConfigError::kLaw: return "law";
    case ConfigError::kRate: return "rate";
    case ConfigError::kWeight: return "weight";
    case ConfigError::kModel: return "model";
    case ConfigError::kEnvelope: return "outside_envelope";
  }
  return "unknown";
}

/// A task point with its target impedance and desired trajectory.
struct PointConfig {
  std::int32_t link;     ///< k, 1..N
  double s_m;            ///< distance from joint k along link k [m]
  std::int32_t dim;      ///< l, 2 or 3 (polar: 2)
  Coords coords;         ///< task coordinates
  double center_m[2];    ///< polar origin, world frame [m]
  double M[3][3];        ///< target inertia [kg | kg m^2], top-left dim x dim used
  double B[3][3];        ///< target viscosity [N s/m | N m s/rad]
  double K[3][3];        ///< target stiffness [N/m | N m/rad]
  TrajectoryKind trajectory;
  double hold_X[3];          ///< kHold: desired task coordinates
  double quintic_r_m;        ///< (55): desired radius [m]
  double quintic_tf_s;       ///< (55): duration of the turn [s]
  double quintic_phi0_rad;   ///< (55): start angle [rad]
};

/// The whole configuration of a controller.
struct Config {
  std::int32_t num_joints;                  ///< N, must equal the compile-time N
  double length_m[model::kMaxJoints];       ///< link lengths [m]
  double com_m[model::kMaxJoints];          ///< centre of mass from joint k [m]
  double mass_kg[model::kMaxJoints];        ///< link masses [kg]
  double inertia_kgm2[model::kMaxJoints];   ///< about the centre of mass [kg m^2]
  double friction_Nms[model::kMaxJoints];   ///< viscous joint friction of the model [N m s/rad]
  double gravity_mps2;                      ///< along world -y [m/s^2]
  Law law;
  double rate_hz;                           ///< control rate [Hz]; the period dt = 1 / rate_hz
  double d_Nms;                             ///< d of (51), (52) [N m s/rad]
  std::int32_t num_virtual;                 ///< virtual end-points, must equal the compile-time NV
  PointConfig end_effector;
  PointConfig virtual_points[kMaxVirtual];
  double W_diag[kMaxTaskRows];  ///< diagonal of W of (22), rows [v1; v2; e] (used dims); all 0 = I
  double tau_max_Nm[model::kMaxJoints];         ///< |tau_k| limit [N m], 0 = none
  double slew_max_Nm_per_s[model::kMaxJoints];  ///< |d tau_k / dt| limit [N m/s], 0 = none
};

/// What a point's task axes are, from its configuration (the one place they are derived).
struct PointAxes {
  bool polar;                 ///< polar task coordinates (phi, r) about center_m
  bool angular[kPointRows];   ///< rows whose deviation is an angle (wrapped to [-pi, pi))
  bool row_used[kPointRows];  ///< rows that are task axes (the first dim)
  bool target[kPointRows];    ///< task axes with a target: a non-zero row/column of M, B or K
  bool all_targeted;          ///< no free axis among the dim task axes
};

/// The axes of point p (dims and coords as validated: cartesian 2 or 3, polar 2).
inline PointAxes point_axes(const PointConfig& p) {
  PointAxes a{};
  a.polar = p.coords == Coords::kPolar;
  a.all_targeted = true;
  for (int i = 0; i < kPointRows; ++i) {
    a.angular[i] = a.polar ? (i == model::kPolarPhi) : (i == model::kAxisPhi && p.dim == 3);
    a.row_used[i] = i < p.dim;
    bool any = false;
    for (int j = 0; j < kPointRows; ++j) {
      any |= p.M[i][j] != 0.0 || p.B[i][j] != 0.0 || p.K[i][j] != 0.0;
      any |= p.M[j][i] != 0.0 || p.B[j][i] != 0.0 || p.K[j][i] != 0.0;
    }
    a.target[i] = any && i < p.dim;
    if (i < p.dim) a.all_targeted &= a.target[i];
  }
  return a;
}

namespace detail {

inline bool finite(double x) { return std::isfinite(x); }

inline ConfigError validate_point(const Config& c, const PointConfig& p, bool need_pd,
                                  double dt_s) {
  if (!(p.link >= 1 && p.link <= c.num_joints)) return ConfigError::kPoint;
  if (!finite(p.s_m) || !finite(p.center_m[0]) || !finite(p.center_m[1]))
    return ConfigError::kNotFinite;
  if (p.s_m < 0.0 || p.s_m > c.length_m[p.link - 1]) return ConfigError::kPoint;
  const bool cart = p.coords == Coords::kCartesian;
  const bool polar = p.coords == Coords::kPolar;
  if (!((cart && (p.dim == 2 || p.dim == 3)) || (polar && p.dim == 2))) return ConfigError::kTask;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (!finite(p.M[i][j]) || !finite(p.B[i][j]) || !finite(p.K[i][j]))
        return ConfigError::kNotFinite;
      // Entries outside the dim x dim block must be zero (they would be silently ignored).
      if ((i >= p.dim || j >= p.dim) && (p.M[i][j] != 0.0 || p.B[i][j] != 0.0 || p.K[i][j] != 0.0))
        return ConfigError::kTask;
      if (p.M[i][j] != p.M[j][i] || p.B[i][j] != p.B[j][i] || p.K[i][j] != p.K[j][i])
        return ConfigError::kNotSymmetric;
    }
    if (p.M[i][i] < 0.0 || p.B[i][i] < 0.0 || p.K[i][i] < 0.0) return ConfigError::kNegative;
  }
  const PointAxes axes = point_axes(p);
  const bool (&used)[3] = axes.target;
  int n_used = 0;
  for (int i = 0; i < p.dim; ++i) n_used += used[i];
  if (need_pd && n_used != p.dim) return ConfigError::kNotPositive;
  // Each of M, B, K PSD on the used axes (PD not required: B or K may be zero), and the
  // effective inertia M + dt/2 B + dt^2/4 K PD on them (docs/discrete_time.md); the first
  // approach needs each of M, B, K PD ((19)-(33) invert them).
  double eff[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) eff[i][j] = block3::effective_inertia(p.M, p.B, p.K, dt_s, i, j);
  if (need_pd) {
    bool dims[3];
    block3::first_axes(p.dim, dims);
    if (!block3::positive_definite(p.M, dims) || !block3::positive_definite(p.B, dims) ||
        !block3::positive_definite(p.K, dims))
      return ConfigError::kNotPositive;
  } else {
    // PSD of M, B, K: PD of (A + eps I) on the used block is a sufficient practical test;
    // the exact requirement the controller relies on is the PD effective inertia below.
    for (const auto* a : {&p.M, &p.B, &p.K}) {
      double shifted[3][3];
      double scale = 0.0;
      for (int i = 0; i < 3; ++i) scale = std::fmax(scale, std::fabs((*a)[i][i]));
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          shifted[i][j] = (*a)[i][j] + (i == j ? 1e-9 * (1.0 + scale) : 0.0);
      if (!block3::positive_definite(shifted, used)) return ConfigError::kNotPositive;
    }
  }
  if (n_used > 0 && !block3::positive_definite(eff, used)) return ConfigError::kNotPositive;
  if (p.trajectory == TrajectoryKind::kHold) {
    for (int i = 0; i < 3; ++i)
      if (!finite(p.hold_X[i])) return ConfigError::kNotFinite;
  } else if (p.trajectory == TrajectoryKind::kPolarQuintic) {
    if (!polar) return ConfigError::kTask;
    if (!finite(p.quintic_r_m) || !finite(p.quintic_tf_s) || !finite(p.quintic_phi0_rad))
      return ConfigError::kNotFinite;
    if (p.quintic_r_m < 0.0 || !(p.quintic_tf_s > 0.0)) return ConfigError::kNegative;
  } else {
    return ConfigError::kTask;
  }
  return ConfigError::kOk;
}

}  // namespace detail

/// The first place where structurally valid configuration c leaves the envelope
/// (envelope.hpp), in v; false if it is inside.
inline bool outside_envelope(const Config& c, int joints, int virtual_points, EnvelopeViolation& v) {
  namespace env = envelope;
  v = EnvelopeViolation{EnvelopeParam::kNone, 0, -1, 0, 0.0, 0.0, false};
  const auto at = [&v](EnvelopeParam p, int joint, int point, int axis) {
    v.param = p;
    v.joint = joint;
    v.point = point;
    v.axis = axis;
    return true;
  };
  double m_min = c.mass_kg[0], m_max = c.mass_kg[0];
  double i_min = c.inertia_kgm2[0];
  for (int k = 0; k < joints; ++k) {
    const double l = c.length_m[k], m = c.mass_kg[k], i = c.inertia_kgm2[k];
    if (detail::outside(l, env::kLengthMinM, env::kLengthMaxM, v)) return at(EnvelopeParam::kLength, k + 1, -1, 0);
    if (detail::outside(m, env::kMassMinKg, env::kMassMaxKg, v)) return at(EnvelopeParam::kMass, k + 1, -1, 0);
    if (detail::outside(i, env::kInertiaMinKgm2, env::kInertiaMaxKgm2, v))
      return at(EnvelopeParam::kInertia, k + 1, -1, 0);
    if (detail::outside(i, 0.0, m * l * l, v)) return at(EnvelopeParam::kInertiaOverMl2, k + 1, -1, 0);
    if (detail::outside(c.friction_Nms[k], 0.0, env::kFrictionMaxNms, v))
      return at(EnvelopeParam::kFriction, k + 1, -1, 0);
    m_min = std::fmin(m_min, m);
    m_max = std::fmax(m_max, m);
    i_min = std::fmin(i_min, i);
  }
  // The ratio within rounding of its limit passes (m_min = m_max / 50 may divide to 50 + 1 ulp).
  const double ratio = m_max / m_min;
  if (ratio > env::kMassRatioMax * (1.0 + env::kRatioRoundingRel)) {
    v.value = ratio;
    v.limit = env::kMassRatioMax;
    v.above = true;
    return at(EnvelopeParam::kMassRatio, 0, -1, 0);
  }
  if (detail::outside(c.gravity_mps2, 0.0, env::kGravityMaxMps2, v)) return at(EnvelopeParam::kGravity, 0, -1, 0);
  if (detail::outside(c.d_Nms, 0.0, env::kDissipationMaxNms, v)) return at(EnvelopeParam::kDissipation, 0, -1, 0);
  if (detail::outside(c.rate_hz, env::kRateMinHz, env::kRateMaxHz, v)) return at(EnvelopeParam::kRate, 0, -1, 0);
  // The explicit dissipation's stability at this rate (envelope.hpp): d dt <= 2 min_k I_k / 4.
  const double d_stable_Nms = env::kDissipationStepMax * env::kInertiaBoundFrac * i_min * c.rate_hz;
  if (detail::outside(c.d_Nms, 0.0, d_stable_Nms, v)) return at(EnvelopeParam::kDissipationRate, 0, -1, 0);
  // Targets: a targeted axis has its inertia in the range of its kind (angular or linear);
  // a free axis (no M, B, K on it) has none.
  for (int j = 0; j <= virtual_points; ++j) {
    const PointConfig& pc = j == 0 ? c.end_effector : c.virtual_points[j - 1];
    const PointAxes axes = point_axes(pc);
    for (int r = 0; r < pc.dim; ++r) {
      if (!axes.target[r]) continue;
      const bool angular = axes.angular[r];
      if (detail::outside(pc.M[r][r], angular ? env::kTargetInertiaMinKgm2 : env::kTargetMassMinKg,
                          angular ? env::kTargetInertiaMaxKgm2 : env::kTargetMassMaxKg, v))
        return at(EnvelopeParam::kTargetMass, 0, j, r + 1);
      if (detail::outside(pc.B[r][r], 0.0, env::kTargetViscosityMax, v))
        return at(EnvelopeParam::kTargetViscosity, 0, j, r + 1);
      if (detail::outside(pc.K[r][r], 0.0, env::kTargetStiffnessMax, v))
        return at(EnvelopeParam::kTargetStiffness, 0, j, r + 1);
    }
  }
  int rows = c.end_effector.dim;
  for (int j = 0; j < virtual_points; ++j) rows += c.virtual_points[j].dim;
  if (c.W_diag[0] != 0.0) {  // all 0 (the identity) or all non-zero (the structural check)
    for (int i = 0; i < rows; ++i)
      if (detail::outside(c.W_diag[i], env::kWeightMin, env::kWeightMax, v)) return at(EnvelopeParam::kWeight, 0, -1, i + 1);
  }
  return false;
}

/// Checks of a configuration that do not depend on the scalar type (the fixed-point range
/// checks are compile_params'), the envelope's last (kEnvelope, with where in *why if given).
/// N and NV are the compile-time sizes.
inline ConfigError validate_config(const Config& c, int joints, int virtual_points, EnvelopeViolation* why = nullptr) {
  if (why != nullptr) *why = EnvelopeViolation{EnvelopeParam::kNone, 0, -1, 0, 0.0, 0.0, false};
  if (c.num_joints != joints || c.num_virtual != virtual_points) return ConfigError::kSize;
  if (joints < model::kMinJoints || joints > model::kMaxJoints || virtual_points < 0 ||
      virtual_points > kMaxVirtual)
    return ConfigError::kSize;
  if (!detail::finite(c.rate_hz) || !detail::finite(c.d_Nms) || !detail::finite(c.gravity_mps2))
    return ConfigError::kNotFinite;
  if (!(c.rate_hz > 0.0)) return ConfigError::kRate;
  if (c.law != Law::kConventional && c.law != Law::kFirst && c.law != Law::kSecond)
    return ConfigError::kLaw;
  if (c.d_Nms < 0.0 || c.gravity_mps2 < 0.0) return ConfigError::kNegative;
  for (int k = 0; k < joints; ++k) {
    const double v[] = {c.length_m[k], c.com_m[k], c.mass_kg[k], c.inertia_kgm2[k],
                        c.friction_Nms[k], c.tau_max_Nm[k], c.slew_max_Nm_per_s[k]};
    for (double x : v)
      if (!detail::finite(x)) return ConfigError::kNotFinite;
    for (double x : v)
      if (x < 0.0) return ConfigError::kNegative;
    if (!(c.length_m[k] > 0.0) || !(c.mass_kg[k] > 0.0) || c.com_m[k] > c.length_m[k])
      return ConfigError::kModel;
  }
  const double dt_s = 1.0 / c.rate_hz;
  const bool need_pd = c.law == Law::kFirst;
  ConfigError e = detail::validate_point(c, c.end_effector, need_pd, dt_s);
  if (e != ConfigError::kOk) return e;
  int rows = c.end_effector.dim;
  for (int j = 0; j < virtual_points; ++j) {
    e = detail::validate_point(c, c.virtual_points[j], need_pd, dt_s);
    if (e != ConfigError::kOk) return e;
    rows += c.virtual_points[j].dim;
  }
  int zeros = 0;
  for (int i = 0; i < kMaxTaskRows; ++i) {
    if (!detail::finite(c.W_diag[i])) return ConfigError::kNotFinite;
    if (i < rows) zeros += c.W_diag[i] == 0.0;
    else if (c.W_diag[i] != 0.0) return ConfigError::kWeight;
  }
  if (zeros != 0 && zeros != rows) return ConfigError::kWeight;
  EnvelopeViolation v{};
  const bool outside = outside_envelope(c, joints, virtual_points, v);
  if (why != nullptr) *why = v;
  return outside ? ConfigError::kEnvelope : ConfigError::kOk;
}

}  // namespace mpic::control
