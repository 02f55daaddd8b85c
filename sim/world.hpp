#pragma once
// The simulated world: bounds, static obstacles (circles, polygons, walls), dynamic obstacles
// moving along paths, optionally a site map (sim/site_map.hpp) whose occupied cells are
// obstacles too (sim/map_geometry.hpp), and the operator's zones. Geometry only; no I/O.
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "control/geometry.hpp"
#include "control/zones.hpp"

namespace agv {

struct Bounds {
  double min_x_m = -10.0, min_y_m = -10.0, max_x_m = 10.0, max_y_m = 10.0;
  bool contains(Vec2 p) const {
    return p.x >= min_x_m && p.x <= max_x_m && p.y >= min_y_m && p.y <= max_y_m;
  }
};

struct Circle {
  Vec2 center{};
  double radius_m = 0.5;
};
/// Simple polygon, vertices in order (either orientation), implicitly closed.
struct Polygon {
  std::vector<Vec2> vertices;
};
/// A wall: segment a–b with a thickness (0 = infinitely thin line).
struct Wall {
  Vec2 a{}, b{};
  double thickness_m = 0.1;
};

using Shape = std::variant<Circle, Polygon, Wall>;

struct StaticObstacle {
  std::string id;
  Shape shape;
};

/// A disc moving along a polyline at constant speed; ping-pong or loop at the end.
struct DynamicObstacle {
  std::string id;
  double radius_m = 0.3;
  std::vector<Vec2> path;  ///< at least one point
  double speed_mps = 0.5;
  double start_time_s = 0.0;  ///< stands at path[0] until then
  bool loop = false;          ///< false = ping-pong between the ends
  /// Loop adds the closing segment path.back() → path[0]; ping-pong reverses at each end. A
  /// single point, zero length, or speed <= 0 stands still at path[0].
  Vec2 position_at(double t_s) const;
};

struct SiteMap;

struct World {
  Bounds bounds{};
  std::vector<StaticObstacle> obstacles;
  std::vector<DynamicObstacle> dynamic_obstacles;
  /// The site map's name as a scenario file writes it ("" = no map).
  std::string map_name;
  /// The map itself, resolved from map_name by the scenario loader; shared (a site map can be
  /// tens of MB) and immutable. Null = a world of drawn obstacles only. Its occupied cells are
  /// obstacles for the lidar and the collision check; the simulator's grid covers bounds and the
  /// map (world_bounds in sim/map_geometry.hpp) and starts from the map as its prior.
  std::shared_ptr<const SiteMap> map;
  /// Operator zones (control/zones.hpp). No lidar sees them: the simulator's lidar returns a
  /// keep-out zone's boundary as an obstacle (so VFH+ and the grid see it) and guidance's speed is
  /// capped in slow zones; the collision check ignores them. Empty = the world as before, bit for
  /// bit (docs/zones.md).
  std::vector<Zone> zones;
};

/// Ray cast against one shape: distance along the unit direction `dir` from `origin` to the first
/// hit, if any within max_range (inclusive). An origin inside the shape or on its surface hits at
/// 0 (a lidar inside an obstacle reads 0). Non-finite shape data or query: no hit. A Wall is the
/// rectangle of width thickness_m around a–b with flat ends (thickness 0 = the segment).
std::optional<double> ray_cast(const Shape& s, Vec2 origin, Vec2 dir, double max_range);
std::optional<double> ray_cast_circle(Vec2 center, double radius, Vec2 origin, Vec2 dir,
                                      double max_range);
/// Signed clearance from point p to the shape's surface (negative inside); +inf for non-finite
/// input.
double clearance(const Shape& s, Vec2 p);
/// Signed area of a polygon given by its vertices in order (implicitly closed): positive when
/// counter-clockwise, 0 for fewer than three vertices or all of them on one line.
double polygon_area(const std::vector<Vec2>& vertices);
/// Axis-aligned bounding circle of a shape, for coarse culling.
Circle bounding_circle(const Shape& s);

}  // namespace agv
