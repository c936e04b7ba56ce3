// The statically allocated controllers of the step benchmark (firmware/bench/step_kernels.cpp
// defines them): one Controller<Scalar, N, NV> per size the scenarios use, with its Sample
// and Command, and run(), the measured work: ONE step() of that controller on its sample.
// Scalar is the fixed-point build's Fixed<25>, or float where the build defines
// MPIC_STEP_FLOAT=1 (the float peer on a Cortex-M4F and its host twin, docs/target_step.md).
// Internal to firmware/bench (step_kernels.cpp, step_cases.cpp).
#pragma once

#include "mpic/control/controller.hpp"
#include "mpic/fixed/fixed.hpp"

#ifndef MPIC_STEP_FLOAT
#define MPIC_STEP_FLOAT 0
#endif

namespace mpic::bench::step {

#if MPIC_STEP_FLOAT
/// The float build of the same step (IEEE single: an FPv4-SP FPU, or the host's SSE).
using Scalar = float;
#else
/// The firmware's scalar: angles and lengths in Q25 (docs/fixed_point.md).
using Scalar = fx::Fixed<25>;
#endif

template <int N, int NV>
struct StepSlot {
  using Controller = control::Controller<Scalar, N, NV>;
  using Sample = typename Controller::Sample;
  using Command = typename Controller::Command;

  static Controller controller;  ///< static storage (several kB): never on the stack
  static Sample sample;
  static Command command;

  /// One control step of controller on sample, into command.
  static void run();
};

template <int N, int NV>
typename StepSlot<N, NV>::Controller StepSlot<N, NV>::controller{};
template <int N, int NV>
typename StepSlot<N, NV>::Sample StepSlot<N, NV>::sample{};
template <int N, int NV>
typename StepSlot<N, NV>::Command StepSlot<N, NV>::command{};

template <int N, int NV>
void StepSlot<N, NV>::run() {
  controller.step(sample, command);
}

}  // namespace mpic::bench::step
