// Real-time settings of a host process (mpic_plant, mpic_firmware_node): SCHED_FIFO at a
// priority, the CPUs it may run on, memory locked (mlockall), the CPUs kept out of deep idle
// states (a PM QoS request of 0 us on /dev/cpu_dma_latency, held while the process lives, as
// cyclictest does), and a 1-ns timer slack. Each is applied where the operating system
// permits it; what was not permitted is said in words and the process goes on with the
// defaults (docs/timing.md).
#pragma once

#include <string>
#include <vector>

namespace mpic::host {

struct RealtimeRequest {
  int fifo_priority = 0;   ///< SCHED_FIFO priority 1..99; 0: keep the default scheduler
  std::vector<int> cpus;   ///< CPU affinity (empty: any CPU)
  bool lock_memory = false;  ///< mlockall(MCL_CURRENT | MCL_FUTURE): no page fault in the loop
  bool no_deep_idle = false;  ///< PM QoS: CPU wake-up latency 0 us while the process lives
};

struct RealtimeReport {
  bool all_applied = true;    ///< every requested setting took effect
  std::string applied;        ///< e.g. "SCHED_FIFO 80, CPU 1, memory locked, timer slack 1 ns"
  std::string refused;        ///< what was not permitted, with the reason (empty if none)
};

/// The priorities SCHED_FIFO takes (sched_get_priority_min/max on Linux).
inline constexpr int kFifoPriorityMin = 1;
inline constexpr int kFifoPriorityMax = 99;

/// Applies r to the calling thread (the scheduler and the affinity are per thread: threads it
/// starts later inherit them, so call it before creating LCM, whose receive thread must run at
/// the same priority) and locks the process's memory.
RealtimeReport apply_realtime(const RealtimeRequest& r);

/// "0,1" or "1" -> CPU numbers; false on anything else (the message in error).
bool parse_cpu_list(const std::string& text, std::vector<int>& cpus, std::string& error);

}  // namespace mpic::host
