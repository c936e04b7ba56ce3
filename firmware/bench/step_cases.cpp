// The control step as benchmark kernels (mpic/bench/step.hpp): per scenario, prepare(set)
// configures the statically allocated controller of its size (double: configuration time only)
// and converts probe state `set` of the generated header (tools/gen_step_cases.py) into the
// controller's Sample; run() is StepSlot<N, NV>::run (step_kernels.cpp), one step(); output()
// and check() as described in step.hpp.
#include "mpic/bench/step.hpp"

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "mpic/bench/step_cases.hpp"  // generated into the build tree
#include "mpic/control/config.hpp"
#include "mpic/control/types.hpp"
#include "step_slots.hpp"

namespace mpic::bench {

namespace step {
// The controllers, their step() and run() live in step_kernels.cpp only.
#define MPIC_STEP_EXTERN(n, nv) extern template struct StepSlot<n, nv>;
MPIC_STEP_CONTROLLERS(MPIC_STEP_EXTERN)
#undef MPIC_STEP_EXTERN
}  // namespace step

namespace {

namespace sc = step_cases;
static_assert(sc::kStates == static_cast<int>(kStepStates), "generated states per scenario");

/// A value's 32 bits as printed and compared: a Fixed's raw integer, a float's IEEE bits.
template <int F>
std::int32_t bits(fx::Fixed<F> v) {
  return v.raw();
}
[[maybe_unused]] std::int32_t bits(float v) {
  std::int32_t out = 0;
  static_assert(sizeof out == sizeof v, "IEEE single is 32 bits");
  std::memcpy(&out, &v, sizeof out);
  return out;
}

/// Status bits the generated expectations may ask for that only the fixed-point build raises:
/// SATURATED (a value beyond its Q format); a float step has no such range.
constexpr std::uint32_t kScalarStatusMask =
    MPIC_STEP_FLOAT ? ~static_cast<std::uint32_t>(control::kStatusSaturated) : ~0u;

/// What prepare() keeps for output() and check() (one case is prepared at a time).
struct Prepared {
  std::int32_t config_error;  ///< control::ConfigError of configure()
  bool inputs_ok;             ///< every sample value fits its format
  std::uint32_t first_status;                 ///< status of the first step (config applied)
  std::int32_t first_tau[sc::kMaxJoints];     ///< its torques, raw
};
Prepared prepared{};
/// The configuration being applied (static: several hundred bytes of doubles).
control::Config config{};

/// Output words: configure() result, status, 2 ranks, N torques, first status, N first
/// torques, t, N q, N qd, 3 f_e, 3 NV f_v.
constexpr std::size_t kMaxOutputWords =
    4 + 2 * sc::kMaxJoints + 1 + 1 + 2 * sc::kMaxJoints + sc::kPoseDim * (1 + sc::kMaxVirtual);
std::uint32_t output_words[kMaxOutputWords] = {};

class Packer {
 public:
  Packer& word(std::int32_t v) {
    if (count_ < kMaxOutputWords) output_words[count_++] = static_cast<std::uint32_t>(v);
    return *this;
  }
  Packer& word(std::uint32_t v) { return word(static_cast<std::int32_t>(v)); }
  template <typename T>
  Packer& word(T v) {
    return word(bits(v));
  }
  Output done() const { return {output_words, count_, WordWidth::k32}; }

 private:
  std::size_t count_ = 0;
};

template <int N, int NV>
struct Case {
  using Slot = step::StepSlot<N, NV>;
  using Sample = typename Slot::Sample;

  static void prepare(void (*make_config)(control::Config&), const sc::StateInput& in) {
    make_config(config);
    prepared = Prepared{};
    prepared.config_error = static_cast<std::int32_t>(Slot::controller.configure(config));
    Sample s{};
    bool ok = control::convert(in.t_s, s.t_s);
    for (int k = 0; k < N; ++k) {
      ok &= control::convert(in.q_rad[k], s.q_rad(k));
      ok &= control::convert(in.qd_radps[k], s.qd_radps(k));
    }
    for (int r = 0; r < sc::kPoseDim; ++r) {
      ok &= control::convert(in.f_e[r], s.f_e(r));
      for (int j = 0; j < NV; ++j) ok &= control::convert(in.f_v[j][r], s.f_v[j](r));
    }
    prepared.inputs_ok = ok;
    Slot::sample = s;
    Slot::run();  // the first step applies the configuration (no slew memory yet)
    prepared.first_status = Slot::command.status;
    for (int k = 0; k < N; ++k) prepared.first_tau[k] = bits(Slot::command.tau_Nm(k));
    Slot::run();  // the steady state that every further run() repeats
  }

  static Output output() {
    const auto& cmd = Slot::command;
    const auto& s = Slot::sample;
    Packer p;
    p.word(prepared.config_error).word(cmd.status).word(cmd.level_rank[0]).word(cmd.level_rank[1]);
    for (int k = 0; k < N; ++k) p.word(cmd.tau_Nm(k));
    p.word(prepared.first_status);
    for (int k = 0; k < N; ++k) p.word(prepared.first_tau[k]);
    p.word(s.t_s);
    for (int k = 0; k < N; ++k) p.word(s.q_rad(k));
    for (int k = 0; k < N; ++k) p.word(s.qd_radps(k));
    for (int r = 0; r < sc::kPoseDim; ++r) p.word(s.f_e(r));
    for (int j = 0; j < NV; ++j)
      for (int r = 0; r < sc::kPoseDim; ++r) p.word(s.f_v[j](r));
    return p.done();
  }

  static const char* check(const sc::StateInput& in) {
    if (prepared.config_error != 0) return "configure() rejected the scenario's configuration";
    if (!prepared.inputs_ok) return "the probe state does not fit the Sample formats";
    const auto& cmd = Slot::command;
    const std::uint32_t expect_set = in.expect_set & kScalarStatusMask;
    if ((cmd.status & expect_set) != expect_set)
      return "the step did not raise the status bits the state is built for";
    if ((cmd.status & in.expect_clear) != 0) return "the step raised a status bit the state must not";
    bool same = prepared.first_status == cmd.status;
    for (int k = 0; k < N; ++k) same &= prepared.first_tau[k] == bits(cmd.tau_Nm(k));
    return same ? nullptr : "the first step and the steady step differ (no limit is configured)";
  }
};

const sc::StateInput& state(const sc::StateInput (&states)[sc::kStates], std::uint32_t set) {
  return states[set < kStepStates ? set : 0];
}

#define MPIC_STEP_CASE_FUNCTIONS(name, n, nv, law)                                   \
  void prepare_##name(std::uint32_t set) {                                          \
    Case<n, nv>::prepare(sc::config_##name, state(sc::kStates_##name, set));        \
  }                                                                                 \
  const char* check_##name(std::uint32_t set) {                                     \
    return Case<n, nv>::check(state(sc::kStates_##name, set));                      \
  }
MPIC_STEP_CASES(MPIC_STEP_CASE_FUNCTIONS)
#undef MPIC_STEP_CASE_FUNCTIONS

#define MPIC_STEP_CASE_KERNEL(name, n, nv, law) \
  {"step_" #name, prepare_##name, step::StepSlot<n, nv>::run, Case<n, nv>::output, check_##name},
constexpr Kernel kStepKernels[] = {MPIC_STEP_CASES(MPIC_STEP_CASE_KERNEL)};
#undef MPIC_STEP_CASE_KERNEL

#define MPIC_STEP_CASE_INFO(name, n, nv, law) {"step_" #name, #name, law, n, nv},
constexpr StepCaseInfo kStepCaseInfo[] = {MPIC_STEP_CASES(MPIC_STEP_CASE_INFO)};
#undef MPIC_STEP_CASE_INFO

}  // namespace

KernelTable step_kernel_table() {
  return {kStepKernels, sizeof(kStepKernels) / sizeof(kStepKernels[0]), kStepStates};
}

StepCaseList step_case_list() {
  return {kStepCaseInfo, sizeof(kStepCaseInfo) / sizeof(kStepCaseInfo[0])};
}

void report_step_cases(Sink sink) {
  for (const StepCaseInfo& c : step_case_list()) {
    LineWriter(sink)
        .str("case ").str(c.kernel).str(" ").str(c.scenario).str(" ").str(c.law).str(" ")
        .dec(static_cast<std::uint32_t>(c.joints)).str(" ")
        .dec(static_cast<std::uint32_t>(c.virtual_points))
        .end_line();
  }
}

}  // namespace mpic::bench
