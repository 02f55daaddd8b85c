// POST /formations/preview: the slots are the simulator's (formation_slots, then the mission's
// slot assignment), it needs no token, and a bad mission is 422 like everywhere else.
#include <gtest/gtest.h>

#include "control/formation.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;

json points(const std::vector<Vec2>& ps) {
  json out = json::array();
  for (const Vec2& p : ps) out.push_back({p.x, p.y});
  return out;
}

TEST(FormationPreview, ShapeSlotsInFollowerOrderWithoutAToken) {
  ApiEnv env(0.0);
  const json mission = test::smallest_mission();
  auto r = env.call("POST", "/api/v1/formations/preview", mission.dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = json::parse(r.body);
  EXPECT_EQ(j["scenario"], "paper");
  EXPECT_EQ(j["leader"], "agv1");
  EXPECT_EQ(j["followers"], json::array({"agv2", "agv3"}));
  const json shape = points(formation_slots(FormationShape::triangle, 2, 1.5));
  EXPECT_EQ(j["shape_slots"], shape);
  EXPECT_EQ(j["slots"], shape);  // paper.json: fixed assignment, slot k for follower k
}

TEST(FormationPreview, OptimalAssignmentIsTheSimulatorsAndCustomOffsetsAreKept) {
  ApiEnv env(0.0);
  auto r = env.call("POST", "/api/v1/formations/preview", R"({"scenario": "ten_vehicles"})", false);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = json::parse(r.body);
  const Result<StationScenario> l =
      env.runs->resolve_mission(json::parse(R"({"scenario": "ten_vehicles"})"), "");
  ASSERT_TRUE(l.ok());
  EXPECT_EQ(j["slots"], points(mission_follower_slots(*l)));
  EXPECT_EQ(j["shape_slots"], points(mission_shape_slots(l->mission)));
  EXPECT_NE(j["slots"], j["shape_slots"]);  // the assignment permutes the wedge's slots

  json custom = test::smallest_mission();
  custom["formation"] = {{"shape", "custom"}, {"offsets", {{-1.0, 2.0}, {-3.0, -0.5}}}};
  r = env.call("POST", "/api/v1/formations/preview", custom.dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["slots"], json::parse("[[-1.0, 2.0], [-3.0, -0.5]]"));
}

TEST(FormationPreview, BadMissionsAre400And422) {
  ApiEnv env(0.0);
  EXPECT_EQ(env.call("POST", "/api/v1/formations/preview", "{", false).status, 400);
  json bad = test::smallest_mission();
  bad["leader"] = "agv9";
  auto r = env.call("POST", "/api/v1/formations/preview", bad.dump(), false);
  ASSERT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/leader");
  EXPECT_EQ(env.call("GET", "/api/v1/formations/preview").status, 405);
}

}  // namespace
}  // namespace agv
