// Route planner tests: the inflation against brute force, shortest routes on known grids
// (straight line, one wall), clearance and turn radius on random maps, via-points in order,
// every failure naming its point, the unknown-cell policy both ways, and determinism.
#include "control/route_planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "control/route_map.hpp"
#include "control/route_search.hpp"

namespace agv {
namespace {

/// A test site: a grid of cells, all free unless set.
struct Site {
  int width, height;
  double resolution_m;
  Vec2 origin_m;
  std::vector<SiteCell> cells;

  Site(int w, int h, double res, Vec2 origin = {})
      : width(w),
        height(h),
        resolution_m(res),
        origin_m(origin),
        cells(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), SiteCell::free) {}
  SiteCell& at(int x, int y) {
    return cells[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                 static_cast<std::size_t>(x)];
  }
  /// Sets the cells [x0, x1) × [y0, y1) to `c`.
  void fill(int x0, int y0, int x1, int y1, SiteCell c = SiteCell::occupied) {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) at(x, y) = c;
  }
  SiteGridView view() const { return {cells, width, height, resolution_m, origin_m}; }
  Vec2 centre(int x, int y) const { return origin_m + resolution_m * Vec2{x + 0.5, y + 0.5}; }
  /// Centres of the cells a route must keep its distance from under `unknown`.
  std::vector<Vec2> obstacle_centres(UnknownCells unknown) const {
    std::vector<Vec2> out;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const SiteCell c = cells[static_cast<std::size_t>(y * width + x)];
        if (c == SiteCell::occupied ||
            (c == SiteCell::unknown && unknown == UnknownCells::occupied))
          out.push_back(centre(x, y));
      }
    return out;
  }
};

RouteMapParams map_params(double radius_m, UnknownCells unknown = UnknownCells::occupied) {
  RouteMapParams p;
  p.footprint_radius_m = radius_m;
  p.unknown = unknown;
  return p;
}

double segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double len2 = squared_norm(ab);
  const double t = len2 > 0.0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * ab));
}

/// The smallest distance from any point of the polyline to any of `centres` (exact).
double clearance(const std::vector<Vec2>& line, const std::vector<Vec2>& centres) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < line.size(); ++i)
    for (const Vec2& c : centres) best = std::min(best, segment_distance(c, line[i - 1], line[i]));
  return best;
}

/// The radius of the circle through three points (Menger curvature's inverse); ∞ when straight.
double circle_radius(Vec2 a, Vec2 b, Vec2 c) {
  const double area2 = std::abs(cross(b - a, c - a));
  if (area2 <= 1e-15) return std::numeric_limits<double>::infinity();
  return norm(b - a) * norm(c - b) * norm(c - a) / (2.0 * area2);
}

/// The shortest path from s to g that passes above a disc (centre o, radius rho) both see
/// around: two tangents and the arc over the top between them.
double around_disc(Vec2 s, Vec2 g, Vec2 o, double rho) {
  const double ds = norm(s - o), dg = norm(g - o);
  const double between = std::acos(dot(s - o, g - o) / (ds * dg));  // below o, < π
  const double arc = 2.0 * kPi - between - std::acos(rho / ds) - std::acos(rho / dg);
  return std::sqrt(ds * ds - rho * rho) + std::sqrt(dg * dg - rho * rho) + rho * arc;
}

RouteResult plan(const RouteMap& map, Vec2 start, std::vector<Vec2> waypoints,
                 const RoutePlannerParams& params = {}) {
  return plan_route(map, params, Pose2{start.x, start.y, 0.0}, waypoints);
}

// The distance transform against brute force on a random map, both unknown-cell policies: a
// cell is free exactly when its centre is at least r + res·√2/2 from every obstacle centre (the
// cells just outside the map included when unknown counts as occupied).
TEST(RoutePlanner, InflationEqualsBruteForce) {
  std::mt19937_64 rng(11);
  Site site(37, 23, 0.1);
  for (SiteCell& c : site.cells) {
    const std::uint64_t v = rng() % 40;
    c = v == 0 ? SiteCell::occupied : v == 1 ? SiteCell::unknown : SiteCell::free;
  }
  for (const UnknownCells unknown : {UnknownCells::occupied, UnknownCells::free}) {
    const RouteMapParams p = map_params(0.27, unknown);
    const ClearGrid g = inflate_obstacles(site.view(), p);
    std::vector<Vec2> centres = site.obstacle_centres(unknown);
    if (unknown == UnknownCells::occupied) {
      for (int x = -1; x <= site.width; ++x) {
        centres.push_back(site.centre(x, -1));
        centres.push_back(site.centre(x, site.height));
      }
      for (int y = 0; y < site.height; ++y) {
        centres.push_back(site.centre(-1, y));
        centres.push_back(site.centre(site.width, y));
      }
    }
    const double reach = 0.27 + 0.1 * std::sqrt(0.5);
    for (int y = 0; y < site.height; ++y) {
      for (int x = 0; x < site.width; ++x) {
        double d = std::numeric_limits<double>::infinity();
        for (const Vec2& c : centres) d = std::min(d, norm(c - site.centre(x, y)));
        ASSERT_EQ(g.is_free(x, y), d >= reach - 1e-9) << x << "," << y << " d=" << d;
      }
    }
  }
}

TEST(RoutePlanner, EmptyGridGivesTheStraightLine) {
  const Site site(100, 80, 0.1, {-3.0, 2.0});
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.3));
  ASSERT_EQ(map.problem(), "");
  const Vec2 a{-2.0, 3.0}, b{6.0, 9.0};
  const RouteResult r = plan(map, a, {b});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.route.points, (std::vector<Vec2>{a, b}));
  EXPECT_DOUBLE_EQ(r.route.length_m, norm(b - a));
  EXPECT_TRUE(r.route.stops.empty());
  EXPECT_EQ(r.route.waypoint_points, std::vector<std::size_t>{1});
}

// A 10 m × 10 m site at 5 cm with one wall from the bottom edge up to y = 7 m; the route from
// (2, 5) to (8, 5) has to go over its top. No route keeping r from the top cell's centre can be
// shorter than the tangents-and-arc around a disc of radius r there (around_disc, a strict lower
// bound). The planner's own losses, each bounded: the inflation adds res·√2/2 = 3.5 cm and the
// cells round it up by at most one more cell diagonal; the route's corner vertices are centres of
// coarse (0.4 m) cells, so they sit up to half a coarse diagonal (0.28 m) further out; that is
// the disc radius of the upper bound below (the arcs only shorten the route).
TEST(RoutePlanner, SingleWallDetourIsNearTheShortest) {
  Site site(200, 200, 0.05);
  site.fill(100, 0, 101, 140);  // top cell (100, 139): centre (5.025, 6.975)
  const double r = 0.3;
  for (const double coarse_m : {0.4, 0.05}) {
    RouteMapParams p = map_params(r);
    p.coarse_cell_m = coarse_m;
    const RouteMap map = RouteMap::prepare(site.view(), p);
    const Vec2 s{2.0, 5.0}, g{8.0, 5.0}, tip = site.centre(100, 139);
    const RouteResult route = plan(map, s, {g});
    ASSERT_TRUE(route.ok()) << route.message;
    const double lower = around_disc(s, g, tip, r);
    const double upper = around_disc(s, g, tip, r + 0.05 * std::sqrt(2.0) * 1.5 + coarse_m * 0.71);
    EXPECT_GE(route.route.length_m, lower) << "coarse " << coarse_m;
    EXPECT_LE(route.route.length_m, upper) << "coarse " << coarse_m;
    EXPECT_GE(clearance(route.route.points, site.obstacle_centres(UnknownCells::occupied)), r);
  }
}

// 30 random maps (fixed seed) of rectangles, some unknown: every route keeps the footprint
// radius from every obstacle centre, and every point that is not a stop turns no tighter than
// min_turn_radius_m (the circle through it and its neighbours).
TEST(RoutePlanner, RandomMapsKeepClearanceAndTurnRadius) {
  std::mt19937_64 rng(2026);
  const double r = 0.25;
  RoutePlannerParams params;
  params.turn_radius_m = 0.8;
  params.min_turn_radius_m = 0.2;
  int planned = 0, arcs = 0;
  for (int trial = 0; trial < 30; ++trial) {
    Site site(90, 70, 0.1);
    for (int k = 0; k < 24; ++k) {
      const int x = static_cast<int>(rng() % 85), y = static_cast<int>(rng() % 65);
      const int w = 1 + static_cast<int>(rng() % 12), h = 1 + static_cast<int>(rng() % 12);
      site.fill(x, y, std::min(90, x + w), std::min(70, y + h),
                k % 5 == 0 ? SiteCell::unknown : SiteCell::occupied);
    }
    const RouteMap map = RouteMap::prepare(site.view(), map_params(r));
    const auto random_clear = [&] {
      for (;;) {
        const Vec2 p{0.01 * static_cast<double>(rng() % 900),
                     0.01 * static_cast<double>(rng() % 700)};
        if (map.is_clear(p)) return p;
      }
    };
    const Vec2 a = random_clear(), b = random_clear(), c = random_clear();
    const RouteResult route = plan(map, a, {b, c}, params);
    if (!route.ok()) {
      EXPECT_EQ(route.error, RouteError::unreachable) << route.message;
      continue;
    }
    ++planned;
    const std::vector<Vec2>& pts = route.route.points;
    EXPECT_GE(clearance(pts, site.obstacle_centres(UnknownCells::occupied)), r) << trial;
    const std::vector<std::size_t>& stops = route.route.stops;
    for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
      if (std::find(stops.begin(), stops.end(), i) != stops.end()) continue;
      const double radius = circle_radius(pts[i - 1], pts[i], pts[i + 1]);
      EXPECT_GE(radius, params.min_turn_radius_m * (1 - 1e-6)) << trial << " point " << i;
      if (std::isfinite(radius)) ++arcs;
    }
  }
  EXPECT_GE(planned, 15);  // most maps connect: the check is not vacuous
  EXPECT_GE(arcs, 50);
}

TEST(RoutePlanner, ViaPointsAreVisitedInOrder) {
  Site site(120, 80, 0.1);
  site.fill(40, 0, 42, 60);   // wall from the bottom
  site.fill(80, 20, 82, 80);  // wall from the top
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.3));
  const std::vector<Vec2> waypoints{{3.0, 7.0}, {6.0, 1.0}, {10.0, 6.0}, {11.0, 1.0}};
  const RouteResult r = plan(map, {1.0, 1.0}, waypoints);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.route.waypoint_points.size(), waypoints.size());
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    EXPECT_EQ(r.route.points[r.route.waypoint_points[i]], waypoints[i]) << i;
    if (i > 0) {
      EXPECT_LT(r.route.waypoint_points[i - 1], r.route.waypoint_points[i]);
    }
  }
  EXPECT_EQ(r.route.waypoint_points.back(), r.route.points.size() - 1);
  EXPECT_EQ(r.route.points.front(), (Vec2{1.0, 1.0}));
  // The route turns at each via-point: the vehicle stops there.
  for (std::size_t i = 0; i + 1 < waypoints.size(); ++i)
    EXPECT_NE(std::find(r.route.stops.begin(), r.route.stops.end(), r.route.waypoint_points[i]),
              r.route.stops.end());
}

TEST(RoutePlanner, UnreachableWaypointIsNamed) {
  Site site(100, 100, 0.1);
  site.fill(60, 60, 90, 62);  // a closed box around (7.5, 7.5)
  site.fill(60, 88, 90, 90);
  site.fill(60, 60, 62, 90);
  site.fill(88, 60, 90, 90);
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.2));
  const RouteResult r = plan(map, {1.0, 1.0}, {{3.0, 3.0}, {7.5, 7.5}, {2.0, 8.0}});
  EXPECT_EQ(r.error, RouteError::unreachable);
  EXPECT_EQ(r.waypoint, 1);
  EXPECT_NE(r.message.find("waypoint 1"), std::string::npos) << r.message;
}

TEST(RoutePlanner, StartInsideAnInflatedObstacleIsNamed) {
  Site site(100, 100, 0.1);
  site.fill(50, 50, 52, 52);
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.5));
  for (const Vec2 start : {Vec2{5.1, 5.1}, Vec2{5.1, 5.5}}) {  // on it; 0.35 m from it
    const RouteResult r = plan(map, start, {{1.0, 1.0}});
    EXPECT_EQ(r.error, RouteError::blocked) << start.x << "," << start.y;
    EXPECT_EQ(r.waypoint, -1);
  }
  const RouteResult near_waypoint = plan(map, {1.0, 1.0}, {{2.0, 2.0}, {5.4, 5.4}});
  EXPECT_EQ(near_waypoint.error, RouteError::blocked);
  EXPECT_EQ(near_waypoint.waypoint, 1);
}

TEST(RoutePlanner, WaypointOffTheMapIsNamed) {
  const Site site(100, 100, 0.1, {10.0, 10.0});
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.2, UnknownCells::free));
  const RouteResult r = plan(map, {11.0, 11.0}, {{15.0, 15.0}, {20.5, 15.0}, {12.0, 12.0}});
  EXPECT_EQ(r.error, RouteError::off_map);
  EXPECT_EQ(r.waypoint, 1);
  const RouteResult start = plan(map, {9.0, 11.0}, {{15.0, 15.0}});
  EXPECT_EQ(start.error, RouteError::off_map);
  EXPECT_EQ(start.waypoint, -1);
}

// A band of unknown cells across the whole site: as obstacles (the default) it cuts the site in
// two; as free floor the route crosses it straight.
TEST(RoutePlanner, UnknownCellPolicyBothWays) {
  Site site(100, 60, 0.1);
  site.fill(48, 0, 52, 60, SiteCell::unknown);
  const Vec2 a{2.0, 3.0}, b{8.0, 3.0};
  const RouteMap safe = RouteMap::prepare(site.view(), map_params(0.3));
  const RouteResult blocked = plan(safe, a, {b});
  EXPECT_EQ(blocked.error, RouteError::unreachable);
  EXPECT_EQ(blocked.waypoint, 0);
  const RouteMap open = RouteMap::prepare(site.view(), map_params(0.3, UnknownCells::free));
  const RouteResult crossed = plan(open, a, {b});
  ASSERT_TRUE(crossed.ok()) << crossed.message;
  EXPECT_EQ(crossed.route.points, (std::vector<Vec2>{a, b}));
  // The default also keeps the radius from the map's edge (outside counts as unknown).
  EXPECT_EQ(plan(safe, {0.1, 3.0}, {a}).error, RouteError::blocked);
  EXPECT_TRUE(plan(open, {0.1, 3.0}, {a}).ok());
}

// A 0.9 m gap in a wall: 0.3 m of free width after inflating by 0.3 m, less than a 0.4 m coarse
// cell. The coarse levels close it; a finer level finds it.
TEST(RoutePlanner, NarrowPassageIsFoundOnAFinerLevel) {
  Site site(200, 120, 0.05);
  site.fill(100, 0, 101, 52);
  site.fill(100, 70, 101, 120);  // gap: cells 52..69, 0.9 m
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.3));
  ASSERT_GE(map.levels().size(), 4u);
  const RouteResult r = plan(map, {1.0, 1.0}, {{9.0, 5.0}});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_GE(clearance(r.route.points, site.obstacle_centres(UnknownCells::occupied)), 0.3);
}

// The goal 7 cells from a wall, just clear of it: its 0.4 m coarse cell is not all free, so the
// leg joins the coarse level at a free cell nearby (seen from the goal on the fine grid).
TEST(RoutePlanner, PointNearAnObstacleJoinsTheCoarseLevel) {
  Site site(200, 120, 0.05);
  site.fill(100, 0, 101, 80);
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.3));
  const Vec2 goal = site.centre(107, 40);
  ASSERT_TRUE(map.is_clear(goal));
  ASSERT_FALSE(map.levels()[3].is_free(107 / 8, 40 / 8));
  const RouteResult r = plan(map, {1.0, 2.0}, {goal});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.route.points.back(), goal);
  EXPECT_GE(clearance(r.route.points, site.obstacle_centres(UnknownCells::occupied)), 0.3);
}

TEST(RoutePlanner, SameInputGivesTheSameRoute) {
  std::mt19937_64 rng(5);
  Site site(150, 100, 0.1);
  for (int k = 0; k < 40; ++k) {
    const int x = static_cast<int>(rng() % 140), y = static_cast<int>(rng() % 90);
    site.fill(x, y, x + 1 + static_cast<int>(rng() % 8), y + 1 + static_cast<int>(rng() % 8));
  }
  const std::vector<Vec2> waypoints{{7.0, 9.0}, {14.0, 0.8}};
  const RouteMap first = RouteMap::prepare(site.view(), map_params(0.2));
  const RouteMap second = RouteMap::prepare(site.view(), map_params(0.2));
  const RouteResult a = plan(first, {0.6, 0.6}, waypoints);
  const RouteResult b = plan(second, {0.6, 0.6}, waypoints);
  const RouteResult c = plan(first, {0.6, 0.6}, waypoints);
  ASSERT_EQ(a.error, b.error) << a.message;
  EXPECT_EQ(a.route.points, b.route.points);
  EXPECT_EQ(a.route.points, c.route.points);
  EXPECT_EQ(a.route.stops, b.route.stops);
}

TEST(RoutePlanner, BadInputIsReported) {
  Site site(10, 10, 0.1);
  SiteGridView v = site.view();
  v.width = 11;  // cells no longer hold width · height
  const RouteMap bad = RouteMap::prepare(v, map_params(0.1));
  EXPECT_NE(bad.problem(), "");
  EXPECT_EQ(plan(bad, {0.5, 0.5}, {{0.6, 0.6}}).error, RouteError::bad_input);
  const RouteMap map = RouteMap::prepare(site.view(), map_params(0.1, UnknownCells::free));
  EXPECT_EQ(plan(map, {0.5, 0.5}, {}).error, RouteError::bad_input);
  RoutePlannerParams p;
  p.min_turn_radius_m = 0.0;
  EXPECT_EQ(plan(map, {0.5, 0.5}, {{0.6, 0.6}}, p).error, RouteError::bad_input);
  EXPECT_EQ(plan(map, {0.5, 0.5}, {{std::nan(""), 0.6}}).error, RouteError::bad_input);
}

TEST(RoutePlanner, LineOfSightNeedsBothCellsAtACorner) {
  ClearGrid g;
  g.width = 2;
  g.height = 2;
  g.free = {1, 0, 0, 1};  // (0,0) and (1,1) free, touching at the corner (1, 1)
  EXPECT_FALSE(line_of_sight(g, {0.5, 0.5}, {1.5, 1.5}));
  g.free = {1, 1, 1, 1};
  EXPECT_TRUE(line_of_sight(g, {0.5, 0.5}, {1.5, 1.5}));
  g.free = {1, 1, 0, 1};
  EXPECT_FALSE(line_of_sight(g, {0.5, 0.5}, {1.5, 1.5}));
  EXPECT_TRUE(line_of_sight(g, {0.5, 0.5}, {1.5, 0.5}));
  EXPECT_FALSE(line_of_sight(g, {0.5, 0.5}, {0.5, 1.5}));
}

}  // namespace
}  // namespace agv
