// Reading a scenario file: JSON text or document → agv::Scenario, overlaid key by key on a base
// scenario, every mistake reported at its JSON Pointer, then the semantic checks of
// scenario_validate.cpp. Entry points: parse_scenario, parse_scenario_json, load_scenario_file,
// apply_mission_json.
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "server/core/json_depth.hpp"
#include "server/core/json_parse.hpp"
#include "server/scenario/leader_route.hpp"
#include "server/scenario/map_catalog.hpp"
#include "server/scenario/scenario_detail.hpp"
#include "server/scenario/zone_json.hpp"

namespace agv {
namespace {

using namespace scenario_detail;

const char* kind(const json& j) { return j.type_name(); }

// ---------------------------------------------------------------------------------------------
// Value readers: report and return false on a wrong type; write `out` only on success.

bool read_number(const json& j, const std::string& path, Problems& p, double& out) {
  if (!j.is_number()) {
    p.fail(path, std::string("expected a number, got ") + kind(j));
    return false;
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {  // unreachable from text (the parser rejects 1e999), not from json
    p.fail(path, "must be a finite number");
    return false;
  }
  out = v;
  return true;
}

bool read_int(const json& j, const std::string& path, Problems& p, int& out) {
  if (!j.is_number_integer()) {
    p.fail(path, std::string("expected an integer, got ") +
                     (j.is_number_float() ? "a number with a fraction or exponent" : kind(j)));
    return false;
  }
  const bool fits =
      j.is_number_unsigned()
          ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<int>::max())
          : (j.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
             j.get<std::int64_t>() <= std::numeric_limits<int>::max());
  if (!fits) {
    p.fail(path, "integer out of range");
    return false;
  }
  out = j.is_number_unsigned() ? static_cast<int>(j.get<std::uint64_t>())
                               : static_cast<int>(j.get<std::int64_t>());
  return true;
}

bool read_string(const json& j, const std::string& path, Problems& p, std::string& out) {
  if (!j.is_string()) {
    p.fail(path, std::string("expected a string, got ") + kind(j));
    return false;
  }
  out = j.get<std::string>();
  return true;
}

bool read_bool(const json& j, const std::string& path, Problems& p, bool& out) {
  if (!j.is_boolean()) {
    p.fail(path, std::string("expected a boolean, got ") + kind(j));
    return false;
  }
  out = j.get<bool>();
  return true;
}

bool read_seed(const json& j, const std::string& path, Problems& p, std::uint64_t& out) {
  if (j.is_number_unsigned()) {
    out = j.get<std::uint64_t>();
    return true;
  }
  if (j.is_number_integer() && j.get<std::int64_t>() >= 0) {
    out = static_cast<std::uint64_t>(j.get<std::int64_t>());
    return true;
  }
  if (j.is_number()) {
    p.fail(path, "must be a non-negative integer");
  } else {
    p.fail(path, std::string("expected a non-negative integer, got ") + kind(j));
  }
  return false;
}

bool read_array(const json& j, const std::string& path, Problems& p) {
  if (!j.is_array()) {
    p.fail(path, std::string("expected an array, got ") + kind(j));
    return false;
  }
  return true;
}

/// A fixed-size array of numbers ([x, y] or [x, y, theta]).
bool read_tuple(const json& j, const std::string& path, Problems& p, std::size_t n,
                const char* what, double* out) {
  if (!j.is_array() || j.size() != n) {
    p.fail(path, std::string("expected ") + what + ", got " +
                     (j.is_array() ? "an array of " + std::to_string(j.size()) : kind(j)));
    return false;
  }
  bool ok = true;
  std::vector<double> v(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) ok = read_number(j[i], at_index(path, i), p, v[i]) && ok;
  if (ok) std::copy(v.begin(), v.end(), out);
  return ok;
}

bool read_vec2(const json& j, const std::string& path, Problems& p, Vec2& out) {
  double v[2];
  if (!read_tuple(j, path, p, 2, "a point [x, y]", v)) return false;
  out = {v[0], v[1]};
  return true;
}

bool read_pose(const json& j, const std::string& path, Problems& p, Pose2& out) {
  double v[3];
  if (!read_tuple(j, path, p, 3, "a pose [x, y, theta_rad]", v)) return false;
  out = {v[0], v[1], v[2]};
  return true;
}

bool read_points(const json& j, const std::string& path, Problems& p, std::vector<Vec2>& out) {
  if (!read_array(j, path, p)) return false;
  std::vector<Vec2> pts(j.size());
  bool ok = true;
  for (std::size_t i = 0; i < j.size(); ++i)
    ok = read_vec2(j[i], at_index(path, i), p, pts[i]) && ok;
  if (ok) out = std::move(pts);
  return ok;
}

/// Checks that `j` is an object and reports every key not in `keys`.
bool read_object(const json& j, const std::string& path, Problems& p,
                 std::initializer_list<std::string_view> keys) {
  if (!j.is_object()) {
    p.fail(path, std::string("expected an object, got ") + kind(j));
    return false;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(keys.begin(), keys.end(), std::string_view(it.key())) == keys.end())
      p.add(at_key(path, it.key()), "unknown key " + in_quotes(it.key()));
  }
  return true;
}

const json* member(const json& obj, const char* key) {
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

/// A key that has no usable default: reported at the object, the key's own path marked broken.
const json* required(const json& obj, const std::string& path, const char* key, Problems& p) {
  const json* m = member(obj, key);
  if (m == nullptr) {
    p.broken.push_back(at_key(path, key));
    p.add(path, std::string("missing required key ") + in_quotes(key));
  }
  return m;
}

template <class E, std::size_t N>
bool read_enum(const json& j, const std::string& path, Problems& p, const char* what,
               const EnumName<E> (&table)[N], E& out) {
  std::string s;
  if (!read_string(j, path, p, s)) return false;
  for (const auto& e : table) {
    if (s == e.name) {
      out = e.value;
      return true;
    }
  }
  std::string expected;
  for (const auto& e : table) expected += (expected.empty() ? "" : ", ") + std::string(e.name);
  p.fail(path, std::string("unknown ") + what + " " + in_quotes(s) +
                   " (expected one of: " + expected + ")");
  return false;
}

template <class T>
void read_fields(const json& obj, const std::string& path, Problems& p, Fields<T> fields, T& out) {
  for (const auto& f : fields) {
    const json* m = member(obj, f.name);
    if (m == nullptr) continue;
    if (f.boolean != nullptr) {
      bool v;
      if (read_bool(*m, at_key(path, f.name), p, v)) out.*f.boolean = v;
    } else if (f.real != nullptr) {
      double v;
      if (read_number(*m, at_key(path, f.name), p, v)) out.*f.real = v;
    } else {
      int v;
      if (read_int(*m, at_key(path, f.name), p, v)) out.*f.integer = v;
    }
  }
}

/// Unknown-key check over the table's names plus `extra`.
template <class T>
bool read_group_object(const json& j, const std::string& path, Problems& p, Fields<T> fields,
                       const char* extra = nullptr) {
  if (!j.is_object()) {
    p.fail(path, std::string("expected an object, got ") + kind(j));
    return false;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    const bool known = std::any_of(fields.begin(), fields.end(),
                                   [&](const ParamField<T>& f) { return it.key() == f.name; }) ||
                       (extra != nullptr && it.key() == extra);
    if (!known) p.add(at_key(path, it.key()), "unknown key " + in_quotes(it.key()));
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Parsing (overlay onto a base scenario).

void parse_bounds(const json& j, const std::string& path, Problems& p, Bounds& b) {
  if (!read_object(j, path, p, {"min_x_m", "min_y_m", "max_x_m", "max_y_m"})) return;
  const std::pair<const char*, double*> fields[] = {{"min_x_m", &b.min_x_m},
                                                    {"min_y_m", &b.min_y_m},
                                                    {"max_x_m", &b.max_x_m},
                                                    {"max_y_m", &b.max_y_m}};
  for (const auto& [name, out] : fields)
    if (const json* m = member(j, name)) read_number(*m, at_key(path, name), p, *out);
}

StaticObstacle parse_obstacle(const json& j, const std::string& path, std::size_t index,
                              Problems& p) {
  StaticObstacle o;
  o.id = "obstacle-" + std::to_string(index);
  o.shape = Circle{};
  if (!j.is_object()) {
    p.fail(path, std::string("expected an object, got ") + kind(j));
    return o;
  }
  std::string type;
  const json* t = required(j, path, "type", p);
  if (t == nullptr || !read_string(*t, path + "/type", p, type)) {
    p.broken.push_back(path);  // shape unknown: nothing about this obstacle can be checked
    return o;
  }
  if (const json* id = member(j, "id")) read_string(*id, path + "/id", p, o.id);
  if (type == "circle") {
    read_object(j, path, p, {"id", "type", "center", "radius_m"});
    Circle c;
    if (const json* m = required(j, path, "center", p))
      read_vec2(*m, path + "/center", p, c.center);
    if (const json* m = member(j, "radius_m")) read_number(*m, path + "/radius_m", p, c.radius_m);
    o.shape = c;
  } else if (type == "polygon") {
    read_object(j, path, p, {"id", "type", "vertices"});
    Polygon poly;
    if (const json* m = required(j, path, "vertices", p))
      read_points(*m, path + "/vertices", p, poly.vertices);
    o.shape = std::move(poly);
  } else if (type == "wall") {
    read_object(j, path, p, {"id", "type", "from", "to", "thickness_m"});
    Wall w;
    if (const json* m = required(j, path, "from", p)) read_vec2(*m, path + "/from", p, w.a);
    if (const json* m = required(j, path, "to", p)) read_vec2(*m, path + "/to", p, w.b);
    if (const json* m = member(j, "thickness_m"))
      read_number(*m, path + "/thickness_m", p, w.thickness_m);
    o.shape = w;
  } else {
    p.fail(path + "/type", "unknown obstacle type " + in_quotes(type) +
                               " (expected one of: circle, polygon, wall)");
    p.broken.push_back(path);
  }
  return o;
}

DynamicObstacle parse_dynamic(const json& j, const std::string& path, std::size_t index,
                              Problems& p) {
  DynamicObstacle d;
  d.id = "dynamic-" + std::to_string(index);
  d.path = {Vec2{}};
  if (!read_object(j, path, p, {"id", "radius_m", "path", "speed_mps", "start_time_s", "loop"}))
    return d;
  if (const json* m = member(j, "id")) read_string(*m, path + "/id", p, d.id);
  if (const json* m = member(j, "radius_m")) read_number(*m, path + "/radius_m", p, d.radius_m);
  if (const json* m = required(j, path, "path", p)) read_points(*m, path + "/path", p, d.path);
  if (const json* m = member(j, "speed_mps")) read_number(*m, path + "/speed_mps", p, d.speed_mps);
  if (const json* m = member(j, "start_time_s"))
    read_number(*m, path + "/start_time_s", p, d.start_time_s);
  if (const json* m = member(j, "loop")) read_bool(*m, path + "/loop", p, d.loop);
  return d;
}

/// "map": a map name, resolved by the process's map catalog (map_catalog.hpp); null or "" = no
/// map. An unknown or unreadable map is a problem at /world/map.
void parse_map(const json& j, Problems& p, World& w) {
  const std::string path = "/world/map";
  std::string name;
  if (!j.is_null() && !read_string(j, path, p, name)) return;
  w.map_name = name;
  w.map.reset();
  if (name.empty()) return;
  auto found = map_catalog().find(name);
  if (found)
    w.map = *found;
  else
    p.add(path, found.problem().detail);
}

void parse_world(const json& j, Problems& p, World& w) {
  const std::string path = "/world";
  if (!read_object(j, path, p, {"bounds", "obstacles", "dynamic_obstacles", "map", "zones"}))
    return;
  if (const json* m = member(j, "bounds")) parse_bounds(*m, path + "/bounds", p, w.bounds);
  if (const json* m = member(j, "map")) parse_map(*m, p, w);
  if (const json* m = member(j, "obstacles"); m && read_array(*m, path + "/obstacles", p)) {
    w.obstacles.clear();
    for (std::size_t i = 0; i < m->size(); ++i)
      w.obstacles.push_back(parse_obstacle((*m)[i], at_index(path + "/obstacles", i), i, p));
  }
  if (const json* m = member(j, "dynamic_obstacles");
      m && read_array(*m, path + "/dynamic_obstacles", p)) {
    w.dynamic_obstacles.clear();
    for (std::size_t i = 0; i < m->size(); ++i)
      w.dynamic_obstacles.push_back(
          parse_dynamic((*m)[i], at_index(path + "/dynamic_obstacles", i), i, p));
  }
  if (const json* m = member(j, "zones")) {
    Result<std::vector<Zone>> zones = zones_from_json(*m, path + "/zones");
    if (zones)
      w.zones = std::move(*zones);
    else
      for (const Issue& i : zones.problem().issues) p.fail(i.pointer, i.detail);
  }
}

/// {"lat_deg", "lon_deg", "alt_m"}: lat and lon required, alt 0 when left out; ranges checked in
/// validation.
void parse_gps_origin(const json& j, const std::string& path, Problems& p,
                      std::optional<GpsOrigin>& out) {
  if (!read_object(j, path, p, {"lat_deg", "lon_deg", "alt_m"})) return;
  GpsOrigin o;
  bool ok = true;
  if (const json* m = required(j, path, "lat_deg", p))
    ok = read_number(*m, path + "/lat_deg", p, o.lat_deg) && ok;
  else
    ok = false;
  if (const json* m = required(j, path, "lon_deg", p))
    ok = read_number(*m, path + "/lon_deg", p, o.lon_deg) && ok;
  else
    ok = false;
  if (const json* m = member(j, "alt_m")) ok = read_number(*m, path + "/alt_m", p, o.alt_m) && ok;
  if (ok) out = o;
}

void parse_vehicles(const json& j, Problems& p, StationScenario& s) {
  const std::string path = "/vehicles";
  if (!read_array(j, path, p)) return;
  std::vector<VehicleSpec>& out = s.vehicles;
  out.clear();
  s.links.clear();
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string vp = at_index(path, i);
    VehicleSpec v;
    VehicleLink l;
    if (read_object(j[i], vp, p,
                    {"id", "pose", "body_radius_m", "source", "system_id", "body", "autopilot",
                     "gps_origin", "manufacturer", "serial_number", "map_id"})) {
      if (const json* m = required(j[i], vp, "id", p)) read_string(*m, vp + "/id", p, v.id);
      if (const json* m = required(j[i], vp, "pose", p))
        read_pose(*m, vp + "/pose", p, v.initial_pose);
      if (const json* m = member(j[i], "body_radius_m"))
        read_number(*m, vp + "/body_radius_m", p, v.body_radius_m);
      bool source_ok = true;
      if (const json* m = member(j[i], "source"))
        source_ok =
            read_enum(*m, vp + "/source", p, "vehicle source", kVehicleSourceNames, v.source);
      const json* sid = source_ok && v.source == VehicleSource::mavlink
                            ? required(j[i], vp, "system_id", p)
                            : member(j[i], "system_id");
      if (sid) read_int(*sid, vp + "/system_id", p, l.system_id);
      if (const json* m = member(j[i], "body")) {
        if (read_string(*m, vp + "/body", p, l.body) && l.body.empty())
          p.fail(vp + "/body", "must be a non-empty string (or left out: the id)");
      }
      if (const json* m = member(j[i], "autopilot"))
        read_enum(*m, vp + "/autopilot", p, "autopilot", kAutopilotNames, l.autopilot);
      if (const json* m = member(j[i], "gps_origin"))
        parse_gps_origin(*m, vp + "/gps_origin", p, l.gps_origin);
      const bool vda = source_ok && v.source == VehicleSource::vda5050;
      for (auto [key, field] : {std::pair{"manufacturer", &l.manufacturer},
                                std::pair{"serial_number", &l.serial_number}})
        if (const json* m = vda ? required(j[i], vp, key, p) : member(j[i], key))
          read_string(*m, vp + "/" + key, p, *field);
      if (const json* m = member(j[i], "map_id")) {
        if (read_string(*m, vp + "/map_id", p, l.map_id) && l.map_id.empty())
          p.fail(vp + "/map_id", "must be a non-empty string (or left out: the world's map)");
      }
      if (!source_ok)
        p.broken.push_back(vp);  // source unknown: its dependent checks would only echo it
      // Canonical form: a JSON vehicle's body is spelled out (default: the id).
      if (v.source == VehicleSource::json && l.body.empty()) l.body = v.id;
    }
    // A link is kept for every external vehicle, and for any vehicle that spells a link key
    // (validation then says the key does not belong to its source).
    if (v.source != VehicleSource::sim || l != VehicleLink{}) s.links[v.id] = std::move(l);
    out.push_back(std::move(v));
  }
}

void parse_formation(const json& j, const std::string& path, Problems& p, FormationSpec& f) {
  if (!read_object(j, path, p, {"shape", "spacing_m", "offsets", "assignment"})) return;
  if (const json* m = member(j, "shape"))
    read_enum(*m, path + "/shape", p, "formation shape", kFormationShapeNames, f.shape);
  if (const json* m = member(j, "spacing_m")) read_number(*m, path + "/spacing_m", p, f.spacing_m);
  if (const json* m = member(j, "offsets")) read_points(*m, path + "/offsets", p, f.offsets);
  if (const json* m = member(j, "assignment"))
    read_enum(*m, path + "/assignment", p, "slot assignment", kSlotAssignmentNames, f.assignment);
}

/// "adjacency": a matrix of numbers; its shape and values are checked in validation.
void parse_adjacency(const json& adj, const std::string& path, Problems& p, MissionSpec& m) {
  if (!read_array(adj, path, p)) return;
  std::vector<std::vector<double>> a(adj.size());
  bool ok = true;
  for (std::size_t i = 0; i < adj.size(); ++i) {
    const json& row = adj[i];
    const std::string rp = at_index(path, i);
    if (!read_array(row, rp, p)) {
      ok = false;
      continue;
    }
    a[i].assign(row.size(), 0.0);
    for (std::size_t k = 0; k < row.size(); ++k)
      ok = read_number(row[k], at_index(rp, k), p, a[i][k]) && ok;
  }
  if (ok) m.adjacency = std::move(a);
}

/// "edges" over [leader, followers...]: [from, to] means `to` receives from `from` (weight 1).
void parse_edges(const json& edges, const std::string& path, Problems& p, MissionSpec& m) {
  if (!read_array(edges, path, p)) return;
  std::vector<std::string> order{m.leader};
  order.insert(order.end(), m.followers.begin(), m.followers.end());
  auto index_of = [&](const std::string& id) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < order.size(); ++i)
      if (order[i] == id) return i;
    return std::nullopt;
  };
  std::vector<std::vector<double>> a(order.size(), std::vector<double>(order.size(), 0.0));
  bool ok = true;
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const json& e = edges[k];
    const std::string kp = at_index(path, k);
    if (!e.is_array() || e.size() != 2 || !e[0].is_string() || !e[1].is_string()) {
      p.fail(kp, "expected an edge [from_id, to_id] of two vehicle ids");
      ok = false;
      continue;
    }
    const auto from = index_of(e[0].get<std::string>());
    const auto to = index_of(e[1].get<std::string>());
    if (!from)
      p.fail(kp + "/0", in_quotes(e[0].get<std::string>()) + " is not the leader or a follower");
    if (!to)
      p.fail(kp + "/1", in_quotes(e[1].get<std::string>()) + " is not the leader or a follower");
    if (!from || !to) {
      ok = false;
      continue;
    }
    if (*from == *to) {
      p.fail(kp, "a vehicle does not receive from itself");
      ok = false;
    } else if (*to == 0) {
      p.fail(kp + "/1", "the leader receives from no one");
      ok = false;
    } else {
      a[*to][*from] = 1.0;
    }
  }
  if (ok) m.adjacency = std::move(a);
}

void parse_topology(const json& j, const std::string& path, Problems& p, MissionSpec& m) {
  if (!read_object(j, path, p, {"adjacency", "edges"})) return;
  const json* adj = member(j, "adjacency");
  const json* edges = member(j, "edges");
  if (adj != nullptr && edges != nullptr) {
    p.fail(path, "give either 'adjacency' or 'edges', not both");
  } else if (adj != nullptr) {
    parse_adjacency(*adj, path + "/adjacency", p, m);
  } else if (edges != nullptr) {
    parse_edges(*edges, path + "/edges", p, m);
  } else {
    m.adjacency.clear();  // {} = star
  }
}

void parse_mission(const json& j, bool have_base, const std::vector<VehicleSpec>& vehicles,
                   Problems& p, MissionSpec& m) {
  const std::string path = "/mission";
  if (!read_object(
          j, path, p,
          {"leader", "followers", "formation", "topology", "waypoints", "speed_mps", "mode"}))
    return;
  if (const json* v = member(j, "mode"))
    read_enum(*v, path + "/mode", p, "run mode", kRunModeNames, m.mode);
  if (const json* v =
          have_base && !m.leader.empty() ? member(j, "leader") : required(j, path, "leader", p))
    read_string(*v, path + "/leader", p, m.leader);
  if (const json* v = member(j, "followers"); v && read_array(*v, path + "/followers", p)) {
    std::vector<std::string> f(v->size());
    bool ok = true;
    for (std::size_t k = 0; k < v->size(); ++k)
      ok = read_string((*v)[k], at_index(path + "/followers", k), p, f[k]) && ok;
    if (ok) m.followers = std::move(f);
  } else if (v == nullptr && m.followers.empty()) {
    for (const auto& veh : vehicles)  // default: everyone else, in file order
      if (veh.id != m.leader) m.followers.push_back(veh.id);
  }
  if (const json* v = member(j, "formation"))
    parse_formation(*v, path + "/formation", p, m.formation);
  if (const json* v = member(j, "topology")) parse_topology(*v, path + "/topology", p, m);
  if (const json* v = have_base && !m.waypoints.empty() ? member(j, "waypoints")
                                                        : required(j, path, "waypoints", p))
    read_points(*v, path + "/waypoints", p, m.waypoints);
  if (const json* v = member(j, "speed_mps")) read_number(*v, path + "/speed_mps", p, m.speed_mps);
}

void parse_params(const json& j, Problems& p, Parameters& q) {
  const std::string path = "/params";
  if (!read_object(
          j, path, p,
          {"drive", "smc", "vfh", "repulsion", "guidance", "recovery", "lidar", "grid", "sim"}))
    return;
  if (const json* m = member(j, "drive");
      m && read_group_object(*m, path + "/drive", p, drive_fields()))
    read_fields(*m, path + "/drive", p, drive_fields(), q.drive);
  if (const json* m = member(j, "smc");
      m && read_group_object(*m, path + "/smc", p, smc_fields(), "law")) {
    read_fields(*m, path + "/smc", p, smc_fields(), q.smc);
    if (const json* e = member(*m, "law"))
      read_enum(*e, path + "/smc/law", p, "switching law", kSwitchingLawNames, q.smc.law);
  }
  if (const json* m = member(j, "vfh");
      m && read_group_object(*m, path + "/vfh", p, vfh_fields(), "variant")) {
    read_fields(*m, path + "/vfh", p, vfh_fields(), q.vfh);
    if (const json* e = member(*m, "variant"))
      read_enum(*e, path + "/vfh/variant", p, "VFH+ variant", kVfhVariantNames, q.vfh.variant);
  }
  if (const json* m = member(j, "repulsion");
      m && read_group_object(*m, path + "/repulsion", p, repulsion_fields()))
    read_fields(*m, path + "/repulsion", p, repulsion_fields(), q.repulsion);
  if (const json* m = member(j, "guidance");
      m && read_group_object(*m, path + "/guidance", p, guidance_fields()))
    read_fields(*m, path + "/guidance", p, guidance_fields(), q.guidance);
  if (const json* m = member(j, "recovery");
      m && read_group_object(*m, path + "/recovery", p, recovery_fields()))
    read_fields(*m, path + "/recovery", p, recovery_fields(), q.recovery);
  if (const json* m = member(j, "lidar");
      m && read_group_object(*m, path + "/lidar", p, lidar_fields()))
    read_fields(*m, path + "/lidar", p, lidar_fields(), q.lidar);
  if (const json* m = member(j, "grid");
      m && read_group_object(*m, path + "/grid", p, grid_fields()))
    read_fields(*m, path + "/grid", p, grid_fields(), q.grid);
  if (const json* m = member(j, "sim"); m && read_group_object(*m, path + "/sim", p, sim_fields()))
    read_fields(*m, path + "/sim", p, sim_fields(), q.sim);
}

void parse_root(const json& doc, bool have_base, Problems& p, StationScenario& s) {
  if (!read_object(doc, "", p,
                   {"name", "description", "seed", "world", "vehicles", "mission", "params"}))
    return;
  if (const json* m = member(doc, "name")) read_string(*m, "/name", p, s.name);
  if (const json* m = member(doc, "description")) read_string(*m, "/description", p, s.description);
  if (const json* m = member(doc, "seed")) read_seed(*m, "/seed", p, s.seed);
  if (const json* m = member(doc, "world")) parse_world(*m, p, s.world);
  if (const json* m = have_base && !s.vehicles.empty() ? member(doc, "vehicles")
                                                       : required(doc, "", "vehicles", p))
    parse_vehicles(*m, p, s);
  if (const json* m = member(doc, "mission")) {
    parse_mission(*m, have_base, s.vehicles, p, s.mission);
  } else if (!have_base || s.mission.leader.empty()) {
    p.broken.push_back("/mission");
    p.add("", "missing required key 'mission'");
  }
  if (const json* m = member(doc, "params")) parse_params(*m, p, s.params);
}

Result<StationScenario> finish(Problems& p, StationScenario s) {
  if (p.findings.empty()) return s;
  return invalid_scenario(to_issues(std::move(p.findings)));
}

/// Parse-level problems first, then semantic ones that do not merely echo a parse failure.
Result<StationScenario> parse_and_validate(const json& doc, const StationScenario* base,
                                           Problems& p) {
  StationScenario s = base != nullptr ? *base : StationScenario{};
  parse_root(doc, base != nullptr, p, s);
  Problems sem;
  validate_into(s, sem);
  for (auto& f : sem.findings) {
    if (touches_broken(f.path, p.broken) ||
        (!f.related.empty() && touches_broken(f.related, p.broken)))
      continue;
    p.findings.push_back(std::move(f));
  }
  if (!p.findings.empty() || !s.world.map) return finish(p, std::move(s));
  // A valid scenario on a site map: its leader drives the planned route.
  if (Status route = attach_leader_route(s); !route) {
    Problem problem = std::move(route).take_problem();
    if (problem.kind != Problem::Kind::invalid) return problem;
    for (Issue& i : problem.issues) p.add(std::move(i.pointer), std::move(i.detail));
  }
  return finish(p, std::move(s));
}

std::pair<std::size_t, std::size_t> line_column(std::string_view text, std::size_t byte) {
  // nlohmann's `byte` counts the characters read, so the offending one is at byte - 1.
  const std::size_t pos = std::min(byte > 0 ? byte - 1 : 0, text.size());
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < pos; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  return {line, pos - line_start + 1};
}

/// nlohmann's message without its "[json.exception...] parse error at line L, column C: " head.
std::string parse_error_detail(const std::string& what) {
  const auto col = what.find("column ");
  if (col != std::string::npos) {
    const auto colon = what.find(": ", col);
    if (colon != std::string::npos) return what.substr(colon + 2);
  }
  const auto bracket = what.find("] ");
  return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

/// A problem of one issue, whose detail is also the problem's.
Problem one_problem(Problem::Kind kind, std::string pointer, std::string detail) {
  return Problem::of(kind, detail, {{std::move(pointer), detail}});
}

Problem internal_error(const char* what) {
  return one_problem(Problem::Kind::internal, "",
                     std::string("internal error while loading: ") + what);
}

/// Follows the parser through the document to give a path to what it reports: a duplicate key
/// (a problem; the last one wins) and, on a number overflow, the location it happened at.
class PathTracker {
 public:
  explicit PathTracker(Problems& p) : problems_(p) {}

  /// The path of the value being parsed next ("" at the root).
  std::string child_path() const {
    if (stack_.empty()) return "";
    const Frame& f = stack_.back();
    return f.array ? at_index(f.path, f.index) : at_key(f.path, f.key);
  }

  bool on_event(json::parse_event_t event, const json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        stack_.push_back({false, child_path(), 0, {}, {}});
        break;
      case json::parse_event_t::array_start:
        stack_.push_back({true, child_path(), 0, {}, {}});
        break;
      case json::parse_event_t::key: {
        Frame& f = stack_.back();
        f.key = parsed.is_string() ? parsed.get<std::string>() : std::string{};
        if (!f.keys.insert(f.key).second)
          problems_.add(child_path(), "duplicate key " + in_quotes(f.key) + " (the last one wins)");
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        stack_.pop_back();
        child_done();
        break;
      case json::parse_event_t::value:
        child_done();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool array = false;
    std::string path;
    std::size_t index = 0;  ///< next element, in an array
    std::string key;        ///< current key, in an object
    std::set<std::string> keys;
  };
  void child_done() {
    if (!stack_.empty() && stack_.back().array) ++stack_.back().index;
  }

  Problems& problems_;
  std::vector<Frame> stack_;
};

}  // namespace

Result<StationScenario> parse_scenario(std::string_view json_text, const StationScenario* base) {
  if (json_nesting_exceeds(json_text, kMaxJsonDepth))
    return one_problem(Problem::Kind::bad_request, "",
                       "malformed JSON: nested deeper than " + std::to_string(kMaxJsonDepth) +
                           " levels (a scenario needs 6)");
  try {
    Problems p;
    PathTracker tracker(p);
    const json::parser_callback_t callback = [&](int, json::parse_event_t event, json& parsed) {
      return tracker.on_event(event, parsed);
    };
    json doc;
    try {
      doc = json::parse(json_text.begin(), json_text.end(), callback);
    } catch (const json::parse_error& e) {
      const auto [line, column] = line_column(json_text, e.byte);
      return one_problem(Problem::Kind::bad_request, "",
                         "malformed JSON at line " + std::to_string(line) + ", column " +
                             std::to_string(column) + ": " + parse_error_detail(e.what()));
    } catch (const json::out_of_range& e) {
      // 1e999 and the like: nlohmann refuses to produce inf.
      const std::string what = e.what();
      const auto q = what.find('\'');
      return one_problem(Problem::Kind::invalid, tracker.child_path(),
                         "number is not a finite double" +
                             (q == std::string::npos ? std::string() : ": " + what.substr(q)));
    }
    return parse_and_validate(doc, base, p);
  } catch (const std::exception& e) {
    return internal_error(e.what());
  } catch (...) {
    return internal_error("unknown exception");
  }
}

Result<StationScenario> parse_scenario_json(const nlohmann::json& doc,
                                            const StationScenario* base) {
  try {
    Problems p;
    return parse_and_validate(doc, base, p);
  } catch (const std::exception& e) {
    return internal_error(e.what());
  } catch (...) {
    return internal_error("unknown exception");
  }
}

Result<StationScenario> load_scenario_file(const std::string& path) {
  try {
    errno = 0;
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      return one_problem(Problem::Kind::not_found, "",
                         "cannot open " + path + ": " + std::strerror(errno != 0 ? errno : ENOENT));
    }
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) {
      return one_problem(Problem::Kind::unavailable, "",
                         "cannot read " + path + ": " + std::strerror(errno != 0 ? errno : EIO));
    }
    // The file's map names resolve against the maps/ folder beside it, too.
    map_catalog().add_directory(std::filesystem::path(path).parent_path() / "maps");
    return parse_scenario(text.str());
  } catch (const std::exception& e) {
    return internal_error(e.what());
  }
}

Result<StationScenario> apply_mission_json(const StationScenario& base,
                                           const nlohmann::json& mission) {
  try {
    return parse_scenario_json(json{{"mission", mission}}, &base);
  } catch (const std::exception& e) {
    return internal_error(e.what());
  }
}

}  // namespace agv
