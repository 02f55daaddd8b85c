// POST /routes/preview: the leader's route (control/route_planner.hpp) through a mission body's
// waypoints on its scenario's site map, inflated by the formation's footprint, around the
// scenario's keep-out zones (burnt into the map as occupied cells, control/zones.hpp). It changes
// nothing, so it needs no token. The prepared RouteMap is kept per (map, footprint, zones):
// preparing the warehouse takes tens of ms, a plan on a prepared map a few.
#include "server/api/route_preview.hpp"

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <utility>

#include "control/route_map.hpp"
#include "control/route_planner.hpp"
#include "control/zones.hpp"
#include "server/api/handlers.hpp"
#include "server/api/mission_body.hpp"
#include "server/runs/run_zones.hpp"
#include "server/scenario/zone_json.hpp"
#include "sim/site_map.hpp"

namespace agv::api {

using json = nlohmann::json;

namespace {

/// Prepared route maps by (map, footprint); an entry whose map has gone is dropped on the next
/// look-up of its key. At most kMaxEntries (then cleared): a station has few maps and formations.
class RouteMapCache {
 public:
  static constexpr std::size_t kMaxEntries = 32;

  std::shared_ptr<const RouteMap> get(const std::shared_ptr<const SiteMap>& map, double footprint,
                                      const std::vector<Zone>& zones) {
    const Key key{map.get(), footprint, zones_to_json(zones).dump()};
    {
      const std::lock_guard lock(mutex_);
      if (const auto it = entries_.find(key); it != entries_.end()) {
        if (it->second.map.lock() == map) return it->second.prepared;
        entries_.erase(it);
      }
    }
    RouteMapParams params;
    params.footprint_radius_m = footprint;
    auto prepared = std::make_shared<const RouteMap>(prepare(map->view(), params, zones));
    const std::lock_guard lock(mutex_);
    if (entries_.size() >= kMaxEntries) entries_.clear();
    entries_[key] = Entry{map, prepared};
    return prepared;
  }

 private:
  /// The map with the keep-out zones burnt in, prepared.
  static RouteMap prepare(const SiteGridView& grid, const RouteMapParams& params,
                          const std::vector<Zone>& zones) {
    if (zones.empty()) return RouteMap::prepare(grid, params);
    const std::vector<SiteCell> burnt = burn_keep_out_zones(grid, zones);
    SiteGridView view = grid;
    view.cells = burnt;
    return RouteMap::prepare(view, params);  // copies what it needs
  }

  using Key = std::tuple<const SiteMap*, double, std::string>;
  struct Entry {
    std::weak_ptr<const SiteMap> map;
    std::shared_ptr<const RouteMap> prepared;
  };
  std::mutex mutex_;
  std::map<Key, Entry> entries_;
};

RouteMapCache& route_maps() {
  static RouteMapCache cache;
  return cache;
}

json points_json(const std::vector<Vec2>& points) {
  json out = json::array();
  for (const Vec2& p : points) out.push_back({p.x, p.y});
  return out;
}

const VehicleSpec* vehicle(const StationScenario& s, const std::string& id) {
  const auto it = std::find_if(s.vehicles.begin(), s.vehicles.end(),
                               [&](const VehicleSpec& v) { return v.id == id; });
  return it == s.vehicles.end() ? nullptr : &*it;
}

/// When a keep-out zone is why the plan failed: " (keep-out zone 'name' ...)" for the first zone
/// the failed waypoint lies in or the straight leg to it crosses, inflated by the footprint;
/// "" when none does.
std::string zone_in_the_way(const StationScenario& s, Vec2 start, int waypoint, double footprint) {
  const std::vector<Vec2>& w = s.mission.waypoints;
  if (waypoint < 0 || static_cast<std::size_t>(waypoint) >= w.size()) return "";
  const auto k = static_cast<std::size_t>(waypoint);
  const Vec2 to = w[k];
  const Vec2 from = k == 0 ? start : w[k - 1];
  if (const Zone* z = keep_out_at(s.world.zones, to, footprint))
    return " (the waypoint lies in keep-out zone '" + z->name + "' with the formation's footprint)";
  for (const Zone& z : s.world.zones)
    if (z.kind == ZoneKind::keep_out && segment_crosses_zone(z, from, to, footprint))
      return " (keep-out zone '" + z.name + "' is in the way and no route goes around it)";
  return "";
}

}  // namespace

double formation_footprint_m(const StationScenario& s) {
  const VehicleSpec* lead = vehicle(s, s.mission.leader);
  double extent = 0.0;
  const std::vector<Vec2> slots = mission_follower_slots(s);
  for (std::size_t k = 0; k < slots.size() && k < s.mission.followers.size(); ++k) {
    const VehicleSpec* f = vehicle(s, s.mission.followers[k]);
    extent = std::max(extent, norm(slots[k]) + (f != nullptr ? f->body_radius_m : 0.0));
  }
  return (lead != nullptr ? lead->body_radius_m : 0.0) + extent;
}

ApiResponse preview_route(const ApiServices& api, const RequestContext& request) {
  const Result<MissionBody> mission = read_mission_body(api, request);
  if (!mission) return respond(mission.problem());
  const StationScenario& s = mission->scenario;
  // Without a map the leader drives straight legs: those are what must keep out of the zones.
  if (!s.world.map)
    if (Status legs = check_route_against_zones(s, ""); !legs) return respond(legs.problem());
  if (!s.world.map)
    return unprocessable({Issue{
        "/scenario", "scenario '" + s.name + "' has no site map (\"world\": {\"map\": ...})"}});
  const double footprint = formation_footprint_m(s);
  const std::shared_ptr<const RouteMap> map =
      route_maps().get(s.world.map, footprint, s.world.zones);
  if (!map->problem().empty()) return internal_error("route map: " + map->problem());
  const VehicleSpec* lead = vehicle(s, s.mission.leader);
  const RouteResult r =
      plan_route(*map, RoutePlannerParams{}, lead->initial_pose, s.mission.waypoints);
  if (!r.ok()) {
    const std::string pointer =
        r.waypoint < 0 ? std::string("/leader") : "/waypoints/" + std::to_string(r.waypoint);
    return unprocessable({Issue{
        pointer, std::string(to_string(r.error)) + ": " + r.message +
                     zone_in_the_way(s, lead->initial_pose.position(), r.waypoint, footprint)}});
  }
  json stops = json::array();
  for (const std::size_t i : r.route.stops) stops.push_back(i);
  json at_waypoints = json::array();
  for (const std::size_t i : r.route.waypoint_points) at_waypoints.push_back(i);
  return json_response(200, {{"scenario", s.name},
                             {"map", s.world.map_name},
                             {"leader", s.mission.leader},
                             {"footprint_radius_m", footprint},
                             {"points", points_json(r.route.points)},
                             {"length_m", r.route.length_m},
                             {"stops", stops},
                             {"waypoint_points", at_waypoints}});
}

}  // namespace agv::api
