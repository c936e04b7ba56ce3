// The circle's desired trajectory, the paper's (55), written once:
//     phi^d(t) = phi0 + pi s^3 (20 - 30 s + 12 s^2),   s = t / tf clamped to [0, 1],
//     phid^d  = (pi / tf)   60 s^2 (1 - s)^2,
//     phidd^d = (pi / tf^2) 120 s (1 - s) (1 - 2 s)    (both zero outside 0 < s < 1);
// r^d is constant. The angle is evaluated in an arithmetic A: FormatArith<S> (the
// controller's formats, types.hpp) in the step, and compensated hi + lo arithmetic for the
// floating-point builds' precise deviation (precise_deviation.hpp). An arithmetic provides
// the types Phase (s and its powers), Frac (polynomials of s) and Angle, and
//     Phase mul_phase(Phase, Phase)    Frac times<C>(Phase s)   C s (C a small integer)
//     Frac neg(Frac)  Frac add(Frac, Frac)  Frac add_constant<C>(Frac)
//     Frac mul_frac(Frac, Phase)       Angle turn(Angle phi0, Frac f)   phi0 + pi f
//     Phase scaled_time(Time t, InvTime inv_tf)   t / tf
//     bool positive(Phase), below_one(Phase); Phase zero(), one(), select(bool, Phase, Phase)
// The rates exist in the controller's formats only (the precise deviation needs positions).
#pragma once

#include "mpic/control/step_types.hpp"

namespace mpic::control {

/// (55)'s phase: s = t / tf clamped to [0, 1], s^2, and whether the turn is in progress
/// (0 < s < 1 before clamping; the rates are zero otherwise). Branch-free.
template <typename A>
struct QuinticPhase {
  typename A::Phase s;
  typename A::Phase s2;
  bool moving;
};

template <typename A, typename TimeT, typename InvTimeT>
QuinticPhase<A> quintic_phase(TimeT t_s, InvTimeT inv_tf) {
  const typename A::Phase raw = A::scaled_time(t_s, inv_tf);
  const bool before = !A::positive(raw);
  const bool after = !A::below_one(raw);
  const typename A::Phase s = A::select(before, A::zero(), A::select(after, A::one(), raw));
  return {s, A::mul_phase(s, s), !(before | after)};
}

/// (55): phi^d = phi0 + pi s^3 (20 - 30 s + 12 s^2) [rad].
template <typename A>
typename A::Angle quintic_phi(typename A::Angle phi0_rad, const QuinticPhase<A>& ph) {
  const typename A::Phase s = ph.s;
  const typename A::Phase s2 = ph.s2;
  const typename A::Phase s3 = A::mul_phase(s2, s);
  const typename A::Frac inner =
      A::template add_constant<20>(A::add(A::neg(A::template times<30>(s)), A::template times<12>(s2)));
  return A::turn(phi0_rad, A::mul_frac(inner, s3));
}

/// The controller's formats as an arithmetic of (55): Phase in the unit format, Frac in
/// poly_type, Angle the scalar; products rounded once (linalg::multiply), sums exact.
template <typename S>
struct FormatArith {
  using Phase = Unit<S>;
  using Frac = Poly<S>;
  using Angle = S;
  static Phase scaled_time(Time<S> t_s, InvTime<S> inv_tf) { return linalg::multiply<Phase>(t_s, inv_tf); }
  static bool positive(Phase s) { return linalg::ScalarOps<Phase>::zero() < s; }
  static bool below_one(Phase s) { return s < linalg::ScalarOps<Phase>::one(); }
  static Phase zero() { return linalg::ScalarOps<Phase>::zero(); }
  static Phase one() { return linalg::ScalarOps<Phase>::one(); }
  static Phase select(bool c, Phase a, Phase b) { return linalg::ScalarOps<Phase>::select(c, a, b); }
  static Phase mul_phase(Phase a, Phase b) { return linalg::multiply<Phase>(a, b); }
  template <int C>
  static Frac times(Phase s) {
    constexpr Frac kC = detail::konst<Frac>(C);
    return linalg::multiply<Frac>(kC, s);
  }
  static Frac neg(Frac a) { return -a; }
  static Frac add(Frac a, Frac b) { return a + b; }
  template <int C>
  static Frac add_constant(Frac a) {
    constexpr Frac kC = detail::konst<Frac>(C);
    return a + kC;
  }
  static Frac mul_frac(Frac a, Phase s) { return linalg::multiply<Frac>(a, s); }
  static Angle turn(Angle phi0_rad, Frac f) {
    constexpr S kPiS = detail::konst<S>(kPi);
    return phi0_rad + linalg::multiply<S>(f, kPiS);
  }
};

/// (55)'s rates in the controller's formats at phase ph: phid^d [rad/s] and phidd^d
/// [rad/s^2], zero where the turn is not in progress.
template <typename S>
void quintic_rates(const QuinticPhase<FormatArith<S>>& ph, InvTime<S> inv_tf,
                   InvTimeSq<S> inv_tf_sq, TaskVel<S>& phid, TaskAccel<S>& phidd) {
  using P = Poly<S>;
  constexpr P k1 = detail::konst<P>(1.0), k2 = detail::konst<P>(2.0),
              k60 = detail::konst<P>(60.0), k120 = detail::konst<P>(120.0);
  constexpr S kPiS = detail::konst<S>(kPi);
  const Unit<S> s = ph.s;
  const Unit<S> s2 = ph.s2;
  const P sp = linalg::multiply<P>(s, one_unit<S>());  // s in the polynomial format
  // phid / (pi / tf) = 60 s^2 (1 - s)^2;  phidd / (pi / tf^2) = 120 s (1 - s)(1 - 2 s)
  const P one_minus = k1 - sp;
  const P om2 = linalg::multiply<P>(one_minus, one_minus);
  const P dfrac = linalg::multiply<P>(linalg::multiply<P>(k60, s2), om2);
  const P one_minus_2s = k1 - linalg::multiply<P>(k2, s);
  const P ddfrac =
      linalg::multiply<P>(linalg::multiply<P>(linalg::multiply<P>(k120, s), one_minus), one_minus_2s);
  const TaskVel<S> v = linalg::multiply<TaskVel<S>>(linalg::multiply<P>(dfrac, kPiS), inv_tf);
  const TaskAccel<S> a = linalg::multiply<TaskAccel<S>>(linalg::multiply<P>(ddfrac, kPiS), inv_tf_sq);
  phid = linalg::ScalarOps<TaskVel<S>>::select(ph.moving, v, linalg::ScalarOps<TaskVel<S>>::zero());
  phidd = linalg::ScalarOps<TaskAccel<S>>::select(ph.moving, a, linalg::ScalarOps<TaskAccel<S>>::zero());
}

}  // namespace mpic::control
