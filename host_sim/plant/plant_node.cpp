// PlantNode: the plant simulator on LCM (see plant_node.hpp).
#include "plant_node.hpp"

#include <sched.h>

#include "mpic/controller_config_t.hpp"
#include "mpic/joint_state_t.hpp"
#include "mpic/mode_command_t.hpp"

#include <nlohmann/json.hpp>

#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <utility>

namespace mpic::plant {
namespace {

constexpr int64_t kNsPerS = 1000000000;
constexpr double kUsPerS = 1e6;
constexpr int64_t kNsPerUs = 1000;
/// Rows reserved up front at most (a 100-s run at 10 kHz, ~230 MB): a longer run reallocates
/// past it.
constexpr int64_t kReserveRecordsMax = 1000000;
/// Messages each subscription holds between two handling passes (LCM's default: 30); eight
/// times the documented junk-flood tolerance of 1,000 messages per period (docs/timing.md).
constexpr int kSubscriptionQueueMessages = 8192;
/// The torque a drive applies at most where no limit is configured [N m]: beyond every arm of
/// the envelope (the fixed-point torque format holds +-8192 N m); a command beyond it, or beyond
/// the configured tau_max (or the safe-mode bound, if larger; + kDriveBoundSlackNm for the
/// firmware's rounding), is a bad command.
constexpr double kDriveTorqueBoundNm = 1e4;
constexpr double kDriveBoundSlackNm = 1e-3;
/// Commands in a row saying "not configured" after the ack that make the plant send the
/// configuration again (a restarted firmware).
constexpr int kNotConfiguredToResend = 2;
/// Simulated periods: messages handled per period at most (a flood of junk included).
constexpr int64_t kMaxHandledPerPeriod = 1000000;


int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

timespec to_timespec(int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

int64_t s_to_ns(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// Milliseconds for handleTimeout: at least 1, rounded up.
int ms_ceil(int64_t ns) { return static_cast<int>(std::max<int64_t>(1, (ns + 999999) / 1000000)); }

int64_t percentile(const std::vector<int64_t>& sorted, double p) {
  if (sorted.empty()) return -1;
  const auto n = static_cast<double>(sorted.size());
  auto idx = static_cast<std::size_t>(std::ceil(p * n));
  idx = idx == 0 ? 0 : idx - 1;
  return sorted[std::min(idx, sorted.size() - 1)];
}

}  // namespace

int64_t PlantNode::steady_clock_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch()).count();
}

PlantNode::PlantNode(lcm::LCM& lcm, const RunSpec& spec) : PlantNode(lcm, spec, steady_clock_ns) {}

PlantNode::PlantNode(lcm::LCM& lcm, const RunSpec& spec, Clock clock)
    : lcm_(lcm), spec_(spec), sim_(spec), clock_(std::move(clock)) {
  drive_bound_Nm_.fill(kDriveTorqueBoundNm);
  if (!spec_.config_path.empty()) {
    std::ifstream in(spec_.config_path, std::ios::binary);
    if (!in) throw SpecError("spec.config_path: cannot read " + spec_.config_path);
    config_bytes_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    mpic::controller_config_t cfg{};
    if (config_bytes_.empty() ||
        cfg.decode(config_bytes_.data(), 0, static_cast<int>(config_bytes_.size())) < 0)
      throw SpecError("spec.config_path: " + spec_.config_path +
                      " is not an LCM-encoded mpic.controller_config_t");
    if (cfg.num_joints != spec_.arm.n)
      throw SpecError("spec.config_path: the configuration has num_joints = " +
                      std::to_string(cfg.num_joints) + ", the arm " + std::to_string(spec_.arm.n));
    if (!(std::fabs(cfg.rate_hz - spec_.rate_hz) <= 1e-9 * spec_.rate_hz))
      throw SpecError("spec.config_path: the configuration's rate_hz = " + std::to_string(cfg.rate_hz) +
                      " differs from spec.rate_hz = " + std::to_string(spec_.rate_hz));
    if (static_cast<std::size_t>(cfg.num_virtual) + 1 != spec_.points.size())
      throw SpecError("spec.points: " + std::to_string(spec_.points.size()) +
                      " points, but the configuration has the end-effector and " +
                      std::to_string(cfg.num_virtual) + " virtual end-points");
    config_seq_ = cfg.seq;
    // A configured limit bounds the run's commands (safe mode's included).
    for (int i = 0; i < spec_.arm.n; ++i) {
      if (cfg.tau_max_Nm[i] > 0.0)
        drive_bound_Nm_[static_cast<std::size_t>(i)] =
            std::max(cfg.tau_max_Nm[i], cfg.safe_tau_max_Nm[i]) + kDriveBoundSlackNm;
    }
  }
  if (!spec_.log_path.empty()) {
    log_ = std::make_unique<lcm::LogFile>(spec_.log_path, "w");
    if (!log_->good()) throw std::runtime_error("cannot open the LCM log " + spec_.log_path + " for writing");
    subs_.push_back(lcm_.subscribeFunction(".*", &PlantNode::any_cb, this));
  }
  subs_.push_back(lcm_.subscribeFunction(kChannelCommand, &PlantNode::command_cb, this));
  subs_.push_back(lcm_.subscribeFunction(kChannelConfigAck, &PlantNode::ack_cb, this));
  // LCM's default queue of 30 messages per subscription would let a burst of junk on
  // MPIC_COMMAND evict the period's command (the firmware node sizes its own the same way).
  for (lcm::Subscription* s : subs_) s->setQueueCapacity(kSubscriptionQueueMessages);
}

// Plain-function trampolines (subscribeFunction), not lcm-cpp's member-pointer subscriptions:
// GCC 12's -fsanitize=vptr miscompiles their pointer-to-member call (segfault / false report
// in the host-debug-sanitize build).
void PlantNode::any_cb(const lcm::ReceiveBuffer* rbuf, const std::string& channel, PlantNode* self) {
  self->on_any(rbuf, channel);
}
void PlantNode::command_cb(const lcm::ReceiveBuffer* rbuf, const std::string& channel, PlantNode* self) {
  self->on_command_bytes(rbuf, channel);
}
void PlantNode::ack_cb(const lcm::ReceiveBuffer* rbuf, const std::string& channel,
                       const mpic::config_ack_t* msg, PlantNode* self) {
  self->on_ack(rbuf, channel, msg);
}

PlantNode::~PlantNode() {
  for (auto* s : subs_) lcm_.unsubscribe(s);
}

int PlantNode::fail(int code, const std::string& msg) {
  error_ = msg;
  std::fprintf(stderr, "mpic_plant: %s\n", msg.c_str());
  return code;
}

void PlantNode::on_any(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  lcm::LogEvent ev{};
  ev.eventnum = stats_.logged_events;
  ev.timestamp = rbuf->recv_utime;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(rbuf->data_size);
  ev.data = rbuf->data;
  if (log_->writeEvent(&ev) == 0) ++stats_.logged_events;
}

bool PlantNode::command_ok(const mpic::torque_command_t& c) {
  if (c.num_joints != spec_.arm.n) return false;
  for (int i = 0; i < spec_.arm.n; ++i) {
    // The drive's bound: the configured limit, or kDriveTorqueBoundNm (a corrupted message
    // carries any value).
    const double bound = drive_bound_Nm_[static_cast<std::size_t>(i)];
    if (!std::isfinite(c.tau_Nm[i]) || !(std::fabs(c.tau_Nm[i]) <= bound)) return false;
  }
  return true;
}

// Raw bytes, decoded here (a typed subscription would drop what fails to decode unseen): the
// whole buffer must decode, trailing bytes included; a failure is a bad command.
void PlantNode::on_command_bytes(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  const int64_t now = clock_();
  ++stats_.commands;
  mpic::torque_command_t decoded{};
  const bool decodes = rbuf->data_size <= static_cast<uint32_t>(INT32_MAX) &&
                       decoded.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) ==
                           static_cast<int>(rbuf->data_size);
  if (!decodes) {
    ++stats_.commands_bad;
    return;
  }
  const mpic::torque_command_t* msg = &decoded;
  if (!command_ok(*msg)) {
    ++stats_.commands_bad;
    return;
  }
  const bool answers = awaited_seq_ != 0 && msg->state_seq == awaited_seq_ && !have_fresh_;
  if (answers && awaited_seq_ == 1 && !start_checked_) {
    // The answer to this run's first state: a safe mode entered by the state timeout then
    // predates the run (a restarted plant; the firmware timed out while none ran). A safe
    // mode of another cause (saturation, an operator's request) is left to the operator.
    start_checked_ = true;
    start_faults_ = msg->faults;
    constexpr std::int32_t kTimedOut =
        mpic::torque_command_t::FAULT_SAFE_MODE | mpic::torque_command_t::FAULT_STATE_TIMEOUT;
    rearm_due_ = spec_.rearm_at_start && (msg->faults & kTimedOut) == kTimedOut;
  }
  if (answers) {
    have_fresh_ = true;
    fresh_latency_ns_ = now - publish_ns_;
    // Real time: the firmware's command carries its tick's start on CLOCK_MONOTONIC [us].
    if (spec_.mode == Mode::kRealtime) fresh_node_wake_ns_ = msg->utime * kNsPerUs - publish_ns_;
  } else {
    ++stats_.commands_other;
  }
  // A firmware that had accepted the configuration and now answers "not configured" in
  // kNotConfiguredToResend commands in a row was restarted: it gets the configuration again.
  // (One such command may be a corrupted one: LCM carries no checksum of its own.)
  const bool not_configured = (msg->status & mpic::torque_command_t::STATUS_NOT_CONFIGURED) != 0;
  not_configured_run_ = not_configured ? not_configured_run_ + 1 : 0;
  if (ack_received_ && ack_.accepted && not_configured_run_ >= kNotConfiguredToResend) resend_config_ = true;
  // Lockstep holds only the command answering the state; realtime and simulated the latest.
  if (answers || spec_.mode != Mode::kLockstep) {
    latest_ = *msg;
    have_latest_ = true;
  }
}

void PlantNode::on_ack(const lcm::ReceiveBuffer*, const std::string&, const mpic::config_ack_t* msg) {
  if (config_seq_ != 0 && msg->config_seq == config_seq_ && !ack_received_) {
    ack_ = *msg;
    ack_received_ = true;
  }
}

int PlantNode::configure() {
  if (config_bytes_.empty()) return kExitOk;
  const int64_t start = clock_();
  const int64_t deadline = start + s_to_ns(spec_.timeouts.config_ack_s);
  const int64_t resend = s_to_ns(spec_.timeouts.config_resend_s);
  const int data_len = static_cast<int>(config_bytes_.size());
  while (!ack_received_) {
    // Resent until answered: a firmware process started at the same time may not have
    // subscribed yet (udpm://).
    if (lcm_.publish(kChannelConfig, config_bytes_.data(), static_cast<unsigned>(data_len)) != 0)
      return fail(kExitError, "publishing the configuration on MPIC_CONFIG failed");
    const int64_t next = std::min(deadline, clock_() + resend);
    while (!ack_received_) {
      const int64_t now = clock_();
      if (now >= next) break;
      if (lcm_.handleTimeout(ms_ceil(next - now)) < 0) return fail(kExitError, "LCM receive failed");
    }
    if (!ack_received_ && clock_() >= deadline)
      return fail(kExitError, "no config_ack_t for configuration seq " + std::to_string(config_seq_) +
                                  " on MPIC_CONFIG_ACK within " + std::to_string(spec_.timeouts.config_ack_s) +
                                  " s (is the firmware node running on the same LCM URL?)");
  }
  if (!ack_.accepted) {
    stats_.config_error = ack_.error;
    stats_.config_error_name = ack_.error_name;
    return fail(kExitConfigRejected, "the firmware rejected configuration seq " + std::to_string(config_seq_) +
                                         ": error " + std::to_string(ack_.error) + " (" + ack_.error_name + ")" +
                                         (ack_.detail.empty() ? std::string() : ": " + ack_.detail));
  }
  return kExitOk;
}

void PlantNode::publish_state(const Sample& s, int64_t seq, int64_t utime_us) {
  mpic::joint_state_t m{};
  m.utime = utime_us;
  m.seq = seq;
  const int n = spec_.arm.n;
  m.num_joints = static_cast<int8_t>(n);
  for (int i = 0; i < n; ++i) {
    m.q_rad[i] = s.q_rad(i);
    m.qd_radps[i] = s.qd_radps(i);
  }
  m.fe_valid = s.wrench_valid;
  for (int a = 0; a < 3; ++a) m.fe[a] = s.wrench[0](a);
  const int nv = static_cast<int>(spec_.points.size()) - 1;
  m.num_virtual = static_cast<int8_t>(nv);
  for (int j = 0; j < nv; ++j) {
    m.fv_valid[j] = s.wrench_valid;
    for (int a = 0; a < 3; ++a) m.fv[j][a] = s.wrench[static_cast<std::size_t>(j + 1)](a);
  }
  lcm_.publish(kChannelState, &m);
}

int PlantNode::run() {
  if (ran_) return fail(kExitError, "PlantNode::run() runs once (the plant's state is consumed)");
  ran_ = true;
  // The run's rows reserved up front (up to kReserveRecordsMax): no reallocation in the loop
  // (with memory locked, a new block is populated page by page there: a 240,000-row run
  // stalled 50 ms at each one).
  const auto rows = static_cast<std::size_t>(std::min<int64_t>(spec_.steps(), kReserveRecordsMax));
  records_.reserve(rows);
  latencies_ns_.reserve(rows);
  int rc = configure();
  if (rc == kExitOk) {
    rc = spec_.mode == Mode::kLockstep   ? run_lockstep()
         : spec_.mode == Mode::kRealtime ? run_realtime()
                                         : run_simulated();
  }
  finish_stats();
  if (log_) std::fflush(log_->getFilePtr());
  if (!spec_.csv_path.empty() && !write_csv(spec_.csv_path, spec_.arm.n, records_)) {
    const int io = fail(kExitError, "cannot write " + spec_.csv_path);
    return rc == kExitOk ? io : rc;
  }
  return rc;
}

int PlantNode::run_lockstep() {
  const int64_t steps = spec_.steps();
  const int64_t wait_ns = s_to_ns(spec_.timeouts.command_s);
  const int64_t t_start = clock_();
  for (int64_t k = 0; k < steps; ++k) {
    const Sample s = sim_.sense();
    const int64_t seq = k + 1;
    awaited_seq_ = seq;
    have_fresh_ = false;
    fresh_latency_ns_ = -1;
    const int64_t bad_before = stats_.commands_bad;
    publish_ns_ = clock_();
    publish_state(s, seq, std::llround(static_cast<double>(k) * kUsPerS / spec_.rate_hz));
    ++stats_.steps;
    const int64_t deadline = publish_ns_ + wait_ns;
    while (!have_fresh_) {
      const int64_t now = clock_();
      if (now >= deadline) {
        stats_.wall_s = static_cast<double>(clock_() - t_start) * 1e-9;
        return fail(kExitError, "no torque_command_t answering state seq " + std::to_string(seq) +
                                    " within " + std::to_string(spec_.timeouts.command_s) +
                                    " s (lockstep; " + std::to_string(stats_.commands_bad - bad_before) +
                                    " bad commands in the meantime). The firmware answers no state it "
                                    "rejected (decode, size, NaN/Inf, range, seq or utime rules, "
                                    "docs/hil.md): its MPIC_TELEMETRY rejected_* counters (in the LCM "
                                    "log) say which; or no firmware node runs on this LCM URL");
      }
      // spin: poll without sleeping (yielding to anyone runnable), no wake-up latency.
      const int r = lcm_.handleTimeout(spec_.spin ? 0 : ms_ceil(deadline - now));
      if (r < 0) return fail(kExitError, "LCM receive failed");
      if (spec_.spin && r == 0) sched_yield();
    }
    send_recovery_requests();
    StepRecord r = close_period();  // fresh: the answering command arrived
    records_.push_back(r);
    if (k + 1 < steps) sim_.advance(r.tau_Nm);
  }
  awaited_seq_ = 0;
  stats_.wall_s = static_cast<double>(clock_() - t_start) * 1e-9;
  return kExitOk;
}

int PlantNode::run_realtime() {
  const int64_t steps = spec_.steps();
  const double period_ns_d = 1e9 / spec_.rate_hz;
  const int fd = lcm_.getFileno();
  const int64_t start = mono_ns();
  int64_t woke_late_ns = 0;
  for (int64_t k = 0; k < steps; ++k) {
    // How late the loop woke to the release of period k (measured on waking, before the
    // physics of the period; 0 for the first, released at the start).
    const int64_t wake_ns = woke_late_ns;
    const Sample s = sim_.sense();
    const int64_t seq = k + 1;
    awaited_seq_ = seq;
    have_fresh_ = false;
    fresh_latency_ns_ = -1;
    fresh_node_wake_ns_ = -1;
    publish_ns_ = clock_();
    publish_state(s, seq, std::llround(static_cast<double>(k) * kUsPerS / spec_.rate_hz));
    ++stats_.steps;
    // Receive until the end of the period, then sleep to it on the absolute schedule.
    const int64_t deadline = start + static_cast<int64_t>(std::llround(static_cast<double>(k + 1) * period_ns_d));
    for (;;) {
      const int64_t now = mono_ns();
      if (now >= deadline) break;
      if (fd >= 0) {
        pollfd pfd{fd, POLLIN, 0};
        const timespec left = to_timespec(deadline - now);
        const int pr = ppoll(&pfd, 1, &left, nullptr);
        if (pr < 0 && errno != EINTR) return fail(kExitError, "ppoll on the LCM socket failed");
        if (pr > 0 && lcm_.handle() < 0) return fail(kExitError, "LCM receive failed");
      } else if (lcm_.handleTimeout(ms_ceil(deadline - now)) < 0) {
        return fail(kExitError, "LCM receive failed");
      }
    }
    const timespec until = to_timespec(deadline);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &until, nullptr) == EINTR) {
    }
    woke_late_ns = mono_ns() - deadline;  // the release of period k + 1
    send_recovery_requests();
    StepRecord r = close_period();
    r.wake_ns = wake_ns;
    r.node_wake_ns = have_fresh_ ? fresh_node_wake_ns_ : -1;
    records_.push_back(r);
    if (k + 1 < steps) sim_.advance(r.tau_Nm);
  }
  awaited_seq_ = 0;
  stats_.wall_s = static_cast<double>(mono_ns() - start) * 1e-9;
  return kExitOk;
}

int PlantNode::run_simulated() {
  const int64_t steps = spec_.steps();
  const int n = spec_.arm.n;
  const int64_t t_start = clock_();
  VecN held_tau = VecN::Zero(n);  // the torque of the previous period
  for (int64_t k = 0; k < steps; ++k) {
    const Sample s = sim_.sense();
    const int64_t seq = k + 1;
    awaited_seq_ = seq;
    have_fresh_ = false;
    fresh_latency_ns_ = -1;
    publish_ns_ = clock_();
    publish_state(s, seq, std::llround(static_cast<double>(k) * kUsPerS / spec_.rate_hz));
    ++stats_.steps;
    // One process over memq://: every delivery of the period happens in these calls (handlers
    // publish more; bounded).
    for (int64_t i = 0; i < kMaxHandledPerPeriod && lcm_.handleTimeout(0) > 0; ++i) {
    }
    send_recovery_requests();
    StepRecord r = close_period();
    // A fresh command that arrived part of the way into the period: the torque held before
    // it until then (the sub-steps it covers, rounded).
    const int before =
        have_fresh_ && arrival_fraction_
            ? static_cast<int>(std::lround(std::clamp(arrival_fraction_(), 0.0, 1.0) * spec_.substeps))
            : 0;
    records_.push_back(r);
    if (k + 1 < steps) sim_.advance(held_tau, r.tau_Nm, before);
    held_tau = r.tau_Nm;
  }
  awaited_seq_ = 0;
  stats_.wall_s = static_cast<double>(clock_() - t_start) * 1e-9;
  return kExitOk;
}

StepRecord PlantNode::close_period() {
  const int n = spec_.arm.n;
  StepRecord r;
  r.t_s = sim_.t_s();
  r.q_rad = sim_.q();
  r.qd_radps = sim_.qd();
  r.tau_Nm = have_latest_ ? VecN(Eigen::Map<const Eigen::VectorXd>(latest_.tau_Nm, n)) : VecN::Zero(n);
  r.status = have_latest_ ? latest_.status : 0;
  r.faults = have_latest_ ? latest_.faults : 0;
  r.compute_ns = have_latest_ ? latest_.compute_ns : 0;
  r.latency_ns = fresh_latency_ns_;
  r.command_seq = have_latest_ ? latest_.seq : 0;
  r.fresh = have_fresh_;
  if (have_fresh_) latencies_ns_.push_back(fresh_latency_ns_);
  else ++stats_.periods_without_fresh_command;
  return r;
}

void PlantNode::send_recovery_requests() {
  if (resend_config_ && !config_bytes_.empty()) {
    resend_config_ = false;
    ++stats_.config_resends;
    lcm_.publish(kChannelConfig, config_bytes_.data(), static_cast<unsigned>(config_bytes_.size()));
  }
  if (rearm_due_) {
    rearm_due_ = false;
    mpic::mode_command_t m{};
    m.utime = std::llround(static_cast<double>(clock_()) / kNsPerUs);
    m.seq = ++stats_.rearms_sent;
    m.request = mpic::mode_command_t::REQUEST_REARM;
    lcm_.publish(kChannelMode, &m);
    std::fprintf(stderr, "mpic_plant: the firmware was in safe mode (faults 0x%x) when this run started: "
                         "re-arm requested (rearm_at_start, docs/hil.md \"Restarts\")\n",
                 static_cast<unsigned>(start_faults_));
  }
}

void PlantNode::finish_stats() {
  stats_.steps_per_s = stats_.wall_s > 0.0 ? static_cast<double>(stats_.steps) / stats_.wall_s : 0.0;
  std::vector<int64_t> v = latencies_ns_;
  std::sort(v.begin(), v.end());
  stats_.latency_p50_ns = percentile(v, 0.50);
  stats_.latency_p99_ns = percentile(v, 0.99);
  stats_.latency_max_ns = v.empty() ? -1 : v.back();
}

bool PlantNode::write_summary(const std::string& path, int rc) const {
  const RunStats& s = stats_;
  const nlohmann::json j = {
      {"exit_code", rc},
      {"error", error_},
      {"mode", mode_name(spec_.mode)},
      {"rate_hz", spec_.rate_hz},
      {"steps", s.steps},
      {"wall_s", s.wall_s},
      {"steps_per_s", s.steps_per_s},
      {"commands", s.commands},
      {"commands_other", s.commands_other},
      {"commands_bad", s.commands_bad},
      {"periods_without_fresh_command", s.periods_without_fresh_command},
      {"config_resends", s.config_resends},
      {"rearms_sent", s.rearms_sent},
      {"logged_events", s.logged_events},
      {"latency_ns", {{"p50", s.latency_p50_ns}, {"p99", s.latency_p99_ns}, {"max", s.latency_max_ns}}},
      {"config_error", s.config_error},
      {"config_error_name", s.config_error_name},
  };
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  return static_cast<bool>(out);
}

bool PlantNode::write_csv(const std::string& path, int n, const std::vector<StepRecord>& records) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fputs("t_s", f);
  for (int i = 1; i <= n; ++i) std::fprintf(f, ",q%d_rad", i);
  for (int i = 1; i <= n; ++i) std::fprintf(f, ",qd%d_radps", i);
  for (int i = 1; i <= n; ++i) std::fprintf(f, ",tau%d_Nm", i);
  std::fputs(",status,faults,compute_ns,latency_ns,command_seq,fresh,wake_ns,node_wake_ns\n", f);
  for (const auto& r : records) {
    std::fprintf(f, "%.17g", r.t_s);
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.17g", r.q_rad(i));
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.17g", r.qd_radps(i));
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.17g", r.tau_Nm(i));
    std::fprintf(f, ",%" PRId32 ",%" PRId32 ",%" PRId32 ",%" PRId64 ",%" PRId64 ",%d,%" PRId64 ",%" PRId64 "\n",
                 r.status, r.faults, r.compute_ns, r.latency_ns, r.command_seq, r.fresh ? 1 : 0, r.wake_ns,
                 r.node_wake_ns);
  }
  return std::fclose(f) == 0;
}

}  // namespace mpic::plant
