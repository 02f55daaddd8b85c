// Zones around a run (run_zones.hpp): the stored zones of a scenario, the route check, and the
// RunManager's breach alarms and actions: a vehicle whose body overlaps a keep-out zone raises
// zone_breach (blocking), one faster than a slow zone's limit zone_overspeed; for an external
// vehicle the zone's breach action is taken in the same step: stop_formation pauses its run (as a
// stop-all pauses one run), stop_vehicle holds that vehicle stopped until its alarm is
// acknowledged.
#include "server/runs/run_zones.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "server/core/clock.hpp"
#include "server/runs/active_run.hpp"
#include "server/runs/run_manager.hpp"
#include "server/scenario/zone_json.hpp"
#include "server/store/run_store.hpp"

namespace agv {

namespace {

std::string point_text(Vec2 p) {
  char text[64];
  std::snprintf(text, sizeof text, "(%.3g, %.3g)", p.x, p.y);
  return text;
}

}  // namespace

Result<std::vector<Zone>> stored_zones(RunStore& store, const std::string& name,
                                       const std::string& pointer) {
  std::vector<Zone> out;
  std::vector<Issue> issues;
  for (const ZoneRecord& rec : store.list_zones(name)) {
    Result<Zone> z = zone_from_json(rec.definition, "");
    if (z)
      out.push_back(std::move(*z));
    else
      issues.push_back({pointer, "stored zone '" + rec.name + "' of scenario '" + name +
                                     "' is not a valid zone: " + z.problem().issues[0].pointer +
                                     ": " + z.problem().issues[0].detail});
  }
  if (!issues.empty()) return Problem::of(Problem::Kind::invalid, "", std::move(issues));
  return out;
}

void merge_zones(World& world, std::vector<Zone> zones) {
  for (Zone& z : zones) {
    const auto same = std::find_if(world.zones.begin(), world.zones.end(),
                                   [&](const Zone& w) { return w.name == z.name; });
    if (same != world.zones.end())
      *same = std::move(z);
    else
      world.zones.push_back(std::move(z));
  }
}

Status check_route_against_zones(const StationScenario& s, const std::string& prefix) {
  const std::vector<Zone>& zones = s.world.zones;
  const auto lead = std::find_if(s.vehicles.begin(), s.vehicles.end(),
                                 [&](const VehicleSpec& v) { return v.id == s.mission.leader; });
  if (zones.empty() || lead == s.vehicles.end()) return Ok{};
  const double r = lead->body_radius_m;
  std::vector<Issue> issues;
  Vec2 from = lead->initial_pose.position();
  if (const Zone* z = keep_out_at(zones, from, r))
    issues.push_back({prefix + "/leader", "the leader starts at " + point_text(from) +
                                              " inside keep-out zone '" + z->name + "'"});
  // A route planned on a site map was planned with the keep-out zones burnt in (leader_route.hpp):
  // only its start can be inside one.
  const std::size_t legs = s.mission.route.empty() ? s.mission.waypoints.size() : 0;
  for (std::size_t i = 0; i < legs; ++i) {
    const Vec2 to = s.mission.waypoints[i];
    for (const Zone& z : zones)
      if (z.kind == ZoneKind::keep_out && segment_crosses_zone(z, from, to, r))
        issues.push_back({prefix + "/waypoints/" + std::to_string(i),
                          "the leader's leg from " + point_text(from) + " to this waypoint " +
                              point_text(to) + " crosses keep-out zone '" + z.name + "'"});
    from = to;
  }
  if (!issues.empty()) return Problem::of(Problem::Kind::invalid, "", std::move(issues));
  return Ok{};
}

void RunManager::zone_alarms(const Simulator& sim, ActiveRun& run) {
  const std::vector<Zone>& zones = sim.scenario().world.zones;
  if (zones.empty()) return;
  const std::vector<VehicleState>& vs = sim.vehicles();
  run.zone_breach.resize(vs.size());
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const VehicleState& v = vs[i];
    const Vec2 p = v.pose.position();
    const Zone* keep = keep_out_at(zones, p, v.body_radius_m);
    const double speed =
        std::abs(sim.is_external(i) ? sim.measured_velocity(i).v_mps : v.command.v_mps);
    const Zone* slow = slow_zone_at(zones, p, v.body_radius_m);
    if (slow != nullptr &&
        !(speed > slow->speed_limit_mps + options_.alarms.zone_speed_tolerance_mps))
      slow = nullptr;
    char text[200];
    std::snprintf(text, sizeof text, "vehicle %s at %s is inside keep-out zone '%s'", v.id.c_str(),
                  point_text(p).c_str(), keep != nullptr ? keep->name.c_str() : "");
    update_zone_alarm(sim, run, i, AlarmKind::zone_breach, keep, text);
    std::snprintf(text, sizeof text, "vehicle %s at %.2f m/s in slow zone '%s' (limit %.2f m/s)",
                  v.id.c_str(), speed, slow != nullptr ? slow->name.c_str() : "",
                  slow != nullptr ? slow->speed_limit_mps : 0.0);
    update_zone_alarm(sim, run, i, AlarmKind::zone_overspeed, slow, text);
  }
  release_held_vehicles(run, vs);
}

void RunManager::update_zone_alarm(const Simulator& sim, ActiveRun& run, std::size_t i,
                                   AlarmKind kind, const Zone* zone, const std::string& message) {
  ZoneBreach& b = run.zone_breach[i];
  bool& present = kind == AlarmKind::zone_breach ? b.keep_out : b.overspeed;
  const std::string& vehicle = sim.vehicles()[i].id;
  if (zone == nullptr) {
    if (present) clear_alarm(kind, run.id, vehicle);
    present = false;
    return;
  }
  if (present) return;
  present = true;
  raise_alarm(kind, run.id, vehicle, message);
  emit(run.id, sim.time(), to_string(kind), vehicle, message);
  if (sim.is_external(i)) take_breach_action(sim, run, i, *zone);
}

void RunManager::take_breach_action(const Simulator& sim, ActiveRun& run, std::size_t i,
                                    const Zone& zone) {
  const std::string& vehicle = sim.vehicles()[i].id;
  Fleet* fleet = options_.fleet;
  if (zone.breach_action == BreachAction::stop_vehicle) {
    run.zone_breach[i].held = true;
    if (fleet != nullptr) fleet->stop(vehicle);
    emit(run.id, sim.time(), "vehicle_stopped", vehicle,
         "zone '" + zone.name + "': vehicle " + vehicle +
             " held stopped until its zone alarm is acknowledged");
    return;
  }
  {
    std::lock_guard control(run.control_mutex);
    run.paused = true;
    run.resume = false;
    if (fleet != nullptr)
      for (const ExternalVehicle& x : run.external) fleet->stop(x.spec.id);
  }
  emit(run.id, sim.time(), "paused", vehicle,
       "zone '" + zone.name + "' breached by " + vehicle +
           ": every vehicle commanded to stop; acknowledge the alarm, then resume or cancel");
  spdlog::warn("run {}: zone '{}' breached by {}; run paused", run.id, zone.name, vehicle);
}

void RunManager::release_held_vehicles(ActiveRun& run, const std::vector<VehicleState>& vs) {
  const bool any_held = std::any_of(run.zone_breach.begin(), run.zone_breach.end(),
                                    [](const ZoneBreach& b) { return b.held; });
  if (!any_held) return;
  const std::vector<AlarmRecord> open = alarms_->open_alarms();
  for (std::size_t i = 0; i < vs.size(); ++i) {
    if (!run.zone_breach[i].held) continue;
    const AlarmSource source{run.id, vs[i].id};
    const bool waiting = std::any_of(open.begin(), open.end(), [&](const AlarmRecord& a) {
      return (a.kind == AlarmKind::zone_breach || a.kind == AlarmKind::zone_overspeed) &&
             a.source == source && AlarmStateMachine(a.state).needs_acknowledgement();
    });
    if (!waiting) run.zone_breach[i].held = false;
  }
}

}  // namespace agv
