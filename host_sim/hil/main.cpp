// mpic_hil: the plant simulator and the firmware's host process in ONE process, on one
// lcm::LCM over memq:// (no network at all), lockstep only. The launcher uses it where no
// private network namespace can be made (not root); otherwise it runs mpic_plant and
// mpic_firmware_node as two processes over UDP multicast inside a namespace (tools/mpic_ref/hil.py).
//
//   mpic_hil SPEC.json --joints N --virtual NV [--scalar fixed|float|double]
//            [--csv PATH] [--log PATH] [--summary PATH] [--faults FAULTS.json [--fault-report PATH]]
//
// With --faults the plant and the node each get their own memq:// LCM and a FaultLink
// (fault_link.hpp) forwards between them with the spec's seeded faults; the plant then runs its
// simulated periods (spec.mode "simulated", set here), the node stays lockstep.
//
// Exit codes: the plant's (plant_node.hpp's ExitCode: 2 also for a bad command line).
//
// Single-threaded: PlantNode::run() publishes a state and calls lcm.handleTimeout(); memq://
// delivers it to FirmwareNode's handler in that call, which ticks the control loop and
// publishes the command, delivered to the plant by its next handleTimeout().
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <vector>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "command_line.hpp"
#include "fault_link.hpp"
#include "mpic/controller_config_t.hpp"
#include "firmware_node.hpp"
#include "mpic/cli/args.hpp"
#include "plant_node.hpp"
#include "run_options.hpp"
#include "run_spec.hpp"

namespace {

constexpr const char* kUsage =
    "usage: mpic_hil SPEC.json --joints N --virtual NV [--scalar fixed|float|double]\n"
    "                [--csv PATH] [--log PATH] [--summary PATH]\n"
    "                [--faults FAULTS.json [--fault-report PATH]]\n"
    "  the plant (SPEC.json: host_sim/README.md) and the firmware node in one process on\n"
    "  memq://, lockstep (or the plant's simulated periods); --faults: a seeded fault link\n"
    "  between them (docs/timing.md), its counters written to --fault-report\n";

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
  std::string faults_path, fault_report;
  cli::ArgParser args;
  args.help({"-h", "--help"})
      .text("--faults", &faults_path)
      .text("--fault-report", &fault_report)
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
    if (spec.mode == plant::Mode::kRealtime)
      throw plant::SpecError("spec.mode: the one-process run is lockstep or simulated (real time needs "
                             "two processes in a network namespace)");
    if (!fault_report.empty() && faults_path.empty()) return usage("--fault-report needs --faults");
    spec.lcm_url = "memq://";  // in-process: nothing reaches any network
    plant::apply_run_files(files, spec);
    fw.mode = hil::NodeMode::kLockstep;
    fw.rate_hz = spec.rate_hz;
    int rc = plant::kExitOk;
    // The LCMs outlive everything subscribed to them (the plant node below among them).
    std::unique_ptr<lcm::LCM> lcm_a, lcm_b;
    std::unique_ptr<plant::PlantNode> node;
    if (faults_path.empty()) {
      lcm_a = std::make_unique<lcm::LCM>(spec.lcm_url);
      lcm::LCM& lcm = *lcm_a;
      if (!lcm.good()) {
        std::fprintf(stderr, "mpic_hil: cannot open LCM on memq://\n");
        return plant::kExitError;
      }
      hil::FirmwareNode firmware(lcm, fw);  // subscribes first: it must see the configuration
      node = std::make_unique<plant::PlantNode>(lcm, spec);
      rc = node->run();
      firmware.publish_final_telemetry();
      lcm.handleTimeout(0);  // deliver it to the plant's log
    } else {
      const hil::FaultSpec faults = hil::load_fault_spec(faults_path);
      spec.mode = plant::Mode::kSimulated;
      lcm_a = std::make_unique<lcm::LCM>(spec.lcm_url);
      lcm_b = std::make_unique<lcm::LCM>(spec.lcm_url);
      lcm::LCM& plant_lcm = *lcm_a;
      lcm::LCM& firmware_lcm = *lcm_b;
      if (!plant_lcm.good() || !firmware_lcm.good()) {
        std::fprintf(stderr, "mpic_hil: cannot open LCM on memq://\n");
        return plant::kExitError;
      }
      std::unique_ptr<hil::FirmwareNode> firmware = std::make_unique<hil::FirmwareNode>(firmware_lcm, fw);
      // The configured torque limit, to check what the firmware publishes against.
      std::vector<double> tau_max;
      if (!spec.config_path.empty()) {
        std::ifstream in(spec.config_path, std::ios::binary);
        const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        mpic::controller_config_t c{};
        if (c.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()))
          tau_max.assign(c.tau_max_Nm, c.tau_max_Nm + c.num_joints);
      }
      hil::FaultLink link(
          plant_lcm, firmware_lcm, faults,
          [&](bool up) {
            if (!up) {
              firmware.reset();
            } else {
              firmware = std::make_unique<hil::FirmwareNode>(firmware_lcm, fw);
            }
          },
          tau_max);
      node = std::make_unique<plant::PlantNode>(plant_lcm, spec);
      node->set_arrival_fraction([&link] { return link.arrival_fraction(); });
      rc = node->run();
      if (firmware) firmware->publish_final_telemetry();
      for (int i = 0; i < 1000 && firmware_lcm.handleTimeout(0) > 0; ++i) {
      }
      plant_lcm.handleTimeout(0);  // the last telemetry into the plant's log
      const hil::FaultCounters& fc = link.counters();
      std::printf("mpic_hil: fault link: %lld periods, states lost %lld, duplicated %lld, corrupted %lld, "
                  "reordered %lld, delayed %lld; commands lost %lld, duplicated %lld, corrupted %lld, "
                  "reordered %lld, delayed %lld; junk %lld; node stops %lld, starts %lld; firmware max "
                  "|tau| %.3f N m, %lld non-finite, %lld beyond the limit\n",
                  static_cast<long long>(fc.periods), static_cast<long long>(fc.states.lost),
                  static_cast<long long>(fc.states.duplicated), static_cast<long long>(fc.states.corrupted),
                  static_cast<long long>(fc.states.reordered), static_cast<long long>(fc.states.delayed),
                  static_cast<long long>(fc.commands.lost), static_cast<long long>(fc.commands.duplicated),
                  static_cast<long long>(fc.commands.corrupted), static_cast<long long>(fc.commands.reordered),
                  static_cast<long long>(fc.commands.delayed), static_cast<long long>(fc.junk_sent),
                  static_cast<long long>(fc.node_stops), static_cast<long long>(fc.node_starts),
                  fc.max_abs_tau_Nm, static_cast<long long>(fc.commands_not_finite),
                  static_cast<long long>(fc.commands_beyond_limit));
      if (!fault_report.empty() && !link.write_report(fault_report)) {
        std::fprintf(stderr, "mpic_hil: cannot write %s\n", fault_report.c_str());
        return plant::kExitError;
      }
    }
    const plant::RunStats& s = node->stats();
    std::printf("mpic_hil: one process on memq://, %s, %lld states in %.3f s (%.0f steps/s), "
                "command latency p50 %lld ns, p99 %lld ns, max %lld ns, exit %d\n",
                plant::mode_name(spec.mode), static_cast<long long>(s.steps), s.wall_s, s.steps_per_s,
                static_cast<long long>(s.latency_p50_ns), static_cast<long long>(s.latency_p99_ns),
                static_cast<long long>(s.latency_max_ns), rc);
    if (!files.summary.empty() && !node->write_summary(files.summary, rc)) {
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
