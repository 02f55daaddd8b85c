// MavlinkSource + Fleet against the mavlink emulator (`agv-station vehicle --protocol mavlink`)
// as a subprocess: engagement, setpoints, PX4 offboard, missions in AUTO, the EKF origin.

#include <signal.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/server/link/mavlink_source_fixture.hpp"

namespace agv {
namespace {

using namespace mavlink_source_test;

// ---- the emulator as a subprocess ---------------------------------------------------------

struct Emulator {
  pid_t pid = -1;
  std::filesystem::path report;
  Emulator(unsigned short port, const std::string& id, const std::string& autopilot,
           const std::string& origin = "") {
    report = std::filesystem::temp_directory_path() /
             ("agv_mav_emu_" + std::to_string(::getpid()) + "_" + id + ".json");
    std::filesystem::remove(report);
    const std::string gcs = "127.0.0.1:" + std::to_string(port);
    std::vector<std::string> args{
        AGV_BINARY, "vehicle", "--protocol",  "mavlink",       "--id",       id,
        "--gcs",    gcs,       "--autopilot", autopilot,       "--rate-hz",  "50",
        "--pose",   "1,2,0",   "--report",    report.string(), "--duration", "30"};
    if (!origin.empty()) {
      args.push_back("--origin");
      args.push_back(origin);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid = fork();
    if (pid == 0) {
      execv(AGV_BINARY, argv.data());
      _exit(127);
    }
  }
  int terminate() {
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  /// The report's entry of the (one) emulated vehicle, once terminate() has written it.
  nlohmann::json vehicle_report() const {
    std::ifstream in(report);
    return nlohmann::json::parse(in)["vehicles"][0];
  }
  ~Emulator() {
    if (pid > 0) terminate();
    std::filesystem::remove(report);
  }
};

/// The emulated agv7, once heard in HOLD, engaged and sent a relay mission of its own at 1 m/s.
void engage_agv7_and_send_mission(Fleet& fleet, std::vector<Vec2> waypoints) {
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7") == "HOLD disarmed"; }, 5000ms));
  fleet.engage("agv7");
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv7") == Engagement::engaged; }, 3000ms));
  MissionSpec m;
  m.leader = "agv7";
  m.waypoints = std::move(waypoints);
  m.speed_mps = 1.0;
  m.mode = RunMode::relay;
  fleet.send_mission("agv7", m);
}

/// Whether the pose of agv7 comes within `tolerance_m` of `target` within `limit`; a failure
/// shows the last pose.
::testing::AssertionResult agv7_comes_near(Fleet& fleet, Vec2 target, double tolerance_m,
                                           std::chrono::milliseconds limit) {
  const auto near = [&] {
    const auto p = fleet.pose("agv7");
    return p && std::hypot(p->pose.x - target.x, p->pose.y - target.y) < tolerance_m;
  };
  if (eventually(near, limit)) return ::testing::AssertionSuccess();
  const auto p = fleet.pose("agv7");
  if (!p) return ::testing::AssertionFailure() << "agv7 has no pose";
  return ::testing::AssertionFailure() << "agv7 at " << p->pose.x << ", " << p->pose.y;
}

TEST_F(SourceFixture, EmulatorEngagesMovesAsTheKinematicsSayAndStops3sAfterTheLastSetpoint) {
  fleet.register_vehicles({mav("agv7", 7)});
  start();
  Emulator emu(source->port(), "agv7", "ardupilot");
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv7").has_value(); }, 5000ms));
  auto p0 = *fleet.pose("agv7");
  EXPECT_NEAR(p0.pose.x, 1.0, 1e-5);
  EXPECT_NEAR(p0.pose.y, 2.0, 1e-5);
  ASSERT_TRUE(
      eventually([&] { return fleet.vehicles().front().detail == "HOLD disarmed"; }, 3000ms));
  fleet.engage("agv7");
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv7") == Engagement::engaged; }, 3000ms));
  ASSERT_TRUE(
      eventually([&] { return fleet.vehicles().front().detail == "GUIDED armed"; }, 3000ms));
  // 0.5 m/s straight east (θ = 0) for 1 s, at 10 Hz; ttl long so only the vehicle's own 3 s
  // timeout stops it. It moves from the first setpoint until 3 s after the last one:
  // x = 1 + 0.5 · ((t_last − t_first) + 3 s) ≈ 3.0 m, y and θ unchanged.
  const auto t_first = std::chrono::steady_clock::now();
  auto t_last = t_first;
  while (std::chrono::steady_clock::now() - t_first < 1000ms) {
    t_last = std::chrono::steady_clock::now();
    fleet.command("agv7", {0.5, 0.0, 10.0});
    std::this_thread::sleep_for(100ms);
  }
  const double commanded_s = std::chrono::duration<double>(t_last - t_first).count();
  std::this_thread::sleep_until(t_last + 2000ms);
  const double x_2s = fleet.pose("agv7")->pose.x;
  // 2 s after the last setpoint it is still moving: x ≈ 1 + 0.5 · (commanded_s + 2).
  EXPECT_GT(x_2s, 1.0 + 0.5 * (commanded_s + 1.5));
  std::this_thread::sleep_until(t_last + 3500ms);
  const double x_stop = fleet.pose("agv7")->pose.x;
  std::this_thread::sleep_for(500ms);
  const auto p = *fleet.pose("agv7");
  EXPECT_DOUBLE_EQ(p.pose.x, x_stop);  // stopped
  EXPECT_NEAR(p.pose.x, 1.0 + 0.5 * (commanded_s + 3.0), 0.1);
  EXPECT_NEAR(p.pose.y, 2.0, 1e-4);
  EXPECT_NEAR(p.pose.theta, 0.0, 1e-5);
  EXPECT_EQ(emu.terminate(), 0);
  std::ifstream in(emu.report);
  ASSERT_TRUE(in.good());
  const auto r = nlohmann::json::parse(in)["vehicles"][0];
  EXPECT_EQ(r["system_id"], 7);
  EXPECT_GE(r["commands_received"].get<int>(), 9);
  EXPECT_GE(r["command_long_received"]["176"].get<int>(), 1);
  EXPECT_GE(r["command_long_received"]["400"].get<int>(), 1);
  EXPECT_EQ(r["final_mode"], "GUIDED");
  EXPECT_EQ(r["armed"], true);
  EXPECT_NEAR(r["final_pose"]["x"].get<double>(), p.pose.x, 1e-4);
  const auto& h = r["mode_history"];
  ASSERT_GE(h.size(), 3u);
  EXPECT_EQ(h[0]["mode"], "HOLD");
  EXPECT_EQ(h[1]["mode"], "GUIDED");
  EXPECT_EQ(h[2]["armed"], true);
}

TEST_F(SourceFixture, Px4EmulatorEntersOffboardOnlyWithStreamingAndLeavesWhenItStops) {
  fleet.register_vehicles({mav("rover3", 3, Autopilot::px4)});
  MavlinkSourceOptions o;
  o.offboard_prestream_s = 1.2;
  start(o);
  Emulator emu(source->port(), "rover3", "px4");
  ASSERT_TRUE(eventually([&] { return fleet.pose("rover3").has_value(); }, 5000ms));
  ASSERT_TRUE(eventually([&] { return fleet.vehicles().front().detail == "AUTO.LOITER disarmed"; },
                         3000ms));
  fleet.engage("rover3");  // streams zero setpoints for 1.2 s, then OFFBOARD, then arm
  ASSERT_TRUE(
      eventually([&] { return fleet.engagement("rover3") == Engagement::engaged; }, 4000ms));
  ASSERT_TRUE(
      eventually([&] { return fleet.vehicles().front().detail == "OFFBOARD armed"; }, 3000ms));
  // Straight east (θ = 0): LOCAL_NED velocity east.
  for (int i = 0; i < 10; ++i) {
    fleet.command("rover3", {0.5, 0.0, 0.5});
    std::this_thread::sleep_for(100ms);
  }
  EXPECT_GT(fleet.pose("rover3")->pose.x, 1.3);
  source->stop();  // the stream stops: PX4 leaves OFFBOARD after its loss timeout
  source.reset();
  std::this_thread::sleep_for(1500ms);
  EXPECT_EQ(emu.terminate(), 0);
  const auto r = emu.vehicle_report();
  EXPECT_EQ(r["final_mode"], "HOLD");
  const auto& h = r["mode_history"];
  ASSERT_GE(h.size(), 4u);
  EXPECT_EQ(h[1]["mode"], "OFFBOARD");
  EXPECT_EQ(h[h.size() - 1]["mode"], "HOLD");
}

TEST_F(SourceFixture, EmulatorTakesTheUploadAndDrivesItInAuto) {
  fleet.register_vehicles({mav("agv7", 7)});
  start();
  Emulator emu(source->port(), "agv7", "ardupilot");  // starts at (1, 2), facing east
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv7").has_value(); }, 5000ms));
  // East 2 m, then north 2 m.
  ASSERT_NO_FATAL_FAILURE(engage_agv7_and_send_mission(fleet, {{3.0, 2.0}, {3.0, 4.0}}));
  ASSERT_TRUE(detail_comes_to_have(
      fleet, "agv7", "AUTO armed; mission uploaded (4 items), DO_SET_MODE(AUTO) accepted", 4000ms));
  // Pure pursuit at 1 m/s, slowing down within 1 m of the end: there within ~6 s. The emulator
  // stops within 0.3 m of the waypoint as it decoded it, which the 1e-7 deg items place up to
  // 5.6 mm from (3, 4): hence 0.306.
  ASSERT_TRUE(agv7_comes_near(fleet, {3.0, 4.0}, 0.306, 10000ms));
  std::this_thread::sleep_for(300ms);
  const auto p1 = *fleet.pose("agv7");
  std::this_thread::sleep_for(300ms);
  EXPECT_DOUBLE_EQ(fleet.pose("agv7")->pose.x, p1.pose.x);  // mission complete: stopped
  fleet.stop("agv7");                                       // HOLD
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7").find("HOLD armed") == 0; }, 3000ms))
      << detail_of(fleet, "agv7");
  EXPECT_EQ(emu.terminate(), 0);
  const auto r = emu.vehicle_report();
  EXPECT_EQ(r["missions_received"], 1);
  EXPECT_EQ(r["mission_requests_sent"], 4);
  EXPECT_TRUE(r["mission_nacks_sent"].empty());
  // The emulator's default EKF origin (SITL's CMAC), learned from its GPS_GLOBAL_ORIGIN at start:
  // no request was needed.
  const ml::GeoOrigin cmac{-353632610, 1491652300, 584000};
  EXPECT_EQ(r["origin"]["lat_e7"], cmac.lat_e7);
  EXPECT_EQ(r["origin"]["lon_e7"], cmac.lon_e7);
  EXPECT_EQ(r["origin"]["alt_mm"], cmac.alt_mm);
  EXPECT_EQ(r["origin_requests"], 0);
  const auto& mi = r["mission"];
  ASSERT_EQ(mi["items"].size(), 4U);
  const auto home =
      ml::enu_to_global_e7(cmac, 1.0, 2.0);  // home placeholder: where it stood, (1 E, 2 N)
  EXPECT_EQ(mi["items"][0]["frame"], 6);
  EXPECT_EQ(mi["items"][0]["x"], home->lat_e7);
  EXPECT_EQ(mi["items"][0]["y"], home->lon_e7);
  EXPECT_EQ(mi["speed_mps"], 1.0);
  // Back in ENU through the same formulas: within the 1e-7 deg quantisation (≤ 5.6 mm per axis).
  ASSERT_EQ(mi["waypoints"].size(), 2U);
  EXPECT_NEAR(mi["waypoints"][0]["x"].get<double>(), 3.0, 0.006);
  EXPECT_NEAR(mi["waypoints"][0]["y"].get<double>(), 2.0, 0.006);
  EXPECT_NEAR(mi["waypoints"][1]["x"].get<double>(), 3.0, 0.006);
  EXPECT_NEAR(mi["waypoints"][1]["y"].get<double>(), 4.0, 0.006);
  EXPECT_EQ(mi["reached"], nlohmann::json::array({2, 3}));
  EXPECT_EQ(mi["complete"], true);
  EXPECT_EQ(r["final_mode"], "HOLD");
}

TEST_F(SourceFixture, EmulatorRefusesTooLargeMissionsAndOutOfOrderItems) {
  // The station plays by the rules, so the emulator's refusals are checked with a fake GCS
  // socket: our own UDP socket speaking as 255/190 to an emulator started against it.
  int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  ASSERT_TRUE(bind_loopback(fd, a));
  Emulator emu(ntohs(a.sin_port), "agv5", "ardupilot");
  sockaddr_in from{};
  ml::Parser parser;
  std::uint8_t seq = 0;
  auto recv_until = [&](auto pred) -> std::optional<ml::Frame> {
    const auto end = std::chrono::steady_clock::now() + 3000ms;
    while (std::chrono::steady_clock::now() < end) {
      pollfd pf{fd, POLLIN, 0};
      if (::poll(&pf, 1, 100) <= 0) continue;
      std::array<std::uint8_t, 2048> b{};
      socklen_t fl = sizeof from;
      const auto n = ::recvfrom(fd, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
      if (n <= 0) continue;
      for (const auto& f : parser.parse_datagram(
               std::span<const std::uint8_t>(b.data(), static_cast<std::size_t>(n))))
        if (pred(f)) return f;
    }
    return std::nullopt;
  };
  auto send = [&](const ml::Message& m) {
    const auto f = ml::encode(m, 255, 190, seq++);
    ::sendto(fd, f.data(), f.size(), 0, reinterpret_cast<const sockaddr*>(&from), sizeof from);
  };
  auto ack = [&] {
    auto f = recv_until(
        [](const ml::Frame& fr) { return std::holds_alternative<ml::MissionAck>(fr.message); });
    return f ? std::optional<ml::MissionAck>(std::get<ml::MissionAck>(f->message)) : std::nullopt;
  };
  auto req = [&] {
    auto f = recv_until([](const ml::Frame& fr) {
      return std::holds_alternative<ml::MissionRequestInt>(fr.message);
    });
    return f ? std::optional<ml::MissionRequestInt>(std::get<ml::MissionRequestInt>(f->message))
             : std::nullopt;
  };
  ASSERT_TRUE(recv_until(
      [](const ml::Frame& fr) { return std::holds_alternative<ml::Heartbeat>(fr.message); }));
  send(ml::MissionCount{1001, 5, 1, 0, 0});
  auto a1 = ack();
  ASSERT_TRUE(a1);
  EXPECT_EQ(a1->type, ml::mission_result::kNoSpace);
  EXPECT_EQ(a1->target_system, 255);
  send(ml::MissionCount{2, 5, 1, 0, 0});
  auto r0 = req();
  ASSERT_TRUE(r0);
  EXPECT_EQ(r0->seq, 0);
  ml::MissionItemInt it;
  it.target_system = 5;
  it.command = 16;
  it.frame = 1;
  it.seq = 1;  // out of order
  send(it);
  auto a2 = ack();
  ASSERT_TRUE(a2);
  EXPECT_EQ(a2->type, ml::mission_result::kInvalidSequence);
  auto r0b = req();  // the transfer goes on: item 0 requested again on the timeout
  ASSERT_TRUE(r0b);
  EXPECT_EQ(r0b->seq, 0);
  it.seq = 0;
  it.frame = 1;  // LOCAL_NED: refused, as ArduPilot Rover and PX4 do
  send(it);
  auto a3 = ack();
  ASSERT_TRUE(a3);
  EXPECT_EQ(a3->type, ml::mission_result::kUnsupportedFrame);
  // A global upload of two items is taken.
  send(ml::MissionCount{2, 5, 1, 0, 0});
  ASSERT_TRUE(req());
  it.frame = 6;
  it.x = -353632610;
  it.y = 1491652300;
  send(it);
  auto r1 = req();
  ASSERT_TRUE(r1);
  EXPECT_EQ(r1->seq, 1);
  it.seq = 1;
  it.x += 898;  // 10 m north
  send(it);
  auto a4 = ack();
  ASSERT_TRUE(a4);
  EXPECT_EQ(a4->type, ml::mission_result::kAccepted);
  EXPECT_EQ(emu.terminate(), 0);
  ::close(fd);
  const auto r = emu.vehicle_report();
  EXPECT_EQ(r["missions_received"], 1);
  ASSERT_EQ(r["mission"]["waypoints"].size(), 1U);  // item 0 is ArduPilot's home
  EXPECT_NEAR(r["mission"]["waypoints"][0]["y"].get<double>(), 898 * ml::kLocationScalingFactor,
              1e-9);
  EXPECT_EQ(r["mission_nacks_sent"]["MAV_MISSION_NO_SPACE"], 1);
  EXPECT_EQ(r["mission_nacks_sent"]["MAV_MISSION_INVALID_SEQUENCE"], 1);
  EXPECT_EQ(r["mission_nacks_sent"]["MAV_MISSION_UNSUPPORTED_FRAME"], 1);
}

TEST_F(SourceFixture, EmulatorWithoutOriginTakesTheConfiguredOneAndDrivesTheGlobalMission) {
  // Indoors without GPS: the emulator has no EKF origin (--origin none); the scenario configures
  // one; the station sets it, the emulator takes it and echoes it, and the upload goes global.
  ExternalVehicle spec = mav("agv7", 7);
  spec.link.gps_origin = GpsOrigin{52.5162746, 13.3777041, 34.0};
  fleet.register_vehicles({spec});
  start();
  Emulator emu(source->port(), "agv7", "ardupilot", "none");
  ASSERT_NO_FATAL_FAILURE(engage_agv7_and_send_mission(fleet, {{3.0, 2.0}}));
  ASSERT_TRUE(detail_comes_to_have(
      fleet, "agv7", "mission uploaded (3 items), DO_SET_MODE(AUTO) accepted", 4000ms));
  ASSERT_TRUE(agv7_comes_near(fleet, {3.0, 2.0}, 0.3, 8000ms));
  EXPECT_EQ(emu.terminate(), 0);
  const auto r = emu.vehicle_report();
  EXPECT_EQ(r["origin"]["lat_e7"], 525162746);
  EXPECT_EQ(r["origin"]["lon_e7"], 133777041);
  EXPECT_EQ(r["origin"]["alt_mm"], 34000);
  EXPECT_EQ(r["origin_sets_taken"], 1);
  EXPECT_GE(r["origin_requests"].get<int>(), 1);
  EXPECT_NEAR(r["mission"]["waypoints"][0]["x"].get<double>(), 3.0, 0.006);
  EXPECT_NEAR(r["mission"]["waypoints"][0]["y"].get<double>(), 2.0, 0.006);
}

TEST_F(SourceFixture, EmulatorWithoutOriginAndNoneConfiguredFailsTheUploadNamed) {
  fleet.register_vehicles({mav("agv7", 7)});
  start(command_timing(0.2, 1));
  Emulator emu(source->port(), "agv7", "ardupilot", "none");
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7") == "HOLD disarmed"; }, 5000ms));
  fleet.send_mission("agv7", route_mission_for("agv7"));
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv7", "failed", 3000ms));
  EXPECT_TRUE(detail_has(fleet, "agv7",
                         "mission upload failed: no EKF origin: no GPS_GLOBAL_ORIGIN after 2 "
                         "MAV_CMD_REQUEST_MESSAGE attempts; MAV_CMD_REQUEST_MESSAGE answered "
                         "MAV_RESULT_FAILED (4)"));
  EXPECT_EQ(emu.terminate(), 0);
  const auto r = emu.vehicle_report();
  EXPECT_EQ(r["origin"], nullptr);
  EXPECT_EQ(r["origin_requests"], 2);
  EXPECT_EQ(r["missions_received"], 0);  // nothing went up in a local frame either
}

}  // namespace
}  // namespace agv

namespace agv {
namespace {

using namespace mavlink_source_test;

TEST_F(SourceFixture, EmulatorTakesTheFenceBesideTheMission) {
  fleet.register_vehicles({mav("agv7", 7)});
  start();
  Emulator emu(source->port(), "agv7", "ardupilot");  // starts at (1, 2)
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv7").has_value(); }, 5000ms));
  Zone bay;  // keep-out: a fence polygon of 3 vertices
  bay.name = "bay";
  bay.shape = ZonePolygon{{{5, 5}, {7, 5}, {6, 7}}};
  Zone pit;  // keep-out: a fence circle
  pit.name = "pit";
  pit.shape = ZoneCircle{{-3, 1}, 0.75};
  Zone aisle = bay;  // slow: no fence
  aisle.name = "aisle";
  aisle.kind = ZoneKind::slow;
  // The mission's upload and the fence's run side by side (mission_type 0 and 1).
  ASSERT_NO_FATAL_FAILURE(engage_agv7_and_send_mission(fleet, {{3.0, 2.0}}));
  ASSERT_TRUE(fleet.send_fence("agv7", {bay, aisle, pit}));
  ASSERT_TRUE(eventually([&] { return fleet.fence("agv7").state == FenceState::uploaded; }, 4000ms))
      << fleet.fence("agv7").detail;
  EXPECT_EQ(fleet.fence("agv7").detail, "fence uploaded (4 items)");
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv7", "fence uploaded (4 items)", 2000ms));
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv7", "mission uploaded (3 items)", 2000ms));
  EXPECT_EQ(emu.terminate(), 0);
  const auto r = emu.vehicle_report();
  EXPECT_EQ(r["fences_received"], 1);
  EXPECT_EQ(r["missions_received"], 1);
  EXPECT_TRUE(r["mission_nacks_sent"].empty());
  const auto& f = r["fence"];
  ASSERT_EQ(f["items"].size(), 4U);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(f["items"][i]["command"], 5002);
    EXPECT_EQ(f["items"][i]["param1"], 3.0);
  }
  EXPECT_EQ(f["items"][3]["command"], 5004);
  EXPECT_EQ(f["items"][3]["param1"], 0.75);
  for (const auto& it : f["items"]) {
    EXPECT_EQ(it["frame"], 0);
    EXPECT_EQ(it["mission_type"], 1);
  }
  const std::vector<Vec2> at{{5, 5}, {7, 5}, {6, 7}, {-3, 1}};
  ASSERT_EQ(f["points"].size(), 4U);
  for (std::size_t i = 0; i < at.size(); ++i) {
    EXPECT_NEAR(f["points"][i]["x"].get<double>(), at[i].x, 0.006);
    EXPECT_NEAR(f["points"][i]["y"].get<double>(), at[i].y, 0.006);
  }
  EXPECT_EQ(r["mission"]["items"].size(), 3U);  // the mission was not disturbed
}

}  // namespace
}  // namespace agv
