// TIMER0 of the MPS2 AN385/AN386: the ARM CMSDK APB timer (Cortex-M System Design Kit Technical
// Reference Manual, ARM DDI 0479, "Timer"), a 32-bit down-counter on the 25-MHz peripheral clock
// that reloads at 0 and then raises its interrupt (external interrupt 8; QEMU hw/arm/mps2.c).
// Used as the periodic release of the real-time loop: the interrupt is enabled in the timer and
// the NVIC but masked by PRIMASK (uart.hpp), so it only wakes the core from WFI, and
// take_release() reads and clears it.
#pragma once

#include <cstdint>

namespace mpic::board::timer0 {

/// CMSDK APB timer registers.
struct Registers {
  volatile std::uint32_t ctrl;       ///< 0x00: kCtrlEnable, kCtrlInterruptEnable
  volatile std::uint32_t value;      ///< 0x04: current count
  volatile std::uint32_t reload;     ///< 0x08: count loaded at 0
  volatile std::uint32_t intstatus;  ///< 0x0C: interrupt status (read) / clear (write 1)
};
inline constexpr std::uintptr_t kBaseAddress = 0x40000000;
inline constexpr std::uint32_t kCtrlEnable = 1u << 0;
inline constexpr std::uint32_t kCtrlInterruptEnable = 1u << 3;
inline constexpr std::uint32_t kIntStatus = 1u << 0;
/// TIMER0's interrupt: external interrupt 8 on AN385/AN386 (QEMU hw/arm/mps2.c).
inline constexpr unsigned kIrq = 8;
/// The timer's clock (the MPS2's 25-MHz peripheral clock, as SysTick's processor clock) [Hz].
inline constexpr std::uint32_t kClockHz = 25'000'000;
inline constexpr std::uint32_t kTicksPerMicrosecond = kClockHz / 1'000'000;
static_assert(kClockHz % 1'000'000 == 0, "whole timer ticks per microsecond");

inline Registers& registers() { return *reinterpret_cast<Registers*>(kBaseAddress); }

/// Starts the periodic release: one every period_us [us] (1..171,798,691), the first one
/// period_us from now; enables the interrupt as a wake-up source (never taken: PRIMASK).
void start_periodic(std::uint32_t period_us);
/// True, once, if a release has come since the last call (several releases missed while the
/// core was busy count as one: the loop's schedule sees the late tick as an overrun).
bool take_release();

}  // namespace mpic::board::timer0
