// The parts the MPS2 benchmark images share (mpic/board/bench_image.hpp): calibration of the
// instruction counter, the count/stack loop over a kernel table, the closing lines.
// docs/target.md explains why the counts are exact.
#include "mpic/board/bench_image.hpp"

#include <cstdint>

#include "mpic/bench/report.hpp"
#include "mpic/board/instruction_count.hpp"
#include "mpic/board/semihosting.hpp"
#include "mpic/board/startup.hpp"
#include "mpic/board/systick.hpp"

namespace mpic::board::bench_image {

namespace {

using mpic::bench::LineWriter;
namespace systick = mpic::board::systick;

/// Calls of a kernel per reading: one tick's worth, so that one tick is one instruction per call.
constexpr std::uint32_t kRepetitions = systick::kInstructionsPerTick;

// ---- calibration ------------------------------------------------------------------------------
/// The calibration loop: 1000 passes of a 5-instruction loop (3 nop, subs, bne), 5000
/// instructions that the SysTick count must reproduce (docs/target.md, "Calibration").
constexpr std::uint32_t kCalibrationIterations = 1000;

std::uint32_t calibration_loop_ticks() {
  const std::uint32_t start = systick::wait_for_tick_edge();
  std::uint32_t n = kCalibrationIterations;
  asm volatile(
      "1:\n\t"
      "nop\n\t"
      "nop\n\t"
      "nop\n\t"
      "subs %0, %0, #1\n\t"
      "bne 1b"
      : "+r"(n)
      :
      : "cc");
  return systick::elapsed_ticks(start, systick::now());
}

/// Exactly M instructions (`nop`) more than empty_kernel().
template <unsigned M>
void nops() {
  asm volatile(".rept %c0\n\tnop\n\t.endr" : : "i"(M));
}

struct CalibrationKernel {
  unsigned instructions;
  mpic::board::KernelFunction function;
};
// Around the tick length (40) and beyond, so that every phase of the counter is met.
constexpr CalibrationKernel kCalibrationKernels[] = {
    {0, nops<0>},   {1, nops<1>},   {2, nops<2>},   {3, nops<3>},     {5, nops<5>},
    {7, nops<7>},   {13, nops<13>}, {39, nops<39>}, {40, nops<40>},   {41, nops<41>},
    {79, nops<79>}, {81, nops<81>}, {97, nops<97>}, {250, nops<250>}, {1000, nops<1000>},
};
constexpr unsigned kWrapCheckInstructions = 97;

/// Stack bytes one call of kernel uses below the caller's stack pointer (startup.hpp).
std::uint32_t kernel_stack_bytes(mpic::board::KernelFunction kernel) {
  const std::uint32_t depth = mpic::board::stack_depth_bytes();
  mpic::board::repaint_free_stack();
  kernel();
  return mpic::board::stack_used_since_repaint_bytes() - depth;
}

}  // namespace

void sink(const char* text) { mpic::board::semihosting::write0(text); }

void report_image(const char* cpu) { LineWriter(sink).str("image ").str(cpu).end_line(); }

void report_calibration() {
  LineWriter(sink).str("calib loop5x1000_ticks ").dec(calibration_loop_ticks()).end_line();
  for (const CalibrationKernel& k : kCalibrationKernels) {
    const auto count = count_instructions<kRepetitions>(k.function);
    LineWriter(sink).str("calib nops ").dec(k.instructions).str(" ").dec(count.per_call).end_line();
  }
  // The same reading across a wrap of the 24-bit counter (measure_ticks_across_wrap).
  const std::uint32_t wrap_ticks =
      mpic::board::measure_ticks_across_wrap(nops<kWrapCheckInstructions>, kRepetitions);
  const std::uint32_t base_ticks =
      mpic::board::measure_ticks_across_wrap(mpic::board::empty_kernel, kRepetitions);
  LineWriter(sink)
      .str("calib wrap_nops ")
      .dec(kWrapCheckInstructions)
      .str(" ")
      .dec((wrap_ticks - base_ticks) * systick::kInstructionsPerTick / kRepetitions)
      .end_line();
  const std::uint32_t overhead =
      mpic::board::measure_ticks(mpic::board::empty_kernel, kRepetitions);
  LineWriter(sink).str("calib overhead ").dec(overhead).str(" ").dec(kRepetitions).end_line();
}

bool report_counts(mpic::bench::KernelTable table) {
  bool ok = true;
  for (const mpic::bench::Kernel& kernel : table) {
    std::uint32_t stack_bytes = 0;
    for (std::uint32_t set = 0; set < table.input_sets; ++set) {
      kernel.prepare(set);
      kernel.run();
      const std::uint32_t expected = mpic::bench::output_hash(kernel.output());
      const auto count = count_instructions<kRepetitions>(kernel.run);
      LineWriter(sink)
          .str("count ").str(kernel.name).str(" ").dec(set).str(" ").dec(count.per_call)
          .end_line();
      if (mpic::bench::output_hash(kernel.output()) != expected) {
        LineWriter(sink).str("error ").str(kernel.name).str(" run() is not idempotent").end_line();
        ok = false;
      }
      const std::uint32_t used = kernel_stack_bytes(kernel.run);
      stack_bytes = used > stack_bytes ? used : stack_bytes;
    }
    LineWriter(sink).str("stack ").str(kernel.name).str(" ").dec(stack_bytes).end_line();
  }
  return ok;
}

int finish(bool ok) {
  LineWriter(sink)
      .str("stack_used ")
      .dec(mpic::board::stack_used_bytes())
      .str(" ")
      .dec(mpic::board::stack_size_bytes())
      .end_line();
  const std::uint32_t status = ok ? 0 : kExitSelfCheckFailed;
  LineWriter(sink).str("done ").dec(status).end_line();
  return static_cast<int>(status);
}

}  // namespace mpic::board::bench_image
