// Host-side adapters: a control::Config from any struct that spells its fields the same way
// (the C ABI's mpic_ctl_config, the LCM message controller_config_t, ...), a field-by-field
// copy with the enums cast. Not used by the control step.
#pragma once

#include "mpic/control/config.hpp"

namespace mpic::control {

/// PointConfig from a struct with PointConfig's field names (link, s_m, dim, coords, center_m,
/// M, B, K, trajectory, hold_X, quintic_*).
template <typename Src>
PointConfig point_config_from_fields(const Src& p) {
  PointConfig q{};
  q.link = p.link;
  q.s_m = p.s_m;
  q.dim = p.dim;
  q.coords = static_cast<Coords>(p.coords);
  q.center_m[0] = p.center_m[0];
  q.center_m[1] = p.center_m[1];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      q.M[i][j] = p.M[i][j];
      q.B[i][j] = p.B[i][j];
      q.K[i][j] = p.K[i][j];
    }
    q.hold_X[i] = p.hold_X[i];
  }
  q.trajectory = static_cast<TrajectoryKind>(p.trajectory);
  q.quintic_r_m = p.quintic_r_m;
  q.quintic_tf_s = p.quintic_tf_s;
  q.quintic_phi0_rad = p.quintic_phi0_rad;
  return q;
}

/// Config from a struct with Config's field names (arrays of at least the maxima).
template <typename Src>
Config config_from_fields(const Src& c) {
  Config out{};
  out.num_joints = c.num_joints;
  for (int k = 0; k < model::kMaxJoints; ++k) {
    out.length_m[k] = c.length_m[k];
    out.com_m[k] = c.com_m[k];
    out.mass_kg[k] = c.mass_kg[k];
    out.inertia_kgm2[k] = c.inertia_kgm2[k];
    out.friction_Nms[k] = c.friction_Nms[k];
    out.tau_max_Nm[k] = c.tau_max_Nm[k];
    out.slew_max_Nm_per_s[k] = c.slew_max_Nm_per_s[k];
  }
  out.gravity_mps2 = c.gravity_mps2;
  out.law = static_cast<Law>(c.law);
  out.rate_hz = c.rate_hz;
  out.d_Nms = c.d_Nms;
  out.num_virtual = c.num_virtual;
  out.end_effector = point_config_from_fields(c.end_effector);
  for (int j = 0; j < kMaxVirtual; ++j) out.virtual_points[j] = point_config_from_fields(c.virtual_points[j]);
  for (int i = 0; i < kMaxTaskRows; ++i) out.W_diag[i] = c.W_diag[i];
  return out;
}

}  // namespace mpic::control
