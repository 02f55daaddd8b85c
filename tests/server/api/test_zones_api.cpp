// /zones: PUT (token; 201 new, 200 replaced; every bad body a 422 naming the field, nothing
// stored), GET (list, ?scenario=, one), DELETE; a dispatch and a route preview whose leader's leg
// crosses a keep-out zone are 422s naming the waypoint and the zone.
#include <gtest/gtest.h>

#include "control/zones.hpp"

#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;

/// A keep-out square of the paper scenario across the leader's first leg (0, 0) → (4, 0).
json dock_zone() {
  return json::parse(R"({"scenario": "paper", "kind": "keep_out",
    "shape": {"type": "polygon", "vertices": [[2, -1], [3, -1], [3, 1], [2, 1]]}})");
}

std::vector<std::string> pointers(const ApiResponse& r) {
  std::vector<std::string> out;
  const json body = json::parse(r.body);
  for (const json& e : body["errors"]) out.push_back(e["pointer"]);
  return out;
}

TEST(ZonesApi, PutGetListDelete) {
  ApiEnv env(0.0);
  auto r = env.call("PUT", "/api/v1/zones/dock", dock_zone().dump());
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.header("Location"), "/api/v1/zones/dock");
  json j = json::parse(r.body);
  EXPECT_EQ(j["name"], "dock");
  EXPECT_EQ(j["scenario"], "paper");
  EXPECT_EQ(j["breach_action"], "stop_formation");  // the default
  json slow = json::parse(R"({"scenario": "paper", "kind": "slow", "speed_limit_mps": 0.2,
    "breach_action": "stop_vehicle", "shape": {"type": "circle", "center": [20, 5], "radius_m": 2}})");
  ASSERT_EQ(env.call("PUT", "/api/v1/zones/yard", slow.dump()).status, 201);
  slow["speed_limit_mps"] = 0.25;
  r = env.call("PUT", "/api/v1/zones/yard", slow.dump());
  ASSERT_EQ(r.status, 200) << r.body;

  r = env.call("GET", "/api/v1/zones", "", false);
  ASSERT_EQ(r.status, 200);
  j = json::parse(r.body)["zones"];
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["name"], "dock");
  EXPECT_EQ(j[1]["speed_limit_mps"], 0.25);
  EXPECT_EQ(json::parse(env.call("GET", "/api/v1/zones?scenario=corridor", "", false).body)["zones"]
                .size(),
            0u);
  r = env.call("GET", "/api/v1/zones/yard", "", false);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["shape"]["radius_m"], 2.0);

  EXPECT_EQ(env.call("DELETE", "/api/v1/zones/yard").status, 204);
  EXPECT_EQ(env.call("GET", "/api/v1/zones/yard", "", false).status, 404);
  EXPECT_EQ(env.call("DELETE", "/api/v1/zones/yard").status, 404);
}

TEST(ZonesApi, ChangesNeedTheToken) {
  ApiEnv env(0.0);
  EXPECT_EQ(env.call("PUT", "/api/v1/zones/dock", dock_zone().dump(), false).status, 401);
  EXPECT_EQ(env.call("DELETE", "/api/v1/zones/dock", "", false).status, 401);
  EXPECT_EQ(env.store->list_zones().size(), 0u);
}

TEST(ZonesApi, EveryBadBodyIsA422NamingTheFieldAndStoresNothing) {
  ApiEnv env(0.0);
  struct Case {
    std::string edit;  // a JSON merge patch on dock_zone()
    std::vector<std::string> pointers;
  };
  const Case cases[] = {
      {R"({"scenario": null})", {"/scenario"}},
      {R"({"scenario": "nowhere"})", {"/scenario"}},
      {R"({"kind": "forbidden"})", {"/kind"}},
      {R"({"name": "other"})", {"/name"}},
      {R"({"colour": "red"})", {"/colour"}},
      {R"({"breach_action": 3})", {"/breach_action"}},
      {R"({"shape": {"type": "polygon", "vertices": [[0, 0], [1, 1], [1, 0], [0, 1.5]]}})",
       {"/shape/vertices/2"}},
      {R"({"shape": {"type": "polygon", "vertices": [[0, 0], [1, 0]]}})", {"/shape/vertices"}},
      {R"({"shape": {"type": "polygon", "vertices": [[0, 0], [1, "a"], [1, 1]]}})",
       {"/shape/vertices/1"}},
      {R"({"shape": {"type": "circle", "center": [0, 0], "radius_m": 0, "vertices": null}})",
       {"/shape/radius_m"}},
      {R"({"shape": {"type": "circle", "center": [0, 0], "radius_m": 1}})",
       {"/shape/vertices"}},  // the polygon's key left in a circle
      {R"({"shape": {"type": "square"}})", {"/shape/type"}},
      {R"({"shape": null})", {"/shape"}},
      {R"({"kind": "slow", "speed_limit_mps": -1})", {"/speed_limit_mps"}},
      {R"({"kind": "slow", "speed_limit_mps": "slow"})", {"/speed_limit_mps"}},
  };
  for (const Case& c : cases) {
    json body = dock_zone();
    body.merge_patch(json::parse(c.edit));
    const auto r = env.call("PUT", "/api/v1/zones/dock", body.dump());
    EXPECT_EQ(r.status, 422) << c.edit << " " << r.body;
    EXPECT_EQ(r.header("Content-Type"), "application/problem+json");
    EXPECT_EQ(pointers(r), c.pointers) << c.edit << " " << r.body;
  }
  EXPECT_EQ(env.call("PUT", "/api/v1/zones/dock", "[1, 2]").status, 422);
  EXPECT_EQ(env.call("PUT", "/api/v1/zones/dock", "{not json").status, 400);
  EXPECT_EQ(env.call("PUT", "/api/v1/zones/" + std::string(65, 'z'), dock_zone().dump()).status,
            422);
  EXPECT_EQ(env.store->list_zones().size(), 0u);
}

TEST(ZonesApi, AScenarioFileCarriesZonesCheckedAtTheirPointers) {
  ApiEnv env(0.0);
  json doc = json::parse(env.call("GET", "/api/v1/scenarios/paper", "", false).body);
  json zone = dock_zone();
  zone.erase("scenario");
  zone["name"] = "dock";
  zone["shape"]["vertices"][1] = json::array({3, "east"});
  doc["name"] = "zoned";
  doc["world"]["zones"] = json::array({zone});
  auto r = env.call("PUT", "/api/v1/scenarios/zoned", doc.dump());
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(pointers(r), std::vector<std::string>{"/world/zones/0/shape/vertices/1"});
  doc["world"]["zones"][0]["shape"]["vertices"][1] = json::array({3, -1});
  r = env.call("PUT", "/api/v1/scenarios/zoned", doc.dump());
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(json::parse(r.body)["world"]["zones"][0]["name"], "dock");  // written back
}

TEST(ZonesApi, ADispatchWhoseLegCrossesAKeepOutZoneIsA422NamingWaypointAndZone) {
  ApiEnv env(0.0);
  ASSERT_EQ(env.call("PUT", "/api/v1/zones/dock", dock_zone().dump()).status, 201);
  const json body = {{"mission", test::smallest_mission()}};
  auto r = env.call("POST", "/api/v1/runs", body.dump());
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(pointers(r), std::vector<std::string>{"/mission/waypoints/0"});
  EXPECT_NE(r.body.find("dock"), std::string::npos) << r.body;
  EXPECT_EQ(env.store->list_runs(10, "").value().runs.size(), 0u);

  // The same mission previewed: the straight legs are checked the same way.
  r = env.call("POST", "/api/v1/routes/preview", test::smallest_mission().dump(), false);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(pointers(r), std::vector<std::string>{"/waypoints/0"});

  // A zone of another scenario does not apply; once deleted, the mission dispatches.
  json elsewhere = dock_zone();
  elsewhere["scenario"] = "corridor";
  ASSERT_EQ(env.call("PUT", "/api/v1/zones/dock", elsewhere.dump()).status, 200);
  r = env.call("POST", "/api/v1/runs", body.dump());
  EXPECT_EQ(r.status, 202) << r.body;
}

// A simulated run: a follower that starts inside a keep-out zone (the leader's legs are clear)
// raises one critical zone_breach alarm naming it and the zone (cleared by the end of the run).
TEST(ZonesApi, ASimulatedRunRaisesZoneBreachForAVehicleInside) {
  ApiEnv env(0.0);
  const json pit = json::parse(R"({"scenario": "paper", "kind": "keep_out",
    "shape": {"type": "circle", "center": [-5, 5], "radius_m": 0.5}})");
  ASSERT_EQ(env.call("PUT", "/api/v1/zones/pit", pit.dump()).status, 201);
  auto r = env.call("POST", "/api/v1/runs", json{{"mission", test::smallest_mission()}}.dump());
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string id = json::parse(r.body)["id"];
  env.wait_final(id);
  const Result<AlarmPage> page = env.store->list_alarms(100, "");
  ASSERT_TRUE(page.ok());
  int breaches = 0;
  for (const AlarmRecord& a : page->alarms) {
    if (a.kind != AlarmKind::zone_breach) continue;
    ++breaches;
    EXPECT_EQ(a.source.run_id, id);
    EXPECT_EQ(a.source.vehicle_id, "agv2");  // (-5, 5): inside the pit
    EXPECT_NE(a.message.find("'pit'"), std::string::npos) << a.message;
    EXPECT_EQ(a.severity, AlarmSeverity::critical);
    EXPECT_TRUE(a.cleared_at_ms.has_value());
  }
  EXPECT_EQ(breaches, 1);
  // The live view (GET /vehicles, as the stream's vehicles topic) shows the run's world with the
  // zone it drove with.
  r = env.call("GET", "/api/v1/vehicles", "", false);
  ASSERT_EQ(r.status, 200);
  const json runs = json::parse(r.body)["runs"];
  ASSERT_EQ(runs.size(), 1U) << r.body;
  EXPECT_EQ(runs[0]["run_id"], id);
  ASSERT_EQ(runs[0]["zones"].size(), 1U) << r.body;
  EXPECT_EQ(runs[0]["zones"][0]["name"], "pit");
  EXPECT_EQ(runs[0]["zones"][0]["kind"], "keep_out");
  EXPECT_EQ(runs[0]["zones"][0]["shape"]["radius_m"], 0.5);
}

/// The warehouse leader alone along the staging area (footprint: its body radius, 0.15 m).
json warehouse_leader_alone() {
  return {{"scenario", "warehouse"},
          {"leader", "agv1"},
          {"followers", json::array()},
          {"waypoints", {{20.0, 4.5}, {40.0, 4.5}}}};
}

TEST(ZonesApi, RoutePreviewOnAMapGoesAroundAKeepOutZone) {
  ApiEnv env(0.0);
  auto r = env.call("POST", "/api/v1/routes/preview", warehouse_leader_alone().dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  const double before = json::parse(r.body)["length_m"].get<double>();
  // A keep-out disc on the leader's straight line: the route bends around it.
  const json disc = json::parse(R"({"scenario": "warehouse", "kind": "keep_out",
    "shape": {"type": "circle", "center": [30, 4.5], "radius_m": 1.0}})");
  ASSERT_EQ(env.call("PUT", "/api/v1/zones/pillar", disc.dump()).status, 201);
  r = env.call("POST", "/api/v1/routes/preview", warehouse_leader_alone().dump(), false);
  ASSERT_EQ(r.status, 200) << r.body;
  const json j = json::parse(r.body);
  EXPECT_GT(j["length_m"].get<double>(), before + 0.05);
  const std::vector<Zone> zones{{"pillar", ZoneKind::keep_out, ZoneCircle{{30, 4.5}, 1.0}}};
  for (std::size_t k = 1; k < j["points"].size(); ++k) {
    const Vec2 a{j["points"][k - 1][0].get<double>(), j["points"][k - 1][1].get<double>()};
    const Vec2 b{j["points"][k][0].get<double>(), j["points"][k][1].get<double>()};
    EXPECT_FALSE(segment_crosses_zone(zones[0], a, b, 0.15)) << "leg " << k;
  }
}

TEST(ZonesApi, RoutePreviewBlockedByAKeepOutZoneNamesWaypointAndZone) {
  ApiEnv env(0.0);
  // A keep-out band across the whole site between the two waypoints.
  const json band = json::parse(R"({"scenario": "warehouse", "kind": "keep_out",
    "shape": {"type": "polygon", "vertices": [[29, -100], [31, -100], [31, 100], [29, 100]]}})");
  ASSERT_EQ(env.call("PUT", "/api/v1/zones/band", band.dump()).status, 201);
  const auto r = env.call("POST", "/api/v1/routes/preview", warehouse_leader_alone().dump(), false);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(pointers(r), std::vector<std::string>{"/waypoints/1"});
  EXPECT_NE(r.body.find("band"), std::string::npos) << r.body;
}

}  // namespace
}  // namespace agv
