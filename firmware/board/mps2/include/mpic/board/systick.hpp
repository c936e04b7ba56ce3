// SysTick (ARMv7-M Architecture Reference Manual, B3.3) on the MPS2 AN385/AN386, used as a
// free-running 24-bit down-counter on the processor clock, without interrupts.
//
// Clock: CLKSOURCE = 1 selects the processor clock, SYSCLK = 25 MHz on AN385/AN386 (QEMU
// hw/arm/mps2.c), one tick per 40 ns. (CLKSOURCE = 0 would select the 1 MHz reference clock,
// one tick per microsecond.) Under QEMU with -icount shift=0 every instruction advances the
// virtual clock by exactly 2^0 = 1 ns, so one tick is exactly 40 instructions; see
// instruction_count.hpp and docs/target.md.
#pragma once

#include <cstdint>

namespace mpic::board::systick {

/// SYST_CSR, SYST_RVR, SYST_CVR, SYST_CALIB at 0xE000E010 (System Control Space).
struct Registers {
  volatile std::uint32_t csr;    ///< control and status
  volatile std::uint32_t rvr;    ///< reload value
  volatile std::uint32_t cvr;    ///< current value (any write clears it to 0)
  volatile std::uint32_t calib;  ///< calibration (read-only)
};
inline constexpr std::uintptr_t kBaseAddress = 0xE000E010;

inline constexpr std::uint32_t kCsrEnable = 1u << 0;              ///< counter enabled
inline constexpr std::uint32_t kCsrTickInterrupt = 1u << 1;       ///< interrupt at 0 (unused)
inline constexpr std::uint32_t kCsrClockSourceProcessor = 1u << 2;  ///< CLKSOURCE = processor
inline constexpr std::uint32_t kCsrCountFlag = 1u << 16;          ///< reached 0 since last read

inline constexpr unsigned kCounterBits = 24;
inline constexpr std::uint32_t kCounterMask = (1u << kCounterBits) - 1;
/// Largest reload: a wrap period of 2^24 ticks.
inline constexpr std::uint32_t kMaxReload = kCounterMask;

/// The processor clock of the MPS2 FPGA images AN385/AN386 (SYSCLK) [Hz].
inline constexpr std::uint32_t kProcessorClockHz = 25'000'000;
inline constexpr std::uint32_t kNanosecondsPerSecond = 1'000'000'000;
static_assert(kNanosecondsPerSecond % kProcessorClockHz == 0, "whole nanoseconds per tick");
/// One processor-clock tick [ns].
inline constexpr std::uint32_t kNanosecondsPerTick = kNanosecondsPerSecond / kProcessorClockHz;
/// QEMU's -icount shift: each instruction advances the virtual clock by 2^shift ns. The
/// runner (tools/qemu_run.py) passes -icount shift=0.
inline constexpr unsigned kQemuIcountShift = 0;
inline constexpr std::uint32_t kNanosecondsPerInstruction = 1u << kQemuIcountShift;
static_assert(kNanosecondsPerTick % kNanosecondsPerInstruction == 0, "whole instructions per tick");
/// Instructions per SysTick tick under QEMU -icount shift=0: 40.
inline constexpr std::uint32_t kInstructionsPerTick =
    kNanosecondsPerTick / kNanosecondsPerInstruction;

inline Registers& registers() { return *reinterpret_cast<Registers*>(kBaseAddress); }

/// Starts the counter: reload kMaxReload, processor clock, no interrupt.
void start();

/// The current counter value (counts down, kMaxReload .. 0, then wraps to kMaxReload).
inline std::uint32_t now() { return registers().cvr; }

/// Ticks from counter value `start` to the later value `end`, correct across one wrap
/// (intervals must be shorter than the wrap period of 2^24 ticks).
constexpr std::uint32_t elapsed_ticks(std::uint32_t start, std::uint32_t end) {
  return (start - end) & kCounterMask;
}

/// Spins until the counter changes and returns the new value, read right after the tick edge
/// (at most one pass of the polling loop, a few instructions, later).
inline std::uint32_t wait_for_tick_edge() {
  const std::uint32_t before = now();
  std::uint32_t value;
  do {
    value = now();
  } while (value == before);
  return value;
}

}  // namespace mpic::board::systick
