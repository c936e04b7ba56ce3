// SysTick driver (mpic/board/systick.hpp) and instruction counting (instruction_count.hpp).
#include "mpic/board/systick.hpp"

#include "mpic/board/instruction_count.hpp"

namespace mpic::board {

void systick::start() {
  Registers& r = registers();
  r.csr = 0;  // stop while configuring
  r.rvr = kMaxReload;
  r.cvr = 0;  // clear; reloads from rvr at the next tick
  r.csr = kCsrEnable | kCsrClockSourceProcessor;
}

void empty_kernel() {}

std::uint32_t measure_ticks(KernelFunction kernel, std::uint32_t repetitions) {
  const std::uint32_t start = systick::wait_for_tick_edge();
  for (std::uint32_t i = 0; i < repetitions; ++i) kernel();
  return systick::elapsed_ticks(start, systick::now());
}

std::uint32_t measure_ticks_across_wrap(KernelFunction kernel, std::uint32_t repetitions) {
  systick::wait_for_tick_edge();
  // Any write clears the counter to 0; it reloads to kMaxReload at the next tick, so the
  // interval starts at 0 and wraps right away.
  systick::registers().cvr = 0;
  constexpr std::uint32_t kStart = 0;
  for (std::uint32_t i = 0; i < repetitions; ++i) kernel();
  return systick::elapsed_ticks(kStart, systick::now());
}

}  // namespace mpic::board
