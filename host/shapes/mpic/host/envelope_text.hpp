// An EnvelopeViolation (firmware/include/mpic/control/envelope.hpp) in words, for the host
// adapters' messages (the C ABI's mpic_ctl_config_detail, config_ack_t.detail), e.g.
//   "link 3: link mass [kg] = 25 is above the envelope's 20"
//   "end-effector axis 2: target inertia M [kg | kg m^2] = 0.001 is below the envelope's 0.01"
#pragma once

#include <cstdio>
#include <string>

#include "mpic/control/envelope.hpp"

namespace mpic::host {

inline std::string envelope_text(const control::EnvelopeViolation& v) {
  if (v.param == control::EnvelopeParam::kNone) return "";
  std::string where;
  if (v.joint > 0) {
    where = "link " + std::to_string(v.joint) + ": ";
  } else if (v.point == 0) {
    where = "end-effector axis " + std::to_string(v.axis) + ": ";
  } else if (v.point > 0) {
    where = "virtual end-point " + std::to_string(v.point) + " axis " + std::to_string(v.axis) + ": ";
  } else if (v.axis > 0) {
    where = "row " + std::to_string(v.axis) + ": ";
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s = %.6g is %s the envelope's %.6g", control::envelope_param_name(v.param),
                v.value, v.above ? "above" : "below", v.limit);
  return where + buf;
}

}  // namespace mpic::host
