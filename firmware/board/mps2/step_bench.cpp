// The control-step benchmark image for the MPS2 boards under QEMU (docs/target_step.md): for
// every scenario (firmware/bench/step_cases.cpp, the kernels step_<scenario>) and probe state,
// configures the statically allocated Controller<Fixed<25>, N, NV>, prints the step's outputs
// (the same `out` lines as the host's mpic_step_bench_host), then counts the instructions of
// ONE step() with the board's counter (count_instructions over 40 calls, as kernel_bench.cpp)
// and the stack of one call. Exit status 0 = all self-checks passed (tests/target/).
//
// Lines (the protocol of kernel_bench.cpp, docs/target.md, plus `case`):
//   image <cpu>
//   case <kernel> <scenario> <law> <joints> <virtual points>   one per scenario, first
//   out <kernel> <state> <index> <hex> ...                     outputs (mpic/bench/step.hpp)
//   error <kernel> <state> <text>                              a failed check: exit status 1
//   count <kernel> <state> <instructions>                      one step(), per probe state
//   stack <kernel> <bytes>                                     stack of one step()
//   stack_used <bytes> <size>
//   done <status>
// The counter's calibration is kernel_bench's (the same board code): not repeated here.
#include "mpic/bench/kernel.hpp"
#include "mpic/bench/report.hpp"
#include "mpic/bench/step.hpp"
#include "mpic/board/bench_image.hpp"
#include "mpic/board/systick.hpp"

#include <cstdint>

#ifndef MPIC_TARGET_CPU
#error "MPIC_TARGET_CPU (the -mcpu name) must be defined by the build"
#endif

int main() {
  namespace image = mpic::board::bench_image;
  mpic::board::systick::start();
  image::report_image(MPIC_TARGET_CPU);
  mpic::bench::report_step_cases(image::sink);
  const mpic::bench::KernelTable table = mpic::bench::step_kernel_table();
  const bool checks_ok = mpic::bench::report_all_outputs(image::sink, table);
  const bool ok = image::report_counts(table) && checks_ok;
  return image::finish(ok);
}
