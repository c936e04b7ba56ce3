// The fixed-point dispatch over joint counts, and the float and double loops (loop_port.hpp).
#include "loop_port.hpp"

namespace mpic::hil {

std::unique_ptr<LoopPort> make_fixed_loop(int n, int nv, loop::LoopOptions o) {
  switch (n) {
    case 2: return make_fixed_loop_n2(nv, o);
    case 3: return make_fixed_loop_n3(nv, o);
    case 4: return make_fixed_loop_n4(nv, o);
    case 5: return make_fixed_loop_n5(nv, o);
    case 6: return make_fixed_loop_n6(nv, o);
    default: return nullptr;
  }
}

std::unique_ptr<LoopPort> make_float_loop(int n, int nv, loop::LoopOptions o) {
  if (n == 3 && nv == 1) return std::make_unique<LoopPortImpl<float, 3, 1>>(o);
  if (n == 6 && nv == 1) return std::make_unique<LoopPortImpl<float, 6, 1>>(o);
  return nullptr;
}

}  // namespace mpic::hil
