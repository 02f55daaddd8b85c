// POST /routes/preview: the leader's route (control/route_planner.hpp) through a mission body's
// waypoints on its scenario's site map, inflated by the formation's footprint. It changes
// nothing, so it needs no token. The prepared RouteMap is kept per (map, footprint): preparing
// the warehouse takes tens of ms, a plan on a prepared map a few.
#include "server/api/route_preview.hpp"

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

#include "control/route_map.hpp"
#include "control/route_planner.hpp"
#include "server/api/handlers.hpp"
#include "server/api/mission_body.hpp"
#include "sim/site_map.hpp"

namespace agv::api {

using json = nlohmann::json;

namespace {

/// Prepared route maps by (map, footprint); an entry whose map has gone is dropped on the next
/// look-up of its key. At most kMaxEntries (then cleared): a station has few maps and formations.
class RouteMapCache {
 public:
  static constexpr std::size_t kMaxEntries = 32;

  std::shared_ptr<const RouteMap> get(const std::shared_ptr<const SiteMap>& map, double footprint) {
    const Key key{map.get(), footprint};
    {
      const std::lock_guard lock(mutex_);
      if (const auto it = entries_.find(key); it != entries_.end()) {
        if (it->second.map.lock() == map) return it->second.prepared;
        entries_.erase(it);
      }
    }
    RouteMapParams params;
    params.footprint_radius_m = footprint;
    auto prepared = std::make_shared<const RouteMap>(RouteMap::prepare(map->view(), params));
    const std::lock_guard lock(mutex_);
    if (entries_.size() >= kMaxEntries) entries_.clear();
    entries_[key] = Entry{map, prepared};
    return prepared;
  }

 private:
  using Key = std::pair<const SiteMap*, double>;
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
  if (!s.world.map)
    return unprocessable({Issue{
        "/scenario", "scenario '" + s.name + "' has no site map (\"world\": {\"map\": ...})"}});
  const double footprint = formation_footprint_m(s);
  const std::shared_ptr<const RouteMap> map = route_maps().get(s.world.map, footprint);
  if (!map->problem().empty()) return internal_error("route map: " + map->problem());
  const VehicleSpec* lead = vehicle(s, s.mission.leader);
  const RouteResult r =
      plan_route(*map, RoutePlannerParams{}, lead->initial_pose, s.mission.waypoints);
  if (!r.ok()) {
    const std::string pointer =
        r.waypoint < 0 ? std::string("/leader") : "/waypoints/" + std::to_string(r.waypoint);
    return unprocessable({Issue{pointer, std::string(to_string(r.error)) + ": " + r.message}});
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
