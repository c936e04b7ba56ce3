// The controller's control step as benchmark kernels (mpic/bench/kernel.hpp): one kernel
// `step_<scenario>` per scenario of tools/mpic_ref/scenarios.py, whose run() is ONE
// Controller<Fixed<25>, N, NV>::step() on a probe state, shared by the host twin
// (mpic_step_bench_host) and the MPS2 image (firmware/board/mps2/step_bench.cpp, docs/target_step.md).
//
// The configurations and probe states come from the float64 reference through
// tools/gen_step_cases.py (a header generated into the build tree). prepare(set) configures the
// scenario's controller (double, outside the step), converts probe state `set` into the
// controller's Sample (raw fixed-point words) and runs two steps: the first applies the
// configuration, the second is the steady state every further run() repeats (no torque or slew
// limit is configured, so run() is idempotent). output(): the configure() result, the step's
// status, level ranks and torques (raw Q16), the first step's status and torques, and the raw
// Sample words. check(set): configure() accepted, the state fits the Sample formats, the status
// bits the state is built for are raised (NEAR_SINGULAR for the straight arm, SATURATED for
// the fast one) and no others, and the first and the steady step agree.
#pragma once

#include <cstddef>

#include "mpic/bench/kernel.hpp"
#include "mpic/bench/report.hpp"

namespace mpic::bench {

/// Probe states per scenario: 0 trajectory, 1 perturbed, 2 singular, 3 saturating.
inline constexpr std::uint32_t kStepStates = 4;

/// What a step kernel measures.
struct StepCaseInfo {
  const char* kernel;    ///< the kernel's name, step_<scenario>
  const char* scenario;  ///< fig5 ... fig12
  const char* law;       ///< conventional, first, second
  int joints;            ///< N
  int virtual_points;    ///< NV
};

struct StepCaseList {
  const StepCaseInfo* first;
  std::size_t size;
  const StepCaseInfo* begin() const { return first; }
  const StepCaseInfo* end() const { return first + size; }
};

/// The step kernels, one per scenario, in scenarios.py's order (input_sets = kStepStates).
KernelTable step_kernel_table();
/// Their descriptions, in the same order.
StepCaseList step_case_list();
/// One line per step case, "case <kernel> <scenario> <law> <N> <NV>", to sink.
void report_step_cases(Sink sink);

}  // namespace mpic::bench
