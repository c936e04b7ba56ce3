// The firmware host process's LCM adapter (host_sim/firmware_node/firmware_node.hpp) on
// memq:// in one process: garbage bytes counted as decode failures with no command,
// configurations acknowledged (accepted, or the error code with the running configuration
// unchanged), a command per accepted state answering its seq, telemetry counters and
// windows, each tick's compute time on a fake clock in its command and the telemetry (clamped
// to INT32_MAX in torque_command_t), the lockstep timeout into safe mode and the re-arm over
// MPIC_MODE, the shapes the node builds, and its command line. Lockstep runs on sample time:
// deterministic.
#include <gtest/gtest.h>

#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <thread>
#include <stdexcept>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "command_line.hpp"
#include "firmware_node.hpp"
#include "mpic/config_ack_t.hpp"
#include "mpic/controller_config_t.hpp"
#include "mpic/joint_state_t.hpp"
#include "mpic/mode_command_t.hpp"
#include "mpic/telemetry_t.hpp"
#include "mpic/torque_command_t.hpp"

namespace {

using mpic::hil::FirmwareNode;
using mpic::hil::FirmwareNodeOptions;

constexpr int kN = 3;
constexpr std::int64_t kPeriodUs = 1000;
constexpr double kLinkM = 0.4;
constexpr double kCenterX = 0.35, kCenterY = 0.45;

/// Records what the node publishes.
struct Recorder {
  std::vector<mpic::torque_command_t> commands;
  std::vector<mpic::config_ack_t> acks;
  std::vector<mpic::telemetry_t> telemetry;
  /// Plain-function subscriptions (lcm-cpp's member-pointer ones break under GCC 12's
  /// -fsanitize=vptr, see firmware_node.cpp).
  void subscribe(lcm::LCM& lcm) {
    lcm.subscribeFunction(mpic::hil::kChannelCommand,
                          +[](const lcm::ReceiveBuffer*, const std::string&, const mpic::torque_command_t* m,
                              Recorder* r) { r->commands.push_back(*m); },
                          this);
    lcm.subscribeFunction(mpic::hil::kChannelConfigAck,
                          +[](const lcm::ReceiveBuffer*, const std::string&, const mpic::config_ack_t* m,
                              Recorder* r) { r->acks.push_back(*m); },
                          this);
    lcm.subscribeFunction(mpic::hil::kChannelTelemetry,
                          +[](const lcm::ReceiveBuffer*, const std::string&, const mpic::telemetry_t* m,
                              Recorder* r) { r->telemetry.push_back(*m); },
                          this);
  }
};

/// fig12's configuration as a message (the same as test_control_loop.cpp's circle_request).
mpic::controller_config_t circle_config(std::int64_t seq) {
  mpic::controller_config_t c{};
  c.seq = seq;
  c.version = mpic::controller_config_t::VERSION;
  c.num_joints = kN;
  for (int k = 0; k < kN; ++k) {
    c.length_m[k] = kLinkM;
    c.com_m[k] = 0.2;
    c.mass_kg[k] = 3.0;
    c.inertia_kgm2[k] = 0.32;
    c.safe_damping_Nms[k] = 2.0;
    c.safe_tau_max_Nm[k] = 5.0;
  }
  c.law = mpic::controller_config_t::LAW_SECOND;
  c.rate_hz = 1000.0;
  c.d_Nms = 10.0;
  c.num_virtual = 1;
  mpic::point_config_t& e = c.end_effector;
  e.link = 3;
  e.s_m = kLinkM;
  e.dim = 2;
  e.coords = mpic::point_config_t::COORDS_POLAR;
  e.center_m[0] = kCenterX;
  e.center_m[1] = kCenterY;
  e.M[0][0] = 13.5e-3;
  e.M[1][1] = 0.2;
  e.B[0][0] = 1.25;
  e.B[1][1] = 20.0;
  e.K[0][0] = 31.25;
  e.K[1][1] = 500.0;
  e.trajectory = mpic::point_config_t::TRAJECTORY_POLAR_QUINTIC;
  e.quintic_r_m = 0.25;
  e.quintic_tf_s = 2.0;
  mpic::point_config_t& v = c.virtual_points[0];
  v.link = 2;
  v.s_m = kLinkM;
  v.dim = 2;
  v.coords = mpic::point_config_t::COORDS_CARTESIAN;
  v.M[1][1] = 0.2;
  v.B[1][1] = 20.0;
  v.K[1][1] = 500.0;
  v.trajectory = mpic::point_config_t::TRAJECTORY_HOLD;
  v.hold_X[0] = kCenterX + 0.25 - kLinkM;
  v.hold_X[1] = kCenterY;
  c.timeout_periods = 3;
  c.saturation_steps = 3;
  return c;
}

/// A valid state at the circle's start posture with a 1 N end-effector force.
mpic::joint_state_t state(std::int64_t seq, std::int64_t utime_us) {
  mpic::joint_state_t s{};
  s.seq = seq;
  s.utime = utime_us;
  s.num_joints = kN;
  const double jx = kCenterX + 0.25 - kLinkM, jy = kCenterY;
  const double d2 = jx * jx + jy * jy;
  const double q2 = -std::acos((d2 - 2 * kLinkM * kLinkM) / (2 * kLinkM * kLinkM));
  const double q1 = std::atan2(jy, jx) - std::atan2(kLinkM * std::sin(q2), kLinkM + kLinkM * std::cos(q2));
  s.q_rad[0] = q1;
  s.q_rad[1] = q2;
  s.q_rad[2] = -q1 - q2;
  s.qd_radps[0] = 0.5;
  s.fe_valid = 1;
  s.fe[0] = 1.0;
  s.num_virtual = 1;
  return s;
}

/// A fake compute clock: the port reads it before and after each tick; the tick "takes"
/// the next of durations_ns (cyclically).
struct FakeComputeClock {
  std::vector<std::int64_t> durations_ns;
  std::int64_t now_ns = 1000000;
  std::size_t reads = 0;
  std::int64_t read() {
    if (reads++ % 2 == 1) now_ns += durations_ns[(reads / 2 - 1) % durations_ns.size()];
    return now_ns;
  }
  FirmwareNode::ComputeClock clock() {
    return [this] { return read(); };
  }
};

class FirmwareNodeTest : public ::testing::Test {
 protected:
  FirmwareNodeTest() : lcm_("memq://") { rec_.subscribe(lcm_); }
  FirmwareNodeOptions options() const {
    FirmwareNodeOptions o{};
    o.joints = kN;
    o.virtual_points = 1;
    return o;
  }
  /// Handle everything queued (handlers may publish more; bounded).
  void drain() {
    for (int i = 0; i < 100000 && lcm_.handleTimeout(0) > 0; ++i) {
    }
  }
  template <typename Msg>
  void send(const char* channel, const Msg& m) {
    lcm_.publish(channel, &m);
    drain();
  }
  lcm::LCM lcm_;
  Recorder rec_;
};

TEST_F(FirmwareNodeTest, GarbageBytesOnStateAreCountedAsDecodeFailuresWithNoCommand) {
  ASSERT_TRUE(lcm_.good());
  FirmwareNode node(lcm_, options());
  send(mpic::hil::kChannelConfig, circle_config(1));
  const std::vector<std::uint8_t> garbage(64, 0xAB);
  lcm_.publish(mpic::hil::kChannelState, garbage.data(), static_cast<unsigned>(garbage.size()));
  drain();
  // A valid encoding cut short, and one with a trailing byte.
  const mpic::joint_state_t s = state(1, 0);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(s.getEncodedSize()) + 1);
  ASSERT_EQ(s.encode(buf.data(), 0, s.getEncodedSize()), s.getEncodedSize());
  lcm_.publish(mpic::hil::kChannelState, buf.data(), static_cast<unsigned>(buf.size() - 10));
  lcm_.publish(mpic::hil::kChannelState, buf.data(), static_cast<unsigned>(buf.size()));
  drain();
  EXPECT_TRUE(rec_.commands.empty());
  // The same bytes, exact: decoded and answered.
  lcm_.publish(mpic::hil::kChannelState, buf.data(), static_cast<unsigned>(buf.size() - 1));
  drain();
  ASSERT_EQ(rec_.commands.size(), 1u);
  EXPECT_EQ(rec_.commands[0].state_seq, 1);
  node.publish_final_telemetry();
  drain();
  ASSERT_EQ(rec_.telemetry.size(), 1u);
  EXPECT_EQ(rec_.telemetry[0].rejected_decode, 3);
  EXPECT_EQ(node.counters().states_received, 4);
}

/// Junk messages per flood: at least a thousand per control period on any one channel.
constexpr int kJunkPerFlood = 1000;

TEST_F(FirmwareNodeTest, AJunkFloodOnAnyChannelCostsNoValidState) {
  FirmwareNode node(lcm_, options());
  send(mpic::hil::kChannelConfig, circle_config(1));
  ASSERT_EQ(rec_.acks.size(), 1u);
  ASSERT_TRUE(rec_.acks[0].accepted);
  const std::vector<std::uint8_t> junk(48, 0x5A);
  const char* channels[] = {mpic::hil::kChannelState, mpic::hil::kChannelConfig, mpic::hil::kChannelMode,
                            "MPIC_JUNK"};
  std::int64_t seq = 0;
  for (const char* channel : channels) {
    // Per period: the flood, then the period's valid state, all queued before the node runs.
    for (int period = 0; period < 2; ++period) {
      for (int i = 0; i < kJunkPerFlood; ++i)
        lcm_.publish(channel, junk.data(), static_cast<unsigned>(junk.size()));
      ++seq;
      const mpic::joint_state_t s = state(seq, seq * kPeriodUs);
      lcm_.publish(mpic::hil::kChannelState, &s);
    }
    drain();
    ASSERT_EQ(rec_.commands.size(), static_cast<std::size_t>(seq)) << "flood on " << channel;
    EXPECT_EQ(rec_.commands.back().state_seq, seq) << "flood on " << channel;
  }
  EXPECT_EQ(node.counters().config_decode_failures, 2 * kJunkPerFlood);
  EXPECT_EQ(node.counters().mode_decode_failures, 2 * kJunkPerFlood);
  // Every junk configuration is answered by an ack (the flood's acks are the node's own
  // publications: they must not evict anything either).
  EXPECT_EQ(rec_.acks.size(), 1u + 2u * kJunkPerFlood);
  node.publish_final_telemetry();
  drain();
  ASSERT_FALSE(rec_.telemetry.empty());
  EXPECT_EQ(rec_.telemetry.back().rejected_decode, 2 * kJunkPerFlood);
  EXPECT_EQ(rec_.telemetry.back().steps, seq);
}

/// What a junk flood over UDP multicast left: commands received, the seq of the last one.
struct FloodResult {
  std::int32_t setup_ok;  ///< the private namespace was made (else: skipped)
  std::int32_t acked;
  std::int32_t commands;
  std::int64_t last_state_seq;
  std::int64_t states_received;  ///< by the node, junk included
};

/// Runs `flood` in a child process inside its own network namespace (unshare(CLONE_NEWNET),
/// loopback up, 224.0.0.0/4 routed on lo: udpm:// traffic with ttl=0 never leaves it) and
/// returns what it wrote. Root only: setup_ok = 0 elsewhere.
template <typename Fn>
FloodResult in_private_netns(Fn flood) {
  int fds[2];
  if (pipe(fds) != 0) return FloodResult{};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    FloodResult r{};
    if (unshare(CLONE_NEWNET) == 0 &&
        std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") == 0) {
      r.setup_ok = 1;
      flood(r);
    }
    const ssize_t w = write(fds[1], &r, sizeof r);
    _exit(w == static_cast<ssize_t>(sizeof r) ? 0 : 1);
  }
  close(fds[1]);
  FloodResult r{};
  const ssize_t got = read(fds[0], &r, sizeof r);
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (got != static_cast<ssize_t>(sizeof r)) return FloodResult{};
  return r;
}

/// The launcher's URL inside the namespace (tools/mpic_ref/hil.py NETNS_LCM_URL): a 2 MiB
/// socket receive buffer (the kernel's default, 208 KiB, overflowed under a 1,000-datagram
/// burst: RcvbufErrors in /proc/net/snmp, and a third of the flood and valid states lost).
constexpr const char* kNetnsUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=2097152";

TEST(FirmwareNodeUdpm, AJunkFloodOnAnyChannelCostsNoValidState) {
  constexpr int kPeriods = 3;
  const char* channels[] = {mpic::hil::kChannelState, mpic::hil::kChannelConfig, mpic::hil::kChannelMode,
                            "MPIC_JUNK"};
  for (const char* channel : channels) {
    const FloodResult r = in_private_netns([channel](FloodResult& out) {
      lcm::LCM node_lcm(kNetnsUrl), host(kNetnsUrl);
      if (!node_lcm.good() || !host.good()) return;
      Recorder rec;
      rec.subscribe(host);
      FirmwareNodeOptions o{};
      o.joints = kN;
      o.virtual_points = 1;
      FirmwareNode node(node_lcm, o);
      const auto serve = [&] {
        // Both sides handle until a quiet 100 ms (the datagrams are all sent by then).
        for (int idle = 0; idle < 10;) {
          const int a = node_lcm.handleTimeout(10), b = host.handleTimeout(0);
          idle = (a > 0 || b > 0) ? 0 : idle + 1;
        }
      };
      const mpic::controller_config_t c = circle_config(1);
      host.publish(mpic::hil::kChannelConfig, &c);
      serve();
      out.acked = static_cast<std::int32_t>(rec.acks.size());
      const std::vector<std::uint8_t> junk(48, 0x5A);
      for (int period = 1; period <= kPeriods; ++period) {
        for (int i = 0; i < kJunkPerFlood; ++i)
          host.publish(channel, junk.data(), static_cast<unsigned>(junk.size()));
        const mpic::joint_state_t s = state(period, period * kPeriodUs);
        host.publish(mpic::hil::kChannelState, &s);
        // The flood of the period arrives while the node is busy elsewhere (a control
        // period's sleep): nothing is handled until the period's valid state is in.
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        serve();
      }
      out.commands = static_cast<std::int32_t>(rec.commands.size());
      out.last_state_seq = rec.commands.empty() ? 0 : rec.commands.back().state_seq;
      out.states_received = node.counters().states_received;
    });
    if (!r.setup_ok) GTEST_SKIP() << "no private network namespace can be made here (root needed)";
    EXPECT_EQ(r.acked, 1) << "flood on " << channel;
    EXPECT_EQ(r.commands, kPeriods) << "flood on " << channel;
    EXPECT_EQ(r.last_state_seq, kPeriods) << "flood on " << channel;
    // The node saw every datagram of a flood on its state channel: none lost in the kernel.
    const bool on_state = std::string(channel) == mpic::hil::kChannelState;
    EXPECT_EQ(r.states_received, kPeriods * (on_state ? kJunkPerFlood + 1 : 1)) << "flood on " << channel;
  }
}

TEST_F(FirmwareNodeTest, ValidConfigIsAcceptedAndEachStateGetsACommandWithItsSeq) {
  FakeComputeClock fake{{1500, 2500, 3500}};
  FirmwareNode node(lcm_, options(), fake.clock());
  send(mpic::hil::kChannelConfig, circle_config(7));
  ASSERT_EQ(rec_.acks.size(), 1u);
  EXPECT_TRUE(rec_.acks[0].accepted);
  EXPECT_EQ(rec_.acks[0].error, +mpic::config_ack_t::ERROR_OK);
  EXPECT_EQ(rec_.acks[0].config_seq, 7);
  EXPECT_EQ(rec_.acks[0].error_name, "ok");
  for (int i = 1; i <= 3; ++i) send(mpic::hil::kChannelState, state(i, (i - 1) * kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const mpic::torque_command_t& c = rec_.commands[static_cast<std::size_t>(i)];
    EXPECT_EQ(c.seq, i + 1);
    EXPECT_EQ(c.state_seq, i + 1);
    EXPECT_EQ(c.utime, i * kPeriodUs);  // lockstep: sample time
    EXPECT_EQ(c.num_joints, kN);
    EXPECT_EQ(c.status & +mpic::torque_command_t::STATUS_NOT_CONFIGURED, 0);
    EXPECT_EQ(c.faults, 0);
    EXPECT_EQ(c.compute_ns, 1500 + 1000 * i);  // the fake clock around the tick
    for (int k = kN; k < +mpic::torque_command_t::MAX_JOINTS; ++k) EXPECT_EQ(c.tau_Nm[k], 0.0);
  }
  double norm = 0.0;
  for (int k = 0; k < kN; ++k) norm += std::fabs(rec_.commands[0].tau_Nm[k]);
  EXPECT_GT(norm, 1e-3);
  EXPECT_EQ(fake.reads, 6u);  // two per tick, none for the configuration
}

TEST_F(FirmwareNodeTest, ComputeTimesReachTheCommandsAndTheTelemetryWindow) {
  // 3 s does not fit torque_command_t.compute_ns (int32 [ns]): clamped there, not in the
  // telemetry. A rejected state's tick is timed too (no command, but in the window).
  FakeComputeClock fake{{1234, 5678, 3000000000, 100}};
  FirmwareNode node(lcm_, options(), fake.clock());
  send(mpic::hil::kChannelConfig, circle_config(1));
  for (int i = 1; i <= 3; ++i) send(mpic::hil::kChannelState, state(i, (i - 1) * kPeriodUs));
  auto nan = state(4, 3 * kPeriodUs);
  nan.q_rad[0] = std::nan("");
  send(mpic::hil::kChannelState, nan);
  ASSERT_EQ(rec_.commands.size(), 3u);
  EXPECT_EQ(rec_.commands[0].compute_ns, 1234);
  EXPECT_EQ(rec_.commands[1].compute_ns, 5678);
  EXPECT_EQ(rec_.commands[2].compute_ns, INT32_MAX);
  node.publish_final_telemetry();
  drain();
  ASSERT_EQ(rec_.telemetry.size(), 1u);
  const mpic::telemetry_t& t = rec_.telemetry[0];
  EXPECT_EQ(t.compute_mean_ns, (1234.0 + 5678.0 + 3000000000.0 + 100.0) / 4.0);
  EXPECT_EQ(t.compute_max_ns, 3000000000.0);
  EXPECT_EQ(t.rejected_not_finite, 1);
  // The window was taken: the next telemetry has no compute time.
  node.publish_final_telemetry();
  drain();
  ASSERT_EQ(rec_.telemetry.size(), 2u);
  EXPECT_EQ(rec_.telemetry[1].compute_mean_ns, 0.0);
  EXPECT_EQ(rec_.telemetry[1].compute_max_ns, 0.0);
}

TEST_F(FirmwareNodeTest, UnconfiguredStateIsAnsweredWithZeroTorque) {
  FirmwareNode node(lcm_, options());
  send(mpic::hil::kChannelState, state(1, 0));
  ASSERT_EQ(rec_.commands.size(), 1u);
  EXPECT_TRUE(rec_.commands[0].status & +mpic::torque_command_t::STATUS_NOT_CONFIGURED);
  for (double t : rec_.commands[0].tau_Nm) EXPECT_EQ(t, 0.0);
}

TEST_F(FirmwareNodeTest, InvalidConfigIsAnsweredWithItsErrorAndTheRunningOneStays) {
  FirmwareNode node(lcm_, options());
  // A twin on its own memq:// that only ever sees the good configuration.
  lcm::LCM lcm2("memq://");
  Recorder rec2;
  rec2.subscribe(lcm2);
  FirmwareNode twin(lcm2, options());
  const auto send2 = [&lcm2](const char* ch, const auto& m) {
    lcm2.publish(ch, &m);
    for (int i = 0; i < 1000 && lcm2.handleTimeout(0) > 0; ++i) {
    }
  };
  send(mpic::hil::kChannelConfig, circle_config(1));
  send2(mpic::hil::kChannelConfig, circle_config(1));
  send(mpic::hil::kChannelState, state(1, 0));
  send2(mpic::hil::kChannelState, state(1, 0));

  auto version = circle_config(2);
  version.version = mpic::controller_config_t::VERSION + 1;
  auto symmetric = circle_config(3);
  symmetric.end_effector.K[0][1] = 1.0;
  auto timeout = circle_config(4);
  timeout.timeout_periods = 0;
  send(mpic::hil::kChannelConfig, version);
  send(mpic::hil::kChannelConfig, symmetric);
  send(mpic::hil::kChannelConfig, timeout);
  const std::uint8_t junk[5] = {1, 2, 3, 4, 5};
  lcm_.publish(mpic::hil::kChannelConfig, junk, sizeof junk);
  drain();
  ASSERT_EQ(rec_.acks.size(), 5u);
  const std::int32_t want[5] = {0, mpic::config_ack_t::ERROR_VERSION, 6 /* not_symmetric */,
                                mpic::config_ack_t::ERROR_LOOP_SETTINGS, mpic::config_ack_t::ERROR_DECODE};
  const char* names[5] = {"ok", "version", "not_symmetric", "loop_settings", "decode"};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(rec_.acks[i].accepted != 0, i == 0) << i;
    EXPECT_EQ(rec_.acks[i].error, want[i]) << i;
    EXPECT_EQ(rec_.acks[i].error_name, names[i]) << i;
  }
  EXPECT_EQ(rec_.acks[2].config_seq, 3);
  send(mpic::hil::kChannelState, state(2, kPeriodUs));
  send2(mpic::hil::kChannelState, state(2, kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 2u);
  ASSERT_EQ(rec2.commands.size(), 2u);
  EXPECT_TRUE(rec_.commands[1].status & +mpic::torque_command_t::STATUS_CONFIG_REJECTED);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(rec_.commands[1].tau_Nm[k], rec2.commands[1].tau_Nm[k]) << k;
  node.publish_final_telemetry();
  drain();
  ASSERT_EQ(rec_.telemetry.size(), 1u);
  EXPECT_EQ(rec_.telemetry[0].config_seq, 1);
  EXPECT_EQ(rec_.telemetry[0].configs_accepted, 1);
  EXPECT_EQ(rec_.telemetry[0].configs_rejected, 4);
}

TEST_F(FirmwareNodeTest, RejectedStatesGetNoCommandAndAreCountedByReason) {
  FirmwareNode node(lcm_, options());
  send(mpic::hil::kChannelConfig, circle_config(1));
  send(mpic::hil::kChannelState, state(1, 0));
  auto nan = state(2, kPeriodUs);
  nan.qd_radps[1] = std::nan("");
  auto size = state(3, kPeriodUs);
  size.num_joints = 4;
  auto range = state(4, kPeriodUs);
  range.fe[1] = 500.0;
  send(mpic::hil::kChannelState, nan);
  send(mpic::hil::kChannelState, size);
  send(mpic::hil::kChannelState, range);
  send(mpic::hil::kChannelState, state(1, kPeriodUs));  // duplicate seq
  EXPECT_EQ(rec_.commands.size(), 1u);
  send(mpic::hil::kChannelState, state(3, 2 * kPeriodUs));  // seq counts sample instants
  ASSERT_EQ(rec_.commands.size(), 2u);
  EXPECT_EQ(rec_.commands[1].state_seq, 3);
  node.publish_final_telemetry();
  drain();
  ASSERT_EQ(rec_.telemetry.size(), 1u);
  const mpic::telemetry_t& t = rec_.telemetry[0];
  EXPECT_EQ(t.rejected_not_finite, 1);
  EXPECT_EQ(t.rejected_size, 1);
  EXPECT_EQ(t.rejected_range, 1);
  EXPECT_EQ(t.rejected_seq, 1);
  EXPECT_EQ(t.rejected_decode, 0);
  EXPECT_EQ(t.steps, 2);
  EXPECT_EQ(t.mode, +mpic::telemetry_t::MODE_RUN);
}

TEST_F(FirmwareNodeTest, TelemetryEveryHundredMillisecondsOfSampleTime) {
  FakeComputeClock fake{{700, 900}};
  FirmwareNode node(lcm_, options(), fake.clock());
  send(mpic::hil::kChannelConfig, circle_config(1));
  for (int i = 0; i < 250; ++i) send(mpic::hil::kChannelState, state(i + 1, i * kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 250u);
  ASSERT_EQ(rec_.telemetry.size(), 2u);  // at 100 ms and 200 ms of sample time
  const mpic::telemetry_t& t = rec_.telemetry[0];
  EXPECT_EQ(t.utime, 100 * kPeriodUs);
  EXPECT_EQ(t.seq, 1);
  EXPECT_EQ(t.window_steps, 101);  // states 0 .. 100 ms
  EXPECT_EQ(t.steps, 101);
  EXPECT_DOUBLE_EQ(t.period_mean_us, 1000.0);
  EXPECT_DOUBLE_EQ(t.period_min_us, 1000.0);
  EXPECT_DOUBLE_EQ(t.period_max_us, 1000.0);
  EXPECT_DOUBLE_EQ(t.period_std_us, 0.0);
  EXPECT_EQ(t.compute_mean_ns, (51 * 700.0 + 50 * 900.0) / 101.0);  // ticks 0, 2, .. 100 took 700 ns
  EXPECT_EQ(t.compute_max_ns, 900.0);
  EXPECT_EQ(t.config_seq, 1);
  EXPECT_EQ(t.overruns, 0);  // lockstep: no deadline logic
  EXPECT_EQ(rec_.telemetry[1].window_steps, 100);
  EXPECT_EQ(rec_.telemetry[1].steps, 201);
}

TEST_F(FirmwareNodeTest, LockstepTimeoutOnSampleTimeAndReArmOverMode) {
  FirmwareNode node(lcm_, options());
  send(mpic::hil::kChannelConfig, circle_config(1));
  send(mpic::hil::kChannelState, state(1, 0));
  // The next valid state comes 5 periods later: the states between were lost.
  send(mpic::hil::kChannelState, state(6, 5 * kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 2u);
  const mpic::torque_command_t& safe = rec_.commands[1];
  EXPECT_EQ(safe.faults, +mpic::torque_command_t::FAULT_SAFE_MODE | +mpic::torque_command_t::FAULT_STATE_TIMEOUT);
  EXPECT_EQ(safe.state_seq, 6);
  EXPECT_NEAR(safe.tau_Nm[0], -2.0 * 0.5, 1e-4);  // -d qd
  EXPECT_EQ(safe.tau_Nm[1], 0.0);
  mpic::mode_command_t rearm{};
  rearm.seq = 1;
  rearm.request = mpic::mode_command_t::REQUEST_REARM;
  send(mpic::hil::kChannelMode, rearm);
  send(mpic::hil::kChannelState, state(7, 6 * kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 3u);
  EXPECT_EQ(rec_.commands[2].faults, 0);
  EXPECT_EQ(rec_.commands[2].state_seq, 7);
  node.publish_final_telemetry();
  drain();
  EXPECT_EQ(rec_.telemetry.back().timeouts, 1);
  EXPECT_EQ(rec_.telemetry.back().mode, +mpic::telemetry_t::MODE_RUN);
}

TEST_F(FirmwareNodeTest, LockstepStateStampedInTheFutureMovesNoClockAndLocksNothingOut) {
  // Lockstep runs on sample time; a state stamped 1000 s ahead (seq still the next one) is
  // rejected (its utime disagrees with its seq), gets no command, and does not move the
  // loop's clock: the correct states after it are answered, no timeout.
  FirmwareNode node(lcm_, options());
  send(mpic::hil::kChannelConfig, circle_config(1));
  send(mpic::hil::kChannelState, state(1, 0));
  send(mpic::hil::kChannelState, state(2, kPeriodUs));
  send(mpic::hil::kChannelState, state(3, 1000000000));
  ASSERT_EQ(rec_.commands.size(), 2u);
  for (int i = 4; i <= 10; ++i) send(mpic::hil::kChannelState, state(i, (i - 1) * kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 9u);
  EXPECT_EQ(rec_.commands.back().state_seq, 10);
  EXPECT_EQ(rec_.commands.back().faults, 0);
  EXPECT_EQ(rec_.commands.back().utime, 9 * kPeriodUs);  // the clock never jumped
  // An extreme utime is rejected too (no command, no clock jump, no overflow).
  send(mpic::hil::kChannelState, state(11, INT64_MAX));
  send(mpic::hil::kChannelState, state(12, 11 * kPeriodUs));
  ASSERT_EQ(rec_.commands.size(), 10u);
  EXPECT_EQ(rec_.commands.back().state_seq, 12);
  node.publish_final_telemetry();
  drain();
  EXPECT_EQ(rec_.telemetry.back().timeouts, 0);
  EXPECT_EQ(rec_.telemetry.back().mode, +mpic::telemetry_t::MODE_RUN);
}

TEST_F(FirmwareNodeTest, RealtimeNodeRejectsAConfigurationOfAnotherRate) {
  FirmwareNodeOptions o = options();
  o.mode = mpic::hil::NodeMode::kRealtime;
  o.rate_hz = 2000.0;
  FirmwareNode node(lcm_, o);
  send(mpic::hil::kChannelConfig, circle_config(5));  // 1000 Hz
  ASSERT_EQ(rec_.acks.size(), 1u);
  EXPECT_FALSE(rec_.acks[0].accepted);
  EXPECT_EQ(rec_.acks[0].error, +mpic::config_ack_t::ERROR_LOOP_SETTINGS);
  EXPECT_EQ(rec_.acks[0].config_seq, 5);
  EXPECT_EQ(rec_.acks[0].error_name, "loop_settings: rate_hz differs from the node's --rate");
  auto same = circle_config(6);
  same.rate_hz = 2000.0;
  send(mpic::hil::kChannelConfig, same);
  ASSERT_EQ(rec_.acks.size(), 2u);
  EXPECT_TRUE(rec_.acks[1].accepted) << rec_.acks[1].error_name;
}

TEST_F(FirmwareNodeTest, RealtimeRunsItsTicksAndPublishesFinalTelemetry) {
  FirmwareNodeOptions o = options();
  o.mode = mpic::hil::NodeMode::kRealtime;
  o.rate_hz = 2000.0;
  FirmwareNode node(lcm_, o);
  EXPECT_EQ(node.run_realtime(nullptr, 0.0, 20), 20);
  drain();
  EXPECT_TRUE(rec_.commands.empty());  // unconfigured, no state: nothing to answer
  ASSERT_FALSE(rec_.telemetry.empty());
  EXPECT_EQ(rec_.telemetry.back().mode, +mpic::telemetry_t::MODE_UNCONFIGURED);
}

TEST_F(FirmwareNodeTest, TriggeredTicksOnEachStateAndTheWatchdogEntersSafeModeWhenTheyStop) {
  FirmwareNodeOptions o = options();
  o.mode = mpic::hil::NodeMode::kTriggered;
  FirmwareNode node(lcm_, o);
  send(mpic::hil::kChannelConfig, circle_config(1));
  ASSERT_EQ(rec_.acks.size(), 1u);
  ASSERT_TRUE(rec_.acks[0].accepted) << rec_.acks[0].error_name;
  // Three states queued: each ticks on arrival and is answered; junk never ticks.
  const std::vector<std::uint8_t> junk(48, 0x5A);
  for (int k = 1; k <= 3; ++k) {
    const mpic::joint_state_t s = state(k, k * kPeriodUs);
    lcm_.publish(mpic::hil::kChannelState, &s);
    lcm_.publish(mpic::hil::kChannelState, junk.data(), static_cast<unsigned>(junk.size()));
  }
  // Then no state: the watchdog ticks every period after the first 1.5; the timeout of
  // 3 periods passes within the first 4 of them, and safe mode answers each later one.
  constexpr std::int64_t kTicks = 3 + 8;
  EXPECT_EQ(node.run_triggered(nullptr, 0.0, kTicks), kTicks);
  drain();
  EXPECT_EQ(node.counters().watchdog_ticks, kTicks - 3);
  ASSERT_GE(rec_.commands.size(), 4u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(rec_.commands[static_cast<std::size_t>(k)].state_seq, k + 1);
    EXPECT_EQ(rec_.commands[static_cast<std::size_t>(k)].faults & mpic::torque_command_t::FAULT_SAFE_MODE, 0);
  }
  EXPECT_EQ(rec_.commands.back().state_seq, 0);  // a safe-mode command of the watchdog
  EXPECT_NE(rec_.commands.back().faults & mpic::torque_command_t::FAULT_SAFE_MODE, 0);
  EXPECT_NE(rec_.commands.back().faults & mpic::torque_command_t::FAULT_STATE_TIMEOUT, 0);
  ASSERT_FALSE(rec_.telemetry.empty());
  EXPECT_EQ(rec_.telemetry.back().rejected_decode, 3);
  EXPECT_EQ(rec_.telemetry.back().timeouts, 1);
}

/// parse_command_line's error for args ("" if they parse).
std::string command_line_error(std::vector<const char*> args) {
  args.insert(args.begin(), "node");
  mpic::hil::NodeCommandLine cl;
  std::string err;
  return mpic::hil::parse_command_line(static_cast<int>(args.size()), args.data(), cl, err) ? "" : err;
}

TEST(FirmwareNodeCommandLine, ParsesAndRejectsWithClearErrors) {
  mpic::hil::NodeCommandLine cl;
  std::string err;
  const char* ok[] = {"node", "--joints", "6", "--virtual", "1", "--lcm-url", "memq://",
                      "--mode", "realtime", "--rate", "500", "--scalar", "double", "--max-idle-s", "2", "--spin"};
  ASSERT_TRUE(mpic::hil::parse_command_line(16, ok, cl, err)) << err;
  EXPECT_EQ(cl.options.joints, 6);
  EXPECT_EQ(cl.options.virtual_points, 1);
  EXPECT_EQ(cl.lcm_url, "memq://");
  EXPECT_EQ(cl.options.mode, mpic::hil::NodeMode::kRealtime);
  EXPECT_EQ(cl.options.scalar, mpic::hil::NodeScalar::kDouble);
  EXPECT_DOUBLE_EQ(cl.options.rate_hz, 500.0);
  EXPECT_DOUBLE_EQ(cl.max_idle_s, 2.0);
  EXPECT_TRUE(cl.spin);
  EXPECT_FALSE(cl.help);
  const char* defaults[] = {"node", "--joints", "3", "--virtual", "0", "--lcm-url", "memq://"};
  ASSERT_TRUE(mpic::hil::parse_command_line(7, defaults, cl, err)) << err;
  EXPECT_EQ(cl.options.mode, mpic::hil::NodeMode::kLockstep);
  EXPECT_EQ(cl.options.scalar, mpic::hil::NodeScalar::kFixed);
  EXPECT_DOUBLE_EQ(cl.options.rate_hz, 1000.0);
  EXPECT_DOUBLE_EQ(cl.max_idle_s, 0.0);
  EXPECT_FALSE(cl.spin);
  EXPECT_EQ(cl.realtime.fifo_priority, 0);
  EXPECT_FALSE(cl.realtime.lock_memory);
  EXPECT_TRUE(cl.realtime.cpus.empty());
  const char* rt[] = {"node", "--joints", "3", "--virtual", "0", "--lcm-url", "memq://",
                      "--mode", "triggered", "--rt-priority", "80", "--cpu", "0,1"};
  ASSERT_TRUE(mpic::hil::parse_command_line(13, rt, cl, err)) << err;
  EXPECT_EQ(cl.options.mode, mpic::hil::NodeMode::kTriggered);
  EXPECT_EQ(cl.realtime.fifo_priority, 80);
  EXPECT_TRUE(cl.realtime.lock_memory);
  EXPECT_TRUE(cl.realtime.no_deep_idle);
  EXPECT_EQ(cl.realtime.cpus, (std::vector<int>{0, 1}));
  const char* help[] = {"node", "--spin", "--help", "--joints", "x"};
  ASSERT_TRUE(mpic::hil::parse_command_line(5, help, cl, err));
  EXPECT_TRUE(cl.help);

  EXPECT_EQ(command_line_error({"--joints", "6", "--virtual", "1"}), "missing --lcm-url");
  EXPECT_EQ(command_line_error({"--virtual", "1", "--lcm-url", "memq://"}), "missing --joints");
  EXPECT_EQ(command_line_error({"--joints", "3", "--lcm-url", "memq://"}), "missing --virtual");
  EXPECT_EQ(command_line_error({"--joints", "3", "--virtual", "1", "--lcm-url", ""}), "missing --lcm-url");
  EXPECT_EQ(command_line_error({"--joints", "1", "--virtual", "1", "--lcm-url", "memq://"}),
            "--joints wants an integer in 2..6, got '1'");
  EXPECT_EQ(command_line_error({"--virtual", "3"}), "--virtual wants an integer in 0..2, got '3'");
  EXPECT_EQ(command_line_error({"--mode", "fast"}), "--mode wants lockstep, realtime or triggered, got 'fast'");
  EXPECT_EQ(command_line_error({"--rt-priority", "0"}), "--rt-priority wants an integer in 1..99, got '0'");
  const std::string cpu_error = "--cpu wants CPU numbers separated by commas (e.g. 1 or 0,1), got ";
  EXPECT_EQ(command_line_error({"--joints", "3", "--virtual", "1", "--lcm-url", "memq://", "--cpu", "1,x"}),
            cpu_error + "'1,x'");
  EXPECT_EQ(command_line_error({"--joints", "3", "--virtual", "1", "--lcm-url", "memq://", "--cpu", "-1"}),
            cpu_error + "'-1'");
  EXPECT_EQ(command_line_error({"--scalar", "int"}), "--scalar wants fixed, float or double, got 'int'");
  EXPECT_EQ(command_line_error({"--rate", "0"}), "--rate wants a number in [1.000000, 100000.000000], got '0'");
  EXPECT_EQ(command_line_error({"--max-idle-s", "-1"}),
            "--max-idle-s wants a number in [0.000000, 1000000000.000000], got '-1'");
  EXPECT_EQ(command_line_error({"--joints"}), "--joints needs a value");
  EXPECT_EQ(command_line_error({"--bogus"}), "--bogus needs a value");  // the last argument: taken for an option
  EXPECT_EQ(command_line_error({"--bogus", "x"}), "unknown option '--bogus'");
  EXPECT_EQ(command_line_error({"foo"}), "unexpected argument 'foo'");
  EXPECT_EQ(command_line_error({"foo", "bar"}), "unknown option 'foo'");
  EXPECT_EQ(command_line_error({"-x"}), "unexpected argument '-x'");
}

TEST(FirmwareNodeShapes, TheNodeBuildsExactlyTheListedShapesAndNamesTheOthers) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  using mpic::hil::NodeScalar;
  for (NodeScalar s : {NodeScalar::kFixed, NodeScalar::kFloat, NodeScalar::kDouble}) {
    for (int n = 0; n <= 8; ++n) {
      for (int nv = -1; nv <= 3; ++nv) {
        FirmwareNodeOptions o{};
        o.scalar = s;
        o.joints = n;
        o.virtual_points = nv;
        const bool built = n >= 2 && n <= 6 && nv >= 0 && nv <= 2;
        if (built) {
          EXPECT_NO_THROW({ FirmwareNode node(lcm, o); }) << n << " " << nv;
          continue;
        }
        try {
          FirmwareNode node(lcm, o);
          ADD_FAILURE() << "built " << n << " " << nv;
        } catch (const std::invalid_argument& e) {
          EXPECT_EQ(std::string(e.what()),
                    std::string("no ") + mpic::host::scalar_name(s) + " control loop for " + std::to_string(n) +
                        " joints and " + std::to_string(nv) +
                        " virtual end-points (every scalar: 2..6 joints x 0..2 virtual end-points)");
        }
      }
    }
  }
}

TEST(FirmwareNodeShapes, EachShapeAnswersAStateWithItsJoints) {
  // The loop picked for (n, nv) is that shape's: an unconfigured state of n joints and nv
  // virtual end-points is answered with zero torque on n joints (a wrong shape would reject it).
  using mpic::hil::NodeScalar;
  std::vector<std::pair<NodeScalar, std::pair<int, int>>> shapes;
  for (NodeScalar s : {NodeScalar::kFixed, NodeScalar::kFloat, NodeScalar::kDouble})
    for (int n = 2; n <= 6; ++n)
      for (int nv = 0; nv <= 2; ++nv) shapes.push_back({s, {n, nv}});
  for (const auto& [scalar, shape] : shapes) {
    lcm::LCM lcm("memq://");
    Recorder rec;
    rec.subscribe(lcm);
    FirmwareNodeOptions o{};
    o.scalar = scalar;
    o.joints = shape.first;
    o.virtual_points = shape.second;
    FirmwareNode node(lcm, o);
    mpic::joint_state_t s{};
    s.seq = 1;
    s.num_joints = static_cast<std::int8_t>(shape.first);
    s.num_virtual = static_cast<std::int8_t>(shape.second);
    lcm.publish(mpic::hil::kChannelState, &s);
    for (int i = 0; i < 100 && lcm.handleTimeout(0) > 0; ++i) {
    }
    ASSERT_EQ(rec.commands.size(), 1u) << shape.first << " " << shape.second;
    EXPECT_EQ(rec.commands[0].num_joints, shape.first);
    EXPECT_EQ(rec.commands[0].state_seq, 1);
    EXPECT_TRUE(rec.commands[0].status & +mpic::torque_command_t::STATUS_NOT_CONFIGURED);
    node.publish_final_telemetry();
    for (int i = 0; i < 100 && lcm.handleTimeout(0) > 0; ++i) {
    }
    ASSERT_EQ(rec.telemetry.size(), 1u);
    EXPECT_EQ(rec.telemetry[0].rejected_size, 0);
  }
}

}  // namespace
