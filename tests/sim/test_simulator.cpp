// Deterministic stepping, metrics and events of the simulator on small synthetic scenarios.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/simulator.hpp"
#include "tests/sim/sim_fixture.hpp"

namespace agv {
namespace {

using test::three_vehicles;

std::uint64_t run(Scenario s) {
  Simulator sim(std::move(s));
  while (!sim.finished()) sim.step();
  return sim.state_hash();
}

TEST(Simulator, FreeSpaceMissionReachesGoalInFormation) {
  Simulator sim(three_vehicles());
  while (!sim.finished()) sim.step();
  const RunMetrics& m = sim.metrics();
  EXPECT_TRUE(m.goal_reached);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_LT(m.final_formation_error_m, 0.1);
  EXPECT_GE(m.min_inter_agv_distance_m, 2 * 0.15);
  const Vec2 leader = sim.vehicles()[0].pose.position();
  EXPECT_LT(norm(leader - Vec2{12, 0}), GuidanceParams{}.goal_tolerance_m + 1e-9);
  // Slots of the default triangle (d = 1.5): (-1.299, ±0.75) behind the leader.
  EXPECT_NEAR(sim.vehicles()[1].pose.y - leader.y, 0.75, 0.1);
  EXPECT_NEAR(sim.vehicles()[2].pose.y - leader.y, -0.75, 0.1);
}

TEST(Simulator, SameSeedSameHashDifferentNoisySeedDifferentHash) {
  Scenario a = three_vehicles();
  a.params.lidar.noise_stddev_m = 0.02;
  a.world.obstacles.push_back({"o1", Circle{{6, 0.1}, 0.4}});
  a.params.sim.duration_s = 15;
  Scenario b = a;
  Scenario c = a;
  c.seed = 2;
  const auto ha = run(a), hb = run(b), hc = run(c);
  EXPECT_EQ(ha, hb);
  EXPECT_NE(ha, hc);
}

TEST(Simulator, WithoutNoiseTheSeedDoesNotMatterButTheScenarioDoes) {
  Scenario a = three_vehicles();
  a.params.sim.duration_s = 5;
  Scenario b = a;
  b.seed = 99;
  Scenario c = a;
  c.vehicles[1].initial_pose.x += 1e-9;
  EXPECT_EQ(run(a), run(b));
  EXPECT_NE(run(a), run(c));
}

TEST(Simulator, CollisionWithObstacleIsRecordedOnce) {
  Scenario s = three_vehicles();
  // A wall across the whole world: the formation cannot pass; VFH+ stops the leader, but a
  // follower placed touching the wall's face is in contact from the start.
  s.world.obstacles.push_back({"wall", Wall{{4, -8}, {4, 8}, 0.2}});
  s.vehicles[0].initial_pose = {3.8, 0, 0};  // centre 0.2 m from the wall's centre line
  s.params.sim.duration_s = 2;
  Simulator sim(std::move(s));
  int collisions = 0;
  while (!sim.finished()) {
    sim.step();
    for (const auto& e : sim.step_events())
      if (e.kind == EventKind::collision_obstacle) ++collisions;
  }
  // Contact at t = 0 (recorded by the constructor) plus one per later new contact: the counter
  // is edge-triggered, never once per tick of contact.
  EXPECT_GE(sim.metrics().collisions, 1);
  EXPECT_EQ(sim.metrics().collisions, 1 + collisions);
  EXPECT_LT(sim.metrics().steps, 100u);
  EXPECT_LT(sim.metrics().min_obstacle_clearance_m, 0.0);
}

TEST(Simulator, VehiclesOutsideTheMissionStandStill) {
  Scenario s = three_vehicles();
  s.vehicles.push_back({"spare", {10, 6, 1.0}, 0.15});
  s.params.sim.duration_s = 3;
  Simulator sim(std::move(s));
  while (!sim.finished()) sim.step();
  EXPECT_EQ(sim.vehicles()[3].pose, (Pose2{10, 6, 1.0}));
  EXPECT_EQ(sim.vehicles()[3].role, VehicleRole::idle);
}

TEST(Simulator, LidarFeedsTheSharedGridAndSeesVehiclesAsVehicles) {
  Scenario s = three_vehicles();
  s.world.obstacles.push_back({"o1", Circle{{3, 0}, 0.5}});
  s.params.sim.duration_s = 0.5;
  Simulator sim(std::move(s));
  sim.step();
  // Straight ahead of agv1 (beam 180 points at +x) the circle's face is 2.5 m away.
  const LidarScan& scan = sim.scan(0);
  ASSERT_EQ(scan.ranges.size(), 360u);
  EXPECT_NEAR(scan.ranges[180], 2.5, 1e-9);
  EXPECT_EQ(scan.hit[180], BeamHit::obstacle);
  EXPECT_GT(sim.grid().probability({2.52, 0.0}), 0.5);
  EXPECT_LT(sim.grid().probability({1.0, 0.0}), 0.5);
  // agv2 at (-3, 2) sees agv1 somewhere; those beams are masked out of VFH+ and the grid.
  bool saw_vehicle = false;
  for (std::size_t k = 0; k < scan.ranges.size(); ++k)
    if (sim.scan(1).hit[k] == BeamHit::vehicle) {
      saw_vehicle = true;
      EXPECT_TRUE(std::isnan(sim.scan(1).vfh_ranges[k]));
    }
  EXPECT_TRUE(saw_vehicle);
}

/// Which vehicles' scans changed over one step (with range noise every scan differs).
std::vector<int> rescanned(Simulator& sim) {
  std::vector<std::vector<double>> before;
  for (std::size_t i = 0; i < sim.vehicles().size(); ++i) before.push_back(sim.scan(i).ranges);
  sim.step();
  std::vector<int> out;
  for (std::size_t i = 0; i < sim.vehicles().size(); ++i)
    if (!std::equal(before[i].begin(), before[i].end(), sim.scan(i).ranges.begin(),
                    sim.scan(i).ranges.end(),
                    [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }))
      out.push_back(static_cast<int>(i));  // NaN (no return) equal to NaN
  return out;
}

Scenario four_near_a_wall(bool stagger) {
  Scenario s = three_vehicles();
  s.vehicles.push_back({"agv4", {2, 3, 0}, 0.15});                    // idle, not in the mission
  s.world.obstacles.push_back({"wall", Wall{{-6, 5}, {6, 5}, 0.2}});  // every vehicle sees it
  s.params.lidar.noise_stddev_m = 0.01;
  s.params.lidar.stagger = stagger;
  return s;  // control 0.05 s, lidar 0.2 s: a scan every 4 steps
}

TEST(Simulator, StaggeredLidarsScanOnTheirOwnStep) {
  // Vehicle i scans on the steps where (step + i) mod 4 = 0: step 1 → agv4 (i = 3), step 2 →
  // agv3, step 3 → agv2, step 4 → agv1, and round again.
  Simulator sim(four_near_a_wall(true));
  for (int round = 0; round < 2; ++round)
    for (int i = 3; i >= 0; --i)
      EXPECT_EQ(rescanned(sim), std::vector<int>{i}) << "round " << round;
}

TEST(Simulator, UnstaggeredLidarsScanTogether) {
  Simulator sim(four_near_a_wall(false));
  for (int k = 1; k <= 3; ++k) EXPECT_TRUE(rescanned(sim).empty()) << "step " << k;
  EXPECT_EQ(rescanned(sim), (std::vector<int>{0, 1, 2, 3}));
}

TEST(Simulator, InvalidParametersAreRejected) {
  Scenario s = three_vehicles();
  s.params.sim.control_period_s = -1;
  EXPECT_THROW(Simulator{s}, std::invalid_argument);
}

}  // namespace
}  // namespace agv
