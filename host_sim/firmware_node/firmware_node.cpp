// The LCM adapter of the control loop (firmware_node.hpp).
#include "firmware_node.hpp"

#include "mpic/control/config_copy.hpp"

#include <sched.h>

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include "loop_port.hpp"
#include "mpic/config_ack_t.hpp"
#include "mpic/controller_config_t.hpp"
#include "mpic/joint_state_t.hpp"
#include "mpic/mode_command_t.hpp"
#include "mpic/telemetry_t.hpp"
#include "mpic/torque_command_t.hpp"

namespace mpic::hil {

namespace {

/// The same integer value (the message constants are unnamed enums).
template <typename A, typename B>
constexpr bool same(A a, B b) {
  return static_cast<long long>(a) == static_cast<long long>(b);
}

// The message constants and the loop's must agree (one name for one thing).
static_assert(same(mpic::torque_command_t::STATUS_SATURATED, control::kStatusSaturated));
static_assert(same(mpic::torque_command_t::STATUS_TORQUE_LIMIT, control::kStatusTorqueLimit));
static_assert(same(mpic::torque_command_t::STATUS_SLEW_LIMIT, control::kStatusSlewLimit));
static_assert(same(mpic::torque_command_t::STATUS_NEAR_SINGULAR, control::kStatusNearSingular));
static_assert(same(mpic::torque_command_t::STATUS_CONFIG_REJECTED, control::kStatusConfigRejected));
static_assert(same(mpic::torque_command_t::STATUS_NOT_CONFIGURED, control::kStatusNotConfigured));
static_assert(same(mpic::torque_command_t::STATUS_BAD_SAMPLE, control::kStatusBadSample));
static_assert(same(mpic::torque_command_t::FAULT_SAFE_MODE, loop::kFaultSafeMode));
static_assert(same(mpic::torque_command_t::FAULT_STATE_TIMEOUT, loop::kFaultStateTimeout));
static_assert(same(mpic::torque_command_t::FAULT_STATE_REJECTED, loop::kFaultStateRejected));
static_assert(same(mpic::torque_command_t::FAULT_OVERRUN, loop::kFaultOverrun));
static_assert(same(mpic::config_ack_t::ERROR_VERSION, loop::kConfigErrorVersion));
static_assert(same(mpic::config_ack_t::ERROR_LOOP_SETTINGS, loop::kConfigErrorLoopSettings));
static_assert(same(mpic::config_ack_t::ERROR_DECODE, loop::kConfigErrorDecode));
static_assert(same(mpic::controller_config_t::VERSION, loop::kConfigVersion));
static_assert(same(mpic::mode_command_t::REQUEST_REARM, loop::kRequestRearm));
static_assert(same(mpic::mode_command_t::REQUEST_SAFE_MODE, loop::kRequestSafeMode));
static_assert(same(mpic::joint_state_t::MAX_JOINTS, loop::kMaxJoints));
static_assert(same(mpic::joint_state_t::MAX_VIRTUAL, loop::kMaxVirtual));
static_assert(same(mpic::joint_state_t::WRENCH_DIM, loop::kWrenchDim));
static_assert(same(mpic::controller_config_t::MAX_TASK_ROWS, control::kMaxTaskRows));
static_assert(same(mpic::telemetry_t::MODE_UNCONFIGURED, static_cast<int>(loop::Mode::kUnconfigured)));
static_assert(same(mpic::telemetry_t::MODE_RUN, static_cast<int>(loop::Mode::kRun)));
static_assert(same(mpic::telemetry_t::MODE_SAFE, static_cast<int>(loop::Mode::kSafe)));

constexpr double kUsPerS = 1e6;
constexpr std::int64_t kNsPerUs = 1000;
constexpr std::int64_t kNsPerS = 1000000000;
constexpr int kLockstepWaitMs = 100;  // run_lockstep: longest wait for a message [ms]
/// Realtime: a configuration's rate_hz must equal --rate to this relative tolerance.
constexpr double kRateMatch = 1e-9;
/// error_name of that rejection (error ERROR_LOOP_SETTINGS).
constexpr const char* kErrorRateMismatch = "loop_settings: rate_hz differs from the node's --rate";

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

/// Decode a whole buffer (trailing bytes are a decode failure too).
template <typename Msg>
bool decode_exact(const lcm::ReceiveBuffer* rbuf, Msg& msg) {
  if (rbuf->data_size > static_cast<std::uint32_t>(INT32_MAX)) return false;
  const int len = static_cast<int>(rbuf->data_size);
  return msg.decode(rbuf->data, 0, len) == len;
}

loop::WireSample to_wire(const mpic::joint_state_t& m) {
  loop::WireSample w{};
  w.seq = m.seq;
  w.utime_us = m.utime;
  w.num_joints = m.num_joints;
  w.num_virtual = m.num_virtual;
  for (int k = 0; k < loop::kMaxJoints; ++k) {
    w.q_rad[k] = m.q_rad[k];
    w.qd_radps[k] = m.qd_radps[k];
  }
  w.fe_valid = m.fe_valid != 0;
  for (int r = 0; r < loop::kWrenchDim; ++r) w.fe[r] = m.fe[r];
  for (int j = 0; j < loop::kMaxVirtual; ++j) {
    w.fv_valid[j] = m.fv_valid[j] != 0;
    for (int r = 0; r < loop::kWrenchDim; ++r) w.fv[j][r] = m.fv[j][r];
  }
  return w;
}

loop::ConfigRequest to_request(const mpic::controller_config_t& m) {
  loop::ConfigRequest r{};
  r.seq = m.seq;
  r.version = m.version;
  r.config = control::config_from_fields(m);
  for (int k = 0; k < loop::kMaxJoints; ++k) {
    r.loop.safe_damping_Nms[k] = m.safe_damping_Nms[k];
    r.loop.safe_tau_max_Nm[k] = m.safe_tau_max_Nm[k];
  }
  r.loop.timeout_periods = m.timeout_periods;
  return r;
}

std::unique_ptr<LoopPort> make_port(const FirmwareNodeOptions& o) {
  loop::LoopOptions lo{};
  lo.check_deadlines = o.mode == NodeMode::kRealtime;
  lo.sample_clock = o.mode == NodeMode::kLockstep;  // the clock follows valid states only
  switch (o.scalar) {
    case NodeScalar::kFixed: return make_fixed_loop(o.joints, o.virtual_points, lo);
    case NodeScalar::kFloat: return make_float_loop(o.joints, o.virtual_points, lo);
    case NodeScalar::kDouble: return make_double_loop(o.joints, o.virtual_points, lo);
  }
  return nullptr;
}

const char* scalar_name(NodeScalar s) {
  switch (s) {
    case NodeScalar::kFixed: return "fixed";
    case NodeScalar::kFloat: return "float";
    case NodeScalar::kDouble: return "double";
  }
  return "?";
}

}  // namespace

struct FirmwareNode::Pending {
  bool fresh = false;
  loop::WireSample sample{};
};

FirmwareNode::FirmwareNode(lcm::LCM& lcm, const FirmwareNodeOptions& options)
    : lcm_(lcm), options_(options), pending_(std::make_unique<Pending>()) {
  if (!(options.rate_hz >= loop::kRateMinHz && options.rate_hz <= loop::kRateMaxHz))
    throw std::invalid_argument("rate must be in 1 .. 100000 Hz");
  if (!(options.telemetry_period_s > 0.0))
    throw std::invalid_argument("telemetry period must be > 0 s");
  port_ = make_port(options);
  if (!port_) {
    throw std::invalid_argument(
        std::string("no ") + scalar_name(options.scalar) + " control loop for " +
        std::to_string(options.joints) + " joints and " + std::to_string(options.virtual_points) +
        " virtual end-points (fixed: 2..6 joints x 0..2 virtual; float and double: 3 or 6 joints "
        "with 1 virtual end-point)");
  }
  last_message_ns_ = steady_ns();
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
}

FirmwareNode::~FirmwareNode() {
  for (lcm::Subscription* s : subscriptions_) {
    if (s != nullptr) lcm_.unsubscribe(s);
  }
}

double FirmwareNode::idle_seconds() const {
  return static_cast<double>(steady_ns() - last_message_ns_) / static_cast<double>(kNsPerS);
}

void FirmwareNode::note_message() { last_message_ns_ = steady_ns(); }

// ------------------------------------------------------------------ handlers
void FirmwareNode::on_state(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  note_message();
  ++counters_.states_received;
  mpic::joint_state_t msg{};
  if (!decode_exact(rbuf, msg)) {
    port_->count_decode_failure();  // no command; the timeout logic sees no valid state
    return;
  }
  const loop::WireSample w = to_wire(msg);
  if (options_.mode == NodeMode::kLockstep) {
    // Sample time: the loop's clock moves to msg.utime only if the state validates.
    tick_and_publish(msg.utime, &w);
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
  ack.utime = last_tick_us_;
  if (!decode_exact(rbuf, msg)) {
    ++counters_.config_decode_failures;
    ack.config_seq = 0;
    ack.accepted = 0;
    ack.error = loop::kConfigErrorDecode;
    ack.error_name = loop::config_ack_error_name(loop::kConfigErrorDecode);
  } else if (options_.mode == NodeMode::kRealtime &&
             !(std::fabs(msg.rate_hz - options_.rate_hz) <= kRateMatch * options_.rate_hz)) {
    // Real time: the node ticks at --rate; a configuration of another rate would make the
    // loop's deadlines and timeout wrong. Rejected here; the running configuration stays.
    ++counters_.configs_rate_mismatch;
    ack.config_seq = msg.seq;
    ack.accepted = 0;
    ack.error = loop::kConfigErrorLoopSettings;
    ack.error_name = kErrorRateMismatch;
  } else {
    const loop::ConfigAck a = port_->configure(to_request(msg));
    ack.config_seq = a.config_seq;
    ack.accepted = a.accepted ? 1 : 0;
    ack.error = a.error;
    ack.error_name = a.error_name;
  }
  lcm_.publish(kChannelConfigAck, &ack);
}

void FirmwareNode::on_mode(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  note_message();
  ++counters_.modes_received;
  mpic::mode_command_t msg{};
  if (!decode_exact(rbuf, msg)) {
    ++counters_.mode_decode_failures;
    return;
  }
  port_->request_mode(loop::ModeRequest{msg.seq, msg.request});
}

// ------------------------------------------------------------------ tick, publication
void FirmwareNode::tick_and_publish(std::int64_t now_us, const void* fresh_wire_sample) {
  const auto* fresh = static_cast<const loop::WireSample*>(fresh_wire_sample);
  PortCommand cmd{};
  const loop::Outcome o = port_->tick(now_us, fresh, cmd);
  // The loop's clock (lockstep: never moved by a rejected state's utime).
  now_us = port_->clock_us();
  last_tick_us_ = now_us;
  if (o != loop::Outcome::kNone) {
    mpic::torque_command_t m{};
    m.utime = now_us;
    m.seq = ++command_seq_;
    m.state_seq = cmd.state_seq;
    m.num_joints = static_cast<std::int8_t>(options_.joints);
    for (int k = 0; k < loop::kMaxJoints; ++k) m.tau_Nm[k] = k < options_.joints ? cmd.tau_Nm[k] : 0.0;
    m.status = static_cast<std::int32_t>(cmd.status);
    m.faults = static_cast<std::int32_t>(cmd.faults);
    m.compute_ns = static_cast<std::int32_t>(cmd.compute_ns > INT32_MAX ? INT32_MAX : cmd.compute_ns);
    lcm_.publish(kChannelCommand, &m);
    ++counters_.commands_published;
  }
  maybe_telemetry(now_us);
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
  mpic::telemetry_t t{};
  t.utime = now_us;
  t.seq = ++telemetry_seq_;
  t.mode = static_cast<std::int8_t>(port_->mode());
  t.faults = static_cast<std::int32_t>(port_->faults());
  t.config_seq = port_->config_seq();
  t.steps = c.commands;
  t.window_steps = w.steps;
  if (w.ticks > 0) {
    const double n = static_cast<double>(w.ticks);
    const double mean = static_cast<double>(w.period_sum_us) / n;
    const double var = static_cast<double>(w.period_sq_sum_us2) / n - mean * mean;
    t.period_mean_us = mean;
    t.period_min_us = static_cast<double>(w.period_min_us);
    t.period_max_us = static_cast<double>(w.period_max_us);
    t.period_std_us = std::sqrt(var > 0.0 ? var : 0.0);
  }
  if (w.compute_count > 0) {
    t.compute_mean_ns = static_cast<double>(w.compute_sum_ns) / static_cast<double>(w.compute_count);
    t.compute_max_ns = static_cast<double>(w.compute_max_ns);
  }
  t.overruns = c.overruns;
  const auto rej = [&c](loop::Reject r) { return c.rejected[static_cast<int>(r)]; };
  t.rejected_decode = rej(loop::Reject::kDecode);
  t.rejected_size = rej(loop::Reject::kSize);
  t.rejected_not_finite = rej(loop::Reject::kNotFinite);
  t.rejected_range = rej(loop::Reject::kRange);
  t.rejected_seq = rej(loop::Reject::kDuplicate) + rej(loop::Reject::kOutOfOrder) + rej(loop::Reject::kStale);
  t.timeouts = c.timeouts;
  t.saturated_steps = c.saturated_steps;
  t.torque_limit_steps = c.torque_limit_steps;
  t.slew_limit_steps = c.slew_limit_steps;
  t.near_singular_steps = c.near_singular_steps;
  t.configs_accepted = c.configs_accepted;
  t.configs_rejected = c.configs_rejected + counters_.config_decode_failures + counters_.configs_rate_mismatch;
  lcm_.publish(kChannelTelemetry, &t);
  ++counters_.telemetry_published;
}

void FirmwareNode::publish_final_telemetry() { publish_telemetry(last_tick_us_); }

// ------------------------------------------------------------------ process loops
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
    const Pending& p = *pending_;
    const loop::WireSample* fresh = p.fresh ? &p.sample : nullptr;
    tick_and_publish(now_ns / kNsPerUs, fresh);
    pending_->fresh = false;
    ++ticks;
    // The same schedule as the loop's deadline logic: a release missed by more than a
    // period re-anchors at now.
    release_ns += period_ns;
    if (now_ns > release_ns) release_ns = now_ns + period_ns;
  }
  publish_final_telemetry();
  return ticks;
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

// ------------------------------------------------------------------ command line
const char* usage_text() {
  return "usage: mpic_firmware_node --joints N --virtual NV --lcm-url URL\n"
         "                          [--mode lockstep|realtime] [--rate HZ]\n"
         "                          [--scalar fixed|float|double] [--max-idle-s S]\n"
         "  --joints N        joints of the arm, 2..6\n"
         "  --virtual NV      virtual end-points, 0..2\n"
         "  --lcm-url URL     LCM provider: memq:// in one process, or udpm://...?ttl=0 inside\n"
         "                    the private network namespace of ./tools/mpic sim (never the\n"
         "                    default URL outside one)\n"
         "  --mode M          lockstep (default): a command per state, on sample time;\n"
         "                    realtime: own periodic loop at --rate\n"
         "  --rate HZ         realtime loop rate [Hz], default 1000\n"
         "  --scalar S        fixed (default, the firmware's build; all shapes), float or double\n"
         "                    (3 or 6 joints with 1 virtual end-point)\n"
         "  --max-idle-s S    exit after S seconds without any message (default 0: never)\n"
         "  --spin            lockstep: poll LCM without sleeping (one busy core; lower latency)\n"
         "Exits on SIGINT/SIGTERM, publishing a final telemetry_t on MPIC_TELEMETRY.\n";
}

bool parse_command_line(int argc, const char* const* argv, NodeCommandLine& out, std::string& error) {
  out = NodeCommandLine{};
  bool have_joints = false, have_virtual = false, have_url = false;
  const auto parse_int = [&error](const char* flag, const char* v, int lo, int hi, int& dst) {
    char* end = nullptr;
    errno = 0;
    const long x = std::strtol(v, &end, 10);
    if (errno != 0 || end == v || *end != '\0' || x < lo || x > hi) {
      error = std::string(flag) + " wants an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
              ", got '" + v + "'";
      return false;
    }
    dst = static_cast<int>(x);
    return true;
  };
  const auto parse_double = [&error](const char* flag, const char* v, double lo, double hi, double& dst) {
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(v, &end);
    if (errno != 0 || end == v || *end != '\0' || !(x >= lo && x <= hi)) {
      error = std::string(flag) + " wants a number in [" + std::to_string(lo) + ", " + std::to_string(hi) +
              "], got '" + v + "'";
      return false;
    }
    dst = x;
    return true;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      out.help = true;
      return true;
    }
    if (a == "--spin") {
      out.spin = true;
      continue;
    }
    if (i + 1 >= argc) {
      error = a.rfind("--", 0) == 0 ? a + " needs a value" : "unexpected argument '" + a + "'";
      return false;
    }
    const char* v = argv[++i];
    if (a == "--joints") {
      if (!parse_int("--joints", v, 2, 6, out.options.joints)) return false;
      have_joints = true;
    } else if (a == "--virtual") {
      if (!parse_int("--virtual", v, 0, 2, out.options.virtual_points)) return false;
      have_virtual = true;
    } else if (a == "--lcm-url") {
      out.lcm_url = v;
      have_url = !out.lcm_url.empty();
    } else if (a == "--mode") {
      const std::string m = v;
      if (m == "lockstep") {
        out.options.mode = NodeMode::kLockstep;
      } else if (m == "realtime") {
        out.options.mode = NodeMode::kRealtime;
      } else {
        error = "--mode wants lockstep or realtime, got '" + m + "'";
        return false;
      }
    } else if (a == "--rate") {
      if (!parse_double("--rate", v, loop::kRateMinHz, loop::kRateMaxHz, out.options.rate_hz)) return false;
    } else if (a == "--scalar") {
      const std::string s = v;
      if (s == "fixed") {
        out.options.scalar = NodeScalar::kFixed;
      } else if (s == "float") {
        out.options.scalar = NodeScalar::kFloat;
      } else if (s == "double") {
        out.options.scalar = NodeScalar::kDouble;
      } else {
        error = "--scalar wants fixed, float or double, got '" + s + "'";
        return false;
      }
    } else if (a == "--max-idle-s") {
      if (!parse_double("--max-idle-s", v, 0.0, 1e9, out.max_idle_s)) return false;
    } else {
      error = "unknown option '" + a + "'";
      return false;
    }
  }
  if (!have_joints || !have_virtual || !have_url) {
    error = std::string("missing ") + (!have_joints ? "--joints" : !have_virtual ? "--virtual" : "--lcm-url");
    return false;
  }
  return true;
}

}  // namespace mpic::hil
