// The leader's route on a scenario's site map: the clearance rule, the plan around the keep-out
// zones (burnt into the map as occupied cells, control/zones.hpp), and the prepared route maps
// kept per (map, clearance, zones) so that a plan on a known map costs a search, not the
// preparation (tens of ms on the warehouse, about a second on a 24 M-cell site).
#include "server/scenario/leader_route.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>

#include "control/route_map.hpp"
#include "control/zones.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "server/scenario/zone_json.hpp"
#include "sim/site_map.hpp"

namespace agv {

namespace {

/// Prepared route maps by (map, clearance, keep-out zones); an entry whose map has gone is dropped
/// on the next look-up of its key. At most kMaxEntries (then cleared): a station has few maps,
/// formations and zone sets.
class RouteMapCache {
 public:
  static constexpr std::size_t kMaxEntries = 32;

  std::shared_ptr<const RouteMap> get(const std::shared_ptr<const SiteMap>& map, double clearance,
                                      const std::vector<Zone>& zones) {
    const Key key{map.get(), clearance,
                  zones.empty() ? std::string() : zones_to_json(zones).dump()};
    {
      const std::lock_guard lock(mutex_);
      if (const auto it = entries_.find(key); it != entries_.end()) {
        if (it->second.map.lock() == map) return it->second.prepared;
        entries_.erase(it);
      }
    }
    RouteMapParams params;
    params.footprint_radius_m = clearance;
    auto prepared = std::make_shared<const RouteMap>(prepare(map->view(), params, zones));
    const std::lock_guard lock(mutex_);
    if (entries_.size() >= kMaxEntries) entries_.clear();
    entries_[key] = Entry{map, prepared};
    return prepared;
  }

 private:
  /// The map with the keep-out zones burnt in as occupied cells, prepared.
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

const VehicleSpec* vehicle(const Scenario& s, const std::string& id) {
  const auto it = std::find_if(s.vehicles.begin(), s.vehicles.end(),
                               [&](const VehicleSpec& v) { return v.id == id; });
  return it == s.vehicles.end() ? nullptr : &*it;
}

/// When a keep-out zone is why the plan failed: " (keep-out zone 'name' ...)" for the first zone
/// the failed waypoint lies in or the straight leg to it crosses, inflated by the clearance; ""
/// when none does.
std::string zone_in_the_way(const Scenario& s, Vec2 start, int waypoint, double clearance) {
  const std::vector<Vec2>& w = s.mission.waypoints;
  if (waypoint < 0 || static_cast<std::size_t>(waypoint) >= w.size()) return "";
  const auto k = static_cast<std::size_t>(waypoint);
  const Vec2 to = w[k];
  const Vec2 from = k == 0 ? start : w[k - 1];
  if (const Zone* z = keep_out_at(s.world.zones, to, clearance))
    return " (the waypoint lies in keep-out zone '" + z->name + "' with the route's clearance)";
  for (const Zone& z : s.world.zones)
    if (z.kind == ZoneKind::keep_out && segment_crosses_zone(z, from, to, clearance))
      return " (keep-out zone '" + z.name + "' is in the way and no route goes around it)";
  return "";
}

}  // namespace

double route_clearance_m(const Scenario& s) {
  const VehicleSpec* lead = vehicle(s, s.mission.leader);
  double half_width = lead != nullptr ? lead->body_radius_m : 0.0;
  const std::vector<Vec2> slots = mission_follower_slots(s);
  for (std::size_t k = 0; k < slots.size() && k < s.mission.followers.size(); ++k) {
    const VehicleSpec* f = vehicle(s, s.mission.followers[k]);
    half_width =
        std::max(half_width, std::abs(slots[k].y) + (f != nullptr ? f->body_radius_m : 0.0));
  }
  return half_width + kRouteMarginM;
}

Result<Route> plan_leader_route(const Scenario& s) {
  const VehicleSpec* lead = vehicle(s, s.mission.leader);
  if (!s.world.map || lead == nullptr)
    return Problem::of(Problem::Kind::internal, "plan_leader_route needs a map and a leader");
  const double clearance = route_clearance_m(s);
  const std::shared_ptr<const RouteMap> map =
      route_maps().get(s.world.map, clearance, s.world.zones);
  if (!map->problem().empty())
    return Problem::of(Problem::Kind::internal, "route map: " + map->problem());
  RouteResult r = plan_route(*map, RoutePlannerParams{}, lead->initial_pose, s.mission.waypoints);
  if (!r.ok()) {
    const std::string pointer = r.waypoint < 0 ? std::string("/mission/leader")
                                               : "/mission/waypoints/" + std::to_string(r.waypoint);
    return invalid_scenario(
        {{pointer, std::string(to_string(r.error)) + ": " + r.message +
                       zone_in_the_way(s, lead->initial_pose.position(), r.waypoint, clearance)}});
  }
  return std::move(r.route);
}

Status attach_leader_route(Scenario& s) {
  s.mission.route.clear();
  if (!s.world.map) return Ok{};
  Result<Route> r = plan_leader_route(s);
  if (!r) return std::move(r).take_problem();
  s.mission.route = std::move(r->points);
  return Ok{};
}

}  // namespace agv
