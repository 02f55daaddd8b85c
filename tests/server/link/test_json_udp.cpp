// The JSON-over-UDP codec (server/json_udp): every field, hostile input, the doc's examples, the
// schema's agreement with the parser, and the sequence tracker.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "server/link/json/json_udp.hpp"

namespace agv::json_udp {
namespace {

const std::string kDocPath = std::string(AGV_SOURCE_DIR) + "/docs/udp-protocol.md";
const std::string kSchemaPath = std::string(AGV_SOURCE_DIR) + "/docs/udp-protocol.schema.json";

std::string envelope(const std::string& type, const std::string& ver = "1.0") {
  return R"({"proto":"agv-udp","ver":")" + ver + R"(","type":")" + type +
         R"(","session":7,"seq":3,"stamp":{"sec":100,"nsec":5},)";
}

const std::string kBody =
    R"({"name":"agv1","position":{"x":1.5,"y":-2.25,"z":0.5},"orientation":{"x":0,"y":0,"z":0,"w":1}})";

std::string pose_with(const std::string& body) {
  return envelope("pose") + R"("bodies":[)" + body + "]}";
}

std::string error_of(const std::string& text) {
  const ParseResult r = parse(text);
  EXPECT_FALSE(r.ok()) << text;
  return r.error;
}

TEST(JsonUdp, ParsesEnvelopeAndPoseFields) {
  const std::string text =
      envelope("pose", "1.7") +
      R"("origin":"mocap","bodies":[{"name":"agv1","position":{"x":1.5,"y":-2.25,"z":0.5},)"
      R"("orientation":{"x":0,"y":0,"z":0.5,"w":0.8660254037844386},)"
      R"("velocity":{"v":0.25,"omega":-0.5}},)"
      R"({"name":"agv2","position":{"x":0,"y":3},"orientation":{"x":0,"y":0,"z":0,"w":1}}]})";
  const ParseResult r = parse(text);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.packet->envelope.ver_major, 1);
  EXPECT_EQ(r.packet->envelope.ver_minor, 7);  // a newer minor version is accepted
  EXPECT_EQ(r.packet->envelope.session, 7u);
  EXPECT_EQ(r.packet->envelope.seq, 3u);
  EXPECT_EQ(r.packet->envelope.stamp, (Stamp{100, 5}));
  const auto& p = std::get<PosePacket>(r.packet->payload);
  EXPECT_EQ(p.origin, Origin::mocap);
  ASSERT_EQ(p.bodies.size(), 2u);
  EXPECT_EQ(p.bodies[0].name, "agv1");
  EXPECT_EQ(p.bodies[0].position, (Vec3{1.5, -2.25, 0.5}));
  // z = sin(30°), w = cos(30°): a yaw of 60° = pi/3.
  EXPECT_NEAR(p.bodies[0].pose2().theta, kPi / 3.0, 1e-12);
  ASSERT_TRUE(p.bodies[0].velocity);
  EXPECT_EQ(*p.bodies[0].velocity, (Twist{0.25, -0.5}));
  EXPECT_EQ(p.bodies[1].position.z, 0.0);  // z defaults to 0
  EXPECT_FALSE(p.bodies[1].velocity);
}

TEST(JsonUdp, QuaternionToYawIsEnuCounterClockwise) {
  // A 90° left turn from east faces north: z = sin(45°), w = cos(45°).
  EXPECT_NEAR(yaw_of({0, 0, std::sqrt(0.5), std::sqrt(0.5)}), kPi / 2.0, 1e-12);
  EXPECT_NEAR(yaw_of({0, 0, 1, 0}), kPi, 1e-12);  // facing west
  EXPECT_NEAR(yaw_of(quat_of_yaw(-2.0)), -2.0, 1e-12);
  // A non-normalised quaternion is normalised on reception: (0,0,0.5,0.5)*1.005 → 90°.
  const ParseResult r = parse(pose_with(
      R"({"name":"a","position":{"x":0,"y":0},"orientation":{"x":0,"y":0,"z":0.7106,"w":0.7106}})"));
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_NEAR(std::get<PosePacket>(r.packet->payload).bodies[0].pose2().theta, kPi / 2.0, 1e-12);
}

TEST(JsonUdp, ParsesEveryStationPacket) {
  auto hb = parse(envelope("heartbeat") + R"("vehicle":"agv3","status":"ok"})");
  ASSERT_TRUE(hb.ok()) << hb.error;
  EXPECT_EQ(std::get<HeartbeatPacket>(hb.packet->payload), (HeartbeatPacket{"agv3", "ok"}));

  auto cmd = parse(envelope("cmd_vel") + R"("vehicle":"agv1","v":-0.5,"omega":1.25,"ttl":0.3})");
  ASSERT_TRUE(cmd.ok()) << cmd.error;
  EXPECT_EQ(std::get<CmdVelPacket>(cmd.packet->payload), (CmdVelPacket{"agv1", -0.5, 1.25, 0.3}));

  auto st = parse(envelope("state") + R"("vehicle":"agv2","body":)" + kBody + "}");
  ASSERT_TRUE(st.ok()) << st.error;
  const auto& s = std::get<StatePacket>(st.packet->payload);
  EXPECT_EQ(s.vehicle, "agv2");
  EXPECT_EQ(s.body.name, "agv1");
  EXPECT_EQ(s.body.position, (Vec3{1.5, -2.25, 0.5}));

  auto lm = parse(
      envelope("mission") +
      R"("vehicle":"agv1","role":"leader","leader":"agv1","waypoints":[{"x":1,"y":2},{"x":3,"y":-4}],)"
      R"("speed":0.6})");
  ASSERT_TRUE(lm.ok()) << lm.error;
  const auto& m = std::get<MissionPacket>(lm.packet->payload);
  EXPECT_EQ(m.role, Role::leader);
  ASSERT_EQ(m.waypoints.size(), 2u);
  EXPECT_EQ(m.waypoints[1], (Vec2{3, -4}));
  EXPECT_EQ(m.speed_mps, 0.6);

  auto fm = parse(
      envelope("mission") +
      R"("vehicle":"agv2","role":"follower","leader":"agv1","slot":{"x":-1.5,"y":0.75},"neighbours":["agv1","agv3"]})");
  ASSERT_TRUE(fm.ok()) << fm.error;
  const auto& f = std::get<MissionPacket>(fm.packet->payload);
  EXPECT_EQ(f.role, Role::follower);
  EXPECT_EQ(f.slot, (Vec2{-1.5, 0.75}));
  EXPECT_EQ(f.neighbours, (std::vector<std::string>{"agv1", "agv3"}));
}

TEST(JsonUdp, EncodeParseRoundTripsEveryType) {
  const Envelope e{1, 0, 123456789, 42, {1765684800, 999'999'999}};
  const std::vector<Payload> payloads = {
      PosePacket{Origin::mocap,
                 {BodyState::from_pose("agv1", {1.25, -3.5, 0.75}, Twist{0.5, -0.125}),
                  BodyState::from_pose("agv2", {0, 0, 0})}},
      HeartbeatPacket{"agv1", "ready"},
      CmdVelPacket{"agv1", 0.5, -0.25, 0.5},
      StatePacket{"agv2", BodyState::from_pose("agv1", {2, 3, 1.0}, Twist{0.25, 0})},
      MissionPacket{"agv1", Role::leader, "agv1", {{0, 0}, {10, 0}}, 0.6, std::nullopt, {}},
      MissionPacket{"agv2", Role::follower, "agv1", {}, 0.0, Vec2{-1.5, 0.75}, {"agv1"}},
  };
  for (const Payload& p : payloads) {
    std::string err;
    const std::string text = encode(e, p, &err);
    ASSERT_FALSE(text.empty()) << err;
    const ParseResult r = parse(text);
    ASSERT_TRUE(r.ok()) << r.error << "\n" << text;
    EXPECT_EQ(r.packet->envelope, e);
    EXPECT_EQ(r.packet->payload.index(), p.index()) << type_name(p);
    if (p.index() != 0 && p.index() != 3) {
      EXPECT_TRUE(r.packet->payload == p) << text;  // exact values
    }
  }
  // Poses: positions exact (multiples of 1/8 m survive 1e-6 rounding), yaw within the 1e-9
  // quaternion rounding.
  const auto r = parse(encode(e, payloads[0]));
  const auto& b = std::get<PosePacket>(r.packet->payload).bodies;
  EXPECT_EQ(b[0].position, (Vec3{1.25, -3.5, 0.0}));
  EXPECT_NEAR(b[0].pose2().theta, 0.75, 1e-8);
  EXPECT_EQ(*b[0].velocity, (Twist{0.5, -0.125}));
}

TEST(JsonUdp, EncoderRefusesWhatWouldNotParse) {
  const Envelope e{};
  std::string err;
  EXPECT_TRUE(encode(e, CmdVelPacket{"agv1", std::nan(""), 0, 0.5}, &err).empty());
  EXPECT_EQ(err, "cmd_vel out of range");
  EXPECT_TRUE(encode(e, CmdVelPacket{"agv1", 0, 0, 0.0}, &err).empty());
  EXPECT_TRUE(encode(e, HeartbeatPacket{"", ""}, &err).empty());
  EXPECT_TRUE(encode(e, PosePacket{Origin::self, {}}, &err).empty());
  EXPECT_TRUE(
      encode(Envelope{1, 0, 0, 0, {}}, HeartbeatPacket{"a", ""}, &err).empty());  // session 0
  EXPECT_EQ(err, "session out of range");
  EXPECT_TRUE(encode(e, HeartbeatPacket{std::string("\xff\xfe"), ""}, &err).empty());  // not UTF-8
  EXPECT_NE(err.find("cannot encode"), std::string::npos);
  // A leader mission of 64 waypoints with long coordinates exceeds 1200 bytes.
  MissionPacket big{"agv1", Role::leader, "agv1", {}, 0.6, std::nullopt, {}};
  for (int i = 0; i < 64; ++i) big.waypoints.push_back({-123456.123456, -123456.123456});
  EXPECT_TRUE(encode(e, big, &err).empty());
  EXPECT_NE(err.find("exceeds 1200"), std::string::npos) << err;
}

// How many bodies fit in one datagram. Worst case: 16-byte names, every field negative with five
// integer digits and full precision, the largest envelope integers. Typical indoor case: names
// like "agv12", |x|, |y| < 100 m at 1e-6, z = 0, a yaw-only quaternion, velocity. The doc quotes
// these numbers.
int bodies_that_fit(bool worst, bool velocity) {
  const Envelope e{
      1, 0, kMaxInteger, kMaxInteger, {static_cast<std::int64_t>(kMaxInteger), 999'999'999}};
  PosePacket p{Origin::mocap, {}};
  for (int n = 1;; ++n) {
    BodyState b;
    if (worst) {
      b.name = "vehicle-" + std::to_string(10000000 + n);  // 16 bytes
      b.position = {-12345.123457, -12345.123457, -12345.123457};
      b.orientation = {-0.123456789, -0.123456789, -0.123456789, -0.976870137};  // norm 1 to 1e-9
      if (velocity) b.velocity = Twist{-12.123457, -12.123457};
    } else {
      b = BodyState::from_pose("agv" + std::to_string(10 + n), {-12.345678, -23.456789, -2.345678});
      if (velocity) b.velocity = Twist{-0.123456, -1.234567};
    }
    p.bodies.push_back(b);
    std::string err;
    if (encode(e, p, &err).empty()) {
      EXPECT_NE(err.find("exceeds"), std::string::npos) << err;
      return n - 1;
    }
  }
}

TEST(JsonUdp, BodiesPerDatagram) {
  EXPECT_EQ(bodies_that_fit(true, true), 4);
  EXPECT_EQ(bodies_that_fit(true, false), 5);
  EXPECT_EQ(bodies_that_fit(false, true), 5);
  EXPECT_EQ(bodies_that_fit(false, false), 7);
}

// A leader's mission: how many waypoints of the form (-123.456789, -123.456789) fit (the doc
// says 29; a 64-waypoint path must be shortened or will not be sent).
TEST(JsonUdp, WaypointsPerMission) {
  MissionPacket m{"agv1", Role::leader, "agv1", {}, 0.6, std::nullopt, {}};
  const Envelope e{1, 0, 4127093, 17, {1765684800, 250000000}};
  int fit = 0;
  for (;;) {
    m.waypoints.push_back({-123.456789, -123.456789});
    if (encode(e, m).empty()) break;
    ++fit;
  }
  EXPECT_EQ(fit, 29);
}

TEST(JsonUdp, UnknownFieldsAreIgnored) {
  const ParseResult r = parse(
      envelope("heartbeat") +
      R"("vehicle":"agv1","battery":{"volts":12.1,"nested":[1,[2,{"x":null}]]},"z_extra":true})");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(std::get<HeartbeatPacket>(r.packet->payload).vehicle, "agv1");
  const ParseResult b = parse(pose_with(
      R"({"name":"a","position":{"x":1,"y":2,"covariance":[0,0]},"orientation":{"x":0,"y":0,"z":0,"w":1},"colour":"red"})"));
  ASSERT_TRUE(b.ok()) << b.error;
}

/// A heartbeat of vehicle "a" whose envelope has `header` (session, seq, stamp) after its type.
std::string heartbeat_with_header(const std::string& header) {
  return R"({"proto":"agv-udp","ver":"1.0","type":"heartbeat",)" + header + R"(,"vehicle":"a"})";
}

TEST(JsonUdp, RejectsVersionsAndEnvelopes) {
  const struct {
    std::string datagram;
    std::string error;
  } cases[] = {
      {envelope("heartbeat", "2.0") + R"("vehicle":"a"})",
       "ver: unsupported major version 2.0 (this station speaks 1.x)"},
      {envelope("heartbeat", "0.9") + R"("vehicle":"a"})",
       "ver: unsupported major version 0.9 (this station speaks 1.x)"},
      {envelope("heartbeat", "1") + R"("vehicle":"a"})", "ver: must be \"MAJOR.MINOR\""},
      {envelope("heartbeat", "1.x") + R"("vehicle":"a"})", "ver: must be \"MAJOR.MINOR\""},
      {R"({"proto":"ros","ver":"1.0"})", "proto: not \"agv-udp\""},
      {R"({"ver":"1.0"})", "proto: missing"},
      {envelope("teleport") + R"("vehicle":"a"})", "type: unknown packet type \"teleport\""},
      {heartbeat_with_header(R"("session":0,"seq":1,"stamp":{"sec":0,"nsec":0})"),
       "session: out of range [1, 9007199254740991]"},
      {heartbeat_with_header(R"("session":1,"seq":-1,"stamp":{"sec":0,"nsec":0})"),
       "seq: must not be negative"},
      {heartbeat_with_header(R"("session":1,"seq":1.0,"stamp":{"sec":0,"nsec":0})"),
       "seq: must be an integer"},
      {heartbeat_with_header(R"("session":1,"seq":9007199254740992,"stamp":{"sec":0,"nsec":0})"),
       "seq: out of range [0, 9007199254740991]"},
      {heartbeat_with_header(R"("session":1,"seq":1,"stamp":{"sec":0,"nsec":1000000000})"),
       "stamp.nsec: out of range [0, 999999999]"},
      {heartbeat_with_header(R"("session":1,"seq":1,"stamp":[0,0])"), "stamp: must be an object"},
  };
  for (const auto& c : cases) EXPECT_EQ(error_of(c.datagram), c.error) << c.datagram;
}

TEST(JsonUdp, RejectsHostileInput) {
  EXPECT_EQ(error_of(""), "not valid JSON (or not UTF-8)");
  EXPECT_EQ(error_of("{\"proto\":"), "not valid JSON (or not UTF-8)");
  EXPECT_EQ(error_of("[1,2,3]"), "packet must be a JSON object");
  EXPECT_EQ(error_of("null"), "packet must be a JSON object");
  // NaN / infinity are not JSON; a literal beyond double range is refused by the JSON parser.
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":NaN,"omega":0,"ttl":0.5})"),
            "not valid JSON (or not UTF-8)");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":1e400,"omega":0,"ttl":0.5})"),
            "not valid JSON (or not UTF-8)");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":1e300,"omega":0,"ttl":0.5})"),
            "v: out of range [-100, 100]");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":"1","omega":0,"ttl":0.5})"),
            "v: must be a number");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":true,"omega":0,"ttl":0.5})"),
            "v: must be a number");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":1,"omega":0,"ttl":0})"),
            "ttl: must be > 0");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":"a","v":1,"omega":0})"), "ttl: missing");
  EXPECT_EQ(error_of(envelope("cmd_vel") + R"("vehicle":7,"v":1,"omega":0,"ttl":1})"),
            "vehicle: must be a string");
  EXPECT_EQ(error_of(envelope("heartbeat") + R"("vehicle":""})"), "vehicle: must not be empty");
  EXPECT_EQ(error_of(envelope("heartbeat") + R"("vehicle":")" + std::string(65, 'a') + "\"}"),
            "vehicle: longer than 64 bytes");
  // Bad UTF-8 inside a string, and a lone surrogate escape.
  EXPECT_EQ(error_of(envelope("heartbeat") + "\"vehicle\":\"a\xc3\x28\"}"),
            "not valid JSON (or not UTF-8)");
  EXPECT_EQ(error_of(envelope("heartbeat") + R"("vehicle":"\ud800"})"),
            "not valid JSON (or not UTF-8)");
  // Nesting is bounded like every document the server parses (kMaxJsonDepth = 64 levels): 64
  // levels in all pass (the ignored field), 65 and more are refused before parsing.
  const auto nested = [](std::size_t levels) {
    return envelope("heartbeat") + R"("vehicle":"a","x":)" + std::string(levels, '[') +
           std::string(levels, ']') + "}";
  };
  EXPECT_TRUE(parse(nested(63)).ok());
  const std::string deep = nested(500);
  ASSERT_LE(deep.size(), kMaxDatagram);
  EXPECT_EQ(error_of(nested(64)), "nested deeper than 64 levels");
  EXPECT_EQ(error_of(deep), "nested deeper than 64 levels");
  EXPECT_EQ(error_of(std::string(600, '[') + std::string(600, ']')),
            "nested deeper than 64 levels");
  // Over the datagram limit: rejected before parsing.
  const std::string big =
      envelope("heartbeat") + R"("vehicle":"a","pad":")" + std::string(1200, ' ') + "\"}";
  EXPECT_EQ(error_of(big), "datagram of " + std::to_string(big.size()) + " bytes (max 1200)");
  // Embedded NUL bytes.
  EXPECT_FALSE(parse(std::string("{\"proto\"\0:1}", 12)).ok());
}

TEST(JsonUdp, RejectsBadBodies) {
  EXPECT_EQ(error_of(envelope("pose") + R"("bodies":[]})"),
            "bodies: must be an array of 1..32 bodies");
  EXPECT_EQ(error_of(envelope("pose") + R"("bodies":{}})"),
            "bodies: must be an array of 1..32 bodies");
  EXPECT_EQ(error_of(envelope("pose") + R"("x":1})"), "bodies: missing");
  EXPECT_EQ(error_of(pose_with("3")), "bodies[0]: must be an object");
  EXPECT_EQ(error_of(pose_with(kBody + "," + kBody)), "bodies[1].name: repeats \"agv1\"");
  EXPECT_EQ(error_of(pose_with(
                R"({"name":"a","position":{"x":0},"orientation":{"x":0,"y":0,"z":0,"w":1}})")),
            "bodies[0].position.y: missing");
  EXPECT_EQ(
      error_of(pose_with(
          R"({"name":"a","position":{"x":2e6,"y":0},"orientation":{"x":0,"y":0,"z":0,"w":1}})")),
      "bodies[0].position.x: out of range [-1e+06, 1e+06]");
  EXPECT_EQ(
      error_of(pose_with(
          R"({"name":"a","position":{"x":0,"y":0},"orientation":{"x":0,"y":0,"z":0,"w":0.5}})")),
      "bodies[0].orientation: not a unit quaternion (norm 0.5)");
  EXPECT_EQ(error_of(pose_with(
                R"({"name":"a","position":{"x":0,"y":0},"orientation":{"x":0,"y":0,"z":0}})")),
            "bodies[0].orientation.w: missing");
  EXPECT_EQ(
      error_of(pose_with(
          R"({"name":"a","position":{"x":0,"y":0},"orientation":{"x":0,"y":0,"z":0,"w":1},"velocity":{"v":1}})")),
      "bodies[0].velocity.omega: missing");
  EXPECT_EQ(error_of(envelope("pose") + R"("frame":"ned","bodies":[)" + kBody + "]}"),
            "frame: must be \"enu\"");
  EXPECT_EQ(error_of(envelope("pose") + R"("origin":"gps","bodies":[)" + kBody + "]}"),
            "origin: must be \"self\" or \"mocap\"");
  EXPECT_EQ(
      error_of(envelope("mission") + R"("vehicle":"a","role":"leader","leader":"a","speed":0.5})"),
      "waypoints: a leader's mission needs waypoints and a speed > 0");
  EXPECT_EQ(error_of(envelope("mission") + R"("vehicle":"b","role":"follower","leader":"a"})"),
            "slot: missing (a follower needs its slot)");
  EXPECT_EQ(error_of(envelope("mission") + R"("vehicle":"b","role":"boss","leader":"a"})"),
            "role: must be \"leader\" or \"follower\"");
  EXPECT_EQ(
      error_of(
          envelope("mission") +
          R"("vehicle":"b","role":"follower","leader":"a","slot":{"x":0,"y":1},"neighbours":[""]})"),
      "neighbours[0]: must be a name of 1..64 bytes");
}

std::vector<std::string> doc_examples() {
  std::ifstream in(kDocPath);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  std::vector<std::string> out;
  const std::regex fence("```json\\n([\\s\\S]*?)```");
  for (auto it = std::sregex_iterator(doc.begin(), doc.end(), fence); it != std::sregex_iterator();
       ++it)
    out.push_back((*it)[1].str());
  return out;
}

TEST(JsonUdp, EveryDocExampleParses) {
  const auto examples = doc_examples();
  ASSERT_GE(examples.size(), 7u) << kDocPath;
  std::set<std::string> types;
  for (const auto& ex : examples) {
    const ParseResult r = parse(ex);
    ASSERT_TRUE(r.ok()) << r.error << "\n" << ex;
    types.insert(type_name(r.packet->payload));
  }
  EXPECT_EQ(types, (std::set<std::string>{"pose", "heartbeat", "cmd_vel", "state", "mission"}));
}

// The schema and the parser agree on the doc's examples and a set of valid / invalid packets
// (python3 + jsonschema, when installed). Known differences the schema cannot express are not in
// the set: the 1200-byte limit, byte (not character) name lengths, the quaternion norm, repeated
// body names, and `1.0` as an integer (2020-12 counts it as an integer).
TEST(JsonUdp, SchemaAgreesWithParser) {
  std::vector<std::string> cases = doc_examples();
  const std::vector<std::string> more = {
      envelope("heartbeat", "1.3") + R"("vehicle":"a","unknown":[1]})",
      envelope("heartbeat", "2.0") + R"("vehicle":"a"})",
      envelope("heartbeat") + R"("vehicle":""})",
      envelope("teleport") + R"("vehicle":"a"})",
      envelope("cmd_vel") + R"("vehicle":"a","v":1,"omega":0,"ttl":0})",
      envelope("cmd_vel") + R"("vehicle":"a","v":101,"omega":0,"ttl":1})",
      envelope("cmd_vel") + R"("vehicle":"a","v":"1","omega":0,"ttl":1})",
      envelope("cmd_vel") + R"("vehicle":"a","v":1,"omega":0})",
      envelope("pose") + R"("bodies":[]})",
      pose_with(kBody),
      pose_with(R"({"name":"a","position":{"x":0},"orientation":{"x":0,"y":0,"z":0,"w":1}})"),
      envelope("pose") + R"("frame":"ned","bodies":[)" + kBody + "]}",
      envelope("state") + R"("vehicle":"b","body":)" + kBody + "}",
      envelope("state") + R"("vehicle":"b"})",
      envelope("mission") + R"("vehicle":"a","role":"leader","leader":"a","speed":0.5})",
      envelope("mission") +
          R"("vehicle":"a","role":"leader","leader":"a","waypoints":[{"x":1,"y":1}],"speed":0})",
      envelope("mission") + R"("vehicle":"b","role":"follower","leader":"a"})",
      envelope("mission") + R"("vehicle":"b","role":"follower","leader":"a","slot":{"x":0,"y":1}})",
      R"({"proto":"agv-udp","ver":"1.0","type":"heartbeat","session":0,"seq":1,"stamp":{"sec":0,"nsec":0},"vehicle":"a"})",
      R"({"proto":"agv-udp","ver":"1.0","type":"heartbeat","session":1,"seq":-1,"stamp":{"sec":0,"nsec":0},"vehicle":"a"})",
      R"({"proto":"agv-udp","ver":"1.0","type":"heartbeat","session":1,"seq":1,"stamp":{"sec":0},"vehicle":"a"})",
  };
  cases.insert(cases.end(), more.begin(), more.end());
  const auto dir = std::filesystem::temp_directory_path() /
                   ("agv-json-schema-" + std::to_string(reinterpret_cast<std::uintptr_t>(&cases)));
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "cases.json");
    f << nlohmann::json(cases).dump();
  }
  const std::string script =
      "import json,sys\n"
      "try:\n"
      "  import jsonschema\n"
      "except ImportError:\n"
      "  print('skip'); sys.exit(0)\n"
      "s=json.load(open(sys.argv[1]))\n"
      "jsonschema.Draft202012Validator.check_schema(s)\n"
      "v=jsonschema.Draft202012Validator(s)\n"
      "print(''.join('1' if v.is_valid(json.loads(c)) else '0' for c in "
      "json.load(open(sys.argv[2]))))\n";
  {
    std::ofstream f(dir / "check.py");
    f << script;
  }
  const std::string cmd = "python3 " + (dir / "check.py").string() + " " + kSchemaPath + " " +
                          (dir / "cases.json").string() + " > " + (dir / "out.txt").string();
  const int rc = std::system(cmd.c_str());
  std::ifstream out(dir / "out.txt");
  std::string verdicts;
  out >> verdicts;
  std::filesystem::remove_all(dir);
  if (rc != 0 && verdicts.empty())
    GTEST_SKIP() << "python3 not available";  // one python start: slow under load
  ASSERT_EQ(rc, 0);
  if (verdicts == "skip") GTEST_SKIP() << "python3 has no jsonschema";
  ASSERT_EQ(verdicts.size(), cases.size());
  int valid = 0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const ParseResult r = parse(cases[i]);
    valid += r.ok();
    EXPECT_EQ(verdicts[i] == '1', r.ok())
        << "case " << i << ": " << cases[i] << "\nparser: " << r.error;
  }
  EXPECT_EQ(valid, 7 + 4);  // the doc's 7 examples + 4 valid ones above
}

TEST(SequenceTracker, ReportsEveryCase) {
  SequenceTracker t;
  EXPECT_EQ(t.observe(5, 10).verdict, SeqVerdict::first);
  EXPECT_EQ(t.observe(5, 11).verdict, SeqVerdict::ok);
  EXPECT_EQ(t.observe(5, 11).verdict, SeqVerdict::duplicate);
  const SeqResult gap = t.observe(5, 15);  // 12, 13, 14 missing
  EXPECT_EQ(gap.verdict, SeqVerdict::lost);
  EXPECT_EQ(gap.lost, 3u);
  EXPECT_TRUE(gap.accept());
  EXPECT_EQ(t.counters().lost, 3u);
  const SeqResult late = t.observe(5, 13);  // fills one gap
  EXPECT_EQ(late.verdict, SeqVerdict::reordered);
  EXPECT_FALSE(late.accept());
  EXPECT_EQ(t.counters().lost, 2u);
  EXPECT_EQ(t.observe(5, 13).verdict, SeqVerdict::duplicate);  // the late one again
  EXPECT_EQ(t.observe(5, 10).verdict, SeqVerdict::duplicate);  // the very first
  EXPECT_EQ(t.observe(5, 15 + 64).verdict, SeqVerdict::lost);  // 63 lost; the window slides past 15
  EXPECT_EQ(t.observe(5, 15).verdict, SeqVerdict::reordered);  // beyond the window: dropped
  // The sender restarts (new session, seq from 0): accepted, reset.
  const SeqResult restart = t.observe(99, 0);
  EXPECT_EQ(restart.verdict, SeqVerdict::restarted);
  EXPECT_TRUE(restart.accept());
  EXPECT_EQ(t.session(), 99u);
  EXPECT_EQ(t.observe(99, 1).verdict, SeqVerdict::ok);
  // A straggler of the old session after the restart: dropped, no second "restart".
  EXPECT_EQ(t.observe(5, 80).verdict, SeqVerdict::reordered);
  EXPECT_EQ(t.observe(99, 2).verdict, SeqVerdict::ok);
  const SeqCounters& c = t.counters();
  EXPECT_EQ(c.accepted, 7u);  // 10, 11, 15, 79, restart 0, 1, 2
  EXPECT_EQ(c.lost, 2u + 63u);
  EXPECT_EQ(c.duplicates, 3u);
  EXPECT_EQ(c.reordered, 3u);  // 13, 15 (too old), old-session 80
  EXPECT_EQ(c.restarts, 1u);
}

TEST(JsonUdp, SplitHostPort) {
  std::string h;
  unsigned short p = 0;
  ASSERT_TRUE(split_host_port("127.0.0.1:14560", &h, &p));
  EXPECT_EQ(h, "127.0.0.1");
  EXPECT_EQ(p, 14560);
  ASSERT_TRUE(split_host_port("[::1]:0", &h, &p));
  EXPECT_EQ(h, "::1");
  EXPECT_EQ(p, 0);
  EXPECT_FALSE(split_host_port("[::1]:0", &h, &p, false));
  EXPECT_FALSE(split_host_port("::1:80", &h, &p));
  EXPECT_FALSE(split_host_port("host:65536", &h, &p));
  EXPECT_FALSE(split_host_port("host", &h, &p));
  EXPECT_FALSE(split_host_port(":80", &h, &p));
  EXPECT_FALSE(split_host_port("h:8x", &h, &p));
}

}  // namespace
}  // namespace agv::json_udp
