// JsonSource over loopback with plain test sockets, and the json emulator as a subprocess against
// a JsonSource + Fleet in the test. Every wait is bounded.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "control/kinematics.hpp"
#include "server/link/json/json_source.hpp"
#include "server/link/json/json_udp.hpp"

namespace agv {
namespace {

using namespace std::chrono_literals;
namespace ju = json_udp;

/// A UDP socket on 127.0.0.1:0 that plays a vehicle or a bridge.
class TestSocket {
 public:
  TestSocket() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~TestSocket() { ::close(fd_); }
  unsigned short port() const { return port_; }
  std::string endpoint() const { return "127.0.0.1:" + std::to_string(port_); }
  void send(unsigned short to, const std::string& text) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(to);
    ::sendto(fd_, text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  /// Next datagram within `timeout`, or nullopt.
  std::optional<std::string> receive(std::chrono::milliseconds timeout = 2000ms) const {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return std::nullopt;
    char buf[2048];
    const auto n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0) return std::nullopt;
    return std::string(buf, static_cast<std::size_t>(n));
  }

 private:
  int fd_ = -1;
  unsigned short port_ = 0;
};

bool eventually(const std::function<bool()>& cond, std::chrono::milliseconds limit = 3000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return cond();
}

ExternalVehicle json_vehicle(const std::string& id, const std::string& body = "") {
  ExternalVehicle v;
  v.spec.id = id;
  v.spec.source = VehicleSource::json;
  v.link.body = body;
  return v;
}

/// A packet from a test sender with its own session and counter.
struct TestSender {
  std::uint64_t session = 4242;
  std::uint64_t seq = 0;
  std::string packet(const ju::Payload& p) { return ju::encode({1, 0, session, seq++, {1, 0}}, p); }
};

ju::Packet parse_ok(const std::optional<std::string>& text) {
  EXPECT_TRUE(text.has_value()) << "no datagram";
  if (!text) return {};
  const auto r = ju::parse(*text);
  EXPECT_TRUE(r.ok()) << r.error << "\n" << *text;
  return r.ok() ? *r.packet : ju::Packet{};
}

struct SourceEnv {
  Fleet fleet;
  std::unique_ptr<JsonSource> source;
  explicit SourceEnv(std::vector<ExternalVehicle> vehicles, JsonSourceOptions opt = {}) {
    fleet.register_vehicles(vehicles);
    opt.bind = "127.0.0.1:0";
    std::string err;
    source = JsonSource::start(opt, fleet, &err);
    EXPECT_TRUE(source) << err;
  }
  unsigned short port() const { return source->port(); }
};

TEST(JsonSource, BindFailureIsReported) {
  Fleet fleet;
  std::string err;
  JsonSourceOptions opt;
  opt.bind = "127.0.0.1";
  EXPECT_FALSE(JsonSource::start(opt, fleet, &err));
  EXPECT_EQ(err, "bad JSON UDP address '127.0.0.1' (HOST:PORT)");
  TestSocket taken;
  opt.bind = taken.endpoint();
  EXPECT_FALSE(JsonSource::start(opt, fleet, &err));
  EXPECT_EQ(err.rfind("cannot bind " + taken.endpoint() + ": ", 0), 0u) << err;
}

TEST(JsonSource, PoseReachesTheFleetExactly) {
  SourceEnv env({json_vehicle("agv1", "robot-a")});
  TestSocket robot;
  TestSender tx;
  ju::BodyState b;
  b.name = "robot-a";
  b.position = {1.25, -3.5, 0.0};
  b.orientation = {0.0, 0.0, std::sqrt(0.5), std::sqrt(0.5)};  // 90°: facing north
  b.velocity = Twist{0.5, 0.25};
  robot.send(env.port(), tx.packet(ju::PosePacket{ju::Origin::self, {b}}));
  ASSERT_EQ(env.fleet.wait_for_pose(0, Fleet::Clock::now() + 3s), 1u);
  const auto p = env.fleet.pose("agv1");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->pose.x, 1.25);
  EXPECT_EQ(p->pose.y, -3.5);
  EXPECT_NEAR(p->pose.theta, kPi / 2.0, 1e-9);  // quaternion rounded to 1e-9 by the encoder
  EXPECT_TRUE(p->has_velocity);
  EXPECT_EQ(p->velocity, (Twist{0.5, 0.25}));
  EXPECT_EQ(env.fleet.endpoint("agv1"), robot.endpoint());  // its own pose: commands go here
  EXPECT_EQ(env.source->stats().poses, 1u);
}

TEST(JsonSource, UnregisteredBodyIsListedAndNeverCommanded) {
  SourceEnv env({json_vehicle("agv1")});
  TestSocket ghost;
  TestSender tx;
  ghost.send(env.port(), tx.packet(ju::PosePacket{ju::Origin::self,
                                                  {ju::BodyState::from_pose("ghost", {1, 2, 0})}}));
  ghost.send(env.port(), tx.packet(ju::HeartbeatPacket{"ghost", ""}));
  ASSERT_TRUE(eventually([&] { return env.source->stats().unregistered == 2; }));
  const auto u = env.fleet.unregistered();
  ASSERT_EQ(u.size(), 1u);
  EXPECT_EQ(u[0].key.body, "ghost");
  EXPECT_EQ(u[0].endpoint, ghost.endpoint());
  EXPECT_EQ(u[0].datagrams, 2u);
  EXPECT_FALSE(env.fleet.command("ghost", {}));
  EXPECT_FALSE(env.fleet.pose("agv1"));
  EXPECT_EQ(env.fleet.pose_updates(), 0u);
  EXPECT_FALSE(ghost.receive(200ms));  // nothing was sent to it
}

TEST(JsonSource, MalformedDatagramsAreCounted) {
  SourceEnv env({json_vehicle("agv1")});
  TestSocket bad;
  TestSender tx;
  bad.send(env.port(), "not json");
  bad.send(env.port(), R"({"proto":"agv-udp","ver":"2.0","type":"heartbeat"})");
  bad.send(env.port(), tx.packet(ju::CmdVelPacket{"agv1", 1, 0, 0.5}));  // station → vehicle only
  bad.send(env.port(), std::string(1500, '{'));
  ASSERT_TRUE(eventually([&] { return env.source->stats().malformed == 4; }));
  const auto c = env.fleet.counters();
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].endpoint, bad.endpoint());
  EXPECT_EQ(c[0].malformed, 4u);
  EXPECT_EQ(c[0].datagrams, 0u);
  EXPECT_EQ(c[0].last_error, "datagram of 1500 bytes (max 1200)");
  EXPECT_EQ(env.fleet.pose_updates(), 0u);
}

TEST(JsonSource, RateLimitIsPerEndpointAndCounted) {
  JsonSourceOptions opt;
  opt.rate_limit_hz = 1.0;  // refills 1 token/s: 10 datagrams within < 1 s admit exactly the burst
  opt.rate_burst = 3.0;
  SourceEnv env({json_vehicle("agv1")}, opt);
  TestSocket flood, other;
  TestSender tx;
  for (int i = 0; i < 10; ++i) flood.send(env.port(), tx.packet(ju::HeartbeatPacket{"agv1", ""}));
  other.send(env.port(), TestSender{}.packet(ju::HeartbeatPacket{"agv1", ""}));
  ASSERT_TRUE(eventually([&] { return env.source->stats().datagrams == 11; }));
  EXPECT_EQ(env.source->stats().rate_limited, 7u);
  for (const auto& c : env.fleet.counters()) {
    if (c.endpoint == flood.endpoint()) {
      EXPECT_EQ(c.datagrams, 3u);
      EXPECT_EQ(c.rate_limited, 7u);
    } else {
      EXPECT_EQ(c.endpoint, other.endpoint());
      EXPECT_EQ(c.datagrams, 1u);  // another endpoint has its own bucket
      EXPECT_EQ(c.rate_limited, 0u);
    }
  }
}

TEST(JsonSource, DuplicateAndReorderedPosesAreDropped) {
  SourceEnv env({json_vehicle("agv1")});
  TestSocket robot;
  auto pose_at = [](double x, std::uint64_t seq) {
    return ju::encode(
        {1, 0, 77, seq, {0, 0}},
        ju::PosePacket{ju::Origin::self, {ju::BodyState::from_pose("agv1", {x, 0, 0})}});
  };
  robot.send(env.port(), pose_at(1.0, 5));
  robot.send(env.port(), pose_at(2.0, 5));  // duplicate seq
  robot.send(env.port(), pose_at(3.0, 4));  // older
  robot.send(env.port(), pose_at(4.0, 8));  // 6, 7 lost
  ASSERT_TRUE(eventually([&] { return env.fleet.pose_updates() == 2; }));
  ASSERT_TRUE(eventually([&] { return env.source->stats().datagrams == 4; }));
  const auto s = env.source->stats();
  EXPECT_EQ(s.duplicates, 1u);
  EXPECT_EQ(s.reordered, 1u);
  EXPECT_EQ(s.lost, 2u);
  EXPECT_EQ(env.fleet.pose("agv1")->pose.x, 4.0);
  // The robot restarts: new session, seq from 0 — accepted at once.
  robot.send(env.port(),
             ju::encode({1, 0, 78, 0, {0, 0}},
                        ju::PosePacket{ju::Origin::self,
                                       {ju::BodyState::from_pose("agv1", {5.0, 0, 0})}}));
  ASSERT_TRUE(eventually([&] { return env.fleet.pose_updates() == 3; }));
  EXPECT_EQ(env.fleet.pose("agv1")->pose.x, 5.0);
  EXPECT_EQ(env.source->stats().restarts, 1u);
}

TEST(JsonSource, CommandsGoToTheHeartbeatEndpointNotTheBridge) {
  SourceEnv env({json_vehicle("agv1", "robot-a")});
  TestSocket robot, bridge;
  TestSender rtx, btx;
  bridge.send(env.port(),
              btx.packet(ju::PosePacket{ju::Origin::mocap,
                                        {ju::BodyState::from_pose("robot-a", {1, 1, 0})}}));
  ASSERT_EQ(env.fleet.wait_for_pose(0, Fleet::Clock::now() + 3s), 1u);
  EXPECT_TRUE(env.fleet.command("agv1", {0.5, 0.1, 0.3}));  // no endpoint yet: nothing sent
  ASSERT_TRUE(eventually([&] { return env.source->stats().no_endpoint == 1; }));
  EXPECT_FALSE(bridge.receive(100ms));

  robot.send(env.port(), rtx.packet(ju::HeartbeatPacket{"robot-a", "ready"}));
  ASSERT_TRUE(eventually([&] { return env.fleet.endpoint("agv1") == robot.endpoint(); }));
  // Another mocap frame keeps the endpoint the robot's.
  bridge.send(env.port(),
              btx.packet(ju::PosePacket{ju::Origin::mocap,
                                        {ju::BodyState::from_pose("robot-a", {2, 1, 0})}}));
  ASSERT_EQ(env.fleet.wait_for_pose(1, Fleet::Clock::now() + 3s), 2u);
  EXPECT_EQ(env.fleet.endpoint("agv1"), robot.endpoint());

  EXPECT_TRUE(env.fleet.command("agv1", {0.5, -0.25, 0.3}));
  const ju::Packet c = parse_ok(robot.receive());
  EXPECT_EQ(std::get<ju::CmdVelPacket>(c.payload),
            (ju::CmdVelPacket{"robot-a", 0.5, -0.25, 0.3}));  // body name
  EXPECT_EQ(c.envelope.seq, 0u);  // the first datagram to this destination
  EXPECT_TRUE(env.fleet.stop("agv1"));
  const ju::Packet s = parse_ok(robot.receive());
  EXPECT_EQ(std::get<ju::CmdVelPacket>(s.payload), (ju::CmdVelPacket{"robot-a", 0.0, 0.0, 0.5}));
  EXPECT_EQ(s.envelope.seq, 1u);
  EXPECT_EQ(s.envelope.session, c.envelope.session);
  EXPECT_FALSE(bridge.receive(100ms));

  EXPECT_TRUE(env.fleet.engage("agv1"));
  EXPECT_EQ(env.fleet.engagement("agv1"), Engagement::engaged);
}

TEST(JsonSource, RelayForwardsStateAlongEdgesOnly) {
  SourceEnv env({json_vehicle("agv1"), json_vehicle("agv2"), json_vehicle("agv3")});
  env.fleet.set_relay_edges({{"agv2", "agv1"}});  // agv2 hears agv1; agv3 hears nobody
  TestSocket leader, f2, f3;
  TestSender ltx, tx2, tx3;
  f2.send(env.port(), tx2.packet(ju::HeartbeatPacket{"agv2", ""}));
  f3.send(env.port(), tx3.packet(ju::HeartbeatPacket{"agv3", ""}));
  ASSERT_TRUE(eventually(
      [&] { return !env.fleet.endpoint("agv2").empty() && !env.fleet.endpoint("agv3").empty(); }));
  leader.send(env.port(),
              ltx.packet(ju::PosePacket{
                  ju::Origin::self,
                  {ju::BodyState::from_pose("agv1", {3.5, -1.25, 0.0}, Twist{0.5, 0.0})}}));
  const ju::Packet p = parse_ok(f2.receive());
  const auto& st = std::get<ju::StatePacket>(p.payload);
  EXPECT_EQ(st.vehicle, "agv2");
  EXPECT_EQ(st.body.name, "agv1");
  EXPECT_EQ(st.body.position, (ju::Vec3{3.5, -1.25, 0.0}));
  EXPECT_EQ(st.body.velocity, (Twist{0.5, 0.0}));
  EXPECT_FALSE(f3.receive(200ms));
  EXPECT_FALSE(leader.receive(50ms));
}

TEST(JsonSource, MissionPacketsForLeaderAndFollowers) {
  SourceEnv env({json_vehicle("agv1"), json_vehicle("agv2", "robot-b"), json_vehicle("agv3")});
  TestSocket s1, s2;
  TestSender tx1, tx2;
  s1.send(env.port(), tx1.packet(ju::HeartbeatPacket{"agv1", ""}));
  s2.send(env.port(), tx2.packet(ju::HeartbeatPacket{"robot-b", ""}));
  ASSERT_TRUE(eventually(
      [&] { return !env.fleet.endpoint("agv1").empty() && !env.fleet.endpoint("agv2").empty(); }));
  MissionSpec m;
  m.leader = "agv1";
  m.followers = {"agv2", "agv3"};
  m.formation.spacing_m = 1.5;  // triangle
  m.waypoints = {{4, 0}, {12, 2}};
  m.speed_mps = 0.6;
  m.mode = RunMode::relay;
  EXPECT_TRUE(env.fleet.send_mission("agv1", m));
  EXPECT_TRUE(env.fleet.send_mission("agv2", m));
  const auto lead = std::get<ju::MissionPacket>(parse_ok(s1.receive()).payload);
  EXPECT_EQ(lead.role, ju::Role::leader);
  EXPECT_EQ(lead.waypoints, m.waypoints);
  EXPECT_EQ(lead.speed_mps, 0.6);
  EXPECT_TRUE(lead.neighbours.empty());
  const auto fol = std::get<ju::MissionPacket>(parse_ok(s2.receive()).payload);
  EXPECT_EQ(fol.vehicle, "robot-b");
  EXPECT_EQ(fol.role, ju::Role::follower);
  EXPECT_EQ(fol.leader, "agv1");
  ASSERT_TRUE(fol.slot);
  // Triangle, first follower: (-d·√3/2, +d/2) with d = 1.5 (control/formation.hpp), 1e-6 rounded.
  EXPECT_NEAR(fol.slot->x, -1.5 * std::sqrt(3.0) / 2.0, 1e-6);
  EXPECT_EQ(fol.slot->y, 0.75);
  EXPECT_EQ(fol.neighbours, (std::vector<std::string>{"agv1"}));  // star: the leader
}

/// `agv-station vehicle ...` as a subprocess; SIGKILLed if the test ends early.
struct Emulator {
  pid_t pid = -1;
  std::filesystem::path report;
  explicit Emulator(std::vector<std::string> args) {
    std::random_device rd;
    report = std::filesystem::temp_directory_path() /
             ("agv-json-emu-" + std::to_string(::getpid()) + "-" + std::to_string(rd()) + ".json");
    args.insert(args.begin(), {AGV_BINARY, "vehicle", "--protocol", "json"});
    args.insert(args.end(), {"--report", report.string()});
    pid = fork();
    if (pid == 0) {
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(AGV_BINARY, argv.data());
      _exit(127);
    }
  }
  /// SIGTERM, then the exit code (-1: did not exit within 3 s) and the report.
  int terminate(nlohmann::json* out) {
    if (kill(pid, SIGTERM) != 0) return -1;
    int status = 0;
    if (!eventually([&] { return waitpid(pid, &status, WNOHANG) == pid; }, 3000ms)) return -1;
    pid = -1;
    std::ifstream in(report);
    *out = nlohmann::json::parse(in, nullptr, false);
    std::filesystem::remove(report);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  ~Emulator() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    std::filesystem::remove(report);
  }
};

// --mocap: one bridge socket streams both bodies; each vehicle's heartbeats teach the station its
// own endpoint, so a command reaches only its vehicle; relay states reach the follower.
TEST(JsonEmulator, MocapBridgeAndPerVehicleSockets) {
  SourceEnv env({json_vehicle("agv1"), json_vehicle("agv2")});
  env.fleet.set_relay_edges({{"agv2", "agv1"}});
  const std::string gcs = "127.0.0.1:" + std::to_string(env.port());
  Emulator emu({"--mocap", "--id", "agv1", "--id", "agv2", "--pose", "1,2,0", "--pose",
                "-1,0.5,1.5", "--gcs", gcs, "--rate-hz", "50", "--duration", "8"});
  ASSERT_GT(emu.pid, 0);
  ASSERT_TRUE(eventually([&] { return env.fleet.pose("agv1") && env.fleet.pose("agv2"); }, 5000ms));
  EXPECT_EQ(env.fleet.pose("agv1")->pose, (Pose2{1, 2, 0}));
  EXPECT_EQ(env.fleet.pose("agv2")->pose.x, -1.0);
  EXPECT_EQ(env.fleet.pose("agv2")->pose.y, 0.5);
  EXPECT_NEAR(env.fleet.pose("agv2")->pose.theta, 1.5, 1e-8);
  ASSERT_TRUE(eventually([&] {
    const auto e1 = env.fleet.endpoint("agv1"), e2 = env.fleet.endpoint("agv2");
    return env.source->stats().no_endpoint == 0 && !e1.empty() && !e2.empty() && e1 != e2;
  }));
  // Both bodies arrive in one packet from a third endpoint (the bridge).
  std::set<std::string> endpoints;
  for (const auto& c : env.fleet.counters()) endpoints.insert(c.endpoint);
  EXPECT_EQ(endpoints.size(), 3u);
  // Heartbeats at 1 Hz: wait for the first so the endpoint is the vehicle's, then drive agv2.
  for (int i = 0; i < 10; ++i) {
    env.fleet.command("agv2", {0.5, 0.0, 0.3});
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(eventually([&] {
    return env.fleet.pose("agv2")->velocity.v_mps == 0.0 && env.fleet.pose("agv2")->pose.x != -1.0;
  }));
  nlohmann::json r;
  ASSERT_EQ(emu.terminate(&r), 0);
  ASSERT_FALSE(r.is_discarded());
  EXPECT_EQ(r["mocap"], true);
  const auto& v1 = r["vehicles"][0];
  const auto& v2 = r["vehicles"][1];
  EXPECT_EQ(v1["commands_received"], 0);
  EXPECT_EQ(v1["final_pose"]["x"], 1.0);  // never commanded: did not move
  EXPECT_EQ(v2["commands_received"], 10);
  // Straight along θ = 1.5 rad: the displacement keeps that direction.
  const double dx = v2["final_pose"]["x"].get<double>() + 1.0,
               dy = v2["final_pose"]["y"].get<double>() - 0.5;
  EXPECT_GT(std::hypot(dx, dy), 0.1);
  EXPECT_NEAR(std::atan2(dy, dx), 1.5, 1e-9);
  EXPECT_GT(v2["states_received"]["agv1"].get<int>(), 10);  // relay: agv1's poses forwarded to agv2
  EXPECT_TRUE(v1["states_received"].empty());
}

// The emulator as a subprocess (the binary), driven by this test's JsonSource + Fleet: a
// saturated velocity command makes it drive the arc the kinematics say.
TEST(JsonEmulator, DrivesTheCommandedArcAndObeysTtl) {
  SourceEnv env({json_vehicle("agv1")});
  std::random_device rd;
  const auto report =
      std::filesystem::temp_directory_path() /
      ("agv-json-emu-" + std::to_string(::getpid()) + "-" + std::to_string(rd()) + ".json");
  const std::string gcs = "127.0.0.1:" + std::to_string(env.port());
  const pid_t pid = fork();
  if (pid == 0) {
    execl(AGV_BINARY, AGV_BINARY, "vehicle", "--protocol", "json", "--id", "agv1", "--gcs",
          gcs.c_str(), "--rate-hz", "50", "--duration", "8", "--report", report.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(pid, 0);
  struct Reaper {
    pid_t pid;
    ~Reaper() {
      if (pid > 0) {
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
    }
  } reaper{pid};
  ASSERT_TRUE(eventually(
      [&] { return !env.fleet.endpoint("agv1").empty() && env.fleet.pose("agv1"); }, 5000ms));
  const Pose2 start = env.fleet.pose("agv1")->pose;
  EXPECT_EQ(start, (Pose2{0, 0, 0}));

  // (3, 3) exceeds v_max = 1 m/s and the wheel limit: saturate() scales both by one factor, so
  // the arc radius stays v/ω = 1 m. 20 commands at 20 Hz, ttl 0.3 s each.
  const Twist sat = saturate({3.0, 3.0}, DriveParams{});
  ASSERT_LT(sat.v_mps, 1.0);
  ASSERT_NEAR(sat.v_mps / sat.omega_radps, 1.0, 1e-12);
  const int sent = 20;
  for (int i = 0; i < sent; ++i) {
    env.fleet.command("agv1", {3.0, 3.0, 0.3});
    std::this_thread::sleep_for(50ms);
  }
  // While moving it reports the saturated twist it drives.
  const auto moving = env.fleet.pose("agv1");
  ASSERT_TRUE(moving && moving->has_velocity);
  EXPECT_NEAR(moving->velocity.v_mps, sat.v_mps, 1e-6);
  EXPECT_NEAR(moving->velocity.omega_radps, sat.omega_radps, 1e-6);
  // ttl: it stops by itself 0.3 s after the last command.
  ASSERT_TRUE(eventually(
      [&] {
        auto p = env.fleet.pose("agv1");
        return p && p->velocity.v_mps == 0.0;
      },
      2000ms));
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_TRUE(eventually([&] { return waitpid(pid, &status, WNOHANG) == pid; }, 3000ms));
  reaper.pid = -1;
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);

  std::ifstream in(report);
  const auto r = nlohmann::json::parse(in, nullptr, false);
  std::filesystem::remove(report);
  ASSERT_FALSE(r.is_discarded());
  const auto& v = r["vehicles"][0];
  EXPECT_EQ(v["id"], "agv1");
  EXPECT_EQ(v["commands_received"], sent);  // loopback: none lost
  EXPECT_EQ(v["ttl_expiries"], 1);
  EXPECT_EQ(v["sequence"]["lost"], 0);
  const double x = v["final_pose"]["x"], y = v["final_pose"]["y"], th = v["final_pose"]["theta"];
  // Eq. (2) from (0, 0, 0) along an arc of radius R = 1: (R sin θ, R (1 − cos θ)).
  EXPECT_NEAR(x, std::sin(th), 1e-9);
  EXPECT_NEAR(y, 1.0 - std::cos(th), 1e-9);
  // It drove about 1 s + ttl at ω ≈ 0.87 rad/s: θ in a window that allows scheduling slack.
  EXPECT_GT(th, 0.7 * sat.omega_radps);
  EXPECT_LT(th, 1.8 * sat.omega_radps);
  // The last pose the station heard is where it stopped (encoder rounding 1e-6 m, 1e-9 quaternion).
  const auto last = env.fleet.pose("agv1");
  EXPECT_NEAR(last->pose.x, x, 2e-6);
  EXPECT_NEAR(last->pose.y, y, 2e-6);
  EXPECT_NEAR(last->pose.theta, th, 1e-8);
}

}  // namespace
}  // namespace agv
