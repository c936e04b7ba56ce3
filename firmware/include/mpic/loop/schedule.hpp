// The loop's periodic schedule: when the next period is released after a tick, the deadline
// check, and the statistics window of tick intervals, compute times and commands.
//
// A tick released at `release` has until its deadline, release + period, to start; the next
// period is released at release + period. A tick that starts after its deadline missed it
// (an overrun): the schedule re-anchors at the tick, the next release being now + period, so
// that one late tick does not make every later one late. The same rule (next_release) serves
// the loop's deadline check (Schedule) and a host process's own periodic wake-up, in any time
// unit.
#pragma once

#include <cstdint>

#include "mpic/loop/types.hpp"

namespace mpic::loop {

/// The release after a tick at `now` in the period released at `release` (one time unit
/// throughout, e.g. [us] or [ns]).
struct Release {
  std::int64_t next;  ///< release of the next period
  bool missed;        ///< the tick started after its deadline, release + period
};

/// The next release: release + period, or now + period when the tick missed its deadline.
/// Operands are bounded by the caller (clock values within +-2^61, periods below 2^40).
constexpr Release next_release(std::int64_t release, std::int64_t period, std::int64_t now) {
  const bool missed = now > release + period;
  return Release{missed ? now + period : release + period, missed};
}

/// Triggered ticks: the tick runs on each state's arrival (a receive interrupt's or a robot
/// controller callback's), and a timer is the watchdog. After a tick on a state the next
/// state is due within a period, with half a period of grace for its jitter; when none has
/// come by then, the watchdog ticks without one (the tick that counts toward the loop's state
/// timeout and, in safe mode, publishes the safe command), and again every period until a
/// state comes. One time unit throughout.
class Watchdog {
 public:
  explicit constexpr Watchdog(std::int64_t period) : period_(period) {}
  /// A tick at `now`: on a state (on_state) or the watchdog's own.
  constexpr void tick(std::int64_t now, bool on_state) {
    due_ = now + (on_state ? period_ + period_ / 2 : period_);
    started_ = true;
  }
  /// When the watchdog ticks, if no state comes first (meaningful once started()).
  constexpr std::int64_t due() const { return due_; }
  /// A tick has run (before the first state the watchdog waits for it as long as it takes).
  constexpr bool started() const { return started_; }

 private:
  std::int64_t period_;
  std::int64_t due_ = 0;
  bool started_ = false;
};

/// The loop's schedule and statistics window (loop times in [us]).
class Schedule {
 public:
  /// A tick at now_us: the interval since the previous tick joins the window; with
  /// deadline_period_us > 0 (deadlines checked under a configuration of that period, in
  /// force before this tick) whether the tick started after its deadline (an overrun; the
  /// release then re-anchors at the tick). Returns the overrun.
  bool tick(std::int64_t now_us, std::int64_t deadline_period_us) {
    bool overrun = false;
    if (have_tick_) {
      note_interval(now_us - last_tick_us_);
      if (deadline_period_us > 0) {
        const Release r = next_release(next_release_us_, deadline_period_us, now_us);
        overrun = r.missed;
        next_release_us_ = r.next;
      }
    }
    have_tick_ = true;
    last_tick_us_ = now_us;
    return overrun;
  }
  /// The next release is release_us (deadlines start: the first configuration in force).
  void anchor(std::int64_t release_us) { next_release_us_ = release_us; }

  /// A tick has run.
  bool started() const { return have_tick_; }
  /// The loop time of the last tick [us].
  std::int64_t last_tick_us() const { return last_tick_us_; }

  /// A compute time measured by the adapter [ns] (negative counts as 0).
  void note_compute_ns(std::int64_t ns) {
    ns = ns < 0 ? 0 : ns;
    ++window_.compute_count;
    window_.compute_sum_ns = detail::add_saturating(window_.compute_sum_ns, ns);
    window_.compute_max_ns = ns > window_.compute_max_ns ? ns : window_.compute_max_ns;
  }
  /// A command was produced.
  void note_command() { ++window_.steps; }
  /// The window since the last call, and a new window.
  WindowStats take_window() {
    const WindowStats w = window_;
    window_ = WindowStats{};
    return w;
  }

 private:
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

  bool have_tick_ = false;
  std::int64_t last_tick_us_ = 0;
  std::int64_t next_release_us_ = 0;
  WindowStats window_{};
};

}  // namespace mpic::loop
