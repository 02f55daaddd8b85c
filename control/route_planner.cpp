#include "control/route_planner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "control/route_search.hpp"

namespace agv {

namespace {

/// A turn smaller than this (radians) is driven straight through: no arc, no stop.
constexpr double kStraightRad = 1e-6;

std::string describe(int waypoint, Vec2 p) {
  char buf[96];
  if (waypoint < 0)
    std::snprintf(buf, sizeof buf, "start (%.2f, %.2f)", p.x, p.y);
  else
    std::snprintf(buf, sizeof buf, "waypoint %d (%.2f, %.2f)", waypoint, p.x, p.y);
  return buf;
}

RouteResult failure(RouteError e, int waypoint, std::string message) {
  RouteResult r;
  r.error = e;
  r.waypoint = waypoint;
  r.message = std::move(message);
  return r;
}

/// The first start/waypoint that is off the map or not clear, in order; none when all are fine.
std::optional<RouteResult> check_points(const RouteMap& map, std::span<const Vec2> points) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    const int id = static_cast<int>(i) - 1;  // points[0] is the start
    const Vec2 p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y))
      return failure(RouteError::bad_input, id, describe(id, p) + " is not a finite point");
    if (!map.on_map(p))
      return failure(RouteError::off_map, id, describe(id, p) + " lies outside the map");
    if (!map.is_clear(p)) {
      const bool unknown_counts = map.params().unknown == UnknownCells::occupied;
      return failure(RouteError::blocked, id,
                     describe(id, p) + " lies within the footprint radius of an obstacle" +
                         (unknown_counts ? " (unknown cells count as obstacles)" : ""));
    }
  }
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (map.region(points[i - 1]) == map.region(points[i])) continue;
    const int id = static_cast<int>(i) - 1;
    return failure(RouteError::unreachable, id,
                   describe(id, points[i]) + " cannot be reached from " +
                       describe(id - 1, points[i - 1]) + " keeping the footprint radius");
  }
  return std::nullopt;
}

/// Where a leg end `p` (fine-cell units) joins `level`: p itself when its cell there is free,
/// else the nearest centre of a free cell at most kEntryReach cells away that p sees on the fine
/// grid (a point near an obstacle often lies in a coarse cell that is not all free); none when
/// there is no such cell.
std::optional<Vec2> level_entry(const ClearGrid& fine, const ClearGrid& level, Vec2 p) {
  constexpr int kEntryReach = 2;
  const double f = level.factor;
  const int x = static_cast<int>(std::floor(p.x / f)), y = static_cast<int>(std::floor(p.y / f));
  if (level.is_free(x, y)) return p;
  std::optional<Vec2> best;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int dy = -kEntryReach; dy <= kEntryReach; ++dy) {
    for (int dx = -kEntryReach; dx <= kEntryReach; ++dx) {
      if (!level.is_free(x + dx, y + dy)) continue;
      const Vec2 c = f * Vec2{x + dx + 0.5, y + dy + 0.5};
      const double d2 = squared_norm(c - p);
      if (d2 < best_d2 && line_of_sight(fine, p, c)) {
        best = c;
        best_d2 = d2;
      }
    }
  }
  return best;
}

/// The vertices of one leg a → b (world), a and b exact. The straight line when it is clear;
/// otherwise the any-angle path on the coarsest level that finds one (a coarse level may close
/// a passage a finer one keeps open), shortened on the fine grid. Empty when no level finds one.
std::vector<Vec2> plan_leg(const RouteMap& map, Vec2 a, Vec2 b) {
  const std::vector<ClearGrid>& levels = map.levels();
  const ClearGrid& fine = levels.front();
  const Vec2 ca = map.to_cells(a), cb = map.to_cells(b);
  if (line_of_sight(fine, ca, cb)) return {a, b};
  for (auto level = levels.rbegin(); level != levels.rend(); ++level) {
    const std::optional<Vec2> ea = level_entry(fine, *level, ca),
                              eb = level_entry(fine, *level, cb);
    if (!ea || !eb) continue;
    const double f = level->factor;  // a power of two: scaling is exact
    std::vector<Vec2> path = any_angle_path(*level, (1.0 / f) * *ea, (1.0 / f) * *eb);
    if (path.empty()) continue;
    for (Vec2& p : path) p = f * p;
    if (!(*ea == ca)) path.insert(path.begin(), ca);
    if (!(*eb == cb)) path.push_back(cb);
    pull_string(fine, path);
    for (Vec2& p : path) p = map.to_world(p);
    path.front() = a;
    path.back() = b;
    return path;
  }
  return {};
}

/// True when the polyline `points` lies in free fine cells.
bool clear_polyline(const RouteMap& map, std::span<const Vec2> points) {
  for (std::size_t i = 1; i < points.size(); ++i)
    if (!line_of_sight(map.levels().front(), map.to_cells(points[i - 1]), map.to_cells(points[i])))
      return false;
  return true;
}

/// The points of an arc of `radius` tangent to both legs of the corner prev → p → next, from
/// the tangent point on the first leg to the one on the second, `step_m` apart at most; none when
/// the tangent points need more than half of either leg (the neighbouring corners own the rest).
std::optional<std::vector<Vec2>> corner_arc(Vec2 prev, Vec2 p, Vec2 next, double radius,
                                            double step_m) {
  const Vec2 u1 = normalized(p - prev), u2 = normalized(next - p);
  const double turn = std::atan2(cross(u1, u2), dot(u1, u2));  // signed, CCW positive
  const double tangent = radius * std::tan(0.5 * std::abs(turn));
  if (!(tangent <= 0.5 * std::min(norm(p - prev), norm(next - p)))) return std::nullopt;
  const Vec2 t1 = p - tangent * u1;
  const Vec2 inward = turn > 0.0 ? Vec2{-u1.y, u1.x} : Vec2{u1.y, -u1.x};
  const Vec2 centre = t1 + radius * inward;
  const int pieces = std::max(1, static_cast<int>(std::ceil(std::abs(turn) * radius / step_m)));
  std::vector<Vec2> arc;
  arc.reserve(static_cast<std::size_t>(pieces) + 1);
  for (int j = 0; j <= pieces; ++j) arc.push_back(centre + rotate(t1 - centre, turn * j / pieces));
  return arc;
}

/// The clear arc of the largest radius (turn_radius_m halved while it does not fit, down to
/// min_turn_radius_m) for the corner at p; none: the vehicle stops there.
std::optional<std::vector<Vec2>> fit_corner(const RouteMap& map, const RoutePlannerParams& params,
                                            Vec2 prev, Vec2 p, Vec2 next) {
  for (double r = params.turn_radius_m; r >= params.min_turn_radius_m * (1.0 - 1e-12); r *= 0.5) {
    std::optional<std::vector<Vec2>> arc = corner_arc(prev, p, next, r, params.arc_step_m);
    if (arc && clear_polyline(map, *arc)) return arc;
  }
  return std::nullopt;
}

double turn_at(Vec2 prev, Vec2 p, Vec2 next) {
  const Vec2 u1 = p - prev, u2 = next - p;
  return std::abs(std::atan2(cross(u1, u2), dot(u1, u2)));
}

void append(Route& route, Vec2 p) {
  if (route.points.empty() || !(route.points.back() == p)) route.points.push_back(p);
}

/// The drivable route through `vertices`: every corner gets an arc (fit_corner) except at the
/// vertices marked `fixed` (the start, the via-points, the goal), which the route passes exactly
/// and stops at when it turns there.
Route smooth(const RouteMap& map, const RoutePlannerParams& params, std::span<const Vec2> vertices,
             std::span<const std::uint8_t> fixed) {
  Route route;
  append(route, vertices.front());
  for (std::size_t i = 1; i + 1 < vertices.size(); ++i) {
    const Vec2 prev = vertices[i - 1], p = vertices[i], next = vertices[i + 1];
    const bool turns = turn_at(prev, p, next) > kStraightRad;
    std::optional<std::vector<Vec2>> arc;
    if (fixed[i] == 0 && turns) arc = fit_corner(map, params, prev, p, next);
    if (arc) {
      for (const Vec2& q : *arc) append(route, q);
      continue;
    }
    if (fixed[i] != 0 || turns) append(route, p);
    if (fixed[i] != 0) route.waypoint_points.push_back(route.points.size() - 1);
    if (turns) route.stops.push_back(route.points.size() - 1);
  }
  append(route, vertices.back());
  route.waypoint_points.push_back(route.points.size() - 1);
  for (std::size_t i = 1; i < route.points.size(); ++i)
    route.length_m += norm(route.points[i] - route.points[i - 1]);
  return route;
}

}  // namespace

std::string RoutePlannerParams::validate() const {
  if (!(min_turn_radius_m > 0.0) || !std::isfinite(min_turn_radius_m))
    return "min_turn_radius_m must be finite and > 0";
  if (!(turn_radius_m >= min_turn_radius_m) || !std::isfinite(turn_radius_m))
    return "turn_radius_m must be finite and >= min_turn_radius_m";
  if (!(arc_step_m > 0.0) || !std::isfinite(arc_step_m)) return "arc_step_m must be finite and > 0";
  return {};
}

const char* to_string(RouteError e) {
  switch (e) {
    case RouteError::none:
      return "none";
    case RouteError::bad_input:
      return "bad_input";
    case RouteError::off_map:
      return "off_map";
    case RouteError::blocked:
      return "blocked";
    case RouteError::unreachable:
      return "unreachable";
  }
  return "?";
}

RouteResult plan_route(const RouteMap& map, const RoutePlannerParams& params, const Pose2& start,
                       std::span<const Vec2> waypoints) {
  if (!map.problem().empty()) return failure(RouteError::bad_input, -1, map.problem());
  if (const std::string p = params.validate(); !p.empty())
    return failure(RouteError::bad_input, -1, p);
  if (waypoints.empty())
    return failure(RouteError::bad_input, -1, "no waypoints: the goal is the last waypoint");
  std::vector<Vec2> points{start.position()};
  points.insert(points.end(), waypoints.begin(), waypoints.end());
  if (std::optional<RouteResult> bad = check_points(map, points)) return std::move(*bad);
  std::vector<Vec2> vertices{points.front()};
  std::vector<std::uint8_t> fixed{1};
  for (std::size_t i = 1; i < points.size(); ++i) {
    const std::vector<Vec2> leg = plan_leg(map, points[i - 1], points[i]);
    const int id = static_cast<int>(i) - 1;
    if (leg.empty())  // the regions agreed, so the fine level finds it: not expected
      return failure(RouteError::unreachable, id, describe(id, points[i]) + " was not reached");
    vertices.insert(vertices.end(), leg.begin() + 1, leg.end());
    fixed.resize(vertices.size(), 0);
    fixed.back() = 1;
  }
  RouteResult r;
  r.route = smooth(map, params, vertices, fixed);
  return r;
}

}  // namespace agv
