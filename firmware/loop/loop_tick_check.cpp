// Cross-build check of the control loop's tick (mpic/loop/control_loop.hpp) in the firmware's
// fixed-point build: this translation unit references tick() only (not configure(), whose
// double configuration path uses soft-float helpers by design), for the scenarios' shapes.
// check_soft_float.cmake fails the build if its object needs any soft-float helper of libgcc.
#include "mpic/loop/control_loop.hpp"

namespace mpic::loop::check {

using Loop61 = ControlLoop<fx::Fixed<25>, 6, 1>;
using Loop31 = ControlLoop<fx::Fixed<25>, 3, 1>;

Outcome tick_6_1(Loop61& l, std::int64_t now_us, const Loop61::Sample* s, Loop61::Command& out) {
  return l.tick(now_us, s, out);
}

Outcome tick_3_1(Loop31& l, std::int64_t now_us, const Loop31::Sample* s, Loop31::Command& out) {
  return l.tick(now_us, s, out);
}

}  // namespace mpic::loop::check
