// The firmware node's codec: LCM messages (lcm-gen's C++ types, lcmtypes/) to and from the
// control loop's plain structs. joint_state_t -> loop::WireSample, controller_config_t ->
// loop::ConfigRequest; the loop's outputs -> torque_command_t, config_ack_t, telemetry_t.
// Decoding takes a whole buffer (trailing bytes are a failure). node_codec.cpp also holds the
// compile-time checks that the messages' constants equal the loop's.
#pragma once

#include "mpic/loop/message_fields.hpp"

#include <cstdint>

#include "loop_port.hpp"
#include "mpic/config_ack_t.hpp"
#include "mpic/controller_config_t.hpp"
#include "mpic/joint_state_t.hpp"
#include "mpic/mode_command_t.hpp"
#include "mpic/telemetry_t.hpp"
#include "mpic/torque_command_t.hpp"

namespace lcm {
class ReceiveBuffer;
}  // namespace lcm

namespace mpic::hil::codec {

/// Decode the whole of rbuf into msg; false if it does not decode or bytes are left over.
bool decode(const lcm::ReceiveBuffer& rbuf, mpic::joint_state_t& msg);
bool decode(const lcm::ReceiveBuffer& rbuf, mpic::controller_config_t& msg);
bool decode(const lcm::ReceiveBuffer& rbuf, mpic::mode_command_t& msg);

/// A state as the loop's wire sample (field by field).
loop::WireSample to_wire(const mpic::joint_state_t& m);
/// A configuration as the loop's request: the controller's Config, the loop's settings.
loop::ConfigRequest to_request(const mpic::controller_config_t& m);
/// A mode request.
loop::ModeRequest to_mode_request(const mpic::mode_command_t& m);

/// The command of a tick at loop time utime_us: message seq `seq`, the first `joints`
/// torques of cmd (the others 0), compute_ns clamped to INT32_MAX.
mpic::torque_command_t command_message(const PortCommand& cmd, std::int64_t utime_us, std::int64_t seq,
                                       int joints);

/// The acknowledgement of a configuration the loop answered.
mpic::config_ack_t ack_message(const loop::ConfigAck& a, std::int64_t utime_us);
/// The acknowledgement of a configuration that did not decode (config_seq 0, ERROR_DECODE).
mpic::config_ack_t decode_failure_ack(std::int64_t utime_us);
/// The acknowledgement of a configuration the node rejects itself (ERROR_LOOP_SETTINGS,
/// with error_name): a real-time node's configuration of another rate.
mpic::config_ack_t loop_settings_ack(std::int64_t config_seq, std::int64_t utime_us, const char* error_name);

/// What a telemetry_t reports besides the loop's counters and window (shared with the target).
using TelemetryHeader = loop::TelemetryHeader;

/// The telemetry: the loop's counters, the window's tick period and compute-time statistics.
mpic::telemetry_t telemetry_message(const TelemetryHeader& h, const loop::LoopCounters& c,
                                    const loop::WindowStats& w);

}  // namespace mpic::hil::codec
