// The limits applied to a command, last: the slew-rate limit against the previous command,
// then the torque limit, each clipping and flagging (kStatusSlewLimit, kStatusTorqueLimit);
// in floating point a non-finite torque (which finite inputs never give) becomes 0 and a torque
// beyond kFloatTorqueBoundNm is clipped to it, both flagged kStatusSaturated: no build outputs
// NaN or an unbounded torque, configured limits or not (fixed point is bounded by its torque
// format, +-8192 N m), and such a float or double step counts for the loop's saturation run
// as a saturated fixed-point one.
// clip() is also the loop's safe-mode torque bound.
#pragma once

#include <cstdint>
#include <type_traits>

#include "mpic/control/params.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"

namespace mpic::control {

/// A value clipped to an interval, and whether it was.
template <typename T>
struct Clipped {
  T value;
  bool clipped;
};

/// t clipped to [lo, hi] if on (branch-free), else t.
template <typename T>
Clipped<T> clip(T t, T lo, T hi, bool on) {
  using Ops = linalg::ScalarOps<T>;
  const bool above = on & (hi < t);
  const bool below = on & (t < lo);
  return {Ops::select(above, hi, Ops::select(below, lo, t)), static_cast<bool>(above | below)};
}

/// The bound of a floating-point build's torque [N m]: far beyond any actuator and any arm of
/// the envelope at its operating states (docs/envelope.md: the heaviest hold ~3.5e3 N m against
/// gravity), so it only ever catches a numerical blow-up (the sweep found float first-approach
/// torques of 1e29 N m).
inline constexpr double kFloatTorqueBoundNm = 1e6;

/// The previous command, for the slew-rate limit.
template <typename S, int N>
struct SlewMemory {
  Vec<Torque<S>, N> last_tau_Nm;  ///< [N m]
  bool valid;                     ///< false: the next command is not slew-limited
};

/// Limits of the configuration on tau (in place), status bits OR-ed into status; memory
/// null: no slew-rate limit (evaluate()).
template <typename S, int N, int NV>
MPIC_STAGE void apply_limits(const Params<S, N, NV>& p, const SlewMemory<S, N>* memory,
                  Vec<Torque<S>, N>& tau, std::uint32_t& status) {
  using T = Torque<S>;
  using TOps = linalg::ScalarOps<T>;
  for (int k = 0; k < N; ++k) {
    T t = tau(k);
    if constexpr (std::is_floating_point_v<T>) {
      if (!is_finite(t)) {
        t = TOps::zero();
        status |= kStatusSaturated;
      }
      constexpr T kBound = static_cast<T>(kFloatTorqueBoundNm);
      const Clipped<T> b = clip(t, -kBound, kBound, true);
      status |= flag(b.clipped, kStatusSaturated);
      t = b.value;
    }
    if (memory != nullptr && memory->valid) {
      const T slew = p.slew_max_per_step_Nm[k];
      const T last = memory->last_tau_Nm(k);
      const Clipped<T> c = clip(t, last - slew, last + slew, TOps::zero() < slew);
      status |= flag(c.clipped, kStatusSlewLimit);
      t = c.value;
    }
    const T tmax = p.tau_max_Nm[k];
    const Clipped<T> c = clip(t, -tmax, tmax, TOps::zero() < tmax);
    status |= flag(c.clipped, kStatusTorqueLimit);
    tau(k) = c.value;
  }
}

}  // namespace mpic::control
