// Foxglove messages from what a run records. Every message carries every field its schema
// requires (the schemas are strict about it), in SI units, in the "world" frame unless a
// vehicle's own frame is named.
#include "server/foxglove/topics.hpp"

#include <cmath>
#include <variant>

#include "server/core/base64.hpp"

namespace agv::foxglove {

// Defined in the generated file that embeds server/foxglove/schemas/*.json.
std::string_view embedded_schema(std::string_view name);

using nlohmann::json;

json stamp(std::uint64_t t_ns) {
  return {{"sec", t_ns / 1'000'000'000u}, {"nsec", t_ns % 1'000'000'000u}};
}

std::uint64_t unix_ms_to_ns(std::int64_t wall_ms) {
  return wall_ms <= 0 ? 0u : static_cast<std::uint64_t>(wall_ms) * 1'000'000u;
}

namespace {

json vec3(double x, double y, double z) { return {{"x", x}, {"y", y}, {"z", z}}; }
/// A rotation about z by yaw [rad].
json yaw_quaternion(double yaw) {
  return {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw / 2.0)}, {"w", std::cos(yaw / 2.0)}};
}
json pose(double x, double y, double yaw) {
  return {{"position", vec3(x, y, 0.0)}, {"orientation", yaw_quaternion(yaw)}};
}
json rgba(double r, double g, double b, double a) {
  return {{"r", r}, {"g", g}, {"b", b}, {"a", a}};
}

/// A scene entity with every primitive list present (empty) and no expiry.
json entity(std::uint64_t t_ns, std::string_view frame, std::string_view id) {
  return {{"timestamp", stamp(t_ns)},
          {"frame_id", frame},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", true},
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array()},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}

constexpr double kObstacleHeight_m = 0.5;  ///< how tall the 3D panel draws obstacles
constexpr double kVehicleHeight_m = 0.2;   ///< how tall it draws a vehicle's body

json line(int type, const std::vector<Vec2>& points, double thickness, const json& color) {
  json pts = json::array();
  for (const Vec2& p : points) pts.push_back(vec3(p.x, p.y, 0.0));
  return {{"type", type},
          {"pose", pose(0, 0, 0)},
          {"thickness", thickness},
          {"scale_invariant", false},
          {"points", pts},
          {"color", color},
          {"colors", json::array()},
          {"indices", json::array()}};
}
constexpr int kLineStrip = 0;
constexpr int kLineLoop = 1;
constexpr int kLineList = 2;

json cylinder(double x, double y, double diameter, double height, const json& color) {
  return {{"pose", pose(x, y, 0.0)},
          {"size", vec3(diameter, diameter, height)},
          {"bottom_scale", 1.0},
          {"top_scale", 1.0},
          {"color", color}};
}

void add_obstacle(json& e, const StaticObstacle& o) {
  const json grey = rgba(0.45, 0.45, 0.5, 1.0);
  if (const auto* c = std::get_if<Circle>(&o.shape)) {
    e["cylinders"].push_back(
        cylinder(c->center.x, c->center.y, 2.0 * c->radius_m, kObstacleHeight_m, grey));
  } else if (const auto* p = std::get_if<Polygon>(&o.shape)) {
    e["lines"].push_back(line(kLineLoop, p->vertices, 0.05, grey));
  } else {
    const auto& w = std::get<Wall>(o.shape);
    const double dx = w.b.x - w.a.x;
    const double dy = w.b.y - w.a.y;
    const double len = std::hypot(dx, dy);
    e["cubes"].push_back(
        {{"pose", pose((w.a.x + w.b.x) / 2, (w.a.y + w.b.y) / 2, std::atan2(dy, dx))},
         {"size", vec3(len, std::max(w.thickness_m, 0.01), kObstacleHeight_m)},
         {"color", grey}});
  }
}

/// agv.VehicleState's JSON Schema, from the one column list (kSampleColumns).
std::string vehicle_state_schema() {
  json props = {
      {"t_s", {{"type", "number"}, {"description", "simulation time since run start [s]"}}},
      {"vehicle_id", {{"type", "string"}}},
      {"role", {{"type", "string"}, {"description", "leader, follower or idle"}}}};
  json required = {"t_s", "vehicle_id", "role"};
  for (const SampleColumn& c : kSampleColumns) {
    const std::string key{c.name};
    props[key] = {{"type", c.text != nullptr ? json("string") : json({"number", "null"})}};
    required.push_back(key);
  }
  return json{{"title", "agv.VehicleState"},
              {"description", "One vehicle's recorded state at one step (agv-station telemetry)"},
              {"type", "object"},
              {"properties", std::move(props)},
              {"required", std::move(required)}}
      .dump();
}

}  // namespace

const SchemaText& schema(SchemaKind kind) {
  static const std::string kVehicleState = vehicle_state_schema();
  static const SchemaText kTexts[] = {
      {"foxglove.FrameTransforms", embedded_schema("foxglove.FrameTransforms")},
      {"foxglove.PoseInFrame", embedded_schema("foxglove.PoseInFrame")},
      {"foxglove.SceneUpdate", embedded_schema("foxglove.SceneUpdate")},
      {"foxglove.Grid", embedded_schema("foxglove.Grid")},
      {"foxglove.Log", embedded_schema("foxglove.Log")},
      {"foxglove.LaserScan", embedded_schema("foxglove.LaserScan")},
      {"agv.VehicleState", kVehicleState},
  };
  return kTexts[static_cast<int>(kind)];
}

std::string pose_topic(std::string_view vehicle_id) {
  return "/vehicles/" + std::string{vehicle_id} + "/pose";
}
std::string state_topic(std::string_view vehicle_id) {
  return "/vehicles/" + std::string{vehicle_id} + "/state";
}
std::string scan_topic(std::string_view vehicle_id) {
  return "/vehicles/" + std::string{vehicle_id} + "/scan";
}

std::uint64_t time_ns(std::int64_t start_unix_ms, double t_s) {
  // In integers: ns since 1970 need 61 bits, more than a double's 53-bit mantissa holds.
  const std::int64_t ns = start_unix_ms * 1'000'000 + std::llround(t_s * 1e9);
  return ns <= 0 ? 0u : static_cast<std::uint64_t>(ns);
}

json frame_transforms(std::uint64_t t_ns, const std::vector<SampleRow>& step) {
  json transforms = json::array();
  for (const SampleRow& r : step)
    transforms.push_back({{"timestamp", stamp(t_ns)},
                          {"parent_frame_id", kWorldFrame},
                          {"child_frame_id", r.vehicle_id},
                          {"translation", vec3(r.x_m, r.y_m, 0.0)},
                          {"rotation", yaw_quaternion(r.theta_rad)}});
  return {{"transforms", std::move(transforms)}};
}

json pose_in_frame(std::uint64_t t_ns, const SampleRow& row) {
  return {{"timestamp", stamp(t_ns)},
          {"frame_id", kWorldFrame},
          {"pose", pose(row.x_m, row.y_m, row.theta_rad)}};
}

json vehicle_state(const SampleRow& row, std::string_view role) {
  json j = {{"t_s", row.t_s}, {"vehicle_id", row.vehicle_id}, {"role", role}};
  const bool follower = role == "follower";
  for (const SampleColumn& c : kSampleColumns) {
    const std::string key{c.name};
    if (c.follower_only && !follower) {
      j[key] = nullptr;
    } else if (c.number != nullptr) {
      const double v = row.*c.number;
      j[key] = std::isfinite(v) ? json(v) : json(nullptr);
    } else if (c.maybe != nullptr) {
      const auto& v = row.*c.maybe;
      j[key] = v && std::isfinite(*v) ? json(*v) : json(nullptr);
    } else {
      j[key] = row.*c.text;
    }
  }
  return j;
}

WorldScene world_scene(const Scenario& s) {
  WorldScene w{s.world, {}};
  for (const VehicleSpec& v : s.vehicles)
    if (v.id == s.mission.leader) w.route.push_back({v.initial_pose.x, v.initial_pose.y});
  for (const Vec2& p : s.mission.waypoints) w.route.push_back(p);
  return w;
}

json scene_world(std::uint64_t t_ns, const WorldScene& scene,
                 const std::vector<SceneVehicle>& vehicles, std::string_view id) {
  const World& world = scene.world;
  json entities = json::array();
  json obstacles = entity(t_ns, kWorldFrame, "obstacles/" + std::string{id});
  for (const StaticObstacle& o : world.obstacles) add_obstacle(obstacles, o);
  const Bounds& b = world.bounds;
  obstacles["lines"].push_back(line(kLineLoop,
                                    {{b.min_x_m, b.min_y_m},
                                     {b.max_x_m, b.min_y_m},
                                     {b.max_x_m, b.max_y_m},
                                     {b.min_x_m, b.max_y_m}},
                                    0.03, rgba(0.2, 0.2, 0.2, 1.0)));
  if (scene.route.size() >= 2)
    obstacles["lines"].push_back(line(kLineStrip, scene.route, 0.04, rgba(0.93, 0.69, 0.13, 0.9)));
  for (const Vec2& p : scene.route)
    obstacles["spheres"].push_back({{"pose", pose(p.x, p.y, 0.0)},
                                    {"size", vec3(0.15, 0.15, 0.15)},
                                    {"color", rgba(0.93, 0.69, 0.13, 1.0)}});
  entities.push_back(std::move(obstacles));
  for (const SceneVehicle& v : vehicles) {
    json body = entity(t_ns, v.id, "vehicle/" + v.id);
    const json color = v.leader ? rgba(0.85, 0.33, 0.1, 1.0) : rgba(0.0, 0.45, 0.74, 1.0);
    body["cylinders"].push_back(cylinder(0, 0, 2.0 * v.body_radius_m, kVehicleHeight_m, color));
    body["lines"].push_back(line(kLineStrip, {{0.0, 0.0}, {1.5 * v.body_radius_m, 0.0}}, 0.03,
                                 rgba(1.0, 1.0, 1.0, 1.0)));
    entities.push_back(std::move(body));
  }
  return {{"deletions", json::array()}, {"entities", std::move(entities)}};
}

json scene_formation(std::uint64_t t_ns, double t_s, const World& world,
                     const std::vector<SampleRow>& step, std::string_view leader_id) {
  json e = entity(t_ns, kWorldFrame, "formation");
  const SampleRow* leader = nullptr;
  for (const SampleRow& r : step)
    if (r.vehicle_id == leader_id) leader = &r;
  std::vector<Vec2> links;
  for (const SampleRow& r : step) {
    if (r.vehicle_id == leader_id || !std::isfinite(r.slot_x_m) || !std::isfinite(r.slot_y_m))
      continue;
    e["spheres"].push_back({{"pose", pose(r.slot_x_m, r.slot_y_m, 0.0)},
                            {"size", vec3(0.12, 0.12, 0.02)},
                            {"color", rgba(0.47, 0.67, 0.19, 0.9)}});
    if (leader != nullptr) {
      links.push_back({leader->x_m, leader->y_m});
      links.push_back({r.x_m, r.y_m});
    }
  }
  if (!links.empty()) e["lines"].push_back(line(kLineList, links, 0.02, rgba(0.6, 0.6, 0.6, 0.8)));
  for (const DynamicObstacle& d : world.dynamic_obstacles) {
    const Vec2 p = d.position_at(t_s);
    e["cylinders"].push_back(
        cylinder(p.x, p.y, 2.0 * d.radius_m, kObstacleHeight_m, rgba(0.8, 0.2, 0.6, 1.0)));
  }
  return {{"deletions", json::array()}, {"entities", json::array({std::move(e)})}};
}

json grid(std::uint64_t t_ns, const GridView& g) {
  return {{"timestamp", stamp(t_ns)},
          {"frame_id", kWorldFrame},
          {"pose", pose(g.origin_x_m, g.origin_y_m, 0.0)},
          {"column_count", g.width},
          {"cell_size", {{"x", g.resolution_m}, {"y", g.resolution_m}}},
          {"row_stride", g.width},
          {"cell_stride", 1},
          {"fields", json::array({{{"name", "certainty"}, {"offset", 0}, {"type", 1}}})},
          {"data", base64_encode(g.cells)}};
}

json log_line(std::uint64_t t_ns, std::string_view kind, std::string_view vehicle_id,
              std::string_view other, std::string_view detail) {
  constexpr int kInfo = 2, kWarning = 3, kError = 4;
  int level = kInfo;
  if (kind.starts_with("collision") || kind.find("fail") != std::string_view::npos)
    level = kError;
  else if (kind.find("no_free") != std::string_view::npos ||
           kind.find("lost") != std::string_view::npos)
    level = kWarning;
  std::string message{kind};
  if (!vehicle_id.empty()) message += " " + std::string{vehicle_id};
  if (!other.empty()) message += " / " + std::string{other};
  if (!detail.empty()) message += ": " + std::string{detail};
  return {{"timestamp", stamp(t_ns)}, {"level", level}, {"message", message},
          {"name", "agv-station"},    {"file", ""},     {"line", 0}};
}

}  // namespace agv::foxglove
