// Minimal Arm semihosting (Arm "Semihosting for AArch32 and AArch64", v2.0): the calls the
// images need, through `bkpt 0xAB` (the Thumb/M-profile trap). Not newlib's rdimon: that one
// brings a heap (_sbrk), stdio and a startup of its own.
//
// Under QEMU (-semihosting-config enable=on,target=native) the text goes to the semihosting
// chardev and exit() ends QEMU with the given status (tools/qemu_run.py). On a board without a
// debugger attached a semihosting call faults: these images are for the emulator (docs/target.md).
#pragma once

#include <cstdint>

namespace mpic::board::semihosting {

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
