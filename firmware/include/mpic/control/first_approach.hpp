// The first approach (the paper's Sec. III): all task points in one level with the realised
// impedance (35)-(37) of the optimal joint impedance (17)-(33).
//
// In an orthonormal basis U_p of the range of J_c (J_c = J_ca J_cb with J_ca = U_p, (17);
// range_basis: Gram-Schmidt with column pivoting, the law being invariant under the basis):
// with G = U_p^T W^2 U_p and H_A = U_p^T W^2 A^-1 W^2 U_p, the realised A~ = U_p (G H_A^-1 G)
// U_p^T for A = M_c, B_c, K_c (the paper's (27), (30), (32) and (35)-(37) for that J_ca),
// evaluated as R^T (Q^T D_A Q)^-1 R from the QR factorisation W U_p = Q R and D_A = W A^-1 W
// (the same matrix: G = R^T R, H_A = R^T Q^T D_A Q R), which inverts a matrix of condition
// cond(W)^2 cond(A) at most instead of cond(W)^4 cond(A) and multiplies by R (cond <= cond W)
// instead of G (cond(W)^2; docs/controller.md, Levels). The
// level's p equations U_p^T (J_c qdd + J̇q̇) = E^-1 U_p^T g (E = U_p^T M~_eff U_p, g of (34)
// with its term (M~ - M_c) J̇q̇) hold exactly; the remaining freedom is closest to the natural
// motion in the metric M. Every inverse runs the same instructions for every rank (the
// dropped columns are replaced by the identity).
#pragma once

#include <limits>
#include <type_traits>

#include "mpic/control/levels.hpp"
#include "mpic/control/params.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/step_types.hpp"

namespace mpic::control {

namespace detail {

/// Relative pivot floor of masked_spd_inverse.
inline constexpr double kSpdRelFloor = 1e-12;

/// The inverse of the SPD block of a on the kept rows and columns (zero elsewhere), by
/// Cholesky with the dropped rows and columns replaced by the identity: the same
/// instructions for every rank. A pivot at the floor (not SPD) gives a bounded result.
template <typename S, typename TI, typename T, int N>
void masked_spd_inverse(const Mat<T, N, N>& a, const bool (&keep)[linalg::detail::extent(N)],
                        Mat<TI, N, N>& out) {
  // In one working format for all: it must hold the entries and 1/sqrt of the pivots.
  using W = SpdWork<S>;
  using TOps = linalg::ScalarOps<W>;
  // Its lower triangle only: cholesky_factor reads no other.
  Mat<W, N, N> m{};
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j <= i; ++j) {
      const W eye = i == j ? TOps::one() : TOps::zero();
      m(i, j) = TOps::select(keep[i] & keep[j], linalg::multiply<W>(a(i, j), one_unit<S>()), eye);
    }
  }
  // The pivot floor, relative to the largest kept diagonal entry (the matrix's own scale):
  // H_A, E and U^T S U are positive definite on the kept columns by construction, so a pivot
  // at the floor is a numerically broken factor whatever the units (a stiff target under a
  // small weight has H_K ~ 1e-7 m/N). Fixed point: at least one LSB.
  W scale = TOps::zero();
  for (int i = 0; i < N; ++i) scale = TOps::select(keep[i] && scale < m(i, i), m(i, i), scale);
  W floor = linalg::multiply<W>(konst<RelTol<S>>(kSpdRelFloor), scale);
  if constexpr (std::is_floating_point_v<W>) {
    floor = TOps::select(floor > TOps::zero(), floor, std::numeric_limits<W>::min());
  } else {
    floor = TOps::select(floor.raw() < 1, W::epsilon(), floor);
  }
  linalg::CholeskyFactor<W, N> f;  // written in full
  (void)linalg::cholesky_factor(m, floor, f);
  Mat<TI, N, N> inv;  // written in full
  linalg::cholesky_inverse<CholTmp<S>>(f, inv);
  using IOps = linalg::ScalarOps<TI>;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) out(i, j) = IOps::select(keep[i] & keep[j], inv(i, j), IOps::zero());
}

/// R^T (Q^T D_A Q)^-1 R (= G H_A^-1 G), inverted on the kept columns.
template <typename S, typename TQ, typename TE, int R, int N>
void realised(const Mat<Unit<Svd<S>>, R, N>& q, const Mat<TQ, R, R>& d_a, const Mat<Weight<S>, N, N>& r,
              const bool (&keep)[linalg::detail::extent(N)], Mat<TE, N, N>& out) {
  Mat<TQ, N, N> h;  // written in full (and h_inv, below)
  // D_A is block diagonal (a target per point), R upper triangular: their zeros are skipped.
  linalg::congruence_t<TQ, linalg::BlockDiagonal<kPointRows>>(q, d_a, h);
  Mat<TE, N, N> h_inv;
  masked_spd_inverse<S>(h, keep, h_inv);
  linalg::congruence_t<TE, linalg::UpperTriangular>(r, h_inv, out);
}

/// W U = Q R by modified Gram-Schmidt (W = diag w, U with orthonormal kept columns and zero
/// dropped ones): Q's kept columns orthonormal, its dropped ones zero; R upper triangular,
/// 1 on the dropped diagonal (R^T X R is then zero on the dropped rows and columns of X).
/// W U has condition <= cond W, so the orthogonality lost is of that order times the
/// rounding; |R_ij| <= |W|, and every kept diagonal is >= min w.
template <typename S, int R, int N>
void weighted_qr(const Mat<Unit<Svd<S>>, R, N>& u, const Vec<Weight<S>, R>& w,
                 const bool (&keep)[linalg::detail::extent(N)], Mat<Unit<Svd<S>>, R, N>& q,
                 Mat<Weight<S>, N, N>& r) {
  using WT = Weight<S>;
  using UnitS = Unit<Svd<S>>;
  using WOps = linalg::ScalarOps<WT>;
  using UOps = linalg::ScalarOps<UnitS>;
  r = Mat<WT, N, N>::zero();
  for (int j = 0; j < N; ++j) {
    Vec<WT, R> v{};
    for (int m = 0; m < R; ++m) v(m) = linalg::multiply<WT>(u(m, j), w(m));
    for (int i = 0; i < j; ++i) {
      linalg::Dot<UnitS, WT> rij{};
      MPIC_UNROLL for (int m = 0; m < R; ++m) rij.mac(q(m, i), v(m));
      r(i, j) = rij.template result<WT>();
      MPIC_UNROLL for (int m = 0; m < R; ++m) {
        linalg::Dot<UnitS, WT> acc{};  // v - r_ij q_i, rounded once
        acc.add(v(m));
        acc.msub(q(m, i), r(i, j));
        v(m) = acc.template result<WT>();
      }
    }
    // r_jj = |v|, q_j = v / |v|; a dropped column (v = 0) takes 1 and stays zero.
    linalg::Dot<WT, WT> n2{};
    MPIC_UNROLL for (int m = 0; m < R; ++m) n2.mac(v(m), v(m));
    n2.add(WOps::select(keep[j], WOps::zero(), WOps::one()));
    WT root, inv_root;
    linalg::detail::root_and_inverse(n2, root, inv_root);
    r(j, j) = root;
    for (int m = 0; m < R; ++m)
      q(m, j) = UOps::select(keep[j], linalg::multiply<UnitS>(v(m), inv_root), UOps::zero());
  }
}

/// An orthonormal basis of the range of a (R x N) by Gram-Schmidt with column pivoting: step k
/// takes the column of largest residual norm among those not taken (branch-free selects on the
/// exact sums of squares: the square root is monotonic, so only the chosen one is taken), keeps
/// it iff that norm is above tol (the rank decision, in the units of a, as on the singular
/// values of an SVD: pivoted residual norms do not increase and reveal the rank), orthogonalises
/// it once more against the columns kept so far (Gram-Schmidt twice: orthogonal to rounding
/// whatever the condition of a), normalises it into u(:, k), and removes its direction from
/// every column. A dropped step leaves u(:, k) zero. Returns the rank; keep[k] per column of u.
/// The same instructions for every input and every rank.
template <typename S, int R, int N>
int range_basis(Mat<Svd<S>, R, N> a, Svd<S> tol, Mat<Unit<Svd<S>>, R, N>& u,
                bool (&keep)[linalg::detail::extent(N)]) {
  using SvdT = Svd<S>;
  using UnitS = Unit<SvdT>;
  using SOps = linalg::ScalarOps<SvdT>;
  using UOps = linalg::ScalarOps<UnitS>;
  u = Mat<UnitS, R, N>::zero();
  bool taken[linalg::detail::extent(N)] = {};
  int rank = 0;
  for (int k = 0; k < N; ++k) {
    // The pivot: the largest residual norm among the columns not taken (the first of equal),
    // compared as exact sums of squares; the square root of the chosen one only.
    linalg::Dot<SvdT, SvdT> best{};
    bool found = false;
    int p = 0;
    for (int j = 0; j < N; ++j) {
      linalg::Dot<SvdT, SvdT> n2{};
      MPIC_UNROLL for (int m = 0; m < R; ++m) n2.mac(a(m, j), a(m, j));
      const bool open = !taken[j];
      const bool first = !found;
      const bool better = open & (first | n2.greater(best));
      best = linalg::Dot<SvdT, SvdT>::select(better, n2, best);
      p = linalg::detail::select_index(better, j, p);
      found |= better;
    }
    keep[k] = tol < best.template sqrt_result<SvdT>();
    rank += static_cast<int>(keep[k]);
    Vec<SvdT, R> col;
    for (int m = 0; m < R; ++m) {
      SvdT c = a(m, 0);
      for (int j = 1; j < N; ++j) c = SOps::select(p == j, a(m, j), c);
      col(m) = c;
    }
    for (int j = 0; j < N; ++j) taken[j] |= p == j;
    // Once more against the basis so far (the columns already removed leave rounding only).
    for (int i = 0; i < k; ++i) {
      linalg::Dot<UnitS, SvdT> r{};
      MPIC_UNROLL for (int m = 0; m < R; ++m) r.mac(u(m, i), col(m));
      const SvdT rik = r.template result<SvdT>();
      MPIC_UNROLL for (int m = 0; m < R; ++m) {
        linalg::Dot<UnitS, SvdT> acc{};
        acc.add(col(m));
        acc.msub(u(m, i), rik);
        col(m) = acc.template result<SvdT>();
      }
    }
    linalg::Dot<SvdT, SvdT> n2{};
    MPIC_UNROLL for (int m = 0; m < R; ++m) n2.mac(col(m), col(m));
    const SvdT norm = SOps::select(keep[k], n2.template sqrt_result<SvdT>(), SOps::one());
    for (int m = 0; m < R; ++m)
      u(m, k) = UOps::select(keep[k], linalg::divide<UnitS>(col(m), norm), UOps::zero());
    // Remove u(:, k)'s direction from every column (a taken one is left with rounding).
    for (int j = 0; j < N; ++j) {
      linalg::Dot<UnitS, SvdT> r{};
      MPIC_UNROLL for (int m = 0; m < R; ++m) r.mac(u(m, k), a(m, j));
      const SvdT rkj = r.template result<SvdT>();
      MPIC_UNROLL for (int m = 0; m < R; ++m) {
        linalg::Dot<UnitS, SvdT> acc{};
        acc.add(a(m, j));
        acc.msub(u(m, k), rkj);
        a(m, j) = acc.template result<SvdT>();
      }
    }
  }
  return rank;
}

}  // namespace detail

/// d.f_task of the first approach (reads d.jc, d.jdq, d.s, d.dx, d.dxd, d.add, d.f_c, d.nu).
template <typename S, int N, int NV>
LevelRanks first_approach(const Params<S, N, NV>& p, StepData<S, N, NV>& d) {
  constexpr int kRows = kTaskRows<NV>;
  using SvdT = Svd<S>;
  using UnitS = linalg::UnitOf<SvdT>;
  // U_p: an orthonormal basis of the range of J_c (everything below is invariant under the
  // choice of that basis: U_p -> U_p O changes every matrix by O^T (.) O and f not at all).
  Mat<SvdT, kRows, N> jc;  // written in full
  for (int i = 0; i < kRows; ++i)
    for (int k = 0; k < N; ++k) jc(i, k) = linalg::multiply<SvdT>(d.jc(i, k), one_unit<S>());
  const SvdT tol = threshold<S>(Tol::kSigma, frobenius(jc));
  Mat<UnitS, kRows, N> u;  // range_basis writes every matrix below in full
  bool keep[linalg::detail::extent(N)] = {};
  const int rank = detail::range_basis<S>(jc, tol, u, keep);
  // W U = Q R; A~ (in the basis) = G H_A^+ G = R^T (Q^T D_A Q)^+ R, D_A = W A^-1 W.
  Mat<UnitS, kRows, N> qw;
  Mat<Weight<S>, N, N> rw;
  detail::weighted_qr<S>(u, p.w, keep, qw, rw);
  Mat<ImpM<S>, N, N> e_m;
  Mat<ImpB<S>, N, N> e_b;
  Mat<ImpK<S>, N, N> e_k;
  detail::realised<S>(qw, p.d_m, rw, keep, e_m);
  detail::realised<S>(qw, p.d_b, rw, keep, e_b);
  detail::realised<S>(qw, p.d_k, rw, keep, e_k);
  // E = E_M + dt/2 E_B + dt^2/4 E_K = E_M + h (E_B + h E_K), h = dt/2, and its inverse.
  Mat<ImpM<S>, N, N> e_eff;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j)
      e_eff(i, j) = e_m(i, j) + linalg::multiply<ImpM<S>>(
                                    p.half_dt_s, e_b(i, j) + linalg::multiply<ImpB<S>>(
                                                                 p.half_dt_s, e_k(i, j)));
  Mat<InvMass<S>, N, N> e_inv;
  detail::masked_spd_inverse<S>(e_eff, keep, e_inv);
  // U^T g = E_M U^T (Xdd^d + J̇q̇) - E_B U^T dXd - E_K U^T dX + U^T F - U^T M_c J̇q̇
  // (g of (34) with its term (M~ - M_c) J̇q̇).
  Vec<Force<S>, kRows> mc_jdq{};
  linalg::matvec(p.m_c, d.jdq, mc_jdq);
  Vec<TaskAccel<S>, N> u_acc{}, u_jdq{}, u_nu{};
  Vec<TaskVel<S>, N> u_vel{};
  Vec<S, N> u_dx{};
  Vec<Force<S>, N> u_f{};
  for (int j = 0; j < N; ++j) {
    linalg::Dot<UnitS, TaskAccel<S>> a1{}, a2{}, a3{};
    linalg::Dot<UnitS, TaskVel<S>> a4{};
    linalg::Dot<UnitS, S> a5{};
    linalg::Dot<UnitS, Force<S>> a6{};
    for (int i = 0; i < kRows; ++i) {
      a1.mac(u(i, j), d.add(i));
      a2.mac(u(i, j), d.jdq(i));
      a3.mac(u(i, j), d.nu(i));
      a4.mac(u(i, j), d.dxd(i));
      a5.mac(u(i, j), d.dx(i));
      a6.mac(u(i, j), d.f_c(i));
      a6.msub(u(i, j), mc_jdq(i));
    }
    u_acc(j) = a1.template result<TaskAccel<S>>() + a2.template result<TaskAccel<S>>();
    u_jdq(j) = a2.template result<TaskAccel<S>>();
    u_nu(j) = a3.template result<TaskAccel<S>>();
    u_vel(j) = a4.template result<TaskVel<S>>();
    u_dx(j) = a5.template result<S>();
    u_f(j) = a6.template result<Force<S>>();
  }
  Vec<Force<S>, N> ug{};
  for (int i = 0; i < N; ++i) {
    linalg::Dot<ImpM<S>, TaskAccel<S>> am{};
    linalg::Dot<ImpB<S>, TaskVel<S>> ab{};
    linalg::Dot<ImpK<S>, S> ak{};
    for (int j = 0; j < N; ++j) {
      am.mac(e_m(i, j), u_acc(j));
      ab.mac(e_b(i, j), u_vel(j));
      ak.mac(e_k(i, j), u_dx(j));
    }
    ug(i) = am.template result<Force<S>>() - ab.template result<Force<S>>() -
            ak.template result<Force<S>>() + u_f(i);
  }
  // a_p = E^+ U^T g - U^T J̇q̇; the level: U^T J_c qdd = a_p, solved in the metric M:
  // z = (U^T S U)^+ (a_p - U^T nu), f = U z.
  Vec<TaskAccel<S>, N> c{};
  for (int i = 0; i < N; ++i) {
    linalg::Dot<InvMass<S>, Force<S>> acc{};
    for (int j = 0; j < N; ++j) acc.mac(e_inv(i, j), ug(j));
    c(i) = acc.template result<TaskAccel<S>>() - u_jdq(i) - u_nu(i);
  }
  Mat<TaskMobility<S>, N, N> gp;
  linalg::congruence_t<TaskMobility<S>>(u, d.s, gp);
  Mat<TaskInertia<S>, N, N> gp_inv;
  detail::masked_spd_inverse<S>(gp, keep, gp_inv);
  Vec<TaskForce<S>, N> z{};
  linalg::matvec(gp_inv, c, z);
  linalg::matvec(u, z, d.f_task);
  return LevelRanks{{rank, 0}};
}

}  // namespace mpic::control
