// make_loop_port's run-time choice of (scalar, N, NV) (loop_port.hpp) and the port's
// production clock.
#include "loop_port.hpp"

#include <chrono>
#include <utility>

namespace mpic::hil {

std::int64_t steady_clock_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::unique_ptr<LoopPort> make_loop_port(host::ScalarKind scalar, int n, int nv, loop::LoopOptions o,
                                         NsClock clock) {
  return host::dispatch<NodeShapes, std::unique_ptr<LoopPort>>(scalar, n, nv, [&](auto scalar_tag, auto shape) {
    using S = typename decltype(scalar_tag)::type;
    return make_loop_port<S, decltype(shape)::kJoints, decltype(shape)::kVirtual>(o, std::move(clock));
  });
}

}  // namespace mpic::hil
