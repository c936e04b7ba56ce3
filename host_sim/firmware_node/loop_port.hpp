// The control loop (firmware/include/mpic/loop/control_loop.hpp) behind one run-time
// interface, so that the host process picks (scalar, N, NV) from its command line: one
// template over the compile-time instantiations, each scalar / joint count in its own
// translation unit (loop_port_*.cpp) to keep compile times parallel (as host/ctl_abi).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>

#include "mpic/loop/control_loop.hpp"
#include "mpic/loop/wire.hpp"

namespace mpic::hil {

/// A tick's command as doubles (torque_command_t's fields).
struct PortCommand {
  std::int64_t state_seq;
  double tau_Nm[loop::kMaxJoints];
  std::uint32_t status;
  std::uint32_t faults;
  std::int64_t compute_ns;  ///< host steady_clock around conversion + validate + step + limits
};

class LoopPort {
 public:
  virtual ~LoopPort() = default;
  virtual loop::ConfigAck configure(const loop::ConfigRequest& r) = 0;
  virtual void request_mode(const loop::ModeRequest& m) = 0;
  /// One tick; fresh may be null. out is filled (zero torque if the outcome is kNone).
  virtual loop::Outcome tick(std::int64_t now_us, const loop::WireSample* fresh, PortCommand& out) = 0;
  virtual void count_decode_failure() = 0;
  virtual const loop::LoopCounters& counters() const = 0;
  virtual loop::WindowStats take_window() = 0;
  virtual loop::Mode mode() const = 0;
  virtual std::uint32_t faults() const = 0;
  virtual std::int64_t config_seq() const = 0;
  /// The loop's clock at the last tick [us] (ControlLoop::clock_us).
  virtual std::int64_t clock_us() const = 0;
};

template <typename Scalar, int N, int NV>
class LoopPortImpl final : public LoopPort {
  using Loop = loop::ControlLoop<Scalar, N, NV>;

 public:
  explicit LoopPortImpl(loop::LoopOptions o) : loop_(o) {}
  loop::ConfigAck configure(const loop::ConfigRequest& r) override { return loop_.configure(r); }
  void request_mode(const loop::ModeRequest& m) override { loop_.request_mode(m); }
  loop::Outcome tick(std::int64_t now_us, const loop::WireSample* fresh, PortCommand& out) override {
    const auto t0 = std::chrono::steady_clock::now();
    const typename Loop::Sample* s = nullptr;
    if (fresh != nullptr) {
      loop::to_raw_sample(*fresh, sample_);
      s = &sample_;
    }
    const loop::Outcome o = loop_.tick(now_us, s, cmd_);
    const auto t1 = std::chrono::steady_clock::now();
    out = PortCommand{};
    out.state_seq = cmd_.state_seq;
    for (int k = 0; k < N; ++k) out.tau_Nm[k] = loop::to_double(cmd_.tau_Nm(k));
    out.status = cmd_.status;
    out.faults = cmd_.faults;
    out.compute_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
    loop_.note_compute_ns(out.compute_ns);
    return o;
  }
  void count_decode_failure() override { loop_.count_decode_failure(); }
  const loop::LoopCounters& counters() const override { return loop_.counters(); }
  loop::WindowStats take_window() override { return loop_.take_window(); }
  loop::Mode mode() const override { return loop_.mode(); }
  std::uint32_t faults() const override { return loop_.faults(); }
  std::int64_t config_seq() const override { return loop_.config_seq(); }
  std::int64_t clock_us() const override { return loop_.clock_us(); }

 private:
  Loop loop_;
  typename Loop::Sample sample_{};
  typename Loop::Command cmd_{};
};

/// The loop for (n, nv) of each scalar, or null if that shape is not compiled in.
/// Fixed<25> (the firmware's build): n 2..6 x nv 0..2. float and double: the scenarios'
/// shapes (3, 1) and (6, 1), (build time: each instantiation costs ~25 s of compiler).
std::unique_ptr<LoopPort> make_fixed_loop(int n, int nv, loop::LoopOptions o);
std::unique_ptr<LoopPort> make_float_loop(int n, int nv, loop::LoopOptions o);
std::unique_ptr<LoopPort> make_double_loop(int n, int nv, loop::LoopOptions o);

/// The instantiations for joint count N of one scalar, nv 0..2 (used by loop_port_*.cpp).
template <typename Scalar, int N>
std::unique_ptr<LoopPort> make_for_joints(int nv, loop::LoopOptions o) {
  if (nv == 0) return std::make_unique<LoopPortImpl<Scalar, N, 0>>(o);
  if (nv == 1) return std::make_unique<LoopPortImpl<Scalar, N, 1>>(o);
  if (nv == 2) return std::make_unique<LoopPortImpl<Scalar, N, 2>>(o);
  return nullptr;
}

std::unique_ptr<LoopPort> make_fixed_loop_n2(int nv, loop::LoopOptions o);
std::unique_ptr<LoopPort> make_fixed_loop_n3(int nv, loop::LoopOptions o);
std::unique_ptr<LoopPort> make_fixed_loop_n4(int nv, loop::LoopOptions o);
std::unique_ptr<LoopPort> make_fixed_loop_n5(int nv, loop::LoopOptions o);
std::unique_ptr<LoopPort> make_fixed_loop_n6(int nv, loop::LoopOptions o);

}  // namespace mpic::hil
