// The envelope: the arms, targets and rates the firmware declares it serves (docs/envelope.md),
// checked by validate_config (config.hpp) after the structural checks. A configuration
// outside it is rejected with ConfigError::kEnvelope and an EnvelopeViolation naming the
// parameter, where it is (joint, or point and axis), its value and the limit it crossed.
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
  kWeight,            ///< a diagonal entry of W
  kRate,              ///< control rate [Hz]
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
    case EnvelopeParam::kWeight: return "weight W";
    case EnvelopeParam::kRate: return "control rate [Hz]";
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
