// UART0 of the MPS2 AN385/AN386: the ARM CMSDK APB UART (Cortex-M System Design Kit Technical
// Reference Manual, ARM DDI 0479, "UART"), polled, no interrupts. QEMU connects it to its first
// -serial backend (hw/arm/mps2.c) and models a one-byte receive buffer: the host side waits
// until the guest has read a byte before it delivers the next (no byte is lost to a guest that
// polls, and the sender is paced by the guest).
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
/// 25 MHz / 217 = 115,200 baud (the divider a board needs; QEMU does not pace by it).
inline constexpr std::uint32_t kBaudDivider115200 = 217;

inline Registers& registers() { return *reinterpret_cast<Registers*>(kUart0Base); }

/// Enables transmit and receive at 115,200 baud, clears the overrun flags.
void init();
/// The next received byte if one is waiting (true), else false at once.
bool try_read(std::uint8_t& byte);
/// Sends n bytes, waiting for room before each.
void write(const std::uint8_t* p, std::size_t n);

}  // namespace mpic::board::uart
