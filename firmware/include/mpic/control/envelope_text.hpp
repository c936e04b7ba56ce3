// An EnvelopeViolation (envelope.hpp) in words, heap-free, for the firmware's configuration ack
// (config_ack_t.detail) on the target and on the host alike, e.g.
//   "link 3: link mass [kg] = 25 is above the envelope's 20"
//   "end-effector axis 2: target inertia M [kg | kg m^2] = 0.001 is below the envelope's 0.01"
//   "end-effector axis 1: target gain M_eff^-1 B_t [1/s] = 1250 is outside its number
//    format's range +-512"                                 (a kRange rejection, on one line)
// The numbers as printf's %.6g (mpic/text/format.hpp). Configuration path, not the step.
#pragma once

#include <cstddef>

#include "mpic/control/envelope.hpp"
#include "mpic/text/format.hpp"

namespace mpic::control {

/// Writes the violation's text into buffer[0..capacity) (NUL-terminated, cut if it does not
/// fit; empty for kNone); returns its length.
inline std::size_t envelope_text(const EnvelopeViolation& v, char* buffer, std::size_t capacity) {
  text::Writer w(buffer, capacity);
  if (v.param == EnvelopeParam::kNone) return 0;
  if (v.joint > 0) {
    w.str("link ").dec(v.joint).str(": ");
  } else if (v.point >= 0) {
    if (v.point == 0) w.str("end-effector");
    else w.str("virtual end-point ").dec(v.point);
    if (v.axis > 0) w.str(" axis ").dec(v.axis);
    if (v.column > 0) w.str(", column ").dec(v.column);
    w.str(": ");
  } else if (v.axis > 0) {
    w.str("row ").dec(v.axis).str(": ");
  }
  w.str(envelope_param_name(v.param));
  if (v.format && v.limit == 0.0) {  // a check without a value (RangeCheck::fail)
    w.str(" is outside its number format");
    return w.size();
  }
  w.str(" = ");
  text::format_g6(w, v.value);
  if (v.format) {
    w.str(" is outside its number format's range +-");
    text::format_g6(w, v.limit);
  } else {
    w.str(v.above ? " is above" : " is below").str(" the envelope's ");
    text::format_g6(w, v.limit);
  }
  return w.size();
}

}  // namespace mpic::control
