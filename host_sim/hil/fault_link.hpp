// Faults between the plant and the firmware node in one process (mpic_hil --faults FILE):
// the plant and the node each get their own memq:// LCM, and a FaultLink forwards every
// message between the two, applying a seeded fault schedule to the cyclic traffic (MPIC_STATE
// plant -> firmware, MPIC_COMMAND firmware -> plant):
//   loss, duplication, corruption (one byte of the payload XOR-ed with a non-zero byte),
//   reordering (a message held back behind the next one of its channel) and a delay of whole
//   periods, each at its own rate per channel;
// and a script: bursts of lost states, junk floods on any channel, an operator's re-arm
// (mode_command_t) and the firmware node stopped and restarted (a new, unconfigured one).
// Periods are the plant's states (its simulated mode: docs/timing.md). The same spec and seed
// give the same run, bit for bit: these are the deterministic fault tests of ./tools/mpic test.
//
// The link also watches what the firmware publishes, before any fault touches it: every
// torque finite and within the configured limits is the property the tests assert.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <vector>

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace mpic::hil {

/// Rates of the faults on one channel (probabilities per message, 0..1) and a delay.
struct ChannelFaults {
  double loss = 0.0;
  double duplicate = 0.0;
  double corrupt = 0.0;
  double reorder = 0.0;
  int delay_periods = 0;  ///< every message delivered this many periods late (0..1000)
  double jitter = 0.0;    ///< commands only: each arrives uniformly within [0, jitter] of its
                          ///< period (0..1); the plant holds the torque before it until then
};

/// Periods [from, to) (period k: the plant's state seq k).
struct PeriodRange {
  std::int64_t from;
  std::int64_t to;
};

struct FaultSpec {
  std::uint64_t seed = 1;
  ChannelFaults state;     ///< MPIC_STATE, plant -> firmware
  ChannelFaults command;   ///< MPIC_COMMAND, firmware -> plant
  std::vector<PeriodRange> drop_states;  ///< every state of these periods lost
  std::vector<PeriodRange> node_down;    ///< the node stopped at `from`, a new one started at `to`
  std::vector<std::int64_t> rearm_at;    ///< an operator's re-arm sent at the start of these periods
  std::string junk_channel;              ///< junk (bytes that decode as nothing) on this channel
  int junk_per_period = 0;               ///< that many junk messages per period (0..100000)
};

/// Reads and checks a fault spec (JSON, docs/timing.md); throws std::invalid_argument with
/// the field and the reason.
FaultSpec load_fault_spec(const std::string& path);
FaultSpec parse_fault_spec_text(const std::string& json_text);

/// What the link did, and what it saw the firmware publish.
/// What the link did to one direction's cyclic messages.
struct LaneCounters {
  std::int64_t forwarded = 0, lost = 0, duplicated = 0, corrupted = 0, reordered = 0, delayed = 0;
};

struct FaultCounters {
  std::int64_t periods = 0;
  LaneCounters states;             ///< MPIC_STATE, plant -> firmware
  LaneCounters commands;           ///< MPIC_COMMAND, firmware -> plant
  std::int64_t commands_seen = 0;  ///< published by the firmware (before faults)
  std::int64_t junk_sent = 0;
  std::int64_t rearms_sent = 0;
  std::int64_t node_stops = 0, node_starts = 0;
  std::int64_t commands_not_finite = 0;     ///< firmware commands with a NaN/Inf torque
  double max_abs_tau_Nm = 0.0;              ///< largest |torque| the firmware published
  std::int64_t commands_beyond_limit = 0;   ///< |torque| beyond the configured tau_max
};

class FaultLink {
 public:
  /// node_power(false) stops the firmware node, node_power(true) starts a new one on
  /// firmware_side. tau_max_Nm: the configured torque limit per joint (<= 0: none checked).
  FaultLink(lcm::LCM& plant_side, lcm::LCM& firmware_side, const FaultSpec& spec,
            std::function<void(bool up)> node_power, std::vector<double> tau_max_Nm);
  ~FaultLink();
  FaultLink(const FaultLink&) = delete;
  FaultLink& operator=(const FaultLink&) = delete;

  const FaultCounters& counters() const { return counters_; }
  /// How far into the period the last command forwarded in it arrived (0..1 of the period;
  /// 0 without jitter): the plant's PlantNode::set_arrival_fraction.
  double arrival_fraction() const { return arrival_fraction_; }
  /// Writes the counters as JSON; false on an I/O error.
  bool write_report(const std::string& path) const;

 private:
  struct Held {
    std::int64_t due_period;
    std::string channel;
    std::vector<std::uint8_t> bytes;
  };
  /// One direction: where it delivers, its delayed messages (by due period) and the one held
  /// back behind the next, and its counters.
  struct Lane {
    lcm::LCM& to;
    LaneCounters& count;
    std::deque<Held> delayed{};
    std::vector<Held> held{};
  };

  /// The faults f applied to one message of a lane (lost regardless if `lost`); true if it
  /// was delivered now.
  bool send(const ChannelFaults& f, bool lost, Lane& lane, const std::string& channel,
            std::vector<std::uint8_t> bytes);
  /// The lane's delayed messages due by this period, delivered.
  void release_due(Lane& lane);
  void on_plant(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_firmware(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void start_period();
  void drain_firmware();
  double uniform();
  bool in_ranges(const std::vector<PeriodRange>& ranges, std::int64_t period) const;
  void watch_command(const std::uint8_t* data, std::size_t size);

  lcm::LCM& plant_;
  lcm::LCM& firmware_;
  FaultSpec spec_;
  std::function<void(bool)> node_power_;
  std::vector<double> tau_max_Nm_;
  std::uint64_t rng_;
  std::int64_t period_ = 0;
  double arrival_fraction_ = 0.0;
  bool node_up_ = true;
  bool draining_ = false;
  FaultCounters counters_;
  Lane to_firmware_{firmware_, counters_.states};
  Lane to_plant_{plant_, counters_.commands};
};

}  // namespace mpic::hil
