// Cross-build check of the receive -> tick -> send path in the firmware's fixed-point build:
// the serial link's layers (mpic/link/: a byte into the frame decoder, the LCM datagram, a
// frame out), the binary64 <-> Q conversions of the message boundary (mpic/fixed/binary64.hpp)
// and the control loop's tick (mpic/loop/control_loop.hpp; not configure(), whose double
// configuration path uses soft-float helpers by design), for the scenarios' shapes.
// check_soft_float.cmake fails the build if its object needs any soft-float helper of libgcc.
#include "mpic/fixed/binary64.hpp"
#include "mpic/link/frame.hpp"
#include "mpic/link/lcm_packet.hpp"
#include "mpic/loop/control_loop.hpp"
#include "mpic/loop/wire.hpp"

namespace mpic::loop::check {

using Loop61 = ControlLoop<fx::Fixed<25>, 6, 1>;
using Loop31 = ControlLoop<fx::Fixed<25>, 3, 1>;

Outcome tick_6_1(Loop61& l, std::int64_t now_us, const Loop61::Sample* s, Loop61::Command& out) {
  return l.tick(now_us, s, out);
}

Outcome tick_3_1(Loop31& l, std::int64_t now_us, const Loop31::Sample* s, Loop31::Command& out) {
  return l.tick(now_us, s, out);
}

/// The link's largest packet in this check [bytes] (the image chooses its own).
constexpr std::size_t kCheckPacketBytes = 1024;

link::FrameEvent receive_byte(link::FrameDecoder<kCheckPacketBytes>& d, std::uint8_t byte) { return d.push(byte); }

link::LcmPacketStatus decode_packet(const std::uint8_t* p, std::size_t n, link::LcmPacketView& v) {
  return link::decode_lcm_packet(p, n, v);
}

fx::Binary64Value angle_from_wire(std::uint64_t bits) { return fx::from_binary64(bits, 25); }

void sample_from_wire(const WireSample& w, RawSample<fx::Fixed<25>>& out) { to_raw_sample(w, out); }

double torque_as_double(control::Torque<fx::Fixed<25>> tau) { return to_double(tau); }

std::uint64_t torque_to_wire(std::int32_t raw) { return fx::to_binary64(raw, 16); }

std::size_t send_frame(const std::uint8_t* payload, std::size_t n, std::uint8_t* packet, std::uint8_t* out,
                       std::size_t cap) {
  const std::size_t m = link::encode_lcm_packet(1, "MPIC_COMMAND", payload, n, packet, kCheckPacketBytes);
  return link::encode_frame<kCheckPacketBytes>(packet, m, out, cap);
}

}  // namespace mpic::loop::check
