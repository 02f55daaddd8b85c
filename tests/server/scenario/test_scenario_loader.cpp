// Scenario files: every shipped file loads, the JSON round trip is exact, missions overlay and
// validate, every key is documented, and no input makes the loader throw. (Each kind of mistake
// and its JSON Pointer: test_scenario_errors.cpp.)
#include "server/scenario/scenario_loader.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "tests/server/scenario/scenario_test_util.hpp"

namespace agv {
namespace {

using namespace scenario_test;
using json_pointer = json::json_pointer;

// ----------------------------------------------------------------------------------------------
// Shipped files.

TEST(ScenarioFiles, EveryShippedScenarioLoadsWithoutProblems) {
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(AGV_SCENARIO_DIR)) {
    if (e.path().extension() != ".json") continue;
    names.insert(e.path().stem().string());
    const Result<StationScenario> l = load_scenario_file(e.path().string());
    EXPECT_TRUE(l.ok()) << e.path() << "\n" << format_problems(issues_of(l));
    ASSERT_TRUE(l.ok()) << e.path();
    EXPECT_EQ(l->name, e.path().stem().string());
  }
  for (const char* expected :
       {"paper", "corridor", "dynamic_crossing", "cluttered", "ten_vehicles", "hundred_vehicles"})
    EXPECT_TRUE(names.count(expected)) << expected;
}

TEST(ScenarioFiles, PaperMatchesSection51) {
  const Result<StationScenario> l = load_scenario_file(scenario_path("paper"));
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  const StationScenario& s = *l;
  ASSERT_EQ(s.vehicles.size(), 3u);
  EXPECT_EQ(s.vehicles[0].id, "agv1");
  EXPECT_EQ(s.vehicles[0].initial_pose, (Pose2{0.0, 0.0, 0.0}));
  EXPECT_EQ(s.vehicles[1].initial_pose, (Pose2{-5.0, 5.0, 0.0}));
  EXPECT_EQ(s.vehicles[2].initial_pose, (Pose2{5.0, -5.0, 0.0}));
  EXPECT_DOUBLE_EQ(s.vehicles[0].body_radius_m, 0.15);  // default r_in
  EXPECT_EQ(s.mission.leader, "agv1");
  EXPECT_EQ(s.mission.followers, (std::vector<std::string>{"agv2", "agv3"}));
  EXPECT_EQ(s.mission.formation.shape, FormationShape::triangle);
  EXPECT_DOUBLE_EQ(s.mission.formation.spacing_m, 1.5);
  // A rows: AGV1 hears no one; AGV2 and AGV3 hear AGV1.
  EXPECT_EQ(s.mission.adjacency,
            (std::vector<std::vector<double>>{{0, 0, 0}, {1, 0, 0}, {1, 0, 0}}));
  EXPECT_DOUBLE_EQ(s.params.smc.k1, 2.0);
  EXPECT_DOUBLE_EQ(s.params.smc.k2, 2.0);
  EXPECT_DOUBLE_EQ(s.mission.speed_mps, 0.6);
  EXPECT_EQ(s.params.vfh.variant, VfhVariant::matlab);
  // Keys the file leaves out keep the struct defaults.
  EXPECT_DOUBLE_EQ(s.params.repulsion.r_out_m, RepulsionParams{}.r_out_m);
  EXPECT_EQ(s.params.lidar.beams, 360);
  EXPECT_EQ(s.seed, 1u);
  ASSERT_EQ(s.world.obstacles.size(), 3u);
  const auto* c = std::get_if<Circle>(&s.world.obstacles[0].shape);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->center, (Vec2{8.0, 0.2}));
  EXPECT_DOUBLE_EQ(c->radius_m, 0.5);
}

TEST(ScenarioFiles, EdgesTopologyBuildsAdjacencyOverLeaderThenFollowers) {
  // ten_vehicles: agv1 -> agv2, agv1 -> agv3, then agv(i-2) -> agv(i).
  const Result<StationScenario> l = load_scenario_file(scenario_path("ten_vehicles"));
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  const auto& a = l->mission.adjacency;
  ASSERT_EQ(a.size(), 10u);
  double total = 0.0;
  for (const auto& row : a) total += std::accumulate(row.begin(), row.end(), 0.0);
  EXPECT_DOUBLE_EQ(total, 9.0);    // nine edges, one per follower
  EXPECT_DOUBLE_EQ(a[1][0], 1.0);  // agv2 receives from agv1
  EXPECT_DOUBLE_EQ(a[2][0], 1.0);  // agv3 receives from agv1
  EXPECT_DOUBLE_EQ(a[3][1], 1.0);  // agv4 receives from agv2
  EXPECT_DOUBLE_EQ(a[9][7], 1.0);  // agv10 receives from agv8
  EXPECT_DOUBLE_EQ(a[0][1], 0.0);
}

TEST(ScenarioFiles, HundredVehiclesHasAHundredVehiclesInAStar) {
  const Result<StationScenario> l = load_scenario_file(scenario_path("hundred_vehicles"));
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  EXPECT_EQ(l->vehicles.size(), 100u);
  EXPECT_EQ(l->mission.followers.size(), 99u);
  EXPECT_TRUE(l->mission.adjacency.empty());  // star
}

// ----------------------------------------------------------------------------------------------
// Round trip and defaults.

TEST(ScenarioJson, RoundTripOfEveryShippedFileIsExact) {
  for (const char* name :
       {"paper", "corridor", "dynamic_crossing", "cluttered", "ten_vehicles", "hundred_vehicles"}) {
    const Result<StationScenario> a = load_scenario_file(scenario_path(name));
    ASSERT_TRUE(a.ok()) << name << format_problems(issues_of(a));
    const json j = scenario_to_json(*a);
    const Result<StationScenario> b = parse_scenario(j.dump(2));
    ASSERT_TRUE(b.ok()) << name << format_problems(issues_of(b));
    EXPECT_EQ(scenario_to_json(*b).dump(), j.dump()) << name;
  }
}

TEST(ScenarioJson, RoundTripKeepsNonDefaultValuesOfEveryKind) {
  Result<StationScenario> a = load_scenario_file(scenario_path("paper"));
  ASSERT_TRUE(a.ok());
  StationScenario s = *a;
  s.seed = 18446744073709551615ull;  // largest uint64
  s.description = "quote \" slash / tilde ~ ünïcode";
  s.vehicles[1].initial_pose.theta = -2.5;
  s.vehicles[1].body_radius_m = 0.2;
  s.params.smc.law = SwitchingLaw::sign;
  s.params.smc.k_y = 1.0 / 3.0;  // not exactly representable in decimal: must survive
  s.params.vfh.variant = VfhVariant::classic;
  s.params.vfh.window_cells = 17;
  s.params.grid.prob_hit = 0.66;
  s.params.lidar.noise_stddev_m = 0.01;
  s.params.sim.control_period_s = 0.02;
  s.params.drive.max_wheel_speed_radps = 25.0;
  s.params.guidance.follower_speed_margin = 1.25;
  s.params.repulsion.k = -3.0;
  s.params.recovery.wait_s = 2.5;
  s.params.recovery.max_attempts = 5;
  s.mission.formation.shape = FormationShape::custom;
  s.mission.formation.offsets = {{-1.0, 1.0}, {-1.0, -1.0}};
  s.world.obstacles.push_back({"p1", Polygon{{{10.0, 5.0}, {11.0, 5.0}, {10.5, 6.0}}}});
  s.world.obstacles.push_back({"w1", Wall{{0.0, 8.0}, {5.0, 8.0}, 0.3}});
  DynamicObstacle d;
  d.id = "d1";
  d.path = {{20.0, -8.0}, {20.0, 8.0}, {22.0, 8.0}};
  d.loop = true;
  d.start_time_s = 3.5;
  s.world.dynamic_obstacles.push_back(d);
  ASSERT_TRUE(validate_scenario(s).ok()) << format_problems(issues_of(validate_scenario(s)));

  const json j = scenario_to_json(s);
  const Result<StationScenario> b = parse_scenario(j.dump());
  ASSERT_TRUE(b.ok()) << format_problems(issues_of(b));
  EXPECT_EQ(scenario_to_json(*b).dump(), j.dump());
  // Spot checks on the struct itself, not only the dump.
  EXPECT_EQ(b->seed, s.seed);
  EXPECT_EQ(b->description, s.description);
  EXPECT_EQ(b->params.smc.k_y, 1.0 / 3.0);
  EXPECT_EQ(b->params.smc.law, SwitchingLaw::sign);
  EXPECT_EQ(b->params.vfh.variant, VfhVariant::classic);
  EXPECT_EQ(b->params.vfh.window_cells, 17);
  EXPECT_EQ(b->params.recovery.wait_s, 2.5);
  EXPECT_EQ(b->params.recovery.max_attempts, 5);
  EXPECT_EQ(b->mission.formation.offsets[1], (Vec2{-1.0, -1.0}));
  EXPECT_TRUE(b->world.dynamic_obstacles[0].loop);
  EXPECT_EQ(b->world.dynamic_obstacles[0].path.size(), 3u);
  const auto* w = std::get_if<Wall>(&b->world.obstacles[4].shape);
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->b, (Vec2{5.0, 8.0}));
  EXPECT_DOUBLE_EQ(w->thickness_m, 0.3);
}

TEST(ScenarioJson, SnapshotWritesEveryParameterOfEveryGroup) {
  const json p = scenario_to_json(StationScenario{})["params"];
  // Member counts of the structs (methods excluded), so that a new member without a JSON key
  // fails here: drive 7, smc 7 (incl. law), vfh 15 (incl. variant), repulsion 3, guidance 14,
  // recovery 11, lidar 6, grid 9, sim 7 (incl. the latencies, formation tolerance, latency
  // prediction).
  EXPECT_EQ(p.size(), 9u);
  EXPECT_EQ(p["drive"].size(), 7u);
  EXPECT_EQ(p["smc"].size(), 7u);
  EXPECT_EQ(p["vfh"].size(), 15u);
  EXPECT_EQ(p["repulsion"].size(), 3u);
  EXPECT_EQ(p["guidance"].size(), 14u);
  EXPECT_EQ(p["recovery"].size(), 11u);
  EXPECT_EQ(p["lidar"].size(), 6u);
  EXPECT_EQ(p["grid"].size(), 9u);
  EXPECT_EQ(p["sim"].size(), 7u);
  EXPECT_EQ(p["smc"]["law"], "saturation");
  EXPECT_EQ(p["vfh"]["variant"], "matlab");
  EXPECT_EQ(p["vfh"]["sectors"], 360);
  EXPECT_EQ(p["repulsion"]["k"], -2.0);
}

TEST(ScenarioJson, MinimalFileGetsDefaultsAndFollowersDefaultToTheOtherVehicles) {
  const Result<StationScenario> l = parse_scenario(R"({
    "vehicles": [{"id": "a", "pose": [0, 0, 0]}, {"id": "b", "pose": [-2, 1, 0]},
                 {"id": "c", "pose": [-2, -1, 0]}],
    "mission": {"leader": "b", "waypoints": [[5, 0]]}})");
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  EXPECT_EQ(l->mission.followers, (std::vector<std::string>{"a", "c"}));
  EXPECT_TRUE(l->mission.adjacency.empty());
  EXPECT_EQ(scenario_to_json(*l)["params"].dump(),
            scenario_to_json(StationScenario{})["params"].dump());
  EXPECT_DOUBLE_EQ(l->world.bounds.max_x_m, 10.0);
}

TEST(ScenarioJson, BaseScenarioSuppliesEveryKeyTheDocumentOmits) {
  const Result<StationScenario> base = load_scenario_file(scenario_path("paper"));
  ASSERT_TRUE(base.ok());
  const Result<StationScenario> l =
      parse_scenario(R"({"params": {"smc": {"k1": 3.5}}, "seed": 9})", &*base);
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  EXPECT_DOUBLE_EQ(l->params.smc.k1, 3.5);
  EXPECT_DOUBLE_EQ(l->params.smc.k2, 2.0);  // from the base, key by key
  EXPECT_EQ(l->seed, 9u);
  EXPECT_EQ(l->vehicles.size(), 3u);
  EXPECT_EQ(l->world.obstacles.size(), 3u);
  // Arrays replace: one obstacle in the document means one obstacle.
  const Result<StationScenario> r = parse_scenario(
      R"({"world": {"obstacles": [{"type": "circle", "center": [10, 5]}]}})", &*base);
  ASSERT_TRUE(r.ok()) << format_problems(issues_of(r));
  ASSERT_EQ(r->world.obstacles.size(), 1u);
  EXPECT_EQ(r->world.obstacles[0].id, "obstacle-0");  // generated id
  EXPECT_DOUBLE_EQ(r->world.bounds.max_x_m, 32.0);    // bounds kept from the base
}

// ----------------------------------------------------------------------------------------------
// Missions (REST body) and formatting.

TEST(ScenarioMission, ApplyMissionOverlaysAndValidates) {
  const StationScenario base = *load_scenario_file(scenario_path("paper"));
  const Result<StationScenario> ok = apply_mission_json(
      base, json::parse(R"({"waypoints": [[3, 3], [10, -4]], "speed_mps": 0.4})"));
  ASSERT_TRUE(ok.ok()) << format_problems(issues_of(ok));
  EXPECT_EQ(ok->mission.waypoints, (std::vector<Vec2>{{3, 3}, {10, -4}}));
  EXPECT_DOUBLE_EQ(ok->mission.speed_mps, 0.4);
  EXPECT_EQ(ok->mission.leader, "agv1");                     // kept
  EXPECT_EQ(ok->mission.adjacency, base.mission.adjacency);  // kept
  EXPECT_EQ(scenario_to_json(*ok)["params"], scenario_to_json(base)["params"]);

  EXPECT_ONLY_PROBLEM(apply_mission_json(base, json::parse(R"({"leader": "nobody"})")),
                      "/mission/leader", "unknown vehicle id 'nobody'");
  EXPECT_ONLY_PROBLEM(apply_mission_json(base, json::parse(R"({"waypoints": [[0, 50]]})")),
                      "/mission/waypoints/0", "outside the bounds");
  EXPECT_ONLY_PROBLEM(apply_mission_json(base, json::parse(R"([1, 2])")), "/mission",
                      "expected an object, got array");
  EXPECT_ONLY_PROBLEM(apply_mission_json(base, json::parse(R"({"go": true})")), "/mission/go",
                      "unknown key 'go'");
  // mission_to_json is accepted back unchanged.
  const Result<StationScenario> same = apply_mission_json(base, mission_to_json(base.mission));
  ASSERT_TRUE(same.ok()) << format_problems(issues_of(same));
  EXPECT_EQ(scenario_to_json(*same).dump(), scenario_to_json(base).dump());
}

TEST(ScenarioFormat, OneLinePerProblem) {
  EXPECT_EQ(format_problems({{"", "malformed"}, {"/a/0", "bad"}}),
            "(root): malformed\n/a/0: bad\n");
  EXPECT_EQ(json_pointer_escape("a/b~c"), "a~1b~0c");
}

// ----------------------------------------------------------------------------------------------
// Robustness: random byte mutations of a valid file never throw; whatever is accepted survives
// the round trip.

TEST(ScenarioFuzz, RandomMutationsNeverThrow) {
  const std::string original = read_text(scenario_path("paper"));
  ASSERT_FALSE(original.empty());
  std::mt19937 rng(12345);
  const std::string alphabet = "{}[],:\"0123456789.-+eE \n\\/~truefalsn";
  int accepted = 0, rejected = 0;
  for (int iteration = 0; iteration < 3000; ++iteration) {
    std::string text = original;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const std::size_t pos = rng() % text.size();
      switch (rng() % 4) {
        case 0:
          text[pos] = static_cast<char>(rng() % 256);
          break;  // flip
        case 1:
          text.erase(pos, 1 + rng() % 3);
          break;  // delete
        case 2:
          text.insert(pos, 1, alphabet[rng() % alphabet.size()]);
          break;  // insert
        default:
          text[pos] = alphabet[rng() % alphabet.size()];
          break;  // replace
      }
    }
    Result<StationScenario> l = Problem{};
    ASSERT_NO_THROW(l = parse_scenario(text)) << text;
    EXPECT_EQ(l.ok(), issues_of(l).empty());
    for (const auto& p : issues_of(l)) {
      EXPECT_FALSE(p.detail.empty());
      EXPECT_TRUE(p.pointer.empty() || p.pointer[0] == '/') << p.pointer;
    }
    if (l.ok()) {
      ++accepted;
      const json j = scenario_to_json(*l);
      const Result<StationScenario> again = parse_scenario(j.dump());
      ASSERT_TRUE(again.ok()) << format_problems(issues_of(again));
      EXPECT_EQ(scenario_to_json(*again).dump(), j.dump());
    } else {
      ++rejected;
    }
  }
  // Both outcomes occur (a mutation inside a description string stays valid).
  EXPECT_GT(accepted, 0);
  EXPECT_GT(rejected, 0);
}

// ----------------------------------------------------------------------------------------------
// The format's documentation names every key the loader writes.

void collect_keys(const json& j, std::set<std::string>& keys) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      keys.insert(it.key());
      collect_keys(it.value(), keys);
    }
  } else if (j.is_array()) {
    for (const auto& e : j) collect_keys(e, keys);
  }
}

TEST(ScenarioDocs, EveryKeyIsDocumented) {
  const std::string doc = read_text(std::string(AGV_SOURCE_DIR) + "/docs/scenarios.md");
  ASSERT_FALSE(doc.empty());
  StationScenario s = *load_scenario_file(scenario_path("paper"));
  s.world.obstacles.push_back({"p", Polygon{{{1, 1}, {2, 1}, {2, 2}}}});
  s.world.obstacles.push_back({"w", Wall{}});
  s.world.dynamic_obstacles.push_back({});
  std::set<std::string> keys{"edges"};
  collect_keys(scenario_to_json(s), keys);
  // Table rows name a key as `key` or, nested, as `parent.key`.
  for (const auto& k : keys)
    EXPECT_TRUE(doc.find("`" + k + "`") != std::string::npos ||
                doc.find("." + k + "`") != std::string::npos)
        << "undocumented key " << k;
}

}  // namespace
}  // namespace agv
