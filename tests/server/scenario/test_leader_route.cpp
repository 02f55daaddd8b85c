// The leader's route on a site map (server/scenario/leader_route.hpp): the clearance rule per
// formation, the loader planning the route of a scenario with a map (and the simulator driving
// it, on the shipped warehouse too), nothing planned without a map, and an unreachable waypoint
// as a problem naming it.
#include <gtest/gtest.h>

#include <string>

#include "server/scenario/leader_route.hpp"
#include "server/scenario/map_catalog.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "sim/simulator.hpp"

namespace agv {
namespace {

/// Three vehicles in the warehouse's staging area (sim/scenarios/maps/warehouse.yaml) in
/// `shape` at 1.2 m, driving to `waypoints`.
std::string on_warehouse(const std::string& shape, const std::string& waypoints) {
  return R"({"name": "t", "world": {"map": "warehouse",
      "bounds": {"min_x_m": 0, "min_y_m": 0, "max_x_m": 60, "max_y_m": 40}},
    "vehicles": [{"id": "a", "pose": [7.2, 5.0, 0]}, {"id": "b", "pose": [6.0, 5.0, 0]},
                 {"id": "c", "pose": [4.8, 5.0, 0]}],
    "mission": {"leader": "a", "followers": ["b", "c"],
                "formation": {"shape": ")" +
         shape + R"(", "spacing_m": 1.2}, "waypoints": )" + waypoints + "}}";
}

class LeaderRoute : public ::testing::Test {
 protected:
  void SetUp() override { map_catalog().add_directory(std::string(AGV_SCENARIO_DIR) + "/maps"); }
};

TEST_F(LeaderRoute, ClearanceIsTheFormationsHalfWidthPlusTheMargin) {
  // Column: every slot on the leader's track, so the half-width is a body radius.
  Result<StationScenario> s = parse_scenario(on_warehouse("column", "[[7.2, 15.0]]"));
  ASSERT_TRUE(s.ok()) << format_problems(issues_of(s));
  EXPECT_NEAR(route_clearance_m(*s), 0.15 + kRouteMarginM, 1e-12);
  // Line abreast: followers 1.2 m either side.
  s = parse_scenario(on_warehouse("line_abreast", "[[20.0, 4.5]]"));
  ASSERT_TRUE(s.ok()) << format_problems(issues_of(s));
  EXPECT_NEAR(route_clearance_m(*s), 1.2 + 0.15 + kRouteMarginM, 1e-12);
}

TEST_F(LeaderRoute, TheLoaderPlansTheRouteAndTheSimulatorDrivesIt) {
  // Up the third aisle (11.1 .. 14.1 m): the straight line crosses the second rack row, the
  // route goes round its south-east corner (11.1, 8.0).
  const Result<StationScenario> s = parse_scenario(on_warehouse("column", "[[12.6, 15.0]]"));
  ASSERT_TRUE(s.ok()) << format_problems(issues_of(s));
  const std::vector<Vec2>& route = s->mission.route;
  ASSERT_GT(route.size(), 2u);
  EXPECT_EQ(route.front(), (Vec2{7.2, 5.0}));
  EXPECT_EQ(route.back(), (Vec2{12.6, 15.0}));
  const Result<Route> plan = plan_leader_route(*s);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan->points, route);  // the same plan every time
  const Simulator sim(*s);
  EXPECT_EQ(sim.leader_path().points(), route);
  // Beside the rack the route keeps the clearance from its east face.
  for (const Vec2& p : route)
    EXPECT_FALSE(p.x < 11.1 + route_clearance_m(*s) - 0.05 && p.y > 8.0 && p.y < 14.0)
        << p.x << ", " << p.y;
}

TEST_F(LeaderRoute, TheWarehouseColumnDrivesAPlannedRouteWithoutCollision) {
  // The shipped warehouse with the goal alone: the route is the planner's, round the rack
  // corners at the clearance, and the followers behind the leader still clear them.
  const Result<StationScenario> base =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/warehouse.json");
  ASSERT_TRUE(base.ok()) << format_problems(issues_of(base));
  const Result<StationScenario> s = apply_mission_json(*base, {{"waypoints", {{30.0, 37.0}}}});
  ASSERT_TRUE(s.ok()) << format_problems(issues_of(s));
  ASSERT_GT(s->mission.route.size(), 2u);
  Simulator sim(*s);
  while (!sim.finished()) sim.step();
  EXPECT_TRUE(sim.metrics().goal_reached);
  EXPECT_EQ(sim.metrics().collisions, 0);
  EXPECT_GT(sim.metrics().min_obstacle_clearance_m, 0.0);
}

TEST_F(LeaderRoute, WithoutAMapTheLeaderDrivesStraightLegs) {
  const Result<StationScenario> s =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/paper.json");
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->mission.route.empty());
  const Simulator sim(*s);
  std::vector<Vec2> straight;
  for (const VehicleSpec& v : s->vehicles)
    if (v.id == s->mission.leader) straight.push_back(v.initial_pose.position());
  straight.insert(straight.end(), s->mission.waypoints.begin(), s->mission.waypoints.end());
  EXPECT_EQ(sim.leader_path().points(), straight);
}

TEST_F(LeaderRoute, AWaypointTheFormationDoesNotFitIsAProblemNamingIt) {
  // Line abreast needs 2 × 1.65 m; the aisle is 3 m wide. Waypoint 0 is reachable, 1 is not.
  const Result<StationScenario> s =
      parse_scenario(on_warehouse("line_abreast", "[[20.0, 4.5], [7.2, 15.0]]"));
  ASSERT_FALSE(s.ok());
  const std::vector<Issue> issues = issues_of(s);
  ASSERT_EQ(issues.size(), 1u) << format_problems(issues);
  EXPECT_EQ(issues[0].pointer, "/mission/waypoints/1");
  EXPECT_NE(issues[0].detail.find("blocked"), std::string::npos) << issues[0].detail;
}

}  // namespace
}  // namespace agv
