// Zones around a run (run_zones.hpp): the stored zones of a scenario and the route check.
#include "server/runs/run_zones.hpp"

#include <algorithm>
#include <cstdio>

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
  for (std::size_t i = 0; i < s.mission.waypoints.size(); ++i) {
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

}  // namespace agv
