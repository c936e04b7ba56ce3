// The control-step profile image (tools/step_profile.py, docs/target_step.md): for every
// scenario of the step benchmark (mpic/bench/step.hpp), prepare(probe state 0), then ONE run()
// (one Controller<...>::step()) between calls of the two marker functions below. The tool runs
// it under QEMU with an instruction trace (-singlestep -d exec) and attributes the instructions
// between the markers to the controller's source lines and to functions. No counting, no `out`
// lines: the counts are mpic_step_bench's.
//
// Lines: image <cpu>, case ... (as step_bench.cpp), profile <kernel> (before its markers), done 0.
#include <cstdint>

#include "mpic/bench/kernel.hpp"
#include "mpic/bench/report.hpp"
#include "mpic/bench/step.hpp"
#include "mpic/board/bench_image.hpp"

#ifndef MPIC_TARGET_CPU
#error "MPIC_TARGET_CPU (the -mcpu name) must be defined by the build"
#endif

// The markers: distinct, never inlined, with C names the tool looks up in the trace.
extern "C" __attribute__((noinline, used)) void mpic_profile_begin(std::uint32_t index) {
  asm volatile("" : : "r"(index) : "memory");
}
extern "C" __attribute__((noinline, used)) void mpic_profile_end(std::uint32_t index) {
  asm volatile("" : : "r"(index) : "memory");
}

int main() {
  namespace image = mpic::board::bench_image;
  using mpic::bench::LineWriter;
  image::report_image(MPIC_TARGET_CPU);
  mpic::bench::report_step_cases(image::sink);
  const mpic::bench::KernelTable table = mpic::bench::step_kernel_table();
  std::uint32_t index = 0;
  for (const mpic::bench::Kernel& kernel : table) {
    LineWriter(image::sink).str("profile ").str(kernel.name).end_line();
    kernel.prepare(0);
    mpic_profile_begin(index);
    kernel.run();
    mpic_profile_end(index);
    ++index;
  }
  LineWriter(image::sink).str("done 0").end_line();
  return 0;
}
