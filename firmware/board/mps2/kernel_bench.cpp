// The benchmark image for the MPS2 boards under QEMU (docs/target.md): runs every kernel of
// firmware/bench/kernels.cpp on its fixed input sets, prints the outputs (the same `out`
// lines as the host's mpic_kernel_bench_host), the calibration of the instruction counter
// and the per-kernel instruction counts, over semihosting. Exit status 0 = all self-checks
// passed; the tests of tests/target/ check the lines.
//
// Lines (after the shared `out` lines, mpic/bench/report.hpp; bench_image.cpp writes them):
//   image <cpu>                                   first line
//   calib loop5x1000_ticks <ticks>                a 5-instruction loop run 1000 times
//   calib nops <M> <count>                        count_instructions of M `nop`s: must be M
//   calib wrap_nops <M> <count>                   the same across a forced counter wrap
//   calib overhead <ticks> <repetitions>          empty_kernel's reading (loop and call)
//   count <kernel> <set> <instructions>           per call, for each input set
//   stack <kernel> <bytes>                        stack used by one call (deepest over the sets)
//   error <text>                                  a failed self-check (exit status 1)
//   stack_used <bytes> <size>                     deepest stack use / stack size
//   done <status>                                 last line
#include "mpic/bench/kernel.hpp"
#include "mpic/bench/report.hpp"
#include "mpic/board/bench_image.hpp"
#include "mpic/board/systick.hpp"

#ifndef MPIC_TARGET_CPU
#error "MPIC_TARGET_CPU (the -mcpu name) must be defined by the build"
#endif

int main() {
  namespace image = mpic::board::bench_image;
  mpic::board::systick::start();
  image::report_image(MPIC_TARGET_CPU);
  image::report_calibration();
  const bool checks_ok = mpic::bench::report_all_outputs(image::sink);
  const bool ok = image::report_counts(mpic::bench::kernel_table()) && checks_ok;
  return image::finish(ok);
}
