// The C ABI's implementation behind mpic_ctl.h: one interface, one template over the
// controller's (Scalar, N, NV), instantiated per scalar in its own translation unit
// (ctl_fixed.cpp, ctl_float.cpp, ctl_double.cpp) to keep compile times parallel.
#pragma once

#include <cstdint>
#include <memory>

#include "mpic/control/config_copy.hpp"
#include "mpic/control/controller.hpp"
#include "mpic_ctl.h"

namespace mpic::ctl_abi {

class ControllerBase {
 public:
  virtual ~ControllerBase() = default;
  virtual std::int32_t configure(const mpic_ctl_config& c) = 0;
  virtual std::uint32_t run(const mpic_ctl_sample& s, mpic_ctl_command& out, bool memory) = 0;
  virtual void reset() = 0;
};

/// The ABI config as the controller's Config (a field-by-field copy).
inline control::Config to_config(const mpic_ctl_config& c) {
  return control::config_from_fields(c);
}

template <typename T>
double to_double(T x) {
  if constexpr (std::is_floating_point_v<T>) {
    return static_cast<double>(x);
  } else {
    return std::ldexp(static_cast<double>(x.raw()), -T::kFracBits);
  }
}

template <typename Scalar, int N, int NV>
class ControllerImpl final : public ControllerBase {
  using Ctl = control::Controller<Scalar, N, NV>;

 public:
  std::int32_t configure(const mpic_ctl_config& c) override {
    return static_cast<std::int32_t>(ctl_.configure(to_config(c)));
  }
  std::uint32_t run(const mpic_ctl_sample& s, mpic_ctl_command& out, bool memory) override {
    typename Ctl::Sample in{};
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
    if (!ok) {  // NaN/Inf or out of the input formats' range: nothing is computed
      out.status = control::kStatusBadSample;
      return out.status;
    }
    typename Ctl::Command cmd{};
    if (memory) {
      ctl_.step(in, cmd);
    } else {
      ctl_.evaluate(in, cmd);
    }
    for (int k = 0; k < N; ++k) out.tau_Nm[k] = to_double(cmd.tau_Nm(k));
    out.status = cmd.status;
    out.level_rank[0] = cmd.level_rank[0];
    out.level_rank[1] = cmd.level_rank[1];
    return out.status;
  }
  void reset() override { ctl_.reset(); }

 private:
  Ctl ctl_{};
};

/// A controller of scalar Scalar for (n, nv), or null.
template <typename Scalar>
std::unique_ptr<ControllerBase> make(int n, int nv) {
  std::unique_ptr<ControllerBase> out;
  const auto try_make = [&](auto n_c, auto nv_c) {
    if (n == decltype(n_c)::value && nv == decltype(nv_c)::value)
      out = std::make_unique<ControllerImpl<Scalar, decltype(n_c)::value, decltype(nv_c)::value>>();
  };
  const auto for_nv = [&](auto n_c) {
    try_make(n_c, std::integral_constant<int, 0>{});
    try_make(n_c, std::integral_constant<int, 1>{});
    try_make(n_c, std::integral_constant<int, 2>{});
  };
  for_nv(std::integral_constant<int, 2>{});
  for_nv(std::integral_constant<int, 3>{});
  for_nv(std::integral_constant<int, 4>{});
  for_nv(std::integral_constant<int, 5>{});
  for_nv(std::integral_constant<int, 6>{});
  return out;
}

std::unique_ptr<ControllerBase> make_fixed(int n, int nv);
std::unique_ptr<ControllerBase> make_float(int n, int nv);
std::unique_ptr<ControllerBase> make_double(int n, int nv);

}  // namespace mpic::ctl_abi
