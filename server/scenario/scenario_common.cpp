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

// ---------------------------------------------------------------------------------------------
// Parameter tables: one per struct, in the order scenario_to_json writes the keys.

const std::vector<NumField<DriveParams>>& drive_fields() {
  static const std::vector<NumField<DriveParams>> f = {
      real("wheel_radius_m", &DriveParams::wheel_radius_m, kPositive),
      real("track_m", &DriveParams::track_m, kPositive),
      real("max_speed_mps", &DriveParams::max_speed_mps, kPositive),
      real("min_turning_radius_m", &DriveParams::min_turning_radius_m, kPositive),
      real("max_wheel_speed_radps", &DriveParams::max_wheel_speed_radps, kNonNegative)};
  return f;
}
const std::vector<NumField<SmcParams>>& smc_fields() {
  static const std::vector<NumField<SmcParams>> f = {
      real("k1", &SmcParams::k1, kPositive),
      real("k2", &SmcParams::k2, kPositive),
      real("k_y", &SmcParams::k_y, kPositive),
      real("phi1_m", &SmcParams::phi1_m, kPositive),
      real("phi2_rad", &SmcParams::phi2_rad, kPositive),
      real("min_denominator", &SmcParams::min_denominator, kPositive)};
  return f;
}
const std::vector<NumField<VfhParams>>& vfh_fields() {
  static const std::vector<NumField<VfhParams>> f = {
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
  return f;
}
const std::vector<NumField<RepulsionParams>>& repulsion_fields() {
  static const std::vector<NumField<RepulsionParams>> f = {
      real("r_in_m", &RepulsionParams::r_in_m, kPositive),
      real("r_out_m", &RepulsionParams::r_out_m, kPositive),
      real("k", &RepulsionParams::k, kNegative)};
  return f;
}
const std::vector<NumField<GuidanceParams>>& guidance_fields() {
  static const std::vector<NumField<GuidanceParams>> f = {
      real("lookahead_m", &GuidanceParams::lookahead_m, kPositive),
      real("goal_tolerance_m", &GuidanceParams::goal_tolerance_m, kPositive),
      real("stop_gain_per_s", &GuidanceParams::stop_gain_per_s, kPositive),
      real("formation_gain_per_s", &GuidanceParams::formation_gain_per_s, kPositive),
      real("repulsion_gain_mps", &GuidanceParams::repulsion_gain_mps, kNonNegative),
      real("capture_enter_m", &GuidanceParams::capture_enter_m, kPositive),
      real("capture_leave_m", &GuidanceParams::capture_leave_m, kPositive),
      real("slot_tolerance_m", &GuidanceParams::slot_tolerance_m, kPositive),
      real("hold_heading_tolerance_rad", &GuidanceParams::hold_heading_tolerance_rad, kPositive),
      real("turn_in_place_radps", &GuidanceParams::turn_in_place_radps, kPositive),
      real("min_speed_mps", &GuidanceParams::min_speed_mps, kNonNegative),
      real("follower_speed_margin", &GuidanceParams::follower_speed_margin, kPositive)};
  return f;
}
const std::vector<NumField<LidarParams>>& lidar_fields() {
  static const std::vector<NumField<LidarParams>> f = {
      integer("beams", &LidarParams::beams, kPositive),
      real("range_max_m", &LidarParams::range_max_m, kPositive),
      real("range_min_m", &LidarParams::range_min_m, kNonNegative),
      real("noise_stddev_m", &LidarParams::noise_stddev_m, kNonNegative),
      real("period_s", &LidarParams::period_s, kPositive),
      boolean("stagger", &LidarParams::stagger)};
  return f;
}
const std::vector<NumField<GridParams>>& grid_fields() {
  // Log-odds updates need a hit to raise and a miss to lower the probability.
  static const std::vector<NumField<GridParams>> f = {
      real("resolution_m", &GridParams::resolution_m, kPositive),
      real("prob_hit", &GridParams::prob_hit, Limit{0.5, true, 1.0, true}),
      real("prob_miss", &GridParams::prob_miss, Limit{0.0, true, 0.5, true}),
      real("clamp_min", &GridParams::clamp_min, kOpenUnit),
      real("clamp_max", &GridParams::clamp_max, kOpenUnit),
      real("occupied_threshold", &GridParams::occupied_threshold, kOpenUnit),
      real("octomap_sync_period_s", &GridParams::octomap_sync_period_s, kPositive),
      boolean("dedupe_per_scan", &GridParams::dedupe_per_scan),
      boolean("ray_templates", &GridParams::ray_templates)};
  return f;
}
const std::vector<NumField<SimParams>>& sim_fields() {
  static const std::vector<NumField<SimParams>> f = {
      real("control_period_s", &SimParams::control_period_s, kPositive),
      real("duration_s", &SimParams::duration_s, kPositive),
      real("settle_time_s", &SimParams::settle_time_s, kNonNegative)};
  return f;
}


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
  for (const auto& p : problems) out += (p.path.empty() ? std::string("(root)") : p.path) + ": " + p.message + "\n";
  return out;
}

}  // namespace agv
