// The controller (mpic/control/controller.hpp) as a component: configuration validation and
// error codes (the previous configuration kept), the limits and status flags, the guard that
// keeps a NaN out of the torque, saturation within the torque limit, and 100,000 closed-loop
// steps with the heap interposed (zero allocations after set-up).
// Agreement with the float64 reference is tested from Python (tests/python/
// test_firmware_engine.py: probe, accuracy, the closed loop).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <type_traits>
#include <new>

#include "mpic/control/controller.hpp"
#include "mpic/fixed/fixed_host.hpp"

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
// malloc/calloc/realloc/free themselves (glibc's implementations underneath); ASan interposes
// these itself, so the sanitizer build counts operator new/delete only.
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
using control::Config;
using control::ConfigError;
using Fx = fx::Fixed<25>;

constexpr int kN = 6;
constexpr double kRateHz = 1000.0;

/// The paper's fig7 set-up: Table I six-joint arm, second approach, virtual end-point at the
/// middle of link 3, the same target for both points (Sec. V).
Config fig7_config() {
  Config c{};
  c.num_joints = kN;
  for (int k = 0; k < kN; ++k) {
    c.length_m[k] = 0.4;
    c.com_m[k] = 0.2;
    c.mass_kg[k] = 3.0;
    c.inertia_kgm2[k] = 0.32;
  }
  c.law = control::Law::kSecond;
  c.rate_hz = kRateHz;
  c.d_Nms = 10.0;
  c.num_virtual = 1;
  const double m[3] = {0.4, 0.25, 0.4}, b[3] = {2.0, 2.5, 4.0}, k[3] = {10.0, 100.0, 10.0};
  for (control::PointConfig* p : {&c.end_effector, &c.virtual_points[0]}) {
    p->dim = 3;
    p->coords = control::Coords::kCartesian;
    p->trajectory = control::TrajectoryKind::kHold;
    for (int i = 0; i < 3; ++i) {
      p->M[i][i] = m[i];
      p->B[i][i] = b[i];
      p->K[i][i] = k[i];
    }
  }
  c.end_effector.link = 6;
  c.end_effector.s_m = 0.4;
  c.virtual_points[0].link = 3;
  c.virtual_points[0].s_m = 0.2;
  // Desired poses: those of Q0 (deg 90, -90, -45, 90, -90, 45), computed by the model.
  const double q0_deg[kN] = {90, -90, -45, 90, -90, 45};
  model::ArmParams<double, kN> arm{};
  linalg::Vec<double, kN> q0{};
  for (int j = 0; j < kN; ++j) {
    arm.length_m[j] = 0.4;
    q0(j) = q0_deg[j] * 3.14159265358979323846 / 180.0;
  }
  const auto xe = model::point_pose(arm, q0, model::LinkPoint<double>{6, 0.4});
  const auto xv = model::point_pose(arm, q0, model::LinkPoint<double>{3, 0.2});
  for (int i = 0; i < 3; ++i) {
    c.end_effector.hold_X[i] = xe(i);
    c.virtual_points[0].hold_X[i] = xv(i);
  }
  return c;
}

template <typename Ctl>
typename Ctl::Sample rest_sample() {
  typename Ctl::Sample s{};
  const double q0_deg[kN] = {90, -90, -45, 90, -90, 45};
  for (int j = 0; j < kN; ++j) control::convert(q0_deg[j] * 3.14159265358979323846 / 180.0, s.q_rad(j));
  return s;
}

using FixedCtl = control::Controller<Fx, kN, 1>;
using FloatCtl = control::Controller<float, kN, 1>;

TEST(ControllerConfig, AcceptsThePaperSetup) {
  static FixedCtl ctl;
  EXPECT_EQ(ctl.configure(fig7_config()), ConfigError::kOk);
  FixedCtl::Command cmd{};
  ctl.step(rest_sample<FixedCtl>(), cmd);
  EXPECT_EQ(cmd.status, 0u);
  for (int k = 0; k < kN; ++k) EXPECT_NEAR(fx::to_double(cmd.tau_Nm(k)), 0.0, 1e-3);
}

struct BadCase {
  const char* what;
  void (*mutate)(Config&);
  ConfigError expected;
};

TEST(ControllerConfig, RejectsWithSpecificCodesAndKeepsThePrevious) {
  const BadCase cases[] = {
      {"non-symmetric K", [](Config& c) { c.end_effector.K[0][1] = 1.0; }, ConfigError::kNotSymmetric},
      {"negative B", [](Config& c) { c.virtual_points[0].B[1][1] = -1.0; }, ConfigError::kNegative},
      {"NaN M", [](Config& c) { c.end_effector.M[2][2] = std::nan(""); }, ConfigError::kNotFinite},
      {"indefinite M", [](Config& c) { c.end_effector.M[0][1] = c.end_effector.M[1][0] = 1.0; },
       ConfigError::kNotPositive},
      {"first approach needs PD", [](Config& c) {
         c.law = control::Law::kFirst;
         c.end_effector.M[0][0] = c.end_effector.B[0][0] = c.end_effector.K[0][0] = 0.0;
       }, ConfigError::kNotPositive},
      {"point beyond its link", [](Config& c) { c.virtual_points[0].s_m = 0.41; }, ConfigError::kPoint},
      {"link out of range", [](Config& c) { c.end_effector.link = 7; }, ConfigError::kPoint},
      {"more joints than compiled", [](Config& c) { c.num_joints = 7; }, ConfigError::kSize},
      {"virtual points differ", [](Config& c) { c.num_virtual = 2; }, ConfigError::kSize},
      // Inside the envelope, beyond the fixed formats: M_eff^-1 K_t = 1.25e6 1/s^2 (Q14: +-32768).
      {"stiffness out of Q range", [](Config& c) {
         c.end_effector.M[1][1] = 0.01;
         c.end_effector.K[1][1] = 20000.0;
       }, ConfigError::kRange},
      {"link outside the envelope", [](Config& c) { c.length_m[5] = 5.0; }, ConfigError::kEnvelope},
      {"rate 0", [](Config& c) { c.rate_hz = 0.0; }, ConfigError::kRate},
      {"unknown law", [](Config& c) { c.law = static_cast<control::Law>(7); }, ConfigError::kLaw},
      {"polar with dim 3", [](Config& c) { c.end_effector.coords = control::Coords::kPolar; }, ConfigError::kTask},
      {"weight with a zero", [](Config& c) { c.W_diag[0] = 1.0; }, ConfigError::kWeight},
      {"negative torque limit", [](Config& c) { c.tau_max_Nm[2] = -1.0; }, ConfigError::kNegative},
      {"zero link mass", [](Config& c) { c.mass_kg[1] = 0.0; }, ConfigError::kModel},
  };
  static FixedCtl ctl;
  ASSERT_EQ(ctl.configure(fig7_config()), ConfigError::kOk);
  FixedCtl::Command good{};
  auto s = rest_sample<FixedCtl>();
  s.f_e(0) = FixedCtl::Force::one();  // 1 N: a non-zero torque to compare
  ctl.evaluate(s, good);
  for (const auto& bc : cases) {
    Config c = fig7_config();
    bc.mutate(c);
    EXPECT_EQ(ctl.configure(c), bc.expected) << bc.what;
    FixedCtl::Command cmd{};
    ctl.evaluate(s, cmd);
    EXPECT_TRUE(cmd.status & control::kStatusConfigRejected) << bc.what;
    for (int k = 0; k < kN; ++k) EXPECT_EQ(cmd.tau_Nm(k), good.tau_Nm(k)) << bc.what;  // kept
  }
  ASSERT_EQ(ctl.configure(fig7_config()), ConfigError::kOk);
  FixedCtl::Command cmd{};
  ctl.evaluate(s, cmd);
  EXPECT_EQ(cmd.status & control::kStatusConfigRejected, 0u);
}

// Every limit of the envelope (envelope.hpp) rejects with kEnvelope and says where: the
// parameter, the joint or the point and axis, the value and the limit it crossed; a
// configuration at the limits is accepted. Float: the envelope does not depend on the scalar.
TEST(ControllerConfig, OutsideTheEnvelopeIsRejectedNamingTheParameterValueAndLimit) {
  using control::EnvelopeParam;
  struct Case {
    const char* what;
    void (*mutate)(Config&);
    EnvelopeParam param;
    int joint, point, axis;
    double value, limit;
    bool above;
  };
  const Case cases[] = {
      {"long link", [](Config& c) { c.length_m[2] = 1.5; }, EnvelopeParam::kLength, 3, -1, 0, 1.5, 1.0, true},
      {"short link", [](Config& c) {
         c.length_m[0] = 0.04;
         c.com_m[0] = 0.02;
       }, EnvelopeParam::kLength, 1, -1, 0, 0.04, 0.05, false},
      {"heavy link", [](Config& c) { c.mass_kg[1] = 25.0; }, EnvelopeParam::kMass, 2, -1, 0, 25.0, 20.0, true},
      {"mass ratio", [](Config& c) {
         c.mass_kg[0] = 20.0;
         c.mass_kg[5] = 0.3;
         c.inertia_kgm2[5] = 0.01;
       },
       EnvelopeParam::kMassRatio, 0, -1, 0, 20.0 / 0.3, 50.0, true},
      {"tiny inertia", [](Config& c) { c.inertia_kgm2[5] = 1e-6; }, EnvelopeParam::kInertia, 6, -1, 0, 1e-6, 1e-5, false},
      {"inertia above m L^2", [](Config& c) { c.inertia_kgm2[3] = 0.5; },
       EnvelopeParam::kInertiaOverMl2, 4, -1, 0, 0.5, 3.0 * 0.4 * 0.4, true},
      {"friction", [](Config& c) { c.friction_Nms[2] = 6.0; }, EnvelopeParam::kFriction, 3, -1, 0, 6.0, 5.0, true},
      {"gravity", [](Config& c) { c.gravity_mps2 = 10.0; }, EnvelopeParam::kGravity, 0, -1, 0, 10.0, 9.81, true},
      {"d", [](Config& c) { c.d_Nms = 11.0; }, EnvelopeParam::kDissipation, 0, -1, 0, 11.0, 10.0, true},
      // d dt above 2 min_k I_k / 4: the explicit dissipation unstable (1e-4 kg m^2 at 1 kHz:
      // d at most 0.05 N m s/rad; fig7's d is 10).
      {"d beyond its stable limit", [](Config& c) { c.inertia_kgm2[4] = 1e-4; },
       EnvelopeParam::kDissipationRate, 0, -1, 0, 10.0, 2.0 * 0.25 * 1e-4 * 1000.0, true},
      {"slow rate", [](Config& c) { c.rate_hz = 50.0; }, EnvelopeParam::kRate, 0, -1, 0, 50.0, 100.0, false},
      {"fast rate", [](Config& c) { c.rate_hz = 20000.0; }, EnvelopeParam::kRate, 0, -1, 0, 20000.0, 10000.0, true},
      {"light target", [](Config& c) { c.end_effector.M[1][1] = 0.005; },
       EnvelopeParam::kTargetMass, 0, 0, 2, 0.005, 0.01, false},
      {"heavy angular target", [](Config& c) { c.virtual_points[0].M[2][2] = 3.0; },
       EnvelopeParam::kTargetMass, 0, 1, 3, 3.0, 2.0, true},
      {"viscous target", [](Config& c) { c.end_effector.B[0][0] = 2500.0; },
       EnvelopeParam::kTargetViscosity, 0, 0, 1, 2500.0, 2000.0, true},
      {"stiff target", [](Config& c) { c.virtual_points[0].K[1][1] = 25000.0; },
       EnvelopeParam::kTargetStiffness, 0, 1, 2, 25000.0, 20000.0, true},
      {"small weight", [](Config& c) { for (int i = 0; i < 6; ++i) c.W_diag[i] = 1.0; c.W_diag[4] = 0.1; },
       EnvelopeParam::kWeight, 0, -1, 5, 0.1, 0.2, false},
  };
  for (const auto& bc : cases) {
    Config c = fig7_config();
    bc.mutate(c);
    control::Controller<double, kN, 1> ctl;
    EXPECT_EQ(ctl.configure(c), ConfigError::kEnvelope) << bc.what;
    const control::EnvelopeViolation& v = ctl.last_violation();
    EXPECT_EQ(v.param, bc.param) << bc.what;
    EXPECT_EQ(v.joint, bc.joint) << bc.what;
    EXPECT_EQ(v.point, bc.point) << bc.what;
    EXPECT_EQ(v.axis, bc.axis) << bc.what;
    EXPECT_NEAR(v.value, bc.value, 1e-12 * bc.value) << bc.what;
    EXPECT_EQ(v.limit, bc.limit) << bc.what;
    EXPECT_EQ(v.above, bc.above) << bc.what;
  }
  // At the limits: accepted, and no violation is left behind.
  Config edge = fig7_config();
  edge.length_m[0] = 1.0;
  edge.length_m[1] = 0.05;
  edge.com_m[1] = 0.025;
  edge.mass_kg[0] = 20.0;
  edge.mass_kg[1] = 0.4;
  edge.inertia_kgm2[1] = 1e-5;
  edge.gravity_mps2 = 9.81;
  edge.rate_hz = 10000.0;
  edge.d_Nms = control::envelope::kDissipationStepMax * control::envelope::kInertiaBoundFrac * 1e-5 * 10000.0;
  edge.end_effector.K[0][0] = 20000.0;
  control::Controller<double, kN, 1> ctl;
  EXPECT_EQ(ctl.configure(edge), ConfigError::kOk);
  EXPECT_EQ(ctl.last_violation().param, EnvelopeParam::kNone);
  // A rejection for another reason leaves no violation behind.
  Config other = fig7_config();
  other.mass_kg[1] = 25.0;
  ASSERT_EQ(ctl.configure(other), ConfigError::kEnvelope);
  other.com_m[1] = 0.5;  // off its 0.4-m link: kModel, found before the envelope
  EXPECT_EQ(ctl.configure(other), ConfigError::kModel);
  EXPECT_EQ(ctl.last_violation().param, EnvelopeParam::kNone);
  // A free axis (no M, B, K) has no target inertia to check.
  Config free_axis = fig7_config();
  free_axis.virtual_points[0].M[0][0] = free_axis.virtual_points[0].B[0][0] = free_axis.virtual_points[0].K[0][0] = 0.0;
  EXPECT_EQ(ctl.configure(free_axis), ConfigError::kOk);
}

// An accepted configuration waits in the pending slot until the next step; a later one that
// fails part-way through its conversion (kRange) must not leave any of itself there.
TEST(ControllerConfig, ARangeRejectionDoesNotTouchAPendingConfiguration) {
  Config a = fig7_config();
  a.end_effector.K[1][1] = 50.0;  // differs from fig7 where the bad one will differ too
  a.virtual_points[0].B[0][0] = 3.0;
  Config bad = fig7_config();
  bad.end_effector.M[1][1] = 0.01;  // inside the envelope, M_eff^-1 K_t beyond its Q format:
  bad.end_effector.K[1][1] = 20000.0;  // kRange, after the other fields converted
  static FixedCtl ctl;
  static FixedCtl twin;
  ASSERT_EQ(ctl.configure(a), ConfigError::kOk);    // pending, no step yet
  ASSERT_EQ(ctl.configure(bad), ConfigError::kRange);
  ASSERT_EQ(twin.configure(a), ConfigError::kOk);
  auto s = rest_sample<FixedCtl>();
  s.f_e(0) = FixedCtl::Force::one();
  s.f_v[0](0) = FixedCtl::Force::one();
  s.q_rad(1) = s.q_rad(1) + Fx::from_raw_unchecked(1 << 20);  // 2^-5 rad off the hold pose
  FixedCtl::Command got{}, want{};
  ctl.evaluate(s, got);
  twin.evaluate(s, want);
  EXPECT_TRUE(got.status & control::kStatusConfigRejected);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(got.tau_Nm(k), want.tau_Nm(k)) << "joint " << k + 1;
  // and the controller runs the accepted one, not fig7's
  static FixedCtl fig7;
  ASSERT_EQ(fig7.configure(fig7_config()), ConfigError::kOk);
  FixedCtl::Command other{};
  fig7.evaluate(s, other);
  bool differs = false;
  for (int k = 0; k < kN; ++k) differs |= other.tau_Nm(k) != want.tau_Nm(k);
  EXPECT_TRUE(differs);
}

// A configuration inside the envelope whose compiled parameters do not fit the fixed-point
// formats is rejected with kRange naming the first such parameter, where it is, its value and
// the format's largest magnitude; the floating-point builds take it.
TEST(ControllerConfig, ARangeRejectionNamesTheCompiledParameterItsValueAndItsFormat) {
  using control::EnvelopeParam;
  struct Case {
    const char* what;
    void (*mutate)(Config&);
    EnvelopeParam param;
    int joint, point, axis, column;
    double limit;
  };
  const double q14_max = (fx::kRawMax + 0.0) / (1 << 14), q16_max = (fx::kRawMax + 0.0) / (1 << 16);
  const Case cases[] = {
      // M_eff^-1 K_t = 20000 / (0.01 + dt/2 B + dt^2/4 20000) 1/s^2, above Q14's 32768.
      {"light, stiff end-effector axis", [](Config& c) {
         c.end_effector.M[1][1] = 0.01;
         c.end_effector.K[1][1] = 20000.0;
       }, EnvelopeParam::kGainK, 0, 0, 2, 0, q14_max},
      // Row 1, column 2 of M_eff^-1 K_t: 900 / 0.010025 1/s^2, the first entry beyond Q14.
      {"coupled stiffness", [](Config& c) {
         c.end_effector.M[0][0] = 0.01;
         c.end_effector.B[0][0] = 0.0;
         c.end_effector.K[0][0] = 100.0;
         c.end_effector.K[0][1] = c.end_effector.K[1][0] = 900.0;
         c.end_effector.K[1][1] = 20000.0;
       }, EnvelopeParam::kGainK, 0, 0, 1, 2, q14_max},
      {"torque limit", [](Config& c) { c.tau_max_Nm[3] = 1e5; }, EnvelopeParam::kTorqueLimit, 4, -1, 0, 0, q16_max},
  };
  for (const auto& bc : cases) {
    Config c = fig7_config();
    bc.mutate(c);
    static FixedCtl ctl;
    EXPECT_EQ(ctl.configure(c), ConfigError::kRange) << bc.what;
    const control::EnvelopeViolation& v = ctl.last_violation();
    EXPECT_EQ(v.param, bc.param) << bc.what;
    EXPECT_EQ(v.joint, bc.joint) << bc.what;
    EXPECT_EQ(v.point, bc.point) << bc.what;
    EXPECT_EQ(v.axis, bc.axis) << bc.what;
    EXPECT_EQ(v.column, bc.column) << bc.what;
    EXPECT_TRUE(v.format) << bc.what;
    EXPECT_EQ(v.limit, bc.limit) << bc.what;
    EXPECT_GT(v.value, bc.limit) << bc.what;
    static control::Controller<double, kN, 1> dbl;
    EXPECT_EQ(dbl.configure(c), ConfigError::kOk) << bc.what;
    EXPECT_EQ(dbl.last_violation().param, EnvelopeParam::kNone) << bc.what;
  }
  // The value is the compiled one: 20000 / M_eff of the first case.
  Config c = fig7_config();
  c.end_effector.M[1][1] = 0.01;
  c.end_effector.K[1][1] = 20000.0;
  const double dt = 1.0 / c.rate_hz;
  const double m_eff = 0.01 + dt / 2 * c.end_effector.B[1][1] + dt * dt / 4 * 20000.0;
  static FixedCtl ctl;
  ASSERT_EQ(ctl.configure(c), ConfigError::kRange);
  EXPECT_NEAR(ctl.last_violation().value, 20000.0 / m_eff, 1e-9 * 20000.0 / m_eff);
  // An accepted configuration clears it.
  ASSERT_EQ(ctl.configure(fig7_config()), ConfigError::kOk);
  EXPECT_EQ(ctl.last_violation().param, EnvelopeParam::kNone);
}

// The conventional law (41) regulates the end-effector alone: the virtual end-point's target
// and desired pose do not change its torque (the step does not form them), while the force
// measured at the virtual end-point still does (S_ev F_v in the end-effector's natural
// acceleration). In every build.
template <typename S>
void conventional_ignores_the_virtual_target() {
  using Ctl = control::Controller<S, kN, 1>;
  Config a = fig7_config();
  a.law = control::Law::kConventional;
  Config b = a;
  b.virtual_points[0].K[0][0] = 5000.0;
  b.virtual_points[0].B[1][1] = 100.0;
  b.virtual_points[0].M[2][2] = 0.01;
  b.virtual_points[0].hold_X[0] += 0.05;
  static Ctl ca, cb;
  ASSERT_EQ(ca.configure(a), ConfigError::kOk);
  ASSERT_EQ(cb.configure(b), ConfigError::kOk);
  auto s = rest_sample<Ctl>();
  control::convert(0.7, s.qd_radps(2));
  control::convert(-1.5, s.f_e(1));
  control::convert(2.0, s.f_v[0](0));
  typename Ctl::Command ta{}, tb{};
  ca.evaluate(s, ta);
  cb.evaluate(s, tb);
  EXPECT_EQ(ta.status, tb.status);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(ta.tau_Nm(k), tb.tau_Nm(k)) << "joint " << k + 1;
  auto s2 = s;
  control::convert(-2.0, s2.f_v[0](0));
  typename Ctl::Command tc{};
  ca.evaluate(s2, tc);
  bool differs = false;
  for (int k = 0; k < kN; ++k) differs |= tc.tau_Nm(k) != ta.tau_Nm(k);
  EXPECT_TRUE(differs);
}

TEST(ControllerStep, TheConventionalLawIgnoresTheVirtualTargetNotItsForce) {
  conventional_ignores_the_virtual_target<Fx>();
  conventional_ignores_the_virtual_target<float>();
  conventional_ignores_the_virtual_target<double>();
}

TEST(ControllerStep, NotConfiguredGivesZeroTorqueAndSaysSo) {
  static FixedCtl ctl;
  FixedCtl::Command cmd{};
  ctl.step(rest_sample<FixedCtl>(), cmd);
  EXPECT_TRUE(cmd.status & control::kStatusNotConfigured);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(cmd.tau_Nm(k), FixedCtl::Torque());
}

TEST(ControllerStep, TorqueAndSlewLimitsAreAppliedLastAndFlagged) {
  Config c = fig7_config();
  for (int k = 0; k < kN; ++k) {
    c.tau_max_Nm[k] = 5.0;
    c.slew_max_Nm_per_s[k] = 1000.0;  // 1 N m per 1-ms period
  }
  static FixedCtl ctl;
  ASSERT_EQ(ctl.configure(c), ConfigError::kOk);
  auto s = rest_sample<FixedCtl>();
  control::convert(50.0, s.f_e(1));  // 50 N: tens of N m without limits
  FixedCtl::Command cmd{};
  ctl.step(s, cmd);  // first step: no previous command, only the torque limit
  EXPECT_TRUE(cmd.status & control::kStatusTorqueLimit);
  for (int k = 0; k < kN; ++k) EXPECT_LE(std::fabs(fx::to_double(cmd.tau_Nm(k))), 5.0);
  const FixedCtl::Command first = cmd;
  control::convert(-50.0, s.f_e(1));
  ctl.step(s, cmd);
  EXPECT_TRUE(cmd.status & control::kStatusSlewLimit);
  for (int k = 0; k < kN; ++k) {
    EXPECT_LE(std::fabs(fx::to_double(cmd.tau_Nm(k)) - fx::to_double(first.tau_Nm(k))), 1.0 + 1e-4);
  }
  // evaluate() carries no memory: no slew limit.
  ctl.evaluate(s, cmd);
  EXPECT_EQ(cmd.status & control::kStatusSlewLimit, 0u);
}

TEST(ControllerStep, FloatBuildNeverOutputsNaN) {
  // The step takes finite samples (the loop's sample gate and the C ABI reject the others);
  // one that is not anyway gives no NaN torque: the limits stage zeroes a non-finite torque
  // and flags it, and the next step is not slew-limited against a NaN.
  static FloatCtl ctl;
  Config c = fig7_config();
  for (int k = 0; k < kN; ++k) c.slew_max_Nm_per_s[k] = 1e4;
  ASSERT_EQ(ctl.configure(c), ConfigError::kOk);
  FloatCtl::Command cmd{};
  ctl.step(rest_sample<FloatCtl>(), cmd);
  ASSERT_EQ(cmd.status & control::kStatusSaturated, 0u);
  auto s = rest_sample<FloatCtl>();
  s.qd_radps(3) = std::nanf("");
  ctl.step(s, cmd);
  EXPECT_TRUE(cmd.status & control::kStatusSaturated);
  for (int k = 0; k < kN; ++k) EXPECT_TRUE(std::isfinite(cmd.tau_Nm(k))) << k;
  s = rest_sample<FloatCtl>();
  s.f_e(0) = std::numeric_limits<float>::infinity();
  ctl.step(s, cmd);
  EXPECT_TRUE(cmd.status & control::kStatusSaturated);
  for (int k = 0; k < kN; ++k) EXPECT_TRUE(std::isfinite(cmd.tau_Nm(k))) << k;
  // A finite but huge force (no torque limit configured): the torque is clipped to the bound
  // of every build, flagged, never unbounded.
  static FloatCtl unlimited;
  ASSERT_EQ(unlimited.configure(fig7_config()), ConfigError::kOk);
  s = rest_sample<FloatCtl>();
  s.f_e(0) = 1e8f;
  unlimited.evaluate(s, cmd);
  EXPECT_TRUE(cmd.status & control::kStatusSaturated);
  float largest = 0.0f;
  for (int k = 0; k < kN; ++k) largest = std::fmax(largest, std::fabs(cmd.tau_Nm(k)));
  EXPECT_EQ(largest, static_cast<float>(control::kFloatTorqueBoundNm));
}

TEST(ControllerStep, HugeInputsSaturateFlaggedAndWithinTheTorqueLimit) {
  // qd and F at the top of their formats: the step saturates (flagged) and the configured
  // torque limit still bounds every torque (it is applied last, on the saturated values).
  constexpr double kTauMaxNm = 40.0;
  static FixedCtl ctl;
  Config c = fig7_config();
  for (int k = 0; k < kN; ++k) c.tau_max_Nm[k] = kTauMaxNm;
  ASSERT_EQ(ctl.configure(c), ConfigError::kOk);
  auto s = rest_sample<FixedCtl>();
  for (int k = 0; k < kN; ++k) s.qd_radps(k) = FixedCtl::Rate::max();
  for (int r = 0; r < 3; ++r) s.f_e(r) = FixedCtl::Force::max();
  FixedCtl::Command cmd{};
  ctl.step(s, cmd);
  EXPECT_TRUE(cmd.status & control::kStatusSaturated);
  EXPECT_TRUE(cmd.status & control::kStatusTorqueLimit);
  double peak = 0.0;
  for (int k = 0; k < kN; ++k) {
    const double t = std::fabs(fx::to_double(cmd.tau_Nm(k)));
    EXPECT_LE(t, kTauMaxNm) << k;
    peak = std::fmax(peak, t);
  }
  EXPECT_EQ(peak, kTauMaxNm);  // at least one joint at the limit: the limit did the bounding
}

/// Marks that record the stages a step passes and the first after which the fixed-point
/// overflow flag was set.
struct StageLog {
  static inline control::Stage seen[16]{};
  static inline int count = 0;
  static inline control::Stage first_saturated = control::Stage::kNone;
  static void reset() {
    count = 0;
    first_saturated = control::Stage::kNone;
  }
  static void before_limits() {}
  static void after_stage(control::Stage s) {
    if (count < 16) seen[count++] = s;
    if (first_saturated == control::Stage::kNone && fx::overflowed()) first_saturated = s;
  }
};

// Controller::evaluate_marked calls Marks::after_stage after each stage of the step, in the
// order of compute() (the first approach forms no target acceleration), and gives the same
// command as evaluate(); a step that saturates names the stage whose result first carried it,
// and one that does not names none.
TEST(ControllerStep, StageMarksFollowTheStepAndNameTheFirstSaturatedStage) {
  using control::Stage;
  const Stage hierarchical[] = {Stage::kKinematics, Stage::kMobility, Stage::kEndEffectorInertia,
                                Stage::kDissipation, Stage::kNaturalAcceleration, Stage::kTaskDeviation,
                                Stage::kTargetAcceleration, Stage::kLaw, Stage::kJointTorque, Stage::kLimits};
  for (control::Law law : {control::Law::kConventional, control::Law::kFirst, control::Law::kSecond}) {
    static FixedCtl ctl;
    Config c = fig7_config();
    c.law = law;
    ASSERT_EQ(ctl.configure(c), ConfigError::kOk);
    const auto s = rest_sample<FixedCtl>();
    FixedCtl::Command plain{}, marked{};
    ctl.evaluate(s, plain);
    StageLog::reset();
    ctl.evaluate_marked<StageLog>(s, marked);
    for (int k = 0; k < kN; ++k) EXPECT_EQ(plain.tau_Nm(k).raw(), marked.tau_Nm(k).raw());
    EXPECT_EQ(plain.status, marked.status);
    EXPECT_EQ(marked.status & control::kStatusSaturated, 0u);
    EXPECT_EQ(StageLog::first_saturated, Stage::kNone);
    int want = 0;
    for (Stage st : hierarchical) {
      if (law == control::Law::kFirst && st == Stage::kTargetAcceleration) continue;
      ASSERT_LT(want, StageLog::count);
      EXPECT_EQ(StageLog::seen[want], st) << control::stage_name(st);
      ++want;
    }
    EXPECT_EQ(StageLog::count, want);
  }
  // Joint rates at the top of their format: the task velocities J_c qd saturate in
  // task_kinematics already, the first stage (the torque's SATURATED flag says so at the end).
  static FixedCtl ctl;
  ASSERT_EQ(ctl.configure(fig7_config()), ConfigError::kOk);
  auto s = rest_sample<FixedCtl>();
  for (int k = 0; k < kN; ++k) s.qd_radps(k) = FixedCtl::Rate::max();
  FixedCtl::Command cmd{};
  StageLog::reset();
  ctl.evaluate_marked<StageLog>(s, cmd);
  EXPECT_TRUE(cmd.status & control::kStatusSaturated);
  EXPECT_EQ(StageLog::first_saturated, Stage::kKinematics) << control::stage_name(StageLog::first_saturated);
  EXPECT_STREQ(control::stage_name(Stage::kMobility), "task_mobility");
}

/// Plant for the heap test: the model's own dynamics in double, semi-implicit Euler.
struct Plant {
  model::DynamicsParams<double, kN> p{};
  linalg::Vec<double, kN> q{}, qd{};
  void step(const linalg::Vec<double, kN>& tau, const linalg::Vec<double, kN>& ext, double dt) {
    const auto d = model::dynamics(p, q, qd);
    linalg::Vec<double, kN> rhs{};
    for (int k = 0; k < kN; ++k) rhs(k) = tau(k) + ext(k) - d.bias(k);
    linalg::Vec<double, kN> qdd{};
    (void)linalg::spd_solve<double>(d.mass_matrix, 1e-9, rhs, qdd);
    for (int k = 0; k < kN; ++k) {
      qd(k) += dt * qdd(k);
      q(k) += dt * qd(k);
    }
  }
};

// The pivot floor of M(q)'s Cholesky factor is a quarter of min_j I_j / 4, a lower bound on
// every pivot at every posture (params.hpp): over random arms of the envelope's extremes
// (inertias down to 1e-5 kg m^2, masses and lengths over their whole ranges, the centre of
// mass anywhere on the link) and random postures, every pivot is at least 4 times the floor.
TEST(ControllerConfig, ThePivotFloorOfMIsBelowEveryPivotOfEveryArm) {
  constexpr int kJ = 6;
  std::uint32_t rng = 2024u;
  const auto uniform = [&rng](double lo, double hi) {
    rng = rng * 1664525u + 1013904223u;
    return lo + (hi - lo) * static_cast<double>(rng >> 8) / 16777216.0;
  };
  const auto log_uniform = [&uniform](double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); };
  double worst_ratio = std::numeric_limits<double>::infinity();
  for (int arm = 0; arm < 200; ++arm) {
    Config c{};
    c.num_joints = kJ;
    model::DynamicsParams<double, kJ> dyn{};
    for (int k = 0; k < kJ; ++k) {
      const double l = log_uniform(0.05, 1.0), m = log_uniform(0.05, 20.0);
      dyn.geometry.length_m[k] = c.length_m[k] = l;
      dyn.mass_kg[k] = c.mass_kg[k] = m;
      dyn.com_m[k] = c.com_m[k] = uniform(0.0, l);
      dyn.inertia_kgm2[k] = c.inertia_kgm2[k] = log_uniform(1e-5, std::fmin(5.0, m * l * l));
    }
    const double floor = control::min_pivot_of<double, kJ>(c);
    for (int posture = 0; posture < 50; ++posture) {
      linalg::Vec<double, kJ> q{}, qd{};
      for (int k = 0; k < kJ; ++k) q(k) = uniform(-3.14159, 3.14159);
      const auto d = model::dynamics(dyn, q, qd);
      // Cholesky pivots of M in double.
      double l[kJ][kJ] = {};
      for (int j = 0; j < kJ; ++j) {
        double pivot = d.mass_matrix(j, j);
        for (int k = 0; k < j; ++k) pivot -= l[j][k] * l[j][k];
        worst_ratio = std::fmin(worst_ratio, pivot / floor);
        ASSERT_GT(pivot, 4.0 * floor) << "arm " << arm << " posture " << posture << " pivot " << j;
        l[j][j] = std::sqrt(pivot);
        for (int i = j + 1; i < kJ; ++i) {
          double v = d.mass_matrix(i, j);
          for (int k = 0; k < j; ++k) v -= l[i][k] * l[j][k];
          l[i][j] = v / l[j][j];
        }
      }
    }
  }
  EXPECT_GT(worst_ratio, 4.0);
  std::printf("smallest pivot / floor over the arms and postures: %.2f\n", worst_ratio);
}

TEST(ControllerHeap, HundredThousandClosedLoopStepsAllocateNothing) {
  static FixedCtl ctl;  // static storage, as on the target
  const Config c = fig7_config();
  ASSERT_EQ(ctl.configure(c), ConfigError::kOk);
  Plant plant{};
  for (int k = 0; k < kN; ++k) {
    plant.p.geometry.length_m[k] = c.length_m[k];
    plant.p.com_m[k] = c.com_m[k];
    plant.p.mass_kg[k] = c.mass_kg[k];
    plant.p.inertia_kgm2[k] = c.inertia_kgm2[k];
  }
  const auto s0 = rest_sample<FixedCtl>();
  for (int k = 0; k < kN; ++k) plant.q(k) = fx::to_double(s0.q_rad(k));
  const double fe[3] = {-2.0, -2.0, 2.0};  // the paper's step forces (Sec. V)
  constexpr int kSteps = 100000;
  constexpr double kDt = 1.0 / kRateHz;
  {  // the interposition is live: one new and one malloc are counted
    const long c0 = g_allocations.load();
    int* volatile a = new int(1);
    void* volatile b = std::malloc(8);
    delete a;
    std::free(b);
#if defined(__SANITIZE_ADDRESS__)
    ASSERT_GE(g_allocations.load() - c0, 1);  // operator new only (ASan owns malloc)
#else
    ASSERT_GE(g_allocations.load() - c0, 2);  // operator new (and its malloc) + malloc
#endif
  }
  const long before = g_allocations.load();
  double max_tau = 0.0;
  std::uint32_t status_or = 0;
  for (int i = 0; i < kSteps; ++i) {
    FixedCtl::Sample s{};
    for (int k = 0; k < kN; ++k) {
      s.q_rad(k) = fx::from_double<25>(plant.q(k));
      s.qd_radps(k) = fx::from_double<FixedCtl::Rate::kFracBits>(plant.qd(k));
    }
    for (int r = 0; r < 3; ++r) s.f_e(r) = fx::from_double<FixedCtl::Force::kFracBits>(fe[r]);
    s.t_s = fx::from_double<FixedCtl::Time::kFracBits>(std::fmod(i * kDt, 256.0));
    FixedCtl::Command cmd{};
    ctl.step(s, cmd);
    status_or |= cmd.status;
    linalg::Vec<double, kN> tau{}, ext{};
    for (int k = 0; k < kN; ++k) {
      tau(k) = fx::to_double(cmd.tau_Nm(k));
      max_tau = std::fmax(max_tau, std::fabs(tau(k)));
    }
    const auto je = model::point_jacobian(plant.p.geometry, plant.q, model::LinkPoint<double>{6, 0.4});
    for (int k = 0; k < kN; ++k)
      for (int r = 0; r < 3; ++r) ext(k) += je(r, k) * fe[r];
    plant.step(tau, ext, kDt);
  }
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocations during the control loop";
  EXPECT_EQ(status_or & (control::kStatusSaturated | control::kStatusBadSample), 0u);
  EXPECT_LT(max_tau, 2000.0);
  for (int k = 0; k < kN; ++k) EXPECT_TRUE(std::isfinite(plant.q(k)));
}

// The first approach's range basis (control::detail::range_basis): on random 6 x 6 and 9 x 6
// matrices a = (random orthonormal R x r) diag(sigma) (random orthonormal r x 6), rank r = 0..6
// (<= R), sigma in [0.1, 3] on the kept directions, the rank found is r and the kept columns of
// u are orthonormal and span the range of a (|u u^T a - a| and |u^T u - I| at rounding level),
// the dropped ones zero; in every build.
template <typename S, int R>
void range_basis_trials(double tol_unit) {
  using SvdT = control::Svd<S>;
  using UnitS = linalg::UnitOf<SvdT>;
  auto to_d = [](auto x) {
    if constexpr (std::is_floating_point_v<decltype(x)>) return static_cast<double>(x);
    else return fx::to_double(x);
  };
  auto from_d = [](double v) {
    if constexpr (std::is_floating_point_v<SvdT>) return static_cast<SvdT>(v);
    else return fx::from_double<SvdT::kFracBits>(v);
  };
  constexpr int N = 6;
  std::srand(7);
  auto uni = [] { return static_cast<double>(std::rand()) / RAND_MAX; };
  auto orthonormal = [&](int rows, int cols, double* q) {  // Gram-Schmidt of random columns
    for (int j = 0; j < cols; ++j) {
      for (int i = 0; i < rows; ++i) q[i * cols + j] = uni() - 0.5;
      for (int pass = 0; pass < 2; ++pass)
        for (int k = 0; k < j; ++k) {
          double d = 0.0;
          for (int i = 0; i < rows; ++i) d += q[i * cols + k] * q[i * cols + j];
          for (int i = 0; i < rows; ++i) q[i * cols + j] -= d * q[i * cols + k];
        }
      double n = 0.0;
      for (int i = 0; i < rows; ++i) n += q[i * cols + j] * q[i * cols + j];
      for (int i = 0; i < rows; ++i) q[i * cols + j] /= std::sqrt(n);
    }
  };
  for (int trial = 0; trial < 60; ++trial) {
    const int r = trial % (N + 1) <= R ? trial % (N + 1) : R;
    constexpr std::size_t kRN = static_cast<std::size_t>(R * N);
    constexpr std::size_t kNN = static_cast<std::size_t>(N * N);
    double left[kRN] = {}, right[kNN] = {}, a[kRN] = {};
    orthonormal(R, N, left);
    orthonormal(N, N, right);
    double sigma[N] = {};
    for (int k = 0; k < r; ++k) sigma[k] = 0.1 + 2.9 * uni();
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < N; ++j)
        for (int k = 0; k < r; ++k) a[i * N + j] += left[i * N + k] * sigma[k] * right[k * N + j];
    linalg::Mat<SvdT, R, N> am{};
    for (int i = 0; i < R; ++i)
      for (int j = 0; j < N; ++j) am(i, j) = from_d(a[i * N + j]);
    linalg::Mat<UnitS, R, N> u{};
    bool keep[N] = {};
    const int rank = control::detail::range_basis<S>(am, from_d(tol_unit), u, keep);
    ASSERT_EQ(rank, r) << "trial " << trial;
    double worst_ortho = 0.0, worst_span = 0.0;
    for (int j = 0; j < N; ++j) {
      for (int k = 0; k < N; ++k) {
        double d = 0.0;
        for (int i = 0; i < R; ++i) d += to_d(u(i, j)) * to_d(u(i, k));
        const double want = (j == k && keep[j]) ? 1.0 : 0.0;
        worst_ortho = std::fmax(worst_ortho, std::fabs(d - want));
      }
      // a's column j minus its projection on the kept columns of u.
      for (int i = 0; i < R; ++i) {
        double proj = 0.0;
        for (int k = 0; k < N; ++k) {
          double c = 0.0;
          for (int m = 0; m < R; ++m) c += to_d(u(m, k)) * a[m * N + j];
          proj += to_d(u(i, k)) * c;
        }
        worst_span = std::fmax(worst_span, std::fabs(proj - a[i * N + j]));
      }
    }
    const double eps = std::is_same_v<S, double> ? 1e-12 : 1e-5;
    EXPECT_LT(worst_ortho, eps) << "trial " << trial;
    EXPECT_LT(worst_span, eps) << "trial " << trial;
  }
}

TEST(FirstApproach, RangeBasisIsOrthonormalSpansTheRangeAndFindsTheRank) {
  constexpr double kTol = 0.01;  // below every kept singular value (>= 0.1)
  range_basis_trials<double, 6>(kTol);
  range_basis_trials<double, 9>(kTol);
  range_basis_trials<float, 6>(kTol);
  range_basis_trials<float, 9>(kTol);
  range_basis_trials<fx::Fixed<25>, 6>(kTol);
  range_basis_trials<fx::Fixed<25>, 9>(kTol);
}

}  // namespace
