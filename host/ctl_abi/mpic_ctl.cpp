// The C ABI of mpic_ctl.h over the controllers of ctl_base.hpp: mpic_ctl_create picks the
// (scalar, N, NV) instantiation through mpic::host::dispatch; the other functions forward to
// the handle's controller.
#include "mpic_ctl.h"

#include <algorithm>
#include <cstring>
#include <new>
#include <string>

#include "ctl_base.hpp"
#include "mpic/control/config.hpp"
#include "mpic/control/controller.hpp"

struct mpic_ctl {
  std::unique_ptr<mpic::ctl_abi::ControllerBase> impl;
};

extern "C" {

mpic_ctl* mpic_ctl_create(int32_t scalar, int32_t num_joints, int32_t num_virtual) {
  using mpic::host::ScalarKind;
  static_assert(static_cast<int>(ScalarKind::kFixed) == MPIC_CTL_FIXED &&
                static_cast<int>(ScalarKind::kFloat) == MPIC_CTL_FLOAT &&
                static_cast<int>(ScalarKind::kDouble) == MPIC_CTL_DOUBLE);
  if (scalar < MPIC_CTL_FIXED || scalar > MPIC_CTL_DOUBLE) return nullptr;
  using Base = std::unique_ptr<mpic::ctl_abi::ControllerBase>;
  Base impl = mpic::host::dispatch<mpic::ctl_abi::AbiShapes, Base>(
      static_cast<ScalarKind>(scalar), num_joints, num_virtual, [](auto scalar_tag, auto shape) {
        using S = typename decltype(scalar_tag)::type;
        return mpic::ctl_abi::make_controller<S, decltype(shape)::kJoints, decltype(shape)::kVirtual>();
      });
  if (!impl) return nullptr;
  auto* ctl = new (std::nothrow) mpic_ctl;
  if (ctl != nullptr) ctl->impl = std::move(impl);
  return ctl;
}

void mpic_ctl_destroy(mpic_ctl* ctl) { delete ctl; }

int32_t mpic_ctl_configure(mpic_ctl* ctl, const mpic_ctl_config* config) {
  if (ctl == nullptr || config == nullptr) return MPIC_CTL_E_SIZE;
  return ctl->impl->configure(*config);
}

uint32_t mpic_ctl_step(mpic_ctl* ctl, const mpic_ctl_sample* sample, mpic_ctl_command* command) {
  if (ctl == nullptr || sample == nullptr || command == nullptr) return MPIC_CTL_STATUS_NOT_CONFIGURED;
  return ctl->impl->run(*sample, *command, true);
}

uint32_t mpic_ctl_evaluate(mpic_ctl* ctl, const mpic_ctl_sample* sample, mpic_ctl_command* command) {
  if (ctl == nullptr || sample == nullptr || command == nullptr) return MPIC_CTL_STATUS_NOT_CONFIGURED;
  return ctl->impl->run(*sample, *command, false);
}

uint32_t mpic_ctl_evaluate_many(mpic_ctl* ctl, const mpic_ctl_sample* samples,
                                mpic_ctl_command* commands, int32_t count) {
  if (ctl == nullptr || samples == nullptr || commands == nullptr) return MPIC_CTL_STATUS_NOT_CONFIGURED;
  uint32_t all = 0;
  for (int32_t i = 0; i < count; ++i) all |= ctl->impl->run(samples[i], commands[i], false);
  return all;
}

void mpic_ctl_reset(mpic_ctl* ctl) {
  if (ctl != nullptr) ctl->impl->reset();
}

int32_t mpic_ctl_first_saturated_stage(mpic_ctl* ctl, const mpic_ctl_sample* sample,
                                       mpic_ctl_command* command) {
  if (ctl == nullptr || sample == nullptr || command == nullptr) return 0;
  return ctl->impl->first_saturated_stage(*sample, *command);
}

const char* mpic_ctl_stage_name(int32_t stage) {
  using mpic::control::Stage;
  if (stage < 0 || stage > static_cast<int32_t>(Stage::kLimits)) return "unknown";
  return mpic::control::stage_name(static_cast<Stage>(stage));
}

const char* mpic_ctl_error_name(int32_t code) {
  if (code < 0 || code > MPIC_CTL_E_ENVELOPE) return "unknown";
  return mpic::control::config_error_name(static_cast<mpic::control::ConfigError>(code));
}

int32_t mpic_ctl_config_detail(const mpic_ctl* ctl, char* buf, int32_t size) {
  const std::string text = ctl != nullptr ? ctl->impl->config_detail() : std::string();
  if (buf != nullptr && size > 0) {
    const std::size_t n = std::min(text.size(), static_cast<std::size_t>(size - 1));
    std::memcpy(buf, text.data(), n);
    buf[n] = '\0';
  }
  return static_cast<int32_t>(text.size());
}

}  // extern "C"
