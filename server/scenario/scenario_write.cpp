// Writing a scenario: agv::Scenario → the JSON document parse_scenario reads back to the same
// scenario (every field and parameter spelled out).
#include "server/scenario/scenario_detail.hpp"
#include "server/scenario/zone_json.hpp"

namespace agv {
namespace {

using namespace scenario_detail;

template <class T>
void write_fields(json& out, Fields<T> fields, const T& v) {
  for (const auto& f : fields) {
    if (f.boolean != nullptr) {
      out[f.name] = v.*f.boolean;
    } else if (f.real != nullptr) {
      out[f.name] = v.*f.real;
    } else {
      out[f.name] = v.*f.integer;
    }
  }
}

json point(Vec2 v) { return json::array({v.x, v.y}); }
json points(const std::vector<Vec2>& v) {
  json a = json::array();
  for (const Vec2& q : v) a.push_back(point(q));
  return a;
}

json obstacle_to_json(const StaticObstacle& o) {
  if (const auto* c = std::get_if<Circle>(&o.shape))
    return {
        {"id", o.id}, {"type", "circle"}, {"center", point(c->center)}, {"radius_m", c->radius_m}};
  if (const auto* poly = std::get_if<Polygon>(&o.shape))
    return {{"id", o.id}, {"type", "polygon"}, {"vertices", points(poly->vertices)}};
  const auto& w = std::get<Wall>(o.shape);
  return {{"id", o.id},
          {"type", "wall"},
          {"from", point(w.a)},
          {"to", point(w.b)},
          {"thickness_m", w.thickness_m}};
}

json dynamic_obstacle_to_json(const DynamicObstacle& d) {
  return {{"id", d.id},
          {"radius_m", d.radius_m},
          {"path", points(d.path)},
          {"speed_mps", d.speed_mps},
          {"start_time_s", d.start_time_s},
          {"loop", d.loop}};
}

json world_to_json(const World& w) {
  json obstacles = json::array();
  for (const StaticObstacle& o : w.obstacles) obstacles.push_back(obstacle_to_json(o));
  json dynamic = json::array();
  for (const DynamicObstacle& d : w.dynamic_obstacles)
    dynamic.push_back(dynamic_obstacle_to_json(d));
  const Bounds& b = w.bounds;
  json out = {{"bounds",
               {{"min_x_m", b.min_x_m},
                {"min_y_m", b.min_y_m},
                {"max_x_m", b.max_x_m},
                {"max_y_m", b.max_y_m}}},
              {"obstacles", obstacles},
              {"dynamic_obstacles", dynamic}};
  if (!w.map_name.empty()) out["map"] = w.map_name;  // only with a map: old dumps stay the same
  if (!w.zones.empty()) out["zones"] = zones_to_json(w.zones);  // likewise
  return out;
}

json vehicle_to_json(const VehicleSpec& v, const VehicleLink& l) {
  json jv = {{"id", v.id},
             {"pose", json::array({v.initial_pose.x, v.initial_pose.y, v.initial_pose.theta})},
             {"body_radius_m", v.body_radius_m},
             {"source", enum_name(kVehicleSourceNames, v.source)}};
  // The protocol keys only where they mean something (elsewhere the loader refuses them).
  if (v.source == VehicleSource::mavlink) {
    jv["system_id"] = l.system_id;
    jv["autopilot"] = enum_name(kAutopilotNames, l.autopilot);
    if (l.gps_origin)
      jv["gps_origin"] = {{"lat_deg", l.gps_origin->lat_deg},
                          {"lon_deg", l.gps_origin->lon_deg},
                          {"alt_m", l.gps_origin->alt_m}};
  }
  if (v.source == VehicleSource::json) jv["body"] = l.body.empty() ? v.id : l.body;
  if (v.source == VehicleSource::vda5050) {
    jv["manufacturer"] = l.manufacturer;
    jv["serial_number"] = l.serial_number;
    if (!l.map_id.empty()) jv["map_id"] = l.map_id;
  }
  return jv;
}

json params_to_json(const Parameters& q) {
  json params = json::object();
  write_fields(params["drive"], drive_fields(), q.drive);
  write_fields(params["smc"], smc_fields(), q.smc);
  params["smc"]["law"] = enum_name(kSwitchingLawNames, q.smc.law);
  write_fields(params["vfh"], vfh_fields(), q.vfh);
  params["vfh"]["variant"] = enum_name(kVfhVariantNames, q.vfh.variant);
  write_fields(params["repulsion"], repulsion_fields(), q.repulsion);
  write_fields(params["guidance"], guidance_fields(), q.guidance);
  write_fields(params["recovery"], recovery_fields(), q.recovery);
  write_fields(params["lidar"], lidar_fields(), q.lidar);
  write_fields(params["grid"], grid_fields(), q.grid);
  write_fields(params["sim"], sim_fields(), q.sim);
  return params;
}

}  // namespace

json mission_to_json(const MissionSpec& m) {
  json adjacency = json::array();
  for (const auto& row : m.adjacency) adjacency.push_back(row);
  return {{"leader", m.leader},
          {"followers", m.followers},
          {"formation",
           {{"shape", enum_name(kFormationShapeNames, m.formation.shape)},
            {"spacing_m", m.formation.spacing_m},
            {"offsets", points(m.formation.offsets)},
            {"assignment", enum_name(kSlotAssignmentNames, m.formation.assignment)}}},
          {"topology", {{"adjacency", adjacency}}},
          {"waypoints", points(m.waypoints)},
          {"speed_mps", m.speed_mps},
          {"mode", enum_name(kRunModeNames, m.mode)}};
}

json scenario_to_json(const StationScenario& s) {
  json vehicles = json::array();
  for (const VehicleSpec& v : s.vehicles) vehicles.push_back(vehicle_to_json(v, s.link_of(v.id)));
  return {{"name", s.name},
          {"description", s.description},
          {"seed", s.seed},
          {"world", world_to_json(s.world)},
          {"vehicles", vehicles},
          {"mission", mission_to_json(s.mission)},
          {"params", params_to_json(s.params)}};
}

}  // namespace agv
