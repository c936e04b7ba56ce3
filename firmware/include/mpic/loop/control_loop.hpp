// The control loop of the firmware: one fixed-order tick
//     read sample -> validate -> control step -> limits -> publish
// around control::Controller (controller.hpp), the same code on the target and in the host
// process (host_sim/firmware_node). It knows nothing of LCM or of any transport: a thin
// adapter turns messages into the plain structs below (RawSample, ConfigRequest,
// ModeRequest) and the LoopCommand back into a message. Documentation: docs/hil.md.
//
// Firmware discipline: no heap, sizes fixed at compile time, bounded loops, templated on the
// controller's scalar (float, double, fx::Fixed<F>). The tick is integer-only in the
// fixed-point build (times in int64 microseconds, values in the controller's Q formats); the
// configuration path (configure(), double, as Controller::configure) runs between ticks, and
// the window statistics are turned into means and deviations by the caller (WindowStats).
//
// Time: now_us is the loop's clock [us] (the target's timer; the host process passes
// CLOCK_MONOTONIC in real-time mode, and in lockstep mode the state's utime with
// LoopOptions::sample_clock, where the loop's clock follows only the utimes of samples that
// validate). Sample times (utime_us) are on the sender's clock; only differences of them are
// used (trajectory time, order), and the age of a sample is measured against the fastest
// sample seen (see Reject::kStale below). All time arithmetic is on bounded values
// (kClockLimitUs, kUtimeMaxUs): no signed overflow whatever the inputs.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "mpic/control/config.hpp"
#include "mpic/control/controller.hpp"
#include "mpic/control/types.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"
#include "mpic/loop/schedule.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace mpic::loop {

// ------------------------------------------------------------------ sizes and limits
/// Bound of the joint arrays of a sample (joint_state_t.MAX_JOINTS).
inline constexpr int kMaxJoints = model::kMaxJoints;
/// Bound of the virtual end-point arrays (joint_state_t.MAX_VIRTUAL).
inline constexpr int kMaxVirtual = control::kMaxVirtual;
/// (F_x [N], F_y [N], M_z [N m]) of a measured wrench, world frame.
inline constexpr int kWrenchDim = 3;

/// Documented input ranges: a sample with a value outside is rejected (rejected_range).
/// |q_k| <= 4 pi [rad] (two turns either way; the fixed format holds +-16 rad).
inline constexpr double kJointAngleMaxRad = 12.566370614359172;
/// |qd_k| <= 100 [rad/s] (the fixed rate format holds +-128 rad/s; the scenarios reach 23).
inline constexpr double kJointRateMaxRadps = 100.0;
/// |F| <= 100 [N | N m] per component, world wrench and task-axis force alike (the fixed
/// force format holds +-128; the scenarios apply 2 N).
inline constexpr double kForceMax = 100.0;
/// Radius below which the polar conversion divides by this instead [m] (as the controller).
inline constexpr double kPolarMinRadiusM = 1e-3;

/// Sample times and numbers: 0 <= utime_us <= 2^53 [us] (285 years; exact in a double) and
/// 1 <= seq <= 2^53; outside, the sample is rejected (kRange; seq <= 0: kOutOfOrder).
inline constexpr std::int64_t kUtimeMaxUs = std::int64_t{1} << 53;
inline constexpr std::int64_t kSeqMax = std::int64_t{1} << 53;
/// The loop's clock (now_us) is clamped to +-2^61 [us] (73,000 years), so that differences
/// of clock values and sample times never overflow int64.
inline constexpr std::int64_t kClockLimitUs = std::int64_t{1} << 61;

/// Loop settings ranges (config_ack_t.ERROR_LOOP_SETTINGS outside them). timeout_periods
/// has no default here: the configuration always carries it (the launcher sends 3).
inline constexpr std::int32_t kTimeoutPeriodsMin = 1;
inline constexpr std::int32_t kTimeoutPeriodsMax = 10000;
inline constexpr double kSafeDampingMaxNms = 100.0;  ///< safe_damping_Nms in [0, 100]
inline constexpr double kSafeTauMaxNm = 1000.0;      ///< safe_tau_max_Nm in (0, 1000]
/// Control rates the loop's microsecond clock supports [Hz] (period 1 s .. 10 us).
inline constexpr double kRateMinHz = 1.0;
inline constexpr double kRateMaxHz = 100000.0;
/// Trajectory time is held at this value beyond it [us]: the fixed time format holds
/// +-512 s, t + dt must fit too; trajectories are at rest long before (quintic tf < 500 s).
inline constexpr std::int64_t kTrajectoryTimeMaxUs = 500000000;

/// Version of the configuration layout (controller_config_t.VERSION).
inline constexpr std::int32_t kConfigVersion = 1;

// ------------------------------------------------------------------ inputs and outputs
/// Why a sample was rejected (kNone: accepted). kDecode is the adapter's (the message did
/// not decode); the tick finds the others, in this order of precedence.
enum class Reject : std::uint8_t {
  kNone = 0,
  kDecode,      ///< the message did not decode (adapter)
  kSize,        ///< num_joints / num_virtual differ from the configured arm (N, NV)
  kNotFinite,   ///< a NaN or Inf among the used values
  kRange,       ///< a value outside its documented range (kJointAngleMaxRad, ...)
  kDuplicate,   ///< seq == the last accepted seq
  kOutOfOrder,  ///< seq < the last accepted (or <= 0), utime before the last accepted, or
                ///< ahead of time: seq and utime not advancing together (+-timeout / 2)
  kStale,       ///< older than the timeout: its delay exceeds the fastest seen by it
};
inline constexpr int kRejectCount = 8;

/// Name of a rejection reason, for messages.
constexpr const char* reject_name(Reject r) {
  switch (r) {
    case Reject::kNone: return "none";
    case Reject::kDecode: return "decode";
    case Reject::kSize: return "size";
    case Reject::kNotFinite: return "not_finite";
    case Reject::kRange: return "range";
    case Reject::kDuplicate: return "duplicate";
    case Reject::kOutOfOrder: return "out_of_order";
    case Reject::kStale: return "stale";
  }
  return "unknown";
}

/// One sample of the arm as it arrives, in the controller's types (transport-neutral).
/// Arrays are at their bounds so that a sample of the wrong size can be represented.
/// Wrenches are in the world frame, acting on the arm.
template <typename Scalar>
struct RawSample {
  using Rate = typename model::ModelTypes<Scalar>::rate_type;
  using Force = typename control::ControlTypes<Scalar>::force_type;
  std::int64_t seq;                 ///< sample number, 1, 2, ... (0 is never sent)
  std::int64_t utime_us;            ///< time of the sample, sender's clock [us]
  std::int32_t num_joints;          ///< N of the sender
  std::int32_t num_virtual;         ///< NV of the sender
  Scalar q_rad[kMaxJoints];         ///< joint angles [rad]
  Rate qd_radps[kMaxJoints];        ///< joint velocities [rad/s]
  bool fe_valid;                    ///< false: no end-effector measurement (zero is used)
  Force fe[kWrenchDim];             ///< end-effector wrench (F_x [N], F_y [N], M_z [N m])
  bool fv_valid[kMaxVirtual];       ///< per virtual end-point
  Force fv[kMaxVirtual][kWrenchDim];  ///< virtual end-point wrenches, configuration order
  /// What the conversion into these types found (wire.hpp: kNotFinite or kRange, which the
  /// Q formats cannot carry); kNone for samples made in the controller's types directly.
  Reject boundary;
};

/// Loop settings of a configuration (controller_config_t's loop fields).
struct LoopSettings {
  std::int32_t timeout_periods;                  ///< no valid state this long -> safe mode
  double safe_damping_Nms[kMaxJoints];           ///< safe mode joint damping [N m s/rad]
  double safe_tau_max_Nm[kMaxJoints];            ///< safe mode torque bound [N m]
};

/// A configuration request (controller_config_t).
struct ConfigRequest {
  std::int64_t seq;          ///< configuration number, echoed by the ack
  std::int32_t version;      ///< must be kConfigVersion
  control::Config config;    ///< the controller's configuration
  LoopSettings loop;         ///< the loop's settings
};

/// Error codes of a ConfigAck beyond the controller's ConfigError 1..12 (config_ack_t).
enum LoopConfigError : std::int32_t {
  kConfigOk = 0,
  kConfigErrorVersion = 100,       ///< version != kConfigVersion
  kConfigErrorLoopSettings = 101,  ///< timeout / safe-mode settings or rate out of range
  kConfigErrorDecode = 102,        ///< the message did not decode (adapter)
};

/// The answer to a ConfigRequest (config_ack_t).
struct ConfigAck {
  std::int64_t config_seq;  ///< seq of the request
  bool accepted;            ///< true: in force from the next tick
  std::int32_t error;       ///< 0, ConfigError 1..12, or LoopConfigError 100+
  const char* error_name;   ///< e.g. "not_positive_definite" (static storage)
};

/// Name of an ack's error code.
constexpr const char* config_ack_error_name(std::int32_t e) {
  switch (e) {
    case kConfigErrorVersion: return "version";
    case kConfigErrorLoopSettings: return "loop_settings";
    case kConfigErrorDecode: return "decode";
    default: return control::config_error_name(static_cast<control::ConfigError>(e));
  }
}

/// Operator requests (mode_command_t).
enum ModeRequestKind : std::int32_t {
  kRequestRearm = 1,     ///< leave safe mode (needs a fresh valid sample)
  kRequestSafeMode = 2,  ///< enter safe mode now
};
struct ModeRequest {
  std::int64_t seq;
  std::int32_t request;  ///< ModeRequestKind; anything else is ignored (and counted)
};

/// Fault bits of a LoopCommand (torque_command_t.FAULT_*).
enum FaultBit : std::uint32_t {
  kFaultSafeMode = 1u << 0,       ///< latched: safe mode (joint damping, bounded torque)
  kFaultStateTimeout = 1u << 1,   ///< latched: no valid state within the timeout
  kFaultStateRejected = 1u << 2,  ///< the last state received was rejected
  kFaultOverrun = 1u << 3,        ///< this tick started after its deadline
};

/// Mode of the loop (telemetry_t.MODE_*).
enum class Mode : std::int32_t { kUnconfigured = 0, kRun = 1, kSafe = 2 };

/// What a tick produced.
enum class Outcome : std::int32_t {
  kNone = 0,     ///< no command (no fresh valid sample, not in safe mode)
  kCommand = 1,  ///< a command answering the fresh valid sample (state_seq)
  kSafe = 2,     ///< a safe-mode command (state_seq of a fresh valid sample, else 0)
};

/// The loop's output of one tick.
template <typename Scalar, int N>
struct LoopCommand {
  using Torque = typename control::ControlTypes<Scalar>::torque_type;
  std::int64_t state_seq;       ///< seq of the sample answered, 0 if none
  linalg::Vec<Torque, N> tau_Nm;  ///< joint torques [N m]
  std::uint32_t status;         ///< control::StatusBit (torque_command_t.STATUS_*)
  std::uint32_t faults;         ///< FaultBit (torque_command_t.FAULT_*)
};

/// Counters since start (telemetry_t's).
struct LoopCounters {
  std::int64_t ticks;
  std::int64_t steps;                    ///< control steps run (Controller::step)
  std::int64_t commands;                 ///< commands produced (steps, zero-torque, safe)
  std::int64_t accepted;                 ///< samples accepted
  std::int64_t rejected[kRejectCount];   ///< samples rejected, by Reject (index)
  std::int64_t no_sample_ticks;          ///< ticks without a fresh sample
  std::int64_t timeouts;                 ///< entries into safe mode by state timeout
  std::int64_t safe_requests;            ///< entries into safe mode by request
  std::int64_t rearms;                   ///< safe mode left by a re-arm
  std::int64_t rearms_refused;           ///< re-arm requests that expired without a valid sample
  std::int64_t rearms_ignored;           ///< re-arm requests outside safe mode (no effect)
  std::int64_t mode_requests_unknown;    ///< mode requests of an unknown kind
  std::int64_t overruns;                 ///< ticks that started after their deadline
  std::int64_t saturated_steps;          ///< commands with kStatusSaturated
  std::int64_t torque_limit_steps;       ///< ... kStatusTorqueLimit
  std::int64_t slew_limit_steps;         ///< ... kStatusSlewLimit
  std::int64_t near_singular_steps;      ///< ... kStatusNearSingular
  std::int64_t configs_accepted;
  std::int64_t configs_rejected;
};

/// Raw sums of one statistics window (integers; the caller forms mean and deviation).
struct WindowStats {
  std::int64_t ticks;           ///< tick-to-tick intervals in the window
  std::int64_t period_sum_us;   ///< their sum [us]
  std::int64_t period_sq_sum_us2;  ///< sum of squares [us^2] (intervals clamped to 2^31 us;
                                   ///< the sums saturate at INT64_MAX)
  std::int64_t period_min_us;
  std::int64_t period_max_us;
  std::int64_t compute_count;   ///< compute times fed by the adapter
  std::int64_t compute_sum_ns;
  std::int64_t compute_max_ns;
  std::int64_t steps;           ///< commands in the window
};

/// Options of a loop.
struct LoopOptions {
  /// Count ticks that start after their deadline as overruns (real-time operation). Off for
  /// event-driven operation (lockstep), where ticks come with the samples.
  bool check_deadlines = true;
  /// Lockstep: now_us is the fresh sample's utime, and the loop's clock becomes
  /// max(previous clock, now_us) only if that sample validates; otherwise (rejected, or no
  /// sample) it stays. Deadlines are not checked (ticks come with the samples).
  bool sample_clock = false;
};

namespace detail {

template <typename T>
constexpr T konst(double x) {
  return control::detail::konst<T>(x);
}

template <typename T>
bool finite(T x) {
  if constexpr (std::is_floating_point_v<T>) {
    return std::isfinite(x);
  } else {
    (void)x;
    return true;
  }
}

/// a + b, saturating at INT64_MAX (a, b >= 0).
inline std::int64_t add_saturating(std::int64_t a, std::int64_t b) {
  return a > INT64_MAX - b ? INT64_MAX : a + b;
}

/// x clamped to [-kClockLimitUs, kClockLimitUs].
inline std::int64_t clamp_clock(std::int64_t x) {
  return x < -kClockLimitUs ? -kClockLimitUs : (x > kClockLimitUs ? kClockLimitUs : x);
}

/// |x| <= limit (false for NaN).
template <typename T>
bool within(T x, T limit) {
  return !(x > limit) && !(x < -limit) && finite(x);
}

/// Trajectory time [s] of a non-negative microsecond count, in the controller's time type.
/// Fixed<F>: round(dt_us 2^F / 10^6) by one 64-bit multiply: dt_us < 2^29 (clamped to
/// kTrajectoryTimeMaxUs), K = round(2^(F+32) / 10^6) < 2^33 for F <= 20, the product < 2^62.
template <typename Time>
Time trajectory_time(std::int64_t dt_us) {
  const std::int64_t us = dt_us < 0 ? 0 : (dt_us > kTrajectoryTimeMaxUs ? kTrajectoryTimeMaxUs : dt_us);
  if constexpr (std::is_floating_point_v<Time>) {
    // Whole seconds and the rest separately (float: no 2^24 limit on the microsecond count).
    const std::int64_t whole_s = us / 1000000;
    const std::int64_t rest_us = us - whole_s * 1000000;
    return static_cast<Time>(whole_s) + static_cast<Time>(rest_us) * static_cast<Time>(1e-6);
  } else {
    static_assert(Time::kFracBits <= 20, "time format finer than Q20: K would exceed 2^33");
    constexpr std::uint64_t kScale =
        static_cast<std::uint64_t>((static_cast<double>(std::uint64_t{1} << (Time::kFracBits + 16)) *
                                    static_cast<double>(std::uint64_t{1} << 16)) / 1e6 + 0.5);
    const std::uint64_t raw = (static_cast<std::uint64_t>(us) * kScale + (std::uint64_t{1} << 31)) >> 32;
    return Time::from_raw(static_cast<std::int64_t>(raw));
  }
}

}  // namespace detail

// ------------------------------------------------------------------ the loop
template <typename Scalar, int N, int NV>
class ControlLoop {
 public:
  using Ctl = control::Controller<Scalar, N, NV>;
  using Sample = RawSample<Scalar>;
  using Command = LoopCommand<Scalar, N>;
  using Rate = typename Ctl::Rate;
  using Force = typename Ctl::Force;
  using Torque = typename Ctl::Torque;
  using Time = typename Ctl::Time;
  using TaskForce = typename control::ControlTypes<Scalar>::task_force_type;
  using Damping = typename control::ControlTypes<Scalar>::damping_type;
  using Unit = typename model::Math<Scalar>::unit_type;
  using InvLength = typename model::ModelTypes<Scalar>::inv_length_type;

  static constexpr int kJoints = N;
  static constexpr int kVirtual = NV;

  explicit ControlLoop(LoopOptions options = LoopOptions{}) : options_(options) {}

  // ---------------------------------------------------------------- configuration path
  /// Validate a configuration request (version, loop settings, then the controller's
  /// checks) and, if it is valid, make it the configuration of the next tick. A rejected
  /// request leaves the running configuration untouched. Not called during a tick.
  ConfigAck configure(const ConfigRequest& r) {
    ConfigAck ack{r.seq, false, kConfigOk, "ok"};
    bool reached_controller = false;
    const std::int32_t e = check_and_prepare(r, scratch_, reached_controller);
    if (e == kConfigOk) {
      pending_ = scratch_;
      pending_valid_ = true;
      pending_seq_ = r.seq;
      pending_config_ = r.config;
      ack.accepted = true;
      ++counters_.configs_accepted;
    } else {
      ++counters_.configs_rejected;
      // Controller::configure converts into its pending slot before its range check fails:
      // if an accepted configuration is still pending there, put it back (it passed before).
      if (reached_controller && pending_valid_) (void)ctl_.configure(pending_config_);
    }
    config_rejected_ = e != kConfigOk;
    ack.error = e;
    ack.error_name = config_ack_error_name(e);
    return ack;
  }

  /// An operator request; takes effect at the next tick.
  void request_mode(const ModeRequest& m) {
    if (m.request == kRequestRearm) {
      rearm_requested_ = true;
    } else if (m.request == kRequestSafeMode) {
      safe_requested_ = true;
    } else {
      ++counters_.mode_requests_unknown;
    }
  }

  /// The compute time of the last tick, measured by the adapter [ns].
  void note_compute_ns(std::int64_t ns) {
    ns = ns < 0 ? 0 : ns;
    ++window_.compute_count;
    window_.compute_sum_ns = detail::add_saturating(window_.compute_sum_ns, ns);
    window_.compute_max_ns = ns > window_.compute_max_ns ? ns : window_.compute_max_ns;
  }

  // ---------------------------------------------------------------- the tick
  /// One tick at loop time now_us [us] with the fresh sample (or null if none arrived since
  /// the last tick). Fills `out` and says whether it is a command to publish.
  Outcome tick(std::int64_t now_in_us, const Sample* fresh, Command& out) {
    ++counters_.ticks;
    out.state_seq = 0;
    out.tau_Nm = linalg::Vec<Torque, N>::zero();
    out.status = 0;
    out.faults = 0;
    const bool sample_clock = options_.sample_clock;
    const bool deadlines = options_.check_deadlines && !sample_clock;
    std::int64_t now_us = detail::clamp_clock(now_in_us);

    // 0. Schedule (sample clock: after step 3, once the clock is known).
    bool overrun = false;
    if (!sample_clock) overrun = schedule(now_us, deadlines);

    // 1. A configuration accepted since the last tick takes effect now (the controller
    //    applies its own copy at its next step). Trajectory time restarts with it. The first
    //    one also drops the sample baselines of the unconfigured loop (their bounds need the
    //    timeout, so unconfigured samples were not checked against them).
    if (pending_valid_) {
      if (!active_valid_ && deadlines) next_release_us_ = now_us + pending_.period_us;
      if (!active_valid_) have_seq_ = have_delay_ = false;
      active_ = pending_;
      active_valid_ = true;
      pending_valid_ = false;
      config_seq_ = pending_seq_;
      started_ = false;
    }

    // 2. Requests: safe mode now. A re-arm in safe mode waits for a fresh valid sample for
    //    at most the timeout and forgets the seq / utime baseline (a restarted sender can be
    //    re-armed) but not the delay baseline (a delayed old state stays stale); outside safe
    //    mode a re-arm has no effect (counted).
    if (safe_requested_) {
      safe_requested_ = false;
      if (!safe_) ++counters_.safe_requests;
      safe_ = true;
      latched_ |= kFaultSafeMode;
    }
    bool rearm_starts = false;
    if (rearm_requested_) {
      rearm_requested_ = false;
      if (safe_) {
        rearm_pending_ = true;
        rearm_starts = true;
        have_seq_ = false;
      } else {
        ++counters_.rearms_ignored;
      }
    }

    // 3. Read and validate the sample (sample clock: at max(clock, its utime); the clock
    //    moves there only if it validates).
    const std::int64_t prev_valid_us = last_valid_us_;  // before this tick's sample
    const bool was_armed = armed_;
    bool valid = false;
    if (sample_clock && have_tick_ && now_us < last_tick_us_) now_us = last_tick_us_;
    if (fresh != nullptr) {
      const Reject why = validate(*fresh, now_us);
      valid = why == Reject::kNone;
      counters_.rejected[static_cast<int>(why)] += valid ? 0 : 1;
      last_rejected_ = !valid;
    } else {
      ++counters_.no_sample_ticks;
    }
    if (sample_clock) {
      if (!valid) now_us = have_tick_ ? last_tick_us_ : 0;
      if (valid || have_tick_) overrun = schedule(now_us, false);
    }
    if (valid) accept(*fresh, now_us);
    if (rearm_starts) rearm_deadline_us_ = now_us + timeout_us();
    bool rearmed = false;
    if (rearm_pending_) {
      if (valid) {
        rearm_pending_ = false;
        rearmed = safe_;
        if (safe_) ++counters_.rearms;
        safe_ = false;
        latched_ = 0;
        ctl_.reset();  // no slew limit against the torque before safe mode
      } else if (now_us > rearm_deadline_us_) {
        rearm_pending_ = false;
        ++counters_.rearms_refused;
      }
    }

    // 4. Timeout: armed by the first valid sample of a configured loop. timeout_periods
    //    sample instants in a row without a valid sample -> safe mode: counted up to now if
    //    this tick has none, up to the period before if it has one (a valid sample arriving
    //    after a longer gap, as in lockstep where lost states make no tick, still trips it);
    //    half a period of tolerance for jitter. Not on the tick whose sample re-armed: the
    //    gap it ends is the safe mode's, already answered.
    const std::int64_t since_valid_us = now_us - prev_valid_us;
    const std::int64_t missed_us = since_valid_us - (valid ? active_.period_us : 0);
    if (was_armed && !safe_ && !rearmed &&
        missed_us >= active_.timeout_periods * active_.period_us - active_.period_us / 2) {
      safe_ = true;
      latched_ |= kFaultSafeMode | kFaultStateTimeout;
      ++counters_.timeouts;
    }

    out.faults = latched_ | (last_rejected_ ? std::uint32_t{kFaultStateRejected} : 0u) |
                 (overrun ? std::uint32_t{kFaultOverrun} : 0u);
    const std::uint32_t config_flag = config_rejected_ ? std::uint32_t{control::kStatusConfigRejected} : 0u;
    out.state_seq = valid ? fresh->seq : 0;

    // 5. Safe mode: tau = -d o qd (qd of the fresh valid sample, else the latest valid one),
    //    clipped to +-safe_tau_max; every tick publishes one.
    if (safe_) {
      out.status = config_flag | (active_valid_ ? 0u : std::uint32_t{control::kStatusNotConfigured});
      if (active_valid_) {
        using TOps = linalg::ScalarOps<Torque>;
        bool clipped = false;
        for (int k = 0; k < N; ++k) {
          const Torque t = -linalg::multiply<Torque>(active_.safe_damping[k], last_qd_[k]);
          const Torque lim = active_.safe_tau_max[k];
          const bool above = lim < t;
          const bool below = t < -lim;
          clipped |= above | below;
          out.tau_Nm(k) = TOps::select(above, lim, TOps::select(below, -lim, t));
        }
        out.status |= clipped ? std::uint32_t{control::kStatusTorqueLimit} : 0u;
      }
      count_command(out.status);
      return Outcome::kSafe;
    }
    if (!valid) return Outcome::kNone;

    // 6. Unconfigured: zero torque, said so.
    if (!active_valid_) {
      out.status = config_flag | control::kStatusNotConfigured;
      count_command(out.status);
      return Outcome::kCommand;
    }

    // 7. The control step (the controller applies its torque and slew limits last).
    typename Ctl::Command cmd{};
    ctl_.step(ctl_sample_, cmd);
    ++counters_.steps;
    out.tau_Nm = cmd.tau_Nm;
    out.status = (cmd.status & ~std::uint32_t{control::kStatusConfigRejected}) | config_flag;
    count_command(out.status);
    return Outcome::kCommand;
  }

  // ---------------------------------------------------------------- state
  const LoopCounters& counters() const { return counters_; }
  /// Count a message that did not decode (the adapter's rejection reason).
  void count_decode_failure() { ++counters_.rejected[static_cast<int>(Reject::kDecode)]; }
  /// The statistics window since the last call, and a new window.
  WindowStats take_window() {
    const WindowStats w = window_;
    window_ = WindowStats{};
    return w;
  }
  Mode mode() const { return safe_ ? Mode::kSafe : (active_valid_ ? Mode::kRun : Mode::kUnconfigured); }
  /// Latched faults (kFaultSafeMode, kFaultStateTimeout) and kFaultStateRejected.
  std::uint32_t faults() const { return latched_ | (last_rejected_ ? std::uint32_t{kFaultStateRejected} : 0u); }
  /// The loop's clock at the last tick [us] (with LoopOptions::sample_clock: the utime of
  /// the latest sample that validated, never moved by a rejected one).
  std::int64_t clock_us() const { return last_tick_us_; }
  /// seq of the configuration in force (0: none).
  std::int64_t config_seq() const { return active_valid_ ? config_seq_ : 0; }
  /// The control period of the configuration in force [us] (0: none).
  std::int64_t period_us() const { return active_valid_ ? active_.period_us : 0; }
  /// The controller sample of the last accepted sample (task-axis forces), for tests.
  const typename Ctl::Sample& last_controller_sample() const { return ctl_sample_; }

 private:
  struct PointGeo {
    model::LinkPoint<Scalar> point;
    bool polar;
    int dim;
    Scalar center_x_m, center_y_m;
  };
  struct Params {
    std::int64_t period_us;                     ///< control period [us]
    std::int64_t timeout_periods;
    Damping safe_damping[linalg::detail::extent(N)];
    Torque safe_tau_max[linalg::detail::extent(N)];
    model::ArmParams<Scalar, N> geometry;
    PointGeo points[linalg::detail::extent(NV + 1)];  ///< [v1, v2, e] as the controller
  };

  /// The state timeout of the configuration in force [us] (0 unconfigured: a re-arm there
  /// waits one tick).
  std::int64_t timeout_us() const { return active_valid_ ? active_.timeout_periods * active_.period_us : 0; }

  /// Step 0: tick-to-tick interval and deadline (the tick's slot ends one period after its
  /// release; a tick that starts later missed it: overrun, the schedule re-anchors).
  bool schedule(std::int64_t now_us, bool deadlines) {
    bool overrun = false;
    if (have_tick_) {
      note_interval(now_us - last_tick_us_);
      if (deadlines && active_valid_) {
        const Release r = next_release(next_release_us_, active_.period_us, now_us);
        overrun = r.missed;
        next_release_us_ = r.next;
      }
    } else {
      next_release_us_ = now_us + (active_valid_ ? active_.period_us : 0);
    }
    have_tick_ = true;
    last_tick_us_ = now_us;
    if (overrun) ++counters_.overruns;
    return overrun;
  }

  std::int32_t check_and_prepare(const ConfigRequest& r, Params& p, bool& reached_controller) {
    if (r.version != kConfigVersion) return kConfigErrorVersion;
    const LoopSettings& ls = r.loop;
    if (ls.timeout_periods < kTimeoutPeriodsMin || ls.timeout_periods > kTimeoutPeriodsMax)
      return kConfigErrorLoopSettings;
    for (int k = 0; k < N; ++k) {
      const double d = ls.safe_damping_Nms[k], t = ls.safe_tau_max_Nm[k];
      if (!(d >= 0.0 && d <= kSafeDampingMaxNms)) return kConfigErrorLoopSettings;
      if (!(t > 0.0 && t <= kSafeTauMaxNm)) return kConfigErrorLoopSettings;
    }
    const control::Config& c = r.config;
    const control::ConfigError ce = control::validate_config(c, N, NV);
    if (ce != control::ConfigError::kOk) return static_cast<std::int32_t>(ce);
    if (!(c.rate_hz >= kRateMinHz && c.rate_hz <= kRateMaxHz)) return kConfigErrorLoopSettings;
    bool ok = true;
    p.period_us = static_cast<std::int64_t>(std::llround(1e6 / c.rate_hz));
    p.timeout_periods = ls.timeout_periods;
    for (int k = 0; k < N; ++k) {
      ok &= control::convert(ls.safe_damping_Nms[k], p.safe_damping[k]);
      ok &= control::convert(ls.safe_tau_max_Nm[k], p.safe_tau_max[k]);
      ok &= control::convert(c.length_m[k], p.geometry.length_m[k]);
    }
    for (int j = 0; j <= NV; ++j) {
      const control::PointConfig& pc = j == NV ? c.end_effector : c.virtual_points[j];
      PointGeo& g = p.points[j];
      g.point.link = pc.link;
      ok &= control::convert(pc.s_m, g.point.s_m);
      g.polar = pc.coords == control::Coords::kPolar;
      g.dim = pc.dim;
      ok &= control::convert(pc.center_m[0], g.center_x_m);
      ok &= control::convert(pc.center_m[1], g.center_y_m);
    }
    if (!ok) return static_cast<std::int32_t>(control::ConfigError::kRange);
    reached_controller = true;
    const control::ConfigError e = ctl_.configure(c);  // the controller's own (range) checks
    return static_cast<std::int32_t>(e);
  }

  // ---------------------------------------------------------------- validation
  Reject validate(const Sample& s, std::int64_t now_us) {
    if (s.num_joints != N || s.num_virtual != NV) return Reject::kSize;
    if (s.boundary == Reject::kNotFinite) return Reject::kNotFinite;
    bool finite = true;
    for (int k = 0; k < N; ++k) finite &= detail::finite(s.q_rad[k]) && detail::finite(s.qd_radps[k]);
    for (int r = 0; r < kWrenchDim; ++r) {
      finite &= !s.fe_valid || detail::finite(s.fe[r]);
      for (int j = 0; j < NV; ++j) finite &= !s.fv_valid[j] || detail::finite(s.fv[j][r]);
    }
    if (!finite) return Reject::kNotFinite;
    if (s.boundary != Reject::kNone) return Reject::kRange;
    constexpr Scalar kQMax = detail::konst<Scalar>(kJointAngleMaxRad);
    constexpr Rate kQdMax = detail::konst<Rate>(kJointRateMaxRadps);
    constexpr Force kFMax = detail::konst<Force>(kForceMax);
    bool in_range = true;
    for (int k = 0; k < N; ++k)
      in_range &= detail::within(s.q_rad[k], kQMax) && detail::within(s.qd_radps[k], kQdMax);
    for (int r = 0; r < kWrenchDim; ++r) {
      in_range &= !s.fe_valid || detail::within(s.fe[r], kFMax);
      for (int j = 0; j < NV; ++j) in_range &= !s.fv_valid[j] || detail::within(s.fv[j][r], kFMax);
    }
    if (!in_range) return Reject::kRange;
    if (s.utime_us < 0 || s.utime_us > kUtimeMaxUs || s.seq > kSeqMax) return Reject::kRange;
    if (s.seq <= 0) return Reject::kOutOfOrder;
    // Time rules (docs/hil.md, "Sample times and numbers"). All operands are bounded: utime
    // and seq by 2^53, now by 2^61, the timeout by 10^10 us.
    const std::int64_t delay_us = now_us - s.utime_us;
    const std::int64_t timeout = timeout_us();
    const std::int64_t tolerance_us = timeout / 2;
    if (have_seq_) {
      if (s.seq == last_seq_) return Reject::kDuplicate;
      if (s.seq < last_seq_ || s.utime_us < last_utime_us_) return Reject::kOutOfOrder;
      if (active_valid_) {
        // Ahead of time: seq counts sample instants (seq k + 1 at utime k P), so seq and
        // utime advance together: |dutime - dseq P| <= T / 2, lost samples included. A
        // sample whose seq or utime alone jumped ahead is rejected before it can move the
        // baseline (dseq is compared by division first: dseq P could overflow).
        const std::int64_t dt_us = s.utime_us - last_utime_us_;
        const std::int64_t dseq = s.seq - last_seq_;
        const std::int64_t period = active_.period_us;
        if (dseq > (dt_us + tolerance_us) / period) return Reject::kOutOfOrder;
        if (dt_us - dseq * period > tolerance_us) return Reject::kOutOfOrder;
      }
    }
    // Age: the delay (now - utime) beyond the smallest delay seen; a sample that waited
    // longer than the timeout is no better than none. Kept across a re-arm.
    if (have_delay_ && active_valid_ && delay_us - min_delay_us_ > timeout) return Reject::kStale;
    // The controller's sample: joint values, and the wrenches in the task axes (built here,
    // copied into the controller's sample only when accepted).
    typename Ctl::Sample& cs = candidate_;
    cs = ctl_sample_;
    for (int k = 0; k < N; ++k) {
      cs.q_rad(k) = s.q_rad[k];
      cs.qd_radps(k) = s.qd_radps[k];
    }
    if (active_valid_) {
      bool fits = task_force(active_.points[NV], cs.q_rad, s.fe_valid, s.fe, cs.f_e);
      for (int j = 0; j < NV; ++j) fits &= task_force(active_.points[j], cs.q_rad, s.fv_valid[j], s.fv[j], cs.f_v[j]);
      if (!fits) return Reject::kRange;
    }
    return Reject::kNone;
  }

  /// World wrench -> the task axes of a point (zero if not valid). Cartesian: the first dim
  /// rows. Polar (phi [rad], r [m]) about c, d = p - c from the forward kinematics: by power
  /// equivalence J_polar^T F_polar = J_xy^T F_xy with J_phi = u_perp^T J_xy / r and
  /// J_r = u^T J_xy (polar_task.hpp), F_xy = F_phi u_perp / r + F_r u, hence
  ///   F_phi = d_x F_y - d_y F_x [N m],   F_r = (d_x F_x + d_y F_y) / r [N]
  /// (the moment M_z has no polar axis and is dropped, as for a Cartesian point of dim 2).
  /// False if a task-axis force (F_phi or F_r) leaves +-kForceMax.
  bool task_force(const PointGeo& g, const linalg::Vec<Scalar, N>& q, bool valid,
                  const Force (&w)[kWrenchDim], linalg::Vec<Force, control::kPointRows>& f) const {
    using FOps = linalg::ScalarOps<Force>;
    f = linalg::Vec<Force, control::kPointRows>::zero();
    if (!valid) return true;
    if (!g.polar) {
      for (int r = 0; r < control::kPointRows; ++r) f(r) = r < g.dim ? w[r] : FOps::zero();
      return true;
    }
    const auto pose = model::point_pose(active_.geometry, q, g.point);
    const Scalar dx_m = pose(model::kAxisX) - g.center_x_m;
    const Scalar dy_m = pose(model::kAxisY) - g.center_y_m;
    linalg::Dot<Scalar, Scalar> r_sq{};
    r_sq.mac(dx_m, dx_m);
    r_sq.mac(dy_m, dy_m);
    const Scalar r_m = r_sq.template sqrt_result<Scalar>();
    constexpr Scalar kMinR = detail::konst<Scalar>(kPolarMinRadiusM);
    const Scalar r_div_m = linalg::ScalarOps<Scalar>::select(r_m < kMinR, kMinR, r_m);
    linalg::Dot<Scalar, Force> f_phi{};
    f_phi.mac(dx_m, w[model::kAxisY]);
    f_phi.msub(dy_m, w[model::kAxisX]);
    const Unit ux = linalg::divide<Unit>(dx_m, r_div_m);
    const Unit uy = linalg::divide<Unit>(dy_m, r_div_m);
    linalg::Dot<Unit, Force> f_r{};
    f_r.mac(ux, w[model::kAxisX]);
    f_r.mac(uy, w[model::kAxisY]);
    // Both in the wide format (F_r reaches 100 sqrt(2) N with components of 100 N; the
    // force format would saturate it at 128 N).
    const TaskForce phi_wide = f_phi.template result<TaskForce>();
    const TaskForce r_wide = f_r.template result<TaskForce>();
    constexpr TaskForce kFMaxWide = detail::konst<TaskForce>(kForceMax);
    if (!detail::within(phi_wide, kFMaxWide) || !detail::within(r_wide, kFMaxWide)) return false;
    f(model::kPolarPhi) = f_phi.template result<Force>();
    f(model::kPolarR) = f_r.template result<Force>();
    return true;
  }

  void accept(const Sample& s, std::int64_t now_us) {
    ++counters_.accepted;
    ctl_sample_ = candidate_;
    const std::int64_t delay = now_us - s.utime_us;
    min_delay_us_ = (!have_delay_ || delay < min_delay_us_) ? delay : min_delay_us_;
    have_delay_ = true;
    have_seq_ = true;
    last_seq_ = s.seq;
    last_utime_us_ = s.utime_us;
    last_valid_us_ = now_us;
    for (int k = 0; k < N; ++k) last_qd_[k] = s.qd_radps[k];
    if (active_valid_) {
      armed_ = true;
      if (!started_) {
        started_ = true;
        t0_utime_us_ = s.utime_us;
      }
      ctl_sample_.t_s = detail::trajectory_time<Time>(s.utime_us - t0_utime_us_);
    }
  }

  void note_interval(std::int64_t interval_us) {
    constexpr std::int64_t kClamp = std::int64_t{1} << 31;
    const std::int64_t v = interval_us < 0 ? 0 : (interval_us > kClamp ? kClamp : interval_us);
    const bool first = window_.ticks == 0;
    ++window_.ticks;
    window_.period_sum_us = detail::add_saturating(window_.period_sum_us, v);
    window_.period_sq_sum_us2 = detail::add_saturating(window_.period_sq_sum_us2, v * v);
    window_.period_min_us = (first || v < window_.period_min_us) ? v : window_.period_min_us;
    window_.period_max_us = (first || v > window_.period_max_us) ? v : window_.period_max_us;
  }

  void count_command(std::uint32_t status) {
    ++counters_.commands;
    ++window_.steps;
    counters_.saturated_steps += (status & control::kStatusSaturated) ? 1 : 0;
    counters_.torque_limit_steps += (status & control::kStatusTorqueLimit) ? 1 : 0;
    counters_.slew_limit_steps += (status & control::kStatusSlewLimit) ? 1 : 0;
    counters_.near_singular_steps += (status & control::kStatusNearSingular) ? 1 : 0;
  }

  LoopOptions options_;
  Ctl ctl_{};
  Params active_{}, pending_{}, scratch_{};
  control::Config pending_config_{};  ///< the accepted configuration not yet in force
  bool active_valid_ = false, pending_valid_ = false;
  std::int64_t config_seq_ = 0, pending_seq_ = 0;
  bool config_rejected_ = false;
  typename Ctl::Sample ctl_sample_{};
  typename Ctl::Sample candidate_{};  ///< validate()'s sample, copied on accept
  // Sample history: the seq / utime baseline (dropped by a re-arm) and the delay baseline.
  bool have_seq_ = false, have_delay_ = false;
  std::int64_t last_seq_ = 0, last_utime_us_ = 0, min_delay_us_ = 0;
  bool last_rejected_ = false;
  Rate last_qd_[linalg::detail::extent(N)]{};
  // Trajectory time and timeout.
  bool started_ = false, armed_ = false;
  std::int64_t t0_utime_us_ = 0, last_valid_us_ = 0;
  // Safe mode and requests.
  bool safe_ = false, safe_requested_ = false, rearm_requested_ = false, rearm_pending_ = false;
  std::int64_t rearm_deadline_us_ = 0;
  std::uint32_t latched_ = 0;
  // Schedule and statistics.
  bool have_tick_ = false;
  std::int64_t last_tick_us_ = 0, next_release_us_ = 0;
  LoopCounters counters_{};
  WindowStats window_{};
};

}  // namespace mpic::loop
