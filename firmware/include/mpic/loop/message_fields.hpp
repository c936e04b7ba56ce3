// The loop's inputs from messages with the fields of lcmtypes/ (joint_state_t,
// controller_config_t, mode_command_t), for any struct that has them: lcm-gen's C++ types on
// the host (host_sim/firmware_node/node_codec.cpp) and its C types on the target
// (firmware/app/), so that both take exactly the same values.
#pragma once

#include "mpic/control/config_copy.hpp"
#include "mpic/loop/types.hpp"
#include "mpic/loop/wire.hpp"

namespace mpic::loop {

/// A joint_state_t as the doubles boundary's WireSample.
template <typename Msg>
WireSample wire_from_fields(const Msg& m) {
  WireSample w{};
  w.seq = m.seq;
  w.utime_us = m.utime;
  w.num_joints = m.num_joints;
  w.num_virtual = m.num_virtual;
  for (int k = 0; k < kMaxJoints; ++k) {
    w.q_rad[k] = m.q_rad[k];
    w.qd_radps[k] = m.qd_radps[k];
  }
  w.fe_valid = m.fe_valid != 0;
  for (int r = 0; r < kWrenchDim; ++r) w.fe[r] = m.fe[r];
  for (int j = 0; j < kMaxVirtual; ++j) {
    w.fv_valid[j] = m.fv_valid[j] != 0;
    for (int r = 0; r < kWrenchDim; ++r) w.fv[j][r] = m.fv[j][r];
  }
  return w;
}

/// A controller_config_t as a ConfigRequest (the controller's configuration and the loop's
/// settings).
template <typename Msg>
ConfigRequest request_from_fields(const Msg& m) {
  ConfigRequest r{};
  r.seq = m.seq;
  r.version = m.version;
  r.config = control::config_from_fields(m);
  for (int k = 0; k < kMaxJoints; ++k) {
    r.loop.safe_damping_Nms[k] = m.safe_damping_Nms[k];
    r.loop.safe_tau_max_Nm[k] = m.safe_tau_max_Nm[k];
  }
  r.loop.timeout_periods = m.timeout_periods;
  r.loop.saturation_steps = m.saturation_steps;
  r.loop.plausible_accel_radps2 = m.plausible_accel_radps2;
  r.loop.plausible_angle_tol_rad = m.plausible_angle_tol_rad;
  return r;
}

/// A mode_command_t as a ModeRequest.
template <typename Msg>
ModeRequest mode_from_fields(const Msg& m) {
  return ModeRequest{m.seq, m.request};
}

}  // namespace mpic::loop
