// FirmwareNode's handlers, its tick and publication, and the telemetry's timing
// (firmware_node.hpp). The message conversions are node_codec.cpp's; the process loops are
// process_loops.cpp's.
#include "firmware_node.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include <lcm/lcm-cpp.hpp>

#include "loop_port.hpp"
#include "node_codec.hpp"

namespace mpic::hil {

namespace {

constexpr double kUsPerS = 1e6;
constexpr std::int64_t kNsPerS = 1000000000;
constexpr std::int64_t kNsPerUs = 1000;
/// Realtime: a configuration's rate_hz must equal --rate to this relative tolerance.
constexpr double kRateMatch = 1e-9;
/// error_name of that rejection (error ERROR_LOOP_SETTINGS).
constexpr const char* kErrorRateMismatch = "loop_settings: rate_hz differs from the node's --rate";
/// Messages each subscription holds between two handling passes (LCM's default is 30, so a
/// burst of 30 junk messages on MPIC_STATE evicted the period's valid state). A flood of 1,000
/// messages per period on one channel is the documented tolerance (docs/timing.md); this is
/// eight times that. The queue is the host adapter's (LCM allocates it), never the firmware's.
constexpr int kSubscriptionQueueMessages = 8192;

/// The period of a rate [ns] (1 for a rate the constructor then rejects).
std::int64_t period_ns_of(double rate_hz) {
  if (!(rate_hz >= loop::kRateMinHz && rate_hz <= loop::kRateMaxHz)) return 1;
  return static_cast<std::int64_t>(std::llround(static_cast<double>(kNsPerS) / rate_hz));
}

std::unique_ptr<LoopPort> make_port(const FirmwareNodeOptions& o, FirmwareNode::ComputeClock clock) {
  loop::LoopOptions lo{};
  lo.check_deadlines = o.mode != NodeMode::kLockstep;
  lo.sample_clock = o.mode == NodeMode::kLockstep;  // the clock follows valid states only
  return make_loop_port(o.scalar, o.joints, o.virtual_points, lo, std::move(clock));
}

}  // namespace

struct FirmwareNode::Pending {
  bool fresh = false;
  loop::WireSample sample{};
};

FirmwareNode::FirmwareNode(lcm::LCM& lcm, const FirmwareNodeOptions& options)
    : FirmwareNode(lcm, options, steady_clock_ns) {}

FirmwareNode::FirmwareNode(lcm::LCM& lcm, const FirmwareNodeOptions& options, ComputeClock compute_clock)
    : lcm_(lcm),
      options_(options),
      pending_(std::make_unique<Pending>()),
      watchdog_(period_ns_of(options.rate_hz)) {
  if (!(options.rate_hz >= loop::kRateMinHz && options.rate_hz <= loop::kRateMaxHz))
    throw std::invalid_argument("rate must be in 1 .. 100000 Hz");
  if (!(options.telemetry_period_s > 0.0))
    throw std::invalid_argument("telemetry period must be > 0 s");
  port_ = make_port(options, std::move(compute_clock));
  if (!port_) {
    throw std::invalid_argument(std::string("no ") + host::scalar_name(options.scalar) + " control loop for " +
                                std::to_string(options.joints) + " joints and " +
                                std::to_string(options.virtual_points) + " virtual end-points (" +
                                kNodeShapesText + ")");
  }
  last_message_ns_ = steady_clock_ns();
  // Raw-buffer handlers (decoded here, so that garbage is caught), through plain-function
  // trampolines rather than lcm-cpp's member-pointer subscriptions: GCC 12's -fsanitize=vptr
  // miscompiles their pointer-to-member call (as host_sim/plant/plant_node.cpp notes).
  subscriptions_[0] = lcm_.subscribeFunction(
      kChannelState, +[](const lcm::ReceiveBuffer* b, const std::string& c, FirmwareNode* n) { n->on_state(b, c); },
      this);
  subscriptions_[1] = lcm_.subscribeFunction(
      kChannelConfig, +[](const lcm::ReceiveBuffer* b, const std::string& c, FirmwareNode* n) { n->on_config(b, c); },
      this);
  subscriptions_[2] = lcm_.subscribeFunction(
      kChannelMode, +[](const lcm::ReceiveBuffer* b, const std::string& c, FirmwareNode* n) { n->on_mode(b, c); },
      this);
  for (lcm::Subscription* sub : subscriptions_) sub->setQueueCapacity(kSubscriptionQueueMessages);
}

FirmwareNode::~FirmwareNode() {
  for (lcm::Subscription* s : subscriptions_) {
    if (s != nullptr) lcm_.unsubscribe(s);
  }
}

double FirmwareNode::idle_seconds() const {
  return static_cast<double>(steady_clock_ns() - last_message_ns_) / static_cast<double>(kNsPerS);
}

void FirmwareNode::note_message() { last_message_ns_ = steady_clock_ns(); }

// ------------------------------------------------------------------ handlers
void FirmwareNode::on_state(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  note_message();
  ++counters_.states_received;
  mpic::joint_state_t msg{};
  if (!codec::decode(*rbuf, msg)) {
    port_->count_decode_failure();  // no command; the timeout logic sees no valid state
    return;
  }
  const loop::WireSample w = codec::to_wire(msg);
  if (options_.mode == NodeMode::kLockstep) {
    // Sample time: the loop's clock moves to msg.utime only if the state validates.
    tick_and_publish(msg.utime, &w);
  } else if (options_.mode == NodeMode::kTriggered) {
    tick_triggered(&w);  // the tick on the state's arrival
  } else {
    counters_.states_superseded += pending_->fresh ? 1 : 0;
    pending_->sample = w;
    pending_->fresh = true;
  }
}

void FirmwareNode::on_config(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  note_message();
  ++counters_.configs_received;
  mpic::controller_config_t msg{};
  mpic::config_ack_t ack{};
  if (!codec::decode(*rbuf, msg)) {
    ++counters_.config_decode_failures;
    ack = codec::decode_failure_ack(last_tick_us_);
  } else if (options_.mode != NodeMode::kLockstep &&
             !(std::fabs(msg.rate_hz - options_.rate_hz) <= kRateMatch * options_.rate_hz)) {
    // Real time and triggered: the node's deadlines (and watchdog) are those of --rate; a
    // configuration of another rate would make them and the timeout wrong. Rejected here;
    // the running configuration stays.
    ++counters_.configs_rate_mismatch;
    ack = codec::loop_settings_ack(msg.seq, last_tick_us_, kErrorRateMismatch);
  } else {
    ack = codec::ack_message(port_->configure(codec::to_request(msg)), last_tick_us_);
  }
  lcm_.publish(kChannelConfigAck, &ack);
}

void FirmwareNode::on_mode(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  note_message();
  ++counters_.modes_received;
  mpic::mode_command_t msg{};
  if (!codec::decode(*rbuf, msg)) {
    ++counters_.mode_decode_failures;
    return;
  }
  port_->request_mode(codec::to_mode_request(msg));
}

// ------------------------------------------------------------------ tick, publication
void FirmwareNode::tick_and_publish(std::int64_t now_us, const loop::WireSample* fresh) {
  PortCommand cmd{};
  const loop::Outcome o = port_->tick(now_us, fresh, cmd);
  // The loop's clock (lockstep: never moved by a rejected state's utime).
  now_us = port_->clock_us();
  last_tick_us_ = now_us;
  if (o != loop::Outcome::kNone) {
    const mpic::torque_command_t m = codec::command_message(cmd, now_us, ++command_seq_, options_.joints);
    lcm_.publish(kChannelCommand, &m);
    ++counters_.commands_published;
  }
  maybe_telemetry(now_us);
}

void FirmwareNode::tick_triggered(const loop::WireSample* fresh) {
  const std::int64_t now_ns = steady_clock_ns();
  tick_and_publish(now_ns / kNsPerUs, fresh);
  watchdog_.tick(now_ns, fresh != nullptr);
  ++triggered_ticks_;
}

void FirmwareNode::tick_pending(std::int64_t now_us) {
  const Pending& p = *pending_;
  tick_and_publish(now_us, p.fresh ? &p.sample : nullptr);
  pending_->fresh = false;
}

void FirmwareNode::maybe_telemetry(std::int64_t now_us) {
  const auto period_us = static_cast<std::int64_t>(std::llround(options_.telemetry_period_s * kUsPerS));
  if (!have_telemetry_time_) {
    have_telemetry_time_ = true;
    next_telemetry_us_ = now_us + period_us;
    return;
  }
  if (now_us >= next_telemetry_us_) {
    publish_telemetry(now_us);
    next_telemetry_us_ = now_us + period_us;
  }
}

void FirmwareNode::publish_telemetry(std::int64_t now_us) {
  const loop::LoopCounters& c = port_->counters();
  const loop::WindowStats w = port_->take_window();
  codec::TelemetryHeader h{};
  h.utime_us = now_us;
  h.seq = ++telemetry_seq_;
  h.mode = port_->mode();
  h.faults = port_->faults();
  h.config_seq = port_->config_seq();
  h.configs_rejected_by_node = counters_.config_decode_failures + counters_.configs_rate_mismatch;
  const mpic::telemetry_t t = codec::telemetry_message(h, c, w);
  lcm_.publish(kChannelTelemetry, &t);
  ++counters_.telemetry_published;
}

void FirmwareNode::publish_final_telemetry() { publish_telemetry(last_tick_us_); }

}  // namespace mpic::hil
