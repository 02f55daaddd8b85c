// MavlinkSource over loopback: an in-test UDP socket plays the vehicle (endpoint learning,
// heartbeats, pose conversion with every sign, unregistered senders, garbage, the engage
// sequence with its ACKs, setpoint bytes, relay forwarding); then the mavlink emulator
// (`agv-station vehicle`) as a subprocess against MavlinkSource + Fleet.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "server/link/fleet.hpp"
#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/mavlink_source.hpp"

namespace agv {
namespace {

namespace ml = mavlink;
using namespace std::chrono_literals;
constexpr double kPi = std::numbers::pi;

/// A vehicle's UDP socket on 127.0.0.1:0, sending to the source.
struct FakeVehicle {
  int fd = -1;
  unsigned short port = 0;
  sockaddr_in to{};
  std::uint8_t sysid;
  std::uint8_t seq = 0;
  ml::Parser parser;

  FakeVehicle(unsigned short source_port, std::uint8_t sys) : sysid(sys) {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    to = a;
    to.sin_port = htons(source_port);
  }
  ~FakeVehicle() { ::close(fd); }
  std::string endpoint() const { return "127.0.0.1:" + std::to_string(port); }

  void send_raw(const std::vector<std::uint8_t>& b) {
    ::sendto(fd, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  }
  void send(std::initializer_list<ml::Message> msgs, int as_sysid = -1) {
    std::vector<std::uint8_t> dg;
    for (const auto& m : msgs) {
      auto f = ml::encode(m, as_sysid < 0 ? sysid : static_cast<std::uint8_t>(as_sysid), 1, seq++);
      dg.insert(dg.end(), f.begin(), f.end());
    }
    send_raw(dg);
  }
  void heartbeat(std::uint8_t autopilot = 3, std::uint32_t custom = 4, std::uint8_t base = 1) {
    ml::Heartbeat hb;
    hb.type = 10;
    hb.autopilot = autopilot;
    hb.custom_mode = custom;
    hb.base_mode = base;
    send({hb});
  }
  /// Raw datagrams received within `limit`.
  std::vector<std::vector<std::uint8_t>> recv_raw(std::chrono::milliseconds limit, std::size_t max_n = 1000) {
    std::vector<std::vector<std::uint8_t>> out;
    const auto end = std::chrono::steady_clock::now() + limit;
    while (out.size() < max_n) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
      std::vector<std::uint8_t> b(2048);
      const auto n = ::recv(fd, b.data(), b.size(), 0);
      if (n <= 0) break;
      b.resize(static_cast<std::size_t>(n));
      out.push_back(std::move(b));
    }
    return out;
  }
  /// The first received frame for which `pred` holds, within `limit`.
  std::optional<ml::Frame> wait_frame(std::chrono::milliseconds limit, const std::function<bool(const ml::Frame&)>& pred) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      for (const auto& dg : recv_raw(left, 1))
        for (const auto& f : parser.parse_datagram(dg))
          if (pred(f)) return f;
    }
    return std::nullopt;
  }
  std::optional<ml::CommandLong> wait_command(std::chrono::milliseconds limit, std::uint16_t cmd) {
    auto f = wait_frame(limit, [&](const ml::Frame& fr) {
      const auto* c = std::get_if<ml::CommandLong>(&fr.message);
      return c && c->command == cmd;
    });
    if (!f) return std::nullopt;
    return std::get<ml::CommandLong>(f->message);
  }
  std::optional<ml::SetPositionTargetLocalNed> wait_setpoint(std::chrono::milliseconds limit) {
    auto f = wait_frame(limit, [](const ml::Frame& fr) { return std::holds_alternative<ml::SetPositionTargetLocalNed>(fr.message); });
    if (!f) return std::nullopt;
    return std::get<ml::SetPositionTargetLocalNed>(f->message);
  }
  void ack(std::uint16_t cmd, std::uint8_t result) {
    ml::CommandAck a;
    a.command = cmd;
    a.result = result;
    send({a});
  }
  /// HEARTBEAT and GPS_GLOBAL_ORIGIN in one datagram: once the heartbeat shows in the detail, the
  /// source knows the vehicle's EKF origin too.
  void heartbeat_with_origin(const ml::GeoOrigin& o, std::uint8_t autopilot = 3, std::uint32_t custom = 4,
                             std::uint8_t base = 1) {
    ml::Heartbeat hb;
    hb.type = 10;
    hb.autopilot = autopilot;
    hb.custom_mode = custom;
    hb.base_mode = base;
    send({hb, ml::GpsGlobalOrigin{o.lat_e7, o.lon_e7, o.alt_mm, 0}});
  }
};

/// The EKF origin our fake vehicles report (Zurich, 488 m).
constexpr ml::GeoOrigin kOrigin{473977419, 85455938, 488000};

VehicleSpec mav(const std::string& id, int sys, Autopilot ap = Autopilot::ardupilot) {
  VehicleSpec v;
  v.id = id;
  v.source = VehicleSource::mavlink;
  v.system_id = sys;
  v.autopilot = ap;
  return v;
}

template <class F>
bool eventually(F&& cond, std::chrono::milliseconds limit = 2000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return cond();
}

struct SourceFixture : ::testing::Test {
  Fleet fleet;
  std::unique_ptr<MavlinkSource> source;
  void start(MavlinkSourceOptions o = {}) {
    o.bind = "127.0.0.1:0";
    std::string err;
    source = MavlinkSource::start(o, fleet, &err);
    ASSERT_TRUE(source) << err;
    ASSERT_NE(source->port(), 0);
  }
  void TearDown() override {
    if (source) source->stop();
  }
};

TEST(MavlinkSourceStart, BindFailureIsReported) {
  Fleet fleet;
  MavlinkSourceOptions o;
  o.bind = "127.0.0.1:0";
  std::string err;
  auto a = MavlinkSource::start(o, fleet, &err);
  ASSERT_TRUE(a);
  o.bind = "127.0.0.1:" + std::to_string(a->port());
  auto b = MavlinkSource::start(o, fleet, &err);
  EXPECT_FALSE(b);
  EXPECT_NE(err.find("cannot bind"), std::string::npos) << err;
  a->stop();
  a->stop();  // idempotent
}

TEST_F(SourceFixture, LearnsEndpointsBySysidHeartbeatsRegisteredOnlyAndNeverTheUnregistered) {
  fleet.register_vehicles({mav("agv1", 1), mav("agv2", 2)});
  start();
  FakeVehicle v1(source->port(), 1), v2(source->port(), 2), stranger(source->port(), 9);
  v1.heartbeat(3, 15, 1 | 128);
  v2.heartbeat();
  stranger.heartbeat();
  ASSERT_TRUE(eventually([&] { return fleet.endpoint("agv1") == v1.endpoint() && fleet.endpoint("agv2") == v2.endpoint(); }));
  ASSERT_TRUE(eventually([&] { return !fleet.unregistered().empty(); }));
  EXPECT_EQ(fleet.unregistered().front().key.system_id, 9);
  EXPECT_EQ(fleet.unregistered().front().endpoint, stranger.endpoint());
  // The HEARTBEAT's custom_mode 15 with the armed flag reads as the ArduPilot Rover mode.
  ASSERT_TRUE(eventually([&] {
    for (const auto& s : fleet.vehicles()) if (s.id == "agv1") return s.detail == "GUIDED armed";
    return false;
  }));
  fleet.command("agv9", {0.5, 0.0, 1.0});  // not registered: nothing to command
  // Our HEARTBEAT at 1 Hz: two within 2.5 s (the first within a period of learning the endpoint).
  int beats = 0;
  const auto end = std::chrono::steady_clock::now() + 2500ms;
  while (beats < 2 && std::chrono::steady_clock::now() < end) {
    auto f = v1.wait_frame(std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now()),
                           [](const ml::Frame& fr) { return std::holds_alternative<ml::Heartbeat>(fr.message); });
    if (!f) break;
    const auto& hb = std::get<ml::Heartbeat>(f->message);
    EXPECT_EQ(hb.type, 6);        // MAV_TYPE_GCS
    EXPECT_EQ(hb.autopilot, 8);   // MAV_AUTOPILOT_INVALID
    EXPECT_EQ(f->header.sysid, 255);
    EXPECT_EQ(f->header.compid, 190);
    ++beats;
  }
  EXPECT_EQ(beats, 2);
  EXPECT_FALSE(v2.recv_raw(10ms).empty());           // registered: heartbeats too
  EXPECT_TRUE(stranger.recv_raw(100ms).empty());     // unregistered: never a byte
}

TEST_F(SourceFixture, PosesAreConvertedToEnuWithEverySign) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  // A position before any ATTITUDE has no heading: not a pose.
  ml::LocalPositionNed lp;
  lp.x = 2.0F;  // 2 m north
  lp.y = 1.0F;  // 1 m east
  const float c = static_cast<float>(0.8 / std::sqrt(2.0));
  lp.vx = c;    // moving north-east at 0.8 m/s
  lp.vy = c;
  v.send({lp});
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(fleet.pose("agv1"));
  // Facing north-east: NED yaw π/4 (clockwise from north) = ENU θ π/2 − π/4 = π/4. Yaw rate
  // 0.3 rad/s NED is clockwise: ENU ω = −0.3.
  ml::Attitude att;
  att.yaw = static_cast<float>(kPi / 4);
  att.yawspeed = 0.3F;
  v.send({att, lp});
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv1").has_value(); }));
  auto p = *fleet.pose("agv1");
  EXPECT_NEAR(p.pose.x, 1.0, 1e-6);  // east
  EXPECT_NEAR(p.pose.y, 2.0, 1e-6);  // north
  EXPECT_NEAR(p.pose.theta, kPi / 4, 1e-6);
  EXPECT_TRUE(p.has_velocity);
  EXPECT_NEAR(p.velocity.v_mps, 0.8, 1e-6);
  EXPECT_NEAR(p.velocity.omega_radps, -0.3, 1e-6);

  // Facing west (NED yaw −π/2 → ENU π), at 3 m south, 4 m west, drifting east at 0.5 m/s: that
  // is backwards, v = −0.5.
  att.yaw = static_cast<float>(-kPi / 2);
  att.yawspeed = -0.1F;
  lp = {};
  lp.x = -3.0F;
  lp.y = -4.0F;
  lp.vy = 0.5F;
  v.send({att, lp});
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv1")->seq == 2; }));
  p = *fleet.pose("agv1");
  EXPECT_NEAR(p.pose.x, -4.0, 1e-6);
  EXPECT_NEAR(p.pose.y, -3.0, 1e-6);
  EXPECT_NEAR(std::abs(p.pose.theta), kPi, 1e-6);
  EXPECT_NEAR(p.velocity.v_mps, -0.5, 1e-6);
  EXPECT_NEAR(p.velocity.omega_radps, 0.1, 1e-6);

  // ODOMETRY: heading south-east (NED yaw 3π/4 → ENU −π/4), body FRD velocity 0.4 forward,
  // yawspeed −0.2 (counter-clockwise) → ω = +0.2.
  ml::Odometry od;
  od.x = 5.0F;
  od.y = -6.0F;
  const double psi = 3 * kPi / 4;
  od.q = {static_cast<float>(std::cos(psi / 2)), 0.0F, 0.0F, static_cast<float>(std::sin(psi / 2))};
  od.vx = 0.4F;
  od.yawspeed = -0.2F;
  od.frame_id = 1;
  od.child_frame_id = 12;
  v.send({od});
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv1")->seq == 3; }));
  p = *fleet.pose("agv1");
  EXPECT_NEAR(p.pose.x, -6.0, 1e-6);
  EXPECT_NEAR(p.pose.y, 5.0, 1e-6);
  EXPECT_NEAR(p.pose.theta, -kPi / 4, 1e-6);
  EXPECT_NEAR(p.velocity.v_mps, 0.4, 1e-6);
  EXPECT_NEAR(p.velocity.omega_radps, 0.2, 1e-6);
}

TEST_F(SourceFixture, GarbageCrcErrorsAndUnknownIdsAreCountedWithTheReason) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.send_raw({'h', 'e', 'l', 'l', 'o'});
  ml::Heartbeat hb;
  auto bad = ml::encode(hb, 1, 1, 0);
  bad.back() ^= 0xFF;  // checksum mismatch
  v.send_raw(bad);
  auto unknown = ml::encode(hb, 1, 1, 1);
  unknown[7] = 2;  // msgid 2 (SYSTEM_TIME): no CRC_EXTRA in our table → unverifiable
  v.send_raw(unknown);
  const auto counters = [&] {
    for (const auto& c : fleet.counters()) if (c.endpoint == v.endpoint()) return c;
    return SourceCounters{};
  };
  ASSERT_TRUE(eventually([&] { return counters().malformed == 3; }));
  EXPECT_EQ(counters().datagrams, 0u);
  EXPECT_NE(counters().last_error.find("unknown message ids"), std::string::npos) << counters().last_error;
  v.send_raw(bad);
  ASSERT_TRUE(eventually([&] { return counters().malformed == 4; }));
  EXPECT_NE(counters().last_error.find("crc errors 1"), std::string::npos) << counters().last_error;
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return counters().datagrams == 1; }));
  EXPECT_EQ(counters().malformed, 4u);
  EXPECT_TRUE(fleet.unregistered().empty());  // nothing of the junk was taken as a sender
}

TEST_F(SourceFixture, EngageSetsGuidedThenArmsEachOnItsAck) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !fleet.endpoint("agv1").empty(); }));
  ASSERT_TRUE(eventually([&] { return !fleet.vehicles().front().detail.empty(); }));  // heartbeat seen
  ASSERT_TRUE(fleet.engage("agv1"));
  EXPECT_EQ(fleet.engagement("agv1"), Engagement::pending);
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->param[0], 1.0F);   // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
  EXPECT_EQ(mode->param[1], 15.0F);  // ROVER_MODE GUIDED
  EXPECT_EQ(mode->target_system, 1);
  EXPECT_EQ(mode->target_component, 1);
  EXPECT_EQ(fleet.engagement("agv1"), Engagement::pending);
  v.ack(176, 0);
  auto arm = v.wait_command(2000ms, 400);
  ASSERT_TRUE(arm);
  EXPECT_EQ(arm->param[0], 1.0F);
  EXPECT_EQ(fleet.engagement("agv1"), Engagement::pending);
  v.ack(400, 0);
  EXPECT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::engaged; }));
}

TEST_F(SourceFixture, EngageDeniedFailsNamingCommandAndResult) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !fleet.vehicles().front().detail.empty(); }));
  fleet.engage("agv1");
  ASSERT_TRUE(v.wait_command(2000ms, 176));
  v.ack(176, 2);  // MAV_RESULT_DENIED
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::failed; }));
  const std::string d = fleet.vehicles().front().detail;
  EXPECT_NE(d.find("DO_SET_MODE(GUIDED) refused: MAV_RESULT_DENIED (2)"), std::string::npos) << d;
  EXPECT_FALSE(v.wait_command(300ms, 400));  // never armed after a refusal
  v.heartbeat();  // a later heartbeat keeps the error in the detail
  std::this_thread::sleep_for(100ms);
  EXPECT_NE(fleet.vehicles().front().detail.find("MAV_RESULT_DENIED"), std::string::npos);
}

TEST_F(SourceFixture, EngageWithoutAnswerRetriesThenFails) {
  fleet.register_vehicles({mav("agv1", 1)});
  MavlinkSourceOptions o;
  o.command_timeout_s = 0.1;
  o.command_retries = 2;
  start(o);
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !fleet.vehicles().front().detail.empty(); }));
  fleet.engage("agv1");
  // 1 + 2 retries, confirmation 0, 1, 2 (incremented per retransmission).
  for (int i = 0; i < 3; ++i) {
    auto c = v.wait_command(1000ms, 176);
    ASSERT_TRUE(c) << i;
    EXPECT_EQ(c->confirmation, i);
  }
  EXPECT_FALSE(v.wait_command(250ms, 176));
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::failed; }));
  const std::string d = fleet.vehicles().front().detail;
  EXPECT_NE(d.find("DO_SET_MODE(GUIDED) timed out: no COMMAND_ACK after 3 attempts"), std::string::npos) << d;
}

TEST_F(SourceFixture, EngageBeforeAnyHeartbeatFails) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  fleet.engage("agv1");
  EXPECT_EQ(fleet.engagement("agv1"), Engagement::failed);
}

TEST_F(SourceFixture, SetpointBytesArduPilotAndPx4) {
  fleet.register_vehicles({mav("agv1", 1), mav("agv2", 2, Autopilot::px4)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat(3);
  ASSERT_TRUE(eventually([&] { return !fleet.endpoint("agv1").empty(); }));
  // (0.5 m/s, +0.2 rad/s CCW = turning left) → vx 0.5, yaw_rate −0.2 (NED: positive clockwise).
  ASSERT_TRUE(fleet.command("agv1", {0.5, 0.2, 0.3}));
  std::optional<ml::Frame> f = v.wait_frame(1000ms, [](const ml::Frame& fr) { return fr.header.msgid == 84; });
  ASSERT_TRUE(f);
  const auto& sp = std::get<ml::SetPositionTargetLocalNed>(f->message);
  // Bytes: type_mask 1511 = e7 05 at payload 48, frame BODY_NED = 8 at 52, yaw_rate at 44.
  auto bytes = ml::encode(sp, 255, 190, 0);
  EXPECT_EQ(bytes[10 + 48], 0xE7);
  EXPECT_EQ(bytes[10 + 49], 0x05);
  EXPECT_EQ(bytes[10 + 52], 8);
  EXPECT_EQ(sp.type_mask, 1511);
  EXPECT_EQ(sp.coordinate_frame, 8);
  EXPECT_EQ(sp.vx, 0.5F);
  EXPECT_EQ(sp.vy, 0.0F);
  EXPECT_EQ(sp.yaw_rate, -0.2F);
  EXPECT_EQ(sp.target_system, 1);
  EXPECT_EQ(f->header.sysid, 255);
  // The command's ttl (0.3 s) runs out: a zero setpoint follows without being asked.
  const auto t0 = std::chrono::steady_clock::now();
  auto zero = v.wait_setpoint(1000ms);
  ASSERT_TRUE(zero);
  EXPECT_EQ(zero->vx, 0.0F);
  EXPECT_EQ(zero->yaw_rate, 0.0F);
  EXPECT_GT(std::chrono::steady_clock::now() - t0, 150ms);
  // send_stop: a zero setpoint at once.
  fleet.stop("agv1");
  zero = v.wait_setpoint(500ms);
  ASSERT_TRUE(zero);
  EXPECT_EQ(zero->vx, 0.0F);

  // PX4 facing north (ENU θ = π/2): velocity-only LOCAL_NED (3559) pointing north, vx_ned = v.
  FakeVehicle p(source->port(), 2);
  p.heartbeat(12, 4u << 16);
  ml::Attitude att;  // yaw 0 = north
  p.send({att, ml::LocalPositionNed{}});
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv2").has_value(); }));
  fleet.command("agv2", {1.0, 0.0, 1.0});
  auto px = p.wait_setpoint(1000ms);
  ASSERT_TRUE(px);
  EXPECT_EQ(px->type_mask, 3559);
  EXPECT_EQ(px->coordinate_frame, 1);
  EXPECT_NEAR(px->vx, 1.0, 1e-6);
  EXPECT_NEAR(px->vy, 0.0, 1e-6);
}

TEST_F(SourceFixture, RelayForwardsStateUnderTheSendersSystemId) {
  fleet.register_vehicles({mav("agv1", 1), mav("agv2", 2)});
  fleet.set_relay_edges({{"agv2", "agv1"}});
  start();
  FakeVehicle leader(source->port(), 1), follower(source->port(), 2);
  follower.heartbeat();
  ASSERT_TRUE(eventually([&] { return !fleet.endpoint("agv2").empty(); }));
  ml::Attitude att;
  att.yaw = static_cast<float>(kPi / 4);
  att.yawspeed = 0.3F;
  ml::LocalPositionNed lp;
  lp.x = 2.0F;
  lp.y = 1.0F;
  const float c = static_cast<float>(0.8 / std::sqrt(2.0));
  lp.vx = c;
  lp.vy = c;
  leader.send({att, lp});
  std::optional<ml::LocalPositionNed> got_lp;
  std::optional<ml::Attitude> got_att;
  ASSERT_TRUE(follower.wait_frame(2000ms, [&](const ml::Frame& f) {
    if (f.header.sysid != 1) return false;  // our heartbeats are sysid 255
    if (auto* l = std::get_if<ml::LocalPositionNed>(&f.message)) got_lp = *l;
    if (auto* a = std::get_if<ml::Attitude>(&f.message)) got_att = *a;
    return got_lp && got_att;
  }));
  EXPECT_NEAR(got_lp->x, 2.0, 1e-5);
  EXPECT_NEAR(got_lp->y, 1.0, 1e-5);
  EXPECT_NEAR(got_lp->vx, c, 1e-5);
  EXPECT_NEAR(got_lp->vy, c, 1e-5);
  EXPECT_NEAR(got_att->yaw, kPi / 4, 1e-6);
  EXPECT_NEAR(got_att->yawspeed, 0.3, 1e-6);
  EXPECT_TRUE(leader.recv_raw(50ms).size() <= 1);  // only a heartbeat maybe, never its own state
}

// ---- relay mission upload (GCS side of the mission protocol) ------------------------------

std::string detail_of(Fleet& fleet, const std::string& id) {
  for (const auto& s : fleet.vehicles())
    if (s.id == id) return s.detail;
  return {};
}

MissionSpec route_mission_for(const std::string& leader) {
  MissionSpec m;
  m.leader = leader;
  m.followers = {"agv2"};
  m.waypoints = {{3.0, 4.0}, {6.0, 4.0}};  // ENU
  m.speed_mps = 0.6;
  m.mode = RunMode::relay;
  return m;
}
MissionSpec route_mission() { return route_mission_for("agv1"); }

template <class T>
std::optional<T> wait_msg(FakeVehicle& v, std::chrono::milliseconds limit) {
  auto f = v.wait_frame(limit, [](const ml::Frame& fr) { return std::holds_alternative<T>(fr.message); });
  if (!f) return std::nullopt;
  return std::get<T>(f->message);
}

void request(FakeVehicle& v, std::uint16_t seq, bool legacy = false) {
  if (legacy) v.send({ml::MissionRequest{seq, 255, 190, 0}});
  else v.send({ml::MissionRequestInt{seq, 255, 190, 0}});
}

void mission_ack(FakeVehicle& v, std::uint8_t type) { v.send({ml::MissionAck{255, 190, type, 0, 0}}); }

/// The vehicle's side of a whole upload of route_mission() to ArduPilot (4 items): COUNT heard,
/// every item requested and received, then MISSION_ACK accepted.
void accept_route_upload(FakeVehicle& v) {
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  for (std::uint16_t seq = 0; seq < 4; ++seq) {
    request(v, seq);
    ASSERT_TRUE(wait_msg<ml::MissionItemInt>(v, 2000ms)) << seq;
  }
  mission_ack(v, 0);
}

TEST_F(SourceFixture, MissionUploadAnswersEveryRequestAndFinishesOnTheAck) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  ASSERT_TRUE(fleet.send_mission("agv1", route_mission()));
  // ArduPilot: home placeholder, DO_CHANGE_SPEED, two waypoints.
  auto count = wait_msg<ml::MissionCount>(v, 2000ms);
  ASSERT_TRUE(count);
  EXPECT_EQ(count->count, 4);
  EXPECT_EQ(count->target_system, 1);
  EXPECT_EQ(count->target_component, 1);
  EXPECT_EQ(count->mission_type, 0);
  EXPECT_NE(detail_of(fleet, "agv1").find("uploading mission (4 items)"), std::string::npos) << detail_of(fleet, "agv1");
  std::vector<ml::MissionItemInt> got;
  for (std::uint16_t seq = 0; seq < 4; ++seq) {
    request(v, seq, seq == 3);  // the last one with the deprecated MISSION_REQUEST: answered the same
    auto it = wait_msg<ml::MissionItemInt>(v, 2000ms);
    ASSERT_TRUE(it) << seq;
    EXPECT_EQ(it->seq, seq);
    got.push_back(*it);
  }
  request(v, 2);  // a repeated request (our item was lost): answered again
  auto again = wait_msg<ml::MissionItemInt>(v, 2000ms);
  ASSERT_TRUE(again);
  EXPECT_EQ(*again, got[2]);
  // Home placeholder at the (unknown: local origin) position: the EKF origin itself.
  EXPECT_EQ(got[0].command, 16);
  EXPECT_EQ(got[0].frame, ml::frame::kGlobalRelativeAltInt);
  EXPECT_EQ(got[0].x, kOrigin.lat_e7);
  EXPECT_EQ(got[0].y, kOrigin.lon_e7);
  EXPECT_EQ(got[1].command, 178);
  EXPECT_EQ(got[1].param2, 0.6F);
  // (3 E, 4 N) and (6 E, 4 N) as lat/lon from the vehicle's EKF origin; frame GLOBAL_RELATIVE_ALT_INT, z 0.
  const auto w0 = ml::enu_to_global_e7(kOrigin, 3.0, 4.0), w1 = ml::enu_to_global_e7(kOrigin, 6.0, 4.0);
  EXPECT_EQ(got[2].frame, ml::frame::kGlobalRelativeAltInt);
  EXPECT_EQ(got[2].x, w0->lat_e7);
  EXPECT_EQ(got[2].y, w0->lon_e7);
  EXPECT_EQ(got[3].x, w1->lat_e7);
  EXPECT_EQ(got[3].y, w1->lon_e7);
  EXPECT_EQ(got[2].x, got[3].x);  // same northing: same latitude
  EXPECT_GT(got[3].y, got[2].y);  // further east: larger longitude
  EXPECT_EQ(got[2].z, 0.0F);
  const auto back = ml::global_item_enu(got[3], kOrigin);
  EXPECT_NEAR(back->x, 6.0, 0.006);
  EXPECT_NEAR(back->y, 4.0, 0.006);
  for (const auto& it : got) EXPECT_EQ(it.target_system, 1);
  EXPECT_FALSE(v.wait_command(50ms, 512));  // the origin was known: never asked for
  mission_ack(v, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("mission uploaded (4 items)") != std::string::npos; }))
      << detail_of(fleet, "agv1");
  // Not engaged by the station: the mode is left alone.
  EXPECT_FALSE(v.wait_command(400ms, 176));
  v.heartbeat();  // the upload state stays in the detail across heartbeats
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(detail_of(fleet, "agv1"), "HOLD disarmed; mission uploaded (4 items)");
}

TEST_F(SourceFixture, MissionCountAndItemsAreResentOnTimeoutThenTheUploadFails) {
  fleet.register_vehicles({mav("agv1", 1, Autopilot::px4)});
  MavlinkSourceOptions o;
  o.mission_timeout_s = 0.15;
  o.mission_retries = 2;
  start(o);
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin, 12, 0, 1);
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  // PX4: no home item: DO_CHANGE_SPEED + 2 waypoints. The first COUNT is "lost": it comes again.
  auto c1 = wait_msg<ml::MissionCount>(v, 1000ms);
  auto c2 = wait_msg<ml::MissionCount>(v, 1000ms);
  ASSERT_TRUE(c1 && c2);
  EXPECT_EQ(c2->count, 3);
  request(v, 0);
  auto i0 = wait_msg<ml::MissionItemInt>(v, 1000ms);
  ASSERT_TRUE(i0);
  EXPECT_EQ(i0->command, 178);
  // No further request: the last item is resent after each timeout (2 more), then it fails.
  auto r1 = wait_msg<ml::MissionItemInt>(v, 1000ms);
  auto r2 = wait_msg<ml::MissionItemInt>(v, 1000ms);
  ASSERT_TRUE(r1 && r2);
  EXPECT_EQ(r1->seq, 0);
  EXPECT_EQ(r2->seq, 0);
  EXPECT_FALSE(wait_msg<ml::MissionItemInt>(v, 400ms));
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("mission upload failed") != std::string::npos; }));
  EXPECT_NE(detail_of(fleet, "agv1").find("timed out after item 0: no MISSION_REQUEST_INT or MISSION_ACK after 3 attempts"),
            std::string::npos) << detail_of(fleet, "agv1");
  // A new upload with no answer at all: 3 COUNTs, then the COUNT timeout.
  fleet.send_mission("agv1", route_mission());
  int counts = 0;
  while (wait_msg<ml::MissionCount>(v, 400ms)) ++counts;
  EXPECT_EQ(counts, 3);
  EXPECT_NE(detail_of(fleet, "agv1").find("MISSION_COUNT timed out: no MISSION_REQUEST_INT after 3 attempts"),
            std::string::npos) << detail_of(fleet, "agv1");
  request(v, 0);  // too late: nothing is sent any more
  EXPECT_FALSE(wait_msg<ml::MissionItemInt>(v, 300ms));
}

TEST_F(SourceFixture, MissionNackIsReportedByName) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  v.send({ml::MissionAck{255, 190, 0, 2, 0}});        // a FENCE ack: not this transfer's
  v.send({ml::MissionAck{254, 190, 4, 0, 0}});        // to another GCS: ignored
  mission_ack(v, ml::mission_result::kNoSpace);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("failed") != std::string::npos; }));
  EXPECT_NE(detail_of(fleet, "agv1").find("mission upload failed: refused: MAV_MISSION_NO_SPACE (4)"), std::string::npos)
      << detail_of(fleet, "agv1");
  // An accepted ACK before every item was requested is not a success.
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  request(v, 0);
  ASSERT_TRUE(wait_msg<ml::MissionItemInt>(v, 2000ms));
  mission_ack(v, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("failed") != std::string::npos; }));
  EXPECT_NE(detail_of(fleet, "agv1").find("MISSION_ACK accepted after only 1 of 4 items were requested"), std::string::npos)
      << detail_of(fleet, "agv1");
}

// agv1 heard (HEARTBEAT with its EKF origin) and engaged: GUIDED, then armed, each acknowledged.
void hear_and_engage_agv1(Fleet& fleet, FakeVehicle& v) {
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.engage("agv1");
  ASSERT_TRUE(v.wait_command(2000ms, 176));
  v.ack(176, 0);
  ASSERT_TRUE(v.wait_command(2000ms, 400));
  v.ack(400, 0);
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::engaged; }));
}

TEST_F(SourceFixture, EngagedLeaderGoesAutoAfterTheUploadAndHoldOnStop) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_and_engage_agv1(fleet, v));
  fleet.send_mission("agv1", route_mission());
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->param[0], 1.0F);
  EXPECT_EQ(mode->param[1], 10.0F);  // ROVER_MODE AUTO
  v.ack(176, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("DO_SET_MODE(AUTO) accepted") != std::string::npos; }))
      << detail_of(fleet, "agv1");
  EXPECT_EQ(fleet.engagement("agv1"), Engagement::engaged);
  // A stop: the zero setpoint, and HOLD, since a vehicle in AUTO ignores setpoints.
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);  // ROVER_MODE HOLD
  v.ack(176, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("stopped: DO_SET_MODE(HOLD) accepted") != std::string::npos; }))
      << detail_of(fleet, "agv1");
  fleet.stop("agv1");  // already in HOLD: no second mode change
  EXPECT_FALSE(v.wait_command(300ms, 176));
}

TEST_F(SourceFixture, StopWhileAutoIsUnacknowledgedStillAsksForHoldAndANewEngagementCancelsIt) {
  fleet.register_vehicles({mav("agv1", 1)});
  MavlinkSourceOptions o;
  o.command_timeout_s = 0.2;
  start(o);
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  auto engage = [&] {
    fleet.engage("agv1");
    // DO_SET_MODE(GUIDED): HOLD retries sent before engage() are skipped over.
    ASSERT_TRUE(v.wait_frame(2000ms, [](const ml::Frame& fr) {
      const auto* c = std::get_if<ml::CommandLong>(&fr.message);
      return c && c->command == 176 && c->param[1] == 15.0F;
    }));
    v.ack(176, 0);
    ASSERT_TRUE(v.wait_command(2000ms, 400));
    v.ack(400, 0);
    ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::engaged; }));
  };
  engage();
  fleet.send_mission("agv1", route_mission());
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  ASSERT_EQ(mode->param[1], 10.0F);
  // The AUTO request is not answered (its ACK lost?): a stop must still end in HOLD.
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);
  // Unanswered, HOLD is retried; a new engagement cancels it: after GUIDED + arm, no HOLD follows.
  engage();
  EXPECT_FALSE(v.wait_frame(800ms, [](const ml::Frame& fr) {
    const auto* c = std::get_if<ml::CommandLong>(&fr.message);
    return c && c->command == 176;
  }));
  EXPECT_EQ(detail_of(fleet, "agv1"), "HOLD disarmed");  // the previous mission state is gone
}

TEST_F(SourceFixture, MissionAutoRefusedIsReportedAndFollowersKeepTheirDetail) {
  fleet.register_vehicles({mav("agv1", 1, Autopilot::px4), mav("agv2", 2)});
  MavlinkSourceOptions o;
  o.offboard_prestream_s = 0.0;
  start(o);
  FakeVehicle v(source->port(), 1), f(source->port(), 2);
  v.heartbeat_with_origin(kOrigin, 12, 0, 1);
  f.heartbeat();
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty() && !detail_of(fleet, "agv2").empty(); }));
  fleet.engage("agv1");
  ASSERT_TRUE(v.wait_command(2000ms, 176));
  v.ack(176, 0);
  ASSERT_TRUE(v.wait_command(2000ms, 400));
  v.ack(400, 0);
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::engaged; }));
  const auto m = route_mission();
  fleet.send_mission("agv1", m);
  fleet.send_mission("agv2", m);
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  for (std::uint16_t seq = 0; seq < 3; ++seq) {
    request(v, seq);
    ASSERT_TRUE(wait_msg<ml::MissionItemInt>(v, 2000ms));
  }
  mission_ack(v, 0);
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->param[1], 4.0F);  // PX4 main mode AUTO
  EXPECT_EQ(mode->param[2], 4.0F);  // sub mode MISSION
  v.ack(176, 2);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("refused") != std::string::npos; }));
  EXPECT_NE(detail_of(fleet, "agv1").find("mission uploaded (3 items); DO_SET_MODE(AUTO.MISSION) refused: MAV_RESULT_DENIED (2)"),
            std::string::npos) << detail_of(fleet, "agv1");
  EXPECT_NE(detail_of(fleet, "agv2").find("its formation offset must be configured on the vehicle"), std::string::npos);
  EXPECT_FALSE(wait_msg<ml::MissionCount>(f, 200ms));  // a follower gets no upload
}

TEST_F(SourceFixture, MissionBeforeAnyHeartbeatIsNotUploaded) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  fleet.send_mission("agv1", route_mission());
  EXPECT_NE(detail_of(fleet, "agv1").find("mission not uploaded: no MAVLink HEARTBEAT"), std::string::npos)
      << detail_of(fleet, "agv1");
}

// ---- EKF origin for global mission items -----------------------------------------------------

/// Every frame of the first datagram (within `limit`) that holds a frame of type T.
template <class T>
std::vector<ml::Frame> datagram_with(FakeVehicle& v, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
    for (const auto& dg : v.recv_raw(left, 1)) {
      auto frames = v.parser.parse_datagram(dg);
      for (const auto& f : frames)
        if (std::holds_alternative<T>(f.message)) return frames;
    }
  }
  return {};
}

/// The next COMMAND_LONG MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN) the vehicle receives.
std::optional<ml::CommandLong> wait_origin_request(FakeVehicle& v, std::chrono::milliseconds limit) {
  auto c = v.wait_command(limit, 512);
  if (c) {
    EXPECT_EQ(c->param[0], 49.0F);
  }
  return c;
}

TEST_F(SourceFixture, UnknownOriginIsRequestedAndTheUploadStartsWhenItArrives) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat();  // no GPS_GLOBAL_ORIGIN yet
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  auto rq = wait_origin_request(v, 2000ms);
  ASSERT_TRUE(rq);
  EXPECT_EQ(rq->target_system, 1);
  EXPECT_EQ(rq->target_component, 1);
  EXPECT_EQ(rq->confirmation, 0);
  EXPECT_NE(detail_of(fleet, "agv1").find("waiting for the EKF origin (GPS_GLOBAL_ORIGIN) before the upload"),
            std::string::npos) << detail_of(fleet, "agv1");
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 200ms));  // nothing goes up without the origin
  const ml::GeoOrigin o{-353632610, 1491652300, 584000};
  v.send({ml::CommandAck{512, 0, 0, 0, 255, 190}, ml::GpsGlobalOrigin{o.lat_e7, o.lon_e7, o.alt_mm, 0}});
  auto count = wait_msg<ml::MissionCount>(v, 2000ms);
  ASSERT_TRUE(count);
  EXPECT_EQ(count->count, 4);
  request(v, 2);
  auto it = wait_msg<ml::MissionItemInt>(v, 2000ms);
  ASSERT_TRUE(it);
  const auto want = ml::enu_to_global_e7(o, 3.0, 4.0);
  EXPECT_EQ(it->frame, ml::frame::kGlobalRelativeAltInt);
  EXPECT_EQ(it->x, want->lat_e7);
  EXPECT_EQ(it->y, want->lon_e7);
  EXPECT_FALSE(v.wait_command(300ms, 512));  // answered: no further request
}

TEST_F(SourceFixture, NoOriginFailsTheUploadWithANamedReasonAndNeverFallsBackToLocal) {
  fleet.register_vehicles({mav("agv1", 1)});
  MavlinkSourceOptions o;
  o.command_timeout_s = 0.1;
  o.command_retries = 2;
  start(o);
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  // The first request and two retries (confirmation 0, 1, 2); the vehicle says it has no origin.
  for (int k = 0; k < 3; ++k) {
    auto rq = wait_origin_request(v, 1000ms);
    ASSERT_TRUE(rq) << k;
    EXPECT_EQ(rq->confirmation, k);
    v.ack(512, 4);  // MAV_RESULT_FAILED
  }
  EXPECT_FALSE(wait_origin_request(v, 300ms));
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("failed") != std::string::npos; }));
  EXPECT_EQ(detail_of(fleet, "agv1"),
            "HOLD disarmed; mission upload failed: no EKF origin: no GPS_GLOBAL_ORIGIN after 3 MAV_CMD_REQUEST_MESSAGE "
            "attempts; MAV_CMD_REQUEST_MESSAGE answered MAV_RESULT_FAILED (4) (global mission items need it: a GPS "
            "fix, or gps_origin in the scenario)");
  // Never a silent local-frame upload; an origin that arrives late starts nothing by itself, but
  // it is learned: the next mission goes up at once.
  v.send({ml::GpsGlobalOrigin{kOrigin.lat_e7, kOrigin.lon_e7, kOrigin.alt_mm, 0}});
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 300ms));
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 1000ms));
}

TEST_F(SourceFixture, InvalidOriginIsIgnored) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(ml::GeoOrigin{950000000, 0, 0});  // 95° N: not a position
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  EXPECT_TRUE(wait_origin_request(v, 2000ms));  // still unknown: asked for
}

TEST_F(SourceFixture, ConfiguredOriginIsSetBeforeTheRequestAndTheVehiclesAnswerIsUsed) {
  VehicleSpec spec = mav("agv1", 1);
  spec.gps_origin = GpsOrigin{47.3977419, 8.5455938, 488.0};
  fleet.register_vehicles({spec});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  // SET_GPS_GLOBAL_ORIGIN first, then the request, in one datagram.
  const auto dg = datagram_with<ml::SetGpsGlobalOrigin>(v, 2000ms);
  ASSERT_EQ(dg.size(), 2U);
  const auto& set = std::get<ml::SetGpsGlobalOrigin>(dg[0].message);
  EXPECT_EQ(set.latitude, 473977419);
  EXPECT_EQ(set.longitude, 85455938);
  EXPECT_EQ(set.altitude, 488000);
  EXPECT_EQ(set.target_system, 1);
  const auto& rq = std::get<ml::CommandLong>(dg[1].message);
  EXPECT_EQ(rq.command, 512);
  EXPECT_EQ(rq.param[0], 49.0F);
  EXPECT_NE(detail_of(fleet, "agv1").find("setting the EKF origin (SET_GPS_GLOBAL_ORIGIN lat 47.3977419 lon 8.5455938 "
                                          "alt 488.000 m) before the upload"),
            std::string::npos) << detail_of(fleet, "agv1");
  // Unanswered: both again, after the command timeout.
  const auto again = datagram_with<ml::SetGpsGlobalOrigin>(v, 2000ms);
  ASSERT_EQ(again.size(), 2U);
  EXPECT_EQ(std::get<ml::CommandLong>(again[1].message).confirmation, 1);
  // The echo: the configured origin taken. The upload uses it and says nothing more.
  v.send({ml::GpsGlobalOrigin{473977419, 85455938, 488000, 0}});
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1") == "HOLD disarmed; mission uploaded (4 items)"; }))
      << detail_of(fleet, "agv1");
}

TEST_F(SourceFixture, ConfiguredOriginNotTakenByTheVehicleTheVehiclesOwnIsUsedAndSaid) {
  VehicleSpec spec = mav("agv1", 1);
  spec.gps_origin = GpsOrigin{47.3977419, 8.5455938, 488.0};
  fleet.register_vehicles({spec});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::SetGpsGlobalOrigin>(v, 2000ms));
  // The EKF already had an origin (from its GPS): it keeps it and reports that one.
  const ml::GeoOrigin own{-353632610, 1491652300, 584000};
  v.send({ml::GpsGlobalOrigin{own.lat_e7, own.lon_e7, own.alt_mm, 0}});
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  request(v, 2);
  auto it = wait_msg<ml::MissionItemInt>(v, 2000ms);
  ASSERT_TRUE(it);
  EXPECT_EQ(it->x, ml::enu_to_global_e7(own, 3.0, 4.0)->lat_e7);  // where the vehicle's local frame is
  EXPECT_EQ(it->y, ml::enu_to_global_e7(own, 3.0, 4.0)->lon_e7);
  EXPECT_NE(detail_of(fleet, "agv1").find("relative to the vehicle's own EKF origin (lat -35.3632610 lon 149.1652300 "
                                          "alt 584.000 m), not the configured gps_origin"),
            std::string::npos) << detail_of(fleet, "agv1");
}

TEST_F(SourceFixture, StopWhileWaitingForTheOriginAbandonsTheMission) {
  fleet.register_vehicles({mav("agv1", 1)});
  MavlinkSourceOptions o;
  o.command_timeout_s = 0.1;
  start(o);
  FakeVehicle v(source->port(), 1);
  v.heartbeat();
  ASSERT_TRUE(eventually([&] { return !detail_of(fleet, "agv1").empty(); }));
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_origin_request(v, 2000ms));
  fleet.stop("agv1");
  EXPECT_NE(detail_of(fleet, "agv1").find("mission upload abandoned: the vehicle was told to stop"), std::string::npos);
  v.send({ml::GpsGlobalOrigin{kOrigin.lat_e7, kOrigin.lon_e7, kOrigin.alt_mm, 0}});
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 400ms));
}

TEST_F(SourceFixture, SendingTheMissionAgainReuploadsAndSwitchesToAutoAgain) {
  // What the run manager does after a watchdog pause (stop → HOLD) + resume, and at a rerun
  // (the leader still in AUTO): each send_mission is a full upload followed by AUTO.
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_and_engage_agv1(fleet, v));
  auto upload_and_auto = [&](int round) {
    fleet.send_mission("agv1", route_mission());
    ASSERT_NO_FATAL_FAILURE(accept_route_upload(v)) << round;
    auto mode = v.wait_command(2000ms, 176);
    ASSERT_TRUE(mode) << round;
    EXPECT_EQ(mode->param[1], 10.0F) << round;  // AUTO
    v.ack(176, 0);
    ASSERT_TRUE(eventually([&] {
      return detail_of(fleet, "agv1") == "HOLD disarmed; mission uploaded (4 items), DO_SET_MODE(AUTO) accepted";
    })) << round << ": " << detail_of(fleet, "agv1");
  };
  ASSERT_NO_FATAL_FAILURE(upload_and_auto(1));
  // Pause: stop → HOLD.
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);
  v.ack(176, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("stopped: DO_SET_MODE(HOLD) accepted") != std::string::npos; }));
  // Resume: the same mission again, then a rerun while still in AUTO.
  ASSERT_NO_FATAL_FAILURE(upload_and_auto(2));
  ASSERT_NO_FATAL_FAILURE(upload_and_auto(3));
  EXPECT_FALSE(v.wait_command(100ms, 512));  // the origin stays known across uploads
  // A stop after the re-upload still asks for HOLD (AUTO was accepted again).
  fleet.stop("agv1");
  auto hold2 = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold2);
  EXPECT_EQ(hold2->param[1], 4.0F);
}

// After a watchdog pause (stop → HOLD) the operator resumes: the uploaded mission goes on in
// AUTO, not uploaded again (the vehicle keeps its current item); an upload that the stop
// abandoned is started again.
TEST_F(SourceFixture, ResumeAfterAPauseGoesBackToAutoOrUploadsAnAbandonedMissionAgain) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_and_engage_agv1(fleet, v));
  fleet.resume_mission("agv1");  // no mission yet: nothing
  EXPECT_FALSE(v.wait_command(200ms, 176));
  fleet.send_mission("agv1", route_mission());
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  ASSERT_TRUE(v.wait_command(2000ms, 176));
  v.ack(176, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("DO_SET_MODE(AUTO) accepted") != std::string::npos; }));
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);  // HOLD
  v.ack(176, 0);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("DO_SET_MODE(HOLD) accepted") != std::string::npos; }));
  fleet.resume_mission("agv1");
  auto again = v.wait_command(2000ms, 176);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->param[1], 10.0F);  // AUTO, with no new upload
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 200ms));
  v.ack(176, 0);
  ASSERT_TRUE(eventually([&] {
    return detail_of(fleet, "agv1").find("mission resumed, DO_SET_MODE(AUTO) accepted") != std::string::npos;
  })) << detail_of(fleet, "agv1");
  fleet.resume_mission("agv1");  // already in AUTO: nothing more
  EXPECT_FALSE(v.wait_command(200ms, 176));

  // A stop in the middle of an upload abandons it; the resume uploads it again.
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  fleet.stop("agv1");
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv1").find("mission upload abandoned") != std::string::npos; }));
  fleet.resume_mission("agv1");
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  auto mode = v.wait_command(2000ms, 176);
  while (mode && mode->param[1] != 10.0F) mode = v.wait_command(2000ms, 176);  // past the stop's HOLD
  ASSERT_TRUE(mode);
}

TEST_F(SourceFixture, SigningKeyVerifiesSignedFramesRejectsUnsignedAndSignsOurs) {
  fleet.register_vehicles({mav("agv1", 1), mav("agv2", 2)});
  MavlinkSourceOptions o;
  const auto key = ml::signing_key_from_passphrase("fleet secret");
  o.signing_key.assign(key.begin(), key.end());
  start(o);
  FakeVehicle v(source->port(), 1), plain(source->port(), 2);
  ml::Heartbeat hb;
  hb.type = 10;
  hb.autopilot = 3;
  auto f = ml::encode(hb, 1, 1, 0);
  ASSERT_TRUE(ml::sign_frame(f, key, 0, 12345));
  v.send_raw(f);
  ASSERT_TRUE(eventually([&] { return fleet.endpoint("agv1") == v.endpoint(); }));
  plain.heartbeat();  // unsigned on a signed link: rejected, counted with the reason
  const auto counters = [&] {
    for (const auto& c : fleet.counters()) if (c.endpoint == plain.endpoint()) return c;
    return SourceCounters{};
  };
  ASSERT_TRUE(eventually([&] { return counters().malformed == 1; }));
  EXPECT_NE(counters().last_error.find("unsigned frames rejected"), std::string::npos) << counters().last_error;
  EXPECT_TRUE(fleet.endpoint("agv2").empty());
  v.send_raw(f);  // the same signed frame again: a replay
  ASSERT_TRUE(eventually([&] {
    for (const auto& c : fleet.counters())
      if (c.endpoint == v.endpoint()) return c.last_error.find("replayed") != std::string::npos;
    return false;
  }));
  // Our heartbeat is signed: it verifies with the key and is refused without it.
  auto got = v.recv_raw(1500ms, 1);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0][2] & 0x01, 0x01);
  ml::ParserConfig keyed;
  keyed.signing_key = key;
  ml::Parser with(keyed), without;
  EXPECT_EQ(with.parse_datagram(got[0]).size(), 1U);
  EXPECT_TRUE(without.parse_datagram(got[0]).empty());
  EXPECT_EQ(without.stats().signed_skipped, 1U);
}

// ---- the emulator as a subprocess ---------------------------------------------------------

struct Emulator {
  pid_t pid = -1;
  std::filesystem::path report;
  Emulator(unsigned short port, const std::string& id, const std::string& autopilot, const std::string& origin = "") {
    report = std::filesystem::temp_directory_path() /
             ("agv_mav_emu_" + std::to_string(::getpid()) + "_" + id + ".json");
    std::filesystem::remove(report);
    const std::string gcs = "127.0.0.1:" + std::to_string(port);
    std::vector<std::string> args{AGV_BINARY, "vehicle", "--protocol", "mavlink", "--id", id, "--gcs", gcs,
                                  "--autopilot", autopilot, "--rate-hz", "50", "--pose", "1,2,0",
                                  "--report", report.string(), "--duration", "30"};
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
  ~Emulator() {
    if (pid > 0) terminate();
    std::filesystem::remove(report);
  }
};

TEST_F(SourceFixture, EmulatorEngagesMovesAsTheKinematicsSayAndStops3sAfterTheLastSetpoint) {
  fleet.register_vehicles({mav("agv7", 7)});
  start();
  Emulator emu(source->port(), "agv7", "ardupilot");
  ASSERT_TRUE(eventually([&] { return fleet.pose("agv7").has_value(); }, 5000ms));
  auto p0 = *fleet.pose("agv7");
  EXPECT_NEAR(p0.pose.x, 1.0, 1e-5);
  EXPECT_NEAR(p0.pose.y, 2.0, 1e-5);
  ASSERT_TRUE(eventually([&] { return fleet.vehicles().front().detail == "HOLD disarmed"; }, 3000ms));
  fleet.engage("agv7");
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv7") == Engagement::engaged; }, 3000ms));
  ASSERT_TRUE(eventually([&] { return fleet.vehicles().front().detail == "GUIDED armed"; }, 3000ms));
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
  ASSERT_TRUE(eventually([&] { return fleet.vehicles().front().detail == "AUTO.LOITER disarmed"; }, 3000ms));
  fleet.engage("rover3");  // streams zero setpoints for 1.2 s, then OFFBOARD, then arm
  ASSERT_TRUE(eventually([&] { return fleet.engagement("rover3") == Engagement::engaged; }, 4000ms));
  ASSERT_TRUE(eventually([&] { return fleet.vehicles().front().detail == "OFFBOARD armed"; }, 3000ms));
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
  std::ifstream in(emu.report);
  const auto r = nlohmann::json::parse(in)["vehicles"][0];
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
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7") == "HOLD disarmed"; }, 3000ms));
  fleet.engage("agv7");
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv7") == Engagement::engaged; }, 3000ms));
  MissionSpec m;
  m.leader = "agv7";
  m.waypoints = {{3.0, 2.0}, {3.0, 4.0}};  // east 2 m, then north 2 m
  m.speed_mps = 1.0;
  m.mode = RunMode::relay;
  fleet.send_mission("agv7", m);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7").find("AUTO armed; mission uploaded (4 items), DO_SET_MODE(AUTO) accepted") != std::string::npos; },
                         4000ms)) << detail_of(fleet, "agv7");
  // Pure pursuit at 1 m/s, slowing down within 1 m of the end: there within ~6 s. The emulator
  // stops within 0.3 m of the waypoint as it decoded it, which the 1e-7 deg items place up to
  // 5.6 mm from (3, 4): hence 0.306.
  ASSERT_TRUE(eventually([&] {
    const auto p = fleet.pose("agv7");
    return p && std::hypot(p->pose.x - 3.0, p->pose.y - 4.0) < 0.306;
  }, 10000ms)) << fleet.pose("agv7")->pose.x << ", " << fleet.pose("agv7")->pose.y;
  std::this_thread::sleep_for(300ms);
  const auto p1 = *fleet.pose("agv7");
  std::this_thread::sleep_for(300ms);
  EXPECT_DOUBLE_EQ(fleet.pose("agv7")->pose.x, p1.pose.x);  // mission complete: stopped
  fleet.stop("agv7");  // HOLD
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7").find("HOLD armed") == 0; }, 3000ms)) << detail_of(fleet, "agv7");
  EXPECT_EQ(emu.terminate(), 0);
  std::ifstream in(emu.report);
  const auto r = nlohmann::json::parse(in)["vehicles"][0];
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
  const auto home = ml::enu_to_global_e7(cmac, 1.0, 2.0);  // home placeholder: where it stood, (1 E, 2 N)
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
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t alen = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &alen);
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
      for (const auto& f : parser.parse_datagram(std::span<const std::uint8_t>(b.data(), static_cast<std::size_t>(n))))
        if (pred(f)) return f;
    }
    return std::nullopt;
  };
  auto send = [&](const ml::Message& m) {
    const auto f = ml::encode(m, 255, 190, seq++);
    ::sendto(fd, f.data(), f.size(), 0, reinterpret_cast<const sockaddr*>(&from), sizeof from);
  };
  auto ack = [&] {
    auto f = recv_until([](const ml::Frame& fr) { return std::holds_alternative<ml::MissionAck>(fr.message); });
    return f ? std::optional<ml::MissionAck>(std::get<ml::MissionAck>(f->message)) : std::nullopt;
  };
  auto req = [&] {
    auto f = recv_until([](const ml::Frame& fr) { return std::holds_alternative<ml::MissionRequestInt>(fr.message); });
    return f ? std::optional<ml::MissionRequestInt>(std::get<ml::MissionRequestInt>(f->message)) : std::nullopt;
  };
  ASSERT_TRUE(recv_until([](const ml::Frame& fr) { return std::holds_alternative<ml::Heartbeat>(fr.message); }));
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
  std::ifstream in(emu.report);
  const auto r = nlohmann::json::parse(in)["vehicles"][0];
  EXPECT_EQ(r["missions_received"], 1);
  ASSERT_EQ(r["mission"]["waypoints"].size(), 1U);  // item 0 is ArduPilot's home
  EXPECT_NEAR(r["mission"]["waypoints"][0]["y"].get<double>(), 898 * ml::kLocationScalingFactor, 1e-9);
  EXPECT_EQ(r["mission_nacks_sent"]["MAV_MISSION_NO_SPACE"], 1);
  EXPECT_EQ(r["mission_nacks_sent"]["MAV_MISSION_INVALID_SEQUENCE"], 1);
  EXPECT_EQ(r["mission_nacks_sent"]["MAV_MISSION_UNSUPPORTED_FRAME"], 1);
}

TEST_F(SourceFixture, EmulatorWithoutOriginTakesTheConfiguredOneAndDrivesTheGlobalMission) {
  // Indoors without GPS: the emulator has no EKF origin (--origin none); the scenario configures
  // one; the station sets it, the emulator takes it and echoes it, and the upload goes global.
  VehicleSpec spec = mav("agv7", 7);
  spec.gps_origin = GpsOrigin{52.5162746, 13.3777041, 34.0};
  fleet.register_vehicles({spec});
  start();
  Emulator emu(source->port(), "agv7", "ardupilot", "none");
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7") == "HOLD disarmed"; }, 5000ms));
  fleet.engage("agv7");
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv7") == Engagement::engaged; }, 3000ms));
  MissionSpec m;
  m.leader = "agv7";
  m.waypoints = {{3.0, 2.0}};
  m.speed_mps = 1.0;
  m.mode = RunMode::relay;
  fleet.send_mission("agv7", m);
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7").find("mission uploaded (3 items), DO_SET_MODE(AUTO) accepted") != std::string::npos; },
                         4000ms)) << detail_of(fleet, "agv7");
  ASSERT_TRUE(eventually([&] {
    const auto p = fleet.pose("agv7");
    return p && std::hypot(p->pose.x - 3.0, p->pose.y - 2.0) < 0.3;
  }, 8000ms));
  EXPECT_EQ(emu.terminate(), 0);
  std::ifstream in(emu.report);
  const auto r = nlohmann::json::parse(in)["vehicles"][0];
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
  MavlinkSourceOptions o;
  o.command_timeout_s = 0.2;
  o.command_retries = 1;
  start(o);
  Emulator emu(source->port(), "agv7", "ardupilot", "none");
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7") == "HOLD disarmed"; }, 5000ms));
  fleet.send_mission("agv7", route_mission_for("agv7"));
  ASSERT_TRUE(eventually([&] { return detail_of(fleet, "agv7").find("failed") != std::string::npos; }, 3000ms));
  EXPECT_NE(detail_of(fleet, "agv7").find("mission upload failed: no EKF origin: no GPS_GLOBAL_ORIGIN after 2 "
                                          "MAV_CMD_REQUEST_MESSAGE attempts; MAV_CMD_REQUEST_MESSAGE answered "
                                          "MAV_RESULT_FAILED (4)"),
            std::string::npos) << detail_of(fleet, "agv7");
  EXPECT_EQ(emu.terminate(), 0);
  std::ifstream in(emu.report);
  const auto r = nlohmann::json::parse(in)["vehicles"][0];
  EXPECT_EQ(r["origin"], nullptr);
  EXPECT_EQ(r["origin_requests"], 2);
  EXPECT_EQ(r["missions_received"], 0);  // nothing went up in a local frame either
}

}  // namespace
}  // namespace agv
