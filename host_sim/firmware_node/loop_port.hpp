// The control loop (firmware/include/mpic/loop/control_loop.hpp) behind one run-time
// interface, so that the firmware node picks (scalar, N, NV) from its command line:
// LoopPort, the shapes built per scalar (NodeShapes), and make_loop_port(), which picks the
// instantiation through mpic::host::dispatch (host/shapes/mpic/host/shapes.hpp). The
// instantiations are explicit, one translation unit per fixed-point joint count and one per
// floating-point scalar (loop_port_*.cpp, with loop_port_impl.hpp), to compile in parallel.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>

#include "mpic/host/shapes.hpp"
#include "mpic/loop/control_loop.hpp"
#include "mpic/loop/wire.hpp"

namespace mpic::hil {

/// A clock for the compute time of a tick [ns]. The node's is steady_clock_ns; tests give
/// their own.
using NsClock = std::function<std::int64_t()>;

/// std::chrono::steady_clock's time since its epoch [ns].
std::int64_t steady_clock_ns();

/// A tick's command as doubles (torque_command_t's fields).
struct PortCommand {
  std::int64_t state_seq;
  double tau_Nm[loop::kMaxJoints];
  std::uint32_t status;
  std::uint32_t faults;
  std::int64_t compute_ns;  ///< the port's clock around conversion + validate + step + limits
};

class LoopPort {
 public:
  virtual ~LoopPort() = default;
  virtual loop::ConfigAck configure(const loop::ConfigRequest& r) = 0;
  virtual void request_mode(const loop::ModeRequest& m) = 0;
  /// One tick; fresh may be null. out is filled (zero torque if the outcome is kNone), its
  /// compute_ns also fed to the loop's window (ControlLoop::note_compute_ns).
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

/// The loops built per scalar: every shape, N 2..6 x NV 0..2, for Fixed<25> (the firmware's
/// build), float and double alike, so that a user compares the builds on their own arm.
template <host::ScalarKind K>
struct NodeShapes {
  using type = host::AllShapes;
};

/// NodeShapes in words, for the error of a shape that is not built.
inline constexpr const char* kNodeShapesText = "every scalar: 2..6 joints x 0..2 virtual end-points";

/// A new loop of (Scalar, N, NV) (defined in loop_port_impl.hpp, instantiated in
/// loop_port_*.cpp).
template <typename Scalar, int N, int NV>
std::unique_ptr<LoopPort> make_loop_port(loop::LoopOptions o, NsClock clock);

/// The loop of scalar for (n, nv), or null if NodeShapes does not hold that shape.
std::unique_ptr<LoopPort> make_loop_port(host::ScalarKind scalar, int n, int nv, loop::LoopOptions o,
                                         NsClock clock);

}  // namespace mpic::hil
