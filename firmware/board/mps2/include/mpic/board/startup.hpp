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
/// Deepest stack use since reset, from the paint pattern left untouched (and the deepest use
/// seen at each repaint_free_stack()) [bytes].
std::uint32_t stack_used_bytes();

/// Per-function stack use: record the depth, repaint, call, read the deepest use since:
///   const std::uint32_t depth = stack_depth_bytes();
///   repaint_free_stack();
///   f();
///   const std::uint32_t used_by_f = stack_used_since_repaint_bytes() - depth;
/// (exact to the few bytes of repaint_free_stack()'s own frame, which f() overwrites first).
/// The stack in use now: from the top of the stack down to the stack pointer [bytes].
std::uint32_t stack_depth_bytes();
/// Paints the free stack (below the stack pointer) again; stack_used_bytes() keeps the
/// deepest use seen before.
void repaint_free_stack();
/// Deepest stack use since the last repaint_free_stack() (since reset if none) [bytes].
std::uint32_t stack_used_since_repaint_bytes();

}  // namespace mpic::board
