// The NVIC's set-enable and clear-pending registers for external interrupts 0..31 (ARMv7-M
// Architecture Reference Manual, B3.4). The images run with PRIMASK set: an enabled interrupt
// only wakes the core from WFI (B1.5.19) and no handler runs.
#pragma once

#include <cstdint>

namespace mpic::board::nvic {

inline constexpr std::uintptr_t kIser0 = 0xE000E100;  ///< NVIC_ISER0: write 1 to enable
inline constexpr std::uintptr_t kIcpr0 = 0xE000E280;  ///< NVIC_ICPR0: write 1 to clear pending

inline volatile std::uint32_t& word(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}
inline void enable(unsigned irq) { word(kIser0) = 1u << irq; }
inline void clear_pending(unsigned irq) { word(kIcpr0) = 1u << irq; }
/// Masks every configurable-priority interrupt (PRIMASK = 1): wake-ups only.
inline void mask_all() { __asm volatile("cpsid i" ::: "memory"); }

}  // namespace mpic::board::nvic
