// A world with a site map: the lidar sees its walls, the collision check feels them, the shared
// grid starts from them (sim/map_geometry.hpp, OccupancyGrid::seed_prior).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "sim/lidar.hpp"
#include "sim/map_geometry.hpp"
#include "sim/simulator.hpp"
#include "sim_fixture.hpp"

namespace agv {
namespace {

/// A 20 m × 10 m map at 0.1 m from (-5, -5), free but for a wall one cell thick at x = 5 m
/// (cells ix = 100) from y = -5 to 5, and an unknown strip at y >= 4.
std::shared_ptr<const SiteMap> walled_map() {
  SiteMap m = blank_site_map(0.1, -5.0, -5.0, 200, 100, MapMode::trinary, SiteCell::free);
  for (int iy = 0; iy < m.height; ++iy) m.cells[m.index(100, iy)] = SiteCell::occupied;
  for (int iy = 90; iy < m.height; ++iy)
    for (int ix = 0; ix < 100; ++ix) m.cells[m.index(ix, iy)] = SiteCell::unknown;
  return std::make_shared<const SiteMap>(std::move(m));
}

TEST(MapGeometry, RayStopsAtTheFirstOccupiedCell) {
  const auto map = walled_map();
  const auto d = ray_cast_map(*map, {0.0, 0.0}, {1.0, 0.0}, 10.0);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(*d, 5.0, 1e-9);
  EXPECT_FALSE(ray_cast_map(*map, {0.0, 0.0}, {1.0, 0.0}, 4.9).has_value());
  EXPECT_FALSE(ray_cast_map(*map, {0.0, 0.0}, {-1.0, 0.0}, 10.0).has_value());
  // At 30°: enters the wall's column where x = 5.
  const Vec2 dir{std::cos(kPi / 6), std::sin(kPi / 6)};
  const auto slanted = ray_cast_map(*map, {0.0, 0.0}, dir, 10.0);
  ASSERT_TRUE(slanted.has_value());
  EXPECT_NEAR(*slanted, 5.0 / dir.x, 1e-9);
  // From inside the wall: 0. From off the map: enters at its edge and goes on.
  EXPECT_EQ(ray_cast_map(*map, {5.05, 0.0}, {1.0, 0.0}, 10.0), 0.0);
  const auto outside = ray_cast_map(*map, {-8.0, 0.0}, {1.0, 0.0}, 20.0);
  ASSERT_TRUE(outside.has_value());
  EXPECT_NEAR(*outside, 13.0, 1e-9);
  EXPECT_FALSE(ray_cast_map(*map, {NAN, 0.0}, {1.0, 0.0}, 10.0).has_value());
}

TEST(MapGeometry, ExtentAndWorldBoundsCoverTheMap) {
  World w;
  w.bounds = {-1, -1, 1, 1};
  EXPECT_EQ(world_bounds(w).max_x_m, 1.0);
  w.map = walled_map();
  const Bounds e = map_extent(*w.map);
  EXPECT_NEAR(e.max_x_m, 15.0, 1e-12);
  EXPECT_NEAR(e.max_y_m, 5.0, 1e-12);
  const Bounds b = world_bounds(w);
  EXPECT_NEAR(b.min_x_m, -5.0, 1e-12);
  EXPECT_NEAR(b.max_x_m, 15.0, 1e-12);
}

TEST(MapGeometry, ClearanceIsTheDistanceToTheNearestOccupiedSquare) {
  const auto map = walled_map();
  const MapClearance c = map_clearance(*map, {3.0, 0.25}, 4.0);
  EXPECT_NEAR(c.distance_m, 2.0, 1e-9);
  EXPECT_EQ(c.ix, 100);
  EXPECT_TRUE(std::isinf(map_clearance(*map, {3.0, 0.25}, 1.5).distance_m));
  EXPECT_LT(map_clearance(*map, {5.02, 0.03}, 1.0).distance_m, 0.0);
  // Unknown cells are no obstacle.
  EXPECT_TRUE(std::isinf(map_clearance(*map, {0.0, 4.5}, 3.0).distance_m));
}

TEST(SimMap, LidarSeesTheMapWall) {
  World w;
  w.bounds = {-5, -5, 15, 5};
  w.map = walled_map();
  LidarParams lp;
  lp.beams = 4;  // -pi, -pi/2, 0, pi/2
  lp.range_max_m = 8.0;
  const Lidar lidar(lp);
  LidarScan scan;
  lidar.scan(
      {1.0, 0.0, 0.0}, w, {}, {}, {}, [] { return 0.0; }, scan);
  EXPECT_NEAR(scan.ranges[2], 4.0, 1e-9);
  EXPECT_EQ(scan.hit[2], BeamHit::obstacle);
  EXPECT_TRUE(std::isnan(scan.ranges[0]));
}

TEST(SimMap, TouchingAMapWallIsACollision) {
  Scenario s = test::three_vehicles();
  s.world.bounds = {-5, -5, 15, 5};
  s.world.map = walled_map();
  s.vehicles[0].initial_pose = {4.9, 0, 0};  // body radius 0.15 reaches into the wall at x = 5
  s.vehicles[1].initial_pose = {1, 2, 0};
  s.vehicles[2].initial_pose = {1, -2, 0};
  s.params.sim.duration_s = 1;
  const Simulator sim(s);
  bool on_map = false;
  for (const SimEvent& e : sim.step_events())
    on_map = on_map ||
             (e.kind == EventKind::collision_obstacle && e.vehicle == "agv1" && e.other == "map");
  EXPECT_TRUE(on_map);
  EXPECT_EQ(sim.metrics().collisions, 1);
  EXPECT_NEAR(sim.vehicles()[0].nearest_obstacle_m, -0.05, 1e-9);
  EXPECT_NEAR(sim.vehicles()[1].nearest_obstacle_m, 4.0 - 0.15, 1e-9);
}

TEST(SimMap, TheGridStartsFromTheMap) {
  Scenario s = test::three_vehicles();
  s.world.bounds = {-1, -1, 1, 1};
  s.world.map = walled_map();
  Simulator sim(s);
  const OccupancyGrid& g = sim.grid();
  // The grid covers the map although the bounds do not.
  EXPECT_TRUE(g.cell_of({14.9, 4.9}).has_value());
  EXPECT_NEAR(g.probability({5.05, -3.0}), s.params.grid.clamp_max, 1e-6);  // wall, unseen
  EXPECT_NEAR(g.probability({12.0, -3.0}), s.params.grid.prob_miss, 1e-6);  // free, unseen
  EXPECT_NEAR(g.probability({2.5, 4.8}), 0.5, 1e-12);  // unknown and not yet seen: stays
  EXPECT_GT(g.known_cell_count(), 100u * 100u);
}

TEST(SimMap, SeedingSamplesTheMapAtEachGridCellCentre) {
  GridParams gp;
  gp.resolution_m = 0.05;  // finer than the map's 0.1
  OccupancyGrid g({-5, -5, 15, 5}, gp);
  g.seed_prior(walled_map()->view());
  EXPECT_NEAR(g.probability({5.01, 0.0}), gp.clamp_max, 1e-6);
  EXPECT_NEAR(g.probability({5.09, 0.0}), gp.clamp_max, 1e-6);
  EXPECT_NEAR(g.probability({5.11, 0.0}), gp.prob_miss, 1e-6);
  g.sync_octomap();
  EXPECT_NEAR(g.octomap_probability({5.01, 0.0}), gp.clamp_max, 1e-6);
}

}  // namespace
}  // namespace agv
