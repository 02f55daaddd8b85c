// POST /routes/preview: the leader's route on the scenario's map, without a token; a waypoint the
// plan cannot reach is a 422 at /waypoints/<k> (and the same at dispatch); a scenario without a
// map is a 422 at /scenario; a dispatched mission's leader drives the previewed route.
#include <gtest/gtest.h>

#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;

json warehouse_mission(const json& waypoints, const std::string& shape = "column") {
  return {{"scenario", "warehouse"},
          {"leader", "agv1"},
          {"followers", {"agv2", "agv3"}},
          {"formation", {{"shape", shape}, {"spacing_m", 1.2}}},
          {"waypoints", waypoints}};
}

TEST(RoutePreview, PlansTheLeadersRouteOnTheMapWithoutAToken) {
  ApiEnv env(0.0);
  // Along the staging area (7.7 m deep).
  const json body = warehouse_mission({{20.0, 4.5}, {40.0, 4.5}});
  auto r = env.call("POST", "/api/v1/routes/preview", body.dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = json::parse(r.body);
  EXPECT_EQ(j["map"], "warehouse");
  // Column: every slot on the leader's track; the body radius 0.15 plus the 0.3 m margin.
  EXPECT_NEAR(j["footprint_radius_m"].get<double>(), 0.45, 1e-9);
  ASSERT_GE(j["points"].size(), 3u);
  EXPECT_EQ(j["points"][0], json::array({7.2, 5.0}));
  EXPECT_EQ(j["points"].back(), json::array({40.0, 4.5}));
  EXPECT_GT(j["length_m"].get<double>(), 32.8);
  EXPECT_LT(j["length_m"].get<double>(), 34.0);
  EXPECT_EQ(j["waypoint_points"].size(), 2u);
}

TEST(RoutePreview, AnUnreachableWaypointIsA422NamingIt) {
  ApiEnv env(0.0);
  // Waypoint 1 is free floor in a 3 m aisle, but a line abreast (1.65 m either side) does not
  // fit there; dispatching the same mission is the same 422.
  const json body = warehouse_mission({{20.0, 4.5}, {7.2, 15.0}}, "line_abreast");
  auto r = env.call("POST", "/api/v1/routes/preview", body.dump(), false);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/waypoints/1") << r.body;
  r = env.call("POST", "/api/v1/runs", json{{"mission", body}}.dump());
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/mission/waypoints/1") << r.body;
}

TEST(RoutePreview, ADispatchedMissionDrivesThePreviewedRoute) {
  ApiEnv env(0.0);
  // Up the third aisle: round the second rack row's corner, so the route is not the straight
  // line to the waypoint.
  const json body = warehouse_mission({{12.6, 15.0}});
  auto r = env.call("POST", "/api/v1/routes/preview", body.dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  const json preview = json::parse(r.body);
  ASSERT_GT(preview["points"].size(), 2u);
  r = env.call("POST", "/api/v1/runs", json{{"mission", body}}.dump());
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string id = json::parse(r.body)["id"];
  const RunRecord run = env.wait_final(id);
  EXPECT_EQ(run.config["leader_route"], preview["points"]);
  EXPECT_EQ(run.status, RunStatus::succeeded) << run.error.value_or("");
}

TEST(RoutePreview, AScenarioWithoutAMapIsA422) {
  ApiEnv env(0.0);
  auto r = env.call("POST", "/api/v1/routes/preview", test::smallest_mission().dump(), false);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/scenario") << r.body;
}

}  // namespace
}  // namespace agv
