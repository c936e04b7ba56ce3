// The control step's input (Sample), output (Command) and workspace (StepData, Pinocchio's
// Data): every quantity one stage hands to the next, preallocated with the controller (static
// storage on the target), written in full by the stage that owns it before anything reads it.
//
// Task vectors and J_c stack the points as [v1; v2; e], kPointRows rows each (step_types.hpp).
#pragma once

#include <cstdint>

#include "mpic/control/step_types.hpp"
#include "mpic/model/planar_dynamics.hpp"

namespace mpic::control {

/// One sample of the arm (the controller's input), finite (the loop's sample gate and the C
/// ABI's conversion check it; the step does not).
template <typename S, int N, int NV>
struct Sample {
  Time<S> t_s;                           ///< trajectory time [s]
  Vec<S, N> q_rad;                       ///< joint angles [rad]
  Vec<Rate<S>, N> qd_radps;              ///< joint velocities [rad/s]
  Vec<Force<S>, kPointRows> f_e;         ///< measured end-effector force (its task axes)
  Vec<Force<S>, kPointRows> f_v[linalg::detail::extent(NV > 0 ? NV : 1)];  ///< measured virtual end-point forces
};

/// The controller's output.
template <typename S, int N>
struct Command {
  Vec<Torque<S>, N> tau_Nm;    ///< joint torques [N m]
  std::uint32_t status;        ///< StatusBit flags
  std::int32_t level_rank[2];  ///< rank found per level (diagnostic)
};

/// The workspace of one step.
template <typename S, int N, int NV>
struct StepData {
  static constexpr int kRows = kTaskRows<NV>;
  // Task space (task_space.hpp): X, J_c, J̇q̇ and J_c qd of every task row; the dynamics; the
  // mobilities X = M^-1 J_c^T and S = J_c M^-1 J_c^T (41).
  Vec<S, kRows> x;                          ///< task coordinates X [m | rad]
  Mat<S, kRows, N> jc;                      ///< J_c [m/rad | rad/rad]
  Vec<TaskAccel<S>, kRows> jdq;             ///< J̇_c qd [m/s^2 | rad/s^2]
  Vec<TaskVel<S>, kRows> v;                 ///< J_c qd [m/s | rad/s]
  model::Dynamics<S, N> dyn;                ///< M(q) [kg m^2], h(q, qd) [N m]
  bool m_ok;                                ///< M's Cholesky pivots above their floor
  Mat<Mobility<S>, N, kRows> xm;            ///< M^-1 J_c^T
  Mat<TaskMobility<S>, kRows, kRows> s;     ///< J_c M^-1 J_c^T [1/kg]
  Vec<Force<S>, kRows> f_c;                 ///< measured forces F_c [N | N m]
  // The end-effector level (levels.hpp).
  Mat<TaskInertia<S>, 3, 3> p1;             ///< level 1's task inertia C_e^T G1^+ C_e [kg]
  Mat<TaskInertia<S>, 3, 3> lambda;         ///< Lambda = S_ee^+ of (41) [kg]
  std::int32_t rank_e;                      ///< rank of level 1's Gram matrix
  std::int32_t rank_lambda;                 ///< rank of Lambda (rank_e when every axis is targeted)
  // Dissipation (51)/(52) and the natural task acceleration (dissipation.hpp, task_space.hpp).
  Vec<Torque<S>, N> tau_d;                  ///< tau_d [N m]
  Vec<TaskAccel<S>, kRows> nu;              ///< nu = J_c M^-1 (J_c^T F_c + tau_d)
  // Targets (targets.hpp): period-average deviations and the wanted task accelerations.
  Vec<S, kRows> dx;                         ///< dX_avg [m | rad]
  Vec<TaskVel<S>, kRows> dxd;               ///< dXd_avg [m/s | rad/s]
  Vec<TaskAccel<S>, kRows> add;             ///< Xdd^d_avg [m/s^2 | rad/s^2]
  Vec<TaskAccel<S>, kRows> a;               ///< a = M_eff^-1 g - J̇q̇ (the hierarchical laws)
  // The levels' task forces (levels.hpp, first_approach.hpp).
  Vec<TaskForce<S>, kRows> f_task;          ///< f_c of tau = h + tau_d + J_c^T f_c [N | N m]
};

}  // namespace mpic::control
