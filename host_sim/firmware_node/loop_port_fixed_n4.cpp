// The fixed-point loops with 4 joints (loop_port.hpp).
#include "loop_port.hpp"

namespace mpic::hil {
std::unique_ptr<LoopPort> make_fixed_loop_n4(int nv, loop::LoopOptions o) {
  return make_for_joints<fx::Fixed<25>, 4>(nv, o);
}
}  // namespace mpic::hil
