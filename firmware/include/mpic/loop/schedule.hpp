// The loop's periodic schedule: when the next period is released after a tick.
//
// A tick released at `release` has until its deadline, release + period, to start; the next
// period is released at release + period. A tick that starts after its deadline missed it
// (an overrun): the schedule re-anchors at the tick, the next release being now + period, so
// that one late tick does not make every later one late. The same rule serves the loop's
// deadline check (ControlLoop) and a host process's own periodic wake-up, in any time unit.
#pragma once

#include <cstdint>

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

}  // namespace mpic::loop
