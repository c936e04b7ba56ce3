// UART0 of the MPS2 boards (uart.hpp).
#include "mpic/board/uart.hpp"

namespace mpic::board::uart {

void init() {
  Registers& r = registers();
  r.ctrl = 0;
  r.bauddiv = kBaudDivider115200;
  r.state = kStateTxOverrun | kStateRxOverrun;  // write 1 to clear
  r.ctrl = kCtrlTxEnable | kCtrlRxEnable;
}

bool try_read(std::uint8_t& byte) {
  Registers& r = registers();
  if ((r.state & kStateRxFull) == 0u) return false;
  byte = static_cast<std::uint8_t>(r.data & 0xFFu);
  return true;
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
