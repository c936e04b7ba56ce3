// FirmwareNode's process loops (firmware_node.hpp): lockstep (LCM handled until a stop or the
// idle limit, every tick inside the state handler), realtime (an absolute periodic schedule
// on CLOCK_MONOTONIC, LCM drained without blocking around each sleep, the schedule
// re-anchored after a missed release by mpic::loop::next_release) and triggered (LCM waited
// for until the watchdog is due, every state ticking inside its handler, the watchdog's tick
// when none came: mpic::loop::Watchdog).
#include <poll.h>
#include <sched.h>
#include <time.h>

#include <cerrno>
#include <cmath>

#include <lcm/lcm-cpp.hpp>

#include "firmware_node.hpp"
#include "loop_port.hpp"
#include "mpic/loop/schedule.hpp"

namespace mpic::hil {

namespace {

constexpr std::int64_t kNsPerUs = 1000;
constexpr std::int64_t kNsPerMs = 1000 * 1000;
constexpr std::int64_t kNsPerS = 1000000000;
constexpr int kLockstepWaitMs = 100;  // run_lockstep: longest wait for a message [ms]
/// run_triggered: longest wait for a message before the first state (or between checks of
/// the stop flag and the idle limit) [ns].
constexpr std::int64_t kTriggeredMaxWaitNs = 100 * 1000 * 1000;

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

}  // namespace

void FirmwareNode::drain() {
  const int fd = lcm_.getFileno();
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int r = poll(&p, 1, 0);
    if (r <= 0 || !(p.revents & POLLIN)) break;
    if (lcm_.handle() != 0) break;
  }
}

std::int64_t FirmwareNode::run_realtime(const volatile std::sig_atomic_t* stop, double max_idle_s,
                                        std::int64_t max_ticks) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(static_cast<double>(kNsPerS) / options_.rate_hz));
  std::int64_t release_ns = monotonic_ns() + period_ns;
  std::int64_t ticks = 0;
  for (;;) {
    if (stop != nullptr && *stop != 0) break;
    if (max_ticks > 0 && ticks >= max_ticks) break;
    if (max_idle_s > 0.0 && idle_seconds() > max_idle_s) break;
    drain();
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(release_ns / kNsPerS);
    ts.tv_nsec = static_cast<long>(release_ns % kNsPerS);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      if (stop != nullptr && *stop != 0) break;
    }
    drain();  // the latest state before the tick
    const std::int64_t now_ns = monotonic_ns();
    tick_pending(now_ns / kNsPerUs);
    ++ticks;
    // The loop's own schedule rule: a release missed by more than a period re-anchors at now.
    release_ns = loop::next_release(release_ns, period_ns, now_ns).next;
  }
  publish_final_telemetry();
  return ticks;
}

std::int64_t FirmwareNode::run_triggered(const volatile std::sig_atomic_t* stop, double max_idle_s,
                                         std::int64_t max_ticks) {
  const int fd = lcm_.getFileno();
  triggered_ticks_ = 0;
  for (;;) {
    if (stop != nullptr && *stop != 0) break;
    if (max_ticks > 0 && triggered_ticks_ >= max_ticks) break;
    if (max_idle_s > 0.0 && idle_seconds() > max_idle_s) break;
    const std::int64_t now_ns = steady_clock_ns();
    std::int64_t wait_ns = watchdog_.started() ? watchdog_.due() - now_ns : kTriggeredMaxWaitNs;
    wait_ns = wait_ns > kTriggeredMaxWaitNs ? kTriggeredMaxWaitNs : (wait_ns < 0 ? 0 : wait_ns);
    // A message (a state ticks in its handler), or the wait ends at the watchdog's time. A
    // message already waiting is served even when the watchdog is overdue: a state that has
    // come is never reported missing.
    int ready = 0;
    if (fd >= 0) {
      pollfd p{fd, POLLIN, 0};
      const timespec ts{static_cast<time_t>(wait_ns / kNsPerS), static_cast<long>(wait_ns % kNsPerS)};
      ready = ppoll(&p, 1, &ts, nullptr);
      if (ready < 0 && errno != EINTR) break;
      if (ready > 0 && lcm_.handle() != 0) break;
    } else {
      const auto wait_ms = static_cast<int>((wait_ns + kNsPerMs - 1) / kNsPerMs);
      ready = lcm_.handleTimeout(wait_ms);
      if (ready < 0) break;
    }
    if (ready != 0) continue;
    if (watchdog_.started() && steady_clock_ns() >= watchdog_.due()) {
      ++counters_.watchdog_ticks;
      tick_triggered(nullptr);
    }
  }
  publish_final_telemetry();
  return triggered_ticks_;
}

void FirmwareNode::run_lockstep(const volatile std::sig_atomic_t* stop, double max_idle_s, bool spin) {
  for (;;) {
    if (stop != nullptr && *stop != 0) break;
    if (max_idle_s > 0.0 && idle_seconds() > max_idle_s) break;
    // spin: poll without sleeping (yielding the core to anyone runnable), so that a state is
    // picked up without the scheduler's wake-up latency; else block up to kLockstepWaitMs.
    const int r = lcm_.handleTimeout(spin ? 0 : kLockstepWaitMs);
    if (r < 0) break;  // LCM failed
    if (spin && r == 0) sched_yield();
  }
  publish_final_telemetry();
}

}  // namespace mpic::hil
