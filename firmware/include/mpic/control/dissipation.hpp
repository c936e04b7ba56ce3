// The dissipative joint torque of the paper's (51) and (52):
//     tau_d = -d P w,   P w = w - J_e^T Lambda J_e M^-1 w   (the end-effector's null space)
// with w = qd for (51) (the conventional law, or no virtual end-point), and for (52)
//     w = [I - (J_v-bar^T P)^+ (J_v-bar^T P)] qd,
// the projection of qd on the null space of J_v-bar^T P, computed as qd - Y (Y^T Y)^+ Y^T qd
// with Y = P^T M^-1 J_v^T (the row space of J_v-bar^T P is that of Y^T; docs/controller.md).
// Y^T Y's pseudo-inverse drops eigenvalues at or below kRankRelTol |X_v|_F^2 (step_types.hpp):
// (52)'s J_v-bar needs a pseudo-inverse where J_v is rank-deficient.
#pragma once

#include "mpic/control/params.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"

namespace mpic::control {

/// tau_d of (51) or (52) at joint velocities qd_radps (reads d.xm, d.s, d.jc, d.lambda).
template <typename S, int N, int NV>
MPIC_STAGE void dissipation(const Params<S, N, NV>& p, const Vec<Rate<S>, N>& qd_radps, StepData<S, N, NV>& d) {
  constexpr int kE = kVirtualRows<NV>;
  Vec<Rate<S>, N> w = qd_radps;
  if constexpr (NV > 0) {
    if (p.use_52) {
      constexpr int kV = kVirtualRows<NV>;
      // Y = X_v - X_e Lambda S_ev = P^T M^-1 J_v^T.
      Mat<Ratio<S>, 3, kV> lam_sev;
      const Mat<TaskMobility<S>, 3, kV> s_ev = block<kE, 0, 3, kV>(d.s);
      linalg::matmul(d.lambda, s_ev, lam_sev);
      Mat<Mobility<S>, N, kV> y;
      for (int k = 0; k < N; ++k) {
        for (int c = 0; c < kV; ++c) {
          linalg::Dot<Mobility<S>, Ratio<S>> acc{};
          acc.add(d.xm(k, c));
          MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(d.xm(k, kE + r), lam_sev(r, c));
          y(k, c) = acc.template result<Mobility<S>>();
        }
      }
      // Pi qd = Y (Y^T Y)^+ Y^T qd with (Y^T Y)^+ = h h^T (psd_pinv_factor); the rank
      // threshold kRankRelTol |X_v|_F^2 on the eigenvalues of Y^T Y is kSigmaRelTol |X_v|_F
      // on the singular values of Y.
      Mat<GramWork<S>, kV, kV> yty;
      linalg::gram(y, yty);
      linalg::Dot<Mobility<S>, Mobility<S>> xv_sq{};
      for (int k = 0; k < N; ++k)
        MPIC_UNROLL for (int c = 0; c < kV; ++c) xv_sq.mac(d.xm(k, c), d.xm(k, c));
      Mat<GramFactor<S>, kV, kV> h;
      // Y's columns lie in the N - rank(Lambda) dimensions the end-effector leaves free.
      (void)linalg::psd_pinv_factor<Unit<S>>(
          yty, threshold<S>(Tol::kEigen, xv_sq.template result<GramWork<S>>()), h, N - d.rank_lambda);
      Vec<MobRate<S>, kV> u;
      linalg::matvec_t(y, qd_radps, u);
      Vec<ProjCoef<S>, kV> hu;
      linalg::matvec_t(h, u, hu);
      Vec<Momentum<S>, kV> kcoef;
      linalg::matvec(h, hu, kcoef);
      for (int k = 0; k < N; ++k) {
        linalg::Dot<Mobility<S>, Momentum<S>> acc{};  // qd - Pi qd, rounded once
        acc.add(qd_radps(k));
        MPIC_UNROLL for (int c = 0; c < kV; ++c) acc.msub(y(k, c), kcoef(c));
        w(k) = acc.template result<Rate<S>>();
      }
    }
  }
  // tau_d = -d P w, P w = w - J_e^T (Lambda (X_e^T w)).
  Vec<MobRate<S>, 3> se;
  for (int r = 0; r < 3; ++r) {
    linalg::Dot<Mobility<S>, Rate<S>> acc{};
    MPIC_UNROLL for (int k = 0; k < N; ++k) acc.mac(d.xm(k, kE + r), w(k));
    se(r) = acc.template result<MobRate<S>>();
  }
  Vec<Momentum<S>, 3> pe;
  linalg::matvec(d.lambda, se, pe);
  for (int k = 0; k < N; ++k) {
    linalg::Dot<S, Momentum<S>> acc{};  // P w, rounded once
    acc.add(w(k));
    MPIC_UNROLL for (int r = 0; r < 3; ++r) acc.msub(d.jc(kE + r, k), pe(r));
    const Rate<S> pw = acc.template result<Rate<S>>();
    d.tau_d(k) = -linalg::multiply<Torque<S>>(p.d_Nms, pw);
  }
}

}  // namespace mpic::control
