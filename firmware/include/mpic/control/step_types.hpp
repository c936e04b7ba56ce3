// The control step's vocabulary, written once: the type of every quantity per scalar (alias
// templates over ControlTypes and ModelTypes, types.hpp and the model), the sizes of the
// stacked task vectors, the status bits, and the small helpers every stage uses (compile-time
// constants, branch-free flags, rank thresholds).
//
// Task vectors stack the points in the order of J_c = [J_v1; J_v2; J_e] (the paper's (8)):
// kPointRows = 3 rows per point (x, y, phi, or polar phi, r and a free row), the virtual
// end-points first, the end-effector last.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "mpic/control/config.hpp"
#include "mpic/control/types.hpp"
#include "mpic/fixed/fixed.hpp"
#include "mpic/linalg/linalg.hpp"
#include "mpic/model/planar_kinematics.hpp"

/// A stage of the control step, inlined into Controller::compute: on the target the step is
/// one function, as a hand-written one would be (no call per stage, and the compiler sees that
/// the parameters and the workspace are distinct objects).
#if defined(__GNUC__)
#define MPIC_STAGE inline __attribute__((always_inline))
#else
#define MPIC_STAGE inline
#endif

namespace mpic::control {

using linalg::Mat;
using linalg::Vec;

// ------------------------------------------------------------------ quantities
// Model quantities (model::ModelTypes) the step reads.
template <typename S> using Rate = typename model::ModelTypes<S>::rate_type;         ///< [rad/s]
template <typename S> using ModelAccel = typename model::ModelTypes<S>::accel_type;  ///< [m/s^2]
template <typename S> using Inertia = typename model::ModelTypes<S>::inertia_type;   ///< M(q) [kg m^2]
template <typename S> using Unit = linalg::UnitOf<S>;  ///< dimensionless, |x| <= 1
// The controller's own (ControlTypes, types.hpp: units and Q formats there).
template <typename S> using Time = typename ControlTypes<S>::time_type;
template <typename S> using Period = typename ControlTypes<S>::period_type;
template <typename S> using Force = typename ControlTypes<S>::force_type;
template <typename S> using TaskVel = typename ControlTypes<S>::task_vel_type;
template <typename S> using TaskAccel = typename ControlTypes<S>::task_accel_type;
template <typename S> using GainM = typename ControlTypes<S>::gain_m_type;
template <typename S> using GainB = typename ControlTypes<S>::gain_b_type;
template <typename S> using GainK = typename ControlTypes<S>::gain_k_type;
template <typename S> using InvMass = typename ControlTypes<S>::inv_mass_type;
template <typename S> using SqrtMass = typename ControlTypes<S>::sqrt_mass_type;
template <typename S> using Mobility = typename ControlTypes<S>::mobility_type;
template <typename S> using HalfMobility = typename ControlTypes<S>::half_mobility_type;
template <typename S> using TaskMobility = typename ControlTypes<S>::task_mobility_type;
template <typename S> using TaskInertia = typename ControlTypes<S>::task_inertia_type;
template <typename S> using TaskForce = typename ControlTypes<S>::task_force_type;
template <typename S> using Torque = typename ControlTypes<S>::torque_type;
template <typename S> using Damping = typename ControlTypes<S>::damping_type;
template <typename S> using Svd = typename ControlTypes<S>::svd_type;
template <typename S> using CmpM = typename ControlTypes<S>::cmp_m_type;
template <typename S> using CmpB = typename ControlTypes<S>::cmp_b_type;
template <typename S> using CmpK = typename ControlTypes<S>::cmp_k_type;
template <typename S> using ImpM = typename ControlTypes<S>::imp_m_type;
template <typename S> using ImpB = typename ControlTypes<S>::imp_b_type;
template <typename S> using ImpK = typename ControlTypes<S>::imp_k_type;
template <typename S> using Weight = typename ControlTypes<S>::weight_type;
template <typename S> using RelTol = typename ControlTypes<S>::rel_tol_type;
template <typename S> using MobRate = typename ControlTypes<S>::mob_rate_type;
template <typename S> using Momentum = typename ControlTypes<S>::momentum_type;
template <typename S> using Ratio = typename ControlTypes<S>::ratio_type;
template <typename S> using Poly = typename ControlTypes<S>::poly_type;
template <typename S> using InvTime = typename ControlTypes<S>::inv_time_type;
template <typename S> using InvTimeSq = typename ControlTypes<S>::inv_time_sq_type;
template <typename S> using CholTmp = typename ControlTypes<S>::chol_tmp_type;
template <typename S> using SpdWork = typename ControlTypes<S>::spd_work_type;
template <typename S> using GramWork = typename ControlTypes<S>::gram_work_type;
template <typename S> using GramFactor = typename ControlTypes<S>::gram_factor_type;
template <typename S> using InertiaFactor = typename ControlTypes<S>::inertia_factor_type;
template <typename S> using ProjCoef = typename ControlTypes<S>::proj_coef_type;

// ------------------------------------------------------------------ sizes
/// Task points of a controller with NV virtual end-points: [v1, v2, e].
template <int NV> inline constexpr int kPoints = NV + 1;
/// Rows of J_c = [J_v; J_e].
template <int NV> inline constexpr int kTaskRows = kPointRows * (NV + 1);
/// Rows of J_v; the end-effector's rows of J_c start here.
template <int NV> inline constexpr int kVirtualRows = kPointRows * NV;
/// Size of the virtual end-points' block matrices (1 where there are none, a Mat needs > 0).
template <int NV> inline constexpr int kVirtualBlock = NV > 0 ? kPointRows * NV : 1;
/// Index of the end-effector among the points.
template <int NV> inline constexpr int kEndEffector = NV;

// ------------------------------------------------------------------ status
/// Status bits of a Command (also the C ABI's MPIC_CTL_STATUS_* and torque_command_t's).
enum StatusBit : std::uint32_t {
  kStatusSaturated = 1u << 0,        ///< a fixed-point value saturated in this step
  kStatusTorqueLimit = 1u << 1,      ///< the torque limit clipped the command
  kStatusSlewLimit = 1u << 2,        ///< the slew-rate limit clipped the command
  kStatusNearSingular = 1u << 3,     ///< end-effector level rank-deficient, or M's pivot floor
  kStatusConfigRejected = 1u << 4,   ///< the last configure() was rejected
  kStatusNotConfigured = 1u << 5,    ///< no valid configuration yet: zero torque
  kStatusBadSample = 1u << 6,        ///< the sample could not be converted (C ABI): zero torque
};

/// bit if cond, else 0, without a branch.
inline std::uint32_t flag(bool cond, StatusBit bit) {
  return static_cast<std::uint32_t>(cond) * static_cast<std::uint32_t>(bit);
}

// ------------------------------------------------------------------ constants
namespace detail {

/// A compile-time constant of type T (for Fixed: rounded to the format at compile time).
template <typename T>
constexpr T konst(double x) {
  if constexpr (std::is_floating_point_v<T>) {
    return static_cast<T>(x);
  } else {
    const double scaled = x * static_cast<double>(std::int64_t{1} << T::kFracBits);
    return T::from_raw_unchecked(
        static_cast<std::int32_t>(scaled >= 0 ? scaled + 0.5 : scaled - 0.5));
  }
}

}  // namespace detail

/// x is finite (always, for fixed point).
template <typename T>
bool is_finite(T x) {
  if constexpr (std::is_floating_point_v<T>) {
    return std::isfinite(x);
  } else {
    (void)x;
    return true;
  }
}

/// |x| <= limit, and x finite (false for NaN).
template <typename T>
bool within(T x, T limit) {
  return !(x > limit) && !(x < -limit) && is_finite(x);
}

/// 1 and 1/2 in the unit format.
template <typename S>
Unit<S> one_unit() {
  return linalg::ScalarOps<Unit<S>>::one();
}
template <typename S>
Unit<S> half_unit() {
  return detail::konst<Unit<S>>(0.5);
}

/// pi [rad], the double the step's constants are rounded from.
inline constexpr double kPi = 3.14159265358979323846;

/// Radius below which a polar task point's divisions by r use this instead [m].
inline constexpr double kPolarMinRadiusM = 1e-3;

// ------------------------------------------------------------------ rank thresholds
/// Relative rank threshold of the levels' pseudo-inverses: an eigenvalue of a level's Gram
/// matrix below kRankRelTol times its trace before projection counts as zero (a singular
/// value ratio of ~3e-3). Between the fixed-point noise floor of a structurally singular
/// Gram (~1e-7 relative) and the conditioning of the paper's postures (> 1e-3).
inline constexpr double kRankRelTol = 1e-5;
/// The same for singular values (the SVD of J_c in the first approach): sqrt(kRankRelTol),
/// relative to the Frobenius norm. (52)'s projected mobility Y is judged by the eigenvalues of
/// Y^T Y against kRankRelTol |X_v|_F^2: the same threshold.
inline constexpr double kSigmaRelTol = 3.1622776601683795e-3;

/// Which relative threshold: eigenvalues (kRankRelTol) or singular values (kSigmaRelTol).
enum class Tol { kEigen, kSigma };

/// The rank threshold of `kind` times `scale` (scale <= 0: times 1), in the scale's type,
/// never 0 (a threshold of 0 would keep round-off as rank). S: the controller's scalar.
template <typename S, typename T>
T threshold(Tol kind, T scale) {
  constexpr RelTol<S> kEigenTol = detail::konst<RelTol<S>>(kRankRelTol);
  constexpr RelTol<S> kSigmaTol = detail::konst<RelTol<S>>(kSigmaRelTol);
  const RelTol<S> r = kind == Tol::kEigen ? kEigenTol : kSigmaTol;
  const T floor = linalg::ScalarOps<T>::select(scale > linalg::ScalarOps<T>::zero(), scale,
                                                linalg::ScalarOps<T>::one());
  T tol = linalg::multiply<T>(r, floor);
  if constexpr (!std::is_floating_point_v<T>) {
    tol = linalg::ScalarOps<T>::select(tol.raw() < 1, T::epsilon(), tol);
  }
  return tol;
}

// ------------------------------------------------------------------ small matrix helpers
/// Trace of a square matrix, in its own type.
template <typename T, int K>
T trace(const Mat<T, K, K>& a) {
  T s = linalg::ScalarOps<T>::zero();
  for (int i = 0; i < K; ++i) s += a(i, i);
  return s;
}

/// Frobenius norm of a.
template <typename T, int R, int C>
T frobenius(const Mat<T, R, C>& a) {
  linalg::Dot<T, T> s{};
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) s.mac(a(i, j), a(i, j));
  return s.template sqrt_result<T>();
}

/// The R x C block of a at (R0, C0), copied.
template <int R0, int C0, int R, int C, typename T, int RS, int CS>
Mat<T, R, C> block(const Mat<T, RS, CS>& a) {
  static_assert(R0 + R <= RS && C0 + C <= CS, "block beyond the matrix");
  Mat<T, R, C> out;  // written in full
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) out(i, j) = a(R0 + i, C0 + j);
  return out;
}

}  // namespace mpic::control
