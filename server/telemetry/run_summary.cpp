#include "server/telemetry/run_summary.hpp"

#include <cmath>
#include <cstdio>

namespace agv {

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {
nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}
nlohmann::json motion_json(const MotionQuality& q) {
  return {{"mode_changes", q.mode_changes},
          {"quick_mode_changes", q.quick_mode_changes},
          {"turn_rate_reversals", q.turn_reversals},
          {"peak_linear_accel_mps2", q.peak_linear_accel_mps2},
          {"peak_angular_accel_radps2", q.peak_angular_accel_radps2},
          {"rms_angular_accel_radps2", q.rms_angular_accel_radps2()}};
}
}  // namespace

std::optional<std::string> formation_failure(const Simulator& sim) {
  const RunMetrics& m = sim.metrics();
  if (m.out_of_formation.empty()) return std::nullopt;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", sim.scenario().params.sim.settle_time_s);
  std::string w = std::string("formation not restored within the settle time (") + buf + " s):";
  const char* sep = " ";
  for (const FormationMiss& f : m.out_of_formation) {
    std::snprintf(buf, sizeof buf, "%.3g", f.error_m);
    w += sep + f.vehicle + " " + buf + " m from its slot";
    sep = ", ";
  }
  return w;
}

nlohmann::json motion_summary_json(const Simulator& sim) {
  nlohmann::json per_vehicle = nlohmann::json::object();
  for (std::size_t i = 0; i < sim.vehicles().size(); ++i)
    per_vehicle[sim.vehicles()[i].id] = motion_json(sim.motion(i));
  return {{"total", motion_json(sim.motion_total())}, {"vehicles", per_vehicle}};
}

nlohmann::json summary_json(const Simulator& sim, double wall_time_s) {
  const RunMetrics& m = sim.metrics();
  nlohmann::json j;
  j["scenario"] = sim.scenario().name;
  j["seed"] = sim.scenario().seed;
  j["vehicles"] = sim.vehicles().size();
  j["goal_reached"] = m.goal_reached;
  j["collisions"] = m.collisions;
  j["min_inter_agv_distance_m"] = finite_or_null(m.min_inter_agv_distance_m);
  j["min_obstacle_clearance_m"] = finite_or_null(m.min_obstacle_clearance_m);
  j["formation_rms_error_m"] = m.formation_rms_error_m;
  j["final_formation_error_m"] = m.final_formation_error_m;
  nlohmann::json misses = nlohmann::json::array();
  for (const FormationMiss& f : m.out_of_formation)
    misses.push_back({{"vehicle", f.vehicle}, {"error_m", f.error_m}});
  j["out_of_formation"] = std::move(misses);
  j["motion"] = motion_summary_json(sim);
  j["no_free_direction_events"] = m.no_free_direction_events;
  j["steps"] = m.steps;
  j["sim_time_s"] = m.sim_time_s;
  j["wall_time_s"] = wall_time_s;
  j["real_time_factor"] = wall_time_s > 0.0 ? m.sim_time_s / wall_time_s : 0.0;
  j["state_hash"] = hash_hex(m.state_hash);
  return j;
}

}  // namespace agv
