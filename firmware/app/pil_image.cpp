// The processor-in-the-loop image (docs/link.md, "The image"): the control loop of the
// firmware's host process (host_sim/firmware_node) on the board, one shape (MPIC_PIL_JOINTS,
// MPIC_PIL_VIRTUAL) per image, in the fixed-point build, everything in static storage. It speaks
// LCM over UART0 in the serial link's frames (mpic/link/); a host bridge (mpic_serial_bridge)
// makes it one more LCM peer, so that mpic_plant runs unchanged.
//
// Two modes, chosen at start-up by the semihosting command line (a standalone image, built
// without semihosting for a board without a debugger, has the build's MPIC_PIL_REALTIME):
//   lockstep (default)  the tick runs on each state's arrival; the loop's clock is the states'
//                       utime, no deadlines (the host node's --mode lockstep)
//   real time           (the word `realtime` on the command line) the tick runs at each release
//                       of TIMER0, at the period of the configuration in force (1 kHz before
//                       one), with the latest state that arrived since the last tick; the
//                       loop's clock is SysTick's, extended to int64 microseconds, and the loop
//                       checks its deadlines on it (the host node's --mode realtime)
// Between bytes and releases the core sleeps (WFI; the interrupts only wake it: PRIMASK).
//
//   MPIC_STATE   joint_state_t      -> (lockstep) tick -> torque_command_t on MPIC_COMMAND if
//                                      the tick answers; (real time) the next release's sample
//   MPIC_CONFIG  controller_config_t -> configure -> config_ack_t on MPIC_CONFIG_ACK
//   MPIC_MODE    mode_command_t      -> the operator's request
//   every kTelemetryPeriodUs of loop time, after a tick: telemetry_t on MPIC_TELEMETRY (its
//   means and deviation are formatted in soft double, after the command has gone out: not on
//   the state -> command path)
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
//   pil decode MIN MAX validate MIN MAX step MIN MAX limits MIN MAX tick MIN MAX
//       encode MIN MAX response MIN MAX release MIN MAX stack USED SIZE period US
// decode: from reading a state frame's last byte to the loop's sample (frame CRC and COBS,
// datagram, message, binary64 -> Q); tick: the loop's tick (gate, supervisor, step, limits),
// and of the ticks that ran the control step: validate, from the tick's start to the step
// (configuration, requests, sample gate, schedule, supervisor); step, the law
// (Controller::step_marked up to its limits); limits, the slew-rate and torque limits and the
// step's flags; encode: the command's message, datagram and frame; response: from the state
// frame's last byte to the command frame's first byte handed to the UART (real time: with the
// wait for the release); release (real time): from the timer's release to the tick's start.
// stack: the painted stack's high-water mark and its size [bytes]. period: the release period
// TIMER0 is programmed with, read back from its reload register [us] (0 while it is stopped:
// lockstep).
#include <cstdint>
#include <cstring>

#include "mpic/bench/report.hpp"
#include "mpic/board/semihosting.hpp"
#include "mpic/board/startup.hpp"
#include "mpic/board/systick.hpp"
#include "mpic/board/timer.hpp"
#include "mpic/board/uart.hpp"
#include "mpic/control/envelope_text.hpp"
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
#ifndef MPIC_PIL_REALTIME
#error "MPIC_PIL_REALTIME (the mode without a semihosting command line: 0 lockstep, 1 real time) must be defined by the build"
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

loop::LoopOptions realtime_options() {
  loop::LoopOptions o{};
  o.check_deadlines = true;  // the loop's clock is the board's: deadlines and overruns
  o.sample_clock = false;
  return o;
}

/// The word on the semihosting command line that selects the real-time mode.
constexpr const char* kRealtimeArgument = "realtime";
/// The release period before the first configuration (then the configuration's) [us].
constexpr std::uint32_t kDefaultPeriodUs = 1000;
constexpr std::size_t kCommandLineBytes = 64;
/// A rejecting ack's text (the envelope or range violation's, under 200 characters) [bytes].
constexpr std::size_t kAckDetailBytes = 200;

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
Span g_decode, g_validate, g_step, g_limits, g_tick, g_encode, g_response;

/// The tick's marks (ControlLoop::tick_marked, Controller::step_marked): SysTick before the
/// control step, before its limits and after it.
struct TickMarks {
  static inline std::uint32_t step_ticks = 0, limits_ticks = 0, done_ticks = 0;
  static inline bool stepped = false;
  static void before_step() { step_ticks = board::systick::now(); }
  static void before_limits() { limits_ticks = board::systick::now(); }
  static void after_step() {
    done_ticks = board::systick::now();
    stepped = true;
  }
};
std::uint32_t g_frame_end_ticks = 0;  ///< SysTick when the current frame's last byte was read
Span g_release;  ///< real time: from the timer's release to the tick's start

/// Real time: the loop's clock [us], SysTick's 24-bit count of 40-ns ticks extended in
/// software; read at least once per SysTick wrap (0.67 s), which every release (<= 10 ms in
/// the envelope) guarantees.
struct MicrosecondClock {
  std::uint32_t last_ticks = 0;  ///< SysTick at the last read
  std::uint32_t rest_ticks = 0;  ///< ticks not yet a whole microsecond
  std::int64_t us = 0;
  std::int64_t now() {
    const std::uint32_t t = board::systick::now();
    const std::uint32_t e = board::systick::elapsed_ticks(last_ticks, t) + rest_ticks;
    last_ticks = t;
    constexpr std::uint32_t kTicksPerUs = board::timer0::kTicksPerMicrosecond;
    us += static_cast<std::int64_t>(e / kTicksPerUs);  // UDIV: a 32-bit division
    rest_ticks = e % kTicksPerUs;
    return us;
  }
};

bool g_realtime = false;
MicrosecondClock g_clock;
bool g_fresh = false;                ///< real time: a state has arrived since the last tick
std::uint32_t g_timer_period_us = 0;  ///< real time: the release period in force

void report_timing() {
  if (!board::semihosting::kEnabled) return;  // a standalone image has no console
  bench::LineWriter w(board::semihosting::write0);
  w.str("pil");
  const auto span = [&w](const char* name, const Span& s) {
    const std::uint32_t k = board::systick::kInstructionsPerTick;
    w.str(" ").str(name).str(" ").dec(s.max == 0 ? 0 : s.min * k).str(" ").dec(s.max * k);
  };
  span("decode", g_decode);
  span("validate", g_validate);
  span("step", g_step);
  span("limits", g_limits);
  span("tick", g_tick);
  span("encode", g_encode);
  span("response", g_response);
  span("release", g_release);
  w.str(" stack ").dec(board::stack_used_bytes()).str(" ").dec(board::stack_size_bytes());
  const board::timer0::Registers& t = board::timer0::registers();
  const bool running = (t.ctrl & board::timer0::kCtrlEnable) != 0u;
  w.str(" period ").dec(running ? (t.reload + 1u) / board::timer0::kTicksPerMicrosecond : 0u);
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
  char detail[kAckDetailBytes];
  control::envelope_text(a.violation, detail, sizeof detail);  // the host node's text
  ack.detail = detail;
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

/// A state's message into g_sample; false (counted) if it does not decode.
bool decode_state(const std::uint8_t* p, std::size_t n) {
  const int len = static_cast<int>(n);
  if (mpic_joint_state_t_decode(p, 0, len, &g_state_msg) != len) {
    g_loop.count_decode_failure();  // no command; the timeout logic sees no valid state
    return false;
  }
  const loop::WireSample w = loop::wire_from_fields(g_state_msg);
  loop::to_raw_sample(w, g_sample);
  g_decode.note(board::systick::elapsed_ticks(g_frame_end_ticks, board::systick::now()));
  return true;
}

/// The loop's tick at now_us with the fresh sample (or none), and its command on the UART.
void tick_and_send(std::int64_t now_us, const Loop::Sample* fresh) {
  const std::uint32_t t0 = board::systick::now();
  TickMarks::stepped = false;
  const loop::Outcome o = g_loop.tick_marked<TickMarks>(now_us, fresh, g_command);
  const std::uint32_t ticks = board::systick::elapsed_ticks(t0, board::systick::now());
  g_tick.note(ticks);
  if (TickMarks::stepped) {
    g_validate.note(board::systick::elapsed_ticks(t0, TickMarks::step_ticks));
    g_step.note(board::systick::elapsed_ticks(TickMarks::step_ticks, TickMarks::limits_ticks));
    g_limits.note(board::systick::elapsed_ticks(TickMarks::limits_ticks, TickMarks::done_ticks));
  }
  const std::int64_t compute_ns = static_cast<std::int64_t>(ticks) * board::systick::kNanosecondsPerTick;
  g_loop.note_compute_ns(compute_ns);
  g_last_tick_us = g_loop.clock_us();
  if (o == loop::Outcome::kNone) return;
  double tau_Nm[loop::kMaxJoints] = {};
  for (int k = 0; k < kN; ++k) tau_Nm[k] = loop::to_double(g_command.tau_Nm(k));
  mpic_torque_command_t m{};
  loop::command_to_fields(g_last_tick_us, ++g_command_seq, g_command.state_seq, kN, tau_Nm, g_command.status,
                          g_command.faults, compute_ns, m);
  const std::uint32_t t_encode = board::systick::now();
  const int len_out = mpic_torque_command_t_encode(g_payload, 0, sizeof g_payload, &m);
  if (len_out > 0) send(kChannelCommand, static_cast<std::size_t>(len_out), true);
  g_encode.note(board::systick::elapsed_ticks(t_encode, g_first_out_ticks));
  if (fresh != nullptr) g_response.note(board::systick::elapsed_ticks(g_frame_end_ticks, g_first_out_ticks));
}

/// The receive -> tick -> send path of a state (a root of the image's integer-only check,
/// tests/python/test_pil.py: no soft-float helper reachable). Lockstep: the tick at the state's
/// utime, true if the loop ticked. Real time: the state waits for the next release.
[[gnu::noinline]] bool on_state(const std::uint8_t* p, std::size_t n) {
  if (!decode_state(p, n)) return false;
  if (g_realtime) {
    g_fresh = true;
    return false;
  }
  tick_and_send(g_state_msg.utime, &g_sample);
  return true;
}

/// Real time: the tick of a release on the board's clock, with the state that arrived since
/// the last one, if any (the other root of the integer-only check with on_state and
/// receive_byte). The release period follows the configuration in force.
[[gnu::noinline]] void on_release() {
  const board::timer0::Registers& t = board::timer0::registers();
  // TIMER0 counts the 40-ns ticks of SysTick's clock down from its reload since the release.
  static_assert(board::timer0::kClockHz == board::systick::kProcessorClockHz, "one tick unit");
  g_release.note(t.reload - t.value);
  const std::int64_t now_us = g_clock.now();
  tick_and_send(now_us, g_fresh ? &g_sample : nullptr);
  g_fresh = false;
  const std::int64_t period_us = g_loop.period_us();
  if (period_us > 0 && period_us != static_cast<std::int64_t>(g_timer_period_us)) {
    g_timer_period_us = static_cast<std::uint32_t>(period_us);
    board::timer0::start_periodic(g_timer_period_us);
  }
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

/// The mode: real time if the semihosting command line has the word kRealtimeArgument;
/// without a command line (a standalone image) the build's MPIC_PIL_REALTIME.
bool realtime_requested() {
  char line[kCommandLineBytes];
  if (!board::semihosting::command_line(line, sizeof line)) return MPIC_PIL_REALTIME != 0;
  const std::size_t n = std::strlen(kRealtimeArgument);
  for (const char* p = line; *p != '\0'; ++p) {
    const bool starts = p == line || p[-1] == ' ';
    if (starts && std::strncmp(p, kRealtimeArgument, n) == 0 && (p[n] == '\0' || p[n] == ' ')) return true;
  }
  return false;
}

}  // namespace

int main() {
  board::systick::start();
  board::uart::init();
  g_realtime = realtime_requested();
  if (g_realtime) {
    g_loop.set_options(realtime_options());
    g_clock.last_ticks = board::systick::now();
    g_timer_period_us = kDefaultPeriodUs;
    board::timer0::start_periodic(g_timer_period_us);
  }
  for (;;) {
    // Real time: a release first, so that a stream of bytes cannot delay the tick.
    if (g_realtime && board::timer0::take_release()) {
      on_release();
      maybe_telemetry(g_last_tick_us);
      continue;
    }
    std::uint8_t byte = 0;
    if (!board::uart::try_read(byte)) {
      board::uart::wait();  // until a byte or a release
      continue;
    }
    if (const link::LcmPacketView* v = receive_byte(byte)) dispatch(*v);
  }
}
