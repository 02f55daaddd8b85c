// Scenario mistakes: one test per kind, each reported at its exact JSON Pointer with a sentence
// naming what is wrong, every problem of a file at once, nothing reported twice.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "server/scenario/scenario_loader.hpp"
#include "tests/server/scenario/scenario_test_util.hpp"

namespace agv {
namespace {

using namespace scenario_test;
using json_pointer = json::json_pointer;

// ----------------------------------------------------------------------------------------------
// One test per kind of mistake: exact JSON Pointer and a message substring.

TEST(ScenarioErrors, MalformedJsonGivesLineAndColumn) {
  // Line 3 is `  "seed" 1`: the '1' where ':' belongs is column 2 + 6 + 1 + 1 = 10.
  const Result<StationScenario> l = parse_scenario("{\n  \"name\": \"x\",\n  \"seed\" 1\n}");
  EXPECT_ONLY_PROBLEM(l, "", "malformed JSON at line 3, column 10");
  EXPECT_TRUE(has_problem(l, "", "expected ':'")) << format_problems(issues_of(l));
  EXPECT_ONLY_PROBLEM(parse_scenario(""), "", "malformed JSON at line 1, column 1");
  EXPECT_ONLY_PROBLEM(parse_scenario("{} x"), "", "malformed JSON at line 1, column 4");
}

TEST(ScenarioErrors, UnknownKeysAtEveryLevel) {
  json j = paper_json();
  j["colour"] = "red";
  j["world"]["bounds"]["min_z_m"] = 0;
  j["world"]["obstacles"][1]["height_m"] = 1;
  j["vehicles"][2]["name"] = "x";
  j["mission"]["formation"]["angle"] = 1;
  j["mission"]["topology"]["weights"] = 1;
  j["params"]["smc"]["k3"] = 1;
  j["params"]["gravity"] = {};
  j["params"]["recovery"]["spin_s"] = 1;
  j["a/b~c"] = 1;  // escaped per RFC 6901
  const Result<StationScenario> l = parse_scenario(j.dump());
  EXPECT_EQ(issues_of(l).size(), 10u) << format_problems(issues_of(l));
  EXPECT_TRUE(has_problem(l, "/colour", "unknown key 'colour'"));
  EXPECT_TRUE(has_problem(l, "/world/bounds/min_z_m", "unknown key 'min_z_m'"));
  EXPECT_TRUE(has_problem(l, "/world/obstacles/1/height_m", "unknown key"));
  EXPECT_TRUE(has_problem(l, "/vehicles/2/name", "unknown key"));
  EXPECT_TRUE(has_problem(l, "/mission/formation/angle", "unknown key"));
  EXPECT_TRUE(has_problem(l, "/mission/topology/weights", "unknown key"));
  EXPECT_TRUE(has_problem(l, "/params/smc/k3", "unknown key 'k3'"));
  EXPECT_TRUE(has_problem(l, "/params/gravity", "unknown key"));
  EXPECT_TRUE(has_problem(l, "/params/recovery/spin_s", "unknown key 'spin_s'"));
  EXPECT_TRUE(has_problem(l, "/a~1b~0c", "unknown key 'a/b~c'"));
}

TEST(ScenarioErrors, DuplicateKeyInTheText) {
  EXPECT_ONLY_PROBLEM(parse_scenario(R"({"vehicles": [{"id": "a", "id": "b", "pose": [0, 0, 0]}],
                                         "mission": {"leader": "b", "waypoints": [[1, 0]]}})"),
                      "/vehicles/0/id", "duplicate key 'id'");
}

TEST(ScenarioErrors, WrongTypes) {
  expect_only_problems({
      {"/params/smc/k1", "2", "/params/smc/k1", "expected a number, got string"},
      {"/params/lidar/beams", 360.5, "/params/lidar/beams", "expected an integer"},
      {"/world/bounds", json::array(), "/world/bounds", "expected an object, got array"},
      {"/world/obstacles/0/center", json::array({1.0}), "/world/obstacles/0/center",
       "expected a point [x, y], got an array of 1"},
      {"/mission/followers/1", 3, "/mission/followers/1", "expected a string, got number"},
      {"/name", nullptr, "/name", "expected a string, got null"},
      // A vehicle whose pose cannot be read stays at the default [0, 0, 0], on top of agv1: that
      // consequence must not be reported as an overlap.
      {"/vehicles/2/pose/1", "x", "/vehicles/2/pose/1", "expected a number"},
  });
}

TEST(ScenarioErrors, NonFiniteNumbersAreRejected) {
  json j = paper_json();
  std::string text = j.dump();
  const std::string from = "\"k1\":2.0";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "\"k1\":1e999");
  EXPECT_ONLY_PROBLEM(parse_scenario(text), "/params/smc/k1", "not a finite");
  // Through parse_scenario_json a document can hold inf directly.
  j["/params/smc/k2"_json_pointer] = std::numeric_limits<double>::infinity();
  EXPECT_ONLY_PROBLEM(parse_scenario_json(j), "/params/smc/k2", "must be a finite number");
  // And -1e999 inside an array.
  std::string t2 = paper_json().dump();
  const std::string wp = "[28.0,0.0]";
  ASSERT_NE(t2.find(wp), std::string::npos);
  t2.replace(t2.find(wp), wp.size(), "[28.0,-1e999]");
  EXPECT_ONLY_PROBLEM(parse_scenario(t2), "/mission/waypoints/1/1", "not a finite");
}

TEST(ScenarioErrors, OutOfRangeParameters) {
  expect_only_problems({
      {"/params/smc/k1", 0, "/params/smc/k1", "must be a finite number > 0"},
      {"/params/vfh/safety_distance_m", -0.01, "/params/vfh/safety_distance_m",
       "must be a finite number >= 0"},
      {"/params/repulsion/k", 2, "/params/repulsion/k", "must be a finite number <= 0"},
      {"/params/grid/prob_hit", 0.4, "/params/grid/prob_hit",
       "must be a finite number in (0.5, 1)"},
      {"/params/lidar/beams", 0, "/params/lidar/beams", "must be an integer > 0"},
      {"/params/recovery/wait_s", -1, "/params/recovery/wait_s", "must be a finite number >= 0"},
      {"/params/recovery/max_attempts", 0, "/params/recovery/max_attempts",
       "must be an integer > 0"},
      {"/params/recovery/max_attempts", 1.5, "/params/recovery/max_attempts", "integer"},
      {"/params/recovery/occupied_certainty", 1, "/params/recovery/occupied_certainty",
       "must be a finite number in [0, 1)"},
      {"/params/lidar/range_min_m", 5.0, "/params/lidar/range_max_m", "must be > range_min_m (5)"},
      {"/params/repulsion/r_out_m", 0.2, "/params/repulsion/r_out_m", "must be >= 2·r_in_m (0.3)"},
      {"/mission/speed_mps", 1.5, "/mission/speed_mps", "must be <= max_speed_mps (1)"},
      {"/mission/formation/spacing_m", 0, "/mission/formation/spacing_m", "> 0"},
  });
}

TEST(ScenarioErrors, VfhAndRepulsionBoundsAreTheStructs) {
  // The bounds are control/vfh.hpp's and control/repulsion.hpp's tables: the edge values that
  // still work are admitted, the ones that break the algorithm are not.
  EXPECT_TRUE(paper_with("/params/repulsion/k", 0).ok());           // a constant push
  EXPECT_TRUE(paper_with("/params/repulsion/r_out_m", 0.3).ok());   // = 2·r_in
  EXPECT_TRUE(paper_with("/params/vfh/threshold_high", 3.0).ok());  // = threshold_low
  EXPECT_ONLY_PROBLEM(paper_with("/params/vfh/distance_max_m", 0.05), "/params/vfh/distance_max_m",
                      "must be > distance_min_m (0.05)");
  EXPECT_ONLY_PROBLEM(paper_with("/params/vfh/sectors", 1), "/params/vfh/sectors",
                      "must be an integer in [2, 7200]");
  EXPECT_ONLY_PROBLEM(paper_with("/params/vfh/sectors", 7201), "/params/vfh/sectors",
                      "must be an integer in [2, 7200]");
  EXPECT_ONLY_PROBLEM(paper_with("/params/vfh/window_cells", 4), "/params/vfh/window_cells",
                      "must be 0 (derived) or odd and >= 3");
}

TEST(ScenarioErrors, LidarPeriodShorterThanTheControlPeriod) {
  // The simulator scans on control steps; before, such a file loaded and the Simulator threw.
  EXPECT_ONLY_PROBLEM(paper_with("/params/lidar/period_s", 0.01), "/params/lidar/period_s",
                      "must be >= sim.control_period_s (0.05)");
  EXPECT_TRUE(paper_with("/params/lidar/period_s", 0.05).ok());
  // Reported once when the control period is what is wrong.
  EXPECT_ONLY_PROBLEM(paper_with("/params/sim/control_period_s", 0), "/params/sim/control_period_s",
                      "> 0");
}

TEST(ScenarioErrors, NonPositiveRadii) {
  expect_only_problems({
      {"/world/obstacles/0/radius_m", -0.5, "/world/obstacles/0/radius_m",
       "must be a finite number > 0"},
      {"/vehicles/1/body_radius_m", 0, "/vehicles/1/body_radius_m", "must be a finite number > 0"},
      {"/world/dynamic_obstacles",
       json::parse(R"([{"id": "d", "radius_m": 0, "path": [[20, 5]]}])"),
       "/world/dynamic_obstacles/0/radius_m", "> 0"},
  });
}

TEST(ScenarioErrors, PolygonWithFewerThanThreeVertices) {
  expect_only_problems({
      {"/world/obstacles/0",
       json::parse(R"({"id": "p", "type": "polygon", "vertices": [[1, 1], [2, 2]]})"),
       "/world/obstacles/0/vertices", "at least 3 vertices, got 2"},
      {"/world/obstacles/0", json::parse(R"({"id": "p", "type": "polygon",
                                  "vertices": [[10, 1], [11, 2], [12, 3]]})"),
       "/world/obstacles/0/vertices", "zero area"},
  });
}

TEST(ScenarioErrors, WallOfZeroLength) {
  EXPECT_ONLY_PROBLEM(
      paper_with("/world/obstacles/0",
                 json::parse(R"({"id": "w", "type": "wall", "from": [10, 3], "to": [10, 3]})")),
      "/world/obstacles/0", "wall has zero length");
}

TEST(ScenarioErrors, ObstacleTypeMissingOrUnknown) {
  expect_only_problems({
      {"/world/obstacles/0", json::parse(R"({"id": "x", "center": [10, 3]})"), "/world/obstacles/0",
       "missing required key 'type'"},
      {"/world/obstacles/0/type", "cone", "/world/obstacles/0/type",
       "unknown obstacle type 'cone'"},
      {"/world/obstacles/0", json::parse(R"({"id": "x", "type": "circle"})"), "/world/obstacles/0",
       "missing required key 'center'"},
  });
}

TEST(ScenarioErrors, DuplicateIds) {
  json j = paper_json();
  j["vehicles"].push_back(json::parse(R"({"id": "agv2", "pose": [10, 5, 0]})"));
  EXPECT_ONLY_PROBLEM(parse_scenario(j.dump()), "/vehicles/3/id",
                      "duplicate id 'agv2' (first used at /vehicles/1/id)");
  expect_only_problems({
      {"/world/obstacles/2/id", "o1", "/world/obstacles/2/id", "duplicate id 'o1'"},
      // Vehicles and obstacles share one namespace.
      {"/world/obstacles/1/id", "agv3", "/vehicles/2/id", "duplicate id 'agv3'"},
  });
}

TEST(ScenarioErrors, VehiclesOverlappingEachOther) {
  // agv3 at (0.29, 0): centre distance 0.29 m < 0.15 + 0.15 m.
  EXPECT_ONLY_PROBLEM(paper_with("/vehicles/2/pose", json::array({0.29, 0.0, 0.0})),
                      "/vehicles/2/pose",
                      "overlaps vehicle 'agv1' (centre distance 0.29 m < 0.3 m");
  // Exactly touching (0.3 m) is allowed.
  EXPECT_TRUE(paper_with("/vehicles/2/pose", json::array({0.3, 0.0, 0.0})).ok());
}

TEST(ScenarioErrors, VehicleOverlappingStaticObstacles) {
  // o1: circle r 0.5 at (8, 0.2); a vehicle at (8, -0.4) is 0.6 m from its centre: clearance
  // 0.1 m < r_in 0.15 m.
  EXPECT_ONLY_PROBLEM(paper_with("/vehicles/2/pose", json::array({8.0, -0.4, 0.0})),
                      "/vehicles/2/pose", "overlaps static obstacle 'o1'");
  json j = paper_json();
  j["world"]["obstacles"].push_back(
      json::parse(R"({"id": "w", "type": "wall", "from": [4, -6], "to": [6, -6],
                                                    "thickness_m": 1.6})"));  // 0.8 m half
                                                                              // thickness
  j["world"]["obstacles"].push_back(json::parse(R"({"id": "box", "type": "polygon",
                                                    "vertices": [[-6, 4], [-4, 4], [-4, 6], [-6, 6]]})"));
  const Result<StationScenario> l = parse_scenario(j.dump());
  // agv3 (5, -5) is 1.0 m from the wall line: clearance 0.2 m >= 0.15, free. agv2 (-5, 5) is
  // inside the box.
  EXPECT_ONLY_PROBLEM(l, "/vehicles/1/pose", "overlaps static obstacle 'box'");
  j["world"]["obstacles"][3]["thickness_m"] = 1.8;  // clearance 0.1 m < 0.15 m
  EXPECT_TRUE(
      has_problem(parse_scenario(j.dump()), "/vehicles/2/pose", "overlaps static obstacle 'w'"));
}

TEST(ScenarioErrors, VehicleOverlappingDynamicObstacleStart) {
  EXPECT_ONLY_PROBLEM(
      paper_with("/world/dynamic_obstacles",
                 json::parse(R"([{"id": "d", "radius_m": 0.3, "path": [[5.2, -5.2], [5, 5]]}])")),
      "/vehicles/2/pose", "overlaps dynamic obstacle 'd'");
}

TEST(ScenarioErrors, VehicleOutsideTheBounds) {
  // max_x 32: a centre at 31.9 with r 0.15 reaches 32.05.
  EXPECT_ONLY_PROBLEM(paper_with("/vehicles/2/pose", json::array({31.9, 0.0, 0.0})),
                      "/vehicles/2/pose", "outside the bounds (x in [-8, 32], y in [-9, 9])");
  EXPECT_TRUE(paper_with("/vehicles/2/pose", json::array({31.85, 0.0, 0.0})).ok());
}

TEST(ScenarioErrors, WaypointOutsideTheBounds) {
  expect_only_problems({
      {"/mission/waypoints/1", json::array({33.0, 0.0}), "/mission/waypoints/1",
       "outside the bounds"},
      {"/mission/waypoints", json::array(), "/mission/waypoints", "at least one waypoint"},
  });
}

TEST(ScenarioErrors, BoundsOrdering) {
  EXPECT_ONLY_PROBLEM(paper_with("/world/bounds/max_y_m", -9.0), "/world/bounds/max_y_m",
                      "must be > min_y_m (-9)");
}

TEST(ScenarioErrors, MissionLeaderAndFollowers) {
  expect_only_problems({
      {"/mission/leader", "agv9", "/mission/leader", "unknown vehicle id 'agv9'"},
      {"/mission/followers/1", "agv7", "/mission/followers/1", "unknown vehicle id 'agv7'"},
      {"/mission/followers/1", "agv1", "/mission/followers/1",
       "the leader 'agv1' cannot also be a follower"},
      {"/mission/followers/1", "agv2", "/mission/followers/1",
       "duplicate follower 'agv2' (also at /mission/followers/0)"},
  });
  json j = paper_json();
  j["mission"].erase("leader");
  EXPECT_ONLY_PROBLEM(parse_scenario(j.dump()), "/mission", "missing required key 'leader'");
  json k = paper_json();
  k.erase("vehicles");
  const Result<StationScenario> l = parse_scenario(k.dump());
  EXPECT_TRUE(has_problem(l, "", "missing required key 'vehicles'"))
      << format_problems(issues_of(l));
}

TEST(ScenarioErrors, TopologyOfWrongSize) {
  expect_only_problems({
      {"/mission/topology/adjacency", json::parse("[[0, 0], [1, 0]]"),
       "/mission/topology/adjacency", "must be 3x3 over [leader, followers...], got 2 rows"},
      {"/mission/topology/adjacency", json::parse("[[0, 0, 0], [1, 0], [1, 0, 0]]"),
       "/mission/topology/adjacency/1", "row must have 3 entries, got 2"},
      {"/mission/topology/adjacency/2/0", -1, "/mission/topology/adjacency/2/0",
       "must be a finite number >= 0"},
      {"/mission/topology/adjacency/0/1", 1, "/mission/topology/adjacency/0/1",
       "the leader receives from no one"},
      {"/mission/topology/adjacency/1/1", 1, "/mission/topology/adjacency/1/1",
       "does not receive from itself"},
  });
}

TEST(ScenarioErrors, TopologyWithoutSpanningTreeRootedAtTheLeader) {
  // agv3 hears no one.
  expect_only_problems({
      {"/mission/topology/adjacency", json::parse("[[0, 0, 0], [1, 0, 0], [0, 0, 0]]"),
       "/mission/topology",
       "no spanning tree rooted at the leader 'agv1': not reachable from it: 'agv3'"},
      // agv2 and agv3 hear each other only: a cycle the leader does not reach.
      {"/mission/topology/adjacency", json::parse("[[0, 0, 0], [0, 0, 1], [0, 1, 0]]"),
       "/mission/topology", "'agv2', 'agv3'"},
  });
  // A chain agv1 -> agv2 -> agv3 is a spanning tree.
  EXPECT_TRUE(
      paper_with("/mission/topology/adjacency", json::parse("[[0, 0, 0], [1, 0, 0], [0, 1, 0]]"))
          .ok());
  // The same through edges.
  EXPECT_ONLY_PROBLEM(
      paper_with("/mission/topology", json::parse(R"({"edges": [["agv2", "agv3"]]})")),
      "/mission/topology", "not reachable from it: 'agv2'");
}

TEST(ScenarioErrors, TopologyEdgesNameMissionVehicles) {
  expect_only_problems({
      {"/mission/topology", json::parse(R"({"edges": [["agv1", "agv2"], ["agv1", "agv5"]]})"),
       "/mission/topology/edges/1/1", "'agv5' is not the leader or a follower"},
      {"/mission/topology", json::parse(R"({"edges": [["agv1", "agv2"], ["agv2", "agv1"],
                                                                               ["agv1", "agv3"]]})"),
       "/mission/topology/edges/1/1", "the leader receives from no one"},
      {"/mission/topology", json::parse(R"({"edges": [["agv1"]]})"), "/mission/topology/edges/0",
       "expected an edge [from_id, to_id]"},
      {"/mission/topology", json::parse(R"({"edges": [], "adjacency": []})"), "/mission/topology",
       "either 'adjacency' or 'edges'"},
  });
}

TEST(ScenarioErrors, CustomFormationOffsetsCount) {
  json j = paper_json();
  j["mission"]["formation"] = json::parse(R"({"shape": "custom", "offsets": [[-1, 1]]})");
  EXPECT_ONLY_PROBLEM(parse_scenario(j.dump()), "/mission/formation/offsets",
                      "one offset per follower: 2 followers, 1 offsets");
  j["mission"]["formation"]["offsets"].push_back(json::array({-1, -1}));
  EXPECT_TRUE(parse_scenario(j.dump()).ok());
  j["mission"]["formation"]["shape"] = "triangle";
  EXPECT_ONLY_PROBLEM(parse_scenario(j.dump()), "/mission/formation/offsets",
                      "only used with shape 'custom'");
}

TEST(ScenarioErrors, SlotAssignment) {
  expect_only_problems({
      {"/mission/formation/assignment", "best", "/mission/formation/assignment",
       "unknown slot assignment 'best' (expected one of: fixed, optimal)"},
      {"/mission/formation/assignment", 1, "/mission/formation/assignment", "string"},
  });
  const Result<StationScenario> l = paper_with("/mission/formation/assignment", "optimal");
  ASSERT_TRUE(l.ok()) << (l.ok() ? "" : issues_of(l)[0].detail);
  EXPECT_EQ(l->mission.formation.assignment, SlotAssignment::optimal);
  EXPECT_EQ(scenario_to_json(*l)["mission"]["formation"]["assignment"], "optimal");
  EXPECT_EQ(scenario_to_json(
                *load_scenario_file(scenario_path("paper")))["mission"]["formation"]["assignment"],
            "fixed");
}

TEST(ScenarioErrors, UnknownEnumStrings) {
  expect_only_problems({
      {"/mission/formation/shape", "hexagon", "/mission/formation/shape",
       "unknown formation shape 'hexagon' (expected one of: triangle, line_abreast, column, wedge, "
       "diamond, custom)"},
      {"/params/vfh/variant", "fancy", "/params/vfh/variant", "unknown VFH+ variant 'fancy'"},
      {"/params/smc/law", "tanh", "/params/smc/law", "unknown switching law 'tanh'"},
  });
  // Every spelling is accepted.
  for (const char* s : {"triangle", "line_abreast", "column", "wedge", "diamond"})
    EXPECT_TRUE(paper_with("/mission/formation/shape", s).ok()) << s;
  for (const char* s : {"matlab", "paper", "classic"})
    EXPECT_TRUE(paper_with("/params/vfh/variant", s).ok()) << s;
  for (const char* s : {"sign", "saturation"})
    EXPECT_TRUE(paper_with("/params/smc/law", s).ok()) << s;
}

TEST(ScenarioErrors, SeedMustBeANonNegativeInteger) {
  expect_only_problems({
      {"/seed", -1, "/seed", "must be a non-negative integer"},
      {"/seed", 1.5, "/seed", "must be a non-negative integer"},
      {"/seed", "7", "/seed", "expected a non-negative integer, got string"},
  });
  const Result<StationScenario> big = paper_with("/seed", 18446744073709551615ull);
  ASSERT_TRUE(big.ok());
  EXPECT_EQ(big->seed, 18446744073709551615ull);
}

TEST(ScenarioErrors, MissingFile) {
  const Result<StationScenario> l = load_scenario_file("/nonexistent/dir/x.json");
  EXPECT_ONLY_PROBLEM(l, "", "/nonexistent/dir/x.json: No such file or directory");
}

TEST(ScenarioErrors, EveryProblemIsReportedAtOnce) {
  json j = paper_json();
  j["seed"] = -3;
  j["params"]["smc"]["k1"] = -1;
  j["params"]["vfh"]["variant"] = "x";
  j["vehicles"][2]["pose"] = json::array({0.1, 0.0, 0.0});
  j["mission"]["waypoints"][0] = json::array({100.0, 0.0});
  j["world"]["obstacles"][1]["radius_m"] = 0;
  j["bogus"] = true;
  const Result<StationScenario> l = parse_scenario(j.dump());
  EXPECT_FALSE(l.ok());
  std::set<std::string> paths;
  for (const auto& p : issues_of(l)) paths.insert(p.pointer);
  EXPECT_EQ(paths, (std::set<std::string>{"/seed", "/params/smc/k1", "/params/vfh/variant",
                                          "/vehicles/2/pose", "/mission/waypoints/0",
                                          "/world/obstacles/1/radius_m", "/bogus"}))
      << format_problems(issues_of(l));
  EXPECT_EQ(issues_of(l).size(), 7u) << format_problems(issues_of(l));
}

TEST(ScenarioErrors, OwnFieldCheckAndStructValidateDoNotReportTwice) {
  // Both the loader's table and SmcParams::validate reject k1 = -1: one problem, at the field.
  StationScenario s = *load_scenario_file(scenario_path("paper"));
  s.params.smc.k1 = -1.0;
  const auto problems = issues_of(validate_scenario(s));
  ASSERT_EQ(problems.size(), 1u) << format_problems(problems);
  EXPECT_EQ(problems[0], (Issue{"/params/smc/k1", "must be a finite number > 0"}));
}

TEST(ScenarioErrors, RangesDeclaredWithTheStructAreReportedAtTheField) {
  // SmcParams declares min_denominator in (0, 1]; the file reports it at the field, in the same
  // words as SmcParams::validate.
  EXPECT_ONLY_PROBLEM(paper_with("/params/smc/min_denominator", 1.5), "/params/smc/min_denominator",
                      "must be a finite number in (0, 1]");
  SmcParams smc;
  smc.min_denominator = 1.5;
  EXPECT_EQ(smc.validate(), (std::vector<std::string>{"min_denominator must be in (0, 1]"}));
  // GuidanceParams' declared ordering, on its second field.
  expect_only_problems({
      {"/params/guidance/capture_leave_m", 0.1, "/params/guidance/capture_leave_m",
       "must be >= capture_enter_m (0.4) for the hysteresis"},
      {"/params/grid/clamp_max", 0.1, "/params/grid/clamp_max", "must be > clamp_min (0.12)"},
      // A field's supported limit is checked once the value makes sense (beams > 0, at most
      // 3..10000; duration_s > 0, at most a day).
      {"/params/lidar/beams", 2, "/params/lidar/beams", "must be an integer in [3, 10000]"},
      {"/params/sim/duration_s", 1e6, "/params/sim/duration_s", "must be a finite number <= 86400"},
  });
  LidarParams lidar;
  lidar.beams = 2;
  EXPECT_EQ(lidar.validate(), (std::vector<std::string>{"beams must be in [3, 10000]"}));
}

TEST(ScenarioErrors, ValidateCatchesNonFiniteValuesBuiltInCode) {
  StationScenario s = *load_scenario_file(scenario_path("paper"));
  s.vehicles[1].initial_pose.x = std::nan("");
  s.params.sim.duration_s = std::numeric_limits<double>::infinity();
  s.world.obstacles[0].shape = Circle{{std::nan(""), 0.0}, 0.5};
  const auto problems = issues_of(validate_scenario(s));
  EXPECT_TRUE(has_problem(problems, "/vehicles/1/pose", "finite")) << format_problems(problems);
  EXPECT_TRUE(has_problem(problems, "/params/sim/duration_s", "must be a finite number > 0"));
  EXPECT_TRUE(has_problem(problems, "/world/obstacles/0/center", "finite"));
}

}  // namespace
}  // namespace agv
