// The boundary between a transport's doubles and the control loop's types (types.hpp):
// a sample as doubles (the fields of joint_state_t) converted into a RawSample of the
// controller's scalar. Runs in the adapter, before the tick (on the target, the sensor
// drivers produce the Q formats directly and never come here).
//
// The conversion reports what the Q formats cannot carry: a NaN or Inf (Reject::kNotFinite)
// and a value beyond the format (Reject::kRange); the tick rejects such a sample with that
// reason, and checks the documented ranges itself in the controller's types. In fixed point
// both directions are integer operations on the doubles' bits (fx::from_binary64 through
// control::convert, fx::to_binary64): exact, the same bits on the host and on a core without
// an FPU.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "mpic/control/types.hpp"
#include "mpic/fixed/binary64.hpp"
#include "mpic/loop/types.hpp"

namespace mpic::loop {

/// A sample as doubles, world frame (joint_state_t's fields).
struct WireSample {
  std::int64_t seq;
  std::int64_t utime_us;                  ///< sender's clock [us]
  std::int32_t num_joints;
  std::int32_t num_virtual;
  double q_rad[kMaxJoints];               ///< [rad]
  double qd_radps[kMaxJoints];            ///< [rad/s]
  bool fe_valid;
  double fe[kWrenchDim];                  ///< (F_x [N], F_y [N], M_z [N m])
  bool fv_valid[kMaxVirtual];
  double fv[kMaxVirtual][kWrenchDim];
};

/// w into the loop's RawSample<Scalar>. Every array entry is checked for NaN/Inf (a
/// corrupted message is rejected whatever its sizes say; entries of invalid wrenches are not
/// looked at) and converted with a range check (control::convert).
template <typename Scalar>
void to_raw_sample(const WireSample& w, RawSample<Scalar>& out) {
  out = RawSample<Scalar>{};
  out.seq = w.seq;
  out.utime_us = w.utime_us;
  out.num_joints = w.num_joints;
  out.num_virtual = w.num_virtual;
  bool finite = true, fits = true;
  const auto cv = [&](double x, auto& dst) {
    using T = std::decay_t<decltype(dst)>;
    if constexpr (fx::is_fixed_v<T>) {
      // Integer only (no floating-point compare on a core without an FPU): the conversion
      // itself tells a NaN or Inf from a value beyond the format.
      const fx::Binary64Status status = control::convert_fixed(x, dst);
      finite &= status != fx::Binary64Status::kNotFinite;
      fits &= status == fx::Binary64Status::kOk;
    } else {
      finite &= std::isfinite(x);
      fits &= control::convert(x, dst);
    }
  };
  for (int k = 0; k < kMaxJoints; ++k) {
    cv(w.q_rad[k], out.q_rad[k]);
    cv(w.qd_radps[k], out.qd_radps[k]);
  }
  out.fe_valid = w.fe_valid;
  for (int r = 0; r < kWrenchDim; ++r) {
    if (w.fe_valid) cv(w.fe[r], out.fe[r]);
  }
  for (int j = 0; j < kMaxVirtual; ++j) {
    out.fv_valid[j] = w.fv_valid[j];
    for (int r = 0; r < kWrenchDim; ++r) {
      if (w.fv_valid[j]) cv(w.fv[j][r], out.fv[j][r]);
    }
  }
  out.boundary = !finite ? Reject::kNotFinite : (!fits ? Reject::kRange : Reject::kNone);
}

/// The value of a controller quantity as a double (for the outgoing message). Fixed point:
/// exact, by integer operations (fx::to_binary64, as a core without an FPU does it).
template <typename T>
double to_double(T x) {
  if constexpr (std::is_floating_point_v<T>) {
    return static_cast<double>(x);
  } else {
    const std::uint64_t bits = fx::to_binary64(x.raw(), T::kFracBits);
    double d = 0.0;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
}

}  // namespace mpic::loop
