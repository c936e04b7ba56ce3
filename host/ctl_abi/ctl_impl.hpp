// The C ABI's controller of one (Scalar, N, NV): ControllerImpl converts mpic_ctl.h's doubles
// to and from the controller's scalar around mpic::control::Controller, and
// make_controller<Scalar, N, NV>() (declared in ctl_base.hpp) makes one. Included only by the
// translation units that instantiate it (ctl_SCALAR_nN.cpp, generated from
// ctl_instances.cpp.in: MPIC_CTL_ABI_INSTANTIATE_JOINTS below).
#pragma once

#include <cstdint>
#include <memory>
#include <type_traits>

#include "ctl_base.hpp"
#include "mpic/control/config_copy.hpp"
#include "mpic/control/controller.hpp"
#include "mpic/host/envelope_text.hpp"
#include "mpic/loop/wire.hpp"
#include "mpic_ctl.h"

namespace mpic::ctl_abi {

/// The ABI config as the controller's Config (a field-by-field copy).
inline control::Config to_config(const mpic_ctl_config& c) {
  return control::config_from_fields(c);
}

/// Step marks that record the first stage after which the fixed-point overflow flag
/// (fx::overflowed(), cleared at the start of the step) is set. Host diagnostic only.
struct FirstSaturationMarks {
  static inline thread_local control::Stage first = control::Stage::kNone;
  static void before_limits() {}
  static void after_stage(control::Stage s) {
    if (first == control::Stage::kNone && fx::overflowed()) first = s;
  }
};

template <typename Scalar, int N, int NV>
class ControllerImpl final : public ControllerBase {
  using Ctl = control::Controller<Scalar, N, NV>;

 public:
  std::int32_t configure(const mpic_ctl_config& c) override {
    return static_cast<std::int32_t>(ctl_.configure(to_config(c)));
  }
  std::uint32_t run(const mpic_ctl_sample& s, mpic_ctl_command& out, bool memory) override {
    typename Ctl::Sample in{};
    if (!convert_sample(s, in, out)) return out.status;
    typename Ctl::Command cmd{};
    if (memory) {
      ctl_.step(in, cmd);
    } else {
      ctl_.evaluate(in, cmd);
    }
    write_command(cmd, out);
    return out.status;
  }
  std::int32_t first_saturated_stage(const mpic_ctl_sample& s, mpic_ctl_command& out) override {
    typename Ctl::Sample in{};
    if (!convert_sample(s, in, out)) return 0;
    typename Ctl::Command cmd{};
    if constexpr (std::is_floating_point_v<Scalar>) {
      ctl_.evaluate(in, cmd);
      write_command(cmd, out);
      return -1;
    } else {
      FirstSaturationMarks::first = control::Stage::kNone;
      ctl_.template evaluate_marked<FirstSaturationMarks>(in, cmd);
      write_command(cmd, out);
      return static_cast<std::int32_t>(FirstSaturationMarks::first);
    }
  }
  void reset() override { ctl_.reset(); }
  std::string config_detail() const override { return host::envelope_text(ctl_.last_violation()); }

 private:
  /// The sample in the controller's scalar; false (out: kStatusBadSample, zero torque) if a
  /// value is NaN/Inf or outside its input format's range: nothing is computed then.
  static bool convert_sample(const mpic_ctl_sample& s, typename Ctl::Sample& in, mpic_ctl_command& out) {
    bool ok = control::convert(s.t_s, in.t_s);
    for (int k = 0; k < N; ++k) {
      ok &= control::convert(s.q_rad[k], in.q_rad(k));
      ok &= control::convert(s.qd_radps[k], in.qd_radps(k));
    }
    for (int r = 0; r < control::kPointRows; ++r) {
      ok &= control::convert(s.f_e[r], in.f_e(r));
      for (int j = 0; j < NV; ++j) ok &= control::convert(s.f_v[j][r], in.f_v[j](r));
    }
    out = mpic_ctl_command{};
    if (!ok) out.status = control::kStatusBadSample;
    return ok;
  }
  static void write_command(const typename Ctl::Command& cmd, mpic_ctl_command& out) {
    for (int k = 0; k < N; ++k) out.tau_Nm[k] = loop::to_double(cmd.tau_Nm(k));
    out.status = cmd.status;
    out.level_rank[0] = cmd.level_rank[0];
    out.level_rank[1] = cmd.level_rank[1];
  }

  Ctl ctl_{};
};

template <typename Scalar, int N, int NV>
std::unique_ptr<ControllerBase> make_controller() {
  return std::make_unique<ControllerImpl<Scalar, N, NV>>();
}

}  // namespace mpic::ctl_abi

/// Explicit instantiations of make_controller for Scalar with N joints, NV = 0, 1, 2 (at
/// namespace scope).
#define MPIC_CTL_ABI_INSTANTIATE_JOINTS(Scalar, N)                                              \
  template std::unique_ptr<mpic::ctl_abi::ControllerBase> mpic::ctl_abi::make_controller<Scalar, N, 0>(); \
  template std::unique_ptr<mpic::ctl_abi::ControllerBase> mpic::ctl_abi::make_controller<Scalar, N, 1>(); \
  template std::unique_ptr<mpic::ctl_abi::ControllerBase> mpic::ctl_abi::make_controller<Scalar, N, 2>()
