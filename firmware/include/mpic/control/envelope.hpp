// The envelope: the arms, targets and rates the firmware declares it serves (docs/envelope.md),
// checked by validate_config (config.hpp) after the structural checks. A configuration
// outside it is rejected with ConfigError::kEnvelope and an EnvelopeViolation naming the
// parameter, where it is (joint, or point and axis), its value and the limit it crossed.
// The same record says which compiled parameter did not fit its number format when
// compile_params (params.hpp) rejects a configuration with ConfigError::kRange.
// tools/mpic_ref/envelope.py draws its random configurations from the same limits
// (tests/python/test_envelope.py checks that the two agree).
//
// Configuration path only (double), never in a step.
#pragma once

#include <cstdint>

namespace mpic::control {

namespace envelope {
inline constexpr double kLengthMinM = 0.05;          ///< link length [m]
inline constexpr double kLengthMaxM = 1.0;          ///< (so at most 20:1 between the links of an arm)
inline constexpr double kMassMinKg = 0.05;           ///< link mass [kg]
inline constexpr double kMassMaxKg = 20.0;
inline constexpr double kMassRatioMax = 50.0;        ///< heaviest / lightest link of one arm
inline constexpr double kRatioRoundingRel = 1e-12;   ///< a ratio this close above its limit passes
inline constexpr double kInertiaMinKgm2 = 1e-5;      ///< inertia about the centre [kg m^2], also <= m L^2
inline constexpr double kInertiaMaxKgm2 = 5.0;
inline constexpr double kGravityMaxMps2 = 9.81;      ///< [m/s^2]
inline constexpr double kFrictionMaxNms = 5.0;       ///< viscous joint friction [N m s/rad]
inline constexpr double kTargetMassMinKg = 0.01;     ///< target inertia of a linear axis [kg] (or 0: free)
inline constexpr double kTargetMassMaxKg = 20.0;
inline constexpr double kTargetInertiaMinKgm2 = 1e-4;  ///< of an angular axis [kg m^2] (or 0: free)
inline constexpr double kTargetInertiaMaxKgm2 = 2.0;
inline constexpr double kTargetViscosityMax = 2000.0;  ///< [N s/m | N m s/rad]
inline constexpr double kTargetStiffnessMax = 20000.0; ///< [N/m | N m/rad]
inline constexpr double kDissipationMaxNms = 10.0;   ///< d of (51)/(52) [N m s/rad]
/// The explicit dissipation of (51)/(52) held over a period, v <- (1 - d dt / lambda) v on an
/// internal motion of inertia lambda, is stable for d dt / lambda <= 2; every eigenvalue of
/// M(q) is at least min_k I_k / 4 at every posture (docs/envelope.md, "Closed loop"), so
/// d <= kDissipationStepMax * kInertiaBoundFrac * min_k I_k / dt is required.
inline constexpr double kDissipationStepMax = 2.0;   ///< d dt / lambda_min(M), at most
inline constexpr double kInertiaBoundFrac = 0.25;    ///< lambda_min(M(q)) >= min_k I_k / 4
inline constexpr double kWeightMin = 0.2;            ///< a diagonal entry of W of (22) (all 0: the identity)
inline constexpr double kWeightMax = 5.0;
inline constexpr double kRateMinHz = 100.0;          ///< control rate [Hz]
inline constexpr double kRateMaxHz = 10000.0;
}  // namespace envelope

/// Which envelope limit a configuration crossed.
enum class EnvelopeParam : std::int32_t {
  kNone = 0,
  kLength,            ///< link length [m]
  kMass,              ///< link mass [kg]
  kMassRatio,         ///< heaviest / lightest link
  kInertia,           ///< link inertia about its centre of mass [kg m^2]
  kInertiaOverMl2,    ///< link inertia above m L^2 [kg m^2]
  kGravity,           ///< [m/s^2]
  kFriction,          ///< joint friction [N m s/rad]
  kTargetMass,        ///< a target inertia diagonal entry [kg | kg m^2]
  kTargetViscosity,   ///< a target viscosity diagonal entry
  kTargetStiffness,   ///< a target stiffness diagonal entry
  kDissipation,       ///< d of (51)/(52) [N m s/rad]
  kDissipationRate,   ///< d of (51)/(52) above its stable limit for the arm's inertias and the rate
  kWeight,            ///< a diagonal entry of W
  kRate,              ///< control rate [Hz]
  // Compiled parameters (params.hpp), named in a kRange rejection (EnvelopeViolation::format).
  kLinkVector,        ///< link length in the dynamics' link-vector format [m]
  kCentreOfMass,      ///< centre of mass distance from the joint [m]
  kPeriod,            ///< control period dt or dt / 2 [s]
  kPointDistance,     ///< a task point's distance along its link [m]
  kPolarCentre,       ///< a polar task's centre, world frame [m]
  kHoldTarget,        ///< a held desired task coordinate X^d [m | rad]
  kTurn,              ///< (55): radius [m], start angle [rad], 1/tf [1/s] or 1/tf^2 [1/s^2]
  kGainM,             ///< M_eff^-1 M_t, dimensionless
  kGainB,             ///< M_eff^-1 B_t [1/s]
  kGainK,             ///< M_eff^-1 K_t [1/s^2]
  kInvEffInertia,     ///< M_eff^-1 [1/kg | 1/(kg m^2)]
  kEffInertiaFactor,  ///< C with C^T C = M_eff [kg^1/2]
  kEffInertia,        ///< M_eff = M_t + dt/2 B_t + dt^2/4 K_t [kg | kg m^2]
  kFirstDm,           ///< first approach: W M_t^-1 W [1/kg]
  kFirstDb,           ///< first approach: W B_t^-1 W [m/(N s) | rad/(N m s)]
  kFirstDk,           ///< first approach: W K_t^-1 W [m/N | rad/(N m)]
  kTorqueLimit,       ///< |tau_k| limit [N m]
  kSlewLimit,         ///< slew-rate limit times dt [N m]
  kDeviationData,     ///< the compensated deviation's constants (floating point)
};

/// Where and how a configuration leaves the envelope (param kNone: it does not).
struct EnvelopeViolation {
  EnvelopeParam param;
  std::int32_t joint;  ///< 1..N for link parameters, else 0
  std::int32_t point;  ///< target points: 0 the end-effector, 1..2 the virtual end-points; else -1
  std::int32_t axis;   ///< task axis 1..3 of a target or row 1..9 of W, else 0
  double value;        ///< the configured value (a ratio for the ratio limits)
  double limit;        ///< the limit it crossed
  bool above;          ///< above a maximum (else below a minimum)
  std::int32_t column = 0;  ///< a matrix entry off the diagonal: its column 1..3 (else 0)
  bool format = false;      ///< kRange: limit is the largest magnitude of the parameter's number format
};

/// The parameter's name with its unit, for messages.
constexpr const char* envelope_param_name(EnvelopeParam p) {
  switch (p) {
    case EnvelopeParam::kNone: return "none";
    case EnvelopeParam::kLength: return "link length [m]";
    case EnvelopeParam::kMass: return "link mass [kg]";
    case EnvelopeParam::kMassRatio: return "ratio of the heaviest to the lightest link";
    case EnvelopeParam::kInertia: return "link inertia about its centre of mass [kg m^2]";
    case EnvelopeParam::kInertiaOverMl2: return "link inertia about its centre of mass [kg m^2] (at most m L^2)";
    case EnvelopeParam::kGravity: return "gravity [m/s^2]";
    case EnvelopeParam::kFriction: return "joint friction [N m s/rad]";
    case EnvelopeParam::kTargetMass: return "target inertia M [kg | kg m^2]";
    case EnvelopeParam::kTargetViscosity: return "target viscosity B [N s/m | N m s/rad]";
    case EnvelopeParam::kTargetStiffness: return "target stiffness K [N/m | N m/rad]";
    case EnvelopeParam::kDissipation: return "dissipation gain d [N m s/rad]";
    case EnvelopeParam::kDissipationRate: return "dissipation gain d [N m s/rad] (at most min_k I_k / (2 dt) for this arm and rate)";
    case EnvelopeParam::kWeight: return "weight W";
    case EnvelopeParam::kRate: return "control rate [Hz]";
    case EnvelopeParam::kLinkVector: return "link length in the dynamics' link format [m]";
    case EnvelopeParam::kCentreOfMass: return "centre of mass distance [m]";
    case EnvelopeParam::kPeriod: return "control period [s]";
    case EnvelopeParam::kPointDistance: return "task point distance along its link [m]";
    case EnvelopeParam::kPolarCentre: return "polar centre [m]";
    case EnvelopeParam::kHoldTarget: return "held task coordinate X^d [m | rad]";
    case EnvelopeParam::kTurn: return "turn (55) parameter";
    case EnvelopeParam::kGainM: return "target gain M_eff^-1 M_t";
    case EnvelopeParam::kGainB: return "target gain M_eff^-1 B_t [1/s]";
    case EnvelopeParam::kGainK: return "target gain M_eff^-1 K_t [1/s^2]";
    case EnvelopeParam::kInvEffInertia: return "inverse target inertia M_eff^-1 [1/kg | 1/(kg m^2)]";
    case EnvelopeParam::kEffInertiaFactor: return "target inertia factor C [kg^1/2]";
    case EnvelopeParam::kEffInertia: return "period-average target inertia M_eff [kg | kg m^2]";
    case EnvelopeParam::kFirstDm: return "first approach W M_t^-1 W [1/kg | 1/(kg m^2)]";
    case EnvelopeParam::kFirstDb: return "first approach W B_t^-1 W [m/(N s) | rad/(N m s)]";
    case EnvelopeParam::kFirstDk: return "first approach W K_t^-1 W [m/N | rad/(N m)]";
    case EnvelopeParam::kTorqueLimit: return "torque limit [N m]";
    case EnvelopeParam::kSlewLimit: return "slew-rate limit times dt [N m]";
    case EnvelopeParam::kDeviationData: return "compensated deviation constant";
  }
  return "unknown";
}

namespace detail {

/// v at the first crossing of [lo, hi] by x (lo <= x <= hi passes; NaN never reaches here).
inline bool outside(double x, double lo, double hi, EnvelopeViolation& v) {
  if (x < lo) {
    v.value = x;
    v.limit = lo;
    v.above = false;
    return true;
  }
  if (x > hi) {
    v.value = x;
    v.limit = hi;
    v.above = true;
    return true;
  }
  return false;
}

}  // namespace detail

}  // namespace mpic::control
