// mpic_plant: the plant simulator process (host_sim/README.md). Exit codes: plant_node.hpp's
// ExitCode (0 done, 1 a timeout, bad command or I/O error, 2 a bad spec or command line, 3 the
// firmware rejected the configuration).
//   mpic_plant SPEC.json [--lcm-url URL] [--mode lockstep|realtime] [--csv PATH] [--log PATH]
//              [--summary PATH] [--rt-priority P] [--cpu LIST]
//   mpic_plant --check-spec SPEC.json
//   mpic_plant --eval-dynamics IN.csv OUT.csv      (tests: M, h, qdd of given arms and states)
//   mpic_plant --open-loop SPEC.json TAU.csv OUT.csv  (tests: the integrator under given torques)
#include "mpic/cli/args.hpp"
#include "mpic/host/realtime.hpp"
#include "plant_node.hpp"
#include "plant_sim.hpp"
#include "run_options.hpp"
#include "run_spec.hpp"

#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace mpic::plant;

constexpr const char* kUsage =
    "usage: mpic_plant SPEC.json [--lcm-url URL] [--mode lockstep|realtime] [--csv PATH]\n"
    "                  [--log PATH] [--summary PATH] [--rt-priority P] [--cpu LIST]\n"
    "  --rt-priority P  SCHED_FIFO at priority P (1..99), memory locked, CPUs out of deep idle\n"
    "                   (PM QoS 0 us), where permitted\n"
    "  --cpu LIST       run on these CPUs only (e.g. 1 or 0,1)\n"
    "       mpic_plant --check-spec SPEC.json\n"
    "       mpic_plant --eval-dynamics IN.csv OUT.csv\n"
    "       mpic_plant --open-loop SPEC.json TAU.csv OUT.csv\n";

int usage(const std::string& why) {
  mpic::cli::print_error("mpic_plant", why, kUsage);
  return kExitSpec;
}

// Rows of numbers of a CSV (comma-separated; '#' lines and empty lines skipped).
std::vector<std::vector<double>> read_rows(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<std::vector<double>> rows;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      try {
        std::size_t used = 0;
        row.push_back(std::stod(cell, &used));
      } catch (const std::exception&) {
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": not a number: " + cell);
      }
    }
    rows.push_back(row);
  }
  return rows;
}

// Each IN row: n, length_m[n], com_m[n], mass_kg[n], inertia_kgm2[n], friction_Nms[n],
// gravity_mps2, q[n], qd[n], tau[n]. Each OUT row: M (row-major, n*n), h[n], qdd[n].
int eval_dynamics(const std::string& in_path, const std::string& out_path) {
  const auto rows = read_rows(in_path);
  std::FILE* out = std::fopen(out_path.c_str(), "w");
  if (out == nullptr) throw std::runtime_error("cannot write " + out_path);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const auto& v = rows[r];
    const int n = v.empty() ? 0 : static_cast<int>(v[0]);
    const auto un = static_cast<std::size_t>(n);
    if (n < kMinJoints || n > kMaxJoints || v.size() != 1 + 5 * un + 1 + 3 * un)
      throw std::runtime_error(in_path + ": row " + std::to_string(r + 1) + " does not hold n, 5 n arm parameters, g, q, qd, tau");
    ArmParams a;
    a.n = n;
    std::size_t i = 1;
    for (auto* dst : {&a.length_m, &a.com_m, &a.mass_kg, &a.inertia_kgm2, &a.friction_Nms})
      for (std::size_t k = 0; k < un; ++k) (*dst)[k] = v[i++];
    a.gravity_mps2 = v[i++];
    VecN q(n), qd(n), tau(n);
    for (int k = 0; k < n; ++k) q(k) = v[i++];
    for (int k = 0; k < n; ++k) qd(k) = v[i++];
    for (int k = 0; k < n; ++k) tau(k) = v[i++];
    const PlanarArm arm(a);
    const MatN M = arm.mass_matrix(q);
    const VecN h = arm.bias(q, qd);
    const VecN qdd = arm.forward_dynamics(q, qd, tau);
    bool first = true;
    const auto put = [&](double x) {
      std::fprintf(out, first ? "%.17g" : ",%.17g", x);
      first = false;
    };
    for (int ri = 0; ri < n; ++ri)
      for (int c = 0; c < n; ++c) put(M(ri, c));
    for (int k = 0; k < n; ++k) put(h(k));
    for (int k = 0; k < n; ++k) put(qdd(k));
    std::fputc('\n', out);
  }
  return std::fclose(out) == 0 ? kExitOk : kExitError;
}

// The plant alone under a torque table: row k of TAU.csv held over [t_k, t_k+1).
int open_loop(const std::string& spec_path, const std::string& tau_path, const std::string& out_path) {
  const RunSpec spec = load_run_spec(spec_path);
  const auto taus = read_rows(tau_path);
  const int n = spec.arm.n;
  const int64_t steps = spec.steps();
  if (static_cast<int64_t>(taus.size()) < steps - 1)
    throw std::runtime_error(tau_path + ": needs " + std::to_string(steps - 1) + " rows of torques");
  PlantSim sim(spec);
  std::vector<StepRecord> rec;
  for (int64_t k = 0; k < steps; ++k) {
    StepRecord r;
    r.t_s = sim.t_s();
    r.q_rad = sim.q();
    r.qd_radps = sim.qd();
    const auto& row = taus[static_cast<std::size_t>(std::min<int64_t>(k, static_cast<int64_t>(taus.size()) - 1))];
    if (static_cast<int>(row.size()) != n) throw std::runtime_error(tau_path + ": each row needs " + std::to_string(n) + " torques");
    r.tau_Nm = Eigen::Map<const Eigen::VectorXd>(row.data(), n);
    rec.push_back(r);
    if (k + 1 < steps) sim.advance(r.tau_Nm);
  }
  return PlantNode::write_csv(out_path, n, rec) ? kExitOk : kExitError;
}

int run_node(int argc, char** argv) {
  std::string lcm_url, mode, cpus;
  RunFiles files;
  mpic::host::RealtimeRequest rt;
  mpic::cli::ArgParser args;
  args.text("--lcm-url", &lcm_url).text("--mode", &mode);  // --mode: checked after the spec is read
  args.integer("--rt-priority", mpic::host::kFifoPriorityMin, mpic::host::kFifoPriorityMax, &rt.fifo_priority)
      .text("--cpu", &cpus);
  add_run_options(args, files).unknown([](const std::string& a, bool) { return "unknown option " + a; });
  if (args.parse(argc, argv) != mpic::cli::Parse::kOk) throw std::invalid_argument(args.error());
  if (files.spec_path.empty()) throw std::invalid_argument("no spec file");
  std::string cpu_error;
  if (!cpus.empty() && !mpic::host::parse_cpu_list(cpus, rt.cpus, cpu_error)) throw std::invalid_argument(cpu_error);
  rt.lock_memory = rt.fifo_priority > 0;
  rt.no_deep_idle = rt.fifo_priority > 0;
  RunSpec spec = load_run_spec(files.spec_path);
  if (!lcm_url.empty()) spec.lcm_url = lcm_url;
  apply_run_files(files, spec);
  if (mode == "lockstep") spec.mode = Mode::kLockstep;
  else if (mode == "realtime") spec.mode = Mode::kRealtime;
  else if (!mode.empty()) throw std::invalid_argument("--mode must be lockstep or realtime");
  // Never LCM's default URL. Its UDP multicast (udpm://) may only be used inside a private
  // network namespace that our own tooling creates (unshare -n / ip netns, lo up, a
  // 224.0.0.0/4 route on lo, ttl=0: nothing leaves loopback), never outside one; a run in one
  // process uses memq://. So the URL is always given, by the spec or --lcm-url.
  if (spec.lcm_url.empty())
    throw SpecError("spec.lcm_url: missing (give --lcm-url: memq:// needs the firmware in this "
                    "process; udpm://...?ttl=0 only inside a private network namespace)");
  // Simulated periods do not wait for anything: only a firmware in the same process, on the
  // same memq://, answers within them (mpic_hil --faults).
  if (spec.mode == Mode::kSimulated)
    throw SpecError("spec.mode: \"simulated\" runs in one process with the firmware (mpic_hil "
                    "--faults); this process needs lockstep or realtime");
  if (rt.fifo_priority > 0 || !rt.cpus.empty()) {
    // Before LCM exists: its receive thread inherits the scheduler and the affinity.
    const mpic::host::RealtimeReport r = mpic::host::apply_realtime(rt);
    std::fprintf(stderr, "mpic_plant: real time: %s\n", r.applied.c_str());
    if (!r.all_applied) std::fprintf(stderr, "mpic_plant: not applied: %s\n", r.refused.c_str());
  }
  lcm::LCM lcm(spec.lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "mpic_plant: cannot open LCM on %s\n", spec.lcm_url.c_str());
    return kExitError;
  }
  PlantNode node(lcm, spec);
  const int rc = node.run();
  const RunStats& s = node.stats();
  std::printf("mpic_plant: %s, %lld states in %.3f s (%.0f steps/s), command latency p50 %lld ns, "
              "p99 %lld ns, max %lld ns, %lld periods without a fresh command, exit %d\n",
              mode_name(spec.mode), static_cast<long long>(s.steps), s.wall_s, s.steps_per_s,
              static_cast<long long>(s.latency_p50_ns), static_cast<long long>(s.latency_p99_ns),
              static_cast<long long>(s.latency_max_ns),
              static_cast<long long>(s.periods_without_fresh_command), rc);
  if (!files.summary.empty() && !node.write_summary(files.summary, rc)) {
    std::fprintf(stderr, "mpic_plant: cannot write %s\n", files.summary.c_str());
    return rc == kExitOk ? kExitError : rc;
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc >= 2 && std::strcmp(argv[1], "--eval-dynamics") == 0) {
      if (argc != 4) return usage("--eval-dynamics needs IN.csv OUT.csv");
      return eval_dynamics(argv[2], argv[3]);
    }
    if (argc >= 2 && std::strcmp(argv[1], "--open-loop") == 0) {
      if (argc != 5) return usage("--open-loop needs SPEC.json TAU.csv OUT.csv");
      return open_loop(argv[2], argv[3], argv[4]);
    }
    if (argc >= 2 && std::strcmp(argv[1], "--check-spec") == 0) {
      if (argc != 3) return usage("--check-spec needs SPEC.json");
      const RunSpec s = load_run_spec(argv[2]);
      std::printf("mpic_plant: %s: %d joints, %lld states at %g Hz, %s\n", argv[2], s.arm.n,
                  static_cast<long long>(s.steps()), s.rate_hz, mode_name(s.mode));
      return kExitOk;
    }
    return run_node(argc, argv);
  } catch (const SpecError& e) {
    std::fprintf(stderr, "mpic_plant: %s\n", e.what());
    return kExitSpec;
  } catch (const std::invalid_argument& e) {
    return usage(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpic_plant: %s\n", e.what());
    return kExitError;
  }
}
