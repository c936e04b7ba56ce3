// The fixed controllers of the C ABI (ctl_impl.hpp).
#include "ctl_impl.hpp"

namespace mpic::ctl_abi {
std::unique_ptr<ControllerBase> make_fixed(int n, int nv) { return make<fx::Fixed<25>>(n, nv); }
}  // namespace mpic::ctl_abi
