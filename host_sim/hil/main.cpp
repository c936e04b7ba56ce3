// mpic_hil: the plant simulator and the firmware's host process in ONE process, on one
// lcm::LCM over memq:// (no network at all), lockstep only. The launcher uses it where no
// private network namespace can be made (not root); otherwise it runs mpic_plant and
// mpic_firmware_node as two processes over UDP multicast inside a namespace (tools/mpic_ref/hil.py).
//
//   mpic_hil SPEC.json --joints N --virtual NV [--scalar fixed|float|double]
//            [--csv PATH] [--log PATH] [--summary PATH]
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

#include "firmware_node.hpp"
#include "plant_node.hpp"
#include "run_spec.hpp"

namespace {

constexpr const char* kUsage =
    "usage: mpic_hil SPEC.json --joints N --virtual NV [--scalar fixed|float|double]\n"
    "                [--csv PATH] [--log PATH] [--summary PATH]\n"
    "  the plant (SPEC.json: host_sim/README.md) and the firmware node in one process on\n"
    "  memq://, lockstep\n";

int usage(const std::string& why) {
  std::fprintf(stderr, "mpic_hil: %s\n%s", why.c_str(), kUsage);
  return mpic::plant::kExitSpec;
}

int parse_int(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0') throw std::invalid_argument(flag + ": not an integer: " + text);
  return static_cast<int>(v);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace mpic;
  std::string spec_path, csv, log, summary;
  hil::FirmwareNodeOptions fw;
  bool have_joints = false, have_virtual = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      const auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "-h" || a == "--help") {
        std::fputs(kUsage, stdout);
        return 0;
      } else if (a == "--joints") {
        fw.joints = parse_int(a, value());
        have_joints = true;
      } else if (a == "--virtual") {
        fw.virtual_points = parse_int(a, value());
        have_virtual = true;
      } else if (a == "--scalar") {
        const std::string s = value();
        if (s == "fixed") fw.scalar = hil::NodeScalar::kFixed;
        else if (s == "float") fw.scalar = hil::NodeScalar::kFloat;
        else if (s == "double") fw.scalar = hil::NodeScalar::kDouble;
        else throw std::invalid_argument("--scalar must be fixed, float or double, got " + s);
      } else if (a == "--csv") {
        csv = value();
      } else if (a == "--log") {
        log = value();
      } else if (a == "--summary") {
        summary = value();
      } else if (!a.empty() && a[0] == '-') {
        throw std::invalid_argument("unknown option " + a);
      } else if (spec_path.empty()) {
        spec_path = a;
      } else {
        throw std::invalid_argument("more than one spec file");
      }
    }
    if (spec_path.empty()) throw std::invalid_argument("no spec file");
    if (!have_joints || !have_virtual) throw std::invalid_argument("--joints and --virtual are required");
  } catch (const std::invalid_argument& e) {
    return usage(e.what());
  }

  try {
    plant::RunSpec spec = plant::load_run_spec(spec_path);
    if (spec.mode != plant::Mode::kLockstep)
      throw plant::SpecError("spec.mode: the one-process run is lockstep only (real time needs "
                             "two processes in a network namespace)");
    spec.lcm_url = "memq://";  // in-process: nothing reaches any network
    if (!csv.empty()) spec.csv_path = csv;
    if (!log.empty()) spec.log_path = log;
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
    if (!summary.empty() && !node.write_summary(summary, rc)) {
      std::fprintf(stderr, "mpic_hil: cannot write %s\n", summary.c_str());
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
