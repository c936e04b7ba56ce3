// Deterministic instruction counts under QEMU (-icount shift=0): SysTick deltas around a
// kernel called Repetitions times, converted to instructions (ticks x kInstructionsPerTick).
//
// Why the count is exact (docs/target.md has the details and the calibration tests):
//  * with -icount shift=0 QEMU's virtual clock advances 1 ns per executed instruction, and
//    SysTick on the processor clock ticks every 40 ns, i.e. every 40 instructions;
//  * measure_ticks() starts right after a tick edge (phase p of a few instructions) and the
//    constant code around the loop is a few instructions c, with p + c < 40;
//  * so for R = m x 40 repetitions of an N-instruction call (o instructions of loop and call
//    overhead) the reading is floor((p + c + R (N + o)) / 40) = m (N + o) ticks exactly;
//    the same reading of empty_kernel() gives m o, and the difference x 40 / R is N.
// Result: the instructions one call of the kernel executes beyond an empty function's
// (an empty function reads 0, a function of M extra instructions reads M). Instructions, not
// cycles: QEMU models no pipeline, wait states or multi-cycle instructions.
#pragma once

#include "mpic/board/systick.hpp"

#include <cstdint>

namespace mpic::board {

using KernelFunction = void (*)();

/// The reference of count_instructions(): returns at once (one `bx lr`).
void empty_kernel();

/// SysTick ticks over `repetitions` calls of kernel, starting at a tick edge. The interval
/// must be shorter than the counter's wrap period (2^24 ticks = 2^24 x 40 instructions).
std::uint32_t measure_ticks(KernelFunction kernel, std::uint32_t repetitions);

/// As measure_ticks(), but clears the counter at the start so that it wraps (0 -> 2^24 - 1)
/// inside the interval: a check of the wrap handling.
std::uint32_t measure_ticks_across_wrap(KernelFunction kernel, std::uint32_t repetitions);

/// Instructions of one call of a kernel (see the file comment), with the raw readings.
struct InstructionCount {
  std::uint32_t per_call;        ///< instructions per call beyond empty_kernel()'s
  std::uint32_t kernel_ticks;    ///< ticks over the repetitions of the kernel
  std::uint32_t baseline_ticks;  ///< ticks over the repetitions of empty_kernel()
};

/// Counts the instructions of kernel(). Repetitions must be a whole number of ticks' worth of
/// calls (a multiple of kInstructionsPerTick, 40) for the count to be exact, and
/// Repetitions x (instructions per call) below 2^24 x 40.
template <std::uint32_t Repetitions = systick::kInstructionsPerTick>
InstructionCount count_instructions(KernelFunction kernel) {
  static_assert(Repetitions > 0 && Repetitions % systick::kInstructionsPerTick == 0,
                "Repetitions must be a multiple of the instructions per tick (40)");
  const std::uint32_t kernel_ticks = measure_ticks(kernel, Repetitions);
  const std::uint32_t baseline_ticks = measure_ticks(empty_kernel, Repetitions);
  const std::uint32_t per_call =
      (kernel_ticks - baseline_ticks) * systick::kInstructionsPerTick / Repetitions;
  return {per_call, kernel_ticks, baseline_ticks};
}

}  // namespace mpic::board
