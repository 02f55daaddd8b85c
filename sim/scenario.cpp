#include "sim/scenario.hpp"

#include <cmath>
#include <stdexcept>

namespace agv {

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
  return check_params<LidarParams>(*this, kLidarFields, kLidarOrders);
}

std::vector<std::string> SimParams::validate() const {
  return check_params<SimParams>(*this, kSimFields);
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
  add("recovery", recovery.validate());
  add("lidar", lidar.validate());
  add("grid", grid.validate());
  add("sim", sim.validate());
  if (lidar.period_s < sim.control_period_s)
    out.emplace_back("lidar.period_s must be >= sim.control_period_s");
  return out;
}

const char* to_string(VehicleSource s) { return enum_name(kVehicleSourceNames, s, "unknown"); }

const char* to_string(RunMode m) { return enum_name(kRunModeNames, m, "control"); }

std::optional<VehicleSource> parse_vehicle_source(std::string_view t) {
  return enum_parse(kVehicleSourceNames, t);
}

std::optional<RunMode> parse_run_mode(std::string_view t) { return enum_parse(kRunModeNames, t); }

}  // namespace agv
