// The plant simulator (host_sim/plant): PlantNode's configuration handshake and lockstep loop on
// memq:// with a tiny fake firmware node in the same process (single-threaded: the fake answers
// inside PlantNode's lcm.handleTimeout calls, as the real FirmwareNode does), the round-trip
// latencies on a fake clock, the LCM log, the sensor models and the force profiles.
// Deterministic: no assertion on wall-clock time.
#include "plant_node.hpp"
#include "plant_sim.hpp"
#include "run_spec.hpp"

#include "mpic/config_ack_t.hpp"
#include "mpic/controller_config_t.hpp"
#include "mpic/joint_state_t.hpp"
#include "mpic/mode_command_t.hpp"
#include "mpic/torque_command_t.hpp"

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <stdlib.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

namespace {

using namespace mpic::plant;

constexpr double kRateHz = 1000.0;
constexpr double kStiffness_Nm_per_rad = 5.0;  // the fake's joint PD law
constexpr double kDamping_Nms = 1.0;
constexpr int32_t kFakeStatus = 8;             // echoed in every command
constexpr int32_t kFakeComputeNs = 1234;

// A directory of this test process's own (mkdtemp): build trees running the test at the same
// time never share a file.
const std::string& temp_dir() {
  static const std::string dir = [] {
    std::string pattern = ::testing::TempDir() + "/mpic_plant_test_XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) {
      ADD_FAILURE() << "mkdtemp " << pattern << " failed";
      return ::testing::TempDir();
    }
    return pattern;
  }();
  return dir;
}

std::string temp_path(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return temp_dir() + "/" + info->name() + "_" + name;
}

// A 3-joint arm, end-effector + one virtual end-point, a step force on each from t = 0.
std::string spec_json(double duration_s, const std::string& extra = "") {
  return R"({
    "arm": {"length_m": [0.4, 0.4, 0.4], "com_m": [0.2, 0.2, 0.2], "mass_kg": [3, 3, 3],
            "inertia_kgm2": [0.32, 0.32, 0.32]},
    "q0_rad": [0.5, -0.4, 0.3], "rate_hz": 1000, "duration_s": )" +
         std::to_string(duration_s) + R"(, "substeps": 2,
    "points": [{"link": 3, "s_m": 0.4}, {"link": 2, "s_m": 0.4}],
    "forces": [{"profile": "step", "t0_s": 0, "point": 0, "wrench": [-2, -2, 0]},
               {"profile": "step", "t0_s": 0, "point": 1, "wrench": [1, 2, 0]}],
    "lcm_url": "memq://")" + extra + "}";
}

void write_config(const std::string& path, int64_t seq, int n, int num_virtual) {
  mpic::controller_config_t c{};
  c.seq = seq;
  c.version = mpic::controller_config_t::VERSION;
  c.num_joints = static_cast<int8_t>(n);
  c.num_virtual = static_cast<int8_t>(num_virtual);
  c.rate_hz = kRateHz;
  std::vector<uint8_t> buf(static_cast<std::size_t>(c.getEncodedSize()));
  ASSERT_EQ(c.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(buf.data()),
                                              static_cast<std::streamsize>(buf.size()));
}

// A clock the test moves: each read advances it by 1 ns (so that waits end), the fake
// firmware by a whole number of milliseconds per answer.
struct FakeClock {
  int64_t now_ns = 5000000000;
  int64_t read() { return now_ns++; }
  PlantNode::Clock clock() {
    return [this] { return read(); };
  }
};

// Answers each state with tau = -K q - D qd (of the measured state), and configurations with
// an ack (accepted or the given error). With a FakeClock, answering state seq s takes
// think_ms(s) on it.
class FakeFirmware {
 public:
  FakeFirmware(lcm::LCM& lcm, bool accept, bool answer = true) : lcm_(lcm), accept_(accept), answer_(answer) {
    // subscribeFunction: see PlantNode's constructor (GCC's -fsanitize=vptr and lcm-cpp's
    // member-pointer subscriptions).
    subs_.push_back(lcm_.subscribeFunction(kChannelState, &FakeFirmware::state_cb, this));
    subs_.push_back(lcm_.subscribeFunction(kChannelConfig, &FakeFirmware::config_cb, this));
    subs_.push_back(lcm_.subscribeFunction(kChannelMode, &FakeFirmware::mode_cb, this));
  }
  static void mode_cb(const lcm::ReceiveBuffer*, const std::string&, const mpic::mode_command_t* m,
                      FakeFirmware* self) {
    self->modes.push_back(*m);
    if (m->request == mpic::mode_command_t::REQUEST_REARM) self->faults = 0;  // leaves safe mode
  }
  static void state_cb(const lcm::ReceiveBuffer* rb, const std::string& ch, const mpic::joint_state_t* m,
                       FakeFirmware* self) {
    self->on_state(rb, ch, m);
  }
  static void config_cb(const lcm::ReceiveBuffer* rb, const std::string& ch,
                        const mpic::controller_config_t* m, FakeFirmware* self) {
    self->on_config(rb, ch, m);
  }
  ~FakeFirmware() {
    for (auto* s : subs_) lcm_.unsubscribe(s);
  }
  void on_state(const lcm::ReceiveBuffer*, const std::string&, const mpic::joint_state_t* m) {
    states.push_back(*m);
    if (!answer_) return;
    if (clock_ != nullptr) clock_->now_ns += think_ms(m->seq) * 1000000;
    if (garbage_first_) {  // bytes that do not decode as torque_command_t: counted as bad
      const uint8_t junk[7] = {1, 2, 3, 4, 5, 6, 7};
      lcm_.publish(kChannelCommand, junk, sizeof junk);
    }
    if (stale_first_) {  // a command that answers an older state: must not be taken
      mpic::torque_command_t old{};
      old.seq = ++seq_;
      old.state_seq = m->seq - 1;
      old.num_joints = m->num_joints;
      old.tau_Nm[0] = 99.0;
      lcm_.publish(kChannelCommand, &old);
    }
    mpic::torque_command_t c{};
    c.utime = m->utime;
    c.seq = ++seq_;
    c.state_seq = m->seq;
    c.num_joints = m->num_joints;
    for (int i = 0; i < m->num_joints; ++i)
      c.tau_Nm[i] = -kStiffness_Nm_per_rad * m->q_rad[i] - kDamping_Nms * m->qd_radps[i];
    c.status = kFakeStatus;
    c.compute_ns = kFakeComputeNs;
    c.faults = faults;
    if (faults_from_seq > 0 && m->seq + 1 == faults_from_seq) faults = faults_later;
    lcm_.publish(kChannelCommand, &c);
  }
  void on_config(const lcm::ReceiveBuffer*, const std::string&, const mpic::controller_config_t* m) {
    ++configs;
    mpic::config_ack_t a{};
    a.config_seq = m->seq;
    a.accepted = accept_;
    a.error = accept_ ? 0 : 7;
    a.error_name = accept_ ? "" : "not_positive_definite";
    lcm_.publish(kChannelConfigAck, &a);
  }
  // 1..51 ms, a permutation of them over seq 1..51 (37 and 51 are coprime).
  static int64_t think_ms(int64_t seq) { return (seq - 1) * 37 % 51 + 1; }
  std::vector<mpic::joint_state_t> states;
  std::vector<mpic::mode_command_t> modes;  // requests received on MPIC_MODE
  int configs = 0;
  int32_t faults = 0;          // torque_command_t.faults of the commands (a re-arm clears it)
  int32_t faults_later = 0;    // ... and from state faults_from_seq on (0: never)
  int64_t faults_from_seq = 0;
  FakeClock* clock_ = nullptr;
  bool stale_first_ = false;
  bool garbage_first_ = false;

 private:
  lcm::LCM& lcm_;
  bool accept_, answer_;
  int64_t seq_ = 0;
  std::vector<lcm::Subscription*> subs_;
};

TEST(PlantNode, LockstepAnswersEveryStateAndLogsAllChannels) {
  const std::string cfg = temp_path("config.bin"), csv = temp_path("traj.csv"), log = temp_path("run.lcmlog");
  write_config(cfg, 42, 3, 1);
  RunSpec spec = parse_run_spec_text(spec_json(0.05), "");
  spec.config_path = cfg;
  spec.csv_path = csv;
  spec.log_path = log;
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  FakeFirmware fw(lcm, true);
  fw.stale_first_ = true;
  FakeClock clock;
  fw.clock_ = &clock;
  PlantNode node(lcm, spec, clock.clock());
  ASSERT_EQ(node.run(), kExitOk) << node.error();

  const int64_t steps = spec.steps();
  ASSERT_EQ(steps, 51);
  EXPECT_EQ(fw.configs, 1);
  ASSERT_EQ(static_cast<int64_t>(fw.states.size()), steps);
  ASSERT_EQ(static_cast<int64_t>(node.records().size()), steps);
  EXPECT_EQ(node.stats().steps, steps);
  EXPECT_EQ(node.stats().commands, 2 * steps);
  EXPECT_EQ(node.stats().commands_other, steps);  // the stale ones, never applied
  for (int64_t k = 0; k < steps; ++k) {
    const auto& st = fw.states[static_cast<std::size_t>(k)];
    const auto& r = node.records()[static_cast<std::size_t>(k)];
    EXPECT_EQ(st.seq, k + 1);
    EXPECT_EQ(st.utime, k * 1000);  // plant time k / rate [us]
    EXPECT_EQ(st.num_joints, 3);
    EXPECT_EQ(st.num_virtual, 1);
    EXPECT_TRUE(st.fe_valid);
    EXPECT_DOUBLE_EQ(st.fe[0], -2.0);
    EXPECT_DOUBLE_EQ(st.fv[0][1], 2.0);
    EXPECT_DOUBLE_EQ(r.t_s, static_cast<double>(k) / kRateHz);
    for (int i = 0; i < 3; ++i) {
      EXPECT_DOUBLE_EQ(st.q_rad[i], r.q_rad(i));  // ideal sensors: the true state
      EXPECT_DOUBLE_EQ(r.tau_Nm(i), -kStiffness_Nm_per_rad * r.q_rad(i) - kDamping_Nms * r.qd_radps(i));
    }
    EXPECT_EQ(r.status, kFakeStatus);
    EXPECT_EQ(r.compute_ns, kFakeComputeNs);
    EXPECT_EQ(r.command_seq, 2 * (k + 1));
    EXPECT_TRUE(r.fresh);
    // Publication to receipt on the plant's clock: the fake's think time (and the few
    // nanoseconds of the plant's own clock reads in between).
    EXPECT_EQ(r.latency_ns / 1000000, FakeFirmware::think_ms(k + 1)) << k << ": " << r.latency_ns;
  }
  // Sorted, the latencies are 1..51 ms: p50 the 26th, p99 the 51st (nearest rank).
  EXPECT_EQ(node.stats().latency_p50_ns / 1000000, 26);
  EXPECT_EQ(node.stats().latency_p99_ns / 1000000, 51);
  EXPECT_EQ(node.stats().latency_max_ns / 1000000, 51);

  // The state moved under the forces and the fake's law, and the CSV has every row.
  EXPECT_GT(std::fabs(node.records().back().q_rad(0) - 0.5), 1e-4);
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header,
            "t_s,q1_rad,q2_rad,q3_rad,qd1_radps,qd2_radps,qd3_radps,tau1_Nm,tau2_Nm,tau3_Nm,"
            "status,faults,compute_ns,latency_ns,command_seq,fresh,wake_ns,node_wake_ns");
  int64_t rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, steps);

  // The log, in lcm-logger format: every message of every channel, in order.
  std::map<std::string, int64_t> count;
  lcm::LogFile lf(log, "r");
  ASSERT_TRUE(lf.good());
  int64_t events = 0;
  for (const lcm::LogEvent* ev = lf.readNextEvent(); ev != nullptr; ev = lf.readNextEvent()) {
    ++count[ev->channel];
    ++events;
  }
  EXPECT_EQ(count["MPIC_CONFIG"], 1);
  EXPECT_EQ(count["MPIC_CONFIG_ACK"], 1);
  EXPECT_EQ(count["MPIC_STATE"], steps);
  EXPECT_EQ(count["MPIC_COMMAND"], 2 * steps);
  EXPECT_EQ(events, node.stats().logged_events);

  // The summary (mpic_plant --summary, mpic_hil).
  const std::string summary = temp_path("summary.json");
  ASSERT_TRUE(node.write_summary(summary, kExitOk));
  std::ifstream sj(summary);
  const std::string text((std::istreambuf_iterator<char>(sj)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"steps\": 51"), std::string::npos) << text;
  EXPECT_NE(text.find("\"mode\": \"lockstep\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"logged_events\": " + std::to_string(events)), std::string::npos) << text;
}

constexpr int32_t kSafeAfterTimeout = mpic::torque_command_t::FAULT_SAFE_MODE |
                                      mpic::torque_command_t::FAULT_STATE_TIMEOUT;

TEST(PlantNode, AFirmwareInSafeModeAtTheFirstStateGetsOneReArmRequest) {
  // A restarted plant meets a firmware that timed out while it was down (docs/hil.md,
  // "Restarts"): the command answering state 1 carries FAULT_SAFE_MODE; one re-arm follows.
  RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
  lcm::LCM lcm("memq://");
  FakeFirmware fw(lcm, true);
  fw.faults = kSafeAfterTimeout;
  PlantNode node(lcm, spec);
  ASSERT_EQ(node.run(), kExitOk) << node.error();
  ASSERT_EQ(fw.modes.size(), 1U);
  EXPECT_EQ(static_cast<int>(fw.modes[0].request), static_cast<int>(mpic::mode_command_t::REQUEST_REARM));
  EXPECT_EQ(fw.modes[0].seq, 1);
  EXPECT_EQ(node.stats().rearms_sent, 1);
  EXPECT_EQ(node.records().front().faults, kSafeAfterTimeout);
  EXPECT_EQ(node.records().back().faults, 0);  // the fake left safe mode
}

TEST(PlantNode, NoReArmWhenItIsSwitchedOffOrSafeModeComesLaterOrNotByTimeout) {
  {  // rearm_at_start false: the firmware stays in safe mode
    RunSpec spec = parse_run_spec_text(spec_json(0.01, R"(, "rearm_at_start": false)"), "");
    lcm::LCM lcm("memq://");
    FakeFirmware fw(lcm, true);
    fw.faults = kSafeAfterTimeout;
    PlantNode node(lcm, spec);
    ASSERT_EQ(node.run(), kExitOk) << node.error();
    EXPECT_TRUE(fw.modes.empty());
    EXPECT_EQ(node.stats().rearms_sent, 0);
    EXPECT_EQ(node.records().back().faults, kSafeAfterTimeout);
  }
  {  // safe mode entered during the run (state 4 on): latched, nobody re-arms it
    RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
    lcm::LCM lcm("memq://");
    FakeFirmware fw(lcm, true);
    fw.faults_later = kSafeAfterTimeout;
    fw.faults_from_seq = 4;
    PlantNode node(lcm, spec);
    ASSERT_EQ(node.run(), kExitOk) << node.error();
    EXPECT_TRUE(fw.modes.empty());
    EXPECT_EQ(node.records().back().faults, kSafeAfterTimeout);
  }
  {  // safe mode at the start, but by an operator's request (no timeout): not the plant's to clear
    RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
    lcm::LCM lcm("memq://");
    FakeFirmware fw(lcm, true);
    fw.faults = mpic::torque_command_t::FAULT_SAFE_MODE;
    PlantNode node(lcm, spec);
    ASSERT_EQ(node.run(), kExitOk) << node.error();
    EXPECT_TRUE(fw.modes.empty());
    EXPECT_EQ(node.stats().rearms_sent, 0);
  }
  EXPECT_THROW(parse_run_spec_text(spec_json(0.01, R"(, "rearm_at_start": 1)"), ""), SpecError);
}

TEST(PlantNode, CommandsThatDoNotDecodeAreCountedAsBad) {
  RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
  lcm::LCM lcm("memq://");
  FakeFirmware fw(lcm, true);
  fw.garbage_first_ = true;
  PlantNode node(lcm, spec);
  ASSERT_EQ(node.run(), kExitOk) << node.error();
  const int64_t steps = spec.steps();
  EXPECT_EQ(node.stats().commands_bad, steps);  // one undecodable message per state
  EXPECT_EQ(node.stats().commands, 2 * steps);
  for (const auto& r : node.records()) EXPECT_TRUE(r.fresh);
}

TEST(PlantNode, RejectedConfigurationExitsWithItsError) {
  const std::string cfg = temp_path("config.bin");
  write_config(cfg, 3, 3, 1);
  RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
  spec.config_path = cfg;
  lcm::LCM lcm("memq://");
  FakeFirmware fw(lcm, false);
  PlantNode node(lcm, spec);
  EXPECT_EQ(node.run(), kExitConfigRejected);
  EXPECT_NE(node.error().find("error 7 (not_positive_definite)"), std::string::npos) << node.error();
  EXPECT_EQ(node.stats().config_error, 7);
  EXPECT_TRUE(fw.states.empty());  // nothing was run
}

TEST(PlantNode, MissingCommandIsATimeoutError) {
  RunSpec spec = parse_run_spec_text(spec_json(0.01, R"(, "timeouts": {"command_s": 0.05})"), "");
  lcm::LCM lcm("memq://");
  FakeFirmware fw(lcm, true, /*answer=*/false);
  PlantNode node(lcm, spec);
  EXPECT_EQ(node.run(), kExitError);
  EXPECT_NE(node.error().find("no torque_command_t answering state seq 1"), std::string::npos) << node.error();
  // It says why that may be: the firmware answers no state it rejects; its telemetry says.
  EXPECT_NE(node.error().find("rejected"), std::string::npos) << node.error();
  EXPECT_NE(node.error().find("MPIC_TELEMETRY"), std::string::npos) << node.error();
  EXPECT_EQ(fw.states.size(), 1U);
  EXPECT_EQ(node.run(), kExitError);  // the plant's state is consumed: once per node
  EXPECT_NE(node.error().find("runs once"), std::string::npos) << node.error();
}

TEST(PlantNode, NoAckIsATimeoutError) {
  const std::string cfg = temp_path("config.bin");
  write_config(cfg, 9, 3, 1);
  RunSpec spec = parse_run_spec_text(
      spec_json(0.01, R"(, "timeouts": {"config_ack_s": 0.05, "config_resend_s": 0.01})"), "");
  spec.config_path = cfg;
  lcm::LCM lcm("memq://");  // nobody answers
  PlantNode node(lcm, spec);
  EXPECT_EQ(node.run(), kExitError);
  EXPECT_NE(node.error().find("no config_ack_t for configuration seq 9"), std::string::npos) << node.error();
}

TEST(PlantNode, ConfigurationMustMatchTheArm) {
  const std::string cfg = temp_path("config.bin");
  write_config(cfg, 1, 4, 1);
  RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
  spec.config_path = cfg;
  lcm::LCM lcm("memq://");
  EXPECT_THROW({ PlantNode node(lcm, spec); }, SpecError);
}

TEST(PlantSensors, EncoderQuantisationBackwardDifferenceLatencyBias) {
  RunSpec spec = parse_run_spec_text(spec_json(0.01, R"(, "qd0_radps": [1, -2, 0.5],
      "sensors": {"encoder_counts_per_rev": 4096, "velocity": "backward_difference",
                  "latency_periods": 2, "wrench_bias": [0.5, 0, -1]})"), "");
  PlantSim sim(spec);
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double step = kTwoPi / 4096.0;
  std::vector<VecN> q_true, q_meas;
  std::vector<Sample> got;
  for (int k = 0; k < 6; ++k) {
    q_true.push_back(sim.q());
    got.push_back(sim.sense());
    sim.advance(VecN::Zero(3));
  }
  for (int k = 0; k < 6; ++k) {
    const int src = k < 2 ? 0 : k - 2;  // latency of two periods
    const Sample& s = got[static_cast<std::size_t>(k)];
    EXPECT_DOUBLE_EQ(s.t_s, src / kRateHz);
    for (int i = 0; i < 3; ++i) {
      const double qq = std::round(q_true[static_cast<std::size_t>(src)](i) / step) * step;
      EXPECT_DOUBLE_EQ(s.q_rad(i), qq);
      EXPECT_LE(std::fabs(s.q_rad(i) - q_true[static_cast<std::size_t>(src)](i)), 0.5 * step + 1e-15);
      if (src == 0) {
        EXPECT_DOUBLE_EQ(s.qd_radps(i), spec.qd0_radps(i));  // no previous sample: true qd0
      } else {
        const double prev = std::round(q_true[static_cast<std::size_t>(src - 1)](i) / step) * step;
        EXPECT_DOUBLE_EQ(s.qd_radps(i), (qq - prev) * kRateHz);
      }
    }
    EXPECT_DOUBLE_EQ(s.wrench[0](0), -2.0 + 0.5);
    EXPECT_DOUBLE_EQ(s.wrench[0](2), -1.0);
    EXPECT_DOUBLE_EQ(s.wrench[1](1), 2.0);
  }
}

TEST(PlantSensors, WrenchNoiseIsSeededGaussian) {
  const std::string extra = R"(, "seed": 11, "sensors": {"wrench_noise_std": [0.1, 0.2, 0.0]})";
  const RunSpec spec = parse_run_spec_text(spec_json(0.01, extra), "");
  PlantSim a(spec), b(spec);
  constexpr int kSamples = 4000;
  double sum = 0.0, sum2 = 0.0;
  for (int k = 0; k < kSamples; ++k) {
    const Sample sa = a.sense(), sb = b.sense();
    EXPECT_DOUBLE_EQ(sa.wrench[1](0), sb.wrench[1](0));  // same seed, same draws
    EXPECT_DOUBLE_EQ(sa.wrench[0](2), 0.0);              // std 0: exact
    const double e = sa.wrench[0](1) - (-2.0);
    sum += e;
    sum2 += e * e;
  }
  const double mean = sum / kSamples, sd = std::sqrt(sum2 / kSamples - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.02);  // 6 sigma of the mean's estimate
  EXPECT_NEAR(sd, 0.2, 0.02);
}

TEST(PlantForces, StepRampPulseProfiles) {
  ForceSpec f;
  f.wrench = Vec3(2.0, -4.0, 1.0);
  f.t0_s = 0.1;
  f.t1_s = 0.3;
  f.profile = Profile::kStep;
  EXPECT_EQ(f.at(0.099), Vec3::Zero());
  EXPECT_EQ(f.at(0.1), f.wrench);
  f.profile = Profile::kRamp;
  EXPECT_EQ(f.at(0.1), Vec3::Zero());
  EXPECT_TRUE(f.at(0.2).isApprox(0.5 * f.wrench));
  EXPECT_EQ(f.at(0.5), f.wrench);
  f.profile = Profile::kPulse;
  EXPECT_EQ(f.at(0.05), Vec3::Zero());
  EXPECT_EQ(f.at(0.2), f.wrench);
  EXPECT_EQ(f.at(0.3), Vec3::Zero());
}

TEST(PlantForces, ExternalTorqueIsJacobianTransposeTimesWrench) {
  // A force on an unmeasured point of link 2: J^T F with J of that point, zero on joint 3.
  RunSpec spec = parse_run_spec_text(spec_json(0.01), "");
  spec.forces.clear();
  ForceSpec f;
  f.where = PointSpec{2, 0.1};
  f.wrench = Vec3(0.0, 3.0, 0.5);
  spec.forces.push_back(f);
  const PlantSim sim(spec);
  const VecN tau = sim.external_torque(spec.q0_rad, 0.0);
  const Vec2 p = sim.arm().point_position(spec.q0_rad, 2, 0.1);
  EXPECT_NEAR(tau(0), p.x() * 3.0 + 0.5, 1e-15);  // joint 1 at the origin
  const Vec2 j2 = sim.arm().point_position(spec.q0_rad, 1, 0.4);
  EXPECT_NEAR(tau(1), (p.x() - j2.x()) * 3.0 + 0.5, 1e-15);
  EXPECT_EQ(tau(2), 0.0);
}

}  // namespace
