// Runs with external vehicles, station side: control and relay modes, the watchdog's
// stale / lost / pause / resume, REST. The vehicles are fake (tests/server/runs/fake_fleet.hpp).
// Runs are real time, so the missions are short.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "tests/server/runs/fake_fleet.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;
using test::body_json;
using test::FakeFleetEnv;
using test::FakeVehicles;
using test::FleetEnv;
using test::kNearSlots;
using test::kToken;
using test::near_slots_doc;
using test::scenario_doc;
using test::wait_until;

TEST(FleetRuns, IdleVehiclesAndDiagnosticsShowTheFleet) {
  FleetEnv env;
  FakeVehicles fake(env.fleet, VehicleSource::json, kNearSlots);
  env.fleet.set_commander(VehicleSource::json, &fake);
  // Registered from the default scenario, never heard.
  json v = body_json(env.call("GET", "/api/v1/vehicles"));
  ASSERT_EQ(v["vehicles"].size(), 3u);
  for (const auto& x : v["vehicles"]) {
    EXPECT_EQ(x["source"], "json");
    EXPECT_EQ(x["link"]["state"], "unknown");
    EXPECT_TRUE(x["last_seen_ms"].is_null());
    EXPECT_EQ(x["engagement"], "idle");
  }
  fake.start_thread();
  ASSERT_TRUE(wait_until([&] { return env.fleet.link("agv3") == LinkState::ok; }, 2s));
  env.fleet.count_datagram(VehicleSource::json, "127.0.0.1:40003");
  env.fleet.count_malformed(VehicleSource::json, "127.0.0.1:40003", "not JSON");
  env.fleet.resolve({VehicleSource::json, 0, "intruder"}, "10.0.0.9:5000");
  v = body_json(env.call("GET", "/api/v1/vehicles"));
  for (const auto& x : v["vehicles"]) {
    EXPECT_EQ(x["link"]["state"], "ok") << x;
    EXPECT_TRUE(x["last_seen_ms"].is_number_integer());
    EXPECT_TRUE(x["endpoint"].is_string());
    EXPECT_EQ(x["body"], x["id"]);
    EXPECT_TRUE(x["measured"]["pose"].is_object());
    // Idle: the pose shown is the measured one, not the scenario's placeholder ([-5, 5] for agv2).
    if (x["id"] == "agv2") {
      EXPECT_NEAR(x["pose"]["x_m"].get<double>(), -1.3, 0.01);
      EXPECT_NEAR(x["pose"]["y_m"].get<double>(), 0.75, 0.01);
    }
  }
  const json d = body_json(env.call("GET", "/api/v1/diagnostics/udp"));
  EXPECT_EQ(d["fleet"], true);
  ASSERT_EQ(d["endpoints"].size(), 1u);
  EXPECT_EQ(d["endpoints"][0]["datagrams"], 1);
  EXPECT_EQ(d["endpoints"][0]["malformed"], 1);
  EXPECT_EQ(d["endpoints"][0]["last_error"], "not JSON");
  ASSERT_EQ(d["unregistered"].size(), 1u);
  EXPECT_EQ(d["unregistered"][0]["sender"]["body"], "intruder");
  EXPECT_EQ(d["listing_overflow"], 0);
}

TEST(FleetRuns, ControlModeAllExternalCompletesWithoutCollision) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(near_slots_doc("near_json"));
  // The live grid keeps up during the run (quantised on the run thread, not on the pose's).
  std::uint64_t first_revision = 0;
  ASSERT_TRUE(wait_until(
      [&] {
        auto g = env.runs->live_grid(id);
        if (g && first_revision == 0) first_revision = g->revision + 1;
        return g && first_revision != 0 && g->revision >= first_revision;
      },
      3s))
      << "the live grid of a real-time run never advanced";
  const RunRecord r = env.wait_final(id);
  EXPECT_EQ(r.status, RunStatus::succeeded) << r.error.value_or("");
  EXPECT_EQ(r.summary["collisions"], 0);
  EXPECT_TRUE(r.summary["goal_reached"].get<bool>());
  // The fake leader really drove there on our commands (goal tolerance 0.15 m + one 20 ms tick).
  const Pose2 lead = fake.get("agv1").pose;
  EXPECT_NEAR(lead.x, 3.0, 0.25);
  EXPECT_NEAR(lead.y, 0.0, 0.25);
  for (const char* v : {"agv1", "agv2", "agv3"}) {
    const auto st = fake.get(v);
    // >= 10 Hz for the whole run (> 2 s of it at least): more than 20 commands each.
    EXPECT_GT(st.velocity_cmds, 20) << v;
    EXPECT_GE(st.stops, 1) << v << ": stopped at the end";
    EXPECT_EQ(st.cancels, 0) << v << ": a run that succeeded cancels no mission";
  }
  // Every pose is answered by a command (control mode: at once when the pose is new). The
  // latency is reported, not asserted: this machine is shared (see docs/benchmarks.md).
  std::vector<double> lat = fake.latencies_us();
  ASSERT_GT(lat.size(), 3u * 50u * 3u);  // > 3 s of 3 vehicles at 50 Hz
  std::sort(lat.begin(), lat.end());
  const auto pct = [&](double q) {
    return lat[static_cast<std::size_t>(q * static_cast<double>(lat.size() - 1))];
  };
  std::cout << "pose in -> command out (in-process, " << lat.size() << " poses): p50 " << pct(0.5)
            << " us, p99 " << pct(0.99) << " us, max " << lat.back() << " us\n";
  RecordProperty("latency_p50_us", std::to_string(pct(0.5)));
  RecordProperty("latency_p99_us", std::to_string(pct(0.99)));
  // The decision runs on the thread that delivered the pose (no thread wake-up in between),
  // except when the run thread happened to hold the simulator at that moment.
  const auto [inline_n, elsewhere] = fake.answered_inline_elsewhere();
  std::cout << "poses answered on the receiving thread: " << inline_n
            << ", on the run thread: " << elsewhere << "\n";
  EXPECT_GT(inline_n, 9 * elsewhere) << "most commands must be sent from the pose's own thread";
  // Stored like a simulated run, the source per vehicle, replayable, not re-simulated.
  const json run = body_json(env.call("GET", "/api/v1/runs/" + id));
  for (const auto& v : run["vehicles"]) EXPECT_EQ(v["source"], "json");
  EXPECT_EQ(run["config"]["speed"], 1.0);
  EXPECT_EQ(run["paused"], false);
  const std::string csv =
      test::drain(env.call("GET", "/api/v1/runs/" + id + "/telemetry?format=csv"));
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 100);
  const ApiResponse rerun = env.call("POST", "/api/v1/runs", json{{"rerun_of", id}}.dump());
  EXPECT_EQ(rerun.status, 409) << rerun.body;
  EXPECT_NE(rerun.body.find("not re-simulated"), std::string::npos) << rerun.body;
}

TEST(FleetRuns, MixedOneExternalTwoSimulatedCompletes) {
  FakeFleetEnv env({{"agv1", kNearSlots.at("agv1")}});
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(near_slots_doc("mixed", {"agv2", "agv3"}));
  const RunRecord r = env.wait_final(id);
  EXPECT_EQ(r.status, RunStatus::succeeded) << r.error.value_or("");
  EXPECT_EQ(r.summary["collisions"], 0);
  EXPECT_GT(fake.get("agv1").velocity_cmds, 20);
  std::map<std::string, std::string> sources;
  for (const RunVehicle& v : r.vehicles) sources[v.vehicle_id] = v.source;
  EXPECT_EQ(sources, (std::map<std::string, std::string>{
                         {"agv1", "json"}, {"agv2", "sim"}, {"agv3", "sim"}}));
  // The simulated followers kept formation behind the real leader: within 0.3 m of their slots.
  const auto snap = env.runs->snapshot();
  for (const VehicleState& v : snap->vehicles)
    if (v.role == VehicleRole::follower) {
      EXPECT_LT(v.formation_error_m, 0.3) << v.id;
    }
}

// A run of real (here fake JSON) vehicles and a simulated run on other vehicles at once: both
// complete; a third run whose vehicle is the same JSON body under another id is 409.
TEST(FleetRuns, ExternalRunBesideASimulatedRun) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string ext = env.dispatch(near_slots_doc("near_json"));
  ASSERT_TRUE(
      wait_until([&] { return env.store->get_run(ext)->status == RunStatus::running; }, 2s));
  json sim = test::renamed_scenario("paper", "b");
  sim["name"] = "paper_b";
  const std::string simulated = env.dispatch(sim);
  // The same sender (JSON body agv2) under another vehicle id: held by the external run.
  json twin = near_slots_doc("twin");
  for (auto& v : twin["vehicles"]) {
    v["body"] = v["id"];
    v["id"] = "t" + v["id"].get<std::string>();
  }
  twin["mission"]["leader"] = "tagv1";
  twin["mission"]["followers"] = {"tagv2", "tagv3"};
  ASSERT_TRUE(env.runs->put_scenario("twin", twin).ok());
  const ApiResponse c =
      env.call("POST", "/api/v1/runs", json{{"mission", {{"scenario", "twin"}}}}.dump());
  EXPECT_EQ(c.status, 409) << c.body;
  EXPECT_NE(c.body.find("json body \\\"agv1\\\" is vehicle agv1 of run " + ext), std::string::npos)
      << c.body;
  const RunRecord rs = env.wait_final(simulated);
  EXPECT_EQ(rs.status, RunStatus::succeeded) << rs.error.value_or("");
  EXPECT_EQ(env.store->get_run(ext)->status, RunStatus::running);  // the simulated run ended first
  const RunRecord re = env.wait_final(ext);
  EXPECT_EQ(re.status, RunStatus::succeeded) << re.error.value_or("");
  for (const char* v : {"agv1", "agv2", "agv3"}) EXPECT_GT(fake.get(v).velocity_cmds, 20) << v;
}

TEST(FleetRuns, RelayForwardsAlongTheChainOnlyAndCommandsNothing) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  json doc = near_slots_doc("relay_chain");
  doc["mission"]["mode"] = "relay";
  doc["mission"]["topology"] = {
      {"edges", json::array({json::array({"agv1", "agv2"}), json::array({"agv2", "agv3"})})}};
  doc["mission"]["waypoints"] = json::array({json::array({2.0, 0.0})});
  doc["params"]["sim"]["settle_time_s"] = 1.0;
  const std::string id = env.dispatch(doc);
  const RunRecord r = env.wait_final(id);
  // The leader drove itself to within 0.4 m of [2, 0]; the followers (standing still) never
  // settle, so the run ends 1 s after the goal (settle timeout) and counts as succeeded.
  EXPECT_EQ(r.status, RunStatus::succeeded) << r.error.value_or("");
  auto a1 = fake.get("agv1"), a2 = fake.get("agv2"), a3 = fake.get("agv3");
  EXPECT_EQ(a1.missions, 1);  // the route
  EXPECT_EQ(a2.missions, 1);  // external followers: their slot and neighbours
  EXPECT_EQ(a3.missions, 1);
  // Edges agv1->agv2 and agv2->agv3 only: 50 Hz for ~3 s each.
  EXPECT_GT(a2.forwarded_from["agv1"], 50);
  EXPECT_GT(a3.forwarded_from["agv2"], 50);
  EXPECT_EQ(a3.forwarded_from.count("agv1"), 0u);
  EXPECT_TRUE(a1.forwarded_from.empty());
  EXPECT_EQ(a2.forwarded_from.size(), 1u);
  for (const auto& v : {a1, a2, a3}) {
    EXPECT_EQ(v.velocity_cmds, 0);
    EXPECT_GE(v.stops, 1);  // end of run
  }
  // Forwarding ends with the run.
  const int before = fake.get("agv2").forwarded_from["agv1"];
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(fake.get("agv2").forwarded_from["agv1"], before);
  EXPECT_EQ(env.events(id, "relay").size(), 1u);
}

TEST(FleetRuns, RelayForwardsASimulatedVehiclesStateToItsExternalReceivers) {
  // Chain agv1 (JSON, drives itself) -> agv2 (simulated) -> agv3 (JSON): agv2's state leaves the
  // simulator at the control rate (20 Hz) towards agv3; agv1's goes to the simulator only.
  FakeFleetEnv env({{"agv1", kNearSlots.at("agv1")}, {"agv3", kNearSlots.at("agv3")}});
  FakeVehicles& fake = env.fake;
  json doc = near_slots_doc("relay_sim_middle", {"agv2"});
  doc["mission"]["mode"] = "relay";
  doc["mission"]["topology"] = {
      {"edges", json::array({json::array({"agv1", "agv2"}), json::array({"agv2", "agv3"})})}};
  doc["mission"]["waypoints"] = json::array({json::array({2.0, 0.0})});
  doc["params"]["sim"]["settle_time_s"] = 1.0;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string id = env.dispatch(doc);
  const RunRecord r = env.wait_final(id);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.status, RunStatus::succeeded) << r.error.value_or("");
  auto a1 = fake.get("agv1"), a3 = fake.get("agv3");
  EXPECT_TRUE(a1.forwarded_from.empty());
  EXPECT_EQ(a3.forwarded_from.size(), 1u);
  // ~5 s of run at 20 Hz ≈ 100 states; at least 40, and no more than the control rate allows
  // over the whole wall time.
  EXPECT_GT(a3.forwarded_from["agv2"], 40);
  EXPECT_LE(a3.forwarded_from["agv2"], static_cast<int>(wall_s * 20.0) + 2);
  EXPECT_EQ(a3.velocity_cmds, 0);
  EXPECT_EQ(a3.missions, 1);
}

TEST(FleetRuns, LostVehiclePausesTheRunUntilResumed) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(near_slots_doc("watchdog"));
  ASSERT_TRUE(wait_until([&] { return fake.get("agv1").velocity_cmds > 5; }, 3s));
  fake.set_streaming("agv3", false);
  // Stale after 0.5 s, lost after 2 s, then the pause.
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "link_stale").empty(); }, 1500ms));
  EXPECT_EQ(env.events(id, "link_stale")[0].vehicle_id, "agv3");
  EXPECT_TRUE(env.events(id, "link_lost").empty());
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "paused").empty(); }, 3s));
  EXPECT_EQ(env.events(id, "link_lost")[0].vehicle_id, "agv3");
  EXPECT_EQ(body_json(env.call("GET", "/api/v1/runs/" + id))["paused"], true);
  ASSERT_TRUE(wait_until([&] { return env.runs->snapshot()->paused; }, 1s));
  // Stops at >= 10 Hz to the others, no more velocity commands, simulation frozen.
  const auto a1 = fake.get("agv1"), a2 = fake.get("agv2");
  const double t_frozen = env.runs->snapshot()->sim_time_s;
  std::this_thread::sleep_for(500ms);  // 5 stops at 10 Hz; >= 3 allows for a loaded machine
  EXPECT_GE(fake.get("agv1").stops - a1.stops, 3);
  EXPECT_GE(fake.get("agv2").stops - a2.stops, 3);
  EXPECT_EQ(fake.get("agv1").velocity_cmds, a1.velocity_cmds);
  EXPECT_EQ(env.runs->snapshot()->sim_time_s, t_frozen);
  // Resumption refused while agv3 is lost.
  ApiResponse res = env.call("POST", "/api/v1/runs/" + id + "/resumption");
  EXPECT_EQ(res.status, 409);
  EXPECT_NE(res.body.find("agv3"), std::string::npos) << res.body;
  // Poses return: link ok, the link_lost alarm acknowledged, resumption accepted, the run
  // completes.
  fake.set_streaming("agv3", true);
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "link_ok").empty(); }, 1s));
  EXPECT_GE(env.acknowledge_alarms(id), 1);
  res = env.call("POST", "/api/v1/runs/" + id + "/resumption");
  EXPECT_EQ(res.status, 202) << res.body;
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "resumed").empty(); }, 1s));
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/resumption").status, 409);  // not paused now
  const RunRecord r = env.wait_final(id);
  EXPECT_EQ(r.status, RunStatus::succeeded) << r.error.value_or("");
  EXPECT_GT(env.runs->snapshot()->sim_time_s, t_frozen);
  // The transitions are stored with the run, in order.
  const json ev = body_json(env.call("GET", "/api/v1/runs/" + id + "/events?page_size=500"));
  std::vector<std::string> kinds;
  for (const auto& e : ev["events"]) {
    const std::string k = e["kind"];
    if (k.rfind("link_", 0) == 0 || k == "paused" || k == "resumed") kinds.push_back(k);
  }
  EXPECT_EQ(kinds,
            (std::vector<std::string>{"link_stale", "link_lost", "paused", "link_ok", "resumed"}));
  // One sample per vehicle per step, the pause and the resume included: the first step after
  // the resume has no time to simulate and records nothing twice.
  const json summary = body_json(env.call("GET", "/api/v1/runs/" + id))["summary"];
  ASSERT_TRUE(summary["steps"].is_number()) << summary.dump();
  EXPECT_EQ(env.store->count_samples(id), 3 * (summary["steps"].get<std::int64_t>() + 1));
}

// The watchdog's alarms: stale then lost raise one alarm each (lost replaces stale); the link's
// return clears link_lost, but the resumption is refused, naming it, until it is acknowledged.
TEST(FleetRuns, LostVehicleRaisesAnAlarmAndResumeWaitsForItsAcknowledgement) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(near_slots_doc("lost_alarm"));
  ASSERT_TRUE(wait_until([&] { return fake.get("agv1").velocity_cmds > 5; }, 3s));
  fake.set_streaming("agv3", false);
  ASSERT_TRUE(wait_until([&] { return env.runs->paused(id); }, 4s));
  const json open = body_json(env.call("GET", "/api/v1/alarms?state=open"));
  std::map<std::string, json> by_kind;
  for (const auto& a : open["alarms"]) by_kind[a["kind"]] = a;
  ASSERT_TRUE(by_kind.count("link_lost")) << open.dump();
  const json lost = by_kind["link_lost"];
  EXPECT_EQ(lost["severity"], "critical");
  EXPECT_EQ(lost["state"], "active");
  EXPECT_EQ(lost["source"]["run_id"], id);
  EXPECT_EQ(lost["source"]["vehicle_id"], "agv3");
  ASSERT_TRUE(by_kind.count("link_stale"));
  EXPECT_EQ(by_kind["link_stale"]["state"], "cleared_unacknowledged");  // lost replaced it
  // The link returns: the alarm is cleared but not acknowledged; the run stays paused.
  fake.set_streaming("agv3", true);
  ASSERT_TRUE(wait_until([&] { return env.fleet.link("agv3") == LinkState::ok; }, 1s));
  ASSERT_TRUE(wait_until(
      [&] {
        return body_json(env.call("GET", "/api/v1/alarms/" + lost["id"].dump()))["state"] ==
               "cleared_unacknowledged";
      },
      1s));
  ApiResponse res = env.call("POST", "/api/v1/runs/" + id + "/resumption");
  EXPECT_EQ(res.status, 409);
  const json refusal = body_json(res);
  EXPECT_EQ(refusal["alarm_ids"], json::array({lost["id"]})) << res.body;
  EXPECT_NE(refusal["detail"].get<std::string>().find("link_lost"), std::string::npos);
  EXPECT_TRUE(env.runs->paused(id));
  // Acknowledged (by the token's name): the resumption is accepted.
  res = env.call("POST", "/api/v1/alarms/" + lost["id"].dump() + "/acknowledgement");
  ASSERT_EQ(res.status, 200) << res.body;
  EXPECT_EQ(body_json(res)["state"], "cleared");
  EXPECT_EQ(body_json(res)["acknowledged_by"], "operator");
  res = env.call("POST", "/api/v1/runs/" + id + "/resumption");
  EXPECT_EQ(res.status, 202) << res.body;
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "resumed").empty(); }, 1s));
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  env.wait_final(id);
  // The run ended: none of its alarms' conditions is present any more.
  for (const AlarmRecord& a : env.runs->alarms().open_alarms())
    if (a.source.run_id == id) {
      EXPECT_EQ(a.state, AlarmState::cleared_unacknowledged);
    }
}

// Stop-all: every external vehicle gets its stop at once, the run pauses (stops repeated at
// >= 10 Hz), and the resumption waits for the stop_all alarm's acknowledgement.
TEST(FleetRuns, StopAllStopsEveryVehicleAndPausesUntilItsAlarmIsAcknowledged) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(near_slots_doc("stop_all"));
  ASSERT_TRUE(wait_until([&] { return fake.get("agv1").velocity_cmds > 5; }, 3s));
  const int stops_before = fake.get("agv2").stops;
  const json stopped = env.stop_all(id, 3);
  ASSERT_EQ(stopped["alarm_ids"].size(), 1u);
  EXPECT_GT(fake.get("agv2").stops, stops_before);  // sent before the answer
  EXPECT_TRUE(env.runs->paused(id));
  const auto a1 = fake.get("agv1");
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(fake.get("agv1").velocity_cmds, a1.velocity_cmds);
  EXPECT_GE(fake.get("agv1").stops - a1.stops, 3);
  EXPECT_FALSE(env.events(id, "paused").empty());
  env.resume_after_stop(id, stopped);
  const std::string alarm = "/api/v1/alarms/" + stopped["alarm_ids"][0].dump();
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "resumed").empty(); }, 1s));
  EXPECT_EQ(body_json(env.call("GET", alarm))["state"], "cleared");  // resumed: over
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  env.wait_final(id);
}

/// near_slots_doc with a keep-out disc of radius 0.3 m around `vehicle`'s start.
json zone_doc(const std::string& name, const std::string& vehicle, const std::string& action) {
  json d = near_slots_doc(name);
  const Pose2 p = kNearSlots.at(vehicle);
  d["world"]["zones"] = {
      {{"name", "pit"},
       {"kind", "keep_out"},
       {"breach_action", action},
       {"shape", {{"type", "circle"}, {"center", {p.x, p.y}}, {"radius_m", 0.3}}}}};
  return d;
}

/// The open zone_breach alarms of `vehicle` in run `id`.
std::vector<AlarmRecord> zone_alarms(const FleetEnv& env, const std::string& id,
                                     const std::string& vehicle) {
  std::vector<AlarmRecord> out;
  for (const AlarmRecord& a : env.runs->alarms().open_alarms())
    if (a.kind == AlarmKind::zone_breach && a.source == AlarmSource{id, vehicle}) out.push_back(a);
  return out;
}

// A real vehicle inside a keep-out zone whose action is stop_formation: the alarm is raised, the
// run pauses with every vehicle stopped, and resumption waits for the alarm's acknowledgement.
TEST(FleetRuns, ZoneBreachStopsTheFormationUntilItsAlarmIsAcknowledged) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(zone_doc("zone_formation", "agv2", "stop_formation"));
  ASSERT_TRUE(wait_until([&] { return env.runs->paused(id); }, 5s));
  ASSERT_EQ(zone_alarms(env, id, "agv2").size(), 1u);
  EXPECT_EQ(zone_alarms(env, id, "agv2")[0].severity, AlarmSeverity::critical);
  EXPECT_GE(fake.get("agv1").stops, 1);
  EXPECT_GE(fake.get("agv3").stops, 1);
  const auto a1 = fake.get("agv1");
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(fake.get("agv1").velocity_cmds, a1.velocity_cmds);  // stopped, not commanded
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/resumption").status, 409);
  EXPECT_GE(env.acknowledge_alarms(id), 1);
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/resumption").status, 202);
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "resumed").empty(); }, 2s));
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  env.wait_final(id);
}

// stop_vehicle: only the breaching vehicle is held (stops instead of commands) until its alarm is
// acknowledged; the run is not paused and the others are commanded on.
TEST(FleetRuns, ZoneBreachStopVehicleHoldsOnlyThatVehicle) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(zone_doc("zone_vehicle", "agv3", "stop_vehicle"));
  ASSERT_TRUE(wait_until([&] { return !zone_alarms(env, id, "agv3").empty(); }, 5s));
  EXPECT_FALSE(env.runs->paused(id));
  const auto a1 = fake.get("agv1"), a3 = fake.get("agv3");
  std::this_thread::sleep_for(300ms);
  EXPECT_GT(fake.get("agv1").velocity_cmds, a1.velocity_cmds);
  EXPECT_EQ(fake.get("agv3").velocity_cmds, a3.velocity_cmds);
  EXPECT_GT(fake.get("agv3").stops, a3.stops);
  EXPECT_GE(env.acknowledge_alarms(id), 1);
  EXPECT_TRUE(wait_until([&] { return fake.get("agv3").velocity_cmds > a3.velocity_cmds; }, 2s));
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  env.wait_final(id);
}

// MAVLink vehicles of a run with keep-out zones get them as their fence at the start (slow zones
// too go to the commander, which leaves them out); a vehicle that refuses it is an event and a
// warning alarm, and the run drives on.
TEST(FleetRuns, KeepOutZonesGoUpAsTheFenceOfEachMavlinkVehicleAFailureIsAnAlarm) {
  FleetEnv env;
  FakeVehicles fake(env.fleet, VehicleSource::mavlink, kNearSlots);
  fake.fail_fence_ = "agv3";
  env.fleet.set_commander(VehicleSource::mavlink, &fake);
  fake.start_thread();
  json d = near_slots_doc("fence");
  int sys = 1;
  for (auto& v : d["vehicles"]) {
    v["source"] = "mavlink";
    v.erase("body");
    v["system_id"] = sys++;
  }
  d["world"]["zones"] = {
      {{"name", "pit"},
       {"kind", "keep_out"},
       {"shape", {{"type", "circle"}, {"center", {-20.0, 20.0}}, {"radius_m", 0.5}}}},
      {{"name", "aisle"},
       {"kind", "slow"},
       {"shape", {{"type", "circle"}, {"center", {-20.0, -20.0}}, {"radius_m", 0.5}}}}};
  const std::string id = env.dispatch(d);
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "fence_upload_failed").empty(); }, 5s));
  ASSERT_TRUE(wait_until([&] { return env.events(id, "fence_uploaded").size() == 2; }, 2s));
  EXPECT_EQ(env.events(id, "fence").size(), 1u);
  for (const char* v : {"agv1", "agv2", "agv3"}) {
    EXPECT_EQ(fake.get(v).fences, 1) << v;
    EXPECT_EQ(fake.get(v).fence_zones, 2u) << v;
  }
  const auto failed = env.events(id, "fence_upload_failed");
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].vehicle_id, "agv3");
  std::vector<AlarmRecord> alarms;
  for (const AlarmRecord& a : env.runs->alarms().open_alarms())
    if (a.kind == AlarmKind::fence_upload_failed) alarms.push_back(a);
  ASSERT_EQ(alarms.size(), 1u);
  EXPECT_EQ(alarms[0].source, (AlarmSource{id, "agv3"}));
  EXPECT_EQ(alarms[0].severity, AlarmSeverity::warning);
  EXPECT_NE(alarms[0].message.find("MAV_MISSION_NO_SPACE"), std::string::npos) << alarms[0].message;
  // The run goes on: not paused, every vehicle still commanded.
  EXPECT_FALSE(env.runs->paused(id));
  const auto a3 = fake.get("agv3");
  ASSERT_TRUE(
      wait_until([&] { return fake.get("agv3").velocity_cmds > a3.velocity_cmds + 3; }, 2s));
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  env.wait_final(id);
}

// Relay mode: a pause stops every vehicle (a MAVLink leader goes to HOLD); the resumption tells
// each to go on with its mission (Commander::resume_mission), once.
TEST(FleetRuns, RelayResumeTellsTheVehiclesToGoOnWithTheirMission) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  json doc = near_slots_doc("relay_pause");
  doc["mission"]["mode"] = "relay";
  doc["mission"]["waypoints"] = json::array({json::array({4.0, 0.0})});
  const std::string id = env.dispatch(doc);
  ASSERT_TRUE(wait_until([&] { return fake.get("agv1").missions == 1; }, 3s));
  fake.set_streaming("agv3", false);
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "paused").empty(); }, 4s));
  EXPECT_EQ(fake.get("agv1").resumes, 0);
  fake.set_streaming("agv3", true);
  ASSERT_TRUE(wait_until([&] { return env.fleet.link("agv3") == LinkState::ok; }, 1s));
  EXPECT_GE(env.acknowledge_alarms(id), 1);
  ASSERT_EQ(env.call("POST", "/api/v1/runs/" + id + "/resumption").status, 202);
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "resumed").empty(); }, 1s));
  for (const char* v : {"agv1", "agv2", "agv3"}) EXPECT_EQ(fake.get(v).resumes, 1) << v;
  EXPECT_EQ(fake.get("agv1").missions, 1);  // resumed, not sent again
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  EXPECT_EQ(env.wait_final(id).status, RunStatus::canceled);
}

TEST(FleetRuns, CancelWhilePaused) {
  FakeFleetEnv env;
  FakeVehicles& fake = env.fake;
  const std::string id = env.dispatch(near_slots_doc("cancel_paused"));
  ASSERT_TRUE(wait_until([&] { return fake.get("agv1").velocity_cmds > 5; }, 3s));
  fake.set_streaming("agv2", false);
  ASSERT_TRUE(wait_until([&] { return env.runs->paused(id); }, 4s));
  EXPECT_EQ(env.call("POST", "/api/v1/runs/" + id + "/cancellation").status, 202);
  const RunRecord r = env.wait_final(id, 2s);
  EXPECT_EQ(r.status, RunStatus::canceled);
  EXPECT_FALSE(env.runs->paused(id));
  EXPECT_GE(fake.get("agv1").stops, 1);
  // A run that did not succeed drops its vehicles' missions, once each (VDA 5050: cancelOrder).
  for (const char* v : {"agv1", "agv2", "agv3"}) EXPECT_EQ(fake.get(v).cancels, 1) << v;
}

TEST(FleetRuns, EngagementFailureFailsTheRunNamingTheVehicle) {
  FakeFleetEnv env(kNearSlots, "agv2");
  const RunRecord r = env.wait_final(env.dispatch(near_slots_doc("engage_fail")), 4s);
  EXPECT_EQ(r.status, RunStatus::failed);
  EXPECT_EQ(r.error.value_or(""), "vehicle agv2: engagement failed: COMMAND_ACK denied (fake)");
}

TEST(FleetRuns, OnASiteMapTheRouteIsPlannedFromTheMeasuredPose) {
  // The scenario's placeholder (7.2, 5) plans; the leader is measured 0.3 m from a rack's face,
  // within its route's clearance (0.45 m): the run fails before it starts, saying so.
  FakeFleetEnv env({{"agv1", Pose2{6.0, 12.0, 1.5707963267948966}}});
  json d = near_slots_doc("route_measured", {"agv2", "agv3"});
  d["world"] = {{"map", "warehouse"},
                {"bounds", {{"min_x_m", 0}, {"min_y_m", 0}, {"max_x_m", 60}, {"max_y_m", 40}}}};
  const double up = 1.5707963267948966;
  d["vehicles"][0]["pose"] = {7.2, 5.0, up};
  d["vehicles"][1]["pose"] = {7.2, 3.8, up};
  d["vehicles"][2]["pose"] = {7.2, 2.6, up};
  d["mission"]["formation"] = {{"shape", "column"}, {"spacing_m", 1.2}};
  d["mission"]["waypoints"] = json::array({json::array({7.2, 21.0})});
  const RunRecord r = env.wait_final(env.dispatch(d), 4s);
  EXPECT_EQ(r.status, RunStatus::failed);
  EXPECT_NE(r.error.value_or("").find("the leader's route from its measured pose: blocked"),
            std::string::npos)
      << r.error.value_or("");
}

TEST(FleetRuns, NoSourceOrNoPoseFailsTheRun) {
  FleetEnv env;
  // No commander for json at all.
  RunRecord r = env.wait_final(env.dispatch(near_slots_doc("no_source")), 4s);
  EXPECT_EQ(r.status, RunStatus::failed);
  EXPECT_NE(r.error.value_or("").find("vehicle agv1: no json source"), std::string::npos)
      << r.error.value_or("");
  // A commander, but the vehicles are never heard: timeout (2 s) naming the first.
  FakeVehicles fake(env.fleet, VehicleSource::json, kNearSlots);
  env.fleet.set_commander(VehicleSource::json, &fake);
  r = env.wait_final(env.dispatch(near_slots_doc("silent")), 5s);
  EXPECT_EQ(r.status, RunStatus::failed);
  EXPECT_EQ(r.error.value_or(""), "vehicle agv1: no pose received within 2 s");
}

}  // namespace
}  // namespace agv
