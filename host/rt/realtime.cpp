// apply_realtime and parse_cpu_list (mpic/host/realtime.hpp), on Linux's sched_setscheduler,
// sched_setaffinity, mlockall and prctl(PR_SET_TIMERSLACK).
#include "mpic/host/realtime.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <sstream>

namespace mpic::host {

namespace {

/// Timer slack of the process [ns]: the kernel may defer a timer wake-up by this much to
/// batch wake-ups (default 50 us for SCHED_OTHER); SCHED_FIFO threads get none anyway.
constexpr unsigned long kTimerSlackNs = 1;

/// The PM QoS device: while a process holds it open with a value written, the CPUs' idle
/// states are limited to those that wake within that many microseconds.
constexpr const char* kCpuDmaLatencyPath = "/dev/cpu_dma_latency";

void append(std::string& list, const std::string& item) {
  if (!list.empty()) list += ", ";
  list += item;
}

std::string reason(int err) {
  if (err == EPERM) return "not permitted (needs root, CAP_SYS_NICE / CAP_IPC_LOCK, or an rtprio / memlock limit)";
  return std::strerror(err);
}

}  // namespace

RealtimeReport apply_realtime(const RealtimeRequest& r) {
  RealtimeReport out;
  if (!r.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    std::ostringstream names;
    for (std::size_t i = 0; i < r.cpus.size(); ++i) {
      CPU_SET(static_cast<std::size_t>(r.cpus[i]), &set);
      names << (i ? "," : "") << r.cpus[i];
    }
    if (sched_setaffinity(0, sizeof set, &set) == 0) {
      append(out.applied, "CPU " + names.str());
    } else {
      out.all_applied = false;
      append(out.refused, "CPU affinity " + names.str() + ": " + reason(errno));
    }
  }
  if (r.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      append(out.applied, "memory locked");
    } else {
      out.all_applied = false;
      append(out.refused, std::string("mlockall: ") + reason(errno));
    }
  }
  if (r.no_deep_idle) {
    // Held open for the process's life (the request ends when the descriptor is closed).
    const int fd = open(kCpuDmaLatencyPath, O_RDWR | O_CLOEXEC);
    const std::int32_t zero_us = 0;
    if (fd >= 0 && write(fd, &zero_us, sizeof zero_us) == static_cast<ssize_t>(sizeof zero_us)) {
      append(out.applied, "CPU wake-up latency 0 us (PM QoS)");
    } else {
      const int err = errno;
      if (fd >= 0) close(fd);
      out.all_applied = false;
      append(out.refused, std::string(kCpuDmaLatencyPath) + ": " + reason(err));
    }
  }
  if (r.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = r.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) == 0) {
      append(out.applied, "SCHED_FIFO " + std::to_string(r.fifo_priority));
    } else {
      out.all_applied = false;
      append(out.refused, "SCHED_FIFO " + std::to_string(r.fifo_priority) + ": " + reason(errno));
    }
  }
  if (prctl(PR_SET_TIMERSLACK, kTimerSlackNs, 0, 0, 0) == 0) {
    append(out.applied, "timer slack " + std::to_string(kTimerSlackNs) + " ns");
  } else {
    out.all_applied = false;
    append(out.refused, std::string("timer slack: ") + reason(errno));
  }
  return out;
}

bool parse_cpu_list(const std::string& text, std::vector<int>& cpus, std::string& error) {
  cpus.clear();
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    int cpu = -1;
    try {
      cpu = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || cpu < 0 || cpu >= CPU_SETSIZE) {
      error = "--cpu wants CPU numbers separated by commas (e.g. 1 or 0,1), got '" + text + "'";
      return false;
    }
    cpus.push_back(cpu);
  }
  if (cpus.empty()) {
    error = "--cpu wants CPU numbers separated by commas (e.g. 1 or 0,1), got '" + text + "'";
    return false;
  }
  return true;
}

}  // namespace mpic::host
