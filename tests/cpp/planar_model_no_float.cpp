// Compiles the fixed-point instantiation of the model (mpic/model/planar_kinematics.hpp,
// planar_dynamics.hpp, polar_task.hpp) with the real-number types poisoned: any use of them on the Fixed path
// is a compile error here. The standard headers the model includes come first (they use the
// types themselves); the probe is called by test_planar_dynamics.cpp.
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#if defined(__GNUC__)
#pragma GCC poison float double
#endif

#include "mpic/model/planar_dynamics.hpp"
#include "mpic/model/planar_kinematics.hpp"
#include "mpic/model/polar_task.hpp"

/// Model results of a straight six-joint arm (q = 0, qd = 0, no gravity) in Fixed<25> with
/// parameters that are exact in binary (links 1/2 m, centres 1/4 m, 3 kg, 1/4 kg m^2),
/// computed in this poisoned translation unit; checks exact values (1 when all hold).
std::uint32_t planar_model_no_float_probe() {
  namespace mm = mpic::model;
  namespace fx = mpic::fx;
  using S = fx::Fixed<25>;
  using Types = mm::ModelTypes<S>;
  constexpr int kN = 6;
  constexpr std::int32_t kLinkDen = 2;      // link length 1/2 m
  constexpr std::int32_t kComDen = 4;       // centre of mass 1/4 m from its joint
  constexpr std::int32_t kMassKg = 3;       // link mass [kg]
  constexpr std::int32_t kInertiaDen = 4;   // inertia 1/4 kg m^2
  mm::DynamicsParams<S, kN> p{};
  for (int k = 0; k < kN; ++k) {
    p.geometry.length_m[k] = S::from_ratio(1, kLinkDen);
    p.com_m[k] = S::from_ratio(1, kComDen);
    p.mass_kg[k] = Types::mass_type::from_int(kMassKg);
    p.inertia_kgm2[k] = Types::inertia_type::from_ratio(1, kInertiaDen);
  }
  const auto q = mm::Vec<S, kN>::zero();
  const auto qd = mm::Vec<Types::rate_type, kN>::zero();
  const auto d = mm::dynamics(p, q, qd);
  const auto k = mm::point_kinematics(p.geometry, q, qd,
                                      mm::LinkPoint<S>{kN, p.geometry.length_m[kN - 1]});
  // Straight along x: tip at x = 3 m, J(y, 1) = 3 m, h = 0; M_66 = m c^2 + I = 3/16 + 1/4.
  const S tip_m = S::from_ratio(kN, kLinkDen);
  const auto m66 = Types::inertia_type::from_ratio(kMassKg * kInertiaDen + kComDen * kComDen,
                                                   kComDen * kComDen * kInertiaDen);
  bool ok = k.pose(mm::kAxisX) == tip_m && k.jacobian(mm::kAxisY, 0) == tip_m &&
            k.pose(mm::kAxisY) == S{} && d.mass_matrix(kN - 1, kN - 1) == m66;
  for (int i = 0; i < kN; ++i) ok = ok && d.bias(i) == Types::torque_type{};
  // About the origin: phi = 0, r = 3 m exactly (sqrt of an exact square), J_r(1) = 0.
  const auto pol = mm::polar_kinematics(k, qd, S{}, S{}, S::from_ratio(1, kComDen));
  ok = ok && pol.pose(mm::kPolarPhi) == S{} && pol.pose(mm::kPolarR) == tip_m &&
       pol.jacobian(mm::kPolarR, 0) == S{} && !pol.near_centre;
  return ok ? 1u : 0u;
}
