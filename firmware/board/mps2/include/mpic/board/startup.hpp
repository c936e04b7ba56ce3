// Start-up of the MPS2 images (startup.cpp): what the application can ask of it.
//
// Reset_Handler paints the stack, copies .data, zeroes .bss, runs the static constructors
// (.preinit_array, .init_array), calls main() and ends the program with main's return value
// through semihosting (SYS_EXIT_EXTENDED). A fault or unexpected interrupt prints
// "fault <exception number>" and exits with kExitFaultBase + that number.
#pragma once

#include <cstdint>

namespace mpic::board {

/// Exit status of an unexpected exception: kExitFaultBase + exception number (3 = HardFault).
inline constexpr std::uint32_t kExitFaultBase = 128;
/// Exit status of a failed assert().
inline constexpr std::uint32_t kExitAssertFailed = 127;

/// Size of the static stack (the linker script's __stack_bottom .. __stack_top) [bytes].
std::uint32_t stack_size_bytes();
/// Deepest stack use since reset, from the paint pattern left untouched [bytes].
std::uint32_t stack_used_bytes();

}  // namespace mpic::board
