// GET /alarms (filters, pages), GET /alarms/{id}, POST /alarms/{id}/acknowledgement (token, 404,
// 409 twice) and POST /stop on a simulated run: paused at once, resumption refused until its
// stop_all alarm is acknowledged; alarms of runs of a previous process cleared at start.
#include <gtest/gtest.h>

#include <thread>

#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;
using test::body_json;

bool eventually(const std::function<bool()>& f, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return f();
}

std::vector<std::int64_t> listed(const ApiEnv& env, const std::string& query) {
  const json j = body_json(env.call("GET", "/api/v1/alarms" + query));
  std::vector<std::int64_t> ids;
  for (const auto& a : j["alarms"]) ids.push_back(a["id"]);
  return ids;
}

TEST(AlarmsApi, ListFilterReadAcknowledge) {
  ApiEnv env(0.0);
  AlarmRegistry& reg = env.runs->alarms();
  const auto lost = reg.raise(AlarmKind::link_lost, {"r-x", "agv3"}, "agv3 lost", 1000).alarm;
  const auto hit = reg.raise(AlarmKind::collision, {"r-x", "agv1"}, "agv1 hit", 1001).alarm;
  reg.clear(AlarmKind::collision, {"r-x", "agv1"}, 1002);
  EXPECT_EQ(listed(env, ""), (std::vector<std::int64_t>{hit.id, lost.id}));
  EXPECT_EQ(listed(env, "?state=active"), (std::vector<std::int64_t>{lost.id}));
  EXPECT_EQ(listed(env, "?state=cleared"), (std::vector<std::int64_t>{hit.id}));
  EXPECT_EQ(listed(env, "?state=open"), (std::vector<std::int64_t>{hit.id, lost.id}));
  EXPECT_EQ(listed(env, "?page_size=1").size(), 1u);
  const json page = body_json(env.call("GET", "/api/v1/alarms?page_size=1"));
  EXPECT_EQ(page["open"], 2);
  EXPECT_EQ(listed(env, "?page_size=1&page_token=" + page["next_page_token"].get<std::string>()),
            (std::vector<std::int64_t>{lost.id}));
  EXPECT_EQ(env.call("GET", "/api/v1/alarms?state=closed").status, 400);
  EXPECT_EQ(env.call("GET", "/api/v1/alarms?page_token=zz").status, 400);

  const std::string one = "/api/v1/alarms/" + std::to_string(lost.id);
  const json got = body_json(env.call("GET", one));
  EXPECT_EQ(got["kind"], "link_lost");
  EXPECT_EQ(got["severity"], "critical");
  EXPECT_EQ(got["blocks_resume"], true);
  EXPECT_EQ(got["source"], (json{{"run_id", "r-x"}, {"vehicle_id", "agv3"}}));
  EXPECT_EQ(got["message"], "agv3 lost");
  EXPECT_EQ(got["state"], "active");
  EXPECT_TRUE(got["acknowledged_by"].is_null());
  ApiResponse r = env.call("GET", "/api/v1/alarms/999");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.header("Content-Type"), "application/problem+json");
  EXPECT_EQ(env.call("GET", "/api/v1/alarms/abc").status, 404);

  EXPECT_EQ(env.call("POST", one + "/acknowledgement", "", false).status, 401);
  r = env.call("POST", one + "/acknowledgement");
  ASSERT_EQ(r.status, 200) << r.body;
  const json acked = body_json(r);
  EXPECT_EQ(acked["state"], "acknowledged");
  EXPECT_EQ(acked["acknowledged_by"], "operator");
  EXPECT_TRUE(acked["acknowledged_at_ms"].is_number());
  r = env.call("POST", one + "/acknowledgement");
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(r.header("Content-Type"), "application/problem+json");
  EXPECT_EQ(env.call("POST", "/api/v1/alarms/999/acknowledgement").status, 404);
  // Cleared after the acknowledgement: closed, still 409 (answered from the store).
  const std::string hit_url = "/api/v1/alarms/" + std::to_string(hit.id) + "/acknowledgement";
  EXPECT_EQ(env.call("POST", hit_url).status, 200);
  EXPECT_EQ(env.call("POST", hit_url).status, 409);
  EXPECT_EQ(body_json(env.call("GET", "/api/v1/alarms"))["open"], 1);
}

TEST(AlarmsApi, StopAllPausesASimulatedRunUntilItsAlarmIsAcknowledged) {
  ApiEnv env(1.0);  // real time: the paper mission lasts long enough to be stopped
  ApiResponse r = env.call("POST", "/api/v1/runs", json{{"mission", json::object()}}.dump());
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string id = body_json(r)["id"];
  ASSERT_TRUE(
      eventually([&] { return env.runs->snapshot()->sim_time_s > 0.2; }, std::chrono::seconds(10)));
  const json stopped = env.stop_all(id, 0);
  ASSERT_EQ(stopped["alarm_ids"].size(), 1u);
  EXPECT_EQ(body_json(env.call("GET", "/api/v1/runs/" + id))["paused"], true);
  // Frozen: the simulated time stands still.
  ASSERT_TRUE(eventually([&] { return env.runs->snapshot()->paused; }, std::chrono::seconds(2)));
  const double t = env.runs->snapshot()->sim_time_s;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(env.runs->snapshot()->sim_time_s, t);
  env.resume_after_stop(id, stopped);
  const std::string alarm = "/api/v1/alarms/" + stopped["alarm_ids"][0].dump();
  EXPECT_TRUE(
      eventually([&] { return env.runs->snapshot()->sim_time_s > t; }, std::chrono::seconds(2)));
  EXPECT_EQ(body_json(env.call("GET", alarm))["state"], "cleared");
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  env.wait_final(id);
  // Nothing active: a stop-all stops nothing and raises nothing.
  r = env.call("POST", "/api/v1/stop");
  EXPECT_EQ(r.status, 202);
  EXPECT_EQ(body_json(r)["runs"], json::array());
}

TEST(AlarmsApi, AtStartTheAlarmsOfRunsOfAPreviousProcessAreCleared) {
  ApiEnv env(0.0);
  AlarmRecord a;
  a.id = 5;
  a.kind = AlarmKind::link_lost;
  a.source = {"r-old", "agv1"};
  a.message = "lost before the restart";
  ASSERT_TRUE(env.store->save_alarm(a));
  std::string err;
  RunManagerOptions ro;
  ro.default_scenario_path = std::string(AGV_SCENARIO_DIR) + "/paper.json";
  auto again = RunManager::create(ro, *env.store, *env.writer, &err);
  ASSERT_TRUE(again) << err;
  EXPECT_EQ(env.store->get_alarm(5)->state, AlarmState::cleared_unacknowledged);
  EXPECT_EQ(again->alarms().raise(AlarmKind::collision, {}, "", 1).alarm.id, 6);
  again->stop();
}

}  // namespace
}  // namespace agv
