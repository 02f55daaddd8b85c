#pragma once
// Shared by the server tests: a temporary directory with a database, a writer, a run manager and
// the router, all in-process, no sockets.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "server/api/api.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::test {

inline std::filesystem::path make_temp_dir(const std::string& tag) {
  std::random_device rd;
  auto p = std::filesystem::temp_directory_path() /
           ("agv-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(p);
  return p;
}

/// The smallest inline mission for the paper scenario (leader, followers, shape).
inline nlohmann::json smallest_mission() {
  return nlohmann::json::parse(
      R"({"scenario": "paper", "leader": "agv1", "followers": ["agv2", "agv3"],
    "formation": {"shape": "triangle", "spacing_m": 1.5}, "waypoints": [[4, 0], [12, 2]], "speed_mps": 0.6})");
}

inline constexpr const char* kToken = "test-token-0123456789";

/// A scenario file of sim/scenarios with its vehicles renamed "agvN" → prefix + "N" (the same
/// world, other vehicles: a run on it is disjoint from one on the original), no "name".
inline nlohmann::json renamed_scenario(const std::string& file, const std::string& prefix) {
  std::ifstream f(std::string(AGV_SCENARIO_DIR) + "/" + file + ".json");
  nlohmann::json d = nlohmann::json::parse(f);
  d.erase("name");
  auto rename = [&](const std::string& id) { return prefix + id.substr(3); };
  for (auto& v : d["vehicles"]) v["id"] = rename(v["id"].get<std::string>());
  d["mission"]["leader"] = rename(d["mission"]["leader"].get<std::string>());
  for (auto& x : d["mission"]["followers"]) x = rename(x.get<std::string>());
  return d;
}

struct ApiEnv {
  std::filesystem::path dir;
  std::unique_ptr<RunStore> store;
  std::unique_ptr<SampleWriter> writer;
  std::unique_ptr<RunManager> runs;
  std::unique_ptr<Api> api;

  /// `customize` may change the run manager's options before it starts (e.g. give it a Fleet).
  explicit ApiEnv(double speed, std::size_t chunk_rows = 2000,
                  const std::function<void(RunManagerOptions&)>& customize = {}) {
    dir = make_temp_dir("api");
    std::string err;
    const std::string db = (dir / "t.db").string();
    store = RunStore::open(db, &err);
    EXPECT_TRUE(store) << err;
    writer = SampleWriter::start(db, &err);
    EXPECT_TRUE(writer) << err;
    RunManagerOptions ro;
    ro.default_scenario_path = std::string(AGV_SCENARIO_DIR) + "/paper.json";
    ro.scenario_dir = AGV_SCENARIO_DIR;
    ro.speed = speed;
    if (customize) customize(ro);
    runs = RunManager::create(ro, *store, *writer, &err);
    EXPECT_TRUE(runs) << err;
    ApiOptions ao;
    ao.token = kToken;
    ao.session_id = "s-test";
    ao.telemetry_chunk_rows = chunk_rows;
    api = std::make_unique<Api>(*runs, *store, ao);
  }
  ~ApiEnv() {
    api.reset();
    if (runs) runs->stop();
    runs.reset();
    if (writer) writer->stop();
    writer.reset();
    store.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }

  ApiResponse call(const std::string& method, const std::string& target,
                   const std::string& body = "", bool auth = true,
                   std::map<std::string, std::string> headers = {}) const {
    ApiRequest r;
    r.method = method;
    r.target = target;
    r.body = body;
    r.headers = std::move(headers);
    if (auth) r.headers["authorization"] = std::string("Bearer ") + kToken;
    return api->handle(r);
  }

  /// Acknowledges every open alarm of run `id` (POST /alarms/{id}/acknowledgement); how many.
  int acknowledge_alarms(const std::string& id) const {
    int n = 0;
    for (const AlarmRecord& a : runs->alarms().open_alarms())
      if (a.source.run_id == id && a.state != AlarmState::acknowledged &&
          call("POST", "/api/v1/alarms/" + std::to_string(a.id) + "/acknowledgement").status == 200)
        ++n;
    return n;
  }

  /// POST /stop, which needs the token (401 without): 202 naming exactly `run` and one alarm,
  /// with `external` vehicles stopped at once. Returns the answer's body.
  nlohmann::json stop_all(const std::string& run, int external) const {
    EXPECT_EQ(call("POST", "/api/v1/stop", "", false).status, 401);
    const ApiResponse r = call("POST", "/api/v1/stop");
    EXPECT_EQ(r.status, 202) << r.body;
    nlohmann::json j = nlohmann::json::parse(r.body, nullptr, false);
    EXPECT_EQ(j["runs"], nlohmann::json::array({run}));
    EXPECT_EQ(j["external_vehicles"], external);
    EXPECT_EQ(j["alarm_ids"].size(), 1u);
    return j;
  }

  /// A run that `stopped` (stop_all's answer) holds: its resumption is refused (409, naming the
  /// stop_all alarm) until the alarm is acknowledged (200; a second time 409), then accepted.
  void resume_after_stop(const std::string& run, const nlohmann::json& stopped) const {
    const std::string resumption = "/api/v1/runs/" + run + "/resumption";
    const std::string alarm = "/api/v1/alarms/" + stopped["alarm_ids"][0].dump();
    ApiResponse r = call("POST", resumption);
    EXPECT_EQ(r.status, 409) << r.body;
    EXPECT_EQ(nlohmann::json::parse(r.body, nullptr, false)["alarm_ids"], stopped["alarm_ids"]);
    EXPECT_EQ(nlohmann::json::parse(call("GET", alarm).body, nullptr, false)["kind"], "stop_all");
    EXPECT_EQ(call("POST", alarm + "/acknowledgement").status, 200);
    EXPECT_EQ(call("POST", alarm + "/acknowledgement").status, 409);  // twice
    r = call("POST", resumption);
    EXPECT_EQ(r.status, 202) << r.body;
  }

  /// Waits until the run is in a final status; returns it (or the last seen one on timeout).
  RunRecord wait_final(const std::string& id,
                       std::chrono::seconds timeout = std::chrono::seconds(60)) const {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::optional<RunRecord> r;
    while (std::chrono::steady_clock::now() < end) {
      r = store->get_run(id);
      if (r && is_terminal(r->status)) return *r;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "run " << id << " did not finish in time";
    return r.value_or(RunRecord{});
  }
};

/// The whole body of a response, streamed or not.
inline std::string drain(const ApiResponse& r) {
  if (!r.stream) return r.body;
  std::string out, chunk;
  for (int guard = 0; guard < 1000000; ++guard) {
    const bool more = r.stream(chunk);
    out += chunk;
    if (!more) break;
  }
  return out;
}

inline nlohmann::json body_json(const ApiResponse& r) { return nlohmann::json::parse(drain(r)); }

}  // namespace agv::test
