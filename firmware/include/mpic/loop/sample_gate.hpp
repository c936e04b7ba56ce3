// The loop's sample gate: accepts or rejects each sample as it arrives, and keeps the history
// its rules need. The rules, in order of precedence (the Reject reason of the first that
// fails; docs/hil.md, "Sample times and numbers"):
//   kSize        num_joints / num_virtual differ from the controller's N, NV
//   kNotFinite   a NaN or Inf among the used values (or found by the conversion, wire.hpp)
//   kRange       a value outside its documented range (types.hpp), or beyond the Q formats
//   kDuplicate   seq == the last accepted seq
//   kOutOfOrder  seq or utime before the last accepted, or seq and utime not advancing
//                together (|dutime - dseq P| <= T / 2, P the period, T the timeout)
//   kStale       its delay (now - utime) exceeds the smallest seen by more than T
// and, for a configured loop, the measured world wrenches must map into the task axes within
// kForceMax (control::task_force, task_space.hpp: kRange), and then
//   kImplausible its angles moved further than its velocities allow, against the last
//                accepted sample (plausibility.hpp).
// An accepted sample becomes the
// controller's sample: joint values, task-axis forces, and the trajectory time since the first
// accepted sample under the configuration in force.
//
// All time arithmetic is on bounded values (utime and seq <= 2^53, now within +-2^61, the
// timeout <= 10^10 us): no signed overflow whatever the inputs.
#pragma once

#include <cstdint>

#include "mpic/control/params.hpp"
#include "mpic/control/step_data.hpp"
#include "mpic/control/task_space.hpp"
#include "mpic/loop/plausibility.hpp"
#include "mpic/loop/types.hpp"

namespace mpic::loop {

namespace detail {

/// a b > x, for 0 < a <= 2^53 (a seq difference), 0 < b < 2^21 (a period [us]) and
/// 0 <= x < 2^62, by two 32 x 21-bit products: no overflow, no division (a 64-bit division is
/// a data-dependent library call on Cortex-M, __aeabi_ldivmod).
constexpr bool product_exceeds(std::int64_t a, std::int64_t b, std::int64_t x) noexcept {
  constexpr std::int64_t kLow32 = 0xFFFFFFFF;
  const std::int64_t hi = (a >> 32) * b;    // < 2^42
  const std::int64_t lo = (a & kLow32) * b;  // < 2^53
  if (hi >= (std::int64_t{1} << 30)) return true;  // a b >= 2^62 > x
  return (hi << 32) + lo > x;                      // < 2^62 + 2^53
}
static_assert(kSeqMax <= (std::int64_t{1} << 53), "product_exceeds takes seq differences <= 2^53");
static_assert(1e6 / kRateMinHz < static_cast<double>(std::int64_t{1} << 21), "and periods below 2^21 us");

}  // namespace detail

template <typename S, int N, int NV>
class SampleGate {
 public:
  using Sample = RawSample<S>;
  using CtlSample = control::Sample<S, N, NV>;
  using Rate = control::Rate<S>;
  using Force = control::Force<S>;

  /// What the gate needs of the configuration in force.
  struct Rules {
    bool configured;                           ///< a configuration is in force
    std::int64_t period_us;                    ///< its control period [us]
    std::int64_t timeout_us;                   ///< its state timeout [us] (0 unconfigured)
    const control::Params<S, N, NV>* params;   ///< its controller parameters (configured)
    const Plausibility<S>* plausibility;       ///< its plausibility rule (configured)
  };

  /// Check sample s at loop time now_us against the rules; the reason, kNone if it passes
  /// (then accept() makes it the controller's sample). Also noted for last_rejected().
  Reject check(const Sample& s, std::int64_t now_us, const Rules& rules) {
    const Reject why = check_rules(s, now_us, rules);
    last_rejected_ = why != Reject::kNone;
    return why;
  }

  /// The sample that passed check() at now_us becomes the controller's sample.
  void accept(const Sample& s, std::int64_t now_us, bool configured) {
    sample_ = candidate_;
    const std::int64_t delay = now_us - s.utime_us;
    min_delay_us_ = (!have_delay_ || delay < min_delay_us_) ? delay : min_delay_us_;
    have_delay_ = true;
    have_seq_ = true;
    last_seq_ = s.seq;
    last_utime_us_ = s.utime_us;
    for (int k = 0; k < N; ++k) {
      last_q_[k] = s.q_rad[k];
      last_qd_[k] = s.qd_radps[k];
    }
    if (configured) {
      if (!started_) {
        started_ = true;
        t0_utime_us_ = s.utime_us;
      }
      sample_.t_s = detail::trajectory_time<control::Time<S>>(s.utime_us - t0_utime_us_);
    }
  }

  /// Forget the seq / utime baseline (a re-arm: a restarted sender can be accepted); the
  /// delay baseline stays (a delayed old state stays stale).
  void forget_order() { have_seq_ = false; }
  /// Forget both baselines (the first configuration, or one in safe mode: a new session,
  /// whose sender may have restarted its seq and its clock).
  void forget_history() { have_seq_ = have_delay_ = false; }
  /// Restart the trajectory time at the next accepted sample (a configuration came into force).
  void restart_trajectory() { started_ = false; }

  /// The controller's sample of the last accepted sample.
  const CtlSample& sample() const { return sample_; }
  /// Joint velocities of the last accepted sample [rad/s] (the safe mode's damping).
  const Rate (&last_qd() const)[linalg::detail::extent(N)] { return last_qd_; }
  /// The last sample checked was rejected.
  bool last_rejected() const { return last_rejected_; }

 private:
  Reject check_rules(const Sample& s, std::int64_t now_us, const Rules& rules) {
    if (s.num_joints != N || s.num_virtual != NV) return Reject::kSize;
    if (s.boundary == Reject::kNotFinite) return Reject::kNotFinite;
    bool finite = true;
    for (int k = 0; k < N; ++k) finite &= control::is_finite(s.q_rad[k]) && control::is_finite(s.qd_radps[k]);
    for (int r = 0; r < kWrenchDim; ++r) {
      finite &= !s.fe_valid || control::is_finite(s.fe[r]);
      for (int j = 0; j < NV; ++j) finite &= !s.fv_valid[j] || control::is_finite(s.fv[j][r]);
    }
    if (!finite) return Reject::kNotFinite;
    if (s.boundary != Reject::kNone) return Reject::kRange;
    constexpr S kQMax = control::detail::konst<S>(kJointAngleMaxRad);
    constexpr Rate kQdMax = control::detail::konst<Rate>(kJointRateMaxRadps);
    constexpr Force kFMax = control::detail::konst<Force>(kForceMax);
    bool in_range = true;
    for (int k = 0; k < N; ++k)
      in_range &= control::within(s.q_rad[k], kQMax) && control::within(s.qd_radps[k], kQdMax);
    for (int r = 0; r < kWrenchDim; ++r) {
      in_range &= !s.fe_valid || control::within(s.fe[r], kFMax);
      for (int j = 0; j < NV; ++j) in_range &= !s.fv_valid[j] || control::within(s.fv[j][r], kFMax);
    }
    if (!in_range) return Reject::kRange;
    if (s.utime_us < 0 || s.utime_us > kUtimeMaxUs || s.seq > kSeqMax) return Reject::kRange;
    if (s.seq <= 0) return Reject::kOutOfOrder;
    const std::int64_t delay_us = now_us - s.utime_us;
    const std::int64_t timeout = rules.timeout_us;
    const std::int64_t tolerance_us = timeout / 2;
    if (have_seq_) {
      if (s.seq == last_seq_) return Reject::kDuplicate;
      if (s.seq < last_seq_ || s.utime_us < last_utime_us_) return Reject::kOutOfOrder;
      if (rules.configured) {
        // Ahead of time: seq counts sample instants (seq k + 1 at utime k P), so seq and
        // utime advance together, lost samples included. A sample whose seq or utime alone
        // jumped ahead is rejected before it can move the baseline: dseq P > dt + T/2 (the
        // seq ahead; as dseq > (dt + T/2) / P, without the division) or dt - dseq P > T/2
        // (the utime ahead; dseq P <= dt + T/2 by then, no overflow).
        const std::int64_t dt_us = s.utime_us - last_utime_us_;
        const std::int64_t dseq = s.seq - last_seq_;
        const std::int64_t period = rules.period_us;
        if (detail::product_exceeds(dseq, period, dt_us + tolerance_us)) return Reject::kOutOfOrder;
        if (dt_us - dseq * period > tolerance_us) return Reject::kOutOfOrder;
      }
    }
    // Age: a sample that waited longer than the timeout is no better than none.
    if (have_delay_ && rules.configured && delay_us - min_delay_us_ > timeout) return Reject::kStale;
    // The controller's sample: joint values, and the wrenches in the task axes (built here,
    // the controller's sample only when accepted).
    candidate_ = sample_;
    for (int k = 0; k < N; ++k) {
      candidate_.q_rad(k) = s.q_rad[k];
      candidate_.qd_radps(k) = s.qd_radps[k];
    }
    if (rules.configured) {
      const control::Params<S, N, NV>& p = *rules.params;
      constexpr control::TaskForce<S> kLimit = control::detail::konst<control::TaskForce<S>>(kForceMax);
      bool fits = control::task_force(p.dyn.geometry, p.pts[NV], candidate_.q_rad, s.fe_valid, s.fe,
                                      kLimit, candidate_.f_e);
      for (int j = 0; j < NV; ++j)
        fits &= control::task_force(p.dyn.geometry, p.pts[j], candidate_.q_rad, s.fv_valid[j], s.fv[j],
                                    kLimit, candidate_.f_v[j]);
      if (!fits) return Reject::kRange;
      // Plausibility against the last accepted sample (its baseline is the seq baseline's).
      if (have_seq_ && !rules.plausibility->template plausible<Rate, N>(s.q_rad, last_q_, s.qd_radps, last_qd_,
                                                                        s.utime_us - last_utime_us_))
        return Reject::kImplausible;
    }
    return Reject::kNone;
  }

  CtlSample sample_{};
  CtlSample candidate_{};  ///< check()'s sample, the controller's on accept()
  // The seq / utime baseline (dropped by a re-arm) and the delay baseline.
  bool have_seq_ = false, have_delay_ = false;
  std::int64_t last_seq_ = 0, last_utime_us_ = 0, min_delay_us_ = 0;
  bool last_rejected_ = false;
  S last_q_[linalg::detail::extent(N)]{};
  Rate last_qd_[linalg::detail::extent(N)]{};
  // Trajectory time: since the first accepted sample under the configuration in force.
  bool started_ = false;
  std::int64_t t0_utime_us_ = 0;
};

}  // namespace mpic::loop
