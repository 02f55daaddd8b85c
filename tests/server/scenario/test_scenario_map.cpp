// Scenarios on a site map: the "map" key of "world", how names resolve (map_catalog.hpp), the
// placement checks against the map's occupied cells, and the shipped warehouse scenario run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "server/scenario/map_catalog.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "sim/simulator.hpp"

namespace agv {
namespace {

const std::string kMaps = std::string(AGV_SCENARIO_DIR) + "/maps";

/// A scenario on the warehouse map (sim/scenarios/maps/warehouse.yaml): the column of three in
/// the first aisle, `extra` merged into the top level.
std::string on_warehouse(const std::string& vehicles_pose0 = "[7.2, 5.0, 1.57]",
                         const std::string& waypoints = "[[7.2, 21.0]]",
                         const std::string& map = "\"warehouse\"") {
  return R"({"name": "t", "world": {"map": )" + map +
         R"(, "bounds": {"min_x_m": 0, "min_y_m": 0, "max_x_m": 60, "max_y_m": 40}},
    "vehicles": [{"id": "a", "pose": )" +
         vehicles_pose0 + R"(}, {"id": "b", "pose": [7.2, 3.8, 1.57]}],
    "mission": {"leader": "a", "followers": ["b"], "formation": {"shape": "column"},
                "waypoints": )" +
         waypoints + "}}";
}

std::string first_pointer(const Result<StationScenario>& r) {
  const auto issues = issues_of(r);
  return issues.empty() ? std::string("(none)") : issues.front().pointer;
}

class ScenarioMap : public ::testing::Test {
 protected:
  void SetUp() override { map_catalog().add_directory(kMaps); }
};

TEST_F(ScenarioMap, TheMapKeyResolvesAndRoundTrips) {
  const Result<StationScenario> r = parse_scenario(on_warehouse());
  ASSERT_TRUE(r.ok()) << format_problems(issues_of(r));
  ASSERT_NE(r->world.map, nullptr);
  EXPECT_EQ(r->world.map_name, "warehouse");
  EXPECT_EQ(r->world.map->width, 1200);
  EXPECT_EQ(r->world.map->height, 800);
  const nlohmann::json dump = scenario_to_json(*r);
  EXPECT_EQ(dump["world"]["map"], "warehouse");
  const Result<StationScenario> again = parse_scenario(dump.dump());
  ASSERT_TRUE(again.ok()) << format_problems(issues_of(again));
  EXPECT_EQ(again->world.map, r->world.map);  // the catalog keeps one shared copy
}

TEST_F(ScenarioMap, WorldsWithoutAMapWriteNoMapKey) {
  const Result<StationScenario> r =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/paper.json");
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(scenario_to_json(*r)["world"].contains("map"));
  EXPECT_EQ(r->world.map, nullptr);
}

TEST_F(ScenarioMap, BadAndUnknownNamesAreProblemsAtTheMapKey) {
  for (const char* bad : {R"("no_such_map")", R"("../etc/passwd")", R"("a.b")", "42"}) {
    const Result<StationScenario> r =
        parse_scenario(on_warehouse("[7.2, 5.0, 1.57]", "[[7.2, 21.0]]", bad));
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(first_pointer(r), "/world/map") << bad;
  }
  EXPECT_TRUE(valid_map_name("warehouse-2_b"));
  EXPECT_FALSE(valid_map_name(""));
  EXPECT_FALSE(valid_map_name(std::string(65, 'a')));
}

TEST_F(ScenarioMap, AVehicleInsideAWallIsAProblemNamingTheCell) {
  // x = 4.5 is inside the first rack row (x 3.3 .. 5.7 from y 8).
  const Result<StationScenario> r = parse_scenario(on_warehouse("[4.5, 12.0, 1.57]"));
  ASSERT_FALSE(r.ok());
  const auto issues = issues_of(r);
  ASSERT_EQ(issues.size(), 1u) << format_problems(issues);
  EXPECT_EQ(issues[0].pointer, "/vehicles/0/pose");
  EXPECT_NE(issues[0].detail.find("cell ("), std::string::npos) << issues[0].detail;
  EXPECT_NE(issues[0].detail.find("'warehouse'"), std::string::npos) << issues[0].detail;
  // Touching the rack's face with the body is a problem too.
  EXPECT_FALSE(parse_scenario(on_warehouse("[5.8, 12.0, 1.57]")).ok());
  // Clear of the face (0.3 m from it): no placement problem. This vehicle leads, and its route
  // keeps 0.45 m (server/scenario/leader_route.hpp), so the route cannot start there.
  const Result<StationScenario> near = parse_scenario(on_warehouse("[6.0, 12.0, 1.57]"));
  ASSERT_EQ(issues_of(near).size(), 1u) << format_problems(issues_of(near));
  EXPECT_EQ(first_pointer(near), "/mission/leader");
  EXPECT_TRUE(parse_scenario(on_warehouse("[6.2, 12.0, 1.57]")).ok());
}

TEST_F(ScenarioMap, WaypointsMustBeOnTheMapAndNotInAWall) {
  Result<StationScenario> r =
      parse_scenario(on_warehouse("[7.2, 5.0, 1.57]", "[[7.2, 21.0], [4.5, 12]]"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(first_pointer(r), "/mission/waypoints/1");
  // Bounds wider than the map: inside the bounds but off the map.
  const std::string wide = R"({"name": "t", "world": {"map": "warehouse",
      "bounds": {"min_x_m": -20, "min_y_m": 0, "max_x_m": 60, "max_y_m": 40}},
    "vehicles": [{"id": "a", "pose": [7.2, 5.0, 1.57]}],
    "mission": {"leader": "a", "waypoints": [[-10, 5]]}})";
  r = parse_scenario(wide);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(first_pointer(r), "/mission/waypoints/0");
}

TEST_F(ScenarioMap, TheBoundsGrowToCoverTheMap) {
  // Default bounds (-10 .. 10) with the map: vehicles on the map are inside.
  const std::string text = R"({"name": "t", "world": {"map": "warehouse"},
    "vehicles": [{"id": "a", "pose": [7.2, 25.0, 1.57]}],
    "mission": {"leader": "a", "waypoints": [[7.2, 30.0]]}})";
  const Result<StationScenario> r = parse_scenario(text);
  EXPECT_TRUE(r.ok()) << format_problems(issues_of(r));
}

TEST_F(ScenarioMap, AMapTooBigForTheGridIsAProblemAtTheMapKey) {
  // Bounds of 10 m × 10 m fit a 1 cm grid (1 M cells); the warehouse map (60 m × 40 m: 24 M
  // cells > 2^24) does not.
  const std::string text = R"({"name": "t", "world": {"map": "warehouse",
      "bounds": {"min_x_m": 0, "min_y_m": 0, "max_x_m": 10, "max_y_m": 10}},
    "vehicles": [{"id": "a", "pose": [7.2, 5.0, 1.57]}],
    "mission": {"leader": "a", "waypoints": [[7.2, 7.0]]},
    "params": {"grid": {"resolution_m": 0.01}}})";
  const Result<StationScenario> r = parse_scenario(text);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(first_pointer(r), "/world/map");
}

TEST_F(ScenarioMap, ABrokenMapFileIsAProblemAtTheMapKey) {
  const auto dir = std::filesystem::temp_directory_path() / "agv-test-broken-maps";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "broken_map.yaml") << "image: nowhere.pgm\nresolution: 0.05\n";
  map_catalog().add_directory(dir);
  const Result<StationScenario> r =
      parse_scenario(on_warehouse("[7.2, 5.0, 1.57]", "[[7.2, 21.0]]", R"("broken_map")"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(first_pointer(r), "/world/map");
  std::filesystem::remove_all(dir);
}

TEST(WarehouseScenario, DrivesTheAislesWithoutCollision) {
  const Result<StationScenario> l =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/warehouse.json");
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  ASSERT_NE(l->world.map, nullptr);
  Simulator sim(*l);
  while (!sim.finished()) sim.step();
  EXPECT_TRUE(sim.metrics().goal_reached);
  EXPECT_EQ(sim.metrics().collisions, 0);
  EXPECT_GT(sim.metrics().min_obstacle_clearance_m, 0.0);
  EXPECT_LT(sim.metrics().min_obstacle_clearance_m, 2.0);  // the racks were near
}

}  // namespace
}  // namespace agv
