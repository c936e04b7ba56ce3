// PlantSim: RK4 of (5) with the torque held, forces through the point Jacobians at the current
// state in every stage (as tools/mpic_ref/sim.py), and the sensor models.
#include "plant_sim.hpp"

#include <cmath>

namespace mpic::plant {

namespace {
constexpr double kTwoPi = 6.283185307179586476925286766559;
}

PlantSim::PlantSim(const RunSpec& spec)
    : spec_(spec), arm_(spec.arm), period_s_(spec.period_s()), q_(spec.q0_rad),
      qd_(spec.qd0_radps), rng_(spec.seed) {}

Vec3 PlantSim::point_wrench(std::size_t i, double t_s) const {
  Vec3 w = Vec3::Zero();
  for (const auto& f : spec_.forces)
    if (f.point == static_cast<int>(i)) w += f.at(t_s);
  return w;
}

VecN PlantSim::external_torque(const VecN& q, double t_s) const {
  return external_torque(arm_.frames(q), t_s);
}

VecN PlantSim::external_torque(const Frames& fr, double t_s) const {
  VecN tau = VecN::Zero(arm_.n());
  for (const auto& f : spec_.forces) {
    const Vec3 w = f.at(t_s);
    if (w.isZero(0.0)) continue;
    tau += arm_.point_jacobian(fr, f.where.link, f.where.s_m).transpose() * w;  // (5): J^T F
  }
  return tau;
}

VecN PlantSim::qdd(const VecN& q, const VecN& qd, const VecN& tau, double t_s) const {
  const Frames fr = arm_.frames(q);  // one forward kinematics for the dynamics and the forces
  return arm_.forward_dynamics(fr, qd, tau + external_torque(fr, t_s));
}

void PlantSim::advance(const VecN& tau) { advance(tau, tau, 0); }

void PlantSim::advance(const VecN& tau_before, const VecN& tau_after, int substeps_before) {
  const double h = period_s_ / spec_.substeps;
  const double t0 = t_s();
  for (int i = 0; i < spec_.substeps; ++i) {
    const VecN& tau = i < substeps_before ? tau_before : tau_after;
    const double t = t0 + i * h;
    const VecN k1q = qd_;
    const VecN k1v = qdd(q_, qd_, tau, t);
    const VecN k2q = qd_ + 0.5 * h * k1v;
    const VecN k2v = qdd(q_ + 0.5 * h * k1q, k2q, tau, t + 0.5 * h);
    const VecN k3q = qd_ + 0.5 * h * k2v;
    const VecN k3v = qdd(q_ + 0.5 * h * k2q, k3q, tau, t + 0.5 * h);
    const VecN k4q = qd_ + h * k3v;
    const VecN k4v = qdd(q_ + h * k3q, k4q, tau, t + h);
    q_ = q_ + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
    qd_ = qd_ + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
  ++k_;
}

VecN PlantSim::quantize(const VecN& q) const {
  if (spec_.sensors.encoder_counts_per_rev == 0) return q;
  const double step = kTwoPi / static_cast<double>(spec_.sensors.encoder_counts_per_rev);
  VecN out(q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) out(i) = std::round(q(i) / step) * step;
  return out;
}

Sample PlantSim::sense() {
  const SensorSpec& se = spec_.sensors;
  Sample s;
  s.t_s = t_s();
  s.q_rad = quantize(q_);
  if (se.velocity == VelocitySensor::kTrue || k_ == 0) {
    s.qd_radps = qd_;  // the first backward difference has no previous sample: true qd0
  } else {
    s.qd_radps = (s.q_rad - prev_q_meas_) / period_s_;
  }
  prev_q_meas_ = s.q_rad;
  s.wrench_valid = se.wrench_measured;
  for (std::size_t i = 0; i < spec_.points.size(); ++i) {
    Vec3 w = point_wrench(i, s.t_s) + se.wrench_bias[i];
    for (int a = 0; a < 3; ++a)
      if (se.wrench_noise_std[i](a) > 0.0) w(a) += se.wrench_noise_std[i](a) * normal_(rng_);
    s.wrench.push_back(w);
  }
  history_.push_back(s);
  if (history_.size() > static_cast<std::size_t>(se.latency_periods) + 1) history_.pop_front();
  return history_.front();  // sample max(k - L, 0)
}

}  // namespace mpic::plant
