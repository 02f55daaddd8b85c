// Zones as JSON (zone_json.hpp): a small reader that collects every issue of a zone before the
// geometry's checks run on what could be read.
#include "server/scenario/zone_json.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "server/scenario/scenario_loader.hpp"

namespace agv {

using json = nlohmann::json;

namespace {

constexpr const char* kZoneKeys[] = {"name", "kind", "shape", "speed_limit_mps", "breach_action"};

/// Reads one zone into `z`, collecting issues; `pointer` is the zone's place in the document.
class ZoneReader {
 public:
  ZoneReader(const std::string& pointer, std::vector<Issue>& issues)
      : base_(pointer), issues_(issues) {}

  void read(const json& j, const ZoneJsonOptions& options, Zone& z) {
    if (!j.is_object()) return fail("", "must be an object (a zone)");
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      const bool known =
          std::find(std::begin(kZoneKeys), std::end(kZoneKeys), k) != std::end(kZoneKeys) ||
          std::find(options.extra_keys.begin(), options.extra_keys.end(), k) !=
              options.extra_keys.end();
      if (!known) fail("/" + json_pointer_escape(k), "unknown key");
    }
    if (const auto it = j.find("name"); it == j.end())
      fail("/name", "is required");
    else if (!it->is_string())
      fail("/name", "must be a string");
    else
      z.name = it->get<std::string>();
    read_enum(j, "kind", kZoneKindNames, z.kind, true);
    read_enum(j, "breach_action", kBreachActionNames, z.breach_action, false);
    if (const auto it = j.find("speed_limit_mps"); it != j.end()) {
      if (!it->is_number())
        fail("/speed_limit_mps", "must be a number (m/s)");
      else
        z.speed_limit_mps = it->get<double>();
    }
    if (const auto it = j.find("shape"); it == j.end())
      fail("/shape", "is required");
    else
      read_shape(*it, z);
  }

  /// The geometry's checks, when everything was readable.
  void check(const Zone& z) {
    if (!issues_.empty()) return;
    for (const ZoneProblem& p : validate_zone(z)) fail(p.field, p.message);
  }

 private:
  void fail(const std::string& rel, std::string detail) {
    issues_.push_back({base_ + rel, std::move(detail)});
  }

  template <class E, std::size_t N>
  void read_enum(const json& j, const char* key, const EnumName<E> (&table)[N], E& out,
                 bool required) {
    const std::string at = std::string("/") + key;
    std::string names;
    for (const auto& e : table) names += (names.empty() ? "" : ", ") + std::string(e.name);
    const auto it = j.find(key);
    if (it == j.end()) {
      if (required) fail(at, "is required (one of: " + names + ")");
      return;
    }
    const std::optional<E> v =
        it->is_string() ? enum_parse(table, it->get<std::string>()) : std::nullopt;
    if (v)
      out = *v;
    else
      fail(at, "must be one of: " + names);
  }

  bool read_point(const json& j, const std::string& at, Vec2& out) {
    if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number()) {
      fail(at, "must be a point [x, y] in metres");
      return false;
    }
    out = {j[0].get<double>(), j[1].get<double>()};
    return true;
  }

  void read_shape(const json& j, Zone& z) {
    if (!j.is_object() || !j.contains("type") || !j["type"].is_string())
      return fail("/shape", R"(must be {"type": "polygon", ...} or {"type": "circle", ...})");
    const std::string type = j["type"].get<std::string>();
    const std::vector<std::string> keys =
        type == "circle" ? std::vector<std::string>{"type", "center", "radius_m"}
                         : std::vector<std::string>{"type", "vertices"};
    if (type != "circle" && type != "polygon")
      return fail("/shape/type", "must be polygon or circle");
    for (auto it = j.begin(); it != j.end(); ++it)
      if (std::find(keys.begin(), keys.end(), it.key()) == keys.end())
        fail("/shape/" + json_pointer_escape(it.key()), "unknown key for a " + type);
    if (type == "circle") return read_circle(j, z);
    ZonePolygon poly;
    const auto v = j.find("vertices");
    if (v == j.end() || !v->is_array())
      return fail("/shape/vertices", "must be an array of points [x, y]");
    if (v->size() > kMaxZoneVertices)
      return fail("/shape/vertices", "at most " + std::to_string(kMaxZoneVertices) + " vertices");
    poly.vertices.resize(v->size());
    for (std::size_t i = 0; i < v->size(); ++i)
      read_point((*v)[i], "/shape/vertices/" + std::to_string(i), poly.vertices[i]);
    z.shape = std::move(poly);
  }

  void read_circle(const json& j, Zone& z) {
    ZoneCircle c;
    if (const auto it = j.find("center"); it == j.end())
      fail("/shape/center", "is required");
    else
      read_point(*it, "/shape/center", c.center);
    if (const auto it = j.find("radius_m"); it == j.end() || !it->is_number())
      fail("/shape/radius_m", "must be a number (m)");
    else
      c.radius_m = it->get<double>();
    z.shape = c;
  }

  std::string base_;
  std::vector<Issue>& issues_;
};

json point_json(Vec2 p) { return json::array({p.x, p.y}); }

}  // namespace

Result<Zone> zone_from_json(const json& j, const std::string& pointer,
                            const ZoneJsonOptions& options) {
  std::vector<Issue> issues;
  Zone z;
  ZoneReader reader(pointer, issues);
  reader.read(j, options, z);
  reader.check(z);
  if (!issues.empty()) return Problem::of(Problem::Kind::invalid, "invalid zone", issues);
  return z;
}

Result<std::vector<Zone>> zones_from_json(const json& j, const std::string& pointer) {
  if (!j.is_array())
    return Problem::of(Problem::Kind::invalid, "invalid zones",
                       {{pointer, "must be an array of zones"}});
  std::vector<Issue> issues;
  std::vector<Zone> zones;
  std::set<std::string> names;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string at = pointer + "/" + std::to_string(i);
    Result<Zone> z = zone_from_json(j[i], at);
    if (!z) {
      for (Issue& issue : std::move(z).take_problem().issues) issues.push_back(std::move(issue));
      continue;
    }
    if (!names.insert(z->name).second)
      issues.push_back({at + "/name", "another zone of this list has the name " + z->name});
    zones.push_back(std::move(*z));
  }
  if (!issues.empty()) return Problem::of(Problem::Kind::invalid, "invalid zones", issues);
  return zones;
}

json zone_to_json(const Zone& z) {
  json shape;
  if (const auto* c = std::get_if<ZoneCircle>(&z.shape)) {
    shape = {{"type", "circle"}, {"center", point_json(c->center)}, {"radius_m", c->radius_m}};
  } else {
    json vertices = json::array();
    for (const Vec2& v : std::get<ZonePolygon>(z.shape).vertices) vertices.push_back(point_json(v));
    shape = {{"type", "polygon"}, {"vertices", vertices}};
  }
  json out = {{"name", z.name},
              {"kind", enum_name(kZoneKindNames, z.kind)},
              {"shape", shape},
              {"breach_action", enum_name(kBreachActionNames, z.breach_action)}};
  if (z.kind == ZoneKind::slow) out["speed_limit_mps"] = z.speed_limit_mps;
  return out;
}

json zones_to_json(const std::vector<Zone>& zones) {
  json out = json::array();
  for (const Zone& z : zones) out.push_back(zone_to_json(z));
  return out;
}

}  // namespace agv
