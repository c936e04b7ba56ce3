// The float controllers of the C ABI (ctl_impl.hpp).
#include "ctl_impl.hpp"

namespace mpic::ctl_abi {
std::unique_ptr<ControllerBase> make_float(int n, int nv) { return make<float>(n, nv); }
}  // namespace mpic::ctl_abi
