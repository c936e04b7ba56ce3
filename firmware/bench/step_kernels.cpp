// The measured code of the step benchmark, alone in this translation unit (CMake target
// mpic_step_kernels): the controllers, samples and commands of step_slots.hpp and their run(),
// i.e. Controller<Fixed<25>, N, NV>::step() and everything it calls. Nothing here converts a
// double: the target's symbol test (tests/target/target_checks.py, symbols --image step) roots
// its call graph at the functions of this object and requires that no soft-float helper
// (__aeabi_d*, __aeabi_f*) and no FP instruction is reachable. configure() is instantiated
// elsewhere (step_cases.cpp), where double is allowed.
#include "step_slots.hpp"

#include "mpic/bench/step_cases.hpp"  // generated: MPIC_STEP_CONTROLLERS

namespace mpic::bench::step {

// One explicit instantiation per controller size the scenarios use (N, NV).
#define MPIC_STEP_INSTANTIATE(n, nv) template struct StepSlot<n, nv>;
MPIC_STEP_CONTROLLERS(MPIC_STEP_INSTANTIATE)
#undef MPIC_STEP_INSTANTIATE

}  // namespace mpic::bench::step
