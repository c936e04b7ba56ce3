// FaultLink (fault_link.hpp): the forwarding, the seeded faults, the script, and the fault
// spec's JSON.
#include "fault_link.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "firmware_node.hpp"
#include "mpic/mode_command_t.hpp"
#include "mpic/torque_command_t.hpp"

namespace mpic::hil {

namespace {

/// Messages each of the link's subscriptions holds (a junk flood of 100,000 per period fits).
constexpr int kQueueMessages = 1 << 18;
/// Messages handled on the firmware's side per forwarded message at most.
constexpr int kMaxDrain = 1 << 20;
constexpr int kMaxDelayPeriods = 1000;
constexpr int kMaxJunkPerPeriod = 100000;
/// Junk: 48 bytes that decode as no message (a wrong fingerprint for every type).
constexpr std::size_t kJunkBytes = 48;
constexpr std::uint8_t kJunkByte = 0x5A;
/// A torque within this much of the limit counts as within it [N m] (the limit is applied in
/// the controller's own scalar, the check here in double).
constexpr double kLimitToleranceNm = 1e-3;

/// The channels each side publishes: the link forwards these, never its own forwards back.
const char* const kFromPlant[] = {kChannelState, kChannelConfig, kChannelMode};
const char* const kFromFirmware[] = {kChannelCommand, kChannelConfigAck, kChannelTelemetry};

[[noreturn]] void fail(const std::string& field, const std::string& why) {
  throw std::invalid_argument("fault spec: " + field + ": " + why);
}

double rate_of(const nlohmann::json& j, const char* key, const std::string& where) {
  if (j.find(key) == j.end()) return 0.0;
  if (!j[key].is_number()) fail(where + "." + key, "must be a number in 0..1");
  const double v = j[key].get<double>();
  if (!(v >= 0.0 && v <= 1.0)) fail(where + "." + key, "must be in 0..1, got " + std::to_string(v));
  return v;
}

std::int64_t integer_of(const nlohmann::json& j, const std::string& where, std::int64_t lo, std::int64_t hi) {
  if (!j.is_number_integer()) fail(where, "must be an integer");
  const std::int64_t v = j.get<std::int64_t>();
  if (v < lo || v > hi) fail(where, "must be in " + std::to_string(lo) + ".." + std::to_string(hi));
  return v;
}

ChannelFaults channel_of(const nlohmann::json& j, const std::string& where) {
  ChannelFaults f;
  if (!j.is_object()) fail(where, "must be an object");
  const bool command = where == "command";
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k == "jitter" && !command) fail(where + ".jitter", "only commands arrive with a jitter");
    if (k != "loss" && k != "duplicate" && k != "corrupt" && k != "reorder" && k != "delay_periods" &&
        k != "jitter")
      fail(where + "." + k, "unknown (loss, duplicate, corrupt, reorder, delay_periods, jitter)");
  }
  f.jitter = rate_of(j, "jitter", where);
  f.loss = rate_of(j, "loss", where);
  f.duplicate = rate_of(j, "duplicate", where);
  f.corrupt = rate_of(j, "corrupt", where);
  f.reorder = rate_of(j, "reorder", where);
  if (j.find("delay_periods") != j.end())
    f.delay_periods = static_cast<int>(integer_of(j["delay_periods"], where + ".delay_periods", 0, kMaxDelayPeriods));
  return f;
}

std::vector<PeriodRange> ranges_of(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array()) fail(where, "must be a list of [from, to] periods");
  std::vector<PeriodRange> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string w = where + "[" + std::to_string(i) + "]";
    if (!j[i].is_array() || j[i].size() != 2) fail(w, "must be [from, to]");
    const std::int64_t a = integer_of(j[i][0], w, 1, INT64_MAX / 2), b = integer_of(j[i][1], w, 1, INT64_MAX / 2);
    if (b <= a) fail(w, "must have to > from");
    out.push_back({a, b});
  }
  return out;
}

}  // namespace

FaultSpec parse_fault_spec_text(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("fault spec: not JSON: ") + e.what());
  }
  if (!j.is_object()) fail("(top)", "must be an object");
  FaultSpec s;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k == "seed") s.seed = static_cast<std::uint64_t>(integer_of(*it, "seed", 0, INT64_MAX));
    else if (k == "state") s.state = channel_of(*it, "state");
    else if (k == "command") s.command = channel_of(*it, "command");
    else if (k == "drop_states") s.drop_states = ranges_of(*it, "drop_states");
    else if (k == "node_down") s.node_down = ranges_of(*it, "node_down");
    else if (k == "rearm_at") {
      if (!it->is_array()) fail("rearm_at", "must be a list of periods");
      for (std::size_t i = 0; i < it->size(); ++i)
        s.rearm_at.push_back(integer_of((*it)[i], "rearm_at[" + std::to_string(i) + "]", 1, INT64_MAX / 2));
    } else if (k == "junk") {
      if (!it->is_object() || it->find("channel") == it->end() || !(*it)["channel"].is_string())
        fail("junk", "must be {\"channel\": NAME, \"per_period\": COUNT}");
      s.junk_channel = (*it)["channel"].get<std::string>();
      if (s.junk_channel.empty()) fail("junk.channel", "must not be empty");
      s.junk_per_period = it->find("per_period") == it->end()
                              ? 0
                              : static_cast<int>(integer_of((*it)["per_period"], "junk.per_period", 0, kMaxJunkPerPeriod));
    } else {
      fail(k, "unknown (seed, state, command, drop_states, node_down, rearm_at, junk)");
    }
  }
  return s;
}

FaultSpec load_fault_spec(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("fault spec: cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_fault_spec_text(ss.str());
}

FaultLink::FaultLink(lcm::LCM& plant_side, lcm::LCM& firmware_side, const FaultSpec& spec,
                     std::function<void(bool up)> node_power, std::vector<double> tau_max_Nm)
    : plant_(plant_side),
      firmware_(firmware_side),
      spec_(spec),
      node_power_(std::move(node_power)),
      tau_max_Nm_(std::move(tau_max_Nm)),
      rng_(spec.seed) {
  for (const char* ch : kFromPlant) {
    plant_.subscribeFunction(
              ch, +[](const lcm::ReceiveBuffer* b, const std::string& c, FaultLink* l) { l->on_plant(b, c); }, this)
        ->setQueueCapacity(kQueueMessages);
  }
  for (const char* ch : kFromFirmware) {
    firmware_.subscribeFunction(
                 ch, +[](const lcm::ReceiveBuffer* b, const std::string& c, FaultLink* l) { l->on_firmware(b, c); },
                 this)
        ->setQueueCapacity(kQueueMessages);
  }
}

FaultLink::~FaultLink() = default;

double FaultLink::uniform() {
  // splitmix64: a fixed sequence per seed, the same on every host.
  rng_ += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = rng_;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

bool FaultLink::in_ranges(const std::vector<PeriodRange>& ranges, std::int64_t period) const {
  for (const PeriodRange& r : ranges)
    if (period >= r.from && period < r.to) return true;
  return false;
}

namespace {

void deliver(lcm::LCM& to, const std::string& channel, const std::vector<std::uint8_t>& bytes) {
  to.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
}

}  // namespace

void FaultLink::start_period() {
  ++period_;
  arrival_fraction_ = 0.0;
  ++counters_.periods;
  for (const PeriodRange& r : spec_.node_down) {
    if (period_ == r.from && node_up_) {
      node_power_(false);
      node_up_ = false;
      ++counters_.node_stops;
    }
    if (period_ == r.to && !node_up_) {
      node_power_(true);
      node_up_ = true;
      ++counters_.node_starts;
    }
  }
  for (const std::int64_t p : spec_.rearm_at) {
    if (p != period_) continue;
    mpic::mode_command_t m{};
    m.seq = ++counters_.rearms_sent;
    m.request = mpic::mode_command_t::REQUEST_REARM;
    firmware_.publish(kChannelMode, &m);
  }
  if (spec_.junk_per_period > 0) {
    const std::vector<std::uint8_t> junk(kJunkBytes, kJunkByte);
    bool to_plant = false;
    for (const char* ch : kFromFirmware) to_plant |= spec_.junk_channel == ch;
    for (int i = 0; i < spec_.junk_per_period; ++i) deliver(to_plant ? plant_ : firmware_, spec_.junk_channel, junk);
    counters_.junk_sent += spec_.junk_per_period;
  }
  release_due(to_firmware_);
  release_due(to_plant_);
}

void FaultLink::release_due(Lane& lane) {
  while (!lane.delayed.empty() && lane.delayed.front().due_period <= period_) {
    deliver(lane.to, lane.delayed.front().channel, lane.delayed.front().bytes);
    lane.delayed.pop_front();
  }
}

void FaultLink::drain_firmware() {
  if (draining_) return;
  draining_ = true;
  for (int i = 0; i < kMaxDrain && firmware_.handleTimeout(0) > 0; ++i) {
  }
  draining_ = false;
}

namespace {

std::vector<std::uint8_t> bytes_of(const lcm::ReceiveBuffer* rbuf) {
  const auto* data = static_cast<const std::uint8_t*>(rbuf->data);
  return std::vector<std::uint8_t>(data, data + rbuf->data_size);
}

}  // namespace

bool FaultLink::send(const ChannelFaults& f, bool lost, Lane& lane, const std::string& channel,
                     std::vector<std::uint8_t> bytes) {
  // Every draw is made for every message, so one rate's change leaves the others' sequence.
  const double u_loss = uniform(), u_corrupt = uniform(), u_pos = uniform(), u_xor = uniform(),
               u_dup = uniform(), u_reorder = uniform();
  if (lost || u_loss < f.loss) {
    ++lane.count.lost;
    return false;
  }
  if (u_corrupt < f.corrupt && !bytes.empty()) {
    bytes[static_cast<std::size_t>(u_pos * static_cast<double>(bytes.size()))] ^=
        static_cast<std::uint8_t>(1 + static_cast<int>(u_xor * 255.0));
    ++lane.count.corrupted;
  }
  const int copies = u_dup < f.duplicate ? 2 : 1;
  lane.count.duplicated += copies - 1;
  if (f.delay_periods > 0) {
    for (int c = 0; c < copies; ++c) lane.delayed.push_back({period_ + f.delay_periods, channel, bytes});
    ++lane.count.delayed;
    return false;
  }
  if (u_reorder < f.reorder && lane.held.empty()) {
    for (int c = 0; c < copies; ++c) lane.held.push_back({period_, channel, bytes});
    ++lane.count.reordered;
    return false;
  }
  for (int c = 0; c < copies; ++c) deliver(lane.to, channel, bytes);
  for (const Held& h : lane.held) deliver(lane.to, h.channel, h.bytes);
  lane.held.clear();
  ++lane.count.forwarded;
  return true;
}

void FaultLink::on_plant(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  if (channel != kChannelState) {
    deliver(firmware_, channel, bytes_of(rbuf));
    drain_firmware();
    return;
  }
  start_period();
  send(spec_.state, in_ranges(spec_.drop_states, period_), to_firmware_, channel, bytes_of(rbuf));
  drain_firmware();
}

void FaultLink::watch_command(const std::uint8_t* data, std::size_t size) {
  mpic::torque_command_t m{};
  if (size > static_cast<std::size_t>(INT32_MAX) ||
      m.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size))
    return;
  bool finite = true, beyond = false;
  for (int i = 0; i < m.num_joints && i < mpic::torque_command_t::MAX_JOINTS; ++i) {
    const double t = m.tau_Nm[i];
    finite &= std::isfinite(t);
    if (std::isfinite(t)) counters_.max_abs_tau_Nm = std::fmax(counters_.max_abs_tau_Nm, std::fabs(t));
    const auto k = static_cast<std::size_t>(i);
    if (k < tau_max_Nm_.size() && tau_max_Nm_[k] > 0.0) beyond |= !(std::fabs(t) <= tau_max_Nm_[k] + kLimitToleranceNm);
  }
  counters_.commands_not_finite += finite ? 0 : 1;
  counters_.commands_beyond_limit += beyond ? 1 : 0;
}

void FaultLink::on_firmware(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  std::vector<std::uint8_t> bytes = bytes_of(rbuf);
  if (channel != kChannelCommand) {
    deliver(plant_, channel, bytes);
    return;
  }
  ++counters_.commands_seen;
  watch_command(bytes.data(), bytes.size());
  const bool now = send(spec_.command, false, to_plant_, channel, std::move(bytes));
  const double u_jitter = uniform();
  if (now) arrival_fraction_ = u_jitter * spec_.command.jitter;
}

namespace {

nlohmann::json lane_json(const LaneCounters& n) {
  return {{"forwarded", n.forwarded}, {"lost", n.lost},           {"duplicated", n.duplicated},
          {"corrupted", n.corrupted}, {"reordered", n.reordered}, {"delayed", n.delayed}};
}

}  // namespace

bool FaultLink::write_report(const std::string& path) const {
  const FaultCounters& c = counters_;
  const nlohmann::json j = {
      {"periods", c.periods},
      {"states", lane_json(c.states)},
      {"commands", [&] {
         nlohmann::json lane = lane_json(c.commands);
         lane["seen"] = c.commands_seen;
         return lane;
       }()},
      {"junk_sent", c.junk_sent},
      {"rearms_sent", c.rearms_sent},
      {"node_stops", c.node_stops},
      {"node_starts", c.node_starts},
      {"firmware_commands_not_finite", c.commands_not_finite},
      {"firmware_commands_beyond_limit", c.commands_beyond_limit},
      {"firmware_max_abs_tau_Nm", c.max_abs_tau_Nm},
  };
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  return static_cast<bool>(out);
}

}  // namespace mpic::hil
