// MavlinkSource over loopback: an in-test UDP socket plays the vehicle (endpoint learning,
// heartbeats, pose conversion with every sign, unregistered senders, garbage, the engage
// sequence with its ACKs, setpoint bytes, relay forwarding, signing). Missions:
// test_mavlink_source_missions.cpp; the emulator as a subprocess: test_mavlink_source_emulator.cpp.

#include <numbers>

#include "tests/server/link/mavlink_source_fixture.hpp"

namespace agv {
namespace {

using namespace mavlink_source_test;
constexpr double kPi = std::numbers::pi;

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
  ASSERT_TRUE(eventually([&] {
    return fleet.endpoint("agv1") == v1.endpoint() && fleet.endpoint("agv2") == v2.endpoint();
  }));
  ASSERT_TRUE(eventually([&] { return !fleet.unregistered().empty(); }));
  EXPECT_EQ(fleet.unregistered().front().key.system_id, 9);
  EXPECT_EQ(fleet.unregistered().front().endpoint, stranger.endpoint());
  // The HEARTBEAT's custom_mode 15 with the armed flag reads as the ArduPilot Rover mode.
  ASSERT_TRUE(eventually([&] {
    for (const auto& s : fleet.vehicles())
      if (s.id == "agv1") return s.detail == "GUIDED armed";
    return false;
  }));
  fleet.command("agv9", {0.5, 0.0, 1.0});  // not registered: nothing to command
  // Our HEARTBEAT at 1 Hz: two within 2.5 s (the first within a period of learning the endpoint).
  int beats = 0;
  const auto end = std::chrono::steady_clock::now() + 2500ms;
  while (beats < 2 && std::chrono::steady_clock::now() < end) {
    auto f = v1.wait_frame(
        std::chrono::duration_cast<std::chrono::milliseconds>(end -
                                                              std::chrono::steady_clock::now()),
        [](const ml::Frame& fr) { return std::holds_alternative<ml::Heartbeat>(fr.message); });
    if (!f) break;
    const auto& hb = std::get<ml::Heartbeat>(f->message);
    EXPECT_EQ(hb.type, 6);       // MAV_TYPE_GCS
    EXPECT_EQ(hb.autopilot, 8);  // MAV_AUTOPILOT_INVALID
    EXPECT_EQ(f->header.sysid, 255);
    EXPECT_EQ(f->header.compid, 190);
    ++beats;
  }
  EXPECT_EQ(beats, 2);
  EXPECT_FALSE(v2.recv_raw(10ms).empty());        // registered: heartbeats too
  EXPECT_TRUE(stranger.recv_raw(100ms).empty());  // unregistered: never a byte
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
  lp.vx = c;  // moving north-east at 0.8 m/s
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
    for (const auto& c : fleet.counters())
      if (c.endpoint == v.endpoint()) return c;
    return SourceCounters{};
  };
  ASSERT_TRUE(eventually([&] { return counters().malformed == 3; }));
  EXPECT_EQ(counters().datagrams, 0u);
  EXPECT_NE(counters().last_error.find("unknown message ids"), std::string::npos)
      << counters().last_error;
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
  ASSERT_TRUE(
      eventually([&] { return !fleet.vehicles().front().detail.empty(); }));  // heartbeat seen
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
  v.heartbeat();                             // a later heartbeat keeps the error in the detail
  std::this_thread::sleep_for(100ms);
  EXPECT_NE(fleet.vehicles().front().detail.find("MAV_RESULT_DENIED"), std::string::npos);
}

TEST_F(SourceFixture, EngageWithoutAnswerRetriesThenFails) {
  fleet.register_vehicles({mav("agv1", 1)});
  start(command_timing(0.1, 2));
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
  EXPECT_NE(d.find("DO_SET_MODE(GUIDED) timed out: no COMMAND_ACK after 3 attempts"),
            std::string::npos)
      << d;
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
  std::optional<ml::Frame> f =
      v.wait_frame(1000ms, [](const ml::Frame& fr) { return fr.header.msgid == 84; });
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
    for (const auto& c : fleet.counters())
      if (c.endpoint == plain.endpoint()) return c;
    return SourceCounters{};
  };
  ASSERT_TRUE(eventually([&] { return counters().malformed == 1; }));
  EXPECT_NE(counters().last_error.find("unsigned frames rejected"), std::string::npos)
      << counters().last_error;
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

}  // namespace
}  // namespace agv
