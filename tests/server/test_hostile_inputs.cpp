// Hostile input, each answered with a clear error that changes nothing (and never an exception
// or a signal): numbers that do not fit a double in REST bodies and WebSocket messages, documents
// nested thousands of levels deep (refused in one pass, not in time quadratic in the depth; site
// map YAML by yaml-cpp's own depth bound), and worlds larger than the occupancy grid can hold, in
// validation and in `simulate`.
#include <gtest/gtest.h>

#include <unistd.h>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "server/core/json_parse.hpp"
#include "server/http/ws_protocol.hpp"
#include "server/link/json/json_udp.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "sim/site_map.hpp"
#include "tests/server/server_test_env.hpp"
#include "tests/server/shell_command.hpp"

namespace agv {
namespace {

using nlohmann::json;

std::string deep(std::size_t levels) { return std::string(levels, '[') + std::string(levels, ']'); }

TEST(HostileInput, RestBodyNumberBeyondADoubleIs400WithItsPosition) {
  test::ApiEnv env(0.0);
  for (const std::string& number : {std::string("1e999"), std::string(400, '9')}) {
    const std::string body = R"({"mission": {"scenario": "paper", "speed_mps": )" + number + "}}";
    const auto r = env.call("POST", "/api/v1/runs", body);
    EXPECT_EQ(r.status, 400) << number.substr(0, 10);
    EXPECT_EQ(r.header("Content-Type").value_or(""), "application/problem+json");
    const json p = json::parse(r.body);
    EXPECT_NE(p["detail"].get<std::string>().find("does not fit a double"), std::string::npos)
        << p.dump();
    EXPECT_EQ(p["position"], body.find(number) + 1);
  }
  EXPECT_EQ(env.call("GET", "/api/v1/runs").status, 200) << "and the server is still there";
}

TEST(HostileInput, DeeplyNestedRestBodyIs400) {
  test::ApiEnv env(0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = env.call("PUT", "/api/v1/scenarios/deep", deep(200'000));
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.body.find("nested deeper than 64 levels"), std::string::npos) << r.body;
  // Not a timing assertion on the machine: 200,000 levels parsed would take minutes; refused,
  // it takes one pass. A generous bound catches the quadratic path coming back.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

TEST(HostileInput, ScenarioFileNestedDeepIsAProblemAtTheRoot) {
  const Result<StationScenario> r = parse_scenario(deep(200'000));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().kind, Problem::Kind::bad_request);
  EXPECT_NE(r.problem().issues.at(0).detail.find("nested deeper than 64"), std::string::npos);
}

TEST(HostileInput, WebSocketAndUdpMessagesWithHugeNumbersOrDeepNesting) {
  const ClientMessage m =
      parse_client_message(R"({"type":"subscribe","topic":"vehicles","max_rate_hz":1e999})");
  EXPECT_FALSE(m.error.empty());
  EXPECT_NE(m.error.find("does not fit a double"), std::string::npos) << m.error;
  EXPECT_NE(parse_client_message(deep(100'000)).error.find("nested deeper"), std::string::npos);
  const auto udp = json_udp::parse("{\"a\":" + deep(500) + "}");
  EXPECT_FALSE(udp.ok());
  EXPECT_NE(udp.error.find("nested deeper"), std::string::npos) << udp.error;
}

TEST(HostileInput, SiteMapYamlNestedDeepIsRefusedQuickly) {
  // yaml-cpp bounds its own recursion (DepthGuard, 2000 levels) and throws; the map reader turns
  // that into a MapError. 200,000 levels would otherwise overflow the stack.
  for (const std::size_t levels : {std::size_t{20'000}, std::size_t{200'000}}) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string yaml = "image: m.pgm\nresolution: 0.05\norigin: " + deep(levels) + "\n";
    const auto r = parse_site_map(yaml, {});
    ASSERT_FALSE(r.ok()) << levels;
    EXPECT_FALSE(r.error().message.empty());
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20)) << levels;
  }
}

TEST(HostileInput, AWorldLargerThanTheGridIsAScenarioProblem) {
  json j = json::parse(R"({"name":"huge","world":{"bounds":{"min_x_m":-1000000,"min_y_m":-10,
    "max_x_m":1000000,"max_y_m":10}},"vehicles":[{"id":"a","pose":[0,0,0]}],
    "mission":{"leader":"a","followers":[],"waypoints":[[1,0]]}})");
  Result<StationScenario> r = parse_scenario(j.dump());
  ASSERT_FALSE(r.ok());
  bool found = false;
  for (const Issue& i : r.problem().issues)
    found = found ||
            (i.pointer == "/world/bounds" && i.detail.find("resolution_m") != std::string::npos);
  EXPECT_TRUE(found) << format_problems(r.problem().issues);
  // A site of 400 m x 300 m at 5 cm is 48 million cells, over the limit; at 10 cm it fits.
  j["world"]["bounds"] = {{"min_x_m", 0}, {"min_y_m", 0}, {"max_x_m", 400}, {"max_y_m", 300}};
  j["vehicles"][0]["pose"] = {1, 1, 0};
  j["mission"]["waypoints"] = {{3, 1}};
  EXPECT_FALSE(parse_scenario(j.dump()).ok());
  j["params"]["grid"]["resolution_m"] = 0.1;
  EXPECT_TRUE(parse_scenario(j.dump()).ok())
      << format_problems(issues_of(parse_scenario(j.dump())));
  j["params"]["grid"]["resolution_m"] = 1e-9;
  EXPECT_FALSE(parse_scenario(j.dump()).ok());
}

TEST(HostileInput, SimulateOnAWorldTooLargeExitsTwoWithAProblem) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("agv-hostile-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "huge.json";
  std::ofstream(file) << R"({"name":"huge","world":{"bounds":{"min_x_m":-1000000,"min_y_m":-10,
    "max_x_m":1000000,"max_y_m":10}},"vehicles":[{"id":"a","pose":[0,0,0]}],
    "mission":{"leader":"a","followers":[],"waypoints":[[1,0]]}})";
  const std::string cmd =
      std::string(AGV_BINARY) + " simulate --no-progress --scenario " + file.string() + " 2>&1";
  const test::CommandOutcome ran = test::run_shell(cmd);
  const std::string& out = ran.output;
  ASSERT_TRUE(ran.exited) << "ended by a signal: " << out;
  EXPECT_EQ(ran.code, 2) << out;
  EXPECT_NE(out.find("/world/bounds"), std::string::npos) << out;
  EXPECT_EQ(out.find("terminate called"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace agv
