// The loop's inputs from messages with the fields of lcmtypes/ (joint_state_t,
// controller_config_t, mode_command_t) and its outputs into torque_command_t's and
// telemetry_t's fields, for any
// struct that has them: lcm-gen's C++ types on the host (host_sim/firmware_node/node_codec.cpp)
// and its C types on the target (firmware/app/), so that both take and give exactly the same
// values.
#pragma once

#include <cmath>
#include <cstdint>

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

/// torque_command_t's fields: a command of `joints` joints (tau_Nm [N m], kMaxJoints entries
/// of which those from `joints` on are sent as 0) answering state_seq, the loop's clock
/// utime_us [us], the node's seq, the tick's compute time [ns] (clamped to int32).
template <typename Msg>
void command_to_fields(std::int64_t utime_us, std::int64_t seq, std::int64_t state_seq, int joints,
                       const double (&tau_Nm)[kMaxJoints], std::uint32_t status, std::uint32_t faults,
                       std::int64_t compute_ns, Msg& m) {
  constexpr std::int64_t kInt32Max = 2147483647;
  m.utime = utime_us;
  m.seq = seq;
  m.state_seq = state_seq;
  m.num_joints = static_cast<std::int8_t>(joints);
  for (int k = 0; k < kMaxJoints; ++k) m.tau_Nm[k] = k < joints ? tau_Nm[k] : 0.0;
  m.status = static_cast<std::int32_t>(status);
  m.faults = static_cast<std::int32_t>(faults);
  m.compute_ns = static_cast<std::int32_t>(compute_ns > kInt32Max ? kInt32Max : compute_ns);
}

/// The telemetry's header: what the node (not the loop) knows.
struct TelemetryHeader {
  std::int64_t utime_us;
  std::int64_t seq;
  Mode mode;
  std::uint32_t faults;
  std::int64_t config_seq;
  std::int64_t configs_rejected_by_node;  ///< rejected before the loop saw them (decode, rate)
};

/// telemetry_t's fields: the header, the loop's counters, the window's tick period and
/// compute-time statistics (means and deviation in double: not on the tick's path).
template <typename Msg>
void telemetry_to_fields(const TelemetryHeader& h, const LoopCounters& c, const WindowStats& w, Msg& t) {
  t.utime = h.utime_us;
  t.seq = h.seq;
  t.mode = static_cast<std::int8_t>(h.mode);
  t.faults = static_cast<std::int32_t>(h.faults);
  t.config_seq = h.config_seq;
  t.steps = c.commands;
  t.window_steps = w.steps;
  if (w.ticks > 0) {
    const double n = static_cast<double>(w.ticks);
    const double mean = static_cast<double>(w.period_sum_us) / n;
    const double var = static_cast<double>(w.period_sq_sum_us2) / n - mean * mean;
    t.period_mean_us = mean;
    t.period_min_us = static_cast<double>(w.period_min_us);
    t.period_max_us = static_cast<double>(w.period_max_us);
    t.period_std_us = std::sqrt(var > 0.0 ? var : 0.0);
  }
  if (w.compute_count > 0) {
    t.compute_mean_ns = static_cast<double>(w.compute_sum_ns) / static_cast<double>(w.compute_count);
    t.compute_max_ns = static_cast<double>(w.compute_max_ns);
  }
  t.overruns = c.overruns;
  const auto rej = [&c](Reject r) { return c.rejected[static_cast<int>(r)]; };
  t.rejected_decode = rej(Reject::kDecode);
  t.rejected_size = rej(Reject::kSize);
  t.rejected_not_finite = rej(Reject::kNotFinite);
  t.rejected_range = rej(Reject::kRange);
  t.rejected_seq = rej(Reject::kDuplicate) + rej(Reject::kOutOfOrder) + rej(Reject::kStale);
  t.rejected_implausible = rej(Reject::kImplausible);
  t.timeouts = c.timeouts;
  t.saturation_trips = c.saturation_trips;
  t.saturated_steps = c.saturated_steps;
  t.torque_limit_steps = c.torque_limit_steps;
  t.slew_limit_steps = c.slew_limit_steps;
  t.near_singular_steps = c.near_singular_steps;
  t.configs_accepted = c.configs_accepted;
  t.configs_rejected = c.configs_rejected + h.configs_rejected_by_node;
}

}  // namespace mpic::loop
