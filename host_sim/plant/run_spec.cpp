// Parsing and checking of the plant's run spec (JSON, nlohmann-json from Debian).
#include "run_spec.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace mpic::plant {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& field, const std::string& what) {
  throw SpecError("spec." + field + ": " + what);
}

void only_keys(const json& obj, const std::string& field, const std::set<std::string>& allowed) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (allowed.count(it.key()) == 0) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(field.empty() ? it.key() : field + "." + it.key(), "unknown field (known: " + list + ")");
    }
  }
}

const json& member(const json& obj, const std::string& field, const std::string& key) {
  const auto it = obj.find(key);
  if (it == obj.end()) fail(field.empty() ? key : field + "." + key, "missing");
  return *it;
}

double number(const json& v, const std::string& field) {
  if (!v.is_number()) fail(field, "must be a number, got " + v.dump());
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(field, "must be finite");
  return d;
}

int64_t integer(const json& v, const std::string& field) {
  if (!v.is_number_integer()) fail(field, "must be an integer, got " + v.dump());
  return v.get<int64_t>();
}

std::string string_of(const json& v, const std::string& field) {
  if (!v.is_string()) fail(field, "must be a string, got " + v.dump());
  return v.get<std::string>();
}

std::vector<double> numbers(const json& v, const std::string& field, std::size_t size) {
  if (!v.is_array()) fail(field, "must be an array of " + std::to_string(size) + " numbers");
  if (v.size() != size)
    fail(field, "must hold " + std::to_string(size) + " numbers, got " + std::to_string(v.size()));
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(number(v[i], field + "[" + std::to_string(i) + "]"));
  return out;
}

Vec3 vec3(const json& v, const std::string& field) {
  const auto a = numbers(v, field, 3);
  return Vec3(a[0], a[1], a[2]);
}

std::string resolve(const std::string& path, const std::string& base_dir) {
  if (path.empty() || path[0] == '/' || base_dir.empty()) return path;
  return base_dir + "/" + path;
}

// A number or an array of 3 (the same for every point), or an array of one 3-array per point.
std::vector<Vec3> per_point(const json& v, const std::string& field, std::size_t num_points) {
  if (v.is_array() && !v.empty() && v[0].is_array()) {
    if (v.size() != num_points)
      fail(field, "per-point form needs one [x, y, m] per point (" + std::to_string(num_points) + ")");
    std::vector<Vec3> out;
    for (std::size_t i = 0; i < v.size(); ++i) out.push_back(vec3(v[i], field + "[" + std::to_string(i) + "]"));
    return out;
  }
  return std::vector<Vec3>(num_points, vec3(v, field));
}

void parse_arm(const json& a, RunSpec& s) {
  if (!a.is_object()) fail("arm", "must be an object");
  only_keys(a, "arm", {"length_m", "com_m", "mass_kg", "inertia_kgm2", "friction_Nms", "gravity_mps2"});
  const json& L = member(a, "arm", "length_m");
  if (!L.is_array() || L.size() < static_cast<std::size_t>(kMinJoints) ||
      L.size() > static_cast<std::size_t>(kMaxJoints))
    fail("arm.length_m", "must be an array of " + std::to_string(kMinJoints) + ".." +
                             std::to_string(kMaxJoints) + " link lengths [m]");
  const std::size_t n = L.size();
  s.arm.n = static_cast<int>(n);
  const auto fill = [&](const char* key, std::array<double, kMaxJoints>& dst, bool required) {
    const std::string field = std::string("arm.") + key;
    if (!required && a.find(key) == a.end()) return;
    const auto v = numbers(member(a, "arm", key), field, n);
    for (std::size_t k = 0; k < n; ++k) dst[k] = v[k];
  };
  fill("length_m", s.arm.length_m, true);
  fill("com_m", s.arm.com_m, true);
  fill("mass_kg", s.arm.mass_kg, true);
  fill("inertia_kgm2", s.arm.inertia_kgm2, true);
  fill("friction_Nms", s.arm.friction_Nms, false);
  if (a.find("gravity_mps2") != a.end()) s.arm.gravity_mps2 = number(a["gravity_mps2"], "arm.gravity_mps2");
  try {
    validate(s.arm);
  } catch (const std::invalid_argument& e) {
    throw SpecError(std::string("spec.") + e.what());
  }
}

PointSpec parse_point(const json& p, const std::string& field, const ArmParams& arm) {
  if (!p.is_object()) fail(field, "must be an object {\"link\": k, \"s_m\": s}");
  PointSpec out;
  const int64_t link = integer(member(p, field, "link"), field + ".link");
  if (link < 1 || link > arm.n) fail(field + ".link", "must be 1.." + std::to_string(arm.n) + ", got " + std::to_string(link));
  out.link = static_cast<int>(link);
  out.s_m = number(member(p, field, "s_m"), field + ".s_m");
  const double len = arm.length_m[static_cast<std::size_t>(link - 1)];
  if (out.s_m < 0.0 || out.s_m > len)
    fail(field + ".s_m", "must be 0.." + std::to_string(len) + " m (on link " + std::to_string(link) + ")");
  return out;
}

}  // namespace

Vec3 ForceSpec::at(double t_s) const {
  switch (profile) {
    case Profile::kStep:
      return t_s >= t0_s ? wrench : Vec3::Zero();
    case Profile::kRamp:
      if (t_s <= t0_s) return Vec3::Zero();
      if (t_s >= t1_s) return wrench;
      return wrench * ((t_s - t0_s) / (t1_s - t0_s));
    case Profile::kPulse:
      return (t_s >= t0_s && t_s < t1_s) ? wrench : Vec3::Zero();
  }
  return Vec3::Zero();
}

int64_t RunSpec::steps() const { return static_cast<int64_t>(std::llround(duration_s * rate_hz)) + 1; }

const char* mode_name(Mode m) {
  return m == Mode::kLockstep ? "lockstep" : (m == Mode::kRealtime ? "realtime" : "simulated");
}

RunSpec parse_run_spec_text(const std::string& text, const std::string& base_dir) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw SpecError(std::string("spec: not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw SpecError("spec: must be a JSON object");
  only_keys(j, "", {"arm", "q0_rad", "qd0_radps", "rate_hz", "duration_s", "substeps", "points",
                    "forces", "sensors", "seed", "mode", "spin", "rearm_at_start", "config_path", "csv_path", "log_path",
                    "lcm_url", "timeouts", "comment"});
  RunSpec s;
  parse_arm(member(j, "", "arm"), s);
  const auto n = static_cast<std::size_t>(s.arm.n);
  {
    const auto q0 = numbers(member(j, "", "q0_rad"), "q0_rad", n);
    s.q0_rad = Eigen::Map<const Eigen::VectorXd>(q0.data(), static_cast<Eigen::Index>(n));
    s.qd0_radps = VecN::Zero(static_cast<Eigen::Index>(n));
    if (j.find("qd0_radps") != j.end()) {
      const auto qd0 = numbers(j["qd0_radps"], "qd0_radps", n);
      s.qd0_radps = Eigen::Map<const Eigen::VectorXd>(qd0.data(), static_cast<Eigen::Index>(n));
    }
  }
  if (j.find("rate_hz") != j.end()) s.rate_hz = number(j["rate_hz"], "rate_hz");
  if (!(s.rate_hz > 0.0 && s.rate_hz <= 1e6)) fail("rate_hz", "must be in (0, 1e6] Hz");
  if (j.find("duration_s") != j.end()) s.duration_s = number(j["duration_s"], "duration_s");
  if (!(s.duration_s > 0.0 && s.duration_s * s.rate_hz <= 1e8))
    fail("duration_s", "must be > 0 s and at most 1e8 control periods");
  if (j.find("substeps") != j.end()) {
    const int64_t sub = integer(j["substeps"], "substeps");
    if (sub < 1 || sub > 1000) fail("substeps", "must be 1..1000");
    s.substeps = static_cast<int>(sub);
  }
  // Points: end-effector first, then the virtual end-points.
  const json& pts = member(j, "", "points");
  if (!pts.is_array() || pts.empty() || pts.size() > static_cast<std::size_t>(kMaxPoints))
    fail("points", "must be an array of 1.." + std::to_string(kMaxPoints) +
                       " points (end-effector first, then the virtual end-points)");
  for (std::size_t i = 0; i < pts.size(); ++i) s.points.push_back(parse_point(pts[i], "points[" + std::to_string(i) + "]", s.arm));
  // Forces.
  if (j.find("forces") != j.end()) {
    const json& fs = j["forces"];
    if (!fs.is_array()) fail("forces", "must be an array");
    for (std::size_t i = 0; i < fs.size(); ++i) {
      const std::string field = "forces[" + std::to_string(i) + "]";
      const json& f = fs[i];
      if (!f.is_object()) fail(field, "must be an object");
      only_keys(f, field, {"profile", "t0_s", "t1_s", "wrench", "point", "link", "s_m"});
      ForceSpec fo;
      const std::string prof = string_of(member(f, field, "profile"), field + ".profile");
      if (prof == "step") fo.profile = Profile::kStep;
      else if (prof == "ramp") fo.profile = Profile::kRamp;
      else if (prof == "pulse") fo.profile = Profile::kPulse;
      else fail(field + ".profile", "must be \"step\", \"ramp\" or \"pulse\", got \"" + prof + "\"");
      if (f.find("t0_s") != f.end()) fo.t0_s = number(f["t0_s"], field + ".t0_s");
      if (fo.profile != Profile::kStep) {
        fo.t1_s = number(member(f, field, "t1_s"), field + ".t1_s");
        if (!(fo.t1_s > fo.t0_s)) fail(field + ".t1_s", "must be > t0_s");
      } else if (f.find("t1_s") != f.end()) {
        fail(field + ".t1_s", "a step has no t1_s");
      }
      fo.wrench = vec3(member(f, field, "wrench"), field + ".wrench");
      const bool has_index = f.find("point") != f.end();
      const bool has_where = f.find("link") != f.end() || f.find("s_m") != f.end();
      if (has_index == has_where)
        fail(field, "give either \"point\" (an index into points) or \"link\" and \"s_m\"");
      if (has_index) {
        const int64_t idx = integer(f["point"], field + ".point");
        if (idx < 0 || idx >= static_cast<int64_t>(s.points.size()))
          fail(field + ".point", "must index points (0.." + std::to_string(s.points.size() - 1) + ")");
        fo.point = static_cast<int>(idx);
        fo.where = s.points[static_cast<std::size_t>(idx)];
      } else {
        json p = json::object();
        p["link"] = member(f, field, "link");
        p["s_m"] = member(f, field, "s_m");
        fo.where = parse_point(p, field, s.arm);
      }
      s.forces.push_back(fo);
    }
  }
  // Sensors.
  const std::size_t np = s.points.size();
  s.sensors.wrench_noise_std.assign(np, Vec3::Zero());
  s.sensors.wrench_bias.assign(np, Vec3::Zero());
  if (j.find("sensors") != j.end()) {
    const json& se = j["sensors"];
    if (!se.is_object()) fail("sensors", "must be an object");
    only_keys(se, "sensors", {"encoder_counts_per_rev", "velocity", "wrench_measured",
                              "wrench_noise_std", "wrench_bias", "latency_periods"});
    if (se.find("encoder_counts_per_rev") != se.end()) {
      s.sensors.encoder_counts_per_rev = integer(se["encoder_counts_per_rev"], "sensors.encoder_counts_per_rev");
      if (s.sensors.encoder_counts_per_rev < 0) fail("sensors.encoder_counts_per_rev", "must be >= 0 (0: ideal)");
    }
    if (se.find("velocity") != se.end()) {
      const std::string v = string_of(se["velocity"], "sensors.velocity");
      if (v == "true") s.sensors.velocity = VelocitySensor::kTrue;
      else if (v == "backward_difference") s.sensors.velocity = VelocitySensor::kBackwardDifference;
      else fail("sensors.velocity", "must be \"true\" or \"backward_difference\", got \"" + v + "\"");
    }
    if (se.find("wrench_measured") != se.end()) {
      if (!se["wrench_measured"].is_boolean()) fail("sensors.wrench_measured", "must be true or false");
      s.sensors.wrench_measured = se["wrench_measured"].get<bool>();
    }
    if (se.find("wrench_noise_std") != se.end()) {
      s.sensors.wrench_noise_std = per_point(se["wrench_noise_std"], "sensors.wrench_noise_std", np);
      for (const auto& v : s.sensors.wrench_noise_std)
        if ((v.array() < 0.0).any()) fail("sensors.wrench_noise_std", "must be >= 0");
    }
    if (se.find("wrench_bias") != se.end())
      s.sensors.wrench_bias = per_point(se["wrench_bias"], "sensors.wrench_bias", np);
    if (se.find("latency_periods") != se.end()) {
      const int64_t l = integer(se["latency_periods"], "sensors.latency_periods");
      if (l < 0 || l > 1000) fail("sensors.latency_periods", "must be 0..1000");
      s.sensors.latency_periods = static_cast<int>(l);
    }
  }
  if (j.find("seed") != j.end()) {
    const int64_t seed = integer(j["seed"], "seed");
    if (seed < 0) fail("seed", "must be >= 0");
    s.seed = static_cast<uint64_t>(seed);
  }
  if (j.find("mode") != j.end()) {
    const std::string m = string_of(j["mode"], "mode");
    if (m == "lockstep") s.mode = Mode::kLockstep;
    else if (m == "realtime") s.mode = Mode::kRealtime;
    else if (m == "simulated") s.mode = Mode::kSimulated;
    else fail("mode", "must be \"lockstep\", \"realtime\" or \"simulated\", got \"" + m + "\"");
  }
  if (j.find("spin") != j.end()) {
    if (!j["spin"].is_boolean()) fail("spin", "must be true or false");
    s.spin = j["spin"].get<bool>();
  }
  if (j.find("rearm_at_start") != j.end()) {
    if (!j["rearm_at_start"].is_boolean()) fail("rearm_at_start", "must be true or false");
    s.rearm_at_start = j["rearm_at_start"].get<bool>();
  }
  if (j.find("config_path") != j.end()) s.config_path = resolve(string_of(j["config_path"], "config_path"), base_dir);
  if (j.find("csv_path") != j.end()) s.csv_path = resolve(string_of(j["csv_path"], "csv_path"), base_dir);
  if (j.find("log_path") != j.end()) s.log_path = resolve(string_of(j["log_path"], "log_path"), base_dir);
  if (j.find("lcm_url") != j.end()) s.lcm_url = string_of(j["lcm_url"], "lcm_url");
  if (j.find("timeouts") != j.end()) {
    const json& t = j["timeouts"];
    if (!t.is_object()) fail("timeouts", "must be an object");
    only_keys(t, "timeouts", {"config_ack_s", "config_resend_s", "command_s"});
    const auto pos = [&](const char* key, double& dst) {
      if (t.find(key) == t.end()) return;
      dst = number(t[key], std::string("timeouts.") + key);
      if (!(dst > 0.0 && dst <= 3600.0)) fail(std::string("timeouts.") + key, "must be in (0, 3600] s");
    };
    pos("config_ack_s", s.timeouts.config_ack_s);
    pos("config_resend_s", s.timeouts.config_resend_s);
    pos("command_s", s.timeouts.command_s);
  }
  return s;
}

RunSpec load_run_spec(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SpecError("spec: cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  const auto slash = path.find_last_of('/');
  return parse_run_spec_text(ss.str(), slash == std::string::npos ? "." : path.substr(0, slash));
}

}  // namespace mpic::plant
