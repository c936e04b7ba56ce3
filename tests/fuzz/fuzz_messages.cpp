// libFuzzer target: the image's message decoders (lcm-gen's C, generated at build time) and
// what the image does with what they accept, in the fixed-point build the image runs. The first
// byte picks the message, the rest is its payload:
//   0  joint_state_t       -> loop::wire_from_fields, loop::to_raw_sample, a lockstep tick
//   1  controller_config_t -> loop::request_from_fields, ControlLoop::configure of the loop of
//                             its shape (2, 0), (3, 1), (6, 1) or (6, 2); accepted: a tick
//                             with a state inside the loop's limits, which brings it into force
//                             and runs the control step on the fuzzed parameters
//   2  mode_command_t      -> loop::mode_from_fields, ControlLoop::request_mode, a tick
// ASan and UBSan catch any fault; a command is checked finite and within the loop's torque
// word (the image then sends its doubles).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "mpic/loop/control_loop.hpp"
#include "mpic/loop/message_fields.hpp"
#include "mpic/loop/wire.hpp"

#include "mpic_controller_config_t.h"
#include "mpic_joint_state_t.h"
#include "mpic_mode_command_t.h"

namespace {

using Scalar = mpic::fx::Fixed<25>;  // the image's build

void check(bool ok) {
  if (!ok) std::abort();
}

mpic::loop::LoopOptions lockstep() {
  mpic::loop::LoopOptions o{};
  o.check_deadlines = false;
  o.sample_clock = true;
  return o;
}

template <int N, int NV>
struct Shape {
  using Loop = mpic::loop::ControlLoop<Scalar, N, NV>;
  static Loop& loop() {
    static Loop l{lockstep()};
    return l;
  }
  static void tick(const mpic::loop::WireSample& w) {
    static typename Loop::Sample sample;
    static typename Loop::Command cmd;
    mpic::loop::to_raw_sample(w, sample);
    if (loop().tick(w.utime_us, &sample, cmd) == mpic::loop::Outcome::kNone) return;
    for (int k = 0; k < N; ++k) check(std::isfinite(mpic::loop::to_double(cmd.tau_Nm(k))));
  }
  /// A state inside the loop's limits, later than every earlier one.
  static void benign_tick() {
    static std::int64_t seq = 0;
    ++seq;
    mpic::loop::WireSample w{};
    w.seq = seq;
    w.utime_us = seq * 1000;
    w.num_joints = N;
    w.num_virtual = NV;
    for (int k = 0; k < N; ++k) w.q_rad[k] = 0.4;
    tick(w);
  }
  static void configure(const mpic_controller_config_t& m) {
    const mpic::loop::ConfigAck a = loop().configure(mpic::loop::request_from_fields(m));
    if (a.accepted) benign_tick();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t* p = data + 1;
  const int len = static_cast<int>(size - 1);
  switch (data[0] % 3) {
    case 0: {
      static mpic_joint_state_t m;
      if (mpic_joint_state_t_decode(p, 0, len, &m) != len) return 0;
      const mpic::loop::WireSample w = mpic::loop::wire_from_fields(m);
      Shape<6, 1>::tick(w);
      Shape<3, 1>::tick(w);
      return 0;
    }
    case 1: {
      static mpic_controller_config_t m;
      if (mpic_controller_config_t_decode(p, 0, len, &m) != len) return 0;
      if (m.num_joints == 2 && m.num_virtual == 0) Shape<2, 0>::configure(m);
      else if (m.num_joints == 3) Shape<3, 1>::configure(m);
      else if (m.num_virtual == 2) Shape<6, 2>::configure(m);
      else Shape<6, 1>::configure(m);
      return 0;
    }
    default: {
      static mpic_mode_command_t m;
      if (mpic_mode_command_t_decode(p, 0, len, &m) != len) return 0;
      Shape<6, 1>::loop().request_mode(mpic::loop::mode_from_fields(m));
      Shape<6, 1>::benign_tick();
      return 0;
    }
  }
}
