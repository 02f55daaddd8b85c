// POST /routes/preview: the leader's route on the scenario's map, without a token; a waypoint the
// plan cannot reach is a 422 at /waypoints/<k>; a scenario without a map is a 422 at /scenario.
#include <gtest/gtest.h>

#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;

json warehouse_mission(const json& waypoints) {
  return {{"scenario", "warehouse"},
          {"leader", "agv1"},
          {"followers", {"agv2", "agv3"}},
          {"formation", {{"shape", "column"}, {"spacing_m", 1.2}}},
          {"waypoints", waypoints}};
}

TEST(RoutePreview, PlansTheLeadersRouteOnTheMapWithoutAToken) {
  ApiEnv env(0.0);
  // Along the staging area (7.7 m deep): the footprint keeps 2.7 m from the walls and racks.
  const json body = warehouse_mission({{20.0, 4.5}, {40.0, 4.5}});
  auto r = env.call("POST", "/api/v1/routes/preview", body.dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = json::parse(r.body);
  EXPECT_EQ(j["map"], "warehouse");
  // Column: slots 1.2 and 2.4 m behind; 0.15 + 2.4 + 0.15.
  EXPECT_NEAR(j["footprint_radius_m"].get<double>(), 2.7, 1e-9);
  ASSERT_GE(j["points"].size(), 3u);
  EXPECT_EQ(j["points"][0], json::array({7.2, 5.0}));
  EXPECT_EQ(j["points"].back(), json::array({40.0, 4.5}));
  EXPECT_GT(j["length_m"].get<double>(), 32.8);
  EXPECT_LT(j["length_m"].get<double>(), 34.0);
  EXPECT_EQ(j["waypoint_points"].size(), 2u);
}

TEST(RoutePreview, AnUnreachableWaypointIsA422NamingIt) {
  ApiEnv env(0.0);
  // Waypoint 1 is free floor in a 3 m aisle, but the column's footprint (2.7 m) does not fit.
  const json body = warehouse_mission({{20.0, 4.5}, {7.2, 15.0}});
  auto r = env.call("POST", "/api/v1/routes/preview", body.dump(), false);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/waypoints/1") << r.body;
}

TEST(RoutePreview, AScenarioWithoutAMapIsA422) {
  ApiEnv env(0.0);
  auto r = env.call("POST", "/api/v1/routes/preview", test::smallest_mission().dump(), false);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/scenario") << r.body;
}

}  // namespace
}  // namespace agv
