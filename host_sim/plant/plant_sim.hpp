// The simulated arm without transport: state, RK4 with sub-steps under a held torque, the
// external forces, and the sensor models. PlantNode connects it to LCM.
#pragma once

#include "planar_arm.hpp"
#include "run_spec.hpp"

#include <cstdint>
#include <deque>
#include <random>
#include <vector>

namespace mpic::plant {

// What the sensors report at one sample instant.
struct Sample {
  double t_s = 0.0;                 // sample time [s]
  VecN q_rad;                       // encoder angles [rad]
  VecN qd_radps;                    // velocity (true or estimated) [rad/s]
  std::vector<Vec3> wrench;         // per point: measured (F_x [N], F_y [N], M_z [N m])
  bool wrench_valid = true;
};

class PlantSim {
 public:
  explicit PlantSim(const RunSpec& spec);

  const PlanarArm& arm() const { return arm_; }
  int64_t k() const { return k_; }                 // index of the current state
  double t_s() const { return static_cast<double>(k_) * period_s_; }  // t_k = k / rate [s]
  const VecN& q() const { return q_; }              // true state [rad]
  const VecN& qd() const { return qd_; }            // [rad/s]

  // The true applied external joint torque sum_i J_i(q)^T W_i(t) [N m].
  VecN external_torque(const VecN& q, double t_s) const;
  VecN external_torque(const Frames& f, double t_s) const;
  // True wrench applied at points[i] at time t_s (the sum of the forces attached to it).
  Vec3 point_wrench(std::size_t i, double t_s) const;

  // Integrate [t_k, t_k+1) with tau held (classical RK4, `substeps` steps); k -> k + 1.
  void advance(const VecN& tau_Nm);
  // The same with tau_before_Nm over the first substeps_before sub-steps and tau_after_Nm
  // over the rest (a command that arrives part of the way into the period).
  void advance(const VecN& tau_before_Nm, const VecN& tau_after_Nm, int substeps_before);

  // The sensors' reading of state k (call once per k, in order: velocity estimate and noise
  // draw depend on the history); with latency L the sample of max(k - L, 0) is returned.
  Sample sense();

 private:
  VecN qdd(const VecN& q, const VecN& qd, const VecN& tau, double t_s) const;
  VecN quantize(const VecN& q) const;

  RunSpec spec_;
  PlanarArm arm_;
  double period_s_;
  int64_t k_ = 0;
  VecN q_, qd_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::deque<Sample> history_;  // the last latency_periods + 1 samples
  VecN prev_q_meas_;
};

}  // namespace mpic::plant
