// Minimal Arm semihosting (mpic/board/semihosting.hpp).
#include "mpic/board/semihosting.hpp"

namespace mpic::board::semihosting {

namespace {
#if !MPIC_BOARD_SEMIHOSTING
/// What call() returns when no host is there (SYS_GET_CMDLINE's failure code, -1).
constexpr std::uint32_t kNoHost = 0xFFFFFFFFu;
#endif

/// r0 = operation, r1 = argument, `bkpt 0xAB`; returns r0. r0 and r1 are clobbers, so the
/// compiler never places the inputs there and the two moves cannot overwrite each other.
std::uint32_t call(Operation op, const void* argument) {
#if MPIC_BOARD_SEMIHOSTING
  std::uint32_t result;
  asm volatile(
      "mov r0, %[op]\n\t"
      "mov r1, %[arg]\n\t"
      "bkpt 0xAB\n\t"
      "mov %[result], r0"
      : [result] "=r"(result)
      : [op] "r"(static_cast<std::uint32_t>(op)), [arg] "r"(argument)
      : "r0", "r1", "memory");
  return result;
#else
  static_cast<void>(op);
  static_cast<void>(argument);
  return kNoHost;  // no bkpt is compiled: there is no host to trap to
#endif
}
}  // namespace

void write0(const char* text) { call(Operation::kWrite0, text); }

bool command_line(char* buffer, std::uint32_t size) {
  if (size == 0) return false;
  buffer[0] = '\0';
  std::uint32_t block[2] = {reinterpret_cast<std::uint32_t>(buffer), size};  // {buffer, length}
  if (call(Operation::kGetCmdline, block) != 0) {
    buffer[0] = '\0';
    return false;
  }
  buffer[size - 1] = '\0';
  return true;
}

void exit(std::uint32_t status) {
  if (!kEnabled) {
    static_cast<void>(status);
    asm volatile("cpsid i" ::: "memory");
    for (;;) asm volatile("wfi");
  }
  const std::uint32_t block[2] = {kAdpStoppedApplicationExit, status};
  call(Operation::kExitExtended, block);
  // A host without SYS_EXIT_EXTENDED: the AArch32 SYS_EXIT, which carries success or failure
  // only (QEMU then exits with 0 or 1).
  const std::uint32_t reason = status == 0 ? kAdpStoppedApplicationExit : kAdpStoppedRunTimeError;
  call(Operation::kExit, reinterpret_cast<const void*>(reason));
  for (;;) {
  }
}

}  // namespace mpic::board::semihosting
