// Types of the controller's quantities, per scalar: one type for floating point, a Q format
// per quantity for fx::Fixed (ranges and error budget: docs/fixed_point.md, "Controller").
// Also the conversions the configuration path needs (double -> scalar with a range check)
// and the angle wrap of task deviations.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "mpic/fixed/binary64.hpp"
#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/intmath.hpp"
#include "mpic/model/float_trig.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace mpic::control {

/// Floating point: every quantity is Scalar.
template <typename Scalar, typename Enable = void>
struct ControlTypes {
  static_assert(std::is_floating_point_v<Scalar>, "ControlTypes: float, double or fx::Fixed<F>");
  using time_type = Scalar;           ///< trajectory time t [s]
  using period_type = Scalar;         ///< dt / 2 [s]
  using force_type = Scalar;          ///< measured forces F [N | N m]
  using task_vel_type = Scalar;       ///< task velocities J qd, Xd^d [m/s | rad/s]
  using task_accel_type = Scalar;     ///< task accelerations [m/s^2 | rad/s^2]
  using gain_m_type = Scalar;         ///< M_eff^-1 M_t, dimensionless (<= 1)
  using gain_b_type = Scalar;         ///< M_eff^-1 B_t [1/s]
  using gain_k_type = Scalar;         ///< M_eff^-1 K_t [1/s^2]
  using inv_mass_type = Scalar;       ///< M_eff^-1 [1/kg | 1/(kg m^2)]
  using sqrt_mass_type = Scalar;      ///< C with C^T C = M_eff [kg^1/2]
  using mobility_type = Scalar;       ///< M^-1 J^T, its projections [1/(kg m)]
  using half_mobility_type = Scalar;  ///< L^-1 J^T (Cholesky intermediate) [1/(kg^1/2)]
  using task_mobility_type = Scalar;  ///< J M^-1 J^T [1/kg]
  using task_inertia_type = Scalar;   ///< Lambda, C^T G^+ C [kg]
  using task_force_type = Scalar;     ///< task-space forces of the levels [N]
  using torque_type = Scalar;         ///< joint torques [N m]
  using damping_type = Scalar;        ///< d [N m s/rad]
  using svd_type = Scalar;            ///< J_c in the SVD of the first approach [m]
  using cmp_m_type = Scalar;          ///< D_M = W M_c^-1 W and Q^T D_M Q [1/kg]
  using cmp_b_type = Scalar;          ///< D_B [s/N m]
  using cmp_k_type = Scalar;          ///< D_K [m/N]
  using imp_m_type = Scalar;          ///< realised M~ in the SVD basis [kg]
  using imp_b_type = Scalar;          ///< realised B~ [N s/m]
  using imp_k_type = Scalar;          ///< realised K~ [N/m]
  using weight_type = Scalar;         ///< |W| of (22), R of W U_p = Q R
  using rel_tol_type = Scalar;        ///< relative rank thresholds
  using mob_rate_type = Scalar;       ///< J M^-1 qd [1/(kg m) rad/s]
  using momentum_type = Scalar;       ///< Lambda J M^-1 qd, (52)'s coefficients [kg m/s]
  using ratio_type = Scalar;          ///< Lambda J_e M^-1 J_v^T, dimensionless
  using poly_type = Scalar;           ///< polynomial factors of (55), dimensionless
  using inv_time_type = Scalar;       ///< 1 / tf [1/s]
  using inv_time_sq_type = Scalar;    ///< 1 / tf^2 [1/s^2]
  using chol_tmp_type = Scalar;       ///< l^-1 of the first approach's SPD inverses
  using spd_work_type = Scalar;       ///< the matrices of those inverses
  using gram_work_type = Scalar;      ///< a level's G = C J Q J^T C^T (and Y^T Y of (52)), dimensionless
  using gram_factor_type = Scalar;    ///< h with G^+ = h h^T
  using inertia_factor_type = Scalar; ///< C^T h: P = (C^T h)(C^T h)^T [kg^1/2]
  using proj_coef_type = Scalar;      ///< h^T Y^T qd of (52)'s projector [(kg m)^1/2 /s]
};

/// Fixed point: the Q formats (Fixed<F>: LSB 2^-F, range +-2^(29-F)).
template <int F>
struct ControlTypes<fx::Fixed<F>> {
  using time_type = fx::Fixed<20>;           // +-512 s, 1 us
  using period_type = fx::Fixed<28>;         // +-2 s, 3.7e-9 s
  using force_type = fx::Fixed<22>;          // +-128 N
  using task_vel_type = fx::Fixed<22>;       // +-128 m/s
  using task_accel_type = fx::Fixed<16>;     // +-8192 m/s^2
  using gain_m_type = fx::Fixed<28>;         // +-2
  using gain_b_type = fx::Fixed<20>;         // +-512 1/s
  using gain_k_type = fx::Fixed<14>;         // +-32768 1/s^2
  using inv_mass_type = fx::Fixed<22>;       // +-128 1/kg
  using sqrt_mass_type = fx::Fixed<24>;      // +-32 kg^1/2
  using mobility_type = fx::Fixed<22>;       // +-128
  using half_mobility_type = fx::Fixed<23>;  // +-64
  using task_mobility_type = fx::Fixed<21>;  // +-256 1/kg
  using task_inertia_type = fx::Fixed<18>;   // +-2048 kg
  using task_force_type = fx::Fixed<16>;     // +-8192 N
  using torque_type = fx::Fixed<16>;         // +-8192 N m
  using damping_type = fx::Fixed<20>;        // +-512 N m s/rad
  using svd_type = fx::Fixed<25>;            // +-16 m
  using cmp_m_type = fx::Fixed<24>;          // +-32 1/kg
  using cmp_b_type = fx::Fixed<26>;          // +-8
  using cmp_k_type = fx::Fixed<28>;          // +-2
  using imp_m_type = fx::Fixed<24>;          // +-32 kg
  using imp_b_type = fx::Fixed<20>;          // +-512
  using imp_k_type = fx::Fixed<16>;          // +-8192
  using weight_type = fx::Fixed<24>;         // +-32
  using rel_tol_type = fx::Fixed<28>;        // +-2
  using mob_rate_type = fx::Fixed<18>;       // +-2048
  using momentum_type = fx::Fixed<16>;       // +-8192
  using ratio_type = fx::Fixed<24>;          // +-32
  using poly_type = fx::Fixed<22>;           // +-128
  using inv_time_type = fx::Fixed<24>;       // +-32 1/s (tf >= 1/32 s)
  using inv_time_sq_type = fx::Fixed<20>;    // +-512 1/s^2
  using chol_tmp_type = fx::Fixed<20>;       // +-512
  using spd_work_type = fx::Fixed<24>;       // +-32
  using gram_work_type = fx::Fixed<22>;      // +-128: trace G; 1/sqrt(eigenvalue) for eigenvalues >= 6e-5
  using gram_factor_type = fx::Fixed<22>;    // +-128
  using inertia_factor_type = fx::Fixed<23>; // +-64 kg^1/2 (P = n n^T within Q18)
  using proj_coef_type = fx::Fixed<18>;      // +-2048
};

/// double -> fixed-point T, and what the conversion found (kNotFinite, kRange: out is then
/// 0): round(x 2^F) with ties towards +infinity, exactly, by integer operations on x's bits
/// (fx::from_binary64: the same instructions on a core without an FPU).
template <typename T>
fx::Binary64Status convert_fixed(double x, T& out) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  const fx::Binary64Value v = fx::from_binary64(bits, T::kFracBits);
  out = T::from_raw_unchecked(v.raw);
  return v.status;
}

/// double -> T for the configuration path and the message boundary: false if x is not
/// finite or does not fit T's range (out is then 0 in fixed point; convert_fixed).
template <typename T>
bool convert(double x, T& out) {
  if constexpr (std::is_floating_point_v<T>) {
    out = static_cast<T>(x);
    return std::isfinite(x) && std::fabs(x) <= static_cast<double>(std::numeric_limits<T>::max());
  } else {
    return convert_fixed(x, out) == fx::Binary64Status::kOk;
  }
}

/// Task deviations on angular axes wrapped to [-pi, pi) [rad].
template <typename Scalar, typename Enable = void>
struct AngleOps {
  /// a - 2 pi k, k = round(a / 2 pi), with 2 pi split in two (Cody-Waite): in float, 2 pi
  /// rounded to float is 1.7e-7 rad off, which a wrapped deviation would keep and a stiff,
  /// light target (the circle's 31 N m/rad on 0.0135 kg m^2) would amplify ~70-fold in torque.
  static Scalar wrap(Scalar a_rad) {
    constexpr double kTwoPi = 6.283185307179586476925286766559;
    constexpr Scalar kHi = static_cast<Scalar>(kTwoPi);
    constexpr Scalar kLo = static_cast<Scalar>(kTwoPi - static_cast<double>(kHi));
    const Scalar k = model::float_trig::nearest_integer(a_rad / kHi);
    return (a_rad - k * kHi) - k * kLo;
  }
};

template <int F>
struct AngleOps<fx::Fixed<F>> {
  /// Through a binary angle: the uint32 wrap is the angle wrap (exact up to one rounding).
  static fx::Fixed<F> wrap(fx::Fixed<F> a_rad) {
    return fx::Fixed<F>::from_raw(
        fx::intmath::turn_to_rad(fx::intmath::rad_to_turn(a_rad.raw(), F), F));
  }
};

}  // namespace mpic::control
