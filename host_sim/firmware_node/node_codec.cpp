// The firmware node's codec (node_codec.hpp): the messages' constants checked against the
// loop's, decoding, and the conversions between messages and the loop's structs.
#include "node_codec.hpp"

#include <cstdint>
#include <cmath>

#include <lcm/lcm-cpp.hpp>

#include "mpic/host/envelope_text.hpp"
#include "mpic/loop/message_fields.hpp"

namespace mpic::hil::codec {

namespace {

/// The same integer value (the message constants are unnamed enums).
template <typename A, typename B>
constexpr bool same(A a, B b) {
  return static_cast<long long>(a) == static_cast<long long>(b);
}

// The message constants and the loop's must agree (one name for one thing).
static_assert(same(mpic::torque_command_t::STATUS_SATURATED, control::kStatusSaturated));
static_assert(same(mpic::torque_command_t::STATUS_TORQUE_LIMIT, control::kStatusTorqueLimit));
static_assert(same(mpic::torque_command_t::STATUS_SLEW_LIMIT, control::kStatusSlewLimit));
static_assert(same(mpic::torque_command_t::STATUS_NEAR_SINGULAR, control::kStatusNearSingular));
static_assert(same(mpic::torque_command_t::STATUS_CONFIG_REJECTED, control::kStatusConfigRejected));
static_assert(same(mpic::torque_command_t::STATUS_NOT_CONFIGURED, control::kStatusNotConfigured));
static_assert(same(mpic::torque_command_t::STATUS_BAD_SAMPLE, control::kStatusBadSample));
static_assert(same(mpic::torque_command_t::FAULT_SAFE_MODE, loop::kFaultSafeMode));
static_assert(same(mpic::torque_command_t::FAULT_STATE_TIMEOUT, loop::kFaultStateTimeout));
static_assert(same(mpic::torque_command_t::FAULT_STATE_REJECTED, loop::kFaultStateRejected));
static_assert(same(mpic::torque_command_t::FAULT_OVERRUN, loop::kFaultOverrun));
static_assert(same(mpic::torque_command_t::FAULT_SATURATION, loop::kFaultSaturation));
static_assert(same(mpic::config_ack_t::ERROR_VERSION, loop::kConfigErrorVersion));
static_assert(same(mpic::config_ack_t::ERROR_LOOP_SETTINGS, loop::kConfigErrorLoopSettings));
static_assert(same(mpic::config_ack_t::ERROR_DECODE, loop::kConfigErrorDecode));
static_assert(same(mpic::controller_config_t::VERSION, loop::kConfigVersion));
static_assert(same(mpic::mode_command_t::REQUEST_REARM, loop::kRequestRearm));
static_assert(same(mpic::mode_command_t::REQUEST_SAFE_MODE, loop::kRequestSafeMode));
static_assert(same(mpic::joint_state_t::MAX_JOINTS, loop::kMaxJoints));
static_assert(same(mpic::joint_state_t::MAX_VIRTUAL, loop::kMaxVirtual));
static_assert(same(mpic::joint_state_t::WRENCH_DIM, loop::kWrenchDim));
static_assert(same(mpic::controller_config_t::MAX_TASK_ROWS, control::kMaxTaskRows));
static_assert(same(mpic::telemetry_t::MODE_UNCONFIGURED, static_cast<int>(loop::Mode::kUnconfigured)));
static_assert(same(mpic::telemetry_t::MODE_RUN, static_cast<int>(loop::Mode::kRun)));
static_assert(same(mpic::telemetry_t::MODE_SAFE, static_cast<int>(loop::Mode::kSafe)));

template <typename Msg>
bool decode_exact(const lcm::ReceiveBuffer& rbuf, Msg& msg) {
  if (rbuf.data_size > static_cast<std::uint32_t>(INT32_MAX)) return false;
  const int len = static_cast<int>(rbuf.data_size);
  return msg.decode(rbuf.data, 0, len) == len;
}

}  // namespace

bool decode(const lcm::ReceiveBuffer& rbuf, mpic::joint_state_t& msg) { return decode_exact(rbuf, msg); }
bool decode(const lcm::ReceiveBuffer& rbuf, mpic::controller_config_t& msg) { return decode_exact(rbuf, msg); }
bool decode(const lcm::ReceiveBuffer& rbuf, mpic::mode_command_t& msg) { return decode_exact(rbuf, msg); }

loop::WireSample to_wire(const mpic::joint_state_t& m) { return loop::wire_from_fields(m); }

loop::ConfigRequest to_request(const mpic::controller_config_t& m) { return loop::request_from_fields(m); }

loop::ModeRequest to_mode_request(const mpic::mode_command_t& m) { return loop::mode_from_fields(m); }

mpic::torque_command_t command_message(const PortCommand& cmd, std::int64_t utime_us, std::int64_t seq,
                                       int joints) {
  mpic::torque_command_t m{};
  loop::command_to_fields(utime_us, seq, cmd.state_seq, joints, cmd.tau_Nm, cmd.status, cmd.faults, cmd.compute_ns, m);
  return m;
}

mpic::config_ack_t ack_message(const loop::ConfigAck& a, std::int64_t utime_us) {
  mpic::config_ack_t ack{};
  ack.utime = utime_us;
  ack.config_seq = a.config_seq;
  ack.accepted = a.accepted ? 1 : 0;
  ack.error = a.error;
  ack.error_name = a.error_name;
  ack.detail = host::envelope_text(a.violation);
  return ack;
}

mpic::config_ack_t decode_failure_ack(std::int64_t utime_us) {
  mpic::config_ack_t ack{};
  ack.utime = utime_us;
  ack.config_seq = 0;
  ack.accepted = 0;
  ack.error = loop::kConfigErrorDecode;
  ack.error_name = loop::config_ack_error_name(loop::kConfigErrorDecode);
  return ack;
}

mpic::config_ack_t loop_settings_ack(std::int64_t config_seq, std::int64_t utime_us, const char* error_name) {
  mpic::config_ack_t ack{};
  ack.utime = utime_us;
  ack.config_seq = config_seq;
  ack.accepted = 0;
  ack.error = loop::kConfigErrorLoopSettings;
  ack.error_name = error_name;
  return ack;
}

mpic::telemetry_t telemetry_message(const TelemetryHeader& h, const loop::LoopCounters& c,
                                    const loop::WindowStats& w) {
  mpic::telemetry_t t{};
  loop::telemetry_to_fields(h, c, w, t);
  return t;
}

}  // namespace mpic::hil::codec
