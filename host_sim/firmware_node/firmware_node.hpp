// The firmware's host process: the control loop of the target (mpic/loop/control_loop.hpp)
// linked with an LCM transport adapter. The loop knows nothing of LCM; FirmwareNode decodes
// the messages (node_codec.hpp), feeds the loop (through loop_port.hpp) and publishes its
// answers and its telemetry. docs/hil.md describes the loop, its rules and the command line.
//
// Channels (lcmtypes/README.md): subscribes MPIC_STATE (joint_state_t), MPIC_CONFIG
// (controller_config_t), MPIC_MODE (mode_command_t); publishes MPIC_COMMAND
// (torque_command_t), MPIC_CONFIG_ACK (config_ack_t), MPIC_TELEMETRY (telemetry_t).
//
// Modes:
//   lockstep  the tick runs inside the MPIC_STATE handler, on sample time (now = the state's
//             utime, LoopOptions::sample_clock: the clock moves only with states that
//             validate): one command per accepted state; a rejected state gets none (it is
//             counted, and counts toward the timeout; in safe mode every state is answered by
//             a safe-mode command). All work happens in LCM handlers: no thread, no blocking,
//             so the plant may share the lcm::LCM (memq://) in the same thread.
//   realtime  run_realtime(): a periodic loop at rate_hz on an absolute CLOCK_MONOTONIC
//             schedule (clock_nanosleep TIMER_ABSTIME), LCM drained without blocking between
//             ticks; each tick uses the latest unconsumed state (older unconsumed ones are
//             counted as superseded), a tick without one counts toward the timeout, late
//             ticks are overruns. A configuration whose rate_hz differs from rate_hz is
//             rejected (ERROR_LOOP_SETTINGS).
//   triggered run_triggered(): the tick runs on each state's arrival, inside its handler, at
//             CLOCK_MONOTONIC time (as a receive interrupt or a robot's controller callback
//             would); a timer is the watchdog (mpic::loop::Watchdog): when no state has come a
//             period and a half after the last one, it ticks without one, then every period,
//             so the state timeout and safe mode happen whatever arrives. Deadlines are
//             checked against --rate as in realtime (a configuration of another rate_hz is
//             rejected); a decode failure never ticks.
//
// firmware_node.cpp holds the handlers, the tick and its publication and the telemetry's
// timing; process_loops.cpp the three process loops; command_line.hpp the command line.
#pragma once

#include <csignal>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "mpic/host/shapes.hpp"
#include "mpic/loop/schedule.hpp"

namespace lcm {
class LCM;
class ReceiveBuffer;
class Subscription;
}  // namespace lcm

namespace mpic::loop {
struct WireSample;
}  // namespace mpic::loop

namespace mpic::hil {

class LoopPort;

/// Channel names (lcmtypes/README.md).
inline constexpr const char* kChannelState = "MPIC_STATE";
inline constexpr const char* kChannelCommand = "MPIC_COMMAND";
inline constexpr const char* kChannelConfig = "MPIC_CONFIG";
inline constexpr const char* kChannelConfigAck = "MPIC_CONFIG_ACK";
inline constexpr const char* kChannelMode = "MPIC_MODE";
inline constexpr const char* kChannelTelemetry = "MPIC_TELEMETRY";

/// The loop's scalar: fixed (the firmware's Fixed<25>), float or double.
using NodeScalar = host::ScalarKind;
enum class NodeMode { kLockstep, kRealtime, kTriggered };

struct FirmwareNodeOptions {
  int joints = 6;                      ///< N, 2..6 (must match the configuration and states)
  int virtual_points = 1;              ///< NV, 0..2
  NodeScalar scalar = NodeScalar::kFixed;  ///< every shape in each scalar
  NodeMode mode = NodeMode::kLockstep;
  double rate_hz = 1000.0;             ///< realtime, triggered: the loop's rate [Hz]; a
                                       ///< configuration of another rate_hz is rejected
                                       ///< (ERROR_LOOP_SETTINGS)
  double telemetry_period_s = 0.1;     ///< telemetry every this much loop time [s]
};

/// Counters of the adapter itself (the loop's are in telemetry_t).
struct NodeCounters {
  std::int64_t states_received;
  std::int64_t states_superseded;   ///< realtime: a newer state arrived before the tick
  std::int64_t watchdog_ticks;      ///< triggered: ticks of the watchdog (no state in time)
  std::int64_t commands_published;
  std::int64_t configs_received;
  std::int64_t config_decode_failures;
  std::int64_t configs_rate_mismatch;  ///< realtime: rate_hz != --rate (rejected)
  std::int64_t modes_received;
  std::int64_t mode_decode_failures;
  std::int64_t telemetry_published;
};

class FirmwareNode {
 public:
  /// The clock that times each tick's computation [ns] (torque_command_t.compute_ns,
  /// telemetry_t.compute_*_ns).
  using ComputeClock = std::function<std::int64_t()>;

  /// Subscribes to MPIC_STATE, MPIC_CONFIG and MPIC_MODE on `lcm` (which must outlive the
  /// node). Throws std::invalid_argument if (scalar, joints, virtual_points) is not built or
  /// the rate is not in 1 Hz .. 100 kHz. compute_clock: steady_clock unless a test gives one.
  FirmwareNode(lcm::LCM& lcm, const FirmwareNodeOptions& options);
  FirmwareNode(lcm::LCM& lcm, const FirmwareNodeOptions& options, ComputeClock compute_clock);
  ~FirmwareNode();
  FirmwareNode(const FirmwareNode&) = delete;
  FirmwareNode& operator=(const FirmwareNode&) = delete;

  /// Real-time mode: ticks at rate_hz until *stop becomes non-zero, max_idle_s [s] pass
  /// without any message (0: no limit), or max_ticks ticks ran (0: no limit); then publishes
  /// a final telemetry_t. Returns the number of ticks run.
  std::int64_t run_realtime(const volatile std::sig_atomic_t* stop, double max_idle_s,
                            std::int64_t max_ticks = 0);

  /// Triggered mode: handles LCM messages, ticking on each state and on the watchdog, until
  /// *stop becomes non-zero, max_idle_s [s] pass without any message (0: no limit), or
  /// max_ticks ticks ran (0: no limit); then publishes a final telemetry_t. Returns the
  /// number of ticks run (states and watchdog).
  std::int64_t run_triggered(const volatile std::sig_atomic_t* stop, double max_idle_s,
                             std::int64_t max_ticks = 0);

  /// Lockstep mode as a process: handles LCM messages (waiting at most 100 ms at a time) until
  /// *stop or max_idle_s without any message; then publishes a final telemetry_t.
  /// spin: poll without sleeping (sched_yield between polls) instead of blocking.
  void run_lockstep(const volatile std::sig_atomic_t* stop, double max_idle_s, bool spin = false);

  /// Publish a telemetry_t now (the window since the last one) at loop time now_us [us].
  void publish_telemetry(std::int64_t now_us);
  /// Publish a telemetry_t at the time of the last tick (for the end of a run).
  void publish_final_telemetry();

  const NodeCounters& counters() const { return counters_; }
  const FirmwareNodeOptions& options() const { return options_; }
  /// Seconds of steady clock since the last message of any of the three channels.
  double idle_seconds() const;

 private:
  void on_state(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_config(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_mode(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void tick_and_publish(std::int64_t now_us, const loop::WireSample* fresh);
  /// Realtime: a tick on the latest unconsumed state (none: a tick without a state), which
  /// is consumed.
  void tick_pending(std::int64_t now_us);
  /// Triggered: a tick now (CLOCK_MONOTONIC) on a state (fresh), or the watchdog's (null).
  void tick_triggered(const loop::WireSample* fresh);
  void maybe_telemetry(std::int64_t now_us);
  void note_message();
  void drain();

  lcm::LCM& lcm_;
  lcm::Subscription* subscriptions_[3] = {nullptr, nullptr, nullptr};
  FirmwareNodeOptions options_;
  std::unique_ptr<LoopPort> port_;
  struct Pending;                   // the latest unconsumed state (realtime)
  std::unique_ptr<Pending> pending_;
  NodeCounters counters_{};
  std::int64_t command_seq_ = 0;
  std::int64_t telemetry_seq_ = 0;
  std::int64_t last_tick_us_ = 0;
  bool have_telemetry_time_ = false;
  std::int64_t next_telemetry_us_ = 0;
  std::int64_t last_message_ns_ = 0;  ///< steady clock [ns]
  loop::Watchdog watchdog_;           ///< triggered: the watchdog [ns of steady clock]
  std::int64_t triggered_ticks_ = 0;  ///< triggered: ticks run (states and watchdog)
};

}  // namespace mpic::hil
