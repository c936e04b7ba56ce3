// TIMER0 driver (mpic/board/timer.hpp).
#include "mpic/board/timer.hpp"

#include "mpic/board/nvic.hpp"

namespace mpic::board::timer0 {

void start_periodic(std::uint32_t period_us) {
  Registers& r = registers();
  r.ctrl = 0;  // stop while configuring
  const std::uint32_t ticks = period_us * kTicksPerMicrosecond;
  r.reload = ticks - 1u;  // counts reload .. 0: one release per `ticks`
  r.value = ticks - 1u;
  r.intstatus = kIntStatus;
  nvic::clear_pending(kIrq);
  nvic::enable(kIrq);
  r.ctrl = kCtrlEnable | kCtrlInterruptEnable;
}

bool take_release() {
  Registers& r = registers();
  if ((r.intstatus & kIntStatus) == 0u) return false;
  r.intstatus = kIntStatus;  // lower the line, then its pending bit
  nvic::clear_pending(kIrq);
  return true;
}

}  // namespace mpic::board::timer0
