// StationScenario fields of external vehicles: per-vehicle sources (sim / mavlink / json / vda5050)
// with their keys, and the mission's run mode. Every mistake at its JSON Pointer; the canonical
// dump round-trips.
#include <gtest/gtest.h>

#include <algorithm>

#include "server/scenario/scenario_loader.hpp"
#include "tests/server/scenario/scenario_test_util.hpp"

namespace agv {
namespace {

using namespace scenario_test;

std::string problems_of(const Result<StationScenario>& l) { return format_problems(issues_of(l)); }

// Exactly one problem, at `path`, containing `text`.
void expect_only(const Result<StationScenario>& l, const std::string& path,
                 const std::string& text) {
  EXPECT_FALSE(l.ok());
  ASSERT_EQ(issues_of(l).size(), 1u) << problems_of(l);
  EXPECT_EQ(issues_of(l)[0].pointer, path) << problems_of(l);
  EXPECT_NE(issues_of(l)[0].detail.find(text), std::string::npos) << problems_of(l);
}

TEST(ScenarioSources, DefaultsAreSimAndControl) {
  const Result<StationScenario> l = load_scenario_file(scenario_path("paper"));
  ASSERT_TRUE(l.ok()) << problems_of(l);
  for (const VehicleSpec& v : l->vehicles) {
    EXPECT_EQ(v.source, VehicleSource::sim);
    EXPECT_EQ(l->link_of(v.id), VehicleLink{});
    EXPECT_FALSE(l->links.contains(v.id));
  }
  EXPECT_EQ(l->mission.mode, RunMode::control);
  const json dump = scenario_to_json(*l);
  EXPECT_EQ(dump["vehicles"][0]["source"], "sim");
  EXPECT_FALSE(dump["vehicles"][0].contains("system_id"));  // only where it means something
  EXPECT_FALSE(dump["vehicles"][0].contains("body"));
  EXPECT_EQ(dump["mission"]["mode"], "control");
}

TEST(ScenarioSources, ShippedMavlinkAndJsonScenarios) {
  const Result<StationScenario> m = load_scenario_file(scenario_path("paper_mavlink"));
  ASSERT_TRUE(m.ok()) << problems_of(m);
  ASSERT_EQ(m->vehicles.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(m->vehicles[i].source, VehicleSource::mavlink);
    EXPECT_EQ(m->link_of(m->vehicles[i].id).system_id, static_cast<int>(i) + 1);
    EXPECT_EQ(m->link_of(m->vehicles[i].id).autopilot, Autopilot::ardupilot);
  }
  const Result<StationScenario> j = load_scenario_file(scenario_path("paper_json"));
  ASSERT_TRUE(j.ok()) << problems_of(j);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(j->vehicles[i].source, VehicleSource::json);
    EXPECT_EQ(j->link_of(j->vehicles[i].id).body, "agv" + std::to_string(i + 1));
  }
  // Same world and mission as paper.json: only the sources differ.
  const Result<StationScenario> p = load_scenario_file(scenario_path("paper"));
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(scenario_to_json(*m)["world"], scenario_to_json(*p)["world"]);
  EXPECT_EQ(scenario_to_json(*j)["mission"], scenario_to_json(*p)["mission"]);
}

TEST(ScenarioSources, RoundTripOfEveryNewField) {
  json doc = scenario_json("paper");
  doc["vehicles"][0] = {{"id", "agv1"},
                        {"pose", {0, 0, 0}},
                        {"source", "mavlink"},
                        {"system_id", 42},
                        {"autopilot", "px4"}};
  doc["vehicles"][1] = {
      {"id", "agv2"}, {"pose", {-5, 5, 0}}, {"source", "json"}};  // body defaults to the id
  doc["vehicles"][2] = {
      {"id", "agv3"}, {"pose", {5, -5, 0}}, {"source", "json"}, {"body", "rigid_body_7"}};
  doc["mission"]["mode"] = "relay";
  const Result<StationScenario> l = parse_scenario(doc.dump());
  ASSERT_TRUE(l.ok()) << problems_of(l);
  const StationScenario& s = *l;
  EXPECT_EQ(s.link_of(s.vehicles[0].id).system_id, 42);
  EXPECT_EQ(s.link_of(s.vehicles[0].id).autopilot, Autopilot::px4);
  EXPECT_EQ(s.link_of(s.vehicles[1].id).body, "agv2");
  EXPECT_EQ(s.link_of(s.vehicles[2].id).body, "rigid_body_7");
  EXPECT_EQ(s.mission.mode, RunMode::relay);
  const json dump = scenario_to_json(s);
  EXPECT_EQ(dump["vehicles"][0]["source"], "mavlink");
  EXPECT_EQ(dump["vehicles"][0]["system_id"], 42);
  EXPECT_EQ(dump["vehicles"][0]["autopilot"], "px4");
  EXPECT_EQ(dump["vehicles"][1]["body"], "agv2");
  EXPECT_EQ(dump["mission"]["mode"], "relay");
  const Result<StationScenario> again = parse_scenario(dump.dump());
  ASSERT_TRUE(again.ok()) << problems_of(again);
  EXPECT_EQ(scenario_to_json(*again).dump(), dump.dump());
}

TEST(ScenarioSources, MavlinkSystemIdRequiredInRangeAndUnique) {
  const json m = scenario_json("paper_mavlink");
  json no_id = m;
  no_id["vehicles"][1].erase("system_id");
  expect_only(parse_scenario(no_id.dump()), "/vehicles/1", "missing required key 'system_id'");
  expect_only(with(m, "/vehicles/1/system_id", 0), "/vehicles/1/system_id",
              "must be an integer 1..255");
  expect_only(with(m, "/vehicles/1/system_id", 256), "/vehicles/1/system_id",
              "must be an integer 1..255");
  expect_only(with(m, "/vehicles/1/system_id", 2.5), "/vehicles/1/system_id",
              "expected an integer");
  expect_only(with(m, "/vehicles/2/system_id", 1), "/vehicles/2/system_id",
              "duplicate MAVLink system id 1 (also at /vehicles/0/system_id)");
  // The same number on a JSON vehicle is no clash: only a sim/json vehicle may not carry the key.
  expect_only(with(scenario_json("paper"), "/vehicles/0/system_id", 1), "/vehicles/0/system_id",
              "only used with source 'mavlink' (source is 'sim')");
  expect_only(with(scenario_json("paper"), "/vehicles/0/autopilot", "px4"), "/vehicles/0/autopilot",
              "only used with source 'mavlink'");
  expect_only(with(m, "/vehicles/0/autopilot", "inav"), "/vehicles/0/autopilot",
              "unknown autopilot 'inav'");
}

TEST(ScenarioSources, MavlinkGpsOriginParsedValidatedAndRoundTripped) {
  const json m = scenario_json("paper_mavlink");
  const Result<StationScenario> none = parse_scenario(m.dump());
  ASSERT_TRUE(none.ok()) << problems_of(none);
  EXPECT_FALSE(
      none->link_of(none->vehicles[0].id).gps_origin);  // default: the vehicle's own origin
  EXPECT_FALSE(scenario_to_json(*none)["vehicles"][0].contains("gps_origin"));
  const Result<StationScenario> l =
      with(m, "/vehicles/0/gps_origin",
           {{"lat_deg", -35.363261}, {"lon_deg", 149.16523}, {"alt_m", 584}});
  ASSERT_TRUE(l.ok()) << problems_of(l);
  ASSERT_TRUE(l->link_of(l->vehicles[0].id).gps_origin);
  EXPECT_EQ(*l->link_of(l->vehicles[0].id).gps_origin, (GpsOrigin{-35.363261, 149.16523, 584.0}));
  const json dump = scenario_to_json(*l);
  EXPECT_EQ(dump["vehicles"][0]["gps_origin"]["lat_deg"], -35.363261);
  EXPECT_EQ(dump["vehicles"][0]["gps_origin"]["alt_m"], 584.0);
  const Result<StationScenario> again = parse_scenario(dump.dump());
  ASSERT_TRUE(again.ok()) << problems_of(again);
  EXPECT_EQ(scenario_to_json(*again).dump(), dump.dump());
  // alt_m may be left out (0).
  const Result<StationScenario> no_alt =
      with(m, "/vehicles/1/gps_origin", {{"lat_deg", 0}, {"lon_deg", 0}});
  ASSERT_TRUE(no_alt.ok()) << problems_of(no_alt);
  EXPECT_EQ(no_alt->link_of(no_alt->vehicles[1].id).gps_origin->alt_m, 0.0);
  // Every mistake at its pointer.
  expect_only(with(m, "/vehicles/0/gps_origin", {{"lat_deg", 91}, {"lon_deg", 0}}),
              "/vehicles/0/gps_origin/lat_deg", "must be a latitude in degrees, -90..90, got 91");
  expect_only(with(m, "/vehicles/0/gps_origin", {{"lat_deg", 0}, {"lon_deg", -180.5}}),
              "/vehicles/0/gps_origin/lon_deg", "must be a longitude in degrees, -180..180");
  expect_only(with(m, "/vehicles/0/gps_origin", {{"lat_deg", 0}, {"lon_deg", 0}, {"alt_m", 1e7}}),
              "/vehicles/0/gps_origin/alt_m", "must be an altitude above mean sea level");
  expect_only(with(m, "/vehicles/0/gps_origin", {{"lon_deg", 0}}), "/vehicles/0/gps_origin",
              "missing required key 'lat_deg'");
  expect_only(with(m, "/vehicles/0/gps_origin", {{"lat_deg", "47N"}, {"lon_deg", 0}}),
              "/vehicles/0/gps_origin/lat_deg", "expected a number");
  expect_only(with(m, "/vehicles/0/gps_origin", {{"lat_deg", 0}, {"lon_deg", 0}, {"height", 3}}),
              "/vehicles/0/gps_origin/height", "unknown key 'height'");
  expect_only(with(m, "/vehicles/0/gps_origin", json::array({47, 8})), "/vehicles/0/gps_origin",
              "expected an object");
  expect_only(
      with(scenario_json("paper"), "/vehicles/0/gps_origin", {{"lat_deg", 0}, {"lon_deg", 0}}),
      "/vehicles/0/gps_origin", "only used with source 'mavlink' (source is 'sim')");
}

TEST(ScenarioSources, UnknownSourceIsOneProblem) {
  // The source is unknown, so the system_id it would need is not also reported.
  json j = scenario_json("paper_mavlink");
  j["vehicles"][0]["source"] = "ros";
  j["vehicles"][0].erase("system_id");
  expect_only(parse_scenario(j.dump()), "/vehicles/0/source",
              "unknown vehicle source 'ros' (expected one of: sim, mavlink, json, vda5050)");
}

TEST(ScenarioSources, JsonBodiesAreUniqueAndOnlyOnJsonVehicles) {
  const json j = scenario_json("paper_json");
  expect_only(with(j, "/vehicles/2/body", "agv1"), "/vehicles/2/body",
              "duplicate JSON body 'agv1' (also used by /vehicles/0)");
  expect_only(with(j, "/vehicles/2/body", ""), "/vehicles/2/body", "must be a non-empty string");
  // The default body is the id: agv3 without a body clashes with a body named "agv3" elsewhere.
  json k = j;
  k["vehicles"][2].erase("body");
  k["vehicles"][0]["body"] = "agv3";
  expect_only(parse_scenario(k.dump()), "/vehicles/2/body", "duplicate JSON body 'agv3'");
  expect_only(with(scenario_json("paper"), "/vehicles/1/body", "b"), "/vehicles/1/body",
              "only used with source 'json' (source is 'sim')");
}

TEST(ScenarioSources, RelayNeedsAnExternalLeader) {
  expect_only(with(scenario_json("paper"), "/mission/mode", "relay"), "/mission/mode",
              "relay mode needs an external leader");
  // A real leader with simulated followers is fine in relay mode.
  json j = scenario_json("paper");
  j["vehicles"][0]["source"] = "json";
  j["mission"]["mode"] = "relay";
  const Result<StationScenario> l = parse_scenario(j.dump());
  EXPECT_TRUE(l.ok()) << problems_of(l);
  expect_only(with(scenario_json("paper"), "/mission/mode", "autonomous"), "/mission/mode",
              "unknown run mode 'autonomous' (expected one of: control, relay)");
}

TEST(ScenarioSources, InlineMissionTakesTheMode) {
  json j = scenario_json("paper_json");
  const StationScenario base = *parse_scenario(j.dump());
  const Result<StationScenario> l = apply_mission_json(base, json{{"mode", "relay"}});
  ASSERT_TRUE(l.ok()) << problems_of(l);
  EXPECT_EQ(l->mission.mode, RunMode::relay);
  expect_only(apply_mission_json(base, json{{"mode", 3}}), "/mission/mode", "expected a string");
}

TEST(ScenarioSources, ValidateOfBuiltScenario) {
  StationScenario s = *load_scenario_file(scenario_path("paper"));
  s.vehicles[0].source = VehicleSource::mavlink;  // system_id left 0
  const auto problems = issues_of(validate_scenario(s));
  ASSERT_EQ(problems.size(), 1u) << format_problems(problems);
  EXPECT_EQ(problems[0].pointer, "/vehicles/0/system_id");
}

TEST(ScenarioSources, Vda5050ManufacturerAndSerialReadWrittenAndRoundTripped) {
  const Result<StationScenario> l = load_scenario_file(scenario_path("paper_vda5050"));
  ASSERT_TRUE(l.ok()) << problems_of(l);
  ASSERT_EQ(l->vehicles.size(), 3u);
  for (const VehicleSpec& v : l->vehicles) {
    EXPECT_EQ(v.source, VehicleSource::vda5050);
    EXPECT_EQ(l->link_of(v.id).manufacturer, "agv-station");
    EXPECT_EQ(l->link_of(v.id).serial_number, v.id);
  }
  const std::vector<ExternalVehicle> ext = l->external_vehicles();
  ASSERT_EQ(ext.size(), 3u);
  EXPECT_EQ(ext[1].body_name(), "agv-station/agv2");  // the Fleet's key: its topic levels
  const json dump = scenario_to_json(*l);
  EXPECT_EQ(dump["vehicles"][2]["source"], "vda5050");
  EXPECT_EQ(dump["vehicles"][2]["manufacturer"], "agv-station");
  EXPECT_EQ(dump["vehicles"][2]["serial_number"], "agv3");
  EXPECT_FALSE(dump["vehicles"][2].contains("body"));
  const Result<StationScenario> again = parse_scenario(dump.dump());
  ASSERT_TRUE(again.ok()) << problems_of(again);
  EXPECT_EQ(scenario_to_json(*again).dump(), dump.dump());
  // Same world and mission route as paper_json: only the sources and the mode differ.
  const Result<StationScenario> j = load_scenario_file(scenario_path("paper_json"));
  ASSERT_TRUE(j.ok()) << problems_of(j);
  EXPECT_EQ(dump["world"], scenario_to_json(*j)["world"]);
  EXPECT_EQ(dump["mission"]["waypoints"], scenario_to_json(*j)["mission"]["waypoints"]);
}

TEST(ScenarioSources, Vda5050KeysRequiredTopicSafeAndUnique) {
  const json m = scenario_json("paper_vda5050");
  for (const char* key : {"manufacturer", "serial_number"}) {
    json without = m;
    without["vehicles"][1].erase(key);
    expect_only(parse_scenario(without.dump()), "/vehicles/1",
                std::string("missing required key '") + key + "'");
    const std::string at = std::string("/vehicles/1/") + key;
    expect_only(with(m, at, ""), at, "must be a non-empty string");
    for (const char* bad : {"a/b", "a+", "#", "x+y/z"})
      expect_only(with(m, at, bad), at, "must not contain '/', '+', '#'");
    expect_only(with(m, at, 7), at, "expected a string");
  }
  expect_only(with(m, "/vehicles/2/serial_number", "agv1"), "/vehicles/2/serial_number",
              "duplicate VDA 5050 vehicle 'agv-station/agv1' (also used by /vehicles/0)");
  // Another manufacturer with the same serial number is another vehicle.
  json other = m;
  other["vehicles"][2]["serial_number"] = "agv1";
  other["vehicles"][2]["manufacturer"] = "other";
  EXPECT_TRUE(parse_scenario(other.dump()).ok());
  // Only for vda5050 vehicles.
  expect_only(with(scenario_json("paper"), "/vehicles/0/manufacturer", "KIT"),
              "/vehicles/0/manufacturer", "only used with source 'vda5050' (source is 'sim')");
  expect_only(with(scenario_json("paper_json"), "/vehicles/0/serial_number", "1"),
              "/vehicles/0/serial_number", "only used with source 'vda5050' (source is 'json')");
}

TEST(ScenarioSources, Vda5050MapIdPerVehicleOrTheWorldsMap) {
  const json m = scenario_json("paper_vda5050");
  const Result<StationScenario> own = with(m, "/vehicles/1/map_id", "hall-2");
  ASSERT_TRUE(own.ok()) << problems_of(own);
  EXPECT_EQ(own->link_of("agv2").map_id, "hall-2");
  const std::vector<ExternalVehicle> ext = own->external_vehicles();
  EXPECT_EQ(ext[1].map_name, "hall-2");             // its own
  EXPECT_EQ(ext[0].map_name, own->world.map_name);  // the world's (none here)
  const json dump = scenario_to_json(*own);
  EXPECT_EQ(dump["vehicles"][1]["map_id"], "hall-2");
  EXPECT_FALSE(dump["vehicles"][0].contains("map_id"));  // left out: written as left out
  const Result<StationScenario> again = parse_scenario(dump.dump());
  ASSERT_TRUE(again.ok()) << problems_of(again);
  EXPECT_EQ(scenario_to_json(*again).dump(), dump.dump());
  expect_only(with(m, "/vehicles/1/map_id", ""), "/vehicles/1/map_id",
              "must be a non-empty string");
  expect_only(with(m, "/vehicles/1/map_id", 3), "/vehicles/1/map_id", "expected a string");
  expect_only(with(scenario_json("paper_json"), "/vehicles/0/map_id", "hall-2"),
              "/vehicles/0/map_id", "only used with source 'vda5050' (source is 'json')");
}

}  // namespace
}  // namespace agv
