// The hierarchical laws' levels: the conventional law (41) (the end-effector alone) and the
// second approach (41)-(48) (the end-effector, then the virtual end-points in what it leaves
// free), each level a least-squares problem in the norm M_eff (the paper's (50)), the
// remaining freedom closest to the natural motion in the metric M (Gauss's principle):
//     z = P (a - J qdd),  P = C^T G^+ C,  G = C J Q J^T C^T,
// Q = M^-1 projected on what the levels above left free, C^T C = M_eff (docs/controller.md).
//
//   end_effector_inertia  level 1's task inertia P1 = C_e^T G1^+ C_e, G1 = C_e S_ee C_e^T, and
//                         Lambda = S_ee^+ of (41) (the same matrix when no end-effector axis is
//                         free); also the dissipation's (51), (52) and the first approach's
//   hierarchical          the levels' task forces f_c (tau = h + tau_d + J_c^T f_c)
#pragma once

#include <cstdint>

#include "mpic/control/params.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"

namespace mpic::control {

/// The ranks a law found, per level (Command::level_rank).
struct LevelRanks {
  std::int32_t level[2];
};

/// A level's task inertia P = C^T G^+ C from its Gram matrix G = C (J Q J^T) C^T:
/// G^+ = h h^T (psd_pinv_factor, eigenvalues of G at or below rank_tol dropped), so
/// P = n n^T with n = C^T h (exactly symmetric, positive semi-definite). Returns rank G, at
/// most max_rank: the joints the level has free (G = C J Q J^T C^T has the rank of Q at most).
template <typename S, int K>
int task_inertia(const Mat<SqrtMass<S>, K, K>& c, const Mat<GramWork<S>, K, K>& g,
                 GramWork<S> rank_tol, int max_rank, Mat<TaskInertia<S>, K, K>& p_out) {
  Mat<GramFactor<S>, K, K> h;
  const int rank = linalg::psd_pinv_factor<Unit<S>>(g, rank_tol, h, max_rank);
  Mat<InertiaFactor<S>, K, K> n;
  linalg::matmul_at_b(c, h, n);
  linalg::gram_a_at<TaskInertia<S>>(n, p_out);
  return rank;
}

/// The rank level 1 has when the end-effector is not singular: its task dimension (2 for a
/// polar or 2-D point, 3 with the orientation), or the N joints if fewer.
template <typename S>
int full_rank_of(const PointParams<S>& e, int joints) {
  const int dim = (e.polar || !e.angular[model::kAxisPhi]) ? 2 : 3;
  return dim < joints ? dim : joints;
}

/// d.p1, d.lambda, d.rank_e and d.rank_lambda (reads d.s). The end-effector's 3 task rows
/// have rank N at most (J_e is 3 x N).
template <typename S, int N, int NV>
MPIC_STAGE void end_effector_inertia(const Params<S, N, NV>& p, StepData<S, N, NV>& d) {
  constexpr int kE = kVirtualRows<NV>;
  constexpr int kMaxRankE = N < 3 ? N : 3;
  const PointParams<S>& e = p.pts[kEndEffector<NV>];
  const auto s_ee = block<kE, kE, 3, 3>(d.s);
  Mat<GramWork<S>, 3, 3> g1;
  linalg::congruence<TaskMobility<S>>(e.c, s_ee, g1);
  d.rank_e = task_inertia<S>(e.c, g1, threshold<S>(Tol::kEigen, trace(g1)), kMaxRankE, d.p1);
  d.lambda = d.p1;
  d.rank_lambda = d.rank_e;
  if (!e.all_axes_used) {
    // Lambda = S_ee^+ (41) = h h^T.
    Mat<GramWork<S>, 3, 3> see;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) see(i, j) = linalg::multiply<GramWork<S>>(s_ee(i, j), one_unit<S>());
    Mat<GramFactor<S>, 3, 3> h;
    d.rank_lambda = linalg::psd_pinv_factor<Unit<S>>(see, threshold<S>(Tol::kEigen, trace(see)), h, kMaxRankE);
    linalg::gram_a_at<TaskInertia<S>>(h, d.lambda);
  }
}

/// The conventional law and the second approach: d.f_task from the levels (reads d.a, d.nu,
/// d.s, d.p1; the second approach also p.c_v and the virtual end-points' M_eff).
template <typename S, int N, int NV>
LevelRanks hierarchical(const Params<S, N, NV>& p, StepData<S, N, NV>& d) {
  constexpr int kRows = kTaskRows<NV>;
  constexpr int kE = kVirtualRows<NV>;
  // Level 1: z1 = P1 (a_e - nu_e).
  Vec<TaskAccel<S>, 3> de;
  for (int r = 0; r < 3; ++r) de(r) = d.a(kE + r) - d.nu(kE + r);
  Vec<TaskForce<S>, 3> z1;
  linalg::matvec(d.p1, de, z1);
  d.f_task = Vec<TaskForce<S>, kRows>::zero();
  for (int r = 0; r < 3; ++r) d.f_task(kE + r) = z1(r);
  LevelRanks ranks{{d.rank_e, 0}};
  if constexpr (NV > 0) {
    if (p.law != Law::kSecond) return ranks;
    constexpr int kV = kVirtualRows<NV>;
    const auto s_ve = block<0, kE, kV, 3>(d.s);
    const auto s_vv = block<0, 0, kV, kV>(d.s);
    // nu_v after level 1: nu_v + S_ve z1; dv = a_v - that.
    Vec<TaskAccel<S>, kV> dv;
    for (int i = 0; i < kV; ++i) {
      linalg::Dot<TaskMobility<S>, TaskForce<S>> acc{};  // rounded once
      acc.add(d.a(i));
      acc.sub(d.nu(i));
      MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(s_ve(i, r), z1(r));
      dv(i) = acc.template result<TaskAccel<S>>();
    }
    // T = S_vv - S_ve P1 S_ev (J_v M^-1 J_v^T in the end-effector's null space);
    // G2 = C_v T C_v^T, its rank judged against C_v S_vv C_v^T.
    Mat<Ratio<S>, kV, 3> sp;
    linalg::matmul(s_ve, d.p1, sp);
    Mat<TaskMobility<S>, kV, kV> t;
    for (int i = 0; i < kV; ++i) {
      for (int j = i; j < kV; ++j) {
        linalg::Dot<Ratio<S>, TaskMobility<S>> acc{};
        acc.add(s_vv(i, j));
        MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(sp(i, r), s_ve(j, r));
        t(i, j) = acc.template result<TaskMobility<S>>();
        t(j, i) = t(i, j);
      }
    }
    Mat<GramWork<S>, kV, kV> g2;
    linalg::congruence<TaskMobility<S>>(p.c_v, t, g2);
    // The rank scale trace(C_v S_vv C_v^T) = sum_j <S_vv,jj, C_j^T C_j>_F with C_j^T C_j =
    // M_eff,j (C_v is block-diagonal): one exact sum, no congruence.
    linalg::Dot<TaskMobility<S>, TaskInertia<S>> tr{};
    for (int j = 0; j < NV; ++j)
      for (int r = 0; r < 3; ++r)
        MPIC_UNROLL for (int c = 0; c < 3; ++c) tr.mac(s_vv(3 * j + r, 3 * j + c), p.pts[j].m_eff(c, r));
    // z2 = P2 dv, P2 = C_v^T G2^+ C_v.
    Mat<TaskInertia<S>, kV, kV> p2;
    // At most the N - rank_e joints level 1 leaves free.
    ranks.level[1] = task_inertia<S>(p.c_v, g2, threshold<S>(Tol::kEigen, tr.template result<GramWork<S>>()),
                                     N - d.rank_e, p2);
    Vec<TaskForce<S>, kV> z2;
    linalg::matvec(p2, dv, z2);
    // f_v = z2, f_e = z1 - P1 S_ev z2.
    Vec<TaskAccel<S>, 3> sz;
    for (int r = 0; r < 3; ++r) {
      linalg::Dot<TaskMobility<S>, TaskForce<S>> acc{};
      MPIC_UNROLL for (int i = 0; i < kV; ++i) acc.mac(s_ve(i, r), z2(i));
      sz(r) = acc.template result<TaskAccel<S>>();
    }
    Vec<TaskForce<S>, 3> pz;
    linalg::matvec(d.p1, sz, pz);
    for (int r = 0; r < 3; ++r) d.f_task(kE + r) = z1(r) - pz(r);
    for (int i = 0; i < kV; ++i) d.f_task(i) = z2(i);
  }
  return ranks;
}

}  // namespace mpic::control
