// The fixed-point loops with 2 joints, NV = 0, 1, 2 (NodeShapes in loop_port.hpp).
#include "loop_port_impl.hpp"

namespace {
using Scalar = mpic::host::ScalarOf<mpic::host::ScalarKind::kFixed>::type;
}  // namespace

MPIC_HIL_INSTANTIATE_LOOP_PORT(Scalar, 2, 0);
MPIC_HIL_INSTANTIATE_LOOP_PORT(Scalar, 2, 1);
MPIC_HIL_INSTANTIATE_LOOP_PORT(Scalar, 2, 2);
