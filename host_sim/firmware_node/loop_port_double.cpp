// The double loops (loop_port.hpp).
#include "loop_port.hpp"

namespace mpic::hil {
std::unique_ptr<LoopPort> make_double_loop(int n, int nv, loop::LoopOptions o) {
  if (n == 3 && nv == 1) return std::make_unique<LoopPortImpl<double, 3, 1>>(o);
  if (n == 6 && nv == 1) return std::make_unique<LoopPortImpl<double, 6, 1>>(o);
  return nullptr;
}
}  // namespace mpic::hil
