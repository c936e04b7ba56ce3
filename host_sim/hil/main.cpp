// mpic_hil: the plant simulator and the firmware's host process in ONE process, on one
// lcm::LCM over memq:// (no network at all), lockstep only. The launcher uses it where no
// private network namespace can be made (not root); otherwise it runs mpic_plant and
// mpic_firmware_node as two processes over UDP multicast inside a namespace (tools/mpic_ref/hil.py).
//
//   mpic_hil SPEC.json --joints N --virtual NV [--scalar fixed|float|double]
//            [--csv PATH] [--log PATH] [--summary PATH]
//
// Exit codes: the plant's (plant_node.hpp's ExitCode: 2 also for a bad command line).
//
// Single-threaded: PlantNode::run() publishes a state and calls lcm.handleTimeout(); memq://
// delivers it to FirmwareNode's handler in that call, which ticks the control loop and
// publishes the command, delivered to the plant by its next handleTimeout().
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "command_line.hpp"
#include "firmware_node.hpp"
#include "mpic/cli/args.hpp"
#include "plant_node.hpp"
#include "run_options.hpp"
#include "run_spec.hpp"

namespace {

constexpr const char* kUsage =
    "usage: mpic_hil SPEC.json --joints N --virtual NV [--scalar fixed|float|double]\n"
    "                [--csv PATH] [--log PATH] [--summary PATH]\n"
    "  the plant (SPEC.json: host_sim/README.md) and the firmware node in one process on\n"
    "  memq://, lockstep\n";

int usage(const std::string& why) {
  mpic::cli::print_error("mpic_hil", why, kUsage);
  return mpic::plant::kExitSpec;
}

/// An integer option as mpic_hil has always read it: the whole text one base-10 integer,
/// its range checked where the firmware node is made.
mpic::cli::ArgParser::Take integer_value(const std::string& flag, int* dst) {
  return [flag, dst](const std::string& text) {
    char* end = nullptr;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0') return flag + ": not an integer: " + text;
    *dst = static_cast<int>(v);
    return std::string();
  };
}

}  // namespace

int main(int argc, char** argv) {
  using namespace mpic;
  plant::RunFiles files;
  hil::FirmwareNodeOptions fw;
  cli::ArgParser args;
  args.help({"-h", "--help"})
      .value("--joints", integer_value("--joints", &fw.joints))
      .value("--virtual", integer_value("--virtual", &fw.virtual_points))
      .value("--scalar",
             [&fw](const std::string& s) {
               for (const auto& w : hil::scalar_words()) {
                 if (w.first == s) {
                   fw.scalar = w.second;
                   return std::string();
                 }
               }
               return "--scalar must be fixed, float or double, got " + s;
             });
  plant::add_run_options(args, files)
      .unknown([](const std::string& a, bool) { return "unknown option " + a; });
  switch (args.parse(argc, argv)) {
    case cli::Parse::kHelp: std::fputs(kUsage, stdout); return 0;
    case cli::Parse::kError: return usage(args.error());
    case cli::Parse::kOk: break;
  }
  if (files.spec_path.empty()) return usage("no spec file");
  if (!args.given("--joints") || !args.given("--virtual")) return usage("--joints and --virtual are required");

  try {
    plant::RunSpec spec = plant::load_run_spec(files.spec_path);
    if (spec.mode != plant::Mode::kLockstep)
      throw plant::SpecError("spec.mode: the one-process run is lockstep only (real time needs "
                             "two processes in a network namespace)");
    spec.lcm_url = "memq://";  // in-process: nothing reaches any network
    plant::apply_run_files(files, spec);
    fw.mode = hil::NodeMode::kLockstep;
    fw.rate_hz = spec.rate_hz;
    lcm::LCM lcm(spec.lcm_url);
    if (!lcm.good()) {
      std::fprintf(stderr, "mpic_hil: cannot open LCM on memq://\n");
      return plant::kExitError;
    }
    hil::FirmwareNode firmware(lcm, fw);  // subscribes first: it must see the configuration
    plant::PlantNode node(lcm, spec);
    const int rc = node.run();
    firmware.publish_final_telemetry();
    lcm.handleTimeout(0);  // deliver it to the plant's log
    const plant::RunStats& s = node.stats();
    std::printf("mpic_hil: one process on memq://, lockstep, %lld states in %.3f s (%.0f steps/s), "
                "command latency p50 %lld ns, p99 %lld ns, max %lld ns, exit %d\n",
                static_cast<long long>(s.steps), s.wall_s, s.steps_per_s,
                static_cast<long long>(s.latency_p50_ns), static_cast<long long>(s.latency_p99_ns),
                static_cast<long long>(s.latency_max_ns), rc);
    if (!files.summary.empty() && !node.write_summary(files.summary, rc)) {
      std::fprintf(stderr, "mpic_hil: cannot write %s\n", files.summary.c_str());
      return rc == plant::kExitOk ? plant::kExitError : rc;
    }
    return rc;
  } catch (const plant::SpecError& e) {
    std::fprintf(stderr, "mpic_hil: %s\n", e.what());
    return plant::kExitSpec;
  } catch (const std::invalid_argument& e) {
    return usage(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpic_hil: %s\n", e.what());
    return plant::kExitError;
  }
}
