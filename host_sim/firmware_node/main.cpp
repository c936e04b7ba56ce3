// mpic_firmware_node: the firmware's control loop as a host process on LCM (firmware_node.hpp,
// docs/hil.md): the command line (command_line.hpp), the real-time settings asked for
// (mpic/host/realtime.hpp), then the node's lockstep, realtime or triggered process loop. Exits on SIGINT/SIGTERM or after --max-idle-s without a message, publishing a
// final telemetry_t. Exit codes: 0 done, 1 LCM could not be opened, 2 a bad command line or a
// shape that is not built.
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "command_line.hpp"
#include "firmware_node.hpp"
#include "mpic/cli/args.hpp"
#include "mpic/host/realtime.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }
constexpr int kExitUsage = 2;
}  // namespace

int main(int argc, char** argv) {
  mpic::hil::NodeCommandLine cl;
  std::string error;
  if (!mpic::hil::parse_command_line(argc, argv, cl, error)) {
    mpic::cli::print_error("mpic_firmware_node", error, mpic::hil::usage_text());
    return kExitUsage;
  }
  if (cl.help) {
    std::fputs(mpic::hil::usage_text(), stdout);
    return 0;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (cl.realtime.fifo_priority > 0 || !cl.realtime.cpus.empty()) {
    // Before LCM exists: its receive thread inherits the scheduler and the affinity (both
    // are per thread).
    const mpic::host::RealtimeReport rt = mpic::host::apply_realtime(cl.realtime);
    std::fprintf(stderr, "mpic_firmware_node: real time: %s\n", rt.applied.c_str());
    if (!rt.all_applied) std::fprintf(stderr, "mpic_firmware_node: not applied: %s\n", rt.refused.c_str());
  }
  lcm::LCM lcm(cl.lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "mpic_firmware_node: cannot open LCM at '%s'\n", cl.lcm_url.c_str());
    return 1;
  }
  try {
    mpic::hil::FirmwareNode node(lcm, cl.options);
    if (cl.options.mode == mpic::hil::NodeMode::kRealtime) {
      node.run_realtime(&g_stop, cl.max_idle_s);
    } else if (cl.options.mode == mpic::hil::NodeMode::kTriggered) {
      node.run_triggered(&g_stop, cl.max_idle_s);
    } else {
      node.run_lockstep(&g_stop, cl.max_idle_s, cl.spin);
    }
    const auto& c = node.counters();
    std::fprintf(stderr,
                 "mpic_firmware_node: %lld states, %lld commands, %lld configurations, %lld telemetry\n",
                 static_cast<long long>(c.states_received), static_cast<long long>(c.commands_published),
                 static_cast<long long>(c.configs_received), static_cast<long long>(c.telemetry_published));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpic_firmware_node: %s\n", e.what());
    return kExitUsage;
  }
  return 0;
}
