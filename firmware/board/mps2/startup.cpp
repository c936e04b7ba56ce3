// Vector table and start-up of the MPS2 AN385 (Cortex-M3) / AN386 (Cortex-M4, with or without
// its FPU) images (mpic/board/startup.hpp; memory map in mps2.ld). Linked with -nostartfiles: no crt0, no
// newlib start-up, no heap.
#include "mpic/board/startup.hpp"

#include "mpic/board/semihosting.hpp"

#include <cstddef>
#include <cstdint>

// Symbols of the linker script (mps2.ld).
extern "C" {
extern std::uint32_t __data_start[];  // .data in RAM
extern std::uint32_t __data_end[];
extern const std::uint32_t __data_load[];  // its initial values in the code region
extern std::uint32_t __bss_start[];
extern std::uint32_t __bss_end[];
extern std::uint32_t __stack_bottom[];
extern std::uint32_t __stack_top[];  // initial SP (vector 0)
using InitFunction = void (*)();
extern const InitFunction __preinit_array_start[];
extern const InitFunction __preinit_array_end[];
extern const InitFunction __init_array_start[];
extern const InitFunction __init_array_end[];

[[noreturn]] void Reset_Handler();
// Never returns (it ends the program), but not [[noreturn]]: its aliases are plain handlers.
void Default_Handler();
// Weak: an application defines the handlers it uses.
void NMI_Handler() __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler() __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler() __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler() __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler() __attribute__((weak, alias("Default_Handler")));
void SVC_Handler() __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler() __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler() __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler() __attribute__((weak, alias("Default_Handler")));
[[noreturn]] void __assert_func(const char* file, int line, const char* function,
                                const char* expression);
}

int main();

namespace {

using Vector = void (*)();
/// Exception numbers 1..15 of ARMv7-M plus the external interrupts of AN385/AN386 (QEMU
/// models 32 for these images), behind the initial stack pointer.
constexpr std::size_t kSystemVectors = 16;
constexpr std::size_t kExternalInterrupts = 32;
constexpr std::size_t kVectors = kSystemVectors + kExternalInterrupts;

/// Fills the unused stack at reset; stack_used_bytes() looks for the first word overwritten.
constexpr std::uint32_t kStackPaint = 0x5AC4F11Bu;
/// Stack words below the current stack pointer left unpainted (Reset_Handler's own calls).
constexpr std::size_t kStackPaintMarginWords = 16;
/// IPSR bits holding the active exception number.
constexpr std::uint32_t kIpsrExceptionMask = 0x1FF;

struct VectorTable {
  std::uint32_t* initial_stack_pointer;
  Vector vectors[kVectors - 1];
};

std::uint32_t* current_stack_pointer() {
  std::uint32_t* sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

void paint_stack() {
  std::uint32_t* const limit = current_stack_pointer() - kStackPaintMarginWords;
  for (std::uint32_t* p = __stack_bottom; p < limit; ++p) *p = kStackPaint;
}

void write_decimal(std::uint32_t value) {
  constexpr std::uint32_t kBase = 10;
  constexpr std::size_t kDigits = 10;  // of a std::uint32_t
  char text[kDigits + 1];
  std::size_t i = kDigits;
  text[i] = '\0';
  do {
    text[--i] = static_cast<char>('0' + value % kBase);
    value /= kBase;
  } while (value != 0);
  mpic::board::semihosting::write0(&text[i]);
}

}  // namespace

__attribute__((section(".vectors"), used)) const VectorTable kVectorTable = {
    __stack_top,
    {
        Reset_Handler,       // 1
        NMI_Handler,         // 2
        HardFault_Handler,   // 3
        MemManage_Handler,   // 4
        BusFault_Handler,    // 5
        UsageFault_Handler,  // 6
        nullptr, nullptr, nullptr, nullptr,  // 7..10 reserved
        SVC_Handler,       // 11
        DebugMon_Handler,  // 12
        nullptr,           // 13 reserved
        PendSV_Handler,    // 14
        SysTick_Handler,   // 15
        // 16.. external interrupts: Default_Handler (filled below)
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler,
    },
};

namespace {

/// Coprocessor Access Control Register (ARMv7-M ARM B3.2.20): CP10 and CP11, the FPU, are
/// denied at reset; an FP instruction before full access is granted faults (NOCP UsageFault).
constexpr std::uintptr_t kCpacrAddress = 0xE000ED88u;
constexpr std::uint32_t kCpacrCp10Cp11Full = 0xFu << 20;  ///< CP10, CP11: full access

/// Grants the FPU when the image is built for one (-mfloat-abi=hard: __ARM_FP defined), before
/// any code that may use it (the C++ constructors, main). FP context on exceptions stays at its
/// reset setting (FPCCR.ASPEN = LSPEN = 1: lazy stacking).
void enable_fpu() {
#if defined(__ARM_FP)
  *reinterpret_cast<volatile std::uint32_t*>(kCpacrAddress) |= kCpacrCp10Cp11Full;
  asm volatile("dsb\n\tisb" ::: "memory");  // the new access takes effect before the next FP use
#endif
}

}  // namespace

extern "C" void Reset_Handler() {
  enable_fpu();
  paint_stack();
  const std::uint32_t* load = __data_load;
  for (std::uint32_t* p = __data_start; p < __data_end; ++p) *p = *load++;
  for (std::uint32_t* p = __bss_start; p < __bss_end; ++p) *p = 0;
  for (const InitFunction* f = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
  for (const InitFunction* f = __init_array_start; f < __init_array_end; ++f) (*f)();
  // C++ forbids calling main from the program (-Wpedantic); the start-up is where it is done.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
  const int status = main();
#pragma GCC diagnostic pop
  mpic::board::semihosting::exit(static_cast<std::uint32_t>(status));
}

extern "C" void Default_Handler() {
  std::uint32_t ipsr;
  asm volatile("mrs %0, ipsr" : "=r"(ipsr));
  const std::uint32_t exception = ipsr & kIpsrExceptionMask;
  mpic::board::semihosting::write0("fault ");
  write_decimal(exception);
  mpic::board::semihosting::write0("\n");
  mpic::board::semihosting::exit(mpic::board::kExitFaultBase + exception);
}

// newlib's assert() calls this; its own version prints with fiprintf (stdio, heap).
extern "C" void __assert_func(const char* file, int line, const char* function,
                              const char* expression) {
  using mpic::board::semihosting::write0;
  write0("assert ");
  write0(file);
  write0(":");
  write_decimal(static_cast<std::uint32_t>(line));
  write0(" ");
  write0(function != nullptr ? function : "?");
  write0(": ");
  write0(expression);
  write0("\n");
  mpic::board::semihosting::exit(mpic::board::kExitAssertFailed);
}

namespace mpic::board {

std::uint32_t stack_size_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(__stack_bottom));
}

namespace {
/// Bytes from the top of the stack down to p.
std::uint32_t depth_of(const std::uint32_t* p) {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}
/// The deepest use seen by the repaints so far [bytes].
std::uint32_t deepest_before_repaint = 0;
}  // namespace

std::uint32_t stack_used_since_repaint_bytes() {
  const std::uint32_t* p = __stack_bottom;
  while (p < __stack_top && *p == kStackPaint) ++p;
  return depth_of(p);
}

std::uint32_t stack_used_bytes() {
  const std::uint32_t since = stack_used_since_repaint_bytes();
  return since > deepest_before_repaint ? since : deepest_before_repaint;
}

std::uint32_t stack_depth_bytes() { return depth_of(current_stack_pointer()); }

void repaint_free_stack() {
  deepest_before_repaint = stack_used_bytes();
  // Everything below this function's own stack pointer is free (no interrupt is enabled).
  std::uint32_t* const limit = current_stack_pointer();
  for (std::uint32_t* p = __stack_bottom; p < limit; ++p) *p = kStackPaint;
}

}  // namespace mpic::board
