// Double-precision planar N-link arm for the plant simulator (host only: not firmware code).
//
// Its own derivation, independent of firmware/include/mpic/model and of tools/mpic_ref/arm.py
// (which the tests compare it with), in the same conventions:
//   * joints and links 1..N; link k rotates about joint k; q_k [rad] is the angle of link k
//     relative to link k-1 (link 0 = world x axis), positive counter-clockwise;
//   * a point at s [m] from joint k along link k; com_m[k] is the centre of mass of link k;
//   * inertia_kgm2 about the centre of mass; viscous joint friction friction_Nms [N m s/rad];
//   * gravity of magnitude gravity_mps2 [m/s^2] along world -y.
// Paper (5): M(q) qdd + h(q, qd) = tau + J_e^T F_e + J_v^T F_v.
//
// M and h come from a recursive Newton-Euler pass (planar: scalar angular quantities, 2-D
// linear ones): h = RNEA(q, qd, qdd = 0) with gravity and friction, column j of M =
// RNEA(q, 0, e_j) without them.
#pragma once

#include <Eigen/Dense>

#include <array>
#include <cstddef>

namespace mpic::plant {

constexpr int kMinJoints = 2;
constexpr int kMaxJoints = 6;

// Fixed-capacity Eigen types: no heap in the integration loop.
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
using Mat3N = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxJoints>;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;  // world-frame wrench (F_x [N], F_y [N], M_z [N m])

struct ArmParams {
  int n = 0;                                  // number of joints N, 2..6
  std::array<double, kMaxJoints> length_m{};  // link lengths [m]
  std::array<double, kMaxJoints> com_m{};     // centre of mass from joint k [m]
  std::array<double, kMaxJoints> mass_kg{};   // [kg]
  std::array<double, kMaxJoints> inertia_kgm2{};  // about the centre of mass [kg m^2]
  std::array<double, kMaxJoints> friction_Nms{};  // viscous joint friction [N m s/rad]
  double gravity_mps2 = 0.0;                  // along world -y [m/s^2]
};

// Throws std::invalid_argument naming the bad parameter (e.g. "arm.mass_kg[2] must be > 0").
void validate(const ArmParams& arm);

// Forward kinematics of one configuration, shared by the dynamics and the Jacobians.
struct Frames {
  std::array<Vec2, kMaxJoints + 1> p{};   // joint positions p_1 = 0 .. p_N, and the tip [m]
  std::array<Vec2, kMaxJoints> u{};       // link directions (cos phi_k, sin phi_k)
};

class PlanarArm {
 public:
  explicit PlanarArm(const ArmParams& params);  // validates

  int n() const { return p_.n; }
  const ArmParams& params() const { return p_; }

  // Joint torques of the motion qdd at (q, qd) by recursive Newton-Euler [N m]; with_gravity /
  // with_friction select the gravity and viscous-friction terms.
  VecN inverse_dynamics(const VecN& q, const VecN& qd, const VecN& qdd, bool with_gravity,
                        bool with_friction) const;
  VecN inverse_dynamics(const Frames& f, const VecN& qd, const VecN& qdd, bool with_gravity,
                        bool with_friction) const;
  MatN mass_matrix(const VecN& q) const;                 // M(q) [kg m^2]
  MatN mass_matrix(const Frames& f) const;
  VecN bias(const VecN& q, const VecN& qd) const;        // h(q, qd) [N m]
  // qdd [rad/s^2] = M^-1 (tau - h), tau including the external torques.
  VecN forward_dynamics(const VecN& q, const VecN& qd, const VecN& tau) const;
  VecN forward_dynamics(const Frames& f, const VecN& qd, const VecN& tau) const;

  Frames frames(const VecN& q) const;
  // World position [m] of the point at s_m on link `link` (1..N).
  Vec2 point_position(const VecN& q, int link, double s_m) const;
  // (3, N) Jacobian of (x, y, phi_link) of that point: column j <= link is
  // (-(p - p_j)_y, (p - p_j)_x, 1), p_j the position of joint j; 0 beyond.
  Mat3N point_jacobian(const VecN& q, int link, double s_m) const;
  Mat3N point_jacobian(const Frames& f, int link, double s_m) const;

 private:

  ArmParams p_;
};

}  // namespace mpic::plant
