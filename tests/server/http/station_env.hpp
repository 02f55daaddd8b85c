#pragma once
// A whole station for the tests over real sockets (HTTP, WebSocket): `agv-station serve` in
// process on 127.0.0.1 with an ephemeral port, a fresh database and a small web root (index.html,
// app.js, and secret.txt beside it, outside the root), the paper scenario and the token kTok.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>

#include "server/cli/serve_command.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv::test {

inline constexpr const char* kTok = "e2e-token-abcdef";

struct StationEnv {
  std::filesystem::path dir = test::make_temp_dir("e2e");
  std::unique_ptr<Station> station;
  explicit StationEnv(double speed, std::string foxglove = "off") {
    std::filesystem::create_directories(dir / "web");
    std::ofstream(dir / "web" / "index.html") << "<!doctype html><title>dash</title>";
    std::ofstream(dir / "web" / "app.js") << "console.log(1);";
    std::ofstream(dir / "secret.txt") << "secret";
    ServeOptions o;
    o.http = "127.0.0.1:0";
    o.db = (dir / "station.db").string();
    o.web = (dir / "web").string();
    o.scenario = std::string(AGV_SCENARIO_DIR) + "/paper.json";
    o.token = kTok;
    o.speed = speed;
    o.foxglove = std::move(foxglove);
    std::string err;
    station = Station::start(o, &err);
    EXPECT_TRUE(station) << err;
  }
  ~StationEnv() {
    station.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  unsigned short port() const { return station->port(); }
};

}  // namespace agv::test
