// Minimal Arm semihosting (Arm "Semihosting for AArch32 and AArch64", v2.0): the calls the
// images need, through `bkpt 0xAB` (the Thumb/M-profile trap). Not newlib's rdimon: that one
// brings a heap (_sbrk), stdio and a startup of its own.
//
// Under QEMU (-semihosting-config enable=on,target=native) the text goes to the semihosting
// chardev and exit() ends QEMU with the given status (tools/qemu_run.py). On a board without a
// debugger attached a semihosting call faults, so the build has two variants: with
// MPIC_BOARD_SEMIHOSTING=1 (the emulator's images, docs/target.md) the calls trap to the host;
// with MPIC_BOARD_SEMIHOSTING=0 (mpic_board_mps2_standalone: an image for a board) no `bkpt`
// is compiled, write0() drops its text, command_line() gives none, and exit() masks the
// interrupts and stops the core (WFI forever: no command leaves it, which a plant's own
// watchdog must meet).
#pragma once

#include <cstdint>

#ifndef MPIC_BOARD_SEMIHOSTING
#error "MPIC_BOARD_SEMIHOSTING (0 or 1) is set by the board library the image links"
#endif

namespace mpic::board::semihosting {

/// True if the calls reach a host (a debugger or QEMU), false in a standalone image.
inline constexpr bool kEnabled = MPIC_BOARD_SEMIHOSTING != 0;

/// Semihosting operation numbers (r0).
enum class Operation : std::uint32_t {
  kWrite0 = 0x04,        ///< SYS_WRITE0: write a NUL-terminated string to the debug console
  kGetCmdline = 0x15,    ///< SYS_GET_CMDLINE: the program's command line
  kExit = 0x18,          ///< SYS_EXIT: report an exception; AArch32 form carries no status
  kExitExtended = 0x20,  ///< SYS_EXIT_EXTENDED: {reason, subcode} block, subcode = status
};

/// Reason code of SYS_EXIT / SYS_EXIT_EXTENDED for a normal application exit.
inline constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026;
/// Reason code for an abnormal stop (ADP_Stopped_RunTimeErrorUnknown).
inline constexpr std::uint32_t kAdpStoppedRunTimeError = 0x20023;

/// Writes a NUL-terminated string to the host.
void write0(const char* text);

/// The command line the host gives the program (QEMU: -semihosting-config arg=...), NUL
/// terminated in buffer[0..size); false (and buffer empty) if the host gives none.
bool command_line(char* buffer, std::uint32_t size);

/// Ends the program with exit status `status` (0 = success; QEMU exits with it).
[[noreturn]] void exit(std::uint32_t status);

}  // namespace mpic::board::semihosting
