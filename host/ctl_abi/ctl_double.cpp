// The double controllers of the C ABI (ctl_impl.hpp).
#include "ctl_impl.hpp"

namespace mpic::ctl_abi {
std::unique_ptr<ControllerBase> make_double(int n, int nv) { return make<double>(n, nv); }
}  // namespace mpic::ctl_abi
