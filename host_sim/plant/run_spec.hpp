// The plant simulator's run specification (JSON; format in host_sim/README.md).
#pragma once

#include "planar_arm.hpp"

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace mpic::plant {

// A bad run spec: the message names the field, e.g. "spec.rate_hz: must be > 0".
class SpecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr int kMaxPoints = 3;  // the end-effector + joint_state_t.MAX_VIRTUAL (2)

// A point of the arm: at s_m [m] from joint `link` (1..N) along link `link`.
struct PointSpec {
  int link = 0;
  double s_m = 0.0;
};

enum class Profile { kStep, kRamp, kPulse };

// An external wrench on the arm, world frame (F_x [N], F_y [N], M_z [N m]):
//   step:  W for t >= t0_s;  ramp: 0 -> W linearly over [t0_s, t1_s], W after;
//   pulse: W for t0_s <= t < t1_s.
// Applied at points[point] (point >= 0; then also measured there) or at an unmeasured point.
struct ForceSpec {
  Profile profile = Profile::kStep;
  double t0_s = 0.0;
  double t1_s = 0.0;
  Vec3 wrench = Vec3::Zero();
  int point = -1;   // index into RunSpec::points, or -1: at `where` (not measured)
  PointSpec where;  // the physical point (filled for both cases)
  Vec3 at(double t_s) const;  // the wrench at time t_s
};

enum class VelocitySensor { kTrue, kBackwardDifference };

struct SensorSpec {
  int64_t encoder_counts_per_rev = 0;  // 0: ideal; else q quantised to 2 pi / counts [rad]
  VelocitySensor velocity = VelocitySensor::kTrue;
  bool wrench_measured = true;             // false: fe_valid / fv_valid false
  std::vector<Vec3> wrench_noise_std;      // per point, Gaussian std per axis [N, N, N m]
  std::vector<Vec3> wrench_bias;           // per point, added bias per axis [N, N, N m]
  int latency_periods = 0;                 // the state published at k is the sample of k - L
};

// lockstep: each state waits for the command answering it (wall-clock timeout);
// realtime: wall-clock periods, the latest command held at each period's end;
// simulated: periods on simulated time, in one process over memq:// (every delivery happens
//   within the period's handling): the latest command held, fresh if it answers the state;
//   deterministic, for faults between the plant and the firmware (host_sim/hil/fault_link.hpp).
enum class Mode { kLockstep, kRealtime, kSimulated };

struct Timeouts {
  double config_ack_s = 2.0;     // wait for config_ack_t [s] (wall clock)
  double config_resend_s = 0.25;  // resend the configuration this often until answered [s]
  double command_s = 2.0;        // lockstep: wait for the command answering a state [s]
};

struct RunSpec {
  ArmParams arm;
  VecN q0_rad;
  VecN qd0_radps;
  double rate_hz = 1000.0;
  double duration_s = 2.0;
  int substeps = 2;
  std::vector<PointSpec> points;  // end-effector first, then the virtual end-points
  std::vector<ForceSpec> forces;
  SensorSpec sensors;
  uint64_t seed = 1;
  Mode mode = Mode::kLockstep;
  bool spin = false;        // lockstep: poll LCM without sleeping while awaiting a command
  bool rearm_at_start = true;  // the command answering state 1 in safe mode by timeout: one re-arm
  std::string config_path;  // LCM-encoded controller_config_t; empty: none sent
  std::string csv_path;     // trajectory CSV; empty: none written
  std::string log_path;     // LCM log of all channels; empty: none
  std::string lcm_url;      // empty: must be given on the command line
  Timeouts timeouts;

  // States of the run: round(duration_s * rate_hz) + 1 (t_k = k / rate_hz, k = 0..steps-1).
  int64_t steps() const;
  double period_s() const { return 1.0 / rate_hz; }
};

// Parse and check a spec; relative paths are taken from base_dir. Throws SpecError.
RunSpec parse_run_spec_text(const std::string& json_text, const std::string& base_dir);
RunSpec load_run_spec(const std::string& path);
const char* mode_name(Mode m);

}  // namespace mpic::plant
