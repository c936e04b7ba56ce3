// UART0 of the MPS2 AN385/AN386: the ARM CMSDK APB UART (Cortex-M System Design Kit Technical
// Reference Manual, ARM DDI 0479, "UART"), polled. QEMU connects it to its first -serial
// backend (hw/arm/mps2.c) and models a one-byte receive buffer: the host side waits until the
// guest has read a byte before it delivers the next (no byte is lost to a guest that polls, and
// the sender is paced by the guest).
//
// Waiting for a byte sleeps (WFI) instead of spinning on the status register: the receive
// interrupt (UART0 RX, external interrupt 0 on AN385/AN386) is enabled in the UART and the NVIC
// but masked by PRIMASK, so it only wakes the core (ARMv7-M ARM B1.5.19: a pending interrupt
// wakes WFI even when PRIMASK masks it) and no handler runs. Under QEMU a spinning guest takes
// the emulator's global lock on every status read, which starves the thread that delivers the
// host's bytes; sleeping lets it deliver them at once.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mpic::board::uart {

/// CMSDK APB UART registers.
struct Registers {
  volatile std::uint32_t data;       ///< 0x00: received byte (read), byte to send (write)
  volatile std::uint32_t state;      ///< 0x04: kStateTxFull, kStateRxFull, overrun bits
  volatile std::uint32_t ctrl;       ///< 0x08: kCtrlTxEnable, kCtrlRxEnable
  volatile std::uint32_t intstatus;  ///< 0x0C: interrupt status / clear
  volatile std::uint32_t bauddiv;    ///< 0x10: baud-rate divider, >= 16
};
inline constexpr std::uintptr_t kUart0Base = 0x40004000;

inline constexpr std::uint32_t kStateTxFull = 1u << 0;
inline constexpr std::uint32_t kStateRxFull = 1u << 1;
inline constexpr std::uint32_t kStateTxOverrun = 1u << 2;
inline constexpr std::uint32_t kStateRxOverrun = 1u << 3;
inline constexpr std::uint32_t kCtrlTxEnable = 1u << 0;
inline constexpr std::uint32_t kCtrlRxEnable = 1u << 1;
inline constexpr std::uint32_t kCtrlRxInterruptEnable = 1u << 3;
inline constexpr std::uint32_t kIntStatusRx = 1u << 1;  ///< write 1 to clear
/// UART0's receive interrupt: external interrupt 0 on AN385/AN386 (QEMU hw/arm/mps2.c).
inline constexpr unsigned kUart0RxIrq = 0;
/// 25 MHz / 217 = 115,200 baud (the divider a board needs; QEMU does not pace by it).
inline constexpr std::uint32_t kBaudDivider115200 = 217;

inline Registers& registers() { return *reinterpret_cast<Registers*>(kUart0Base); }

/// Enables transmit and receive at 115,200 baud, clears the overrun flags; masks interrupts
/// (PRIMASK) and enables the receive interrupt as a wake-up source of wait().
void init();
/// The next received byte if one is waiting (true), else false at once.
bool try_read(std::uint8_t& byte);
/// Sleeps until a byte is waiting or another interrupt is pending (returns at once if a byte
/// is): call try_read after it. Other wake-up sources (timer.hpp) end the sleep too.
void wait();
/// Sends n bytes, waiting for room before each.
void write(const std::uint8_t* p, std::size_t n);

}  // namespace mpic::board::uart
