// The plant simulator's LCM node: the host side of a HIL run.
//
// On a caller-provided lcm::LCM (udpm:// in a private namespace, or memq:// shared with the
// firmware node in one process): sends the controller configuration and waits for its answer,
// then publishes joint_state_t on MPIC_STATE once per control period and applies the
// torque_command_t of MPIC_COMMAND (zero-order hold):
//   * lockstep: state k, then lcm.handleTimeout() until the command answering it arrives
//     (single-threaded: with memq:// the firmware node answers inside those calls);
//   * realtime: wall clock, absolute schedule (clock_nanosleep TIMER_ABSTIME, CLOCK_MONOTONIC);
//     the latest command received by the end of a period is held over it.
// Records the true trajectory (CSV) and, optionally, an LCM log of every channel it sees.
#pragma once

#include "plant_sim.hpp"
#include "run_spec.hpp"

#include <lcm/lcm-cpp.hpp>

#include "mpic/config_ack_t.hpp"
#include "mpic/torque_command_t.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace mpic::plant {

// Channels (lcmtypes/README.md).
inline constexpr const char* kChannelState = "MPIC_STATE";
inline constexpr const char* kChannelCommand = "MPIC_COMMAND";
inline constexpr const char* kChannelConfig = "MPIC_CONFIG";
inline constexpr const char* kChannelConfigAck = "MPIC_CONFIG_ACK";
inline constexpr const char* kChannelMode = "MPIC_MODE";

// Exit codes of run() and of mpic_plant.
enum ExitCode : int {
  kExitOk = 0,
  kExitError = 1,           // a timeout, a bad command, an I/O error
  kExitSpec = 2,            // a bad run spec / command line
  kExitConfigRejected = 3,  // the firmware rejected the configuration
};

// One row of the trajectory: state k and the command held over [t_k, t_k+1).
struct StepRecord {
  double t_s = 0.0;        // t_k = k / rate [s]
  VecN q_rad, qd_radps;    // true state at t_k
  VecN tau_Nm;             // torque applied over [t_k, t_k+1) [N m]
  int32_t status = 0;      // torque_command_t.status of that command (0 if none yet)
  int32_t faults = 0;      // torque_command_t.faults
  int32_t compute_ns = 0;  // torque_command_t.compute_ns
  int64_t latency_ns = -1; // publish of state k -> receipt of its command, steady clock [ns];
                           // -1: no command answered state k
  int64_t command_seq = 0; // torque_command_t.seq held (0: none yet)
  bool fresh = false;      // a command answering state k was received in time
  int64_t wake_ns = -1;    // realtime: how late the plant woke at the release of period k,
                           // when it publishes state k (CLOCK_MONOTONIC) [ns]; -1: lockstep
  int64_t node_wake_ns = -1;  // realtime: publish of state k -> the start of the firmware's
                              // tick that answered it (the command's utime on the same clock,
                              // us resolution) [ns]; -1: none, or lockstep
};

struct RunStats {
  int64_t steps = 0;              // states published
  double wall_s = 0.0;            // wall time of the loop [s]
  double steps_per_s = 0.0;
  int64_t commands = 0;           // commands received
  int64_t commands_other = 0;     // received commands that did not answer the awaited state
  int64_t commands_bad = 0;       // did not decode, wrong num_joints or non-finite torque
                                  // (never applied)
  int64_t periods_without_fresh_command = 0;  // realtime, simulated: periods without a fresh command
  int64_t config_resends = 0;     // configurations sent again to a firmware that lost its own
  int64_t rearms_sent = 0;        // re-arm requests (rearm_at_start: safe mode at state 1)
  int64_t logged_events = 0;      // events written to the LCM log
  int64_t latency_p50_ns = -1, latency_p99_ns = -1, latency_max_ns = -1;  // of the answered states
  int32_t config_error = 0;       // config_ack_t.error of a rejected configuration
  std::string config_error_name;
};

class PlantNode {
 public:
  // The wall clock of the command round trips (latency_ns), the lockstep and handshake
  // timeouts and wall_s [ns]; steady_clock_ns unless a test gives its own. (The realtime
  // schedule runs on CLOCK_MONOTONIC itself.)
  using Clock = std::function<int64_t()>;
  static int64_t steady_clock_ns();

  // Subscribes to MPIC_COMMAND, MPIC_CONFIG_ACK and, if spec.log_path is set, ".*" (the log).
  // Throws SpecError if the configuration file cannot be read, does not decode or does not
  // match the arm; std::runtime_error if the log cannot be opened.
  PlantNode(lcm::LCM& lcm, const RunSpec& spec);
  PlantNode(lcm::LCM& lcm, const RunSpec& spec, Clock clock);
  ~PlantNode();
  PlantNode(const PlantNode&) = delete;
  PlantNode& operator=(const PlantNode&) = delete;

  // Configuration handshake (if spec.config_path), the loop of spec.mode, then the CSV.
  // Returns an ExitCode; on failure error() says why (also printed to stderr). Once per node.
  int run();

  const RunSpec& spec() const { return spec_; }
  const RunStats& stats() const { return stats_; }
  const std::vector<StepRecord>& records() const { return records_; }
  const std::string& error() const { return error_; }
  const PlantSim& sim() const { return sim_; }

  // Simulated periods: how far into its period the fresh command arrived, as a fraction
  // 0..1 of the period (the fault link's jitter); the torque before it is held until then.
  // Unset: every command applies from the period's start.
  using ArrivalFraction = std::function<double()>;
  void set_arrival_fraction(ArrivalFraction f) { arrival_fraction_ = std::move(f); }

  // The run's summary as JSON (keys in host_sim/README.md; exit_code = rc) to path; false on
  // an I/O error. Shared by mpic_plant --summary and the one-process mpic_hil.
  bool write_summary(const std::string& path, int rc) const;

  // Writes records in the CSV format of host_sim/README.md; false on an I/O error.
  static bool write_csv(const std::string& path, int n, const std::vector<StepRecord>& records);

 private:
  int fail(int code, const std::string& msg);
  int configure();
  int run_lockstep();
  int run_realtime();
  int run_simulated();
  // The period's record (the true state, the latest good command held over the period, or
  // zero torque before the first) and its count: a fresh command's round trip, or a period
  // without one.
  StepRecord close_period();
  // The recoveries of docs/hil.md ("Restarts"), at most once per period: a restarted firmware
  // answers "not configured" -> the configuration again; a firmware in safe mode by the state
  // timeout at this run's start (the command answering state 1) -> one re-arm request
  // (rearm_at_start).
  void send_recovery_requests();
  void publish_state(const Sample& s, int64_t seq, int64_t utime_us);
  bool command_ok(const mpic::torque_command_t& c);
  void finish_stats();
  void on_command_bytes(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_ack(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
              const mpic::config_ack_t* msg);
  void on_any(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  static void any_cb(const lcm::ReceiveBuffer* rbuf, const std::string& channel, PlantNode* self);
  static void command_cb(const lcm::ReceiveBuffer* rbuf, const std::string& channel, PlantNode* self);
  static void ack_cb(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                     const mpic::config_ack_t* msg, PlantNode* self);

  lcm::LCM& lcm_;
  RunSpec spec_;
  PlantSim sim_;
  Clock clock_;
  std::vector<uint8_t> config_bytes_;
  int64_t config_seq_ = 0;
  std::vector<lcm::Subscription*> subs_;
  std::unique_ptr<lcm::LogFile> log_;

  // Set by the handlers.
  int64_t awaited_seq_ = 0;        // seq of the state whose command is awaited
  int64_t publish_ns_ = 0;         // clock_ at its publication
  int64_t fresh_node_wake_ns_ = -1;  // realtime: the answering command's utime - publish_ns_
  bool have_fresh_ = false;        // the awaited command arrived
  int64_t fresh_latency_ns_ = -1;
  mpic::torque_command_t latest_{};  // the latest good command
  bool have_latest_ = false;
  bool ack_received_ = false;
  bool resend_config_ = false;     // commands said "not configured" after the ack
  int not_configured_run_ = 0;     // commands in a row that said so
  bool start_checked_ = false;     // the command answering state 1 was looked at
  bool rearm_due_ = false;         // it was in safe mode: a re-arm request is due
  int32_t start_faults_ = 0;       // its faults
  mpic::config_ack_t ack_{};

  bool ran_ = false;
  ArrivalFraction arrival_fraction_;
  std::array<double, kMaxJoints> drive_bound_Nm_;  // per joint: a command beyond it is bad
  RunStats stats_;
  std::vector<StepRecord> records_;
  std::vector<int64_t> latencies_ns_;
  std::string error_;
};

}  // namespace mpic::plant
