// Acceptance runs of the shipped scenarios (issue: "What done means").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "server/scenario/scenario_loader.hpp"
#include "sim/simulator.hpp"

namespace agv {
namespace {

StationScenario load(const std::string& name) {
  Result<StationScenario> l =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/" + name + ".json");
  EXPECT_TRUE(l.ok()) << format_problems(issues_of(l));
  return l.ok() ? *l : StationScenario{};
}

struct Trace {
  RunMetrics metrics;
  double formation_distance = 0.0;      // |slot| of follower 1 (triangle: spacing)
  double last_disturbed_time = -1.0;    // last tick a follower–leader distance was off by > 5 %
  double last_avoid_time = -1.0;        // last tick any vehicle was in avoid or blocked mode
  double max_distance_deviation = 0.0;  // largest relative deviation seen during the run
  double end_time = 0.0;
  double goal_time = -1.0;
};

Trace run(StationScenario sc) {
  Trace t;
  Simulator sim(std::move(sc));
  const std::vector<Vec2> slots = mission_follower_slots(sim.scenario());  // as assigned
  t.formation_distance = slots.empty() ? 0.0 : norm(slots[0]);
  while (!sim.finished()) {
    sim.step();
    const auto& v = sim.vehicles();
    const Vec2 lead = v[0].pose.position();
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (v[k].mode == GuidanceMode::avoid || v[k].mode == GuidanceMode::blocked)
        t.last_avoid_time = sim.time();
      if (v[k].role != VehicleRole::follower || k - 1 >= slots.size()) continue;
      const double want = norm(slots[k - 1]);
      const double dev = std::abs(norm(v[k].pose.position() - lead) - want) / want;
      t.max_distance_deviation = std::max(t.max_distance_deviation, dev);
      if (dev > 0.05) t.last_disturbed_time = sim.time();
    }
    for (const auto& e : sim.step_events())
      if (e.kind == EventKind::goal_reached) t.goal_time = e.time_s;
  }
  t.metrics = sim.metrics();
  t.end_time = sim.time();
  return t;
}

TEST(PaperScenario, ReproducesSection51) {
  StationScenario sc = load("paper");
  ASSERT_EQ(sc.vehicles.size(), 3u);
  EXPECT_EQ(sc.mission.leader, "agv1");
  // Initial poses and gains of §5.1.
  EXPECT_EQ(sc.vehicles[0].initial_pose, (Pose2{0, 0, 0}));
  EXPECT_EQ(sc.vehicles[1].initial_pose, (Pose2{-5, 5, 0}));
  EXPECT_EQ(sc.vehicles[2].initial_pose, (Pose2{5, -5, 0}));
  EXPECT_EQ(sc.params.smc.k1, 2.0);
  EXPECT_EQ(sc.params.smc.k2, 2.0);
  const double r_in = sc.params.repulsion.r_in_m;
  const Trace t = run(sc);
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_EQ(t.metrics.collisions, 0);
  EXPECT_GE(t.metrics.min_inter_agv_distance_m, 2 * r_in);
  EXPECT_LT(t.metrics.final_formation_error_m, 0.1);
  // The obstacles really disturb the formation (vehicles deviate) ...
  EXPECT_GT(t.last_avoid_time, 0.0);
  EXPECT_GT(t.max_distance_deviation, 0.05);
  // ... and after the last avoidance manoeuvre the leader–follower distances come back within
  // 5 % of the formation value and stay there before the leader stops (Figs. 6–7).
  ASSERT_GT(t.goal_time, 0.0);
  EXPECT_LT(t.last_disturbed_time, t.goal_time)
      << "distances still off by > 5 % at t = " << t.last_disturbed_time;
  EXPECT_GT(t.last_disturbed_time, t.last_avoid_time - 1e-9);  // disturbed during avoidance
}

TEST(DynamicCrossingScenario, NoCollisionGoalReached) {
  const Trace t = run(load("dynamic_crossing"));
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_EQ(t.metrics.collisions, 0);
  EXPECT_GT(t.last_avoid_time, 0.0);  // the crossing obstacle forced an avoidance
}

TEST(ClutteredScenario, NoCollisionGoalReached) {
  const Trace t = run(load("cluttered"));
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_EQ(t.metrics.collisions, 0);
}

TEST(CorridorScenario, NoCollisionGoalReached) {
  const Trace t = run(load("corridor"));
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_EQ(t.metrics.collisions, 0);
}

TEST(TenVehicleScenario, GoalReachedInFormation) {
  const Trace t = run(load("ten_vehicles"));
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_EQ(t.metrics.collisions, 0);
  EXPECT_LT(t.metrics.final_formation_error_m, 0.1);
}

/// Smallest distance between two followers moving on synchronised straight paths from their start
/// positions to their slots (placed at the leader's start pose), sampled at 1 % steps.
double synchronised_clearance(const StationScenario& sc, const std::vector<Vec2>& slots) {
  std::map<std::string, Pose2> start;
  for (const VehicleSpec& v : sc.vehicles) start[v.id] = v.initial_pose;
  const Pose2 leader = start.at(sc.mission.leader);
  double best = 1e9;
  for (std::size_t i = 0; i < slots.size(); ++i)
    for (std::size_t j = i + 1; j < slots.size(); ++j) {
      const Vec2 ds = start.at(sc.mission.followers[i]).position() -
                      start.at(sc.mission.followers[j]).position();
      const Vec2 dg = slot_position(leader, slots[i]) - slot_position(leader, slots[j]);
      for (int k = 0; k <= 100; ++k) {
        const double t = k / 100.0;
        const Vec2 d = (1.0 - t) * ds + t * dg;
        best = std::min(best, std::hypot(d.x, d.y));
      }
    }
  return best;
}

TEST(HundredVehicleScenario, OptimalAssignmentKeepsTheFormUpPathsApart) {
  StationScenario sc = load("hundred_vehicles");
  ASSERT_EQ(sc.mission.formation.assignment, SlotAssignment::optimal);
  // Start grid pitch 2 m, slot spacing 1.5 m: CAPT's bound min(2, 1.5)/√2 = 1.06 m.
  EXPECT_GE(synchronised_clearance(sc, mission_follower_slots(sc)), 1.5 / std::sqrt(2.0) - 1e-9);
  // The paper's fixed order (follower k → slot k) on the same grid sends vehicles through each
  // other: what made 37 of them collide while forming up.
  sc.mission.formation.assignment = SlotAssignment::fixed;
  EXPECT_LT(synchronised_clearance(sc, mission_follower_slots(sc)), 0.3);
}

TEST(PaperScenario, FixedAssignmentKeepsThePapersRoles) {
  const StationScenario sc = load("paper");
  EXPECT_EQ(sc.mission.formation.assignment, SlotAssignment::fixed);
  const auto slots = mission_follower_slots(sc);
  const auto shape = formation_slots(sc.mission.formation.shape, 2, sc.mission.formation.spacing_m);
  ASSERT_EQ(slots.size(), 2u);
  EXPECT_EQ(slots[0], shape[0]);
  EXPECT_EQ(slots[1], shape[1]);
}

TEST(HundredVehicleScenario, FormsUpAndReachesTheGoalWithoutCollision) {
  // The whole run (134 s simulated, ~8 s in Release): with fixed order it had 37 collisions.
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "Release only: minutes under ASan, and ten_vehicles covers the same code paths";
#endif
  const Trace t = run(load("hundred_vehicles"));
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_EQ(t.metrics.collisions, 0);
  EXPECT_GE(t.metrics.min_inter_agv_distance_m, 2 * 0.15);  // ≥ 2·r_in
  EXPECT_LT(t.metrics.final_formation_error_m, 0.1);
}

TEST(HundredVehicleScenario, LoadsAndSteps) {
  StationScenario sc = load("hundred_vehicles");
  ASSERT_EQ(sc.vehicles.size(), 100u);
  sc.params.sim.duration_s = 2.0;
  Simulator sim(std::move(sc));
  while (!sim.finished()) sim.step();
  EXPECT_EQ(sim.metrics().steps, 40u);  // 2 s at 20 Hz
}

}  // namespace
}  // namespace agv
