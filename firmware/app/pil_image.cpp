// The processor-in-the-loop image (docs/link.md, "The image"): the control loop of the
// firmware's host process (host_sim/firmware_node, lockstep) on the board, one shape
// (MPIC_PIL_JOINTS, MPIC_PIL_VIRTUAL) per image, in the fixed-point build, everything in static
// storage. It speaks LCM over UART0 in the serial link's frames (mpic/link/); a host bridge
// (mpic_serial_bridge) makes it one more LCM peer, so that mpic_plant runs unchanged.
//
//   MPIC_STATE   joint_state_t      -> tick (lockstep: the loop's clock is the states' utime)
//                                      -> torque_command_t on MPIC_COMMAND if the tick answers
//   MPIC_CONFIG  controller_config_t -> configure -> config_ack_t on MPIC_CONFIG_ACK
//   MPIC_MODE    mode_command_t      -> the operator's request
//   every kTelemetryPeriodUs of loop time, after a tick's command: telemetry_t on MPIC_TELEMETRY
//   (its means and deviation are formatted in soft double, after the command has gone out: not
//   on the state -> command path)
// A message that does not decode (or has trailing bytes) is counted and dropped, as on the
// host: a state as the loop's decode rejection, a configuration with an ERROR_DECODE ack.
//
// The messages' code is lcm-gen's C output; their doubles become Q formats by integer
// operations (loop::to_raw_sample through control::convert, fx::from_binary64) and the
// torques doubles by fx::to_binary64 (loop::to_double): the same code as the host node's.
// compute_ns is the tick's duration on SysTick (25 MHz, 40 ns per tick): under QEMU with
// -icount shift=0, virtual nanoseconds, i.e. instructions (to 40).
//
// Timing and memory, on SysTick, each part's minimum and maximum over the run since reset, in
// instructions (ticks x 40), printed on the semihosting console with each telemetry:
//   pil decode MIN MAX tick MIN MAX encode MIN MAX response MIN MAX stack USED SIZE
// decode: from reading a state frame's last byte to the loop's sample (frame CRC and COBS,
// datagram, message, binary64 -> Q); tick: the loop's tick (gate, supervisor, step, limits);
// encode: the command's message, datagram and frame; response: from the state frame's last
// byte to the command frame's first byte handed to the UART. stack: the painted stack's
// high-water mark and its size [bytes].
#include <cstdint>
#include <cstring>

#include "mpic/bench/report.hpp"
#include "mpic/board/semihosting.hpp"
#include "mpic/board/startup.hpp"
#include "mpic/board/systick.hpp"
#include "mpic/board/uart.hpp"
#include "mpic/link/frame.hpp"
#include "mpic/link/lcm_packet.hpp"
#include "mpic/loop/control_loop.hpp"
#include "mpic/loop/message_fields.hpp"
#include "mpic/loop/wire.hpp"

#include "mpic_config_ack_t.h"
#include "mpic_controller_config_t.h"
#include "mpic_joint_state_t.h"
#include "mpic_mode_command_t.h"
#include "mpic_telemetry_t.h"
#include "mpic_torque_command_t.h"

#ifndef MPIC_PIL_JOINTS
#error "MPIC_PIL_JOINTS and MPIC_PIL_VIRTUAL (the image's shape) must be defined by the build"
#endif

namespace {

using namespace mpic;
constexpr int kN = MPIC_PIL_JOINTS;
constexpr int kNV = MPIC_PIL_VIRTUAL;
using Scalar = fx::Fixed<25>;
using Loop = loop::ControlLoop<Scalar, kN, kNV>;

/// The largest datagram on the link [bytes]: a controller_config_t is the largest message.
constexpr std::size_t kMaxPacketBytes = 2048;
constexpr std::size_t kMaxChannelBytes = link::kLcmMaxChannelBytes;

constexpr const char* kChannelState = "MPIC_STATE";
constexpr const char* kChannelConfig = "MPIC_CONFIG";
constexpr const char* kChannelMode = "MPIC_MODE";
constexpr const char* kChannelCommand = "MPIC_COMMAND";
constexpr const char* kChannelConfigAck = "MPIC_CONFIG_ACK";
constexpr const char* kChannelTelemetry = "MPIC_TELEMETRY";
/// Telemetry every 0.1 s of loop time, as the host node's default (--telemetry-period).
constexpr std::int64_t kTelemetryPeriodUs = 100000;

loop::LoopOptions lockstep_options() {
  loop::LoopOptions o{};
  o.check_deadlines = false;
  o.sample_clock = true;  // the clock follows valid states only
  return o;
}

// Static storage: the loop (with its controller), the link's buffers, the messages.
Loop g_loop{lockstep_options()};
link::FrameDecoder<kMaxPacketBytes> g_decoder;
Loop::Sample g_sample{};
Loop::Command g_command{};
mpic_joint_state_t g_state_msg{};
mpic_controller_config_t g_config_msg{};
mpic_mode_command_t g_mode_msg{};
std::uint8_t g_payload[kMaxPacketBytes];
std::uint8_t g_datagram[kMaxPacketBytes];
std::uint8_t g_frame[link::frame_max_bytes(kMaxPacketBytes)];
std::uint32_t g_datagram_seq = 0;
std::int64_t g_command_seq = 0;
std::int64_t g_last_tick_us = 0;
bool g_have_telemetry_time = false;
std::int64_t g_next_telemetry_us = 0;
std::int64_t g_telemetry_seq = 0;
std::int64_t g_config_decode_failures = 0;
mpic_telemetry_t g_telemetry_msg{};

/// A part's duration [SysTick ticks]: minimum and maximum over the run.
struct Span {
  std::uint32_t min = 0xFFFFFFFFu;
  std::uint32_t max = 0;
  void note(std::uint32_t ticks) {
    min = ticks < min ? ticks : min;
    max = ticks > max ? ticks : max;
  }
};
Span g_decode, g_tick, g_encode, g_response;
std::uint32_t g_frame_end_ticks = 0;  ///< SysTick when the current frame's last byte was read

void report_timing() {
  bench::LineWriter w(board::semihosting::write0);
  w.str("pil");
  const auto span = [&w](const char* name, const Span& s) {
    const std::uint32_t k = board::systick::kInstructionsPerTick;
    w.str(" ").str(name).str(" ").dec(s.max == 0 ? 0 : s.min * k).str(" ").dec(s.max * k);
  };
  span("decode", g_decode);
  span("tick", g_tick);
  span("encode", g_encode);
  span("response", g_response);
  w.str(" stack ").dec(board::stack_used_bytes()).str(" ").dec(board::stack_size_bytes());
  w.end_line();
}

std::uint32_t g_first_out_ticks = 0;  ///< SysTick when the last command's frame went to the UART

/// Frame and send an encoded message of n bytes on channel (timed: note when its first byte
/// is handed to the UART, in g_first_out_ticks).
void send(const char* channel, std::size_t n, bool timed = false) {
  const std::size_t m = link::encode_lcm_packet(g_datagram_seq++, channel, g_payload, n, g_datagram, sizeof g_datagram);
  const std::size_t f = m > 0 ? link::encode_frame<kMaxPacketBytes>(g_datagram, m, g_frame, sizeof g_frame) : 0;
  if (timed) g_first_out_ticks = board::systick::now();
  if (f > 0) board::uart::write(g_frame, f);
}

void send_ack(const loop::ConfigAck& a) {
  mpic_config_ack_t ack{};
  ack.utime = g_last_tick_us;
  ack.config_seq = a.config_seq;
  ack.accepted = a.accepted ? 1 : 0;
  ack.error = a.error;
  ack.error_name = const_cast<char*>(a.error_name);  // encode only reads it
  ack.detail = const_cast<char*>("");
  const int n = mpic_config_ack_t_encode(g_payload, 0, sizeof g_payload, &ack);
  if (n > 0) send(kChannelConfigAck, static_cast<std::size_t>(n));
}

/// The host node's maybe_telemetry(): the first tick sets the schedule, then one every period.
void maybe_telemetry(std::int64_t now_us) {
  if (!g_have_telemetry_time) {
    g_have_telemetry_time = true;
    g_next_telemetry_us = now_us + kTelemetryPeriodUs;
    return;
  }
  if (now_us < g_next_telemetry_us) return;
  g_next_telemetry_us = now_us + kTelemetryPeriodUs;
  const loop::TelemetryHeader h{now_us, ++g_telemetry_seq, g_loop.mode(), g_loop.faults(), g_loop.config_seq(),
                                g_config_decode_failures};
  g_telemetry_msg = mpic_telemetry_t{};
  loop::telemetry_to_fields(h, g_loop.counters(), g_loop.take_window(), g_telemetry_msg);
  const int n = mpic_telemetry_t_encode(g_payload, 0, sizeof g_payload, &g_telemetry_msg);
  if (n > 0) send(kChannelTelemetry, static_cast<std::size_t>(n));
  report_timing();
}

/// The receive -> tick -> send path of a state (a root of the image's integer-only check,
/// tests/python/test_pil.py: no soft-float helper reachable). True if the loop ticked.
[[gnu::noinline]] bool on_state(const std::uint8_t* p, std::size_t n) {
  const int len = static_cast<int>(n);
  if (mpic_joint_state_t_decode(p, 0, len, &g_state_msg) != len) {
    g_loop.count_decode_failure();  // no command; the timeout logic sees no valid state
    return false;
  }
  const loop::WireSample w = loop::wire_from_fields(g_state_msg);
  loop::to_raw_sample(w, g_sample);
  const std::uint32_t t0 = board::systick::now();
  g_decode.note(board::systick::elapsed_ticks(g_frame_end_ticks, t0));
  const loop::Outcome o = g_loop.tick(g_state_msg.utime, &g_sample, g_command);
  const std::uint32_t ticks = board::systick::elapsed_ticks(t0, board::systick::now());
  g_tick.note(ticks);
  const std::int64_t compute_ns = static_cast<std::int64_t>(ticks) * board::systick::kNanosecondsPerTick;
  g_loop.note_compute_ns(compute_ns);
  g_last_tick_us = g_loop.clock_us();
  if (o == loop::Outcome::kNone) return true;
  double tau_Nm[loop::kMaxJoints] = {};
  for (int k = 0; k < kN; ++k) tau_Nm[k] = loop::to_double(g_command.tau_Nm(k));
  mpic_torque_command_t m{};
  loop::command_to_fields(g_last_tick_us, ++g_command_seq, g_command.state_seq, kN, tau_Nm, g_command.status,
                          g_command.faults, compute_ns, m);
  const std::uint32_t t_encode = board::systick::now();
  const int len_out = mpic_torque_command_t_encode(g_payload, 0, sizeof g_payload, &m);
  if (len_out > 0) send(kChannelCommand, static_cast<std::size_t>(len_out), true);
  g_encode.note(board::systick::elapsed_ticks(t_encode, g_first_out_ticks));
  g_response.note(board::systick::elapsed_ticks(g_frame_end_ticks, g_first_out_ticks));
  return true;
}

void on_config(const std::uint8_t* p, std::size_t n) {
  const int len = static_cast<int>(n);
  if (mpic_controller_config_t_decode(p, 0, len, &g_config_msg) != len) {
    ++g_config_decode_failures;
    send_ack(loop::ConfigAck{0, false, loop::kConfigErrorDecode, loop::config_ack_error_name(loop::kConfigErrorDecode), {}});
    return;
  }
  send_ack(g_loop.configure(loop::request_from_fields(g_config_msg)));
}

void on_mode(const std::uint8_t* p, std::size_t n) {
  const int len = static_cast<int>(n);
  if (mpic_mode_command_t_decode(p, 0, len, &g_mode_msg) != len) return;
  g_loop.request_mode(loop::mode_from_fields(g_mode_msg));
}

/// One received byte: the datagram of the frame it completes, or null (the other root of the
/// integer-only check).
link::LcmPacketView g_packet{};

[[gnu::noinline]] const link::LcmPacketView* receive_byte(std::uint8_t byte) {
  link::LcmPacketView& v = g_packet;
  g_frame_end_ticks = board::systick::now();  // (the frame's last byte if it ends one)
  if (g_decoder.push(byte) != link::FrameEvent::kPacket) return nullptr;
  if (link::decode_lcm_packet(g_decoder.packet(), g_decoder.size(), v) != link::LcmPacketStatus::kOk) return nullptr;
  return v.channel_bytes <= kMaxChannelBytes ? &v : nullptr;
}

void dispatch(const link::LcmPacketView& v) {
  if (std::strcmp(v.channel, kChannelState) == 0) {
    // Telemetry after the command has gone out, outside the state's path (soft double).
    if (on_state(v.payload, v.payload_bytes)) maybe_telemetry(g_last_tick_us);
  } else if (std::strcmp(v.channel, kChannelConfig) == 0) {
    on_config(v.payload, v.payload_bytes);
  } else if (std::strcmp(v.channel, kChannelMode) == 0) {
    on_mode(v.payload, v.payload_bytes);
  }
}

}  // namespace

int main() {
  board::systick::start();
  board::uart::init();
  for (;;) {
    std::uint8_t byte = 0;
    if (!board::uart::try_read(byte)) continue;
    if (const link::LcmPacketView* v = receive_byte(byte)) dispatch(*v);
  }
}
