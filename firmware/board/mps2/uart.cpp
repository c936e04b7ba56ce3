// UART0 of the MPS2 boards (uart.hpp).
#include "mpic/board/uart.hpp"

#include "mpic/board/nvic.hpp"

namespace mpic::board::uart {

void init() {
  nvic::mask_all();  // wake-ups only: no handler is ever entered
  Registers& r = registers();
  r.ctrl = 0;
  r.bauddiv = kBaudDivider115200;
  r.state = kStateTxOverrun | kStateRxOverrun;  // write 1 to clear
  r.intstatus = kIntStatusRx;
  r.ctrl = kCtrlTxEnable | kCtrlRxEnable | kCtrlRxInterruptEnable;
  nvic::clear_pending(kUart0RxIrq);
  nvic::enable(kUart0RxIrq);
}

bool try_read(std::uint8_t& byte) {
  Registers& r = registers();
  if ((r.state & kStateRxFull) == 0u) return false;
  byte = static_cast<std::uint8_t>(r.data & 0xFFu);
  // Lower the interrupt line, then its pending bit, so that the next wait() sleeps until the
  // next byte (a byte arriving meanwhile is seen by the caller's try_read before it waits).
  r.intstatus = kIntStatusRx;
  nvic::clear_pending(kUart0RxIrq);
  return true;
}

void wait() {
  Registers& r = registers();
  if ((r.state & kStateRxFull) != 0u) return;
  __asm volatile("wfi" ::: "memory");
}

void write(const std::uint8_t* p, std::size_t n) {
  Registers& r = registers();
  for (std::size_t i = 0; i < n; ++i) {
    while ((r.state & kStateTxFull) != 0u) {
    }
    r.data = p[i];
  }
}

}  // namespace mpic::board::uart
