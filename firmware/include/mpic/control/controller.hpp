// The MPIC controller: the paper's three control laws in the discrete-time realisation of the
// float64 reference (tools/mpic_ref/controller.py, docs/discrete_time.md), sized at compile
// time (N joints, NV virtual end-points), templated on the scalar (float, double, Fixed).
//
// A Controller holds its compiled configuration (params.hpp; staged.hpp: the one in force and
// one accepted, applied between two steps), the slew-rate memory and the step's workspace
// (step_data.hpp).
// One control step, from q, qd and the measured forces only (no acceleration measurement),
// is the fixed list of stages in compute():
//   1. task_kinematics, task_mobility  X, J_c, J̇q̇; M(q), h(q, qd) (5); X = M^-1 J_c^T,
//                                      S = J_c M^-1 J_c^T                      task_space.hpp
//   2. end_effector_inertia            level 1's P1 = C_e^T G1^+ C_e, Lambda = S_ee^+ (41)
//                                                                                  levels.hpp
//   3. dissipation                     tau_d of (51) or (52)                  dissipation.hpp
//   4. natural_acceleration            nu = J_c M^-1 (J_c^T F_c + tau_d)       task_space.hpp
//   5. task_deviation, target_accel    the period-average targets' deviations and wanted task
//                                      accelerations a = M_eff^-1 g - J̇q̇ (55)    targets.hpp
//                                      (4 and 5: the conventional law forms the end-effector's
//                                      rows only, the law reading no other)
//   6. hierarchical | first_approach   the levels' task forces: conventional (41) or the
//                                      second approach (41)-(48) (levels.hpp); the first
//                                      approach (17)-(38) (first_approach.hpp)
//   7. joint_torque                    tau = h + tau_d + J_c^T f_c
//   8. apply_limits                    slew-rate and torque limits, last       limits.hpp
// Every rank decision is a threshold relative to the size of the matrix before projection
// (kRankRelTol); the kernels run the same instructions whatever the data (one fixed sequence
// of operations per configuration).
//
// No heap, no exceptions, no RTTI; all state in the object (static storage on the target).
#pragma once

#include <cstdint>
#include <type_traits>

#include "mpic/control/config.hpp"
#include "mpic/control/dissipation.hpp"
#include "mpic/control/first_approach.hpp"
#include "mpic/control/levels.hpp"
#include "mpic/control/limits.hpp"
#include "mpic/control/params.hpp"
#include "mpic/control/staged.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"
#include "mpic/control/targets.hpp"
#include "mpic/control/task_space.hpp"
#include "mpic/fixed/fixed.hpp"

namespace mpic::control {

/// tau = h + tau_d + J_c^T f_c, each joint one rounding of an exact sum.
template <typename S, int N, int NV>
MPIC_STAGE void joint_torque(const StepData<S, N, NV>& d, Vec<Torque<S>, N>& tau) {
  for (int k = 0; k < N; ++k) {
    linalg::Dot<S, TaskForce<S>> acc{};
    acc.add(d.dyn.bias(k));
    acc.add(d.tau_d(k));
    MPIC_UNROLL for (int i = 0; i < kTaskRows<NV>; ++i) acc.mac(d.jc(i, k), d.f_task(i));
    tau(k) = acc.template result<Torque<S>>();
  }
}

/// The stages of compute(), in order (the list at the top of this file); the law's levels
/// or the first approach are one stage, kLaw.
enum class Stage : std::uint8_t {
  kNone = 0,
  kKinematics,           ///< task_kinematics: X, J_c, J̇q̇
  kMobility,             ///< task_mobility: M(q), h, M^-1 J_c^T, S
  kEndEffectorInertia,   ///< end_effector_inertia: P1, Lambda
  kDissipation,          ///< dissipation: tau_d of (51)/(52)
  kNaturalAcceleration,  ///< natural_acceleration: nu
  kTaskDeviation,        ///< task_deviation: dX_avg, dXd_avg, Xdd^d_avg
  kTargetAcceleration,   ///< target_accel: M_eff^-1 g - J̇q̇ (not formed by the first approach)
  kLaw,                  ///< hierarchical (41)-(48) or first_approach (17)-(38): the task forces
  kJointTorque,          ///< joint_torque: tau = h + tau_d + J_c^T f_c
  kLimits,               ///< apply_limits: slew-rate and torque limits
};

constexpr const char* stage_name(Stage s) {
  switch (s) {
    case Stage::kNone: return "none";
    case Stage::kKinematics: return "task_kinematics";
    case Stage::kMobility: return "task_mobility";
    case Stage::kEndEffectorInertia: return "end_effector_inertia";
    case Stage::kDissipation: return "dissipation";
    case Stage::kNaturalAcceleration: return "natural_acceleration";
    case Stage::kTaskDeviation: return "task_deviation";
    case Stage::kTargetAcceleration: return "target_accel";
    case Stage::kLaw: return "law";
    case Stage::kJointTorque: return "joint_torque";
    case Stage::kLimits: return "apply_limits";
  }
  return "unknown";
}

/// The marks of Controller::step_marked: Marks::before_limits() is called once a step, after
/// the law's torque and before the limits (apply_limits); Marks::after_stage(stage), where
/// Marks has it, after each stage (a host diagnostic: which stage first saturated). This one
/// does nothing.
struct NoStepMarks {
  static void before_limits() {}
};

namespace detail {
template <typename Marks, typename = void>
struct HasAfterStage : std::false_type {};
template <typename Marks>
struct HasAfterStage<Marks, std::void_t<decltype(Marks::after_stage(Stage::kNone))>> : std::true_type {};

/// Marks::after_stage(s) if Marks has it; nothing (no code) otherwise.
template <typename Marks>
MPIC_STAGE void after_stage(Stage s) {
  if constexpr (HasAfterStage<Marks>::value) Marks::after_stage(s);
}
}  // namespace detail

template <typename Scalar, int N, int NV>
class Controller {
  static_assert(model::kMinJoints <= N && N <= model::kMaxJoints, "2..6 joints");
  static_assert(0 <= NV && NV <= kMaxVirtual, "0..2 virtual end-points");

 public:
  using Rate = control::Rate<Scalar>;
  using Time = control::Time<Scalar>;
  using Force = control::Force<Scalar>;
  using Torque = control::Torque<Scalar>;
  using Sample = control::Sample<Scalar, N, NV>;
  using Command = control::Command<Scalar, N>;
  using Params = control::Params<Scalar, N, NV>;

  static constexpr int kJoints = N;
  static constexpr int kVirtual = NV;

  /// Validate cfg and, if it is valid, make it the configuration of the next step (the step
  /// in progress, if any, finishes with the old one). On error the old one stays in force,
  /// and so does an accepted configuration not yet applied.
  ConfigError configure(const Config& cfg) {
    // Compiled into a staging copy first: a compilation that fails part-way (kRange) must not
    // leave half of it staged. (On the stack: configure() runs outside the control step.)
    Params staged{};
    ConfigError e = validate(cfg, &violation_);
    if (e == ConfigError::kOk) e = compile(cfg, staged, &violation_);
    rejected_ = e != ConfigError::kOk;
    if (!rejected_) stage(staged);
    return e;
  }

  /// configure() in its three parts, for a caller with checks of its own between them (the
  /// control loop): validate_config for this controller's sizes; compile_params of a
  /// validated configuration; stage the compiled parameters (in force from the next step).
  static ConfigError validate(const Config& cfg, EnvelopeViolation* why = nullptr) {
    return validate_config(cfg, N, NV, why);
  }
  static ConfigError compile(const Config& validated, Params& out, EnvelopeViolation* why = nullptr) {
    return compile_params(validated, out, why);
  }
  void stage(const Params& compiled) {
    params_.stage(compiled);
    rejected_ = false;
  }

  /// Bring a staged configuration into force now (step() and evaluate() do it first): for a
  /// caller that reads params() before the next step.
  void apply_pending() {
    if (params_.apply()) memory_.valid = false;  // between two steps: the one place a configuration changes
  }

  /// One control step with the slew-rate memory. Applies a pending configuration first.
  /// The sample must be finite (the loop's sample gate and the C ABI check it).
  void step(const Sample& s, Command& out) { step_marked<NoStepMarks>(s, out); }

  /// The same, calling Marks::before_limits() between the law and the limits (a target's
  /// timer reads: docs/link.md, "The image").
  template <typename Marks>
  void step_marked(const Sample& s, Command& out) {
    apply_pending();
    compute<Marks>(s, out, &memory_);
    if (params_.active()) {
      memory_.last_tau_Nm = out.tau_Nm;
      memory_.valid = true;
    }
  }

  /// The same computation with no memory carried (no slew-rate limit state).
  void evaluate(const Sample& s, Command& out) { evaluate_marked<NoStepMarks>(s, out); }

  /// evaluate() with Marks (step_marked's).
  template <typename Marks>
  void evaluate_marked(const Sample& s, Command& out) {
    apply_pending();
    compute<Marks>(s, out, nullptr);
  }

  /// Forget the slew-rate memory (the next step is not slew-limited against the past).
  void reset() { memory_.valid = false; }

  bool configured() const { return params_.active() || params_.pending(); }
  /// Where the last configure() found its configuration outside the envelope (kEnvelope) or
  /// a compiled parameter outside its number format (kRange); param kNone if neither
  /// (accepted, or rejected for another reason).
  const EnvelopeViolation& last_violation() const { return violation_; }
  /// The configuration in force (after apply_pending(); value-initialised before any).
  const Params& params() const { return params_.value(); }

 private:
  template <typename Marks>
  void compute(const Sample& s, Command& out, const SlewMemory<Scalar, N>* memory) {
    out.status = rejected_ ? std::uint32_t{kStatusConfigRejected} : 0u;
    out.level_rank[0] = out.level_rank[1] = 0;
    out.tau_Nm = Vec<Torque, N>::zero();
    if (!params_.active()) {
      out.status |= kStatusNotConfigured;
      return;
    }
    if constexpr (!std::is_floating_point_v<Scalar>) fx::clear_overflow();
    const Params& p = params_.value();
    StepData<Scalar, N, NV>& d = data_;
    // The link trigonometry once, for the task points and the dynamics.
    const auto motion = model::arm_motion(s.q_rad, s.qd_radps);
    task_kinematics(p, motion, s.qd_radps, d);
    detail::after_stage<Marks>(Stage::kKinematics);
    task_mobility(p, motion, s.qd_radps, d);
    detail::after_stage<Marks>(Stage::kMobility);
    end_effector_inertia(p, d);
    detail::after_stage<Marks>(Stage::kEndEffectorInertia);
    dissipation(p, s.qd_radps, d);
    detail::after_stage<Marks>(Stage::kDissipation);
    LevelRanks ranks{};
    if (p.law == Law::kConventional) {
      // (41) regulates the end-effector alone: the virtual end-points' natural and target
      // accelerations and deviations are not formed (their rows stay zero).
      constexpr int kFirst = kEndEffector<NV>;
      natural_acceleration<kFirst>(s, d);
      detail::after_stage<Marks>(Stage::kNaturalAcceleration);
      task_deviation<kFirst>(p, s, d);
      detail::after_stage<Marks>(Stage::kTaskDeviation);
      target_accel<kFirst>(p, d);
      detail::after_stage<Marks>(Stage::kTargetAcceleration);
      ranks = hierarchical(p, d);
    } else {
      natural_acceleration<0>(s, d);
      detail::after_stage<Marks>(Stage::kNaturalAcceleration);
      task_deviation<0>(p, s, d);
      detail::after_stage<Marks>(Stage::kTaskDeviation);
      if (p.law == Law::kFirst) {
        ranks = first_approach(p, d);
      } else {
        target_accel<0>(p, d);
        detail::after_stage<Marks>(Stage::kTargetAcceleration);
        ranks = hierarchical(p, d);
      }
    }
    detail::after_stage<Marks>(Stage::kLaw);
    out.level_rank[0] = ranks.level[0];
    out.level_rank[1] = ranks.level[1];
    joint_torque(d, out.tau_Nm);
    detail::after_stage<Marks>(Stage::kJointTorque);
    out.status |= flag(!d.m_ok | (d.rank_e < full_rank_of(p.pts[kEndEffector<NV>], N)), kStatusNearSingular);
    Marks::before_limits();
    apply_limits(p, memory, out.tau_Nm, out.status);
    detail::after_stage<Marks>(Stage::kLimits);
    if constexpr (!std::is_floating_point_v<Scalar>) out.status |= flag(fx::overflowed(), kStatusSaturated);
  }

  Staged<Params> params_{};
  bool rejected_ = false;  ///< the last configure() was rejected
  EnvelopeViolation violation_{};  ///< of the last configure()
  SlewMemory<Scalar, N> memory_{};
  StepData<Scalar, N, NV> data_{};  ///< the step's workspace (static storage with the object)
};

}  // namespace mpic::control
