// The control loop's plain types: its inputs (a sample as it arrives, a configuration
// request, an operator request), its outputs (a command, an acknowledgement), its counters and
// window statistics, the documented input ranges, and the integer time helpers. Transport-
// neutral: a thin adapter (wire.hpp, the host's LCM codec) turns messages into these and
// back. Units: times in int64 microseconds [us], values in the controller's types.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "mpic/control/config.hpp"
#include "mpic/control/step_types.hpp"
#include "mpic/control/types.hpp"
#include "mpic/linalg/mat.hpp"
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
/// saturation_steps range: that many consecutive steps with kStatusSaturated -> safe mode
/// (kFaultSaturation). No default here either: the launcher sends kSaturationStepsDefault.
inline constexpr std::int32_t kSaturationStepsMin = 1;
inline constexpr std::int32_t kSaturationStepsMax = 10000;
inline constexpr std::int32_t kSaturationStepsDefault = 3;
/// The plausibility rule's settings (plausibility.hpp): an acceleration bound of 0 (off) or
/// in [1, 1e7] rad/s^2 and an angle tolerance in [0, 1] rad. No default here: the launcher
/// sends kPlausibleAccelDefaultRadps2 and kPlausibleAngleTolDefaultRad.
inline constexpr double kPlausibleAccelMinRadps2 = 1.0;
inline constexpr double kPlausibleAccelMaxRadps2 = 1e7;
inline constexpr double kPlausibleAngleTolMaxRad = 1.0;
/// 10^4 rad/s^2: 9 times the largest joint acceleration of the paper's scenarios (fig11's
/// swing, 1.1e3 rad/s^2); 1 mrad: an encoder of 2 pi / 1e-3 = 6,283 counts per turn or finer.
inline constexpr double kPlausibleAccelDefaultRadps2 = 1e4;
inline constexpr double kPlausibleAngleTolDefaultRad = 1e-3;
inline constexpr double kSafeDampingMaxNms = 100.0;  ///< safe_damping_Nms in [0, 100]
inline constexpr double kSafeTauMaxNm = 1000.0;      ///< safe_tau_max_Nm in (0, 1000]
/// Control rates the loop's microsecond clock supports [Hz] (period 1 s .. 10 us).
inline constexpr double kRateMinHz = 1.0;
inline constexpr double kRateMaxHz = 100000.0;
/// Trajectory time is held at this value beyond it [us]: the fixed time format holds
/// +-512 s, t + dt must fit too; trajectories are at rest long before (quintic tf < 500 s).
inline constexpr std::int64_t kTrajectoryTimeMaxUs = 500000000;

/// Version of the configuration layout (controller_config_t.VERSION).
inline constexpr std::int32_t kConfigVersion = 3;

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
  kImplausible, ///< its angles moved further than its velocities allow (plausibility.hpp)
};
inline constexpr int kRejectCount = 9;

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
    case Reject::kImplausible: return "implausible";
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
  std::int32_t saturation_steps;                 ///< this many saturated steps in a row -> safe mode
  double safe_damping_Nms[kMaxJoints];           ///< safe mode joint damping [N m s/rad]
  double safe_tau_max_Nm[kMaxJoints];            ///< safe mode torque bound [N m]
  double plausible_accel_radps2;                 ///< plausibility rule's a [rad/s^2], 0: off
  double plausible_angle_tol_rad;                ///< its angle tolerance [rad]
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
  std::int32_t error;       ///< 0, ConfigError 1..13, or LoopConfigError 100+
  const char* error_name;   ///< e.g. "not_positive_definite" (static storage)
  control::EnvelopeViolation violation;  ///< error kEnvelope or kRange: where (else param kNone)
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
  kFaultSaturation = 1u << 4,     ///< latched: saturation_steps consecutive saturated steps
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
  std::int64_t saturation_trips;         ///< entries into safe mode by saturation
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

/// a + b, saturating at INT64_MAX (a, b >= 0).
inline std::int64_t add_saturating(std::int64_t a, std::int64_t b) {
  return a > INT64_MAX - b ? INT64_MAX : a + b;
}

/// x clamped to [-kClockLimitUs, kClockLimitUs].
inline std::int64_t clamp_clock(std::int64_t x) {
  return x < -kClockLimitUs ? -kClockLimitUs : (x > kClockLimitUs ? kClockLimitUs : x);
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

}  // namespace mpic::loop
