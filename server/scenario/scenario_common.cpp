// The shared helpers of server/scenario/ (scenario_detail.hpp): problem bookkeeping, number
// formatting, the parameter tables, and the two public text helpers json_pointer_escape and
// format_problems.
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

std::vector<ScenarioProblem> to_problems(std::vector<Finding> findings) {
  std::vector<ScenarioProblem> out;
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
// Parameter tables, in the order scenario_to_json writes the keys. Drive, smc, guidance, lidar,
// grid and sim are their structs' own; vfh and repulsion are this format's, since their structs'
// validate() states different bounds (see scenario_detail.hpp).

namespace {

template <class T>
constexpr ParamField<T> real(const char* name, double T::*m, ParamRange r) {
  return {.name = name, .real = m, .range = r};
}
template <class T>
constexpr ParamField<T> integer(const char* name, int T::*m, ParamRange r) {
  return {.name = name, .integer = m, .range = r};
}
template <class T>
constexpr ParamField<T> boolean(const char* name, bool T::*m) {
  return {.name = name, .boolean = m};
}

constexpr ParamField<VfhParams> kVfhFileFields[] = {
    integer("sectors", &VfhParams::sectors, kPositive),
    real("distance_min_m", &VfhParams::distance_min_m, kNonNegative),
    real("distance_max_m", &VfhParams::distance_max_m, kPositive),
    real("robot_radius_m", &VfhParams::robot_radius_m, kNonNegative),
    real("safety_distance_m", &VfhParams::safety_distance_m, kNonNegative),
    real("min_turning_radius_m", &VfhParams::min_turning_radius_m, kNonNegative),
    real("target_weight", &VfhParams::target_weight, kNonNegative),
    real("current_weight", &VfhParams::current_weight, kNonNegative),
    real("previous_weight", &VfhParams::previous_weight, kNonNegative),
    real("threshold_low", &VfhParams::threshold_low, kNonNegative),
    real("threshold_high", &VfhParams::threshold_high, kNonNegative),
    real("narrow_opening_rad", &VfhParams::narrow_opening_rad, kPositive),
    real("paper_threshold", &VfhParams::paper_threshold, kNonNegative),
    integer("window_cells", &VfhParams::window_cells, kNonNegative)};

constexpr ParamField<RepulsionParams> kRepulsionFileFields[] = {
    real("r_in_m", &RepulsionParams::r_in_m, kPositive),
    real("r_out_m", &RepulsionParams::r_out_m, kPositive),
    real("k", &RepulsionParams::k, kNegative)};

}  // namespace

Fields<DriveParams> drive_fields() { return kDriveFields; }
Fields<SmcParams> smc_fields() { return kSmcFields; }
Fields<VfhParams> vfh_fields() { return kVfhFileFields; }
Fields<RepulsionParams> repulsion_fields() { return kRepulsionFileFields; }
Fields<GuidanceParams> guidance_fields() { return kGuidanceFields; }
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

std::string format_problems(const std::vector<ScenarioProblem>& problems) {
  std::string out;
  for (const auto& p : problems)
    out += (p.path.empty() ? std::string("(root)") : p.path) + ": " + p.message + "\n";
  return out;
}

}  // namespace agv
