// The shared helpers of server/scenario/ (scenario_detail.hpp): problem bookkeeping, number
// formatting, the parameter tables, and the public helpers json_pointer_escape, format_problems
// and invalid_scenario.
#include <iomanip>
#include <sstream>

#include "server/scenario/scenario_detail.hpp"

namespace agv {
namespace scenario_detail {
namespace {

bool starts_with_segment(const std::string& s, const std::string& prefix) {
  return s.size() > prefix.size() && s.compare(0, prefix.size(), prefix) == 0 &&
         s[prefix.size()] == '/';
}

}  // namespace

bool touches_broken(const std::string& p, const std::vector<std::string>& broken) {
  if (p.empty()) return false;
  return std::any_of(broken.begin(), broken.end(), [&](const std::string& b) {
    return b == p || starts_with_segment(b, p) || starts_with_segment(p, b);
  });
}

std::vector<Issue> to_issues(std::vector<Finding> findings) {
  std::vector<Issue> out;
  out.reserve(findings.size());
  for (auto& f : findings) out.push_back({std::move(f.path), std::move(f.message)});
  return out;
}

std::string fmt(double v) {
  std::ostringstream o;
  o << std::setprecision(12) << v;
  return o.str();
}

std::string describe(const ParamRange& r, bool integer) {
  const std::string head = integer ? "must be an integer" : "must be a finite number";
  const std::string text = r.text();
  return text.empty() ? head : head + " " + text;
}

// ---------------------------------------------------------------------------------------------
// Parameter tables, in the order scenario_to_json writes the keys: the structs' own.

Fields<DriveParams> drive_fields() { return kDriveFields; }
Fields<SmcParams> smc_fields() { return kSmcFields; }
Fields<VfhParams> vfh_fields() { return kVfhFields; }
Fields<RepulsionParams> repulsion_fields() { return kRepulsionFields; }
Fields<GuidanceParams> guidance_fields() { return kGuidanceFields; }
Fields<RecoveryParams> recovery_fields() { return kRecoveryFields; }
Fields<LidarParams> lidar_fields() { return kLidarFields; }
Fields<GridParams> grid_fields() { return kGridFields; }
Fields<SimParams> sim_fields() { return kSimFields; }

}  // namespace scenario_detail

std::string json_pointer_escape(std::string_view token) {
  std::string out;
  out.reserve(token.size());
  for (const char c : token) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

std::string format_problems(const std::vector<Issue>& issues) {
  std::string out;
  for (const auto& i : issues)
    out += (i.pointer.empty() ? std::string("(root)") : i.pointer) + ": " + i.detail + "\n";
  return out;
}

Problem invalid_scenario(std::vector<Issue> issues) {
  std::string detail = std::to_string(issues.size()) + " problem(s) in the scenario";
  return Problem::of(Problem::Kind::invalid, std::move(detail), std::move(issues));
}

}  // namespace agv
