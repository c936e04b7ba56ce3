// The double controllers of the C ABI: every shape (ctl_base.hpp's AbiShapes), instantiated here.
#include "ctl_impl.hpp"

namespace {
using Scalar = mpic::host::ScalarOf<mpic::host::ScalarKind::kDouble>::type;
}  // namespace

MPIC_CTL_ABI_INSTANTIATE_JOINTS(Scalar, 2);
MPIC_CTL_ABI_INSTANTIATE_JOINTS(Scalar, 3);
MPIC_CTL_ABI_INSTANTIATE_JOINTS(Scalar, 4);
MPIC_CTL_ABI_INSTANTIATE_JOINTS(Scalar, 5);
MPIC_CTL_ABI_INSTANTIATE_JOINTS(Scalar, 6);
