// mpic_firmware_node's command line (command_line.hpp) on the host programs' parser
// (host/cli/mpic/cli/args.hpp).
#include "command_line.hpp"

#include "mpic/cli/args.hpp"
#include "mpic/loop/control_loop.hpp"
#include "mpic/model/planar_kinematics.hpp"

namespace mpic::hil {

namespace {
constexpr double kMaxIdleLimitS = 1e9;  // --max-idle-s: largest value [s]
}  // namespace

const char* usage_text() {
  return "usage: mpic_firmware_node --joints N --virtual NV --lcm-url URL\n"
         "                          [--mode lockstep|realtime|triggered] [--rate HZ]\n"
         "                          [--scalar fixed|float|double] [--max-idle-s S]\n"
         "                          [--rt-priority P] [--cpu LIST] [--spin]\n"
         "  --joints N        joints of the arm, 2..6\n"
         "  --virtual NV      virtual end-points, 0..2\n"
         "  --lcm-url URL     LCM provider: memq:// in one process, or udpm://...?ttl=0 inside\n"
         "                    the private network namespace of ./tools/mpic sim (never the\n"
         "                    default URL outside one)\n"
         "  --mode M          lockstep (default): a command per state, on sample time;\n"
         "                    realtime: own periodic loop at --rate;\n"
         "                    triggered: a tick on each state's arrival (wall clock), a\n"
         "                    watchdog tick when none came within 1.5 periods\n"
         "  --rate HZ         realtime/triggered loop rate [Hz], default 1000\n"
         "  --scalar S        fixed (default, the firmware's build), float or double (every\n"
         "                    shape in each)\n"
         "  --max-idle-s S    exit after S seconds without any message (default 0: never)\n"
         "  --spin            lockstep: poll LCM without sleeping (one busy core; lower latency)\n"
         "  --rt-priority P   SCHED_FIFO at priority P (1..99), memory locked (mlockall) and\n"
         "                    CPUs out of deep idle (PM QoS 0 us), where permitted (root or\n"
         "                    CAP_SYS_NICE); else said, and run on the default scheduler\n"
         "  --cpu LIST        run on these CPUs only (e.g. 1 or 0,1)\n"
         "Exits on SIGINT/SIGTERM, publishing a final telemetry_t on MPIC_TELEMETRY.\n";
}

std::vector<std::pair<std::string, NodeScalar>> scalar_words() {
  return {{"fixed", NodeScalar::kFixed}, {"float", NodeScalar::kFloat}, {"double", NodeScalar::kDouble}};
}

bool parse_command_line(int argc, const char* const* argv, NodeCommandLine& out, std::string& error) {
  out = NodeCommandLine{};
  FirmwareNodeOptions& o = out.options;
  std::string cpus;
  cli::ArgParser p;
  p.help({"-h", "--help"})
      .flag("--spin", &out.spin)
      .integer("--joints", model::kMinJoints, loop::kMaxJoints, &o.joints)
      .required()
      .integer("--virtual", 0, loop::kMaxVirtual, &o.virtual_points)
      .required()
      .text("--lcm-url", &out.lcm_url)
      .required()
      .choice<NodeMode>("--mode",
                        {{"lockstep", NodeMode::kLockstep},
                         {"realtime", NodeMode::kRealtime},
                         {"triggered", NodeMode::kTriggered}},
                        &o.mode)
      .integer("--rt-priority", host::kFifoPriorityMin, host::kFifoPriorityMax, &out.realtime.fifo_priority)
      .text("--cpu", &cpus)
      .number("--rate", loop::kRateMinHz, loop::kRateMaxHz, &o.rate_hz)
      .choice<NodeScalar>("--scalar", scalar_words(), &o.scalar)
      .number("--max-idle-s", 0.0, kMaxIdleLimitS, &out.max_idle_s)
      // No positional arguments: the last argument is taken for an option missing its value.
      .unknown([](const std::string& a, bool last) {
        if (!last) return "unknown option '" + a + "'";
        return a.rfind("--", 0) == 0 ? a + " needs a value" : "unexpected argument '" + a + "'";
      });
  switch (p.parse(argc, argv)) {
    case cli::Parse::kHelp: out.help = true; return true;
    case cli::Parse::kOk:
      out.realtime.lock_memory = out.realtime.fifo_priority > 0;
      out.realtime.no_deep_idle = out.realtime.fifo_priority > 0;
      return cpus.empty() || host::parse_cpu_list(cpus, out.realtime.cpus, error);
    case cli::Parse::kError: break;
  }
  error = p.error();
  return false;
}

}  // namespace mpic::hil
