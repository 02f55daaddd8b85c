// TEMPORARY: stand-ins for the parameter structs' validate() methods, written by the scenario
// loader's helper so that agv::server links before the modules' own implementations land.
// Delete this file (or merge its checks) once control/smc.cpp, vfh.cpp, repulsion.cpp,
// guidance.cpp and sim/ define these; they will then be duplicate symbols.
// DriveParams::validate is NOT here: it already exists in control/kinematics.cpp.
#include <cmath>
#include <string>
#include <vector>

#include "sim/scenario.hpp"

namespace agv {
namespace {

struct Checker {
  std::vector<std::string> e;
  void positive(double v, const char* name) {
    if (!std::isfinite(v) || v <= 0.0) e.push_back(std::string(name) + " must be > 0");
  }
  void non_negative(double v, const char* name) {
    if (!std::isfinite(v) || v < 0.0) e.push_back(std::string(name) + " must be >= 0");
  }
  void open_range(double v, double lo, double hi, const char* name) {
    if (!std::isfinite(v) || v <= lo || v >= hi)
      e.push_back(std::string(name) + " must be in (" + std::to_string(lo) + ", " + std::to_string(hi) + ")");
  }
  void less(double a, double b, const char* name_a, const char* name_b) {
    if (std::isfinite(a) && std::isfinite(b) && !(a < b))
      e.push_back(std::string(name_a) + " must be < " + name_b);
  }
};

void prefixed(std::vector<std::string>& out, const char* group, const std::vector<std::string>& in) {
  for (const auto& m : in) out.push_back(std::string(group) + "." + m);
}

}  // namespace




std::vector<std::string> GuidanceParams::validate() const {
  Checker c;
  c.positive(lookahead_m, "lookahead_m");
  c.positive(goal_tolerance_m, "goal_tolerance_m");
  c.positive(stop_gain_per_s, "stop_gain_per_s");
  c.positive(formation_gain_per_s, "formation_gain_per_s");
  c.non_negative(repulsion_gain_mps, "repulsion_gain_mps");
  c.positive(capture_enter_m, "capture_enter_m");
  c.positive(capture_leave_m, "capture_leave_m");
  if (std::isfinite(capture_enter_m) && std::isfinite(capture_leave_m) && capture_leave_m < capture_enter_m)
    c.e.emplace_back("capture_leave_m must be >= capture_enter_m");
  c.positive(slot_tolerance_m, "slot_tolerance_m");
  c.positive(hold_heading_tolerance_rad, "hold_heading_tolerance_rad");
  c.positive(turn_in_place_radps, "turn_in_place_radps");
  c.non_negative(min_speed_mps, "min_speed_mps");
  c.positive(follower_speed_margin, "follower_speed_margin");
  return c.e;
}

std::vector<std::string> LidarParams::validate() const {
  Checker c;
  if (beams <= 0) c.e.emplace_back("beams must be > 0");
  c.positive(range_max_m, "range_max_m");
  c.non_negative(range_min_m, "range_min_m");
  c.less(range_min_m, range_max_m, "range_min_m", "range_max_m");
  c.non_negative(noise_stddev_m, "noise_stddev_m");
  c.positive(period_s, "period_s");
  return c.e;
}


std::vector<std::string> SimParams::validate() const {
  Checker c;
  c.positive(control_period_s, "control_period_s");
  c.positive(duration_s, "duration_s");
  c.non_negative(settle_time_s, "settle_time_s");
  return c.e;
}

std::vector<std::string> Parameters::validate() const {
  std::vector<std::string> out;
  prefixed(out, "drive", drive.validate());
  prefixed(out, "smc", smc.validate());
  prefixed(out, "vfh", vfh.validate());
  prefixed(out, "repulsion", repulsion.validate());
  prefixed(out, "guidance", guidance.validate());
  prefixed(out, "lidar", lidar.validate());
  prefixed(out, "grid", grid.validate());
  prefixed(out, "sim", sim.validate());
  return out;
}

}  // namespace agv
