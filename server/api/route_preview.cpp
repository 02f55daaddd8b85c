// POST /routes/preview: the leader's route (server/scenario/leader_route.hpp) through a mission
// body's waypoints on its scenario's site map, kept the route clearance from every obstacle and
// around the scenario's keep-out zones; without a map, its straight legs checked against them. It
// changes nothing, so it needs no token. Reading the body resolves the mission as a dispatch does
// (the loader plans the route then, so an unreachable waypoint is the same 422 at
// /waypoints/<k>); the plan here is that same plan, on the same prepared map.
#include "server/api/route_preview.hpp"

#include "server/api/handlers.hpp"
#include "server/api/mission_body.hpp"
#include "server/api/views.hpp"
#include "server/runs/run_zones.hpp"
#include "server/scenario/leader_route.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse preview_route(const ApiServices& api, const RequestContext& request) {
  const Result<MissionBody> mission = read_mission_body(api, request);
  if (!mission) return respond(mission.problem());
  const StationScenario& s = mission->scenario;
  // As a dispatch checks: straight legs against the keep-out zones (a map's route avoids them).
  if (Status legs = check_route_against_zones(s, ""); !legs) return respond(legs.problem());
  if (!s.world.map)
    return unprocessable({Issue{
        "/scenario", "scenario '" + s.name + "' has no site map (\"world\": {\"map\": ...})"}});
  const Result<agv::Route> r = plan_leader_route(s);
  if (!r) return respond(r.problem());
  json stops = json::array();
  for (const std::size_t i : r->stops) stops.push_back(i);
  json at_waypoints = json::array();
  for (const std::size_t i : r->waypoint_points) at_waypoints.push_back(i);
  return json_response(200, {{"scenario", s.name},
                             {"map", s.world.map_name},
                             {"leader", s.mission.leader},
                             {"footprint_radius_m", route_clearance_m(s)},
                             {"points", points_json(r->points)},
                             {"length_m", r->length_m},
                             {"stops", stops},
                             {"waypoint_points", at_waypoints}});
}

}  // namespace agv::api
