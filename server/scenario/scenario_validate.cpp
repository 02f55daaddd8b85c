// Semantic checks of a scenario however it was built (from a file, the REST API or code): ranges,
// geometry, placement, ids, vehicle sources, mission and topology, and every parameter group's
// ranges and orderings from the table next to its struct, plus the rules across groups (the lidar
// period against the control period) and the site map's (vehicles and waypoints clear of its
// occupied cells, the grid covering it). Every problem is reported at the JSON Pointer the value
// has in a scenario file.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "control/neighbour_grid.hpp"
#include "server/scenario/scenario_detail.hpp"
#include "sim/map_geometry.hpp"
#include "sim/occupancy_grid.hpp"
#include "sim/world.hpp"

namespace agv {
namespace scenario_detail {
namespace {

template <class T>
void check_fields(const std::string& path, Fields<T> fields, const T& v, Problems& p) {
  for (const auto& f : fields) {
    if (const ParamRange* r = f.violated(v))
      p.add(at_key(path, f.name), describe(*r, f.integer != nullptr));
  }
}

/// A struct's declared orderings, each on its second field: "must be > clamp_min (0.12)".
template <class T>
void check_orders(const std::string& path, Fields<T> fields, std::span<const ParamOrder<T>> orders,
                  const T& v, Problems& p) {
  auto in_range = [&](const char* name) {
    return std::any_of(fields.begin(), fields.end(), [&](const ParamField<T>& f) {
      return std::string_view(f.name) == name && f.admits(v);
    });
  };
  for (const auto& o : orders)
    if (in_range(o.first) && in_range(o.second) && !o.holds(v))
      p.add(at_key(path, o.second), std::string("must be ") + o.relation() + " " + o.bound_text() +
                                        " (" + fmt(o.bound(v)) + ")" + param_note(o.note));
}

// ---------------------------------------------------------------------------------------------
// Geometry for the placement checks: sim/world.hpp's, so that a scenario refused here is exactly
// one whose vehicles the simulator would see in contact at t = 0.

bool finite(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

/// Finite and non-empty; otherwise containment checks would only repeat the bounds' problem.
bool bounds_valid(const Bounds& b) {
  return std::isfinite(b.min_x_m) && std::isfinite(b.max_x_m) && std::isfinite(b.min_y_m) &&
         std::isfinite(b.max_y_m) && b.max_x_m > b.min_x_m && b.max_y_m > b.min_y_m;
}

/// A map cell as messages name it: "cell (ix, iy) at (x, y) m", the cell's centre.
std::string cell_text(const SiteMap& map, int ix, int iy) {
  return "cell (" + std::to_string(ix) + ", " + std::to_string(iy) + ") at (" +
         fmt(map.origin_x_m + (ix + 0.5) * map.resolution_m) + ", " +
         fmt(map.origin_y_m + (iy + 0.5) * map.resolution_m) + ") m";
}

/// A body of radius r at q is clear of the map's occupied cells (the simulator's collision
/// rule, sim/map_geometry.hpp); otherwise a problem at `path` naming the nearest cell.
void check_clear_of_map(const World& w, Vec2 q, double r, const std::string& path, Problems& p) {
  if (!w.map) return;
  const MapClearance c = map_clearance(*w.map, q, r);
  if (c.ix >= 0 && c.distance_m < r)
    p.add(path,
          "body (radius " + fmt(r) + " m) overlaps the occupied map " +
              cell_text(*w.map, c.ix, c.iy) + " of map " + in_quotes(w.map_name),
          "/world/map");
}

std::string bounds_text(const Bounds& b) {
  return "x in [" + fmt(b.min_x_m) + ", " + fmt(b.max_x_m) + "], y in [" + fmt(b.min_y_m) + ", " +
         fmt(b.max_y_m) + "]";
}

// ---------------------------------------------------------------------------------------------
// Semantic validation.

void check_finite_point(Vec2 v, const std::string& path, Problems& p) {
  if (!finite(v)) p.add(path, "coordinates must be finite numbers");
}

void check_positive(double v, const std::string& path, Problems& p) {
  if (!kPositive.admits(v)) p.add(path, describe(kPositive, false));
}
void check_non_negative(double v, const std::string& path, Problems& p) {
  if (!kNonNegative.admits(v)) p.add(path, describe(kNonNegative, false));
}

/// Vehicles and obstacles share one namespace of ids: id → the path of its first use.
using IdIndex = std::map<std::string, std::string>;

void check_id(const std::string& id, const std::string& path, IdIndex& ids, Problems& p) {
  if (id.empty()) {
    p.add(at_key(path, "id"), "must be a non-empty string");
    return;
  }
  const auto [it, fresh] = ids.emplace(id, at_key(path, "id"));
  if (!fresh)
    p.add(at_key(path, "id"),
          "duplicate id " + in_quotes(id) + " (first used at " + it->second + ")", it->second);
}

// ---------------------------------------------------------------------------------------------
// World.

void check_bounds(const Bounds& b, Problems& p) {
  const std::string bp = "/world/bounds";
  const std::pair<const char*, double> edges[] = {{"min_x_m", b.min_x_m},
                                                  {"min_y_m", b.min_y_m},
                                                  {"max_x_m", b.max_x_m},
                                                  {"max_y_m", b.max_y_m}};
  for (const auto& [name, v] : edges)
    if (!std::isfinite(v)) p.add(at_key(bp, name), describe(kAny, false));
  if (std::isfinite(b.min_x_m) && std::isfinite(b.max_x_m) && !(b.max_x_m > b.min_x_m))
    p.add(bp + "/max_x_m", "must be > min_x_m (" + fmt(b.min_x_m) + ")");
  if (std::isfinite(b.min_y_m) && std::isfinite(b.max_y_m) && !(b.max_y_m > b.min_y_m))
    p.add(bp + "/max_y_m", "must be > min_y_m (" + fmt(b.min_y_m) + ")");
}

void check_polygon(const Polygon& poly, const std::string& op, Problems& p) {
  const auto& v = poly.vertices;
  for (std::size_t k = 0; k < v.size(); ++k)
    check_finite_point(v[k], at_index(op + "/vertices", k), p);
  if (v.size() < 3) {
    p.add(op + "/vertices", "a polygon needs at least 3 vertices, got " + std::to_string(v.size()));
  } else if (std::all_of(v.begin(), v.end(), [](Vec2 q) { return finite(q); }) &&
             !(std::abs(polygon_area(v)) > 0.0)) {
    p.add(op + "/vertices", "polygon has zero area (all vertices on one line)");
  }
}

void check_obstacle(const StaticObstacle& o, const std::string& op, IdIndex& ids, Problems& p) {
  check_id(o.id, op, ids, p);
  if (const auto* c = std::get_if<Circle>(&o.shape)) {
    check_finite_point(c->center, op + "/center", p);
    check_positive(c->radius_m, op + "/radius_m", p);
  } else if (const auto* poly = std::get_if<Polygon>(&o.shape)) {
    check_polygon(*poly, op, p);
  } else {
    const auto& wall = std::get<Wall>(o.shape);
    check_finite_point(wall.a, op + "/from", p);
    check_finite_point(wall.b, op + "/to", p);
    if (finite(wall.a) && finite(wall.b) && !(norm(wall.b - wall.a) > 0.0))
      p.add(op, "wall has zero length ('from' equals 'to')");
    check_non_negative(wall.thickness_m, op + "/thickness_m", p);
  }
}

void check_dynamic_obstacle(const DynamicObstacle& d, const std::string& dp, IdIndex& ids,
                            Problems& p) {
  check_id(d.id, dp, ids, p);
  check_positive(d.radius_m, dp + "/radius_m", p);
  if (d.path.empty()) p.add(dp + "/path", "must contain at least one point");
  for (std::size_t k = 0; k < d.path.size(); ++k)
    check_finite_point(d.path[k], at_index(dp + "/path", k), p);
  check_non_negative(d.speed_mps, dp + "/speed_mps", p);
  check_non_negative(d.start_time_s, dp + "/start_time_s", p);
}

void validate_world(const World& w, Problems& p, IdIndex& ids) {
  check_bounds(w.bounds, p);
  for (std::size_t i = 0; i < w.obstacles.size(); ++i)
    check_obstacle(w.obstacles[i], at_index("/world/obstacles", i), ids, p);
  for (std::size_t i = 0; i < w.dynamic_obstacles.size(); ++i)
    check_dynamic_obstacle(w.dynamic_obstacles[i], at_index("/world/dynamic_obstacles", i), ids, p);
}

// ---------------------------------------------------------------------------------------------
// Vehicles.

/// Inside the bounds with the whole body, clear of every static obstacle (the simulator's
/// clearance) and of every dynamic obstacle's start point. Returns whether the vehicle has a
/// finite pose and radius, i.e. whether its pairwise checks apply.
bool check_placement(const StationScenario& s, std::size_t i, Problems& p) {
  const std::string vp = at_index("/vehicles", i);
  const VehicleSpec& v = s.vehicles[i];
  const Pose2& q = v.initial_pose;
  if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.theta)) {
    p.add(vp + "/pose", "must be finite numbers");
    return false;
  }
  if (!kPositive.admits(v.body_radius_m)) return false;
  const double r = v.body_radius_m;
  const Bounds b = world_bounds(s.world);
  if (bounds_valid(b) &&
      (q.x - r < b.min_x_m || q.x + r > b.max_x_m || q.y - r < b.min_y_m || q.y + r > b.max_y_m))
    p.add(vp + "/pose",
          "vehicle (body radius " + fmt(r) + " m) is outside the bounds (" + bounds_text(b) + ")",
          "/world/bounds");
  for (std::size_t k = 0; k < s.world.obstacles.size(); ++k) {
    const StaticObstacle& o = s.world.obstacles[k];
    // A polygon of fewer than 3 vertices is refused at its vertices; an overlap would echo it.
    const auto* poly = std::get_if<Polygon>(&o.shape);
    if (poly != nullptr && poly->vertices.size() < 3) continue;
    if (clearance(o.shape, q.position()) < r)
      p.add(vp + "/pose", "vehicle overlaps static obstacle " + in_quotes(o.id),
            at_index("/world/obstacles", k));
  }
  check_clear_of_map(s.world, q.position(), r, vp + "/pose", p);
  for (std::size_t k = 0; k < s.world.dynamic_obstacles.size(); ++k) {
    const DynamicObstacle& d = s.world.dynamic_obstacles[k];
    if (d.path.empty() || !finite(d.path.front())) continue;
    if (norm(q.position() - d.path.front()) < r + d.radius_m)
      p.add(vp + "/pose",
            "vehicle overlaps dynamic obstacle " + in_quotes(d.id) + " at its start point",
            at_index("/world/dynamic_obstacles", k));
  }
  return true;
}

/// MAVLink carries the origin as int32 1e-7 deg and int32 mm.
void check_gps_origin(const GpsOrigin& o, const std::string& vp, Problems& p) {
  if (!(o.lat_deg >= -90.0 && o.lat_deg <= 90.0))
    p.add(vp + "/gps_origin/lat_deg",
          "must be a latitude in degrees, -90..90, got " + fmt(o.lat_deg));
  if (!(o.lon_deg >= -180.0 && o.lon_deg <= 180.0))
    p.add(vp + "/gps_origin/lon_deg",
          "must be a longitude in degrees, -180..180, got " + fmt(o.lon_deg));
  if (!(o.alt_m >= -2000.0 && o.alt_m <= 2000000.0))
    p.add(
        vp + "/gps_origin/alt_m",
        "must be an altitude above mean sea level in metres, -2000..2000000, got " + fmt(o.alt_m));
}

/// A key that only means something for source `wanted`, given on a vehicle of another source.
void only_for_source(const VehicleSpec& v, const std::string& vp, const char* key,
                     const char* wanted, Problems& p) {
  p.add(vp + "/" + key,
        std::string("only used with source '") + wanted + "' (source is '" +
            enum_name(kVehicleSourceNames, v.source) + "')",
        vp + "/source");
}

/// A VDA 5050 vehicle's topic level (manufacturer, serial_number): non-empty, and none of the
/// characters MQTT reserves in a topic ('/' separates levels, '+' and '#' are wildcards).
void check_topic_level(const std::string& value, const std::string& pointer, Problems& p) {
  if (value.empty())
    p.add(pointer, "must be a non-empty string (a level of the vehicle's MQTT topics)");
  else if (value.find_first_of(std::string_view("/+#\0", 4)) != std::string::npos)
    p.add(pointer,
          "must not contain '/', '+', '#' or NUL (MQTT topic level), got " + in_quotes(value));
}

/// A VDA 5050 vehicle: manufacturer and serial number valid topic levels, the pair unique; other
/// sources must not carry them.
void check_vda5050(const VehicleSpec& v, const VehicleLink& l, const std::string& vp,
                   std::map<std::string, std::size_t>& addresses, std::size_t i, Problems& p) {
  if (v.source != VehicleSource::vda5050) {
    if (!l.manufacturer.empty()) only_for_source(v, vp, "manufacturer", "vda5050", p);
    if (!l.serial_number.empty()) only_for_source(v, vp, "serial_number", "vda5050", p);
    if (!l.map_id.empty()) only_for_source(v, vp, "map_id", "vda5050", p);
    return;
  }
  check_topic_level(l.manufacturer, vp + "/manufacturer", p);
  check_topic_level(l.serial_number, vp + "/serial_number", p);
  const std::string address = l.manufacturer + "/" + l.serial_number;
  if (const auto [it, fresh] = addresses.emplace(address, i); !fresh)
    p.add(vp + "/serial_number",
          "duplicate VDA 5050 vehicle " + in_quotes(address) + " (also used by " +
              at_index("/vehicles", it->second) + ")",
          at_index("/vehicles", it->second));
}

/// A MAVLink vehicle is keyed by its system id, a JSON vehicle by its body name, a VDA 5050
/// vehicle by its manufacturer and serial number: each unique.
void check_sources(const StationScenario& s, Problems& p) {
  const std::vector<VehicleSpec>& vs = s.vehicles;
  std::map<int, std::size_t> system_ids;
  std::map<std::string, std::size_t> bodies;
  std::map<std::string, std::size_t> vda_addresses;
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const std::string vp = at_index("/vehicles", i);
    const VehicleSpec& v = vs[i];
    const VehicleLink l = s.link_of(v.id);
    check_vda5050(v, l, vp, vda_addresses, i, p);
    if (v.source == VehicleSource::mavlink) {
      if (l.system_id < 1 || l.system_id > 255) {
        p.add(vp + "/system_id",
              "must be an integer 1..255 (the vehicle's MAVLink system id), got " +
                  std::to_string(l.system_id));
      } else if (const auto [it, fresh] = system_ids.emplace(l.system_id, i); !fresh) {
        const std::string other = at_index("/vehicles", it->second) + "/system_id";
        p.add(vp + "/system_id",
              "duplicate MAVLink system id " + std::to_string(l.system_id) + " (also at " + other +
                  ")",
              other);
      }
    } else {
      if (l.system_id != 0) only_for_source(v, vp, "system_id", "mavlink", p);
      if (l.autopilot != Autopilot::ardupilot) only_for_source(v, vp, "autopilot", "mavlink", p);
      if (l.gps_origin) only_for_source(v, vp, "gps_origin", "mavlink", p);
    }
    if (l.gps_origin) check_gps_origin(*l.gps_origin, vp, p);
    if (v.source == VehicleSource::json) {
      const std::string body = l.body.empty() ? v.id : l.body;
      if (body.empty()) continue;  // the empty id is reported with the ids
      if (const auto [it, fresh] = bodies.emplace(body, i); !fresh)
        p.add(vp + "/body",
              "duplicate JSON body " + in_quotes(body) + " (also used by " +
                  at_index("/vehicles", it->second) + ")",
              at_index("/vehicles", it->second));
    } else if (!l.body.empty()) {
      only_for_source(v, vp, "body", "json", p);
    }
  }
}

/// Every pair closer than the sum of its radii, j ascending and i < j ascending, found through
/// a hash grid of the placed vehicles (all pairs would be 5·10⁷ at 10,000 vehicles).
void check_vehicle_overlaps(const std::vector<VehicleSpec>& vs, const std::vector<bool>& placed,
                            Problems& p) {
  constexpr double kFar = std::numeric_limits<double>::quiet_NaN();  // not placed: in no cell
  std::vector<Vec2> at(vs.size());
  double max_radius = 0.0;
  for (std::size_t i = 0; i < vs.size(); ++i) {
    at[i] = placed[i] ? vs[i].initial_pose.position() : Vec2{kFar, kFar};
    if (placed[i] && std::isfinite(vs[i].body_radius_m))
      max_radius = std::max(max_radius, vs[i].body_radius_m);
  }
  const double reach = 2.0 * max_radius;
  if (!(reach > 0.0)) return;  // no body can overlap another
  NeighbourGrid grid;
  grid.build(at, reach);
  for (std::size_t j = 1; j < vs.size(); ++j) {
    if (!placed[j]) continue;
    grid.query(at[j], reach, [&](std::size_t i) {
      if (i >= j) return;
      const double dist = norm(vs[j].initial_pose.position() - vs[i].initial_pose.position());
      const double need = vs[i].body_radius_m + vs[j].body_radius_m;
      if (dist < need)
        p.add(at_index("/vehicles", j) + "/pose",
              "vehicle overlaps vehicle " + in_quotes(vs[i].id) + " (centre distance " + fmt(dist) +
                  " m < " + fmt(need) + " m, the sum of body radii)",
              at_index("/vehicles", i) + "/pose");
    });
  }
}

void validate_vehicles(const StationScenario& s, Problems& p, IdIndex& ids) {
  const auto& vs = s.vehicles;
  if (vs.empty()) p.add("/vehicles", "must contain at least one vehicle");
  std::vector<bool> placed(vs.size(), false);
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const std::string vp = at_index("/vehicles", i);
    check_id(vs[i].id, vp, ids, p);
    check_positive(vs[i].body_radius_m, vp + "/body_radius_m", p);
    placed[i] = check_placement(s, i, p);
  }
  check_sources(s, p);
  check_vehicle_overlaps(vs, placed, p);
}

// ---------------------------------------------------------------------------------------------
// Mission.

/// The path of the vehicle with this id ("/vehicles/2/id"), "" when there is none.
std::string vehicle_path(const StationScenario& s, const std::string& id) {
  for (std::size_t i = 0; i < s.vehicles.size(); ++i)
    if (s.vehicles[i].id == id) return at_index("/vehicles", i) + "/id";
  return {};
}

/// The leader and every follower name a vehicle; the leader is not a follower, no follower twice.
void check_roles(const StationScenario& s, Problems& p) {
  const MissionSpec& m = s.mission;
  if (m.leader.empty()) {
    p.add("/mission/leader", "must name a vehicle");
  } else if (vehicle_path(s, m.leader).empty()) {
    p.add("/mission/leader", "unknown vehicle id " + in_quotes(m.leader));
  }
  std::map<std::string, std::size_t> seen;
  for (std::size_t k = 0; k < m.followers.size(); ++k) {
    const std::string fp = at_index("/mission/followers", k);
    const std::string& id = m.followers[k];
    if (id.empty()) {
      p.add(fp, "must name a vehicle");
    } else if (vehicle_path(s, id).empty()) {
      p.add(fp, "unknown vehicle id " + in_quotes(id));
    } else if (id == m.leader) {
      p.add(fp, "the leader " + in_quotes(id) + " cannot also be a follower", "/mission/leader");
    }
    const auto [it, fresh] = seen.emplace(id, k);
    if (!fresh && !id.empty())
      p.add(fp,
            "duplicate follower " + in_quotes(id) + " (also at /mission/followers/" +
                std::to_string(it->second) + ")",
            at_index("/mission/followers", it->second));
  }
}

void check_formation(const MissionSpec& m, Problems& p) {
  const FormationSpec& f = m.formation;
  check_positive(f.spacing_m, "/mission/formation/spacing_m", p);
  for (std::size_t k = 0; k < f.offsets.size(); ++k)
    check_finite_point(f.offsets[k], at_index("/mission/formation/offsets", k), p);
  if (f.shape == FormationShape::custom && f.offsets.size() != m.followers.size()) {
    p.add(
        "/mission/formation/offsets",
        "a custom formation needs one offset per follower: " + std::to_string(m.followers.size()) +
            " followers, " + std::to_string(f.offsets.size()) + " offsets",
        "/mission/followers");
  } else if (f.shape != FormationShape::custom && !f.offsets.empty()) {
    p.add("/mission/formation/offsets",
          std::string("offsets are only used with shape 'custom' (shape is '") +
              enum_name(kFormationShapeNames, f.shape) + "')",
          "/mission/formation/shape");
  }
}

/// Vehicles reachable from index 0 along a_ij > 0 (j → i), breadth first.
std::vector<bool> reachable_from_leader(const std::vector<std::vector<double>>& a) {
  std::vector<bool> seen(a.size(), false);
  if (a.empty()) return seen;
  std::vector<std::size_t> queue{0};
  seen[0] = true;
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const std::size_t j = queue[q];
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!seen[i] && a[i][j] > 0.0) {
        seen[i] = true;
        queue.push_back(i);
      }
    }
  }
  return seen;
}

/// The entries of an n×n adjacency matrix; false when a row has the wrong length or an entry is
/// not a finite number >= 0 (then reachability is not judged).
bool check_adjacency_entries(const std::vector<std::vector<double>>& a, std::size_t n,
                             Problems& p) {
  const std::string tp = "/mission/topology/adjacency";
  bool rows_ok = true;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != n) {
      rows_ok = false;
      p.add(at_index(tp, i),
            "row must have " + std::to_string(n) + " entries, got " + std::to_string(a[i].size()),
            "/mission/followers");
      continue;
    }
    for (std::size_t j = 0; j < n; ++j) {
      const std::string ep = at_index(at_index(tp, i), j);
      if (!kNonNegative.admits(a[i][j])) {
        rows_ok = false;
        p.add(ep, describe(kNonNegative, false));
      } else if (i == j && a[i][j] != 0.0) {
        p.add(ep, "must be 0 (a vehicle does not receive from itself)");
      } else if (i == 0 && a[i][j] != 0.0) {
        p.add(ep, "must be 0 (the leader's row: the leader receives from no one)");
      }
    }
  }
  return rows_ok;
}

/// (1 + followers)² over [leader, followers...], with a spanning tree rooted at the leader.
/// Empty = star, always valid.
void check_topology(const MissionSpec& m, Problems& p) {
  const auto& a = m.adjacency;
  if (a.empty()) return;
  const std::size_t n = 1 + m.followers.size();
  if (a.size() != n) {
    p.add("/mission/topology/adjacency",
          "must be " + std::to_string(n) + "x" + std::to_string(n) +
              " over [leader, followers...], got " + std::to_string(a.size()) + " rows",
          "/mission/followers");
    return;
  }
  if (!check_adjacency_entries(a, n, p)) return;
  const std::vector<bool> seen_from_leader = reachable_from_leader(a);
  std::string missing;
  for (std::size_t i = 1; i < n; ++i)
    if (!seen_from_leader[i])
      missing += (missing.empty() ? "" : ", ") + in_quotes(m.followers[i - 1]);
  if (!missing.empty())
    p.add("/mission/topology", "no spanning tree rooted at the leader " + in_quotes(m.leader) +
                                   ": not reachable from it: " + missing);
}

/// Relay mode sends the mission to the leader, so the leader must be an external vehicle.
void check_relay_leader(const StationScenario& s, Problems& p) {
  const MissionSpec& m = s.mission;
  if (m.mode != RunMode::relay || vehicle_path(s, m.leader).empty()) return;
  for (const VehicleSpec& v : s.vehicles)
    if (v.id == m.leader && v.source == VehicleSource::sim)
      p.add("/mission/mode",
            "relay mode needs an external leader (source 'mavlink' or 'json'); the leader " +
                in_quotes(m.leader) + " is simulated",
            vehicle_path(s, m.leader));
}

/// At least one waypoint, each inside the bounds (grown to the map) and, with a map, on it and
/// not in an occupied cell; a speed the vehicles can drive.
void check_route(const StationScenario& s, Problems& p) {
  const MissionSpec& m = s.mission;
  if (m.waypoints.empty()) p.add("/mission/waypoints", "must contain at least one waypoint");
  const Bounds b = world_bounds(s.world);
  for (std::size_t k = 0; k < m.waypoints.size(); ++k) {
    const std::string wp = at_index("/mission/waypoints", k);
    if (!finite(m.waypoints[k])) {
      p.add(wp, "coordinates must be finite numbers");
    } else if (bounds_valid(b) && !b.contains(m.waypoints[k])) {
      p.add(wp, "waypoint is outside the bounds (" + bounds_text(b) + ")", "/world/bounds");
    } else if (s.world.map && !map_extent(*s.world.map).contains(m.waypoints[k])) {
      p.add(wp,
            "waypoint is off the map " + in_quotes(s.world.map_name) + " (" +
                bounds_text(map_extent(*s.world.map)) + ")",
            "/world/map");
    } else if (s.world.map && s.world.map->occupied_at(m.waypoints[k].x, m.waypoints[k].y)) {
      const SiteMap& map = *s.world.map;
      const Vec2 q = m.waypoints[k];
      p.add(wp,
            "waypoint lies in the occupied map " +
                cell_text(map, static_cast<int>((q.x - map.origin_x_m) / map.resolution_m),
                          static_cast<int>((q.y - map.origin_y_m) / map.resolution_m)) +
                " of map " + in_quotes(s.world.map_name),
            "/world/map");
    }
  }
  if (!kPositive.admits(m.speed_mps)) {
    p.add("/mission/speed_mps", describe(kPositive, false));
  } else if (m.speed_mps > s.params.drive.max_speed_mps) {
    p.add("/mission/speed_mps",
          "must be <= max_speed_mps (" + fmt(s.params.drive.max_speed_mps) + ")",
          "/params/drive/max_speed_mps");
  }
}

void validate_mission(const StationScenario& s, Problems& p) {
  check_roles(s, p);
  check_formation(s.mission, p);
  check_topology(s.mission, p);
  check_relay_leader(s, p);
  check_route(s, p);
}

void validate_params(const Parameters& q, Problems& p) {
  check_fields("/params/drive", drive_fields(), q.drive, p);
  check_fields("/params/smc", smc_fields(), q.smc, p);
  check_fields("/params/vfh", vfh_fields(), q.vfh, p);
  check_fields("/params/repulsion", repulsion_fields(), q.repulsion, p);
  check_fields("/params/guidance", guidance_fields(), q.guidance, p);
  check_fields("/params/recovery", recovery_fields(), q.recovery, p);
  check_fields("/params/lidar", lidar_fields(), q.lidar, p);
  check_fields("/params/grid", grid_fields(), q.grid, p);
  check_fields("/params/sim", sim_fields(), q.sim, p);

  // Orderings between fields of one group (reported on the second field).
  check_orders<VfhParams>("/params/vfh", vfh_fields(), kVfhOrders, q.vfh, p);
  check_orders<RepulsionParams>("/params/repulsion", repulsion_fields(), kRepulsionOrders,
                                q.repulsion, p);
  check_orders<GuidanceParams>("/params/guidance", guidance_fields(), kGuidanceOrders, q.guidance,
                               p);
  check_orders<LidarParams>("/params/lidar", lidar_fields(), kLidarOrders, q.lidar, p);
  check_orders<GridParams>("/params/grid", grid_fields(), kGridOrders, q.grid, p);

  // Rules across groups and shapes no range can state.
  const std::string window = "/params/vfh/window_cells";
  if (!p.has_path(window) && !vfh_window_cells_ok(q.vfh.window_cells))
    p.add(window, kVfhWindowCellsRule);
  // The simulator scans on control steps: a lidar faster than the control loop cannot be met.
  const std::string lidar_period = "/params/lidar/period_s";
  const std::string control_period = "/params/sim/control_period_s";
  if (!p.has_path(lidar_period) && !p.has_path(control_period) &&
      q.lidar.period_s < q.sim.control_period_s)
    p.add(lidar_period, "must be >= sim.control_period_s (" + fmt(q.sim.control_period_s) + ")",
          control_period);
}

}  // namespace

/// The simulator's grid must fit the world at the grid's resolution (OccupancyGrid's own rule).
/// With a map, the grid covers the map too (world_bounds): when the bounds alone fit, the map is
/// the one too big, and the problem is at /world/map.
void check_grid_fits(const StationScenario& s, Problems& p) {
  // Problems already found in the bounds or the grid parameters are the cause: say only those.
  for (const auto& f : p.findings)
    if (f.path.starts_with("/world/bounds") || f.path.starts_with("/params/grid")) return;
  const std::string why = OccupancyGrid::why_not(world_bounds(s.world), s.params.grid);
  if (why.empty()) return;
  const bool map_too_big =
      s.world.map && OccupancyGrid::why_not(s.world.bounds, s.params.grid).empty();
  p.add(map_too_big ? "/world/map" : "/world/bounds",
        why + " at params.grid.resolution_m " + fmt(s.params.grid.resolution_m) +
            (map_too_big ? " m: the map is too large for the simulator's grid"
                         : " m: make the world smaller or the cells larger"),
        "/params/grid/resolution_m");
}

/// A map name must have been resolved (the reader reports why not at /world/map).
void check_map_resolved(const World& w, Problems& p) {
  if (!w.map_name.empty() && !w.map && !p.has_path("/world/map"))
    p.add("/world/map", "map " + in_quotes(w.map_name) + " was not found");
}

void validate_into(const StationScenario& s, Problems& p) {
  IdIndex ids;
  validate_world(s.world, p, ids);
  check_map_resolved(s.world, p);
  validate_vehicles(s, p, ids);
  validate_mission(s, p);
  validate_params(s.params, p);
  check_grid_fits(s, p);
}

}  // namespace scenario_detail

Status validate_scenario(const StationScenario& s) {
  scenario_detail::Problems p;
  scenario_detail::validate_into(s, p);
  if (p.findings.empty()) return Ok{};
  return invalid_scenario(scenario_detail::to_issues(std::move(p.findings)));
}

}  // namespace agv
