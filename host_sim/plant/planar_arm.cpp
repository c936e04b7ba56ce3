// Planar arm dynamics by recursive Newton-Euler (see planar_arm.hpp).
#include "planar_arm.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace mpic::plant {
namespace {

// z component of the planar cross product a x b.
double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

std::string at(const char* name, int k) { return std::string("arm.") + name + "[" + std::to_string(k) + "]"; }

}  // namespace

void validate(const ArmParams& a) {
  require(a.n >= kMinJoints && a.n <= kMaxJoints,
          "arm: the number of joints must be " + std::to_string(kMinJoints) + ".." +
              std::to_string(kMaxJoints) + ", got " + std::to_string(a.n));
  for (int i = 0; i < a.n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    require(std::isfinite(a.length_m[k]) && a.length_m[k] > 0.0, at("length_m", i) + " must be finite and > 0");
    require(std::isfinite(a.mass_kg[k]) && a.mass_kg[k] > 0.0, at("mass_kg", i) + " must be finite and > 0");
    require(std::isfinite(a.com_m[k]) && a.com_m[k] >= 0.0 && a.com_m[k] <= a.length_m[k],
            at("com_m", i) + " must lie on the link (0..length_m)");
    require(std::isfinite(a.inertia_kgm2[k]) && a.inertia_kgm2[k] >= 0.0,
            at("inertia_kgm2", i) + " must be finite and >= 0");
    require(std::isfinite(a.friction_Nms[k]) && a.friction_Nms[k] >= 0.0,
            at("friction_Nms", i) + " must be finite and >= 0");
  }
  require(std::isfinite(a.gravity_mps2) && a.gravity_mps2 >= 0.0,
          "arm.gravity_mps2 must be finite and >= 0");
}

PlanarArm::PlanarArm(const ArmParams& params) : p_(params) { validate(p_); }

Frames PlanarArm::frames(const VecN& q) const {
  Frames f;
  double angle = 0.0;
  f.p[0] = Vec2::Zero();
  for (int i = 0; i < p_.n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    angle += q(i);
    f.u[k] = Vec2(std::cos(angle), std::sin(angle));
    f.p[k + 1] = f.p[k] + p_.length_m[k] * f.u[k];
  }
  return f;
}

VecN PlanarArm::inverse_dynamics(const VecN& q, const VecN& qd, const VecN& qdd,
                                 bool with_gravity, bool with_friction) const {
  return inverse_dynamics(frames(q), qd, qdd, with_gravity, with_friction);
}

VecN PlanarArm::inverse_dynamics(const Frames& fr, const VecN& qd, const VecN& qdd,
                                 bool with_gravity, bool with_friction) const {
  const int n = p_.n;
  std::array<Vec2, kMaxJoints> a_com{};    // absolute acceleration of each centre of mass [m/s^2]
  std::array<double, kMaxJoints> alpha{};  // absolute angular acceleration [rad/s^2]
  // Forward pass. Gravity as an upward acceleration g of the base (equivalent to -g y on
  // every link).
  Vec2 a_joint(0.0, with_gravity ? p_.gravity_mps2 : 0.0);
  double omega = 0.0, acc = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    omega += qd(i);
    acc += qdd(i);
    const Vec2& u = fr.u[k];
    const Vec2 nrm(-u.y(), u.x());
    const Vec2 rel = acc * nrm - omega * omega * u;  // acceleration per metre along the link
    a_com[k] = a_joint + p_.com_m[k] * rel;
    a_joint += p_.length_m[k] * rel;
    alpha[k] = acc;
  }
  // Backward pass: f = force of link k-1 on link k at joint k [N], mu = moment about joint k
  // [N m].
  VecN tau(n);
  Vec2 f = Vec2::Zero();
  double mu = 0.0;
  for (int i = n - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec2 ma = p_.mass_kg[k] * a_com[k];
    mu = p_.inertia_kgm2[k] * alpha[k] + mu + cross(p_.com_m[k] * fr.u[k], ma) +
         cross(p_.length_m[k] * fr.u[k], f);
    f = ma + f;
    tau(i) = mu + (with_friction ? p_.friction_Nms[k] * qd(i) : 0.0);
  }
  return tau;
}

MatN PlanarArm::mass_matrix(const VecN& q) const { return mass_matrix(frames(q)); }

MatN PlanarArm::mass_matrix(const Frames& fr) const {
  const int n = p_.n;
  MatN M(n, n);
  // Column j = RNEA(q, qd = 0, qdd = e_j) without gravity and friction: links before j do not
  // move, links from j on turn with unit angular acceleration about joint j.
  for (int j = 0; j < n; ++j) {
    std::array<Vec2, kMaxJoints> a_com;
    a_com.fill(Vec2::Zero());  // (Eigen's default constructor leaves a vector uninitialised)
    Vec2 a_joint = Vec2::Zero();
    for (int i = j; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const Vec2 nrm(-fr.u[k].y(), fr.u[k].x());
      a_com[k] = a_joint + p_.com_m[k] * nrm;
      a_joint += p_.length_m[k] * nrm;
    }
    Vec2 f = Vec2::Zero();
    double mu = 0.0;
    for (int i = n - 1; i >= 0; --i) {
      const auto k = static_cast<std::size_t>(i);
      const Vec2 ma = p_.mass_kg[k] * a_com[k];
      mu = (i >= j ? p_.inertia_kgm2[k] : 0.0) + mu + cross(p_.com_m[k] * fr.u[k], ma) +
           cross(p_.length_m[k] * fr.u[k], f);
      f = ma + f;
      M(i, j) = mu;
    }
  }
  return 0.5 * (M + M.transpose());  // symmetric to rounding
}

VecN PlanarArm::bias(const VecN& q, const VecN& qd) const {
  return inverse_dynamics(q, qd, VecN::Zero(p_.n), true, true);
}

VecN PlanarArm::forward_dynamics(const VecN& q, const VecN& qd, const VecN& tau) const {
  return forward_dynamics(frames(q), qd, tau);
}

VecN PlanarArm::forward_dynamics(const Frames& fr, const VecN& qd, const VecN& tau) const {
  const int n = p_.n;
  const MatN M = mass_matrix(fr);
  const VecN b = tau - inverse_dynamics(fr, qd, VecN::Zero(n), true, true);
  // Cholesky M = L L^T (M is symmetric positive definite), then two triangular solves.
  double L[kMaxJoints][kMaxJoints] = {};
  for (int j = 0; j < n; ++j) {
    double d = M(j, j);
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0.0)) throw std::runtime_error("plant: M(q) is not positive definite");
    L[j][j] = std::sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      double v = M(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v / L[j][j];
    }
  }
  double y[kMaxJoints] = {};
  for (int i = 0; i < n; ++i) {
    double v = b(i);
    for (int k = 0; k < i; ++k) v -= L[i][k] * y[k];
    y[i] = v / L[i][i];
  }
  VecN x(n);
  for (int i = n - 1; i >= 0; --i) {
    double v = y[i];
    for (int k = i + 1; k < n; ++k) v -= L[k][i] * x(k);
    x(i) = v / L[i][i];
  }
  return x;
}

Vec2 PlanarArm::point_position(const VecN& q, int link, double s_m) const {
  const Frames fr = frames(q);
  const auto k = static_cast<std::size_t>(link - 1);
  return fr.p[k] + s_m * fr.u[k];
}

Mat3N PlanarArm::point_jacobian(const VecN& q, int link, double s_m) const {
  return point_jacobian(frames(q), link, s_m);
}

Mat3N PlanarArm::point_jacobian(const Frames& fr, int link, double s_m) const {
  const auto k = static_cast<std::size_t>(link - 1);
  const Vec2 pt = fr.p[k] + s_m * fr.u[k];
  Mat3N J = Mat3N::Zero(3, p_.n);
  for (int j = 0; j < link; ++j) {
    const Vec2 r = pt - fr.p[static_cast<std::size_t>(j)];
    J(0, j) = -r.y();
    J(1, j) = r.x();
    J(2, j) = 1.0;
  }
  return J;
}

}  // namespace mpic::plant
