// The loop's supervisor: the state timeout, the safe mode and its re-arm, and the safe-mode
// command.
//
//   timeout  armed by the first valid sample of a configured loop: timeout_periods sample
//            instants in a row without a valid sample -> safe mode (counted up to now if the
//            tick has none, up to the period before if it has one: a valid sample arriving
//            after a longer gap, as in lockstep where lost states make no tick, still trips
//            it), with half a period of tolerance for jitter; not on the tick whose sample
//            re-armed (the gap it ends is the safe mode's, already answered)
//   saturation  saturation_steps control steps in a row whose command carries
//            kStatusSaturated (a fixed-point value left its format: the torque is bounded
//            but not the law's) -> safe mode on the step that completes the run, whose
//            torque is then not published; a step without the flag ends the run
//   safe     entered by timeout, saturation or request, latched (kFaultSafeMode with
//            kFaultStateTimeout or kFaultSaturation);
//            every tick then publishes tau = -d o qd (qd of the latest valid sample), clipped
//            to +-safe_tau_max (control::clip, the controller's torque limit)
//   re-arm   a request in safe mode waits at most the timeout for a fresh valid sample, which
//            leaves safe mode and clears the latched faults; outside safe mode it has no
//            effect (counted)
#pragma once

#include <cstdint>

#include "mpic/control/limits.hpp"
#include "mpic/control/step_types.hpp"
#include "mpic/loop/types.hpp"

namespace mpic::loop {

/// The safe mode's settings of a configuration, in the controller's types.
template <typename S, int N>
struct SafeSettings {
  control::Damping<S> damping_Nms[linalg::detail::extent(N)];  ///< joint damping [N m s/rad]
  control::Torque<S> tau_max_Nm[linalg::detail::extent(N)];    ///< torque bound [N m], > 0
};

class Supervisor {
 public:
  /// An operator request (mode_command_t); takes effect at the next tick.
  void request(const ModeRequest& m, LoopCounters& counters) {
    if (m.request == kRequestRearm) {
      rearm_requested_ = true;
    } else if (m.request == kRequestSafeMode) {
      safe_requested_ = true;
    } else {
      ++counters.mode_requests_unknown;
    }
  }

  /// The requests at the start of a tick: safe mode now; a re-arm in safe mode starts
  /// waiting. True if a re-arm started (the sample gate then forgets its seq / utime
  /// baseline; after_sample() takes it back).
  bool take_requests(LoopCounters& counters) {
    if (safe_requested_) {
      safe_requested_ = false;
      if (!safe_) ++counters.safe_requests;
      safe_ = true;
      latched_ |= kFaultSafeMode;
    }
    bool rearm_starts = false;
    if (rearm_requested_) {
      rearm_requested_ = false;
      if (safe_) {
        rearm_pending_ = true;
        rearm_starts = true;
      } else {
        ++counters.rearms_ignored;
      }
    }
    return rearm_starts;
  }

  /// What the tick's sample (valid or not, none counts as not) at loop time now_us means for
  /// the timeout and a waiting re-arm. configured: a configuration is in force, of period
  /// period_us [us] and state timeout timeout_us [us] (0 unconfigured: a re-arm there waits
  /// one tick); rearm_started: take_requests() started a re-arm this tick. True if a re-arm
  /// took a valid sample (the controller then forgets its slew-rate memory).
  bool after_sample(bool valid, std::int64_t now_us, bool configured, std::int64_t period_us,
                    std::int64_t timeout_us, bool rearm_started, LoopCounters& counters) {
    const std::int64_t prev_valid_us = last_valid_us_;  // before this tick's sample
    const bool was_armed = armed_;
    if (valid) {
      last_valid_us_ = now_us;
      armed_ = armed_ || configured;
    }
    if (rearm_started) rearm_deadline_us_ = now_us + timeout_us;
    bool rearmed = false, reset_controller = false;
    if (rearm_pending_) {
      if (valid) {
        rearm_pending_ = false;
        rearmed = safe_;
        if (safe_) ++counters.rearms;
        safe_ = false;
        latched_ = 0;
        saturated_run_ = 0;
        reset_controller = true;  // no slew limit against the torque before safe mode
      } else if (now_us > rearm_deadline_us_) {
        rearm_pending_ = false;
        ++counters.rearms_refused;
      }
    }
    const std::int64_t since_valid_us = now_us - prev_valid_us;
    const std::int64_t missed_us = since_valid_us - (valid ? period_us : 0);
    if (was_armed && !safe_ && !rearmed && missed_us >= timeout_us - period_us / 2) {
      safe_ = true;
      latched_ |= kFaultSafeMode | kFaultStateTimeout;
      ++counters.timeouts;
    }
    return reset_controller;
  }

  /// The outcome of a control step: saturated (its command carries kStatusSaturated),
  /// limit the configuration's saturation_steps. True if this step completes a run of limit
  /// saturated steps: safe mode is then entered, latched, and the step's torque must not be
  /// published.
  bool after_step(bool saturated, std::int32_t limit, LoopCounters& counters) {
    saturated_run_ = saturated ? saturated_run_ + 1 : 0;
    if (saturated_run_ < limit) return false;
    saturated_run_ = 0;
    safe_ = true;
    latched_ |= kFaultSafeMode | kFaultSaturation;
    ++counters.saturation_trips;
    return true;
  }

  /// The safe-mode command: tau = -d o qd clipped to +-tau_max; true if a joint was clipped.
  template <typename S, int N>
  static bool safe_torque(const SafeSettings<S, N>& safe, const control::Rate<S> (&qd_radps)[linalg::detail::extent(N)],
                          linalg::Vec<control::Torque<S>, N>& tau) {
    bool clipped = false;
    for (int k = 0; k < N; ++k) {
      const control::Torque<S> t = -linalg::multiply<control::Torque<S>>(safe.damping_Nms[k], qd_radps[k]);
      const control::Torque<S> lim = safe.tau_max_Nm[k];
      const control::Clipped<control::Torque<S>> c = control::clip(t, -lim, lim, true);
      clipped |= c.clipped;
      tau(k) = c.value;
    }
    return clipped;
  }

  bool safe() const { return safe_; }
  /// The latched faults (kFaultSafeMode, kFaultStateTimeout, kFaultSaturation).
  std::uint32_t latched() const { return latched_; }

 private:
  bool safe_ = false, safe_requested_ = false, rearm_requested_ = false;
  bool rearm_pending_ = false;
  std::int64_t rearm_deadline_us_ = 0;
  std::uint32_t latched_ = 0;
  std::int32_t saturated_run_ = 0;  ///< consecutive saturated steps so far
  bool armed_ = false;             ///< a valid sample of a configured loop was seen
  std::int64_t last_valid_us_ = 0;  ///< loop time of the latest valid sample [us]
};

}  // namespace mpic::loop
