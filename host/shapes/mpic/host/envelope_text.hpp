// An EnvelopeViolation in words (control::envelope_text, the firmware's own text) as a
// std::string, for the host adapters' messages (the C ABI's mpic_ctl_config_detail,
// config_ack_t.detail), e.g. "link 3: link mass [kg] = 25 is above the envelope's 20".
#pragma once

#include <string>

#include "mpic/control/envelope_text.hpp"

namespace mpic::host {

inline std::string envelope_text(const control::EnvelopeViolation& v) {
  constexpr std::size_t kMaxBytes = 256;  // the longest text is under 200 characters
  char buf[kMaxBytes];
  control::envelope_text(v, buf, sizeof buf);
  return buf;
}

}  // namespace mpic::host
