// The C ABI's controllers behind one run-time interface (mpic_ctl.h's handle holds one):
// ControllerBase, the shapes built per scalar (every controller shape for fixed, float and
// double), and the factory make_controller<Scalar, N, NV>(), declared here and explicitly
// instantiated per scalar and joint count in the build tree's ctl_SCALAR_nN.cpp (generated
// from ctl_instances.cpp.in, compiled in parallel; ctl_impl.hpp defines it). mpic_ctl.cpp picks
// the instantiation through mpic::host::dispatch (host/shapes/mpic/host/shapes.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "mpic/host/shapes.hpp"
#include "mpic_ctl.h"

namespace mpic::ctl_abi {

class ControllerBase {
 public:
  virtual ~ControllerBase() = default;
  virtual std::int32_t configure(const mpic_ctl_config& c) = 0;
  virtual std::uint32_t run(const mpic_ctl_sample& s, mpic_ctl_command& out, bool memory) = 0;
  /// run(s, out, false) that also finds the first stage after which a fixed-point value had
  /// saturated (mpic_ctl_first_saturated_stage): its code, 0 if none, -1 for floating point.
  virtual std::int32_t first_saturated_stage(const mpic_ctl_sample& s, mpic_ctl_command& out) = 0;
  virtual void reset() = 0;
  /// The last configure()'s envelope or range violation in words ("" if none).
  virtual std::string config_detail() const = 0;
};

/// The shapes of every scalar: N = 2..6 x NV = 0..2 (MPIC_CTL_MAX_JOINTS, MPIC_CTL_MAX_VIRTUAL).
template <host::ScalarKind>
struct AbiShapes {
  using type = host::AllShapes;
};

/// A new controller of (Scalar, N, NV) (defined in ctl_impl.hpp).
template <typename Scalar, int N, int NV>
std::unique_ptr<ControllerBase> make_controller();

}  // namespace mpic::ctl_abi
