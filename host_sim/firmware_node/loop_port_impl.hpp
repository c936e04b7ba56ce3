// The control loop of one (Scalar, N, NV) behind LoopPort (loop_port.hpp): the wire sample
// converted to the loop's RawSample, the tick timed on the port's clock, the command
// converted back to doubles. Included only by the translation units that instantiate
// make_loop_port (loop_port_*.cpp: MPIC_HIL_INSTANTIATE_LOOP_PORT below).
#pragma once

#include <memory>
#include <utility>

#include "loop_port.hpp"

namespace mpic::hil {

template <typename Scalar, int N, int NV>
class LoopPortImpl final : public LoopPort {
  using Loop = loop::ControlLoop<Scalar, N, NV>;

 public:
  LoopPortImpl(loop::LoopOptions o, NsClock clock) : loop_(o), clock_(std::move(clock)) {}
  loop::ConfigAck configure(const loop::ConfigRequest& r) override { return loop_.configure(r); }
  void request_mode(const loop::ModeRequest& m) override { loop_.request_mode(m); }
  loop::Outcome tick(std::int64_t now_us, const loop::WireSample* fresh, PortCommand& out) override {
    const std::int64_t t0 = clock_();
    const typename Loop::Sample* s = nullptr;
    if (fresh != nullptr) {
      loop::to_raw_sample(*fresh, sample_);
      s = &sample_;
    }
    const loop::Outcome o = loop_.tick(now_us, s, cmd_);
    const std::int64_t t1 = clock_();
    out = PortCommand{};
    out.state_seq = cmd_.state_seq;
    for (int k = 0; k < N; ++k) out.tau_Nm[k] = loop::to_double(cmd_.tau_Nm(k));
    out.status = cmd_.status;
    out.faults = cmd_.faults;
    out.compute_ns = t1 - t0;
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
  NsClock clock_;
  typename Loop::Sample sample_{};
  typename Loop::Command cmd_{};
};

template <typename Scalar, int N, int NV>
std::unique_ptr<LoopPort> make_loop_port(loop::LoopOptions o, NsClock clock) {
  return std::make_unique<LoopPortImpl<Scalar, N, NV>>(o, std::move(clock));
}

}  // namespace mpic::hil

/// The explicit instantiation of make_loop_port for (Scalar, N, NV) (at namespace scope).
#define MPIC_HIL_INSTANTIATE_LOOP_PORT(Scalar, N, NV) \
  template std::unique_ptr<mpic::hil::LoopPort> mpic::hil::make_loop_port<Scalar, N, NV>(mpic::loop::LoopOptions, mpic::hil::NsClock)
