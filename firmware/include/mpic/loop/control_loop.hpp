// The control loop of the firmware: one fixed-order tick around control::Controller, the
// same code on the target and in the host process (host_sim/firmware_node). It knows nothing
// of LCM or of any transport: a thin adapter turns messages into the plain structs of
// types.hpp (RawSample, ConfigRequest, ModeRequest) and the LoopCommand back into a message.
// Documentation: docs/hil.md.
//
// A tick, in order:
//   1. a configuration accepted since the last tick comes into force (the loop's settings
//      and the controller's parameters together; trajectory time restarts; the first one or
//      one in safe mode starts a new session: the sample gate's baselines are dropped)
//   2. operator requests (safe mode, re-arm)                            supervisor.hpp
//   3. the fresh sample, if any, through the sample gate                sample_gate.hpp
//   4. the schedule: interval, deadline, overrun                        schedule.hpp
//   5. the supervisor: re-arm, state timeout                            supervisor.hpp
//   6. the command: safe mode, nothing (no valid sample), zero torque (unconfigured), or
//      the control step with its limits (Controller::step); the step that completes a run of
//      saturation_steps saturated steps enters safe mode and publishes its command instead
//
// Firmware discipline: no heap, sizes fixed at compile time, bounded loops, templated on the
// controller's scalar (float, double, fx::Fixed<F>). The tick is integer-only in the
// fixed-point build (times in int64 microseconds, values in the controller's Q formats); the
// configuration path (configure(), double) runs between ticks, and the window statistics are
// turned into means and deviations by the caller (WindowStats).
//
// Time: now_us is the loop's clock [us] (the target's timer; the host process passes
// CLOCK_MONOTONIC in real-time mode, and in lockstep mode the state's utime with
// LoopOptions::sample_clock, where the loop's clock follows only the utimes of samples that
// pass the gate). Sample times (utime_us) are on the sender's clock; only differences of them
// are used. The clock is clamped to +-kClockLimitUs: no signed overflow whatever the inputs.
#pragma once

#include <cmath>
#include <cstdint>

#include "mpic/control/config.hpp"
#include "mpic/control/controller.hpp"
#include "mpic/control/staged.hpp"
#include "mpic/control/types.hpp"
#include "mpic/loop/plausibility.hpp"
#include "mpic/loop/sample_gate.hpp"
#include "mpic/loop/schedule.hpp"
#include "mpic/loop/supervisor.hpp"
#include "mpic/loop/types.hpp"

namespace mpic::loop {

/// The marks of ControlLoop::tick_marked (with those of Controller::step_marked). These do
/// nothing.
struct NoTickMarks : control::NoStepMarks {
  static void before_step() {}
  static void after_step() {}
};

template <typename Scalar, int N, int NV>
class ControlLoop {
 public:
  using Ctl = control::Controller<Scalar, N, NV>;
  using Sample = RawSample<Scalar>;
  using Command = LoopCommand<Scalar, N>;
  using Rate = control::Rate<Scalar>;
  using Force = control::Force<Scalar>;
  using Torque = control::Torque<Scalar>;
  using Time = control::Time<Scalar>;

  static constexpr int kJoints = N;
  static constexpr int kVirtual = NV;

  explicit ControlLoop(LoopOptions options = LoopOptions{}) : options_(options) {}

  /// The options, chosen before the first tick (a target that reads its mode at start-up, with
  /// the loop in static storage). Ignored once the loop has ticked.
  void set_options(LoopOptions options) {
    if (counters_.ticks == 0) options_ = options;
  }

  // ---------------------------------------------------------------- configuration path
  /// Validate a configuration request (version, loop settings, the controller's checks, the
  /// loop's rate range) and, if it is valid, make it the configuration of the next tick. A
  /// rejected request leaves the running configuration, and one accepted but not yet in
  /// force, untouched. Not called during a tick.
  ConfigAck configure(const ConfigRequest& r) {
    Settings settings{};
    typename Ctl::Params compiled{};  // on the stack: configure() runs between ticks
    std::int32_t e = check_loop_settings(r);
    control::EnvelopeViolation violation{};
    if (e == kConfigOk) e = static_cast<std::int32_t>(Ctl::validate(r.config, &violation));
    if (e == kConfigOk && !(r.config.rate_hz >= kRateMinHz && r.config.rate_hz <= kRateMaxHz))
      e = kConfigErrorLoopSettings;
    if (e == kConfigOk) e = compile_settings(r, settings);
    if (e == kConfigOk) e = static_cast<std::int32_t>(Ctl::compile(r.config, compiled, &violation));
    if (e == kConfigOk) {
      settings_.stage(settings);
      ctl_.stage(compiled);
      ++counters_.configs_accepted;
    } else {
      ++counters_.configs_rejected;
    }
    config_rejected_ = e != kConfigOk;
    return ConfigAck{r.seq, e == kConfigOk, e, config_ack_error_name(e), violation};
  }

  /// An operator request; takes effect at the next tick.
  void request_mode(const ModeRequest& m) { supervisor_.request(m, counters_); }

  /// The compute time of the last tick, measured by the adapter [ns].
  void note_compute_ns(std::int64_t ns) { schedule_.note_compute_ns(ns); }
  /// Count a message that did not decode (the adapter's rejection reason).
  void count_decode_failure() { ++counters_.rejected[static_cast<int>(Reject::kDecode)]; }

  // ---------------------------------------------------------------- the tick
  /// One tick at loop time now_in_us [us] with the fresh sample (or null if none arrived
  /// since the last tick). Fills `out` and says whether it is a command to publish.
  Outcome tick(std::int64_t now_in_us, const Sample* fresh, Command& out) {
    return tick_marked<NoTickMarks>(now_in_us, fresh, out);
  }

  /// The same, calling Marks::before_step() and Marks::after_step() around the control step
  /// (and, through it, Marks::before_limits()) when the tick runs one: a target's timer reads
  /// that split the tick into validation (1-5), law, limits and the rest (6).
  template <typename Marks>
  Outcome tick_marked(std::int64_t now_in_us, const Sample* fresh, Command& out) {
    ++counters_.ticks;
    out = Command{0, linalg::Vec<Torque, N>::zero(), 0u, 0u};
    const bool sample_clock = options_.sample_clock;
    const bool deadlines = options_.check_deadlines && !sample_clock;
    std::int64_t now_us = detail::clamp_clock(now_in_us);
    // The deadline of this tick is that of the configuration in force before it.
    const std::int64_t deadline_period_us = deadlines && configured() ? settings_.value().period_us : 0;

    // 1. Configuration.
    apply_configuration(now_us, deadlines);
    const bool configured_now = configured();
    const Settings& s = settings_.value();

    // 2. Requests.
    const bool rearm_started = supervisor_.take_requests(counters_);
    if (rearm_started) gate_.forget_order();

    // 3. The sample, at the tick's time (sample clock: max(clock, now), and the clock moves
    //    there only if the sample passes).
    if (sample_clock && schedule_.started() && now_us < schedule_.last_tick_us()) now_us = schedule_.last_tick_us();
    bool valid = false;
    if (fresh != nullptr) {
      const Reject why = gate_.check(*fresh, now_us, rules());
      valid = why == Reject::kNone;
      counters_.rejected[static_cast<int>(why)] += valid ? 0 : 1;
    } else {
      ++counters_.no_sample_ticks;
    }
    if (sample_clock && !valid) now_us = schedule_.started() ? schedule_.last_tick_us() : 0;

    // 4. Schedule (the sample clock starts with the first valid sample).
    bool overrun = false;
    if (!sample_clock || valid || schedule_.started()) overrun = schedule_.tick(now_us, deadline_period_us);
    counters_.overruns += overrun ? 1 : 0;
    if (valid) {
      gate_.accept(*fresh, now_us, configured_now);
      ++counters_.accepted;
    }

    // 5. Supervisor.
    if (supervisor_.after_sample(valid, now_us, configured_now, s.period_us, s.timeout_us, rearm_started,
                                 counters_))
      ctl_.reset();  // no slew limit against the torque before safe mode

    // 6. The command.
    out.faults = faults() | (overrun ? std::uint32_t{kFaultOverrun} : 0u);
    out.state_seq = valid ? fresh->seq : 0;
    if (supervisor_.safe()) return safe_command(out);
    if (!valid) return Outcome::kNone;
    if (!configured_now) {
      out.status = config_flag() | control::kStatusNotConfigured;
      count_command(out.status);
      return Outcome::kCommand;
    }
    typename Ctl::Command cmd{};
    Marks::before_step();
    ctl_.template step_marked<Marks>(gate_.sample(), cmd);
    Marks::after_step();
    ++counters_.steps;
    const bool saturated = (cmd.status & control::kStatusSaturated) != 0u;
    if (supervisor_.after_step(saturated, s.saturation_steps, counters_)) {
      out.faults |= supervisor_.latched();
      return safe_command(out, control::kStatusSaturated);
    }
    out.tau_Nm = cmd.tau_Nm;
    out.status = (cmd.status & ~std::uint32_t{control::kStatusConfigRejected}) | config_flag();
    count_command(out.status);
    return Outcome::kCommand;
  }

  // ---------------------------------------------------------------- state
  const LoopCounters& counters() const { return counters_; }
  /// The statistics window since the last call, and a new window.
  WindowStats take_window() { return schedule_.take_window(); }
  Mode mode() const { return supervisor_.safe() ? Mode::kSafe : (configured() ? Mode::kRun : Mode::kUnconfigured); }
  /// Latched faults (kFaultSafeMode, kFaultStateTimeout, kFaultSaturation) and
  /// kFaultStateRejected.
  std::uint32_t faults() const {
    return supervisor_.latched() | (gate_.last_rejected() ? std::uint32_t{kFaultStateRejected} : 0u);
  }
  /// The loop's clock at the last tick [us] (with LoopOptions::sample_clock: the utime of
  /// the latest sample that passed the gate, never moved by a rejected one).
  std::int64_t clock_us() const { return schedule_.last_tick_us(); }
  /// seq of the configuration in force (0: none).
  std::int64_t config_seq() const { return configured() ? settings_.value().config_seq : 0; }
  /// The control period of the configuration in force [us] (0: none).
  std::int64_t period_us() const { return configured() ? settings_.value().period_us : 0; }
  /// The controller sample of the last accepted sample (task-axis forces), for tests.
  const typename Ctl::Sample& last_controller_sample() const { return gate_.sample(); }

 private:
  /// The loop's own settings of a configuration, compiled.
  struct Settings {
    std::int64_t config_seq;      ///< seq of the request
    std::int64_t period_us;       ///< control period [us]
    std::int64_t timeout_us;      ///< state timeout: timeout_periods periods [us]
    std::int32_t saturation_steps;  ///< saturated steps in a row that enter safe mode
    Plausibility<Scalar> plausibility;  ///< the sample gate's rule on consecutive samples
    SafeSettings<Scalar, N> safe;
  };

  bool configured() const { return settings_.active(); }
  std::uint32_t config_flag() const {
    return config_rejected_ ? std::uint32_t{control::kStatusConfigRejected} : 0u;
  }
  typename SampleGate<Scalar, N, NV>::Rules rules() const {
    const Settings& s = settings_.value();
    return {configured(), s.period_us, s.timeout_us, &ctl_.params(), &s.plausibility};
  }

  static std::int32_t check_loop_settings(const ConfigRequest& r) {
    if (r.version != kConfigVersion) return kConfigErrorVersion;
    const LoopSettings& ls = r.loop;
    if (ls.timeout_periods < kTimeoutPeriodsMin || ls.timeout_periods > kTimeoutPeriodsMax)
      return kConfigErrorLoopSettings;
    if (ls.saturation_steps < kSaturationStepsMin || ls.saturation_steps > kSaturationStepsMax)
      return kConfigErrorLoopSettings;
    for (int k = 0; k < N; ++k) {
      const double d = ls.safe_damping_Nms[k], t = ls.safe_tau_max_Nm[k];
      if (!(d >= 0.0 && d <= kSafeDampingMaxNms)) return kConfigErrorLoopSettings;
      if (!(t > 0.0 && t <= kSafeTauMaxNm)) return kConfigErrorLoopSettings;
    }
    const double a = ls.plausible_accel_radps2, tol = ls.plausible_angle_tol_rad;
    if (!(a == 0.0 || (a >= kPlausibleAccelMinRadps2 && a <= kPlausibleAccelMaxRadps2)))
      return kConfigErrorLoopSettings;
    if (!(tol >= 0.0 && tol <= kPlausibleAngleTolMaxRad)) return kConfigErrorLoopSettings;
    return kConfigOk;
  }

  static std::int32_t compile_settings(const ConfigRequest& r, Settings& s) {
    bool ok = true;
    s.config_seq = r.seq;
    s.period_us = static_cast<std::int64_t>(std::llround(1e6 / r.config.rate_hz));
    s.timeout_us = r.loop.timeout_periods * s.period_us;
    s.saturation_steps = r.loop.saturation_steps;
    s.plausibility = Plausibility<Scalar>::compile(r.loop.plausible_accel_radps2, r.loop.plausible_angle_tol_rad);
    for (int k = 0; k < N; ++k) {
      ok &= control::convert(r.loop.safe_damping_Nms[k], s.safe.damping_Nms[k]);
      ok &= control::convert(r.loop.safe_tau_max_Nm[k], s.safe.tau_max_Nm[k]);
    }
    return ok ? kConfigOk : static_cast<std::int32_t>(control::ConfigError::kRange);
  }

  /// A configuration accepted since the last tick comes into force now; trajectory time
  /// restarts with it. The first one, and one that comes in safe mode, drop the sample
  /// baselines (seq / utime and delay): the unconfigured loop's were never checked against a
  /// timeout, and a configuration in safe mode starts a new session, whose sender may be a
  /// restarted plant with its seq and clock from the start again. Running, the baselines stay
  /// (the same sender goes on: a delayed old state stays stale). Safe mode stays as it is
  /// (latched: a re-arm leaves it). The first one also anchors the deadlines.
  void apply_configuration(std::int64_t now_us, bool deadlines) {
    const bool first = !configured();
    if (!settings_.apply()) return;
    if (first && deadlines) schedule_.anchor(now_us + settings_.value().period_us);
    if (first || supervisor_.safe()) gate_.forget_history();
    ctl_.apply_pending();
    gate_.restart_trajectory();
  }

  /// Safe mode: tau = -d o qd of the latest valid sample, bounded; every tick publishes one.
  /// extra_status: flags of the step this command replaces (kStatusSaturated on the step
  /// that entered safe mode by saturation).
  Outcome safe_command(Command& out, std::uint32_t extra_status = 0u) {
    out.status = extra_status | config_flag() |
                 (configured() ? 0u : std::uint32_t{control::kStatusNotConfigured});
    if (configured()) {
      const bool clipped = Supervisor::safe_torque(settings_.value().safe, gate_.last_qd(), out.tau_Nm);
      out.status |= clipped ? std::uint32_t{control::kStatusTorqueLimit} : 0u;
    }
    count_command(out.status);
    return Outcome::kSafe;
  }

  void count_command(std::uint32_t status) {
    ++counters_.commands;
    schedule_.note_command();
    counters_.saturated_steps += (status & control::kStatusSaturated) ? 1 : 0;
    counters_.torque_limit_steps += (status & control::kStatusTorqueLimit) ? 1 : 0;
    counters_.slew_limit_steps += (status & control::kStatusSlewLimit) ? 1 : 0;
    counters_.near_singular_steps += (status & control::kStatusNearSingular) ? 1 : 0;
  }

  LoopOptions options_;
  Ctl ctl_{};
  control::Staged<Settings> settings_{};
  bool config_rejected_ = false;  ///< the last configure() was rejected
  SampleGate<Scalar, N, NV> gate_{};
  Supervisor supervisor_{};
  Schedule schedule_{};
  LoopCounters counters_{};
};

}  // namespace mpic::loop
