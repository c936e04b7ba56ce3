// The control loop (mpic/loop/control_loop.hpp): validation of each kind of bad sample
// (rejected, counted, never used), the state timeout into safe mode (flags, bounded
// torque), re-arm, safe-mode requests, rejected configurations (the running one kept, the
// error code answered), the trajectory time, deadlines and overruns on a simulated clock,
// the polar wrench conversion by power equivalence, and zero heap use in the tick.
// Everything runs on a simulated microsecond clock: deterministic.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>

#include "mpic/fixed/fixed_host.hpp"
#include "mpic/loop/control_loop.hpp"
#include "mpic/loop/wire.hpp"
#include "mpic/model/polar_task.hpp"

// ------------------------------------------------------------------ heap interposition
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  g_allocations.fetch_add(1);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#if !defined(__SANITIZE_ADDRESS__)
// malloc and friends themselves (glibc's underneath); ASan interposes these itself, so the
// sanitizer build counts operator new/delete only.
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);
extern "C" void* malloc(std::size_t n) {
  g_allocations.fetch_add(1);
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t n, std::size_t m) {
  g_allocations.fetch_add(1);
  return __libc_calloc(n, m);
}
extern "C" void* realloc(void* p, std::size_t n) {
  g_allocations.fetch_add(1);
  return __libc_realloc(p, n);
}
extern "C" void free(void* p) { __libc_free(p); }
#endif

namespace {

using namespace mpic;
using loop::Outcome;
using loop::Reject;

constexpr int kN = 3;
constexpr int kNV = 1;
constexpr double kRateHz = 1000.0;
constexpr std::int64_t kPeriodUs = 1000;
constexpr double kPi = 3.14159265358979323846;
constexpr double kLinkM = 0.4;
constexpr double kCenterX = 0.35, kCenterY = 0.45;  // the circle of Fig. 10 [m]
constexpr double kSafeDamping = 2.0;                 // [N m s/rad]
constexpr double kSafeTauMax = 5.0;                  // [N m]

/// Joint angles putting the tip (link 3 end) at (px, py) with link 3 along world x.
void q_for_tip(double px, double py, double (&q)[kN]) {
  const double jx = px - kLinkM, jy = py;
  const double d2 = jx * jx + jy * jy;
  const double q2 = -std::acos((d2 - 2 * kLinkM * kLinkM) / (2 * kLinkM * kLinkM));
  const double q1 = std::atan2(jy, jx) - std::atan2(kLinkM * std::sin(q2), kLinkM + kLinkM * std::cos(q2));
  q[0] = q1;
  q[1] = q2;
  q[2] = -q1 - q2;
}

/// The circle's start posture (tools/mpic_ref/scenarios.py, circle_start_posture): the tip
/// 0.25 m along +x from the centre.
void circle_q0(double (&q)[kN]) { q_for_tip(kCenterX + 0.25, kCenterY, q); }

/// fig12: Table I three-joint arm, second approach, polar end-effector on the circle,
/// joint 3 held in y (x free); loop settings: 3 periods, 2 N m s/rad, 5 N m.
loop::ConfigRequest circle_request(std::int64_t seq) {
  loop::ConfigRequest r{};
  r.seq = seq;
  r.version = loop::kConfigVersion;
  control::Config& c = r.config;
  c.num_joints = kN;
  for (int k = 0; k < kN; ++k) {
    c.length_m[k] = kLinkM;
    c.com_m[k] = 0.2;
    c.mass_kg[k] = 3.0;
    c.inertia_kgm2[k] = 0.32;
  }
  c.law = control::Law::kSecond;
  c.rate_hz = kRateHz;
  c.d_Nms = 10.0;
  c.num_virtual = kNV;
  control::PointConfig& e = c.end_effector;
  e.link = 3;
  e.s_m = kLinkM;
  e.dim = 2;
  e.coords = control::Coords::kPolar;
  e.center_m[0] = kCenterX;
  e.center_m[1] = kCenterY;
  e.M[0][0] = 13.5e-3;
  e.M[1][1] = 0.2;
  e.B[0][0] = 1.25;
  e.B[1][1] = 20.0;
  e.K[0][0] = 31.25;
  e.K[1][1] = 500.0;
  e.trajectory = control::TrajectoryKind::kPolarQuintic;
  e.quintic_r_m = 0.25;
  e.quintic_tf_s = 2.0;
  control::PointConfig& v = c.virtual_points[0];
  v.link = 2;
  v.s_m = kLinkM;
  v.dim = 2;
  v.coords = control::Coords::kCartesian;
  v.M[1][1] = 0.2;
  v.B[1][1] = 20.0;
  v.K[1][1] = 500.0;
  v.trajectory = control::TrajectoryKind::kHold;
  v.hold_X[0] = kCenterX + 0.25 - kLinkM;
  v.hold_X[1] = kCenterY;
  r.loop.timeout_periods = 3;
  r.loop.saturation_steps = loop::kSaturationStepsDefault;
  r.loop.plausible_accel_radps2 = loop::kPlausibleAccelDefaultRadps2;
  r.loop.plausible_angle_tol_rad = loop::kPlausibleAngleTolDefaultRad;
  for (int k = 0; k < kN; ++k) {
    r.loop.safe_damping_Nms[k] = kSafeDamping;
    r.loop.safe_tau_max_Nm[k] = kSafeTauMax;
  }
  return r;
}

/// A valid sample as doubles: the start posture, qd = (0.1, -0.2, 0.3) rad/s, forces on.
loop::WireSample wire(std::int64_t seq, std::int64_t utime_us) {
  loop::WireSample w{};
  w.seq = seq;
  w.utime_us = utime_us;
  w.num_joints = kN;
  w.num_virtual = kNV;
  double q[kN];
  circle_q0(q);
  const double qd[kN] = {0.1, -0.2, 0.3};
  for (int k = 0; k < kN; ++k) {
    w.q_rad[k] = q[k];
    w.qd_radps[k] = qd[k];
  }
  w.fe_valid = true;
  w.fe[0] = 1.0;
  w.fe[1] = -0.5;
  w.fe[2] = 0.25;
  w.fv_valid[0] = true;
  w.fv[0][0] = -2.0;
  w.fv[0][1] = 2.0;
  w.fv[0][2] = 2.0;
  return w;
}

template <typename S>
loop::RawSample<S> raw(const loop::WireSample& w) {
  loop::RawSample<S> s{};
  loop::to_raw_sample(w, s);
  return s;
}

template <typename S>
using Loop = loop::ControlLoop<S, kN, kNV>;

template <typename S>
std::unique_ptr<Loop<S>> configured_loop(loop::LoopOptions o = {}) {
  auto l = std::make_unique<Loop<S>>(o);
  const loop::ConfigAck ack = l->configure(circle_request(1));
  EXPECT_TRUE(ack.accepted) << ack.error_name;
  return l;
}

template <typename S>
bool same_command(const typename Loop<S>::Command& a, const typename Loop<S>::Command& b) {
  bool same = a.state_seq == b.state_seq && a.status == b.status && a.faults == b.faults;
  for (int k = 0; k < kN; ++k) same &= a.tau_Nm(k) == b.tau_Nm(k);
  return same;
}

template <typename S>
class ControlLoopTyped : public ::testing::Test {};
using Scalars = ::testing::Types<fx::Fixed<25>, float, double>;
TYPED_TEST_SUITE(ControlLoopTyped, Scalars);

// ------------------------------------------------------------------ configuration, run
TYPED_TEST(ControlLoopTyped, UnconfiguredAnswersWithZeroTorqueAndSaysSo) {
  auto l = std::make_unique<Loop<TypeParam>>();
  typename Loop<TypeParam>::Command out{};
  const auto s = raw<TypeParam>(wire(1, 0));
  EXPECT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  EXPECT_EQ(out.state_seq, 1);
  EXPECT_TRUE(out.status & control::kStatusNotConfigured);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(loop::to_double(out.tau_Nm(k)), 0.0);
  EXPECT_EQ(l->mode(), loop::Mode::kUnconfigured);
  EXPECT_EQ(l->counters().steps, 0);
  // No sample, unconfigured: nothing to publish, and no timeout without a configuration.
  for (int i = 1; i < 10; ++i) EXPECT_EQ(l->tick(i * kPeriodUs, nullptr, out), Outcome::kNone);
  EXPECT_EQ(l->mode(), loop::Mode::kUnconfigured);
}

TYPED_TEST(ControlLoopTyped, ConfiguredRunsTheStepAndStartsTrajectoryTimeAtFirstSample) {
  auto l = configured_loop<TypeParam>();
  EXPECT_EQ(l->config_seq(), 0);  // accepted, in force from the next tick
  typename Loop<TypeParam>::Command out{};
  const std::int64_t t0 = 7000000;  // the sender's clock need not start at 0
  auto s = raw<TypeParam>(wire(5, t0));
  EXPECT_EQ(l->tick(t0, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->config_seq(), 1);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  EXPECT_EQ(out.state_seq, 5);
  EXPECT_EQ(out.status & control::kStatusNotConfigured, 0u);
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(loop::to_double(l->last_controller_sample().t_s), 0.0);
  double tau_norm = 0.0;
  for (int k = 0; k < kN; ++k) tau_norm += std::fabs(loop::to_double(out.tau_Nm(k)));
  EXPECT_GT(tau_norm, 1e-3);  // forces act: a non-zero command
  s = raw<TypeParam>(wire(6, t0 + 1500));
  EXPECT_EQ(l->tick(t0 + 1500, &s, out), Outcome::kCommand);
  EXPECT_NEAR(loop::to_double(l->last_controller_sample().t_s), 1.5e-3, 1e-6);
  EXPECT_EQ(l->counters().steps, 2);
  EXPECT_EQ(l->counters().accepted, 2);
}

// ------------------------------------------------------------------ bad samples
struct BadSample {
  const char* what;
  void (*mutate)(loop::WireSample&);
  Reject expected;
};

const BadSample kBadSamples[] = {
    {"num_joints 2", [](loop::WireSample& w) { w.num_joints = 2; }, Reject::kSize},
    {"num_joints 7", [](loop::WireSample& w) { w.num_joints = 7; }, Reject::kSize},
    {"num_virtual 0", [](loop::WireSample& w) { w.num_virtual = 0; }, Reject::kSize},
    {"NaN q", [](loop::WireSample& w) { w.q_rad[1] = std::nan(""); }, Reject::kNotFinite},
    {"Inf qd", [](loop::WireSample& w) { w.qd_radps[2] = -INFINITY; }, Reject::kNotFinite},
    {"NaN fe", [](loop::WireSample& w) { w.fe[2] = std::nan(""); }, Reject::kNotFinite},
    {"Inf fv", [](loop::WireSample& w) { w.fv[0][0] = INFINITY; }, Reject::kNotFinite},
    {"NaN beyond N", [](loop::WireSample& w) { w.q_rad[5] = std::nan(""); }, Reject::kNotFinite},
    {"q beyond 4 pi", [](loop::WireSample& w) { w.q_rad[0] = 13.0; }, Reject::kRange},
    {"q beyond the format", [](loop::WireSample& w) { w.q_rad[0] = 1e6; }, Reject::kRange},
    {"qd beyond 100 rad/s", [](loop::WireSample& w) { w.qd_radps[1] = -101.0; }, Reject::kRange},
    {"fe beyond 100 N", [](loop::WireSample& w) { w.fe[0] = 100.5; }, Reject::kRange},
    {"fv beyond 100 N m", [](loop::WireSample& w) { w.fv[0][2] = -120.0; }, Reject::kRange},
    {"utime negative", [](loop::WireSample& w) { w.utime_us = -1; }, Reject::kRange},
    {"utime INT64_MAX", [](loop::WireSample& w) { w.utime_us = INT64_MAX; }, Reject::kRange},
    {"utime INT64_MIN", [](loop::WireSample& w) { w.utime_us = INT64_MIN; }, Reject::kRange},
    {"seq INT64_MAX", [](loop::WireSample& w) { w.seq = INT64_MAX; }, Reject::kRange},
    {"seq beyond 2^53", [](loop::WireSample& w) { w.seq = (std::int64_t{1} << 53) + 1; }, Reject::kRange},
    {"seq jump ahead of time", [](loop::WireSample& w) { w.seq = 1000; }, Reject::kOutOfOrder},
    {"utime from the future", [](loop::WireSample& w) { w.utime_us = 1000000000; }, Reject::kOutOfOrder},
    {"polar F_phi within range", [](loop::WireSample& w) {  // r = 0.25 m: 24.75 N m
       w.fe[0] = 0.0;
       w.fe[1] = 99.0;
     }, Reject::kNone},  // accepted (PolarTaskForceBeyondRangeIsRejected exceeds it)
    // Against good(1) 1 ms before (the same angles, qd = (0.1, -0.2, 0.3) rad/s): the bound is
    // a dt^2 / 2 + tol = 5e-3 + 1e-3 rad.
    {"q jumped 0.05 rad", [](loop::WireSample& w) { w.q_rad[1] += 0.05; }, Reject::kImplausible},
    {"q jumped 7 mrad", [](loop::WireSample& w) { w.q_rad[2] -= 0.007; }, Reject::kImplausible},
    {"q moved 4 mrad more than qd says", [](loop::WireSample& w) { w.q_rad[2] += 0.004; }, Reject::kNone},
    {"qd jumped 20 rad/s", [](loop::WireSample& w) { w.qd_radps[0] += 20.0; }, Reject::kImplausible},
    {"seq 0", [](loop::WireSample& w) { w.seq = 0; }, Reject::kOutOfOrder},
    {"seq negative", [](loop::WireSample& w) { w.seq = -3; }, Reject::kOutOfOrder},
};

/// Twin loops: A sees good(1), bad, good(2); B sees good(1), good(2). The bad one is rejected
/// with its reason and counted, gets no command, and changes nothing: A's command for
/// good(2) is B's bit for bit.
template <typename S>
void expect_rejected_and_unused(const loop::WireSample& bad, Reject why, const char* what) {
  auto a = configured_loop<S>();
  auto b = configured_loop<S>();
  typename Loop<S>::Command ca{}, cb{};
  const auto g1 = raw<S>(wire(1, 0));
  const auto g2 = raw<S>(wire(2, 2 * kPeriodUs));
  ASSERT_EQ(a->tick(0, &g1, ca), Outcome::kCommand);
  ASSERT_EQ(b->tick(0, &g1, cb), Outcome::kCommand);
  const auto bs = raw<S>(bad);
  const Outcome o = a->tick(kPeriodUs, &bs, ca);
  if (why == Reject::kNone) {
    EXPECT_EQ(o, Outcome::kCommand) << what;
    return;
  }
  EXPECT_EQ(o, Outcome::kNone) << what;
  EXPECT_EQ(a->counters().rejected[static_cast<int>(why)], 1) << what;
  EXPECT_EQ(a->counters().accepted, 1) << what;
  EXPECT_TRUE(a->faults() & loop::kFaultStateRejected) << what;
  EXPECT_EQ(b->tick(kPeriodUs, nullptr, cb), Outcome::kNone);
  ASSERT_EQ(a->tick(2 * kPeriodUs, &g2, ca), Outcome::kCommand) << what;
  ASSERT_EQ(b->tick(2 * kPeriodUs, &g2, cb), Outcome::kCommand) << what;
  EXPECT_TRUE(same_command<S>(ca, cb)) << what;
  EXPECT_EQ(a->faults() & loop::kFaultStateRejected, 0u) << what;
}

TYPED_TEST(ControlLoopTyped, EachBadSampleIsRejectedCountedAndNeverUsed) {
  for (const BadSample& bc : kBadSamples) {
    loop::WireSample w = wire(2, kPeriodUs);
    bc.mutate(w);
    expect_rejected_and_unused<TypeParam>(w, bc.expected, bc.what);
  }
}

TYPED_TEST(ControlLoopTyped, ThePlausibilityRuleOffAcceptsAJumpAndItsBoundGrowsWithTheGap) {
  loop::ConfigRequest r = circle_request(1);
  r.loop.plausible_accel_radps2 = 0.0;  // off
  Loop<TypeParam> off;
  ASSERT_TRUE(off.configure(r).accepted);
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(off.tick(0, &s, out), Outcome::kCommand);
  loop::WireSample w = wire(2, kPeriodUs);
  w.q_rad[1] += 0.05;
  s = raw<TypeParam>(w);
  EXPECT_EQ(off.tick(kPeriodUs, &s, out), Outcome::kCommand);
  // On: 0.03 rad after 1 ms (bound a dt^2 / 2 + tol = 6e-3 rad) is rejected, after 3 ms
  // (bound 0.046 rad; a lost sample between) accepted.
  auto on = configured_loop<TypeParam>();
  s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(on->tick(0, &s, out), Outcome::kCommand);
  w = wire(2, kPeriodUs);
  w.q_rad[1] += 0.03;
  s = raw<TypeParam>(w);
  EXPECT_EQ(on->tick(kPeriodUs, &s, out), Outcome::kNone);
  w = wire(4, 3 * kPeriodUs);
  w.q_rad[1] += 0.03;
  s = raw<TypeParam>(w);
  EXPECT_EQ(on->tick(3 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(on->counters().rejected[static_cast<int>(Reject::kImplausible)], 1);
}

__extension__ typedef __int128 i128;

TEST(SampleGate, TheAheadOfTimeProductIsExactWithoutDivision) {
  // detail::product_exceeds(a, b, x) == (a b > x) for a <= 2^53, b < 2^21, x < 2^62, against
  // __int128; edges where a b is x, x + 1 and x - 1, and where it passes 2^62.
  std::uint64_t s = 99;
  const auto next = [&s] {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return s;
  };
  for (int i = 0; i < 200000; ++i) {
    const std::int64_t a = 1 + static_cast<std::int64_t>(next() >> (11 + next() % 50));
    const std::int64_t b = 1 + static_cast<std::int64_t>(next() % ((std::uint64_t{1} << 21) - 1));
    const i128 p = static_cast<i128>(a) * b;
    const std::int64_t x_rand = static_cast<std::int64_t>(next() >> (2 + next() % 60));
    const std::int64_t near = p < (static_cast<i128>(1) << 62) ? static_cast<std::int64_t>(p) : x_rand;
    for (std::int64_t x : {x_rand, near, near - 1 < 0 ? 0 : near - 1, near + 1}) {
      if (x < 0 || x >= (std::int64_t{1} << 62)) continue;
      ASSERT_EQ(loop::detail::product_exceeds(a, b, x), p > x) << a << " * " << b << " vs " << x;
    }
  }
  EXPECT_TRUE(loop::detail::product_exceeds(std::int64_t{1} << 53, (std::int64_t{1} << 21) - 1, (std::int64_t{1} << 62) - 1));
}

TEST(Plausibility, TheLargestSettingsAndGapsDoNotOverflow) {
  // a = 1e7 rad/s^2 and tol = 1 rad (the limits), dt = 2^16 us (the largest gap checked), the
  // largest speeds and angle changes: the int64 arithmetic stays exact (run under UBSan by the
  // sanitizer build), and decides as double.
  using F = fx::Fixed<25>;
  using R = control::Rate<F>;
  const auto pf = loop::Plausibility<F>::compile(loop::kPlausibleAccelMaxRadps2, loop::kPlausibleAngleTolMaxRad);
  const auto pd = loop::Plausibility<double>::compile(loop::kPlausibleAccelMaxRadps2, loop::kPlausibleAngleTolMaxRad);
  const auto pf_small = loop::Plausibility<F>::compile(loop::kPlausibleAccelMinRadps2, 0.0);
  const auto pd_small = loop::Plausibility<double>::compile(loop::kPlausibleAccelMinRadps2, 0.0);
  const double qs[] = {-12.5, 0.0, 12.5}, qds[] = {-100.0, 0.0, 100.0};
  const std::int64_t dts[] = {1, 1000, loop::kPlausibilityGapMaxUs};
  for (double q1 : qs)
    for (double q2 : qs)
      for (double v1 : qds)
        for (double v2 : qds)
          for (std::int64_t dt : dts) {
            const F a[1] = {fx::from_double<F::kFracBits>(q2)}, b[1] = {fx::from_double<F::kFracBits>(q1)};
            const R c[1] = {fx::from_double<R::kFracBits>(v2)}, d[1] = {fx::from_double<R::kFracBits>(v1)};
            const double ad[1] = {q2}, bd[1] = {q1}, cd[1] = {v2}, dd[1] = {v1};
            EXPECT_EQ((pf.template plausible<R, 1>(a, b, c, d, dt)), (pd.template plausible<double, 1>(ad, bd, cd, dd, dt)))
                << q1 << " " << q2 << " " << v1 << " " << v2 << " " << dt;
            EXPECT_EQ((pf_small.template plausible<R, 1>(a, b, c, d, dt)),
                      (pd_small.template plausible<double, 1>(ad, bd, cd, dd, dt)))
                << q1 << " " << q2 << " " << v1 << " " << v2 << " " << dt;
          }
  // At rest after the largest gap: plausible under the largest bound.
  const F z[1] = {F{}};
  const R zr[1] = {R{}};
  EXPECT_TRUE((pf.template plausible<R, 1>(z, z, zr, zr, loop::kPlausibilityGapMaxUs)));
}

TEST(Plausibility, FixedPointDecidesAsDoubleAwayFromTheBound) {
  // Random consecutive samples around the bound: wherever |r| is more than 1e-6 rad from it,
  // the integer rule of Fixed<25> decides as the double one (its arithmetic is exact; the
  // rounding of q to 3e-8 rad and of qd to 2.4e-7 rad/s moves r by less than 1e-6 rad at
  // dt <= 65 ms: 2 x 1.5e-8 + 1.2e-7 x 0.066).
  using F = fx::Fixed<25>;
  using R = control::Rate<F>;
  const auto pf = loop::Plausibility<F>::compile(loop::kPlausibleAccelDefaultRadps2, loop::kPlausibleAngleTolDefaultRad);
  const auto pd = loop::Plausibility<double>::compile(loop::kPlausibleAccelDefaultRadps2, loop::kPlausibleAngleTolDefaultRad);
  std::uint64_t state = 12345;
  const auto uniform = [&state](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  int compared = 0, agree = 0, near = 0, rejected = 0;
  for (int i = 0; i < 20000; ++i) {
    const std::int64_t dt_us = static_cast<std::int64_t>(uniform(1.0, 70000.0));
    const double dt = static_cast<double>(dt_us) * 1e-6;
    const double q1 = uniform(-12.0, 12.0), qd1 = uniform(-100.0, 100.0), qd2 = uniform(-100.0, 100.0);
    const double bound = 0.5 * loop::kPlausibleAccelDefaultRadps2 * dt * dt + loop::kPlausibleAngleTolDefaultRad;
    const double r = bound * uniform(-1.5, 1.5);
    const double q2 = q1 + 0.5 * (qd1 + qd2) * dt + r;
    if (!(std::fabs(q2) <= 12.5)) continue;
    const F qf[1] = {fx::from_double<F::kFracBits>(q2)}, qf1[1] = {fx::from_double<F::kFracBits>(q1)};
    const R vf[1] = {fx::from_double<R::kFracBits>(qd2)}, vf1[1] = {fx::from_double<R::kFracBits>(qd1)};
    const double qdd[1] = {q2}, qdd1[1] = {q1}, vd[1] = {qd2}, vd1[1] = {qd1};
    const bool f = pf.template plausible<R, 1>(qf, qf1, vf, vf1, dt_us);
    const bool d = pd.template plausible<double, 1>(qdd, qdd1, vd, vd1, dt_us);
    const bool skipped = dt_us > loop::kPlausibilityGapMaxUs;
    if (skipped) {
      EXPECT_TRUE(f && d);
      continue;
    }
    if (std::fabs(std::fabs(r) - bound) < 1e-6) {
      ++near;
      continue;
    }
    EXPECT_EQ(f, d) << "dt " << dt_us << " us, r " << r << ", bound " << bound;
    ++compared;
    agree += f == d;
    rejected += !d;
  }
  EXPECT_EQ(agree, compared);
  EXPECT_GT(compared, 14000);
  EXPECT_GT(rejected, 3000);  // both sides of the bound were drawn
  EXPECT_LT(near, 100);
}

TYPED_TEST(ControlLoopTyped, PolarTaskForceBeyondRangeIsRejected) {
  // The tip is 0.25 m from the centre: F_y = 99 N gives F_phi = 24.75 N m (accepted, above);
  // at a posture with the tip 1.1 m from the centre F_phi = 109 N m > 100 N m.
  loop::WireSample w = wire(2, kPeriodUs);
  w.q_rad[0] = -kPi / 2;  // arm folded down-left: tip far from (0.35, 0.45)
  w.q_rad[1] = 0.0;
  w.q_rad[2] = 0.0;
  w.fe[1] = 0.0;
  w.fe[0] = 99.0;  // F_x: F_phi = -d_y F_x, d_y = -1.2 - 0.45 = -1.65 m
  expect_rejected_and_unused<TypeParam>(w, Reject::kRange, "polar F_phi out of range");
}

TYPED_TEST(ControlLoopTyped, PolarRadialForceBeyondRangeIsRejected) {
  // Tip at 45 degrees from the centre, r = 0.25 m: F = (99, 99) N (each component within
  // 100 N) gives F_r = 99 sqrt(2) = 140 N > 100 N (F_phi = 0): rejected in every scalar
  // (Fixed<25>'s force format would otherwise saturate it to 128 N). F = (70, 70): 99 N, fine.
  const double c = std::sqrt(0.5);
  double q[kN];
  q_for_tip(kCenterX + 0.25 * c, kCenterY + 0.25 * c, q);
  loop::WireSample w = wire(2, kPeriodUs);
  for (int k = 0; k < kN; ++k) w.q_rad[k] = q[k];
  w.fe[0] = 99.0;
  w.fe[1] = 99.0;
  expect_rejected_and_unused<TypeParam>(w, Reject::kRange, "polar F_r out of range");
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  w = wire(1, 0);
  for (int k = 0; k < kN; ++k) w.q_rad[k] = q[k];
  w.fe[0] = 70.0;
  w.fe[1] = 70.0;
  const auto s = raw<TypeParam>(w);
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  EXPECT_NEAR(loop::to_double(l->last_controller_sample().f_e(model::kPolarR)), 70.0 * std::sqrt(2.0), 1e-3);
}

TYPED_TEST(ControlLoopTyped, ARejectedSampleLeavesTheControllerSampleUntouched) {
  // A sample rejected by the task-force check (after its joint values were looked at) must
  // not leave its q / qd in the controller's sample.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  const auto g = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &g, out), Outcome::kCommand);
  double before[kN], qd_before[kN];
  for (int k = 0; k < kN; ++k) {
    before[k] = loop::to_double(l->last_controller_sample().q_rad(k));
    qd_before[k] = loop::to_double(l->last_controller_sample().qd_radps(k));
  }
  loop::WireSample w = wire(2, kPeriodUs);
  w.q_rad[0] = -kPi / 2;
  w.q_rad[1] = 0.0;
  w.q_rad[2] = 0.0;
  w.qd_radps[1] = 7.0;
  w.fe[1] = 0.0;
  w.fe[0] = 99.0;  // F_phi = 163 N m: rejected by task_force
  const auto b = raw<TypeParam>(w);
  ASSERT_EQ(l->tick(kPeriodUs, &b, out), Outcome::kNone);
  ASSERT_EQ(l->counters().rejected[static_cast<int>(Reject::kRange)], 1);
  for (int k = 0; k < kN; ++k) {
    EXPECT_EQ(loop::to_double(l->last_controller_sample().q_rad(k)), before[k]) << k;
    EXPECT_EQ(loop::to_double(l->last_controller_sample().qd_radps(k)), qd_before[k]) << k;
  }
}

TYPED_TEST(ControlLoopTyped, ASampleStampedInTheFutureDoesNotLockTheLoopOut) {
  // Real-time operation (loop clock independent of the sender's, here 1 s ahead): one sample
  // stamped 1000 s ahead (its seq the next one) is rejected (out of order: its utime and seq
  // disagree), and the correct samples after it are accepted: no timeout, no safe mode.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  const std::int64_t offset = 1000000;
  std::int64_t seq = 1, t = 0;
  for (; seq <= 3; ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t));
    ASSERT_EQ(l->tick(t + offset, &s, out), Outcome::kCommand);
  }
  const auto future = raw<TypeParam>(wire(seq++, t + 1000000000));
  EXPECT_EQ(l->tick(t + offset, &future, out), Outcome::kNone);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kOutOfOrder)], 1);
  t += kPeriodUs;
  for (int i = 0; i < 10; ++i, ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t));
    EXPECT_EQ(l->tick(t + offset, &s, out), Outcome::kCommand) << i;
  }
  EXPECT_EQ(l->counters().timeouts, 0);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  // One sample whose seq jumps far ahead of its time (seq poisoning): rejected likewise.
  const auto jump = raw<TypeParam>(wire(seq + 1000000, t));
  EXPECT_EQ(l->tick(t + offset, &jump, out), Outcome::kNone);
  t += kPeriodUs;
  for (int i = 0; i < 5; ++i, ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq + 1, t));
    EXPECT_EQ(l->tick(t + offset, &s, out), Outcome::kCommand) << i;
  }
  EXPECT_EQ(l->counters().timeouts, 0);
}

TEST(ControlLoopSampleClock, OnlyAValidSampleMovesTheLockstepClock) {
  // Lockstep (sample clock): now = the sample's utime. A rejected state (future-stamped, or
  // NaN) leaves the clock where it was; the correct states after it are answered on time.
  loop::LoopOptions o{};
  o.check_deadlines = false;
  o.sample_clock = true;
  auto l = configured_loop<double>(o);
  Loop<double>::Command out{};
  auto s = raw<double>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  s = raw<double>(wire(2, kPeriodUs));
  ASSERT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->clock_us(), kPeriodUs);
  s = raw<double>(wire(3, 1000000000));  // seq 3 belongs at 2 ms
  EXPECT_EQ(l->tick(1000000000, &s, out), Outcome::kNone);
  EXPECT_EQ(l->clock_us(), kPeriodUs);
  loop::WireSample nan = wire(3, 2 * kPeriodUs);
  nan.q_rad[0] = std::nan("");
  s = raw<double>(nan);
  EXPECT_EQ(l->tick(500000000, &s, out), Outcome::kNone);  // a corrupt one, whatever its time
  EXPECT_EQ(l->clock_us(), kPeriodUs);
  s = raw<double>(wire(4, 3 * kPeriodUs));
  EXPECT_EQ(l->tick(3 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->clock_us(), 3 * kPeriodUs);
  EXPECT_EQ(l->counters().timeouts, 0);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kOutOfOrder)], 1);
  const loop::WindowStats w = l->take_window();
  EXPECT_EQ(w.period_max_us, 2 * kPeriodUs);  // intervals of the clock, not of the lies
}

TEST(ControlLoopExtremes, ExtremeClockAndSampleValuesAreHandledWithoutOverflow) {
  // The sanitizer build (UBSan) reports any signed overflow in these paths.
  auto l = configured_loop<fx::Fixed<25>>();
  Loop<fx::Fixed<25>>::Command out{};
  const std::int64_t nows[] = {0, INT64_MAX, INT64_MIN, INT64_MAX, 1000, INT64_MIN, INT64_MAX};
  std::int64_t seq = 1;
  for (std::int64_t now : nows) {
    loop::WireSample w = wire(seq++, now);  // utime = now: mostly out of range
    const auto s = raw<fx::Fixed<25>>(w);
    l->tick(now, &s, out);
    l->tick(now, nullptr, out);
    for (int k = 0; k < kN; ++k) EXPECT_TRUE(std::isfinite(loop::to_double(out.tau_Nm(k))));
  }
  l->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  l->tick(INT64_MAX, nullptr, out);
  l->tick(INT64_MIN, nullptr, out);
  const loop::WindowStats w = l->take_window();
  EXPECT_GE(w.period_sum_us, 0);
  EXPECT_GE(w.period_sq_sum_us2, 0);
  EXPECT_LE(w.period_max_us, std::int64_t{1} << 31);
  EXPECT_GT(l->counters().rejected[static_cast<int>(Reject::kRange)], 0);
}

TYPED_TEST(ControlLoopTyped, DuplicateOutOfOrderAndStaleSeqAreRejected) {
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(10, 500));  // sent 0.5 ms "ahead" of the loop's clock
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  s = raw<TypeParam>(wire(10, kPeriodUs));  // duplicate seq
  EXPECT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kNone);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kDuplicate)], 1);
  s = raw<TypeParam>(wire(9, kPeriodUs));  // out of order
  EXPECT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kNone);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kOutOfOrder)], 1);
  s = raw<TypeParam>(wire(11, 0));  // newer seq, but utime before the last accepted
  EXPECT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kNone);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kOutOfOrder)], 2);
  // A gap in seq is fine (lost samples).
  s = raw<TypeParam>(wire(13, 2 * kPeriodUs));
  EXPECT_EQ(l->tick(2 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(out.state_seq, 13);
  // Stale by age: sent at 2.5 ms, arriving at 6 ms: 4 ms beyond the smallest delay (-0.5 ms)
  // > the 3-ms timeout.
  s = raw<TypeParam>(wire(14, 2500));
  EXPECT_EQ(l->tick(6000, &s, out), Outcome::kSafe);  // and 4 ms without a valid one: safe
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kStale)], 1);
  EXPECT_EQ(out.state_seq, 0);
}

TEST(ControlLoopAge, DelayIsMeasuredAgainstTheFastestSampleNotTheClockOffset) {
  // Sender clock 1 s behind the loop's, 200 us transport delay; then one sample queued 2
  // periods longer (accepted: within the 3-period timeout) and the next 3.1 periods longer
  // (stale), neither leaving 3 periods without a valid sample.
  auto l = configured_loop<double>();
  Loop<double>::Command out{};
  const std::int64_t offset = 1000000, delay = 200;
  std::int64_t seq = 1, t = 0;
  for (; seq <= 5; ++seq, t += kPeriodUs) {
    const auto s = raw<double>(wire(seq, t));
    ASSERT_EQ(l->tick(t + offset + delay, &s, out), Outcome::kCommand);
  }
  auto s = raw<double>(wire(seq++, t));
  EXPECT_EQ(l->tick(t + offset + delay + 2000, &s, out), Outcome::kCommand);
  t += kPeriodUs;
  s = raw<double>(wire(seq++, t));
  EXPECT_EQ(l->tick(t + offset + delay + 3100, &s, out), Outcome::kNone);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kStale)], 1);
  EXPECT_EQ(l->counters().timeouts, 0);
}

// ------------------------------------------------------------------ timeout and safe mode
template <typename S>
void expect_safe_torque(const typename Loop<S>::Command& out, const double (&qd)[kN]) {
  for (int k = 0; k < kN; ++k) {
    const double want = std::fmax(-kSafeTauMax, std::fmin(kSafeTauMax, -kSafeDamping * qd[k]));
    EXPECT_NEAR(loop::to_double(out.tau_Nm(k)), want, 1e-4) << "joint " << k;
    EXPECT_LE(std::fabs(loop::to_double(out.tau_Nm(k))), kSafeTauMax + 1e-9);
  }
}

TYPED_TEST(ControlLoopTyped, NoValidStateForThreePeriodsEntersSafeModeWithBoundedTorque) {
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  loop::WireSample w = wire(1, 0);
  const double qd[kN] = {10.0, -1.0, 0.5};  // -2 * 10 = -20 N m: clipped to -5
  for (int k = 0; k < kN; ++k) w.qd_radps[k] = qd[k];
  const auto s = raw<TypeParam>(w);
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->tick(1 * kPeriodUs, nullptr, out), Outcome::kNone);
  EXPECT_EQ(l->tick(2 * kPeriodUs, nullptr, out), Outcome::kNone);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  EXPECT_EQ(l->tick(3 * kPeriodUs, nullptr, out), Outcome::kSafe);
  EXPECT_EQ(l->mode(), loop::Mode::kSafe);
  EXPECT_EQ(out.faults & (loop::kFaultSafeMode | loop::kFaultStateTimeout),
            loop::kFaultSafeMode | loop::kFaultStateTimeout);
  EXPECT_EQ(out.state_seq, 0);
  EXPECT_TRUE(out.status & control::kStatusTorqueLimit);
  expect_safe_torque<TypeParam>(out, qd);
  EXPECT_EQ(l->counters().timeouts, 1);
  // Safe mode stays (latched) while valid samples come back; it damps their qd.
  w = wire(5, 4 * kPeriodUs);  // seq counts sample instants (2..4 lost)
  const double qd2[kN] = {-0.5, 4.0, 0.0};
  for (int k = 0; k < kN; ++k) w.qd_radps[k] = qd2[k];
  const auto s2 = raw<TypeParam>(w);
  EXPECT_EQ(l->tick(4 * kPeriodUs, &s2, out), Outcome::kSafe);
  EXPECT_EQ(out.state_seq, 5);
  EXPECT_TRUE(out.faults & loop::kFaultStateTimeout);
  expect_safe_torque<TypeParam>(out, qd2);
  EXPECT_EQ(l->counters().timeouts, 1);
  EXPECT_EQ(l->counters().steps, 1);  // the controller did not run in safe mode
}

// ------------------------------------------------------------------ saturation
TEST(Watchdog, TicksWithoutAStateHalfAPeriodAfterAMissingOneThenEveryPeriod) {
  constexpr std::int64_t kP = 1000;  // period [us]
  mpic::loop::Watchdog w(kP);
  EXPECT_FALSE(w.started());
  w.tick(5000, true);  // a state: the next is due within a period and a half
  EXPECT_TRUE(w.started());
  EXPECT_EQ(w.due(), 6500);
  w.tick(6040, true);  // the next state, 40 us late: still on time
  EXPECT_EQ(w.due(), 7540);
  w.tick(7540, false);  // none came: the watchdog's tick, and the next a period later
  EXPECT_EQ(w.due(), 8540);
  w.tick(8540, false);
  EXPECT_EQ(w.due(), 9540);
  w.tick(8900, true);  // a state again: the grace again
  EXPECT_EQ(w.due(), 10400);
}

TEST(Supervisor, ARunOfSaturatedStepsEntersLatchedSafeModeAndAReArmClearsIt) {
  loop::Supervisor sup;
  loop::LoopCounters c{};
  // Runs shorter than the limit, each ended by a clean step, never trip.
  for (int run = 0; run < 3; ++run) {
    EXPECT_FALSE(sup.after_step(true, 3, c));
    EXPECT_FALSE(sup.after_step(true, 3, c));
    EXPECT_FALSE(sup.after_step(false, 3, c));
  }
  EXPECT_FALSE(sup.safe());
  EXPECT_FALSE(sup.after_step(true, 3, c));
  EXPECT_FALSE(sup.after_step(true, 3, c));
  EXPECT_TRUE(sup.after_step(true, 3, c));
  EXPECT_TRUE(sup.safe());
  EXPECT_EQ(sup.latched(), loop::kFaultSafeMode | loop::kFaultSaturation);
  EXPECT_EQ(c.saturation_trips, 1);
  // A re-arm with a valid sample clears the latch and the run.
  sup.request(loop::ModeRequest{1, loop::kRequestRearm}, c);
  const bool started = sup.take_requests(c);
  ASSERT_TRUE(started);
  EXPECT_TRUE(sup.after_sample(true, 0, true, kPeriodUs, 3 * kPeriodUs, started, c));
  EXPECT_FALSE(sup.safe());
  EXPECT_EQ(sup.latched(), 0u);
  EXPECT_FALSE(sup.after_step(true, 3, c));
  EXPECT_FALSE(sup.after_step(true, 3, c));
  // A limit of 1: the first saturated step trips.
  loop::Supervisor one;
  EXPECT_TRUE(one.after_step(true, 1, c));
  EXPECT_EQ(c.saturation_trips, 2);
}

/// A sample at which the fixed-point step saturates: the circle posture at |qd| = 40 rad/s,
/// inside the loop's accepted range (|qd| <= 100 rad/s), where the Coriolis terms leave the
/// torque format (about 5,600 N m on joint 1 against its +-8,192 N m).
loop::WireSample saturating_wire(std::int64_t seq, std::int64_t utime_us) {
  loop::WireSample w = wire(seq, utime_us);
  const double qd[kN] = {40.0, -40.0, 40.0};
  for (int k = 0; k < kN; ++k) w.qd_radps[k] = qd[k];
  return w;
}

/// A loop for samples whose speeds jump between consecutive states (saturating_wire's 40 rad/s
/// after wire's 0.1): the plausibility rule off.
template <typename S>
std::unique_ptr<Loop<S>> jumping_loop(std::int32_t saturation_steps = loop::kSaturationStepsDefault) {
  auto l = std::make_unique<Loop<S>>();
  loop::ConfigRequest r = circle_request(1);
  r.loop.plausible_accel_radps2 = 0.0;
  r.loop.saturation_steps = saturation_steps;
  EXPECT_TRUE(l->configure(r).accepted);
  return l;
}

TEST(ControlLoopSaturation, ThreeSaturatedStepsInARowEnterSafeModeInsteadOfTheThirdTorque) {
  using S = fx::Fixed<25>;
  auto l = jumping_loop<S>();
  Loop<S>::Command out{};
  std::int64_t seq = 1;
  const auto tick = [&](bool saturating) {
    const std::int64_t t_us = (seq - 1) * kPeriodUs;
    const auto s = raw<S>(saturating ? saturating_wire(seq, t_us) : wire(seq, t_us));
    ++seq;
    return l->tick(t_us, &s, out);
  };
  // Two saturated steps are published, flagged; a clean step ends the run.
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(tick(true), Outcome::kCommand);
    EXPECT_TRUE(out.status & control::kStatusSaturated);
    EXPECT_EQ(out.faults & loop::kFaultSaturation, 0u);
  }
  ASSERT_EQ(tick(false), Outcome::kCommand);
  EXPECT_FALSE(out.status & control::kStatusSaturated);
  // Three in a row: the third tick publishes the safe-mode torque, latched.
  EXPECT_EQ(tick(true), Outcome::kCommand);
  EXPECT_EQ(tick(true), Outcome::kCommand);
  ASSERT_EQ(tick(true), Outcome::kSafe);
  EXPECT_EQ(out.faults & (loop::kFaultSafeMode | loop::kFaultSaturation),
            loop::kFaultSafeMode | loop::kFaultSaturation);
  EXPECT_TRUE(out.status & control::kStatusSaturated);
  const double qd_sat[kN] = {40.0, -40.0, 40.0};
  expect_safe_torque<S>(out, qd_sat);
  EXPECT_EQ(l->mode(), loop::Mode::kSafe);
  EXPECT_EQ(l->counters().saturation_trips, 1);
  EXPECT_EQ(l->counters().steps, 6);
  // Latched: clean samples get the safe torque, and the controller does not run.
  ASSERT_EQ(tick(false), Outcome::kSafe);
  EXPECT_TRUE(out.faults & loop::kFaultSaturation);
  EXPECT_EQ(l->counters().steps, 6);
  // A re-arm with a fresh valid sample runs the law again, faults cleared.
  l->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  ASSERT_EQ(tick(false), Outcome::kCommand);
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
}

TEST(ControlLoopSaturation, TheRunLengthIsTheConfiguredOne) {
  using S = fx::Fixed<25>;
  auto l = jumping_loop<S>(1);
  Loop<S>::Command out{};
  auto s = raw<S>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  s = raw<S>(saturating_wire(2, kPeriodUs));
  EXPECT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kSafe);
  EXPECT_EQ(out.faults & loop::kFaultSaturation, loop::kFaultSaturation);
}

TYPED_TEST(ControlLoopTyped, AValidSampleAfterTheTimeoutGapStillEntersSafeMode) {
  // Lockstep: lost states make no tick. Two lost (the third period's sample arrives): fine;
  // three lost: the sample that ends the gap finds the timeout passed.
  auto l = configured_loop<TypeParam>(loop::LoopOptions{false});
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  s = raw<TypeParam>(wire(4, 3 * kPeriodUs));  // seq counts sample instants: 2, 3 were lost
  EXPECT_EQ(l->tick(3 * kPeriodUs, &s, out), Outcome::kCommand);
  s = raw<TypeParam>(wire(8, 7 * kPeriodUs));
  EXPECT_EQ(l->tick(7 * kPeriodUs, &s, out), Outcome::kSafe);
  EXPECT_EQ(out.state_seq, 8);
  EXPECT_EQ(out.faults, loop::kFaultSafeMode | loop::kFaultStateTimeout);
  // Realtime: two ticks without a sample, then the third period's sample: no timeout.
  auto r = configured_loop<TypeParam>();
  s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(r->tick(0, &s, out), Outcome::kCommand);
  EXPECT_EQ(r->tick(kPeriodUs, nullptr, out), Outcome::kNone);
  EXPECT_EQ(r->tick(2 * kPeriodUs, nullptr, out), Outcome::kNone);
  s = raw<TypeParam>(wire(4, 3 * kPeriodUs));
  EXPECT_EQ(r->tick(3 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(r->counters().timeouts, 0);
}

TYPED_TEST(ControlLoopTyped, RejectedStatesCountTowardTheTimeoutOnSampleTime) {
  // Lockstep: ticks come with the states; three periods of rejected states -> safe mode.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  for (int i = 1; i <= 2; ++i) {
    loop::WireSample w = wire(1 + i, i * kPeriodUs);
    w.qd_radps[0] = std::nan("");
    s = raw<TypeParam>(w);
    EXPECT_EQ(l->tick(i * kPeriodUs, &s, out), Outcome::kNone);
  }
  loop::WireSample w = wire(4, 3 * kPeriodUs);
  w.num_joints = 2;
  s = raw<TypeParam>(w);
  EXPECT_EQ(l->tick(3 * kPeriodUs, &s, out), Outcome::kSafe);
  EXPECT_EQ(out.faults, loop::kFaultSafeMode | loop::kFaultStateTimeout | loop::kFaultStateRejected);
}

TYPED_TEST(ControlLoopTyped, SafeModeIsLeftOnlyByReArmWithAFreshValidSample) {
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  std::int64_t t = 0;
  const auto at = [](std::int64_t t_us) { return wire(t_us / kPeriodUs + 1, t_us); };  // seq by time
  auto s = raw<TypeParam>(at(t));
  ASSERT_EQ(l->tick(t, &s, out), Outcome::kCommand);
  for (int i = 0; i < 3; ++i) l->tick(t += kPeriodUs, nullptr, out);
  ASSERT_EQ(l->mode(), loop::Mode::kSafe);
  // Valid samples alone do not leave it.
  for (int i = 0; i < 5; ++i) {
    s = raw<TypeParam>(at(t += kPeriodUs));
    EXPECT_EQ(l->tick(t, &s, out), Outcome::kSafe);
  }
  // A re-arm without a valid sample does not leave it; it expires after the timeout.
  l->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  for (int i = 0; i < 5; ++i) EXPECT_EQ(l->tick(t += kPeriodUs, nullptr, out), Outcome::kSafe);
  loop::WireSample bad = at(t += kPeriodUs);
  bad.qd_radps[0] = 1e3;
  s = raw<TypeParam>(bad);
  EXPECT_EQ(l->tick(t, &s, out), Outcome::kSafe);
  EXPECT_EQ(l->counters().rearms_refused, 1);
  EXPECT_EQ(l->counters().rearms, 0);
  s = raw<TypeParam>(at(t += kPeriodUs));
  EXPECT_EQ(l->tick(t, &s, out), Outcome::kSafe);  // the expired re-arm does not apply
  // Re-arm followed by a valid sample: back to the control law, faults cleared.
  l->request_mode(loop::ModeRequest{2, loop::kRequestRearm});
  s = raw<TypeParam>(at(t += kPeriodUs));
  EXPECT_EQ(l->tick(t, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(out.state_seq, t / kPeriodUs + 1);
  EXPECT_EQ(l->counters().rearms, 1);
}

TYPED_TEST(ControlLoopTyped, ReArmForgetsTheSeqBaselineOfARestartedSender) {
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(500, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  s = raw<TypeParam>(wire(1, kPeriodUs));  // the sender restarted: seq 1 again
  EXPECT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kNone);
  l->request_mode(loop::ModeRequest{1, loop::kRequestSafeMode});
  s = raw<TypeParam>(wire(2, 2 * kPeriodUs));
  EXPECT_EQ(l->tick(2 * kPeriodUs, &s, out), Outcome::kSafe);
  l->request_mode(loop::ModeRequest{2, loop::kRequestRearm});
  s = raw<TypeParam>(wire(3, 3 * kPeriodUs));
  EXPECT_EQ(l->tick(3 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(out.state_seq, 3);
}

TYPED_TEST(ControlLoopTyped, ANewConfigurationAcceptsARestartedSenderWithItsClockFromZero) {
  // A plant restarted (seq from 1, utime from 0) after the loop timed out (docs/hil.md,
  // "Restarts"): its states are out of order, and a re-arm alone would find them stale (the
  // delay baseline); its configuration, in safe mode, drops both baselines, so its next state
  // is valid and answered in safe mode (latched), and a re-arm then leaves safe mode.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  constexpr std::int64_t kOffsetUs = 7000;  // the first sender's clock against the loop's
  std::int64_t t = kOffsetUs;
  for (std::int64_t seq = 1; seq <= 3; ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t - kOffsetUs));
    ASSERT_EQ(l->tick(t, &s, out), Outcome::kCommand);
  }
  for (int i = 0; i < 4; ++i, t += kPeriodUs) l->tick(t, nullptr, out);
  ASSERT_EQ(l->mode(), loop::Mode::kSafe);
  t = 50 * kPeriodUs;  // the new sender: its clock from 0 at t
  auto s = raw<TypeParam>(wire(1, 0));
  EXPECT_EQ(l->tick(t, &s, out), Outcome::kSafe);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kOutOfOrder)], 1);
  ASSERT_TRUE(l->configure(circle_request(2)).accepted);
  s = raw<TypeParam>(wire(2, kPeriodUs));
  EXPECT_EQ(l->tick(t + kPeriodUs, &s, out), Outcome::kSafe);
  EXPECT_EQ(out.state_seq, 2);  // valid, answered in safe mode
  EXPECT_EQ(l->config_seq(), 2);
  EXPECT_EQ(l->mode(), loop::Mode::kSafe);
  l->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  s = raw<TypeParam>(wire(3, 2 * kPeriodUs));
  EXPECT_EQ(l->tick(t + 2 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  EXPECT_EQ(out.state_seq, 3);
  EXPECT_EQ(l->counters().rearms, 1);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kStale)], 0);
}

TYPED_TEST(ControlLoopTyped, AReconfigurationWhileRunningKeepsTheSampleBaselines) {
  // The same sender goes on after a new configuration in RUN: a repeated seq is still a
  // duplicate, and a state delayed past the timeout still stale.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  std::int64_t t = 0;
  for (std::int64_t seq = 1; seq <= 3; ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t));
    ASSERT_EQ(l->tick(t, &s, out), Outcome::kCommand);
  }
  ASSERT_TRUE(l->configure(circle_request(2)).accepted);
  auto s = raw<TypeParam>(wire(3, 2 * kPeriodUs));
  EXPECT_EQ(l->tick(t, &s, out), Outcome::kNone);
  EXPECT_EQ(l->config_seq(), 2);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kDuplicate)], 1);
  s = raw<TypeParam>(wire(4, 3 * kPeriodUs));
  EXPECT_EQ(l->tick(t, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
}

TYPED_TEST(ControlLoopTyped, ReArmByASampleAfterALongGapDoesNotReEnterSafeMode) {
  // Timeout, then a re-arm request, then the first valid sample after a gap longer than the
  // timeout: that sample re-arms (RUN), and the gap it ends is not a second timeout.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  for (int i = 1; i <= 3; ++i) l->tick(i * kPeriodUs, nullptr, out);
  ASSERT_EQ(l->mode(), loop::Mode::kSafe);
  ASSERT_EQ(l->counters().timeouts, 1);
  l->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  s = raw<TypeParam>(wire(11, 10 * kPeriodUs));
  EXPECT_EQ(l->tick(10 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  EXPECT_EQ(out.faults, loop::kFaultOverrun);  // the late tick itself, nothing latched
  EXPECT_EQ(l->counters().timeouts, 1);
  EXPECT_EQ(l->counters().rearms, 1);
  s = raw<TypeParam>(wire(12, 11 * kPeriodUs));
  EXPECT_EQ(l->tick(11 * kPeriodUs, &s, out), Outcome::kCommand);
  EXPECT_EQ(l->counters().timeouts, 1);
}

TYPED_TEST(ControlLoopTyped, ReArmOutsideSafeModeChangesNothing) {
  // Twins with a slew-rate limit (so that a controller reset would show): A gets a re-arm
  // request in RUN. Its next sample repeats the last seq: still a duplicate; and A's
  // commands stay B's bit for bit.
  loop::ConfigRequest r = circle_request(1);
  for (int k = 0; k < kN; ++k) r.config.slew_max_Nm_per_s[k] = 50.0;
  auto a = std::make_unique<Loop<TypeParam>>();
  auto b = std::make_unique<Loop<TypeParam>>();
  ASSERT_TRUE(a->configure(r).accepted);
  ASSERT_TRUE(b->configure(r).accepted);
  typename Loop<TypeParam>::Command ca{}, cb{};
  std::int64_t t = 0;
  for (std::int64_t seq = 1; seq <= 3; ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t));
    ASSERT_EQ(a->tick(t, &s, ca), Outcome::kCommand);
    ASSERT_EQ(b->tick(t, &s, cb), Outcome::kCommand);
  }
  a->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  const auto dup = raw<TypeParam>(wire(3, t));
  EXPECT_EQ(a->tick(t, &dup, ca), Outcome::kNone);
  EXPECT_EQ(a->counters().rejected[static_cast<int>(Reject::kDuplicate)], 1);
  EXPECT_EQ(b->tick(t, nullptr, cb), Outcome::kNone);
  t += kPeriodUs;
  for (std::int64_t seq = 5; seq <= 8; ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t));
    ASSERT_EQ(a->tick(t, &s, ca), Outcome::kCommand);
    ASSERT_EQ(b->tick(t, &s, cb), Outcome::kCommand);
    EXPECT_TRUE(same_command<TypeParam>(ca, cb)) << seq;
  }
  EXPECT_EQ(a->counters().rearms, 0);
  EXPECT_EQ(a->mode(), loop::Mode::kRun);
}

TYPED_TEST(ControlLoopTyped, ADelayedOldStateDoesNotReArm) {
  // Safe mode by timeout, re-arm requested; the seq baseline is dropped (a restarted sender
  // may re-arm), but the age check stays: a state sent before the outage and delivered
  // 6.5 ms late is stale, not the sample that re-arms. A fresh one then re-arms.
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  std::int64_t t = 0;
  for (std::int64_t seq = 1; seq <= 3; ++seq, t += kPeriodUs) {
    const auto s = raw<TypeParam>(wire(seq, t));
    ASSERT_EQ(l->tick(t, &s, out), Outcome::kCommand);
  }
  for (int i = 0; i < 4; ++i, t += kPeriodUs) l->tick(t, nullptr, out);
  ASSERT_EQ(l->mode(), loop::Mode::kSafe);
  l->request_mode(loop::ModeRequest{1, loop::kRequestRearm});
  const auto old = raw<TypeParam>(wire(4, 2500));
  EXPECT_EQ(l->tick(9000, &old, out), Outcome::kSafe);
  EXPECT_EQ(l->counters().rejected[static_cast<int>(Reject::kStale)], 1);
  EXPECT_EQ(l->mode(), loop::Mode::kSafe);
  EXPECT_EQ(l->counters().rearms, 0);
  const auto fresh = raw<TypeParam>(wire(10, 9500));
  EXPECT_EQ(l->tick(9500, &fresh, out), Outcome::kCommand);
  EXPECT_EQ(l->mode(), loop::Mode::kRun);
  EXPECT_EQ(l->counters().rearms, 1);
}

TYPED_TEST(ControlLoopTyped, SafeModeRequestEntersItAtTheNextTick) {
  auto l = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command out{};
  auto s = raw<TypeParam>(wire(1, 0));
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  l->request_mode(loop::ModeRequest{1, loop::kRequestSafeMode});
  l->request_mode(loop::ModeRequest{2, 77});  // unknown: ignored, counted
  s = raw<TypeParam>(wire(2, kPeriodUs));
  EXPECT_EQ(l->tick(kPeriodUs, &s, out), Outcome::kSafe);
  EXPECT_EQ(out.faults, loop::kFaultSafeMode);
  EXPECT_EQ(out.state_seq, 2);
  const double qd[kN] = {0.1, -0.2, 0.3};
  expect_safe_torque<TypeParam>(out, qd);
  EXPECT_EQ(l->counters().safe_requests, 1);
  EXPECT_EQ(l->counters().mode_requests_unknown, 1);
}

// ------------------------------------------------------------------ configurations
struct BadConfig {
  const char* what;
  void (*mutate)(loop::ConfigRequest&);
  std::int32_t expected;
};

TYPED_TEST(ControlLoopTyped, RejectedConfigKeepsTheRunningOneAndAnswersItsCode) {
  const BadConfig cases[] = {
      {"previous version", [](loop::ConfigRequest& r) { r.version = loop::kConfigVersion - 1; }, loop::kConfigErrorVersion},
      {"timeout 0", [](loop::ConfigRequest& r) { r.loop.timeout_periods = 0; }, loop::kConfigErrorLoopSettings},
      {"saturation run 0", [](loop::ConfigRequest& r) { r.loop.saturation_steps = 0; }, loop::kConfigErrorLoopSettings},
      {"saturation run 10001", [](loop::ConfigRequest& r) { r.loop.saturation_steps = loop::kSaturationStepsMax + 1; },
       loop::kConfigErrorLoopSettings},
      {"negative safe damping", [](loop::ConfigRequest& r) { r.loop.safe_damping_Nms[1] = -1.0; },
       loop::kConfigErrorLoopSettings},
      {"zero safe torque bound", [](loop::ConfigRequest& r) { r.loop.safe_tau_max_Nm[2] = 0.0; },
       loop::kConfigErrorLoopSettings},
      {"NaN safe torque bound", [](loop::ConfigRequest& r) { r.loop.safe_tau_max_Nm[0] = std::nan(""); },
       loop::kConfigErrorLoopSettings},
      {"plausible accel 0.5 rad/s^2", [](loop::ConfigRequest& r) { r.loop.plausible_accel_radps2 = 0.5; },
       loop::kConfigErrorLoopSettings},
      {"plausible accel 2e7 rad/s^2", [](loop::ConfigRequest& r) { r.loop.plausible_accel_radps2 = 2e7; },
       loop::kConfigErrorLoopSettings},
      {"NaN plausible accel", [](loop::ConfigRequest& r) { r.loop.plausible_accel_radps2 = std::nan(""); },
       loop::kConfigErrorLoopSettings},
      {"plausible angle tolerance 2 rad", [](loop::ConfigRequest& r) { r.loop.plausible_angle_tol_rad = 2.0; },
       loop::kConfigErrorLoopSettings},
      {"negative plausible angle tolerance", [](loop::ConfigRequest& r) { r.loop.plausible_angle_tol_rad = -1e-3; },
       loop::kConfigErrorLoopSettings},
      {"rate 1 MHz (outside the envelope)", [](loop::ConfigRequest& r) { r.config.rate_hz = 1e6; },
       static_cast<std::int32_t>(control::ConfigError::kEnvelope)},
      {"link mass 25 kg (outside the envelope)", [](loop::ConfigRequest& r) { r.config.mass_kg[1] = 25.0; },
       static_cast<std::int32_t>(control::ConfigError::kEnvelope)},
      {"non-symmetric K", [](loop::ConfigRequest& r) { r.config.end_effector.K[0][1] = 1.0; },
       static_cast<std::int32_t>(control::ConfigError::kNotSymmetric)},
      {"num_joints 4", [](loop::ConfigRequest& r) { r.config.num_joints = 4; },
       static_cast<std::int32_t>(control::ConfigError::kSize)},
      // Inside the envelope, beyond the fixed formats: M_eff^-1 B_t = 800 1/s (Q20: +-512), the
      // first named, and M_eff^-1 K_t = 8e5 1/s^2 (Q14: +-32768).
      {"stiffness beyond the Q format", [](loop::ConfigRequest& r) {
         r.config.end_effector.M[1][1] = 0.01;
         r.config.end_effector.K[1][1] = 20000.0;
       }, std::is_floating_point_v<TypeParam> ? 0 : static_cast<std::int32_t>(control::ConfigError::kRange)},
  };
  auto a = configured_loop<TypeParam>();
  auto b = configured_loop<TypeParam>();
  typename Loop<TypeParam>::Command ca{}, cb{};
  std::int64_t seq = 1, t = 0;
  auto s = raw<TypeParam>(wire(seq++, t));
  ASSERT_EQ(a->tick(t, &s, ca), Outcome::kCommand);
  ASSERT_EQ(b->tick(t, &s, cb), Outcome::kCommand);
  std::int64_t config_seq = 10;
  for (const BadConfig& bc : cases) {
    if (bc.expected == 0) continue;  // floating point holds the value: not a rejection there
    loop::ConfigRequest r = circle_request(config_seq++);
    bc.mutate(r);
    const loop::ConfigAck ack = a->configure(r);
    EXPECT_FALSE(ack.accepted) << bc.what;
    EXPECT_EQ(ack.error, bc.expected) << bc.what;
    EXPECT_EQ(ack.config_seq, r.seq) << bc.what;
    EXPECT_STREQ(ack.error_name, loop::config_ack_error_name(bc.expected)) << bc.what;
    // Outside the envelope, or a compiled parameter beyond its format: the ack says which.
    const bool named = bc.expected == static_cast<std::int32_t>(control::ConfigError::kEnvelope) ||
                       bc.expected == static_cast<std::int32_t>(control::ConfigError::kRange);
    EXPECT_EQ(ack.violation.param != control::EnvelopeParam::kNone, named) << bc.what;
    EXPECT_EQ(ack.violation.format, bc.expected == static_cast<std::int32_t>(control::ConfigError::kRange)) << bc.what;
    if (bc.expected == static_cast<std::int32_t>(control::ConfigError::kRange)) {
      EXPECT_EQ(ack.violation.param, control::EnvelopeParam::kGainB) << bc.what;
      EXPECT_NEAR(ack.violation.value, 800.0, 1.0) << bc.what;
      EXPECT_EQ(ack.violation.point, 0) << bc.what;
      EXPECT_EQ(ack.violation.axis, 2) << bc.what;
    }
    s = raw<TypeParam>(wire(seq++, t += kPeriodUs));
    ASSERT_EQ(a->tick(t, &s, ca), Outcome::kCommand) << bc.what;
    ASSERT_EQ(b->tick(t, &s, cb), Outcome::kCommand) << bc.what;
    EXPECT_TRUE(ca.status & control::kStatusConfigRejected) << bc.what;
    EXPECT_EQ(cb.status & control::kStatusConfigRejected, 0u);
    ca.status &= ~std::uint32_t{control::kStatusConfigRejected};
    EXPECT_TRUE(same_command<TypeParam>(ca, cb)) << bc.what;  // the running one, untouched
    EXPECT_EQ(a->config_seq(), 1) << bc.what;
  }
  EXPECT_STREQ(loop::config_ack_error_name(6), "not_symmetric");
  // An accepted one clears the flag and takes effect at the next tick (seq in force).
  const loop::ConfigAck ok = a->configure(circle_request(99));
  EXPECT_TRUE(ok.accepted);
  EXPECT_EQ(ok.error, 0);
  s = raw<TypeParam>(wire(seq++, t += kPeriodUs));
  a->tick(t, &s, ca);
  EXPECT_EQ(ca.status & control::kStatusConfigRejected, 0u);
  EXPECT_EQ(a->config_seq(), 99);
  EXPECT_GE(a->counters().configs_rejected, 8);
  EXPECT_EQ(a->counters().configs_accepted, 2);
  // Trajectory time restarted with the new configuration.
  EXPECT_EQ(loop::to_double(a->last_controller_sample().t_s), 0.0);
}

TEST(ControlLoopConfig, ARangeRejectionDoesNotDisturbAnAcceptedPendingConfiguration) {
  // A accepted (pending until the next tick), then B rejected by the fixed-point range check
  // before any tick: A takes effect, exactly as in a twin that never saw B.
  using S = fx::Fixed<25>;
  auto a = std::make_unique<Loop<S>>();
  auto b = std::make_unique<Loop<S>>();
  loop::ConfigRequest first = circle_request(1);
  first.config.end_effector.K[1][1] = 400.0;  // differs from the default 500 N/m
  ASSERT_TRUE(a->configure(first).accepted);
  ASSERT_TRUE(b->configure(first).accepted);
  loop::ConfigRequest bad = circle_request(2);
  bad.config.end_effector.M[1][1] = 0.01;  // inside the envelope, M_eff^-1 K_t beyond its format
  bad.config.end_effector.K[1][1] = 20000.0;
  const loop::ConfigAck ack = a->configure(bad);
  EXPECT_EQ(ack.error, static_cast<std::int32_t>(control::ConfigError::kRange));
  Loop<S>::Command ca{}, cb{};
  loop::WireSample w = wire(1, 0);
  w.q_rad[0] += 0.05;  // off the circle: the stiffness matters
  const auto s = raw<S>(w);
  ASSERT_EQ(a->tick(0, &s, ca), Outcome::kCommand);
  ASSERT_EQ(b->tick(0, &s, cb), Outcome::kCommand);
  EXPECT_EQ(a->config_seq(), 1);
  ca.status &= ~std::uint32_t{control::kStatusConfigRejected};
  EXPECT_TRUE(same_command<S>(ca, cb));
}

// ------------------------------------------------------------------ deadlines, statistics
TEST(ControlLoopDeadline, ATickStartingAfterItsSlotIsAnOverrunAndTheScheduleReAnchors) {
  auto l = configured_loop<fx::Fixed<25>>(loop::LoopOptions{true});
  Loop<fx::Fixed<25>>::Command out{};
  // Releases 0, 1000, 2000, 3000 (tick at 3900: late but within its slot), 4000 (tick at
  // 5100 > 4000 + 1000: overrun; re-anchored: next release 6100), 6100 (tick at 6150).
  const std::int64_t ticks[] = {0, 1000, 2000, 3900, 5100, 6150};
  const bool overrun[] = {false, false, false, false, true, false};
  std::int64_t seq = 1;
  for (int i = 0; i < 6; ++i) {
    const auto s = raw<fx::Fixed<25>>(wire(seq++, ticks[i]));
    ASSERT_NE(l->tick(ticks[i], &s, out), Outcome::kNone) << i;
    EXPECT_EQ((out.faults & loop::kFaultOverrun) != 0, overrun[i]) << i;
  }
  EXPECT_EQ(l->counters().overruns, 1);
  const loop::WindowStats w = l->take_window();
  EXPECT_EQ(w.ticks, 5);
  EXPECT_EQ(w.period_sum_us, 6150);
  EXPECT_EQ(w.period_min_us, 1000);
  EXPECT_EQ(w.period_max_us, 1900);
  EXPECT_EQ(w.period_sq_sum_us2, 1000 * 1000 * 2 + 1900 * 1900 + 1200 * 1200 + 1050 * 1050);
  EXPECT_EQ(w.steps, 6);
  EXPECT_EQ(l->take_window().ticks, 0);  // a new window
  // Event-driven (lockstep): no deadline logic.
  auto e = configured_loop<fx::Fixed<25>>(loop::LoopOptions{false});
  seq = 1;
  for (int i = 0; i < 6; ++i) {
    const auto s = raw<fx::Fixed<25>>(wire(seq++, ticks[i]));
    e->tick(ticks[i], &s, out);
  }
  EXPECT_EQ(e->counters().overruns, 0);
}

TEST(ControlLoopStats, ComputeTimesAndStatusFlagsAreCounted) {
  loop::ConfigRequest r = circle_request(1);
  for (int k = 0; k < kN; ++k) r.config.tau_max_Nm[k] = 1e-3;  // every step torque-limited
  auto l = std::make_unique<Loop<fx::Fixed<25>>>();
  ASSERT_TRUE(l->configure(r).accepted);
  Loop<fx::Fixed<25>>::Command out{};
  for (int i = 0; i < 4; ++i) {
    const auto s = raw<fx::Fixed<25>>(wire(i + 1, i * kPeriodUs));
    ASSERT_EQ(l->tick(i * kPeriodUs, &s, out), Outcome::kCommand);
    l->note_compute_ns(1000 * (i + 1));
  }
  EXPECT_EQ(l->counters().torque_limit_steps, 4);
  EXPECT_EQ(l->counters().saturated_steps, 0);
  const loop::WindowStats w = l->take_window();
  EXPECT_EQ(w.compute_count, 4);
  EXPECT_EQ(w.compute_sum_ns, 10000);
  EXPECT_EQ(w.compute_max_ns, 4000);
}

TEST(ControlLoopTime, FixedTrajectoryTimeIsTheRoundedMicrosecondCount) {
  using T = fx::Fixed<20>;
  const std::int64_t cases[] = {0, 1, 999, 1000, 123456, 1999999, 2000000, 499999999,
                                loop::kTrajectoryTimeMaxUs};
  for (std::int64_t us : cases) {
    const T t = loop::detail::trajectory_time<T>(us);
    const long double want = std::floor(static_cast<long double>(us) * 1048576.0L / 1e6L + 0.5L);
    EXPECT_EQ(static_cast<long double>(t.raw()), want) << us;
  }
  EXPECT_EQ(loop::detail::trajectory_time<T>(-5).raw(), 0);  // before the start: 0
  EXPECT_EQ(loop::detail::trajectory_time<T>(loop::kTrajectoryTimeMaxUs + 10).raw(),
            loop::detail::trajectory_time<T>(loop::kTrajectoryTimeMaxUs).raw());
}

// ------------------------------------------------------------------ wrench conversion
/// J_polar^T F_polar (the controller's task axes) against J_xy^T F_xy (the world force at
/// the same point) over postures: the conversion preserves the power.
template <typename S>
void check_power_equivalence(double tol_Nm) {
  // Random postures include some near the polar centre, where the fixed-point step
  // saturates: the saturation run is set long, this test is about the force conversion.
  auto l = std::make_unique<Loop<S>>();
  loop::ConfigRequest req = circle_request(1);
  req.loop.saturation_steps = loop::kSaturationStepsMax;
  req.loop.plausible_accel_radps2 = 0.0;  // random postures, one per sample
  ASSERT_TRUE(l->configure(req).accepted);
  typename Loop<S>::Command out{};
  model::ArmParams<double, kN> arm{};
  for (int k = 0; k < kN; ++k) arm.length_m[k] = kLinkM;
  std::int64_t seq = 1;
  std::uint32_t rng = 12345;
  const auto uniform = [&rng](double lo, double hi) {
    rng = rng * 1664525u + 1013904223u;
    return lo + (hi - lo) * static_cast<double>(rng >> 8) / 16777216.0;
  };
  double max_err = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    loop::WireSample w = wire(seq, static_cast<std::int64_t>(seq) * kPeriodUs);
    for (int k = 0; k < kN; ++k) w.q_rad[k] = uniform(-kPi, kPi);
    for (int r = 0; r < 3; ++r) {
      w.fe[r] = uniform(-20.0, 20.0);
      w.fv[0][r] = uniform(-20.0, 20.0);
    }
    const auto s = raw<S>(w);
    const Outcome o = l->tick(static_cast<std::int64_t>(seq) * kPeriodUs, &s, out);
    ++seq;
    if (o == Outcome::kNone) continue;  // a posture whose F_phi leaves the range
    ASSERT_EQ(o, Outcome::kCommand);
    linalg::Vec<double, kN> q{};
    for (int k = 0; k < kN; ++k) q(k) = w.q_rad[k];
    const auto pk = model::point_kinematics(arm, q, linalg::Vec<double, kN>::zero(),
                                            model::LinkPoint<double>{3, kLinkM});
    const auto pol = model::polar_kinematics(pk, linalg::Vec<double, kN>::zero(), kCenterX,
                                             kCenterY, 1e-3);
    const auto& cs = l->last_controller_sample();
    const auto vk = model::point_jacobian(arm, q, model::LinkPoint<double>{2, kLinkM});
    for (int k = 0; k < kN; ++k) {
      const double polar = pol.jacobian(model::kPolarPhi, k) * loop::to_double(cs.f_e(0)) +
                           pol.jacobian(model::kPolarR, k) * loop::to_double(cs.f_e(1));
      const double cart = pk.jacobian(0, k) * w.fe[0] + pk.jacobian(1, k) * w.fe[1];
      max_err = std::fmax(max_err, std::fabs(polar - cart));
      // The Cartesian dim-2 virtual point: x and y only.
      const double v_task = vk(0, k) * loop::to_double(cs.f_v[0](0)) + vk(1, k) * loop::to_double(cs.f_v[0](1));
      const double v_world = vk(0, k) * w.fv[0][0] + vk(1, k) * w.fv[0][1];
      EXPECT_NEAR(v_task, v_world, tol_Nm);
    }
    EXPECT_EQ(loop::to_double(cs.f_e(2)), 0.0);     // polar: no third axis
    EXPECT_EQ(loop::to_double(cs.f_v[0](2)), 0.0);  // dim 2: the moment dropped
  }
  EXPECT_LT(max_err, tol_Nm);
  EXPECT_GT(l->counters().steps, 30);
}

TEST(ControlLoopWrench, PolarConversionPreservesPowerDouble) { check_power_equivalence<double>(1e-12); }
TEST(ControlLoopWrench, PolarConversionPreservesPowerFloat) { check_power_equivalence<float>(2e-4); }
TEST(ControlLoopWrench, PolarConversionPreservesPowerFixed) { check_power_equivalence<fx::Fixed<25>>(2e-5); }

TEST(ControlLoopWrench, PolarFormulaAtAKnownPoint) {
  // Tip at (0.60, 0.45): d = (0.25, 0), r = 0.25 m. F = (3, 4) N: F_phi = 0.25 * 4 = 1 N m,
  // F_r = 3 N.
  auto l = configured_loop<double>();
  Loop<double>::Command out{};
  loop::WireSample w = wire(1, 0);
  w.fe[0] = 3.0;
  w.fe[1] = 4.0;
  const auto s = raw<double>(w);
  ASSERT_EQ(l->tick(0, &s, out), Outcome::kCommand);
  EXPECT_NEAR(l->last_controller_sample().f_e(model::kPolarPhi), 1.0, 1e-12);
  EXPECT_NEAR(l->last_controller_sample().f_e(model::kPolarR), 3.0, 1e-12);
  // An invalid wrench is zero.
  w = wire(2, kPeriodUs);
  w.fe_valid = false;
  w.fe[0] = std::nan("");  // not looked at
  const auto s2 = raw<double>(w);
  ASSERT_EQ(l->tick(kPeriodUs, &s2, out), Outcome::kCommand);
  EXPECT_EQ(l->last_controller_sample().f_e(0), 0.0);
  EXPECT_EQ(l->last_controller_sample().f_e(1), 0.0);
}

// ------------------------------------------------------------------ heap
TEST(ControlLoopHeap, TicksAllocateNothing) {
  static Loop<fx::Fixed<25>> l;  // static storage, as on the target
  ASSERT_TRUE(l.configure(circle_request(1)).accepted);
  // Samples prepared before the counted section (the conversion is the adapter's anyway).
  constexpr int kTicks = 4000;
  static loop::RawSample<fx::Fixed<25>> samples[kTicks];
  for (int i = 0; i < kTicks; ++i) {
    loop::WireSample w = wire(i + 1, i * kPeriodUs);
    if (i % 7 == 3) w.qd_radps[0] = std::nan("");  // rejections
    if (i % 11 == 5) w.seq = i;                    // duplicates
    loop::to_raw_sample(w, samples[i]);
  }
  {  // the interposition is live
    const long c0 = g_allocations.load();
    int* volatile a = new int(1);
    delete a;
    ASSERT_GE(g_allocations.load() - c0, 1);
  }
  const long before = g_allocations.load();
  Loop<fx::Fixed<25>>::Command out{};
  int published = 0;
  for (int i = 0; i < kTicks; ++i) {
    const bool gap = i >= 1000 && i < 1010;  // a timeout into safe mode
    if (i == 1500) l.request_mode(loop::ModeRequest{1, loop::kRequestRearm});
    published += l.tick(i * kPeriodUs, gap ? nullptr : &samples[i], out) != Outcome::kNone;
  }
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocations in the tick";
  EXPECT_EQ(l.counters().timeouts, 1);
  EXPECT_EQ(l.counters().rearms, 1);
  EXPECT_GT(published, kTicks / 2);
}

}  // namespace
