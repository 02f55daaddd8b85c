#include "sim/scenario.hpp"

#include <cmath>
#include <stdexcept>

namespace agv {

namespace {
void positive(std::vector<std::string>& e, double v, const char* name) {
  if (!std::isfinite(v) || v <= 0.0) e.push_back(std::string(name) + " must be a finite number > 0");
}
}  // namespace

std::vector<Vec2> mission_shape_slots(const MissionSpec& m) {
  return m.formation.shape == FormationShape::custom
             ? m.formation.offsets
             : formation_slots(m.formation.shape, m.followers.size(), m.formation.spacing_m);
}

std::vector<Vec2> mission_follower_slots(const Scenario& sc) {
  const MissionSpec& m = sc.mission;
  std::vector<Vec2> slots = mission_shape_slots(m);
  if (slots.size() != m.followers.size())
    throw std::invalid_argument("formation offsets must give one slot per follower");
  if (m.formation.assignment == SlotAssignment::fixed || slots.empty()) return slots;
  auto pose_of = [&](const std::string& id) -> const Pose2& {
    for (const VehicleSpec& v : sc.vehicles)
      if (v.id == id) return v.initial_pose;
    throw std::invalid_argument("mission names unknown vehicle " + id);
  };
  const Pose2& leader = pose_of(m.leader);
  std::vector<Vec2> positions;
  positions.reserve(m.followers.size());
  for (const std::string& f : m.followers) positions.push_back(pose_of(f).position());
  return optimal_slot_assignment(slots, leader, positions);
}

std::vector<std::string> LidarParams::validate() const {
  std::vector<std::string> e;
  if (beams < 3 || beams > 10000) e.emplace_back("beams must be between 3 and 10000");
  positive(e, range_max_m, "range_max_m");
  if (!std::isfinite(range_min_m) || range_min_m < 0.0)
    e.emplace_back("range_min_m must be a finite number >= 0");
  else if (std::isfinite(range_max_m) && range_min_m >= range_max_m)
    e.emplace_back("range_min_m must be < range_max_m");
  if (!std::isfinite(noise_stddev_m) || noise_stddev_m < 0.0)
    e.emplace_back("noise_stddev_m must be a finite number >= 0");
  positive(e, period_s, "period_s");
  return e;
}

std::vector<std::string> SimParams::validate() const {
  std::vector<std::string> e;
  positive(e, control_period_s, "control_period_s");
  if (std::isfinite(control_period_s) && control_period_s > 1.0)
    e.emplace_back("control_period_s must be <= 1 s");
  positive(e, duration_s, "duration_s");
  if (std::isfinite(duration_s) && duration_s > 86400.0)
    e.emplace_back("duration_s must be <= 86400 s");
  if (!std::isfinite(settle_time_s) || settle_time_s < 0.0)
    e.emplace_back("settle_time_s must be a finite number >= 0");
  return e;
}

std::vector<std::string> Parameters::validate() const {
  std::vector<std::string> out;
  auto add = [&](const char* group, const std::vector<std::string>& msgs) {
    for (const auto& m : msgs) out.push_back(std::string(group) + "." + m);
  };
  add("drive", drive.validate());
  add("smc", smc.validate());
  add("vfh", vfh.validate());
  add("repulsion", repulsion.validate());
  add("guidance", guidance.validate());
  add("lidar", lidar.validate());
  add("grid", grid.validate());
  add("sim", sim.validate());
  if (lidar.period_s < sim.control_period_s)
    out.emplace_back("lidar.period_s must be >= sim.control_period_s");
  return out;
}

const char* to_string(VehicleSource s) {
  switch (s) {
    case VehicleSource::sim: return "sim";
    case VehicleSource::mavlink: return "mavlink";
    case VehicleSource::json: return "json";
  }
  return "?";
}

const char* to_string(Autopilot a) { return a == Autopilot::px4 ? "px4" : "ardupilot"; }
const char* to_string(RunMode m) { return m == RunMode::relay ? "relay" : "control"; }

std::optional<VehicleSource> parse_vehicle_source(std::string_view t) {
  if (t == "sim") return VehicleSource::sim;
  if (t == "mavlink") return VehicleSource::mavlink;
  if (t == "json") return VehicleSource::json;
  return std::nullopt;
}

std::optional<Autopilot> parse_autopilot(std::string_view t) {
  if (t == "ardupilot") return Autopilot::ardupilot;
  if (t == "px4") return Autopilot::px4;
  return std::nullopt;
}

std::optional<RunMode> parse_run_mode(std::string_view t) {
  if (t == "control") return RunMode::control;
  if (t == "relay") return RunMode::relay;
  return std::nullopt;
}

}  // namespace agv
