// The REST router called directly (no sockets): every route and every error class.
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "server/http/static_files.hpp"
#include "server/http/ws_protocol.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;
using test::body_json;
using test::drain;
using test::smallest_mission;

json problem_of(const ApiResponse& r) {
  EXPECT_EQ(r.header("Content-Type").value_or(""), "application/problem+json");
  json j = json::parse(r.body);
  EXPECT_EQ(j["status"], r.status);
  EXPECT_TRUE(j.contains("title"));
  return j;
}

std::string dispatch_body() { return json{{"mission", smallest_mission()}}.dump(); }

TEST(ApiRoutes, RouteTableEqualsOpenApiPathsAndMethods) {
  const json doc = json::parse(openapi_document());
  EXPECT_EQ(doc["openapi"], "3.1.0");
  EXPECT_EQ(doc["servers"][0]["url"], "/api/v1");
  std::set<std::pair<std::string, std::string>> documented;
  for (auto& [path, item] : doc["paths"].items())
    for (auto& [method, op] : item.items())
      if (method != "parameters") {
        std::string m = method;
        std::transform(m.begin(), m.end(), m.begin(),
                       [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
        documented.emplace(m, path);
      }
  const auto table = api_routes();
  const std::set<std::pair<std::string, std::string>> routed(table.begin(), table.end());
  EXPECT_EQ(routed.size(), table.size()) << "duplicate route";
  EXPECT_EQ(routed, documented);
  // 24 + four alarm and stop routes + four site map routes + the route preview + four zone routes
  // + GET /whoami
  EXPECT_EQ(routed.size(), 38U);
}

TEST(ApiHelpers, PercentDecodeAndConstantTimeEqual) {
  EXPECT_EQ(percent_decode("a%20b%2Fc", false).value(), "a b/c");
  EXPECT_EQ(percent_decode("a+b", true).value(), "a b");
  EXPECT_EQ(percent_decode("a+b", false).value(), "a+b");
  EXPECT_FALSE(percent_decode("%2", false));
  EXPECT_FALSE(percent_decode("%zz", false));
  EXPECT_FALSE(percent_decode("a%00", false));
  EXPECT_TRUE(constant_time_equal("secret", "secret"));
  EXPECT_FALSE(constant_time_equal("secret", "secreT"));
  EXPECT_FALSE(constant_time_equal("secret", "secret2"));
  EXPECT_FALSE(constant_time_equal("", "x"));
}

TEST(ApiHelpers, RleBase64RoundTrip) {
  std::vector<std::uint8_t> cells(1000, 0);
  cells[10] = 255;
  cells[11] = 128;
  for (int i = 600; i < 700; ++i) cells[i] = 7;
  const std::string enc = rle_base64(cells);
  // Runs: 10 zeros, 255, 128, 588 zeros (256+256+76), 100 sevens, 300 zeros (256+44) → 9 pairs,
  // 18 bytes → 24 base64 characters.
  EXPECT_EQ(enc.size(), 24U);
  EXPECT_EQ(rle_base64_decode(enc).value(), cells);
  EXPECT_FALSE(rle_base64_decode("abc"));
}

TEST(Api, HealthVehiclesAndScenariosBeforeAnyRun) {
  ApiEnv env(0.0);
  auto h = env.call("GET", "/api/v1/health", "", false);
  ASSERT_EQ(h.status, 200);
  json hj = json::parse(h.body);
  EXPECT_EQ(hj["status"], "ok");
  EXPECT_EQ(hj["session_id"], "s-test");
  EXPECT_EQ(hj["database"]["journal_mode"], "wal");

  auto v = env.call("GET", "/api/v1/vehicles", "", false);
  ASSERT_EQ(v.status, 200);
  json vj = json::parse(v.body);
  ASSERT_EQ(vj["vehicles"].size(), 3U);
  EXPECT_EQ(vj["vehicles"][1]["id"], "agv2");
  EXPECT_EQ(vj["vehicles"][1]["role"], "idle");
  EXPECT_EQ(vj["vehicles"][1]["pose"]["x_m"], -5.0);  // paper.json: agv2 at [-5, 5, 0]
  EXPECT_EQ(vj["run_status"], "idle");

  auto s = env.call("GET", "/api/v1/scenarios", "", false);
  ASSERT_EQ(s.status, 200);
  bool paper = false;
  const json list = json::parse(s.body);
  for (auto& x : list["scenarios"]) paper |= x["name"] == "paper" && x["default"] == true;
  EXPECT_TRUE(paper);
  auto g = env.call("GET", "/api/v1/scenarios/paper", "", false);
  ASSERT_EQ(g.status, 200);
  EXPECT_EQ(json::parse(g.body)["params"]["smc"]["k1"], 2.0);
  EXPECT_EQ(problem_of(env.call("GET", "/api/v1/scenarios/nope", "", false))["status"], 404);
}

TEST(Api, ErrorClasses) {
  ApiEnv env(0.0);
  // 404: unknown path, outside the API.
  EXPECT_EQ(env.call("GET", "/api/v1/nothing").status, 404);
  EXPECT_EQ(env.call("GET", "/api/v2/health").status, 404);
  EXPECT_EQ(env.call("GET", "/api/v1x").status, 404);
  // 405 with Allow.
  auto r = env.call("DELETE", "/api/v1/health");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.header("Allow").value_or(""), "GET");
  r = env.call("PATCH", "/api/v1/runs");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.header("Allow").value_or(""), "GET, POST");
  problem_of(r);
  // 401: missing and wrong token, with WWW-Authenticate.
  r = env.call("POST", "/api/v1/runs", dispatch_body(), false);
  EXPECT_EQ(r.status, 401);
  EXPECT_TRUE(r.header("WWW-Authenticate"));
  r = env.call("POST", "/api/v1/runs", dispatch_body(), false, {{"authorization", "Bearer wrong"}});
  EXPECT_EQ(r.status, 401);
  r = env.call("POST", "/api/v1/runs", dispatch_body(), false,
               {{"authorization", std::string("Basic ") + test::kToken}});
  EXPECT_EQ(r.status, 401);
  // 400: malformed JSON, with the byte position: `{"mission": ` is 12 bytes, the parser fails
  // at 13.
  r = env.call("POST", "/api/v1/runs", R"({"mission": )");
  EXPECT_EQ(r.status, 400);
  json p = problem_of(r);
  EXPECT_EQ(p["position"], 13);
  // 413: body over 1 MiB.
  r = env.call("PUT", "/api/v1/scenarios/big", std::string(1024 * 1024 + 1, ' '));
  EXPECT_EQ(r.status, 413);
  // 422: one entry per problem with a JSON Pointer.
  json bad = smallest_mission();
  bad["leader"] = "agv9";
  bad["speed_mps"] = -1;
  r = env.call("POST", "/api/v1/runs", json{{"mission", bad}}.dump());
  ASSERT_EQ(r.status, 422);
  p = problem_of(r);
  std::set<std::string> pointers;
  for (auto& e : p["errors"]) pointers.insert(e["pointer"].get<std::string>());
  EXPECT_TRUE(pointers.count("/mission/leader")) << p.dump();
  EXPECT_TRUE(pointers.count("/mission/speed_mps")) << p.dump();
  r = env.call("POST", "/api/v1/runs", "{}");
  EXPECT_EQ(r.status, 422);
  r = env.call("POST", "/api/v1/runs",
               json{{"mission", smallest_mission()}, {"rerun_of", "x"}}.dump());
  EXPECT_EQ(r.status, 422);
  r = env.call("POST", "/api/v1/runs", R"({"rerun_of": "r-0000000000000-00000000"})");
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/rerun_of");
  r = env.call("POST", "/api/v1/runs", R"({"mission": {"scenario": "nope"}})");
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/mission/scenario");
  // Parameter overrides map to /mission/params/...
  json ov = smallest_mission();
  ov["params"] = {{"smc", {{"k1", -3}}}};
  r = env.call("POST", "/api/v1/runs", json{{"mission", ov}}.dump());
  ASSERT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/mission/params/smc/k1");
  // 426 on the WebSocket endpoint without an upgrade.
  EXPECT_EQ(env.call("GET", "/api/v1/stream").status, 426);
  // Bad query values: 400.
  EXPECT_EQ(env.call("GET", "/api/v1/runs?page_size=0").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/runs?page_size=abc").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/runs?status=done").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/runs?page_token=%%%").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/runs?page_token=bm9wZQ").status, 400);
  // 404 for a run that does not exist, on every run route.
  for (const char* t :
       {"/api/v1/runs/r-1", "/api/v1/runs/r-1/telemetry", "/api/v1/runs/r-1/events"})
    EXPECT_EQ(env.call("GET", t).status, 404) << t;
  EXPECT_EQ(env.call("POST", "/api/v1/runs/r-1/cancellation").status, 404);
  EXPECT_EQ(env.call("DELETE", "/api/v1/runs/r-1").status, 404);
}

// A valid scenario the store cannot keep is the station's failure (503), and nothing is kept.
TEST(Api, PutScenarioTheStoreCannotKeepIs503AndChangesNothing) {
  ApiEnv env(0.0);
  {
    SQLite::Database db(env.store->path(), SQLite::OPEN_READWRITE);
    db.exec("DROP TABLE scenarios");
  }
  std::ifstream in(std::string(AGV_SCENARIO_DIR) + "/paper.json");
  std::stringstream paper;
  paper << in.rdbuf();
  json doc = json::parse(paper.str());
  doc.erase("name");  // the URL names it
  const ApiResponse r = env.call("PUT", "/api/v1/scenarios/kept", doc.dump());
  EXPECT_EQ(r.status, 503) << r.body;
  EXPECT_NE(json::parse(r.body)["detail"].get<std::string>().find("could not store the scenario"),
            std::string::npos);
  EXPECT_EQ(env.call("GET", "/api/v1/scenarios/kept").status, 404);
}

TEST(Api, PutScenarioValidatesLikeFiles) {
  ApiEnv env(0.0);
  std::ifstream in(std::string(AGV_SCENARIO_DIR) + "/paper.json");
  std::stringstream ss;
  ss << in.rdbuf();
  json doc = json::parse(ss.str());
  EXPECT_EQ(env.call("PUT", "/api/v1/scenarios/paper2", doc.dump(), false).status, 401);
  doc["name"] = "other";
  auto r = env.call("PUT", "/api/v1/scenarios/paper2", doc.dump());
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/name");
  doc.erase("name");
  doc["params"]["smc"]["k1"] = "fast";
  r = env.call("PUT", "/api/v1/scenarios/paper2", doc.dump());
  ASSERT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/params/smc/k1");
  doc["params"]["smc"]["k1"] = 3.0;
  r = env.call("PUT", "/api/v1/scenarios/paper2", doc.dump());
  ASSERT_EQ(r.status, 201);
  EXPECT_EQ(r.header("Location").value_or(""), "/api/v1/scenarios/paper2");
  EXPECT_EQ(env.call("PUT", "/api/v1/scenarios/paper2", doc.dump()).status, 200);
  auto g = env.call("GET", "/api/v1/scenarios/paper2");
  ASSERT_EQ(g.status, 200);
  EXPECT_EQ(json::parse(g.body)["params"]["smc"]["k1"], 3.0);
  // A mission can name it.
  json m = smallest_mission();
  m["scenario"] = "paper2";
  EXPECT_EQ(env.call("POST", "/api/v1/missions", m.dump()).status, 201);
}

TEST(Api, MissionsCrud) {
  ApiEnv env(0.0);
  json m = smallest_mission();
  m["name"] = "triangle east";
  json bad = m;
  bad["followers"] = {"agv2", "agv2"};
  auto r = env.call("POST", "/api/v1/missions", bad.dump());
  ASSERT_EQ(r.status, 422);
  EXPECT_EQ(json::parse(r.body)["errors"][0]["pointer"], "/followers/1");
  r = env.call("POST", "/api/v1/missions", m.dump());
  ASSERT_EQ(r.status, 201);
  const json created = json::parse(r.body);
  const std::string id = created["id"];
  EXPECT_EQ(r.header("Location").value_or(""), "/api/v1/missions/" + id);
  EXPECT_EQ(created["name"], "triangle east");
  EXPECT_EQ(json::parse(env.call("GET", "/api/v1/missions").body)["missions"].size(), 1U);
  EXPECT_EQ(json::parse(env.call("GET", "/api/v1/missions/" + id).body)["definition"]["speed_mps"],
            0.6);
  m["speed_mps"] = 0.4;
  r = env.call("PUT", "/api/v1/missions/" + id, m.dump());
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(json::parse(r.body)["definition"]["speed_mps"], 0.4);
  EXPECT_EQ(env.call("PUT", "/api/v1/missions/" + id, bad.dump()).status, 422);
  EXPECT_EQ(env.call("PUT", "/api/v1/missions/m-none", m.dump()).status, 404);
  // Dispatch the saved mission.
  r = env.call("POST", "/api/v1/runs", json{{"mission_id", id}}.dump());
  ASSERT_EQ(r.status, 202);
  const RunRecord run = env.wait_final(json::parse(r.body)["id"]);
  EXPECT_EQ(run.config["mission"]["speed_mps"], 0.4);
  EXPECT_EQ(env.call("POST", "/api/v1/runs", R"({"mission_id": "m-none"})").status, 422);
  EXPECT_EQ(env.call("DELETE", "/api/v1/missions/" + id, "", false).status, 401);
  EXPECT_EQ(env.call("DELETE", "/api/v1/missions/" + id).status, 204);
  EXPECT_EQ(env.call("GET", "/api/v1/missions/" + id).status, 404);
}

TEST(Api, DispatchRunsToSuccessAndRecordsEverything) {
  ApiEnv env(0.0);
  auto r = env.call("POST", "/api/v1/runs", dispatch_body());
  ASSERT_EQ(r.status, 202) << r.body;
  const json accepted = json::parse(r.body);
  const std::string id = accepted["id"];
  EXPECT_EQ(r.header("Location").value_or(""), "/api/v1/runs/" + id);
  const RunRecord run = env.wait_final(id);
  ASSERT_EQ(run.status, RunStatus::succeeded) << run.error.value_or("");
  json got = json::parse(env.call("GET", "/api/v1/runs/" + id).body);
  EXPECT_EQ(got["status"], "succeeded");
  EXPECT_EQ(got["summary"]["goal_reached"], true);
  EXPECT_EQ(got["summary"]["collisions"], 0);
  // The motion-quality metrics (docs/algorithms.md): the total and one object per vehicle.
  EXPECT_TRUE(got["summary"]["motion"]["total"]["turn_rate_reversals"].is_number());
  EXPECT_TRUE(got["summary"]["motion"]["total"]["mode_changes"].is_number());
  EXPECT_EQ(got["summary"]["motion"]["vehicles"].size(), 3U);
  EXPECT_EQ(got["config"]["code_version"], AGV_VERSION);
  EXPECT_EQ(got["config"]["seed"], 1);
  EXPECT_EQ(got["config"]["scenario"]["mission"]["waypoints"],
            json::parse("[[4.0, 0.0], [12.0, 2.0]]"));
  EXPECT_EQ(got["config"]["scenario"]["params"]["smc"]["k1"],
            2.0);  // every parameter is in the snapshot
  EXPECT_EQ(got["state_hash"], got["summary"]["state_hash"]);
  EXPECT_TRUE(got["started_at_ms"].is_number());
  EXPECT_TRUE(got["ended_at_ms"].is_number());
  const std::uint64_t steps = got["summary"]["steps"];
  ASSERT_GT(steps, 100U);

  // CSV: header + one row per vehicle per tick, including t = 0: 3 × (steps + 1).
  const std::string csv = drain(env.call("GET", "/api/v1/runs/" + id + "/telemetry?format=csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), static_cast<long>(1 + 3 * (steps + 1)));
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t_s,id,role,x_m,y_m,theta_rad,v_mps,omega_radps,wheel_right_radps,wheel_left_radps,"
            "vfh_target_rad,vfh_steering_rad,repulsion_x,repulsion_y,repulsion_magnitude,"
            "formation_error_m,slot_x_m,slot_y_m,nearest_obstacle_m,mode");
  EXPECT_NE(csv.find("\n0,agv1,leader,0,0,0,"), std::string::npos);
  // The same stream in chunks of 7 rows is byte for byte the same (the cursor never loses or
  // repeats a row, even when a chunk ends in the middle of a tick's three rows).
  Api small(*env.runs, *env.store, ApiOptions{test::kToken, 1 << 20, "s", 7});
  ApiRequest req{"GET", "/api/v1/runs/" + id + "/telemetry?format=csv", {}, ""};
  EXPECT_EQ(drain(small.handle(req)), csv);

  // JSON, one vehicle, a time window and a rate: t in [1, 5] at 2 Hz → 1, 1.5, ..., 5 = 9 rows.
  json tj = body_json(env.call(
      "GET", "/api/v1/runs/" + id + "/telemetry?vehicle_id=agv2&from=1&to=5&max_rate_hz=2"));
  ASSERT_EQ(tj["samples"].size(), 9U);
  EXPECT_EQ(tj["samples"][0]["t_s"], 1.0);
  EXPECT_EQ(tj["samples"][8]["t_s"], 5.0);
  EXPECT_EQ(tj["samples"][0]["role"], "follower");
  EXPECT_TRUE(tj["samples"][0]["slot_x_m"].is_number());
  req.target = "/api/v1/runs/" + id + "/telemetry?vehicle_id=agv2&from=1&to=5&max_rate_hz=2";
  EXPECT_EQ(json::parse(drain(small.handle(req))), tj);
  EXPECT_EQ(env.call("GET", "/api/v1/runs/" + id + "/telemetry?from=x").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/runs/" + id + "/telemetry?max_rate_hz=-1").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/runs/" + id + "/telemetry?format=xml").status, 400);
  auto accept_csv =
      env.call("GET", "/api/v1/runs/" + id + "/telemetry", "", false, {{"accept", "text/csv"}});
  EXPECT_EQ(accept_csv.header("Content-Type").value_or(""), "text/csv; charset=utf-8");

  // Events, paginated by 2: seq 1, 2, 3, ... without gaps; dispatch, running, ..., succeeded.
  std::vector<json> events;
  std::string token;
  for (int page = 0; page < 100; ++page) {
    json e = json::parse(env.call("GET", "/api/v1/runs/" + id + "/events?page_size=2" +
                                             (token.empty() ? "" : "&page_token=" + token))
                             .body);
    EXPECT_LE(e["events"].size(), 2U);
    for (auto& x : e["events"]) events.push_back(x);
    if (e["next_page_token"].is_null()) break;
    token = e["next_page_token"];
  }
  ASSERT_GE(events.size(), 4U);
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_EQ(events[i]["seq"], i + 1);
  EXPECT_EQ(events.front()["kind"], "operator_action");
  EXPECT_EQ(events.front()["detail"], "dispatch");
  EXPECT_EQ(events[1]["detail"], "running");
  EXPECT_EQ(events.back()["kind"], "state_change");
  EXPECT_EQ(events.back()["detail"], "succeeded");
  EXPECT_TRUE(std::any_of(events.begin(), events.end(),
                          [](const json& x) { return x["kind"] == "goal_reached"; }));

  // The run's final grid, and the live grid with ETag / If-None-Match.
  auto grid = env.call("GET", "/api/v1/maps/occupancy?run_id=" + id);
  ASSERT_EQ(grid.status, 200);
  json gj = json::parse(grid.body);
  const auto cells = rle_base64_decode(gj["cells"]).value();
  // paper.json bounds 40 m × 18 m at 0.05 m → 800 × 360 cells.
  EXPECT_EQ(gj["size"]["width"], 800);
  EXPECT_EQ(gj["size"]["height"], 360);
  EXPECT_EQ(cells.size(), 800U * 360U);
  EXPECT_TRUE(std::any_of(cells.begin(), cells.end(),
                          [](std::uint8_t c) { return c > 128; }));  // obstacles seen
  auto live = env.call("GET", "/api/v1/maps/occupancy");
  ASSERT_EQ(live.status, 200);
  const std::string etag = live.header("ETag").value();
  EXPECT_EQ(env.call("GET", "/api/v1/maps/occupancy", "", false, {{"if-none-match", etag}}).status,
            304);
  EXPECT_EQ(
      env.call("GET", "/api/v1/maps/occupancy", "", false, {{"if-none-match", "\"x-1\""}}).status,
      200);
  EXPECT_EQ(env.call("GET", "/api/v1/maps/occupancy?run_id=r-none").status, 404);

  // Rerun from the stored snapshot: same state hash, rerun_of recorded.
  r = env.call("POST", "/api/v1/runs", json{{"rerun_of", id}}.dump());
  ASSERT_EQ(r.status, 202);
  const RunRecord again = env.wait_final(json::parse(r.body)["id"]);
  EXPECT_EQ(again.status, RunStatus::succeeded);
  EXPECT_EQ(again.rerun_of.value_or(""), id);
  EXPECT_EQ(again.state_hash, run.state_hash);

  // Delete a finished run: 204, then 404.
  EXPECT_EQ(env.call("DELETE", "/api/v1/runs/" + id, "", false).status, 401);
  EXPECT_EQ(env.call("DELETE", "/api/v1/runs/" + id).status, 204);
  EXPECT_EQ(env.call("GET", "/api/v1/runs/" + id).status, 404);
}

TEST(Api, ConflictIdempotencyAndCancel) {
  ApiEnv env(1.0);  // real time: the run stays active long enough
  const std::map<std::string, std::string> key{{"idempotency-key", "k-1"}};
  auto a = env.call("POST", "/api/v1/runs", dispatch_body(), true, key);
  ASSERT_EQ(a.status, 202);
  const std::string id = json::parse(a.body)["id"];
  // Retried with the same key while running: the same run, nothing new started.
  auto b = env.call("POST", "/api/v1/runs", dispatch_body(), true, key);
  ASSERT_EQ(b.status, 202);
  EXPECT_EQ(json::parse(b.body)["id"], id);
  EXPECT_EQ(b.header("Idempotent-Replayed").value_or(""), "true");
  // The key is bound to the body: the same key with another mission (or a rerun) is 422.
  json other = smallest_mission();
  other["speed_mps"] = 0.5;
  auto b2 = env.call("POST", "/api/v1/runs", json{{"mission", other}}.dump(), true, key);
  EXPECT_EQ(b2.status, 422) << b2.body;
  EXPECT_EQ(problem_of(b2)["title"], "Idempotency-Key is already used");
  EXPECT_EQ(env.call("POST", "/api/v1/runs", json{{"rerun_of", id}}.dump(), true, key).status, 422);
  // Key order and whitespace are not a different body (JSON equality).
  auto b3 = env.call("POST", "/api/v1/runs",
                     "{ \"mission\": " + json::parse(smallest_mission().dump()).dump(2) + " }",
                     true, key);
  EXPECT_EQ(b3.status, 202) << b3.body;
  // Another dispatch on the same vehicles: 409.
  auto c = env.call("POST", "/api/v1/runs", dispatch_body());
  EXPECT_EQ(c.status, 409);
  problem_of(c);
  EXPECT_EQ(env.call("DELETE", "/api/v1/runs/" + id).status, 409);  // still active
  EXPECT_EQ(env.call("POST", "/api/v1/runs", dispatch_body(), true,
                     {{"idempotency-key", std::string(201, 'k')}})
                .status,
            400);
  // The live vehicles belong to the run now.
  for (int i = 0;
       i < 100 && json::parse(env.call("GET", "/api/v1/vehicles").body)["run_id"].is_null(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  json v = json::parse(env.call("GET", "/api/v1/vehicles").body);
  EXPECT_EQ(v["run_id"], id);
  EXPECT_EQ(v["vehicles"][0]["role"], "leader");
  // Cancel: 401 without the token, 202 with it, then canceled; a second cancel is 409.
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation", "", false).status, 401);
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  const RunRecord done = env.wait_final(id, std::chrono::seconds(5));
  EXPECT_EQ(done.status, RunStatus::canceled);
  EXPECT_EQ(done.error.value_or(""), "canceled by the operator");
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 409);
  // The key is remembered after the run ended (by the store): still the same run.
  auto d = env.call("POST", "/api/v1/runs", dispatch_body(), true, key);
  EXPECT_EQ(json::parse(d.body)["id"], id);
  // ... and still bound to its body (the store's replay path).
  EXPECT_EQ(env.call("POST", "/api/v1/runs", json{{"mission", other}}.dump(), true, key).status,
            422);
  // Filter by status.
  json page = json::parse(env.call("GET", "/api/v1/runs?status=canceled").body);
  ASSERT_EQ(page["runs"].size(), 1U);
  EXPECT_EQ(page["runs"][0]["id"], id);
  EXPECT_TRUE(json::parse(env.call("GET", "/api/v1/runs?status=succeeded").body)["runs"].empty());
}

std::string run_id_of(const ApiResponse& r) { return json::parse(r.body)["id"]; }

// Runs on disjoint vehicle sets run at the same time (each its own world); a vehicle that an
// active run holds, or one run over --max-runs, is 409 naming why; canceling one leaves the other.
TEST(Api, ConcurrentRunsOnDisjointVehicles) {
  ApiEnv env(1.0, 2000, [](RunManagerOptions& o) { o.max_active_runs = 2; });
  ASSERT_EQ(
      env.call("PUT", "/api/v1/scenarios/paper_b", test::renamed_scenario("paper", "b").dump())
          .status,
      201);
  ASSERT_EQ(
      env.call("PUT", "/api/v1/scenarios/paper_c", test::renamed_scenario("paper", "c").dump())
          .status,
      201);
  auto a = env.call("POST", "/api/v1/runs", dispatch_body());
  ASSERT_EQ(a.status, 202) << a.body;
  auto b = env.call("POST", "/api/v1/runs", json{{"mission", {{"scenario", "paper_b"}}}}.dump());
  ASSERT_EQ(b.status, 202) << b.body;
  const std::string ida = run_id_of(a), idb = run_id_of(b);
  json h = json::parse(env.call("GET", "/api/v1/health").body);
  EXPECT_EQ(h["active_runs"], json::array({ida, idb}));
  EXPECT_EQ(h["active_run"], idb);  // the newest

  // A vehicle of an active run: 409 naming the vehicle and the run; the problem carries the run.
  json one = smallest_mission();
  one["followers"] = {"agv2"};  // agv3 idle: still held by run a (a run holds its whole world)
  one["topology"] = {{"adjacency", {{0, 0}, {1, 0}}}};
  auto c = env.call("POST", "/api/v1/runs", json{{"mission", one}}.dump());
  ASSERT_EQ(c.status, 409) << c.body;
  EXPECT_NE(problem_of(c)["detail"].get<std::string>().find("vehicle agv1 belongs to run " + ida),
            std::string::npos)
      << c.body;
  // Disjoint but one run too many: 409 naming the limit.
  auto d = env.call("POST", "/api/v1/runs", json{{"mission", {{"scenario", "paper_c"}}}}.dump());
  ASSERT_EQ(d.status, 409) << d.body;
  EXPECT_NE(problem_of(d)["detail"].get<std::string>().find("2 runs are active"), std::string::npos)
      << d.body;

  // Both worlds are live: /vehicles lists the six vehicles, each with its run, and both runs.
  json v;
  for (int i = 0; i < 200; ++i) {
    v = json::parse(env.call("GET", "/api/v1/vehicles").body);
    if (v["runs"].size() == 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(v["runs"].size(), 2U) << v.dump();
  EXPECT_EQ(v["runs"][0]["run_id"], ida);
  EXPECT_EQ(v["runs"][1]["run_id"], idb);
  EXPECT_EQ(v["runs"][1]["vehicle_ids"], json::array({"b1", "b2", "b3"}));
  EXPECT_EQ(v["run_id"], idb);
  ASSERT_EQ(v["vehicles"].size(), 6U);
  std::map<std::string, std::string> run_of;
  for (const auto& x : v["vehicles"]) run_of[x["id"]] = x["run_id"];
  EXPECT_EQ(run_of["agv3"], ida);
  EXPECT_EQ(run_of["b1"], idb);
  // Each run's live grid by its id.
  EXPECT_EQ(json::parse(env.call("GET", "/api/v1/maps/occupancy?run_id=" + ida).body)["run_id"],
            ida);
  EXPECT_EQ(json::parse(env.call("GET", "/api/v1/maps/occupancy?run_id=" + idb).body)["run_id"],
            idb);

  // Cancel a: b goes on, and a's vehicles are free again (c on them now starts).
  ASSERT_EQ(env.call("POST", "/api/v1/runs/" + ida + "/cancellation").status, 202);
  EXPECT_EQ(env.wait_final(ida, std::chrono::seconds(5)).status, RunStatus::canceled);
  EXPECT_EQ(env.store->get_run(idb)->status, RunStatus::running);
  EXPECT_EQ(json::parse(env.call("GET", "/api/v1/health").body)["active_runs"], json::array({idb}));
  auto e = env.call("POST", "/api/v1/runs", json{{"mission", one}}.dump());
  ASSERT_EQ(e.status, 202) << e.body;
  const std::string ide = run_id_of(e);
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + idb + "/cancellation").status, 202);
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + ide + "/cancellation").status, 202);
  EXPECT_EQ(env.wait_final(idb, std::chrono::seconds(5)).status, RunStatus::canceled);
  EXPECT_EQ(env.wait_final(ide, std::chrono::seconds(5)).status, RunStatus::canceled);
  // Each run's samples are its own vehicles' only.
  for (const auto& [id, prefix] :
       {std::pair{ida, std::string("agv")}, std::pair{idb, std::string("b")}}) {
    json t = body_json(env.call("GET", "/api/v1/runs/" + id + "/telemetry?max_rate_hz=1"));
    ASSERT_FALSE(t["samples"].empty()) << id;
    for (const auto& row : t["samples"])
      EXPECT_EQ(row["id"].get<std::string>().rfind(prefix, 0), 0U) << row;
  }
}

// Each run is its own world: a run that ran beside another gives the same state hash as alone.
TEST(Api, ConcurrentRunsAreEachDeterministic) {
  ApiEnv env(0.0);
  ASSERT_EQ(
      env.call("PUT", "/api/v1/scenarios/paper_b", test::renamed_scenario("paper", "b").dump())
          .status,
      201);
  const std::string solo = run_id_of(env.call("POST", "/api/v1/runs", dispatch_body()));
  const RunRecord alone = env.wait_final(solo);
  ASSERT_EQ(alone.status, RunStatus::succeeded);
  auto a = env.call("POST", "/api/v1/runs", dispatch_body());
  auto b = env.call("POST", "/api/v1/runs", json{{"mission", {{"scenario", "paper_b"}}}}.dump());
  ASSERT_EQ(a.status, 202) << a.body;
  ASSERT_EQ(b.status, 202) << b.body;
  const RunRecord ra = env.wait_final(run_id_of(a)), rb = env.wait_final(run_id_of(b));
  EXPECT_EQ(ra.status, RunStatus::succeeded);
  EXPECT_EQ(rb.status, RunStatus::succeeded);
  ASSERT_TRUE(alone.state_hash);
  EXPECT_EQ(ra.state_hash, alone.state_hash);
}

// GET /runs/{id} of a finished run comes from the cache of serialized bodies (for the latency
// goal, p99 < 5 ms under load); an active run is read from the store every time, so its status is
// never stale, and DELETE drops the cached body.
TEST(Api, FinishedRunIsServedFromTheCacheUntilDeleted) {
  ApiEnv env(1.0);  // real time: the run is still running for the first GETs
  auto a = env.call("POST", "/api/v1/runs", dispatch_body());
  ASSERT_EQ(a.status, 202);
  const std::string id = json::parse(a.body)["id"];
  const std::string url = "/api/v1/runs/" + id;
  EXPECT_NE(json::parse(env.call("GET", url).body)["status"], "canceled");
  env.call("GET", url);
  EXPECT_EQ(env.api->run_cache_hits(), 0U);  // not terminal: not cached
  ASSERT_EQ(env.call("POST", url + "/cancellation").status, 202);
  env.wait_final(id, std::chrono::seconds(5));
  const ApiResponse first = env.call("GET", url);  // terminal: read from the store, then cached
  EXPECT_EQ(json::parse(first.body)["status"], "canceled");
  EXPECT_EQ(env.api->run_cache_hits(), 0U);
  const ApiResponse second = env.call("GET", url);
  EXPECT_EQ(env.api->run_cache_hits(), 1U);
  EXPECT_EQ(second.status, 200);
  EXPECT_EQ(second.body, first.body);
  EXPECT_EQ(second.header("Content-Type").value_or(""), "application/json");
  EXPECT_EQ(env.call("DELETE", url).status, 204);
  EXPECT_EQ(env.call("GET", url).status, 404);
  EXPECT_EQ(env.api->run_cache_hits(), 1U);
}

TEST(Api, RunsCursorPagination) {
  ApiEnv env(0.0);
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    auto r = env.call("POST", "/api/v1/runs", dispatch_body());
    ASSERT_EQ(r.status, 202);
    ids.push_back(json::parse(r.body)["id"]);
    env.wait_final(ids.back());
  }
  json p1 = json::parse(env.call("GET", "/api/v1/runs?page_size=2").body);
  ASSERT_EQ(p1["runs"].size(), 2U);
  EXPECT_EQ(p1["runs"][0]["id"], ids[2]);  // newest first
  EXPECT_EQ(p1["runs"][1]["id"], ids[1]);
  ASSERT_TRUE(p1["next_page_token"].is_string());
  json p2 = json::parse(env.call("GET", "/api/v1/runs?page_size=2&page_token=" +
                                            p1["next_page_token"].get<std::string>())
                            .body);
  ASSERT_EQ(p2["runs"].size(), 1U);
  EXPECT_EQ(p2["runs"][0]["id"], ids[0]);
  EXPECT_TRUE(p2["next_page_token"].is_null());
}

TEST(ApiFuzz, RandomRequestsNeverCrashAndAlwaysAnswerAValidStatus) {
  ApiEnv env(0.0);
  std::mt19937_64 rng(12345);
  const std::vector<std::string> methods = {"GET",  "POST",    "PUT", "DELETE", "PATCH",
                                            "HEAD", "OPTIONS", "",    "G\r\nET"};
  const std::vector<std::string> pieces = {"/api/v1",    "/runs",      "/missions",
                                           "/scenarios", "/paper",     "/r-1",
                                           "/telemetry", "/events",    "/cancellation",
                                           "/maps",      "/occupancy", "/%",
                                           "/%2e%2e",    "/..",        "?",
                                           "&",          "=",          "page_size=",
                                           "-1",         "format=csv", "%00",
                                           "//",         "{",          "é"};
  const std::vector<std::string> bodies = {"",
                                           "{",
                                           "}",
                                           "[]",
                                           "null",
                                           "{\"mission\":{}}",
                                           "{\"rerun_of\":1}",
                                           "{\"mission_id\":null}",
                                           "{\"mission\":{\"leader\":[]}}",
                                           "\xff\xfe",
                                           "{\"mission\":{\"waypoints\":[[1e400,0]]}}"};
  const std::set<int> valid = {200, 201, 202, 204, 304, 400, 401,
                               404, 405, 409, 413, 422, 426, 503};
  for (int i = 0; i < 1500; ++i) {
    ApiRequest r;
    r.method = methods[rng() % methods.size()];
    std::string t = rng() % 8 == 0 ? "" : "/api/v1";
    const int n = static_cast<int>(rng() % 5);
    for (int k = 0; k < n; ++k) t += pieces[rng() % pieces.size()];
    if (rng() % 4 == 0) t.push_back(static_cast<char>(rng() % 256));
    r.target = t;
    r.body = bodies[rng() % bodies.size()];
    if (rng() % 3 != 0) r.headers["authorization"] = std::string("Bearer ") + test::kToken;
    ApiResponse resp = env.api->handle(r);
    ASSERT_TRUE(valid.count(resp.status))
        << r.method << " " << r.target << " → " << resp.status << " " << resp.body;
    if (resp.status >= 400) {
      ASSERT_TRUE(json::accept(resp.body)) << resp.body;
    }
    if (resp.stream) (void)drain(resp);
    if (auto active = env.runs->active_run()) env.wait_final(*active);
  }
}

TEST(WsProtocol, ParsesEveryMessageAndRejectsTheRest) {
  auto s = parse_client_message(R"({"type":"subscribe","topic":"vehicles","max_rate_hz":5})");
  EXPECT_EQ(s.type, ClientMessage::Type::subscribe);
  EXPECT_EQ(s.topic, "vehicles");
  EXPECT_EQ(s.max_rate_hz, 5.0);
  EXPECT_EQ(parse_client_message(R"({"type":"subscribe","topic":"grid"})").max_rate_hz,
            kDefaultRateHz);
  EXPECT_EQ(
      parse_client_message(R"({"type":"subscribe","topic":"grid","max_rate_hz":1000})").max_rate_hz,
      kMaxRateHz);
  auto v = parse_client_message(R"({"type":"subscribe","topic":"vfh","vehicle_id":"agv2"})");
  EXPECT_EQ(v.type, ClientMessage::Type::subscribe);
  EXPECT_EQ(v.vehicle_id, "agv2");
  EXPECT_EQ(parse_client_message(R"({"type":"subscribe","topic":"vfh"})").type,
            ClientMessage::Type::invalid);
  EXPECT_EQ(parse_client_message(R"({"type":"auth","token":"t"})").token, "t");
  EXPECT_EQ(parse_client_message(R"({"type":"cancel","run_id":"r-1"})").type,
            ClientMessage::Type::cancel);
  EXPECT_EQ(parse_client_message(R"({"type":"ping"})").type, ClientMessage::Type::ping);
  EXPECT_EQ(parse_client_message(R"({"type":"subscribe","topic":"grid","run_id":"r-2"})").run_id,
            "r-2");
  for (const char* bad :
       {"", "{", "[]", "3", R"({"type":1})", R"({"type":"x"})", R"({"topic":"vehicles"})",
        R"({"type":"subscribe","topic":"vehicles","run_id":"r-2"})",
        R"({"type":"subscribe","topic":"grid","run_id":7})",
        R"({"type":"subscribe","topic":"weather"})",
        R"({"type":"subscribe","topic":"grid","max_rate_hz":0})",
        R"({"type":"subscribe","topic":"grid","max_rate_hz":"fast"})", R"({"type":"auth"})"}) {
    auto m = parse_client_message(bad);
    EXPECT_EQ(m.type, ClientMessage::Type::invalid) << bad;
    EXPECT_FALSE(m.error.empty()) << bad;
  }
}

TEST(WsProtocol, FuzzNeverThrows) {
  std::mt19937_64 rng(7);
  const std::string alphabet = "{}[]\":,0123456789.eE+-tfnulrsaybcipgdvhxz \\\x01\xff";
  for (int i = 0; i < 20000; ++i) {
    std::string s;
    const std::size_t n = rng() % 64;
    for (std::size_t k = 0; k < n; ++k) s.push_back(alphabet[rng() % alphabet.size()]);
    if (rng() % 4 == 0) s = R"({"type":"subscribe","topic":")" + s;
    ClientMessage m;
    ASSERT_NO_THROW(m = parse_client_message(s));
    if (m.type == ClientMessage::Type::invalid) {
      ASSERT_FALSE(m.error.empty());
    }
  }
}

TEST(StaticFiles, ServesTheRootAndRefusesHostilePaths) {
  const auto dir = test::make_temp_dir("web");
  const auto root = dir / "web";
  std::filesystem::create_directories(root / "sub");
  std::ofstream(root / "index.html") << "<h1>x</h1>";
  std::ofstream(root / "sub" / "app.js") << "1";
  std::ofstream(root / "style.CSS") << "a{}";
  std::ofstream(dir / "secret.txt") << "secret";
  std::filesystem::create_symlink(dir / "secret.txt", root / "link.txt");
  std::filesystem::create_directory_symlink(dir, root / "up");
  const std::string r = root.string();

  auto ok = resolve_static(r, "/");
  EXPECT_EQ(ok.status, 200);
  EXPECT_EQ(ok.content_type, "text/html; charset=utf-8");
  EXPECT_EQ(resolve_static(r, "/sub/app.js?v=1#top").content_type,
            "text/javascript; charset=utf-8");
  EXPECT_EQ(resolve_static(r, "/sub/").status, 404);  // a directory without index.html
  EXPECT_EQ(resolve_static(r, "/style.CSS").content_type, "text/css; charset=utf-8");
  EXPECT_EQ(resolve_static(r, "/sub/./app.js").status, 200);
  EXPECT_EQ(resolve_static(r, "/%73ub/app.js").status, 200);  // %73 = 's'
  EXPECT_EQ(resolve_static(r, "/missing.html").status, 404);
  for (const char* hostile :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/sub/%2E%2E/%2e%2e/secret.txt",
        "/sub/..%2f..%2fsecret.txt", "/link.txt", "/up/secret.txt"})
    EXPECT_EQ(resolve_static(r, hostile).status, 403) << hostile;
  for (const char* bad : {"/a%00b", "/%zz", "relative", "/sub\\..\\..\\secret.txt", ""})
    EXPECT_EQ(resolve_static(r, bad).status, 400) << bad;
  EXPECT_EQ(mime_type("a.svg"), "image/svg+xml");
  EXPECT_EQ(mime_type("a.bin"), "application/octet-stream");
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

}  // namespace
}  // namespace agv
