// The double loops: the scenarios' shapes (3, 1) and (6, 1) (NodeShapes in loop_port.hpp).
#include "loop_port_impl.hpp"

namespace {
using Scalar = mpic::host::ScalarOf<mpic::host::ScalarKind::kDouble>::type;
}  // namespace

MPIC_HIL_INSTANTIATE_LOOP_PORT(Scalar, 3, 1);
MPIC_HIL_INSTANTIATE_LOOP_PORT(Scalar, 6, 1);
