// MAVLink codec: the golden frames of MAVLINK.md §1.8 (produced by node-mavlink 2.3.0), hostile
// datagrams with their exact counters, and every sign of the ENU <-> NED conversions.
#include "server/link/mavlink/mavlink.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace agv::mavlink;
using Bytes = std::vector<std::uint8_t>;
constexpr double kPi = std::numbers::pi;

Bytes hex(const std::string& s) {
  Bytes out;
  std::istringstream is(s);
  std::string tok;
  while (is >> tok) out.push_back(static_cast<std::uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}
Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// §1.8, verbatim.
const Bytes kHeartbeatV2 =
    hex("fd 09 00 00 00 ff be 00 00 00 00 00 00 00 06 08 00 00 03 5c 2b");
const Bytes kHeartbeatV1 = hex("fe 09 00 ff be 00 00 00 00 00 06 08 00 00 03 28 42");
const Bytes kCommandAck = hex("fd 02 00 00 07 01 01 4d 00 00 90 01 42 b1");
const Bytes kCommandLong = hex(
    "fd 20 00 00 02 ff be 4c 00 00 00 00 80 3f 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 "
    "00 00 00 00 00 00 00 00 90 01 01 01 42 db");
const Bytes kLocalPosition = hex(
    "fd 14 00 00 2a 01 01 20 00 00 40 e2 01 00 00 00 c0 3f 00 00 10 c0 00 00 00 00 00 00 00 3f "
    "59 21");
const Bytes kSetPositionTarget = hex(
    "fd 35 00 00 01 ff be 54 00 00 e8 03 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 3f "
    "00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 cd cc 4c 3e e7 05 "
    "01 01 08 e4 38");

Heartbeat gcs_heartbeat() {
  Heartbeat hb;
  hb.type = 6;       // MAV_TYPE_GCS
  hb.autopilot = 8;  // MAV_AUTOPILOT_INVALID
  return hb;
}

// Re-computes the CRC of a v2 frame in place (after editing its header), given CRC_EXTRA.
void fix_crc_v2(Bytes& f, std::uint8_t crc_extra) {
  const std::size_t len = f[1];
  std::uint16_t crc = crc16_mcrf4xx(std::span<const std::uint8_t>(f).subspan(1, 9 + len));
  crc = crc_accumulate(crc_extra, crc);
  f[10 + len] = static_cast<std::uint8_t>(crc & 0xFF);
  f[11 + len] = static_cast<std::uint8_t>(crc >> 8);
}

std::vector<Frame> parse(Parser& p, const Bytes& d) { return p.parse_datagram(d); }

// ---- CRC ------------------------------------------------------------------------------------

TEST(MavlinkCrc, CheckValueOf123456789Is0x6F91) {
  const std::string s = "123456789";
  const Bytes b(s.begin(), s.end());
  EXPECT_EQ(crc16_mcrf4xx(b), 0x6F91);
}

TEST(MavlinkCrc, TableMatchesSpec) {
  // §1.6: id, CRC_EXTRA, MIN_LEN, LEN.
  struct Row { std::uint32_t id; int extra, min_len, len; };
  for (const Row r : {Row{0, 50, 9, 9}, Row{1, 124, 31, 43}, Row{30, 39, 28, 28},
                      Row{32, 185, 28, 28}, Row{33, 104, 28, 28}, Row{69, 243, 11, 30},
                      Row{76, 152, 33, 33}, Row{77, 143, 3, 10}, Row{84, 143, 53, 53},
                      Row{85, 140, 51, 51}, Row{331, 91, 230, 233},
                      // Mission protocol: MAGIC_NUMBER and PAYLOAD_LENGTH of mavlink-mappings'
                      // common.js (node-mavlink 2.3.0); MIN_LEN = offset of the first extension.
                      Row{40, 230, 4, 5}, Row{42, 28, 2, 18}, Row{44, 221, 4, 9}, Row{46, 11, 2, 2},
                      Row{47, 153, 3, 8}, Row{51, 196, 4, 5}, Row{73, 38, 37, 38},
                      // EKF origin: SET_GPS_GLOBAL_ORIGIN / GPS_GLOBAL_ORIGIN, same source.
                      Row{48, 41, 13, 21}, Row{49, 39, 12, 20}}) {
    const MessageInfo* info = find_message_info(r.id);
    ASSERT_NE(info, nullptr) << r.id;
    EXPECT_EQ(info->crc_extra, r.extra) << r.id;
    EXPECT_EQ(info->min_len, r.min_len) << r.id;
    EXPECT_EQ(info->len, r.len) << r.id;
  }
  EXPECT_EQ(find_message_info(2), nullptr);
  EXPECT_EQ(find_message_info(0xFFFFFF), nullptr);
}

// ---- Golden frames: encode byte-exact ---------------------------------------------------------

TEST(MavlinkGolden, HeartbeatV2EncodesByteExact) {
  EXPECT_EQ(encode(gcs_heartbeat(), 255, 190, 0), kHeartbeatV2);
}

TEST(MavlinkGolden, HeartbeatV1EncodesByteExact) {
  EXPECT_EQ(encode(gcs_heartbeat(), 255, 190, 0, Version::v1), kHeartbeatV1);
}

TEST(MavlinkGolden, CommandAckTruncatedBelowMinLen) {
  CommandAck ack;
  ack.command = 400;  // 0x0190 -> 90 01; result 0 and all extensions zero are truncated: len 2
  ack.result = 0;
  EXPECT_EQ(encode(ack, 1, 1, 7), kCommandAck);
}

TEST(MavlinkGolden, CommandLongArmEncodesByteExact) {
  CommandLong cmd;
  cmd.param[0] = 1.0F;  // 00 00 80 3f
  cmd.command = 400;
  cmd.target_system = 1;
  cmd.target_component = 1;
  cmd.confirmation = 0;  // the trailing zero is truncated: len 32
  EXPECT_EQ(encode(cmd, 255, 190, 2), kCommandLong);
}

TEST(MavlinkGolden, LocalPositionNedEncodesByteExact) {
  LocalPositionNed lp;
  lp.time_boot_ms = 123456;
  lp.x = 1.5F;
  lp.y = -2.25F;
  lp.vx = 0.5F;  // vy, vz zero: truncated to len 20
  EXPECT_EQ(encode(lp, 1, 1, 42), kLocalPosition);
}

TEST(MavlinkGolden, SetPositionTargetEncodesByteExact) {
  SetPositionTargetLocalNed sp;
  sp.time_boot_ms = 1000;
  sp.vx = 0.5F;
  sp.yaw_rate = 0.2F;
  sp.type_mask = 1511;
  sp.target_system = 1;
  sp.target_component = 1;
  sp.coordinate_frame = 8;
  EXPECT_EQ(encode(sp, 255, 190, 1), kSetPositionTarget);
}

// ---- Golden frames: decode to the documented fields -------------------------------------------

TEST(MavlinkGolden, HeartbeatV2Decodes) {
  Parser p;
  const auto frames = parse(p, kHeartbeatV2);
  ASSERT_EQ(frames.size(), 1U);
  const auto& h = frames[0].header;
  EXPECT_EQ(h.version, Version::v2);
  EXPECT_EQ(h.sysid, 255);
  EXPECT_EQ(h.compid, 190);
  EXPECT_EQ(h.seq, 0);
  EXPECT_EQ(h.msgid, 0U);
  const auto* hb = std::get_if<Heartbeat>(&frames[0].message);
  ASSERT_NE(hb, nullptr);
  EXPECT_EQ(*hb, gcs_heartbeat());
  EXPECT_EQ(hb->mavlink_version, 3);
  EXPECT_EQ(p.stats().frames_ok, 1U);
  EXPECT_EQ(p.stats().garbage_bytes, 0U);
  EXPECT_EQ(p.stats().truncated, 0U);  // 9 = LEN
}

TEST(MavlinkGolden, HeartbeatV1Decodes) {
  Parser p;
  const auto frames = parse(p, kHeartbeatV1);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].header.version, Version::v1);
  EXPECT_EQ(frames[0].header.sysid, 255);
  EXPECT_EQ(frames[0].header.compid, 190);
  EXPECT_EQ(std::get<Heartbeat>(frames[0].message), gcs_heartbeat());
  EXPECT_EQ(p.stats().v1_frames, 1U);
}

TEST(MavlinkGolden, CommandAckDecodesZeroFilled) {
  Parser p;
  const auto frames = parse(p, kCommandAck);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].header.len, 2);
  EXPECT_EQ(frames[0].header.seq, 7);
  const auto& ack = std::get<CommandAck>(frames[0].message);
  EXPECT_EQ(ack.command, 400);
  EXPECT_EQ(ack.result, 0);
  EXPECT_EQ(ack.progress, 0);
  EXPECT_EQ(ack.result_param2, 0);
  EXPECT_EQ(p.stats().truncated, 1U);  // 2 < LEN 10
}

TEST(MavlinkGolden, CommandLongDecodes) {
  Parser p;
  const auto frames = parse(p, kCommandLong);
  ASSERT_EQ(frames.size(), 1U);
  const auto& cmd = std::get<CommandLong>(frames[0].message);
  EXPECT_EQ(cmd.param[0], 1.0F);
  for (std::size_t i = 1; i < 7; ++i) EXPECT_EQ(cmd.param[i], 0.0F);
  EXPECT_EQ(cmd.command, 400);
  EXPECT_EQ(cmd.target_system, 1);
  EXPECT_EQ(cmd.target_component, 1);
  EXPECT_EQ(cmd.confirmation, 0);
}

TEST(MavlinkGolden, LocalPositionNedDecodes) {
  Parser p;
  const auto frames = parse(p, kLocalPosition);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].header.seq, 42);
  const auto& lp = std::get<LocalPositionNed>(frames[0].message);
  EXPECT_EQ(lp.time_boot_ms, 123456U);
  EXPECT_EQ(lp.x, 1.5F);
  EXPECT_EQ(lp.y, -2.25F);
  EXPECT_EQ(lp.z, 0.0F);
  EXPECT_EQ(lp.vx, 0.5F);
  EXPECT_EQ(lp.vy, 0.0F);
  EXPECT_EQ(lp.vz, 0.0F);
}

TEST(MavlinkGolden, SetPositionTargetDecodes) {
  Parser p;
  const auto frames = parse(p, kSetPositionTarget);
  ASSERT_EQ(frames.size(), 1U);
  const auto& sp = std::get<SetPositionTargetLocalNed>(frames[0].message);
  EXPECT_EQ(sp.time_boot_ms, 1000U);
  EXPECT_EQ(sp.vx, 0.5F);
  EXPECT_EQ(sp.yaw_rate, 0.2F);
  EXPECT_EQ(sp.type_mask, 1511);
  EXPECT_EQ(sp.target_system, 1);
  EXPECT_EQ(sp.target_component, 1);
  EXPECT_EQ(sp.coordinate_frame, 8);
}

TEST(MavlinkGolden, AllGoldenFramesInOneDatagram) {
  Parser p;
  const Bytes d = cat({kHeartbeatV2, kHeartbeatV1, kCommandAck, kCommandLong, kLocalPosition,
                       kSetPositionTarget});
  const auto frames = parse(p, d);
  ASSERT_EQ(frames.size(), 6U);
  EXPECT_EQ(frames[5].header.msgid, msgid::kSetPositionTargetLocalNed);
  EXPECT_EQ(p.stats().frames_ok, 6U);
  EXPECT_EQ(p.stats().garbage_bytes, 0U);
  EXPECT_EQ(p.stats().crc_errors, 0U);
}

// ---- Round trips ------------------------------------------------------------------------------

TEST(MavlinkRoundTrip, AttitudeSysStatusOdometry) {
  Attitude att{123, 0.1F, -0.2F, 3.0F, 0.01F, -0.02F, 0.5F};
  SysStatus st;
  st.voltage_battery = 12600;
  st.current_battery = 250;
  st.errors_count = {1, 2, 3, 4};
  st.battery_remaining = 87;
  st.onboard_control_sensors_health_extended = 0xA5A5A5A5;  // last ext field: full length 43
  Odometry od;
  od.time_usec = 0x0102030405060708ULL;
  od.x = 1.0F;
  od.y = -2.0F;
  od.q = {0.7071F, 0.0F, 0.0F, 0.7071F};
  od.yawspeed = -0.3F;
  od.pose_covariance[0] = std::nanf("");
  od.velocity_covariance[20] = 0.25F;
  od.frame_id = 20;
  od.child_frame_id = 12;
  od.reset_counter = 3;
  od.estimator_type = 6;
  od.quality = -1;  // the very last byte: 0xFF, so the frame carries all 233 bytes

  const Bytes d = cat({encode(att, 1, 1, 0), encode(st, 1, 1, 1), encode(od, 1, 197, 0)});
  Parser p;
  const auto frames = parse(p, d);
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(std::get<Attitude>(frames[0].message), att);
  EXPECT_EQ(frames[1].header.len, 43);
  EXPECT_EQ(std::get<SysStatus>(frames[1].message), st);
  EXPECT_EQ(frames[2].header.len, 233);
  const auto& o = std::get<Odometry>(frames[2].message);
  EXPECT_EQ(o.time_usec, od.time_usec);
  EXPECT_EQ(o.x, 1.0F);
  EXPECT_EQ(o.y, -2.0F);
  EXPECT_EQ(o.q, od.q);
  EXPECT_EQ(o.yawspeed, -0.3F);
  EXPECT_TRUE(std::isnan(o.pose_covariance[0]));
  EXPECT_EQ(o.velocity_covariance[20], 0.25F);
  EXPECT_EQ(o.frame_id, 20);
  EXPECT_EQ(o.child_frame_id, 12);
  EXPECT_EQ(o.reset_counter, 3);
  EXPECT_EQ(o.estimator_type, 6);
  EXPECT_EQ(o.quality, -1);
  EXPECT_EQ(p.stats().lost, 0U);
}

TEST(MavlinkRoundTrip, OdometryCannotGoOverV1) {
  EXPECT_TRUE(encode(Odometry{}, 1, 1, 0, Version::v1).empty());
}

TEST(MavlinkRoundTrip, V1SendsBaseLengthUntruncated) {
  CommandAck ack;
  ack.command = 400;
  ack.progress = 50;  // an extension: not sent over v1
  const Bytes f = encode(ack, 1, 1, 0, Version::v1);
  ASSERT_EQ(f.size(), 6U + 3U + 2U);  // MIN_LEN 3, result 0 kept
  EXPECT_EQ(f[1], 3);
  Parser p;
  const auto frames = parse(p, f);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(std::get<CommandAck>(frames[0].message).progress, 0);
}

TEST(MavlinkRoundTrip, RawMessageOfKnownIdWithoutStruct) {
  RawMessage raw;
  raw.msgid = msgid::kGlobalPositionInt;
  raw.len = 28;
  for (std::size_t i = 0; i < 28; ++i) raw.payload[i] = static_cast<std::uint8_t>(i + 1);
  Parser p;
  const auto frames = parse(p, encode(raw, 1, 1, 0));
  ASSERT_EQ(frames.size(), 1U);
  const auto& got = std::get<RawMessage>(frames[0].message);
  EXPECT_EQ(got.msgid, msgid::kGlobalPositionInt);
  EXPECT_EQ(got.len, 28);
  EXPECT_EQ(got.payload[27], 28);
  // An id without CRC_EXTRA cannot be encoded.
  raw.msgid = 2;
  EXPECT_TRUE(encode(raw, 1, 1, 0).empty());
}

TEST(MavlinkRoundTrip, EncodeIntoSmallBufferFails) {
  std::array<std::uint8_t, 20> small{};
  EXPECT_EQ(encode(gcs_heartbeat(), 255, 190, 0, small), 0U);  // needs 21
  std::array<std::uint8_t, 21> exact{};
  EXPECT_EQ(encode(gcs_heartbeat(), 255, 190, 0, exact), 21U);
}

// ---- Hostile datagrams ------------------------------------------------------------------------

TEST(MavlinkHostile, BadCrcCountedAndWholeFrameIsGarbage) {
  Bytes f = kHeartbeatV2;
  f[14] ^= 0x01;  // type 6 -> 7
  Parser p;
  EXPECT_TRUE(parse(p, f).empty());
  EXPECT_EQ(p.stats().crc_errors, 1U);
  EXPECT_EQ(p.stats().frames_ok, 0U);
  // The magic is rejected, then the 20 other bytes hold no 0xFD/0xFE: all 21 are garbage.
  EXPECT_EQ(p.stats().garbage_bytes, 21U);
}

TEST(MavlinkHostile, WrongCrcExtraIsACrcError) {
  Bytes f = kHeartbeatV2;
  fix_crc_v2(f, 51);  // CRC_EXTRA of HEARTBEAT is 50
  Parser p;
  EXPECT_TRUE(parse(p, f).empty());
  EXPECT_EQ(p.stats().crc_errors, 1U);
}

TEST(MavlinkHostile, TruncatedHeader) {
  const Bytes f(kHeartbeatV2.begin(), kHeartbeatV2.begin() + 8);
  Parser p;
  EXPECT_TRUE(parse(p, f).empty());
  EXPECT_EQ(p.stats().incomplete, 1U);
  EXPECT_EQ(p.stats().garbage_bytes, 8U);
}

TEST(MavlinkHostile, LenBeyondEndOfDatagram) {
  const Bytes f(kHeartbeatV2.begin(), kHeartbeatV2.end() - 1);  // CRC high byte missing
  Parser p;
  EXPECT_TRUE(parse(p, f).empty());
  EXPECT_EQ(p.stats().incomplete, 1U);
  EXPECT_EQ(p.stats().garbage_bytes, 20U);
  // len = 255 on a 30-byte datagram.
  Bytes g = kLocalPosition;
  g[1] = 0xFF;
  Parser q;
  EXPECT_TRUE(parse(q, g).empty());
  EXPECT_EQ(q.stats().incomplete, 1U);
}

TEST(MavlinkHostile, GarbagePrefixAndSuffix) {
  const Bytes d = cat({hex("00 11 22"), kHeartbeatV2, hex("33 44")});
  Parser p;
  const auto frames = parse(p, d);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(std::get<Heartbeat>(frames[0].message), gcs_heartbeat());
  EXPECT_EQ(p.stats().garbage_bytes, 5U);
  EXPECT_EQ(p.stats().frames_ok, 1U);
}

TEST(MavlinkHostile, FalseMagicBeforeRealFrameResyncs) {
  // fd 05 + HEARTBEAT: the false v2 candidate reads incompat = 0xfd (the real magic) -> rejected
  // as bad incompat flags; 05 is garbage; the real frame follows.
  Parser p;
  auto frames = parse(p, cat({hex("fd 05"), kHeartbeatV2}));
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(p.stats().bad_incompat_flags, 1U);
  EXPECT_EQ(p.stats().garbage_bytes, 2U);
  // fe 03 + HEARTBEAT: a v1 candidate of len 3 and msgid = HEARTBEAT byte 3 (0x00, HEARTBEAT):
  // known id, so its CRC is checked and fails.
  Parser q;
  frames = parse(q, cat({hex("fe 03"), kHeartbeatV2}));
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(q.stats().crc_errors, 1U);
  EXPECT_EQ(q.stats().garbage_bytes, 2U);
}

TEST(MavlinkHostile, TwoFramesGluedAndSeqPerLink) {
  Parser p;
  const auto frames = parse(p, cat({kHeartbeatV2, kLocalPosition}));
  ASSERT_EQ(frames.size(), 2U);
  EXPECT_EQ(frames[0].header.sysid, 255);
  EXPECT_EQ(frames[1].header.sysid, 1);
  ASSERT_EQ(p.links().size(), 2U);  // (255,190) and (1,1)
  EXPECT_EQ(p.stats().lost, 0U);    // first frame of each link
}

TEST(MavlinkHostile, V1AcceptedOrRejectedByConfig) {
  Parser p;
  EXPECT_EQ(parse(p, kHeartbeatV1).size(), 1U);
  ParserConfig no_v1;
  no_v1.accept_v1 = false;
  Parser q(no_v1);
  EXPECT_TRUE(parse(q, kHeartbeatV1).empty());
  EXPECT_EQ(q.stats().v1_rejected, 1U);
  EXPECT_EQ(q.stats().frames_ok, 0U);
}

TEST(MavlinkHostile, SignedFrameSkippedWhole) {
  Bytes f = kHeartbeatV2;
  f[2] = kIflagSigned;
  fix_crc_v2(f, 50);
  // link_id, timestamp, sig: 0xFD bytes inside must not be taken for frames.
  const Bytes sig = hex("01 fd fd fd 00 00 00 fd fe fd fe 00 01");
  const Bytes d = cat({f, sig, kLocalPosition});
  Parser p;
  const auto frames = parse(p, d);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].header.msgid, msgid::kLocalPositionNed);
  EXPECT_EQ(p.stats().signed_skipped, 1U);
  EXPECT_EQ(p.stats().garbage_bytes, 0U);
  EXPECT_EQ(p.stats().crc_errors, 0U);
  // Signed but the signature block is cut off: incomplete.
  Parser q;
  EXPECT_TRUE(parse(q, cat({f, hex("01 02 03")})).empty());
  EXPECT_EQ(q.stats().incomplete, 1U);
  EXPECT_EQ(q.stats().signed_skipped, 0U);
}

TEST(MavlinkHostile, UnknownIdSkippedWholeAndCounted) {
  // msgid 0x012345 with a 4-byte payload holding a 0xFD; CRC irrelevant (cannot be checked).
  const Bytes unknown = hex("fd 04 00 00 09 01 01 45 23 01 fd fe fd fe 12 34");
  Parser p;
  const auto frames = parse(p, cat({unknown, kHeartbeatV2}));
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(p.stats().unknown_ids, 1U);
  EXPECT_EQ(p.stats().garbage_bytes, 0U);
  EXPECT_EQ(p.stats().frames_ok, 1U);
}

TEST(MavlinkHostile, UnknownIncompatFlagDropped) {
  Bytes f = kHeartbeatV2;
  f[2] = 0x02;
  fix_crc_v2(f, 50);
  Parser p;
  EXPECT_TRUE(parse(p, f).empty());
  EXPECT_EQ(p.stats().bad_incompat_flags, 1U);
}

TEST(MavlinkHostile, ZeroLengthPayloadZeroFilled) {
  // A HEARTBEAT of len 0: every field, mavlink_version too, decodes as 0.
  Bytes f = hex("fd 00 00 00 05 01 01 00 00 00 00 00");
  fix_crc_v2(f, 50);
  Parser p;
  const auto frames = parse(p, f);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(std::get<Heartbeat>(frames[0].message), (Heartbeat{0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(p.stats().truncated, 1U);
}

TEST(MavlinkHostile, LongerPayloadThanKnownAccepted) {
  // COMMAND_ACK with LEN 10 + 2 bytes of a future extension.
  Bytes f = hex("fd 0c 00 00 00 01 01 4d 00 00 b0 00 04 32 78 56 34 12 ff be aa bb 00 00");
  fix_crc_v2(f, 143);
  Parser p;
  const auto frames = parse(p, f);
  ASSERT_EQ(frames.size(), 1U);
  const auto& ack = std::get<CommandAck>(frames[0].message);
  EXPECT_EQ(ack.command, 176);  // 0x00b0 DO_SET_MODE
  EXPECT_EQ(ack.result, 4);     // FAILED
  EXPECT_EQ(ack.progress, 0x32);
  EXPECT_EQ(ack.result_param2, 0x12345678);
  EXPECT_EQ(ack.target_system, 255);
  EXPECT_EQ(ack.target_component, 190);
  EXPECT_EQ(p.stats().extended, 1U);
}

TEST(MavlinkHostile, SequenceLossPerLink) {
  Parser p;
  const Heartbeat hb = gcs_heartbeat();
  // Link (1,1): 0, 3 (2 lost), 4; link (2,1): 10, 11; then (1,1) wraps 255 -> 0 with 250 lost
  // between 4 and 255.
  for (const auto& [sys, seq] : std::vector<std::pair<int, int>>{
           {1, 0}, {1, 3}, {2, 10}, {1, 4}, {2, 11}, {1, 255}, {1, 0}}) {
    parse(p, encode(hb, static_cast<std::uint8_t>(sys), 1, static_cast<std::uint8_t>(seq)));
  }
  EXPECT_EQ(p.stats().lost, 2U + 250U);
  ASSERT_EQ(p.links().size(), 2U);
  EXPECT_EQ(p.links()[0].lost, 252U);
  EXPECT_EQ(p.links()[0].frames, 5U);
  EXPECT_EQ(p.links()[1].lost, 0U);
  EXPECT_EQ(p.links()[1].frames, 2U);
  EXPECT_EQ(p.stats().datagrams, 7U);
}

TEST(MavlinkHostile, EveryPrefixAndEveryByteFlipIsSafe) {
  // Not an oracle test: under ASan this proves no read out of bounds on any cut or corruption,
  // and checks the accounting invariant: accepted bytes + garbage never exceed the datagram.
  const Bytes d = cat({kHeartbeatV2, kCommandAck, kSetPositionTarget, kHeartbeatV1});
  for (std::size_t cut = 0; cut <= d.size(); ++cut) {
    Parser p;
    const Bytes part(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(cut));
    const auto frames = parse(p, part);
    std::size_t bytes = 0;
    for (const auto& f : frames) {
      bytes += f.header.len + 2U + (f.header.version == Version::v2 ? 10U : 6U);
    }
    EXPECT_LE(bytes + p.stats().garbage_bytes, cut);
  }
  std::size_t total_ok = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    for (const std::uint8_t v : {std::uint8_t{0x00}, std::uint8_t{0xFD}, std::uint8_t{0xFE},
                                 std::uint8_t{0xFF}}) {
      Bytes c = d;
      c[i] = v;
      Parser p;
      total_ok += parse(p, c).size();
      EXPECT_LE(p.stats().frames_ok, 4U);
    }
  }
  EXPECT_GT(total_ok, 0U);
}

// ---- Mission protocol ---------------------------------------------------------------------------
// Golden frames serialized by node-mavlink 2.3.0 (MavLinkProtocolV2.serialize, which truncates
// trailing zero bytes of the payload as MAVLink 2 requires).
const Bytes kMissionCount =  // count 5 to 1/1, from 255/190, seq 3
    hex("fd 04 00 00 03 ff be 2c 00 00 05 00 01 01 2c 89");
const Bytes kMissionItemInt = hex(  // seq 2, NAV_WAYPOINT, LOCAL_NED, x 20000, y -15000, autocontinue
    "fd 25 00 00 04 ff be 49 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 20 4e 00 00 "
    "68 c5 ff ff 00 00 00 00 02 00 10 00 01 01 01 00 01 2e 2e");
const Bytes kMissionRequestInt =  // seq 2 to 255/190, from 1/1, seq 9
    hex("fd 04 00 00 09 01 01 33 00 00 02 00 ff be b8 ba");
const Bytes kMissionAckNoSpace = hex("fd 03 00 00 0a 01 01 2f 00 00 ff be 04 12 88");
const Bytes kMissionAckAccepted = hex("fd 02 00 00 0b 01 01 2f 00 00 ff be 11 fd");  // len 2 < MIN_LEN 3

MissionItemInt golden_item() {
  MissionItemInt it;
  it.x = 20000;   // 2 m north
  it.y = -15000;  // 1.5 m west
  it.seq = 2;
  it.command = cmd::kNavWaypoint;
  it.target_system = 1;
  it.target_component = 1;
  it.frame = frame::kLocalNed;
  it.autocontinue = 1;
  return it;
}

TEST(MavlinkMission, GoldenFramesEncodeByteExact) {
  MissionCount c;
  c.count = 5;
  c.target_system = 1;
  c.target_component = 1;
  EXPECT_EQ(encode(c, 255, 190, 3), kMissionCount);
  EXPECT_EQ(encode(golden_item(), 255, 190, 4), kMissionItemInt);
  MissionRequestInt r;
  r.seq = 2;
  r.target_system = 255;
  r.target_component = 190;
  EXPECT_EQ(encode(r, 1, 1, 9), kMissionRequestInt);
  MissionAck a;
  a.target_system = 255;
  a.target_component = 190;
  a.type = mission_result::kNoSpace;
  EXPECT_EQ(encode(a, 1, 1, 10), kMissionAckNoSpace);
  a.type = mission_result::kAccepted;
  EXPECT_EQ(encode(a, 1, 1, 11), kMissionAckAccepted);
}

TEST(MavlinkMission, GoldenFramesDecodeInOneDatagram) {
  Parser p;
  const auto frames = parse(p, cat({kMissionCount, kMissionItemInt, kMissionRequestInt, kMissionAckNoSpace,
                                    kMissionAckAccepted}));
  ASSERT_EQ(frames.size(), 5U);
  EXPECT_EQ(p.stats().crc_errors, 0U);
  EXPECT_EQ(std::get<MissionCount>(frames[0].message).count, 5);
  EXPECT_EQ(std::get<MissionItemInt>(frames[1].message), golden_item());
  EXPECT_EQ(std::get<MissionRequestInt>(frames[2].message).seq, 2);
  EXPECT_EQ(std::get<MissionAck>(frames[3].message).type, mission_result::kNoSpace);
  const auto& ok = std::get<MissionAck>(frames[4].message);
  EXPECT_EQ(ok.type, 0);  // zero-filled from the truncated payload
  EXPECT_EQ(ok.target_system, 255);
  EXPECT_EQ(ok.target_component, 190);
  EXPECT_EQ(p.stats().truncated, 5U);  // every one: mission_type 0 (and opaque_id 0) cut off
}

template <class T>
void round_trip(const T& m) {
  const auto f = encode(m, 1, 1, 0);
  ASSERT_FALSE(f.empty());
  Parser p;
  const auto got = parse(p, f);
  ASSERT_EQ(got.size(), 1U) << message_id(m);
  EXPECT_EQ(std::get<T>(got[0].message), m) << message_id(m);
  // v1: the base fields only (MIN_LEN bytes, never truncated).
  const auto f1 = encode(m, 1, 1, 0, Version::v1);
  ASSERT_EQ(f1[1], find_message_info(message_id(m))->min_len);
  const auto got1 = parse(p, f1);
  ASSERT_EQ(got1.size(), 1U);
  EXPECT_TRUE(std::holds_alternative<T>(got1[0].message));
}

TEST(MavlinkMission, RoundTripsWithExtensionsV2AndBaseOnlyV1) {
  MissionCount c{300, 7, 1, 2, 0xDEADBEEF};  // mission_type FENCE, opaque id
  MissionAck a{255, 190, mission_result::kInvalidSequence, 1, 0x01020304};
  MissionRequest legacy{65535, 255, 190, 2};
  MissionRequestInt rq{17, 255, 190, 1};
  MissionCurrent cur{4, 9, 2, 1, 11, 12, 13};
  MissionItemReached reached{42};
  MissionItemInt it = golden_item();
  it.param1 = 1.5F;
  it.param2 = -2.25F;
  it.param3 = 1e-3F;
  it.param4 = 90.0F;
  it.x = -2147483647;
  it.y = 2147483647;
  it.z = -0.5F;
  it.seq = 65535;
  it.command = 65000;
  it.current = 1;
  it.mission_type = 2;
  round_trip(c);
  round_trip(a);
  round_trip(legacy);
  round_trip(rq);
  round_trip(cur);
  round_trip(reached);
  round_trip(it);
  Parser p;
  auto one = [&](const Message& m) { return parse(p, encode(m, 1, 1, 0, Version::v1)).at(0).message; };
  EXPECT_EQ(std::get<MissionCount>(one(c)), (MissionCount{300, 7, 1, 0, 0}));
  EXPECT_EQ(std::get<MissionAck>(one(a)), (MissionAck{255, 190, mission_result::kInvalidSequence, 0, 0}));
  EXPECT_EQ(std::get<MissionCurrent>(one(cur)), (MissionCurrent{4, 0, 0, 0, 0, 0, 0}));
  MissionItemInt it1 = it;
  it1.mission_type = 0;
  EXPECT_EQ(std::get<MissionItemInt>(one(it)), it1);
}

TEST(MavlinkMission, TruncatedAndHostilePayloadsAreSafe) {
  // Every payload cut of a MISSION_ITEM_INT (CRC recomputed so that the frame is valid): fields
  // past the cut read 0, nothing reads beyond the payload.
  MissionItemInt it = golden_item();
  it.param1 = 3.0F;
  it.mission_type = 1;
  const Bytes full = encode(it, 255, 190, 0);
  ASSERT_EQ(full[1], 38);
  for (std::size_t len = 0; len <= 38; ++len) {
    Bytes f(full.begin(), full.begin() + 10 + static_cast<std::ptrdiff_t>(len));
    f[1] = static_cast<std::uint8_t>(len);
    f.resize(f.size() + 2);
    fix_crc_v2(f, 38);
    Parser p;
    const auto got = parse(p, f);
    ASSERT_EQ(got.size(), 1U) << len;
    const auto& d = std::get<MissionItemInt>(got[0].message);
    // 3.0F = 00 00 40 40: a cut inside it leaves a tiny non-zero float, so only whole reads are checked.
    if (len >= 4 || len <= 2) {
      EXPECT_EQ(d.param1, len >= 4 ? 3.0F : 0.0F) << len;
    }
    EXPECT_EQ(d.x, len >= 18 ? 20000 : (len == 17 ? 0x20 : 0)) << len;  // 20 4e 00 00, zero-filled
    EXPECT_EQ(d.seq, len >= 29 ? 2 : 0) << len;
    EXPECT_EQ(d.frame, len >= 35 ? 1 : 0) << len;
    EXPECT_EQ(d.mission_type, len >= 38 ? 1 : 0) << len;
    EXPECT_EQ(p.stats().truncated, len < 38 ? 1U : 0U);
  }
  // A payload longer than LEN (a newer dialect's extension): the extra bytes are ignored.
  Bytes longer(full.begin(), full.end() - 2);
  longer[1] = 40;
  longer.push_back(0xAA);
  longer.push_back(0xBB);
  longer.resize(longer.size() + 2);
  fix_crc_v2(longer, 38);
  Parser p;
  const auto got = parse(p, longer);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(std::get<MissionItemInt>(got[0].message), it);
  EXPECT_EQ(p.stats().extended, 1U);
  // A MISSION_COUNT checked with another message's CRC_EXTRA is a CRC error, never a count.
  Bytes wrong = kMissionCount;
  fix_crc_v2(wrong, 196);
  Parser q;
  EXPECT_TRUE(parse(q, wrong).empty());
  EXPECT_EQ(q.stats().crc_errors, 1U);
  // Every cut of the mission datagram and every flipped byte: no crash, never more frames.
  const Bytes d = cat({kMissionCount, kMissionItemInt, kMissionRequestInt, kMissionAckNoSpace});
  for (std::size_t cut = 0; cut <= d.size(); ++cut) {
    Parser r;
    EXPECT_LE(parse(r, Bytes(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(cut))).size(), 4U);
  }
  for (std::size_t i = 0; i < d.size(); ++i) {
    Bytes c = d;
    c[i] ^= 0x5A;
    Parser r;
    EXPECT_EQ(parse(r, c).size(), 3U) << i;  // the hit frame is lost, the three others are found
    EXPECT_GE(r.stats().crc_errors + r.stats().garbage_bytes + r.stats().incomplete + r.stats().unknown_ids, 1U) << i;
  }
}

TEST(MavlinkMission, ResultNames) {
  EXPECT_EQ(mission_result_name(0), "MAV_MISSION_ACCEPTED");
  EXPECT_EQ(mission_result_name(2), "MAV_MISSION_UNSUPPORTED_FRAME");
  EXPECT_EQ(mission_result_name(4), "MAV_MISSION_NO_SPACE");
  EXPECT_EQ(mission_result_name(13), "MAV_MISSION_INVALID_SEQUENCE");
  EXPECT_EQ(mission_result_name(15), "MAV_MISSION_OPERATION_CANCELLED");
  EXPECT_EQ(mission_result_name(200), "MAV_MISSION_RESULT_200");
}

TEST(MavlinkMission, LocalWaypointMissionConvertsEnuToNed) {
  std::string err;
  // ArduPilot: home placeholder first; 3 m east, 4 m north → x_ned 4 m, y_ned 3 m (· 1e4).
  const auto items = local_waypoint_mission({{3, 4, 0}, {-1.23456, 0.5, 0}}, 0.6, Vec3{1, 2, 0}, 7, 1, &err);
  ASSERT_EQ(items.size(), 4U) << err;
  for (std::size_t i = 0; i < items.size(); ++i) {
    EXPECT_EQ(items[i].seq, i);
    EXPECT_EQ(items[i].target_system, 7);
    EXPECT_EQ(items[i].target_component, 1);
    EXPECT_EQ(items[i].autocontinue, 1);
  }
  EXPECT_EQ(items[0].command, cmd::kNavWaypoint);
  EXPECT_EQ(items[0].x, 20000);  // home (1 E, 2 N)
  EXPECT_EQ(items[0].y, 10000);
  EXPECT_EQ(items[1].command, cmd::kDoChangeSpeed);
  EXPECT_EQ(items[1].frame, frame::kMission);
  EXPECT_EQ(items[1].param1, 1.0F);
  EXPECT_EQ(items[1].param2, 0.6F);
  EXPECT_EQ(items[1].param3, -1.0F);
  EXPECT_EQ(items[2].frame, frame::kLocalNed);
  EXPECT_EQ(items[2].x, 40000);
  EXPECT_EQ(items[2].y, 30000);
  EXPECT_EQ(items[3].x, 5000);
  EXPECT_EQ(items[3].y, -12346);  // rounded to 0.1 mm
  const auto back = local_item_enu(items[2]);
  ASSERT_TRUE(back);
  EXPECT_DOUBLE_EQ(back->x, 3.0);
  EXPECT_DOUBLE_EQ(back->y, 4.0);
  EXPECT_FALSE(local_item_enu(items[1]));  // DO_CHANGE_SPEED has no position
  // PX4: no home item.
  EXPECT_EQ(local_waypoint_mission({{3, 4, 0}}, 0.6, std::nullopt, 7, 1, &err).size(), 2U);
  // Refused with a reason.
  EXPECT_TRUE(local_waypoint_mission({}, 0.6, std::nullopt, 7, 1, &err).empty());
  EXPECT_EQ(err, "the mission has no waypoints");
  EXPECT_TRUE(local_waypoint_mission({{1, 1, 0}}, 0.0, std::nullopt, 7, 1, &err).empty());
  EXPECT_NE(err.find("speed"), std::string::npos);
  EXPECT_TRUE(local_waypoint_mission({{1, std::nan(""), 0}}, 0.6, std::nullopt, 7, 1, &err).empty());
  EXPECT_NE(err.find("waypoint 0"), std::string::npos) << err;
  EXPECT_TRUE(local_waypoint_mission({{0, 0, 0}, {300e3, 0, 0}}, 0.6, std::nullopt, 7, 1, &err).empty());
  EXPECT_NE(err.find("waypoint 1"), std::string::npos) << err;
}

// ---- EKF origin messages ----------------------------------------------------------------------
// Golden frames serialized by node-mavlink 2.3.0 (MavLinkProtocolV2/V1.serialize; see
// tests/interop for the same messages both ways with every field).
const Bytes kSetGpsGlobalOrigin = hex(  // 47.3977419 N, 8.5455938 E, 488 m, to 1, from 255/190, seq 5
    "fd 0d 00 00 05 ff be 30 00 00 4b 52 40 1c 42 f4 17 05 40 72 07 00 01 24 a4");
const Bytes kGpsGlobalOrigin = hex(  // 33.7 S, 151.1 E, −1.5 m, time_usec 1700000000123456, from 1/1
    "fd 13 00 00 06 01 01 31 00 00 c0 c9 e9 eb c0 07 10 5a 24 fa ff ff 40 22 20 18 24 0a 06 4b 57");
const Bytes kGpsGlobalOriginV1 = hex(  // node-mavlink's v1 carries the extension too (len 20)
    "fe 14 07 01 01 31 c0 c9 e9 eb c0 07 10 5a 24 fa ff ff 40 22 20 18 24 0a 06 00 28 0b");
const Bytes kRequestOrigin = hex(  // COMMAND_LONG MAV_CMD_REQUEST_MESSAGE (512), param1 49, to 1/1
    "fd 20 00 00 08 ff be 4c 00 00 00 00 44 42 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 "
    "00 00 00 00 00 00 00 00 00 02 01 01 7e b5");

TEST(MavlinkOrigin, GoldenFramesEncodeByteExact) {
  SetGpsGlobalOrigin s;
  s.latitude = 473977419;
  s.longitude = 85455938;
  s.altitude = 488000;
  s.target_system = 1;
  EXPECT_EQ(encode(s, 255, 190, 5), kSetGpsGlobalOrigin);  // time_usec 0 truncated
  GpsGlobalOrigin g{-337000000, 1511000000, -1500, 1700000000123456ULL};
  EXPECT_EQ(encode(g, 1, 1, 6), kGpsGlobalOrigin);
  CommandLong c;
  c.command = 512;
  c.param[0] = 49.0F;
  c.target_system = 1;
  c.target_component = 1;
  EXPECT_EQ(encode(c, 255, 190, 8), kRequestOrigin);
  // Our v1: the base fields only (MIN_LEN 12): the time is not sent.
  const auto v1 = encode(g, 1, 1, 7, Version::v1);
  ASSERT_EQ(v1.size(), 6U + 12U + 2U);
  Parser p;
  const auto back = parse(p, v1);
  ASSERT_EQ(back.size(), 1U);
  EXPECT_EQ(std::get<GpsGlobalOrigin>(back[0].message), (GpsGlobalOrigin{-337000000, 1511000000, -1500, 0}));
}

TEST(MavlinkOrigin, GoldenFramesDecode) {
  Parser p;
  const auto f = parse(p, cat({kSetGpsGlobalOrigin, kGpsGlobalOrigin, kGpsGlobalOriginV1, kRequestOrigin}));
  ASSERT_EQ(f.size(), 4U);
  EXPECT_EQ(p.stats().crc_errors, 0U);
  const auto& s = std::get<SetGpsGlobalOrigin>(f[0].message);
  EXPECT_EQ(s.latitude, 473977419);
  EXPECT_EQ(s.longitude, 85455938);
  EXPECT_EQ(s.altitude, 488000);
  EXPECT_EQ(s.target_system, 1);
  EXPECT_EQ(s.time_usec, 0U);
  const GpsGlobalOrigin want{-337000000, 1511000000, -1500, 1700000000123456ULL};
  EXPECT_EQ(std::get<GpsGlobalOrigin>(f[1].message), want);
  EXPECT_EQ(std::get<GpsGlobalOrigin>(f[2].message), want);  // v1 with the extension: read as well
  EXPECT_EQ(f[2].header.version, Version::v1);
  EXPECT_EQ(std::get<CommandLong>(f[3].message).command, 512);
  EXPECT_EQ(std::get<CommandLong>(f[3].message).param[0], 49.0F);
  // Truncated by node-mavlink: the SET (time_usec 0), GPS_GLOBAL_ORIGIN (the time's top byte is 0)
  // and COMMAND_LONG (confirmation 0).
  EXPECT_EQ(p.stats().truncated, 3U);
}

TEST(MavlinkOrigin, TruncatedAndFlippedFramesAreSafe) {
  const Bytes d = cat({kSetGpsGlobalOrigin, kGpsGlobalOrigin});
  for (std::size_t cut = 0; cut <= d.size(); ++cut) {
    Parser r;
    EXPECT_LE(parse(r, Bytes(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(cut))).size(), 2U);
  }
  for (std::size_t i = 0; i < d.size(); ++i) {
    Bytes c = d;
    c[i] ^= 0x5A;
    Parser r;
    EXPECT_EQ(parse(r, c).size(), 1U) << i;  // the hit frame is lost, the other one found
  }
}

// ---- Local ENU <-> global (ArduPilot's flat-earth formulas) -------------------------------------

TEST(MavlinkGlobal, HandComputedValuesOfArduPilotsFormulas) {
  // At the equator 1e-7 deg is LOCATION_SCALING_FACTOR metres both ways: 1 m = 89.83 units.
  const GeoOrigin eq{0, 0, 0};
  EXPECT_EQ(enu_to_global_e7(eq, 1.0, 1.0), (GlobalIntE7{90, 90}));
  EXPECT_EQ(enu_to_global_e7(eq, -1.0, 0.0), (GlobalIntE7{0, -90}));
  const Vec3 back = global_e7_to_enu(eq, 90, 90);  // get_distance_NE of the integer item
  EXPECT_NEAR(back.x, 90 * kLocationScalingFactor, 1e-12);  // cos(45e-7 deg) = 1 − 3e-15
  EXPECT_DOUBLE_EQ(back.y, 90 * kLocationScalingFactor);
  // ENU x = east = NED y = longitude; ENU y = north = latitude.
  const GeoOrigin zh{473977419, 85455938, 488000};
  const auto east = enu_to_global_e7(zh, 10.0, 0.0);
  const auto north = enu_to_global_e7(zh, 0.0, 10.0);
  ASSERT_TRUE(east && north);
  EXPECT_EQ(east->lat_e7, zh.lat_e7);
  EXPECT_GT(east->lon_e7, zh.lon_e7);
  EXPECT_EQ(north->lon_e7, zh.lon_e7);
  EXPECT_EQ(north->lat_e7, zh.lat_e7 + 898);  // 10 / 0.0111318845 = 898.3
  // At 60° N the longitude scale is cos 60° = 0.5: 1 m east = 179.66 units.
  const GeoOrigin n60{600000000, 0, 0};
  EXPECT_EQ(enu_to_global_e7(n60, 1.0, 0.0)->lon_e7, 180);
  EXPECT_NEAR(longitude_scale(600000000), 0.5, 1e-12);
  // Near the pole ArduPilot clamps the scale at 0.01 (cos 89.99° = 1.7e-4 would be used otherwise).
  EXPECT_DOUBLE_EQ(longitude_scale(899900000), 0.01);
  const GeoOrigin pole{899900000, 0, 0};
  EXPECT_EQ(enu_to_global_e7(pole, 1.0, 0.0)->lon_e7, 8983);  // 1 / (0.0111318845 · 0.01)
  // The antimeridian: longitudes wrap as ArduPilot's wrap_longitude / diff_longitude.
  const GeoOrigin am{0, 1799999999, 0};
  const auto over = enu_to_global_e7(am, 1.0, 0.0);
  ASSERT_TRUE(over);
  EXPECT_EQ(over->lon_e7, -1799999911);
  EXPECT_NEAR(global_e7_to_enu(am, over->lat_e7, over->lon_e7).x, 90 * kLocationScalingFactor, 1e-12);
  EXPECT_EQ(diff_longitude_e7(-1799999911, 1799999999), 90);
  EXPECT_EQ(diff_longitude_e7(100, -100), 200);
  // Refused: not finite, too far for a flat earth, beyond the pole, an invalid origin.
  EXPECT_FALSE(enu_to_global_e7(zh, std::nan(""), 0.0));
  EXPECT_FALSE(enu_to_global_e7(zh, 0.0, kMaxGlobalOffsetM + 1.0));
  EXPECT_FALSE(enu_to_global_e7(GeoOrigin{899999000, 0, 0}, 0.0, 100.0));
  EXPECT_FALSE(enu_to_global_e7(GeoOrigin{900000001, 0, 0}, 0.0, 0.0));
  EXPECT_FALSE(valid_origin(GeoOrigin{0, 1800000001, 0}));
  EXPECT_TRUE(valid_origin(GeoOrigin{-900000000, -1800000000, 0}));
  EXPECT_EQ(origin_text(zh), "lat 47.3977419 lon 8.5455938 alt 488.000 m");
}

TEST(MavlinkGlobal, RoundTripsOverAKilometreBox) {
  // Four origins (mid-latitude, southern hemisphere, near the antimeridian, high latitude); a 1 km
  // box around each, 25 m grid. Continuous form: sub-micrometre. Wire form (1e-7 deg ints): at
  // most half a unit per axis, 0.5 · 1.11 cm = 5.6 mm (east: times the scale, less).
  for (const GeoOrigin o : {GeoOrigin{473977419, 85455938, 488000}, GeoOrigin{-337000000, 1511000000, 0},
                            GeoOrigin{0, 1799990000, 0}, GeoOrigin{780000000, 155000000, 0}}) {
    double worst_cont = 0, worst_int_n = 0, worst_int_e = 0;
    for (double e = -500; e <= 500; e += 25) {
      for (double n = -500; n <= 500; n += 25) {
        const Vec3 c = global_to_enu(o, enu_to_global(o, e, n));
        worst_cont = std::max({worst_cont, std::abs(c.x - e), std::abs(c.y - n)});
        const auto g = enu_to_global_e7(o, e, n);
        ASSERT_TRUE(g) << e << "," << n;
        const Vec3 b = global_e7_to_enu(o, g->lat_e7, g->lon_e7);
        worst_int_e = std::max(worst_int_e, std::abs(b.x - e));
        worst_int_n = std::max(worst_int_n, std::abs(b.y - n));
      }
    }
    EXPECT_LT(worst_cont, 1e-6) << origin_text(o);
    EXPECT_LE(worst_int_n, 0.5 * kLocationScalingFactor + 1e-9) << origin_text(o);
    EXPECT_LE(worst_int_e, 0.5 * kLocationScalingFactor + 1e-9) << origin_text(o);
    EXPECT_GT(worst_int_n, 0.3 * kLocationScalingFactor);  // the quantisation is really there
  }
}

TEST(MavlinkGlobal, GlobalWaypointMissionUsesRelativeAltIntItems) {
  const GeoOrigin o{473977419, 85455938, 488000};
  std::string err;
  const auto items = global_waypoint_mission({{3, 4, 0}, {-100, 250, 0}}, 0.6, Vec3{1, 2, 0}, o, 7, 1, &err);
  ASSERT_EQ(items.size(), 4U) << err;
  for (std::size_t i = 0; i < items.size(); ++i) {
    EXPECT_EQ(items[i].seq, i);
    EXPECT_EQ(items[i].target_system, 7);
    EXPECT_EQ(items[i].autocontinue, 1);
  }
  EXPECT_EQ(items[1].command, cmd::kDoChangeSpeed);
  EXPECT_EQ(items[1].frame, frame::kMission);
  for (std::size_t i : {0U, 2U, 3U}) {
    EXPECT_EQ(items[i].command, cmd::kNavWaypoint);
    EXPECT_EQ(items[i].frame, frame::kGlobalRelativeAltInt);
    EXPECT_EQ(items[i].z, 0.0F);
  }
  const auto w = enu_to_global_e7(o, 3, 4);
  EXPECT_EQ(items[2].x, w->lat_e7);
  EXPECT_EQ(items[2].y, w->lon_e7);
  const auto back = global_item_enu(items[3], o);
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->x, -100, 0.006);
  EXPECT_NEAR(back->y, 250, 0.006);
  EXPECT_FALSE(global_item_enu(items[1], o));           // no position
  MissionItemInt local = items[2];
  local.frame = frame::kLocalNed;
  EXPECT_FALSE(global_item_enu(local, o));              // not a global frame
  EXPECT_FALSE(local_item_enu(items[2]));               // and the reverse
  for (int f : {0, 3, 5, 6}) EXPECT_TRUE(is_global_frame(static_cast<std::uint8_t>(f))) << f;
  for (int f : {1, 2, 4, 7, 10}) EXPECT_FALSE(is_global_frame(static_cast<std::uint8_t>(f))) << f;
  EXPECT_EQ(global_waypoint_mission({{3, 4, 0}}, 0.6, std::nullopt, o, 7, 1, &err).size(), 2U);  // PX4
  EXPECT_TRUE(global_waypoint_mission({{3, 4, 0}}, 0.6, std::nullopt, GeoOrigin{910000000, 0, 0}, 7, 1, &err).empty());
  EXPECT_NE(err.find("EKF origin is not a valid"), std::string::npos) << err;
  EXPECT_TRUE(global_waypoint_mission({{0, 0, 0}, {0, 2e5, 0}}, 0.6, std::nullopt, o, 7, 1, &err).empty());
  EXPECT_EQ(err, "waypoint 1 is not finite, beyond 100 km of the EKF origin or beyond a pole");
  EXPECT_TRUE(global_waypoint_mission({{0, 0, 0}}, 0.6, Vec3{std::nan(""), 0, 0}, o, 7, 1, &err).empty());
  EXPECT_NE(err.find("the home position"), std::string::npos) << err;
  EXPECT_TRUE(global_waypoint_mission({}, 0.6, std::nullopt, o, 7, 1, &err).empty());
  EXPECT_EQ(err, "the mission has no waypoints");
}

// ---- ENU <-> NED ------------------------------------------------------------------------------

TEST(MavlinkFrames, PositionSwapAndZFlip) {
  // 1 m east, 2 m north, 3 m up = 2 m north, 1 m east, 3 m "down" negative.
  EXPECT_EQ(enu_to_ned({1, 2, 3}), (Vec3{2, 1, -3}));
  EXPECT_EQ(ned_to_enu({2, 1, -3}), (Vec3{1, 2, 3}));
  EXPECT_EQ(enu_to_ned({-1, 0, 0}), (Vec3{0, -1, 0}));  // west -> negative east
  EXPECT_EQ(enu_to_ned({0, -1, 0}), (Vec3{-1, 0, 0}));  // south -> negative north
  EXPECT_EQ(enu_to_ned({0, 0, -1}), (Vec3{0, 0, 1}));   // below -> positive down
}

TEST(MavlinkFrames, YawEveryQuadrant) {
  // ENU yaw from east counter-clockwise; NED yaw from north clockwise.
  EXPECT_NEAR(yaw_enu_to_ned(0.0), kPi / 2, 1e-12);         // east
  EXPECT_NEAR(yaw_enu_to_ned(kPi / 2), 0.0, 1e-12);         // north
  EXPECT_NEAR(yaw_enu_to_ned(kPi), -kPi / 2, 1e-12);        // west
  EXPECT_NEAR(yaw_enu_to_ned(-kPi / 2), kPi, 1e-12);        // south: π, not −π
  EXPECT_NEAR(yaw_enu_to_ned(kPi / 4), kPi / 4, 1e-12);     // north-east
  // South-west, −135° ENU: π/2 + 3π/4 = 5π/4 (225° from north) wrapped to −3π/4.
  EXPECT_NEAR(yaw_enu_to_ned(-3 * kPi / 4), -3 * kPi / 4, 1e-12);
  EXPECT_NEAR(yaw_enu_to_ned(3 * kPi / 4), -kPi / 4, 1e-12);  // north-west
  for (double a = -3.0; a <= 3.0; a += 0.25) {
    EXPECT_NEAR(yaw_ned_to_enu(yaw_enu_to_ned(a)), a, 1e-12) << a;
    const double n = yaw_enu_to_ned(a);
    EXPECT_GT(n, -kPi);
    EXPECT_LE(n, kPi);
  }
}

TEST(MavlinkFrames, YawRateIsPositiveClockwise) {
  EXPECT_EQ(yaw_rate_enu_to_ned(0.3), -0.3);  // turning left (CCW) is a negative NED rate
  EXPECT_EQ(yaw_rate_enu_to_ned(-0.3), 0.3);
  EXPECT_EQ(yaw_rate_ned_to_enu(0.174), -0.174);  // ArduPilot wiki: +0.174 = clockwise
}

TEST(MavlinkFrames, BodyFluToFrd) {
  EXPECT_EQ(flu_to_frd({1.0, 0.5, 0.25}), (Vec3{1.0, -0.5, -0.25}));
  EXPECT_EQ(frd_to_flu({1.0, -0.5, -0.25}), (Vec3{1.0, 0.5, 0.25}));
}

TEST(MavlinkFrames, QuaternionYaw) {
  const float h = static_cast<float>(std::sqrt(0.5));
  EXPECT_NEAR(yaw_from_quaternion({1, 0, 0, 0}), 0.0, 1e-7);
  EXPECT_NEAR(yaw_from_quaternion({h, 0, 0, h}), kPi / 2, 1e-6);    // facing east in NED
  EXPECT_NEAR(yaw_from_quaternion({h, 0, 0, -h}), -kPi / 2, 1e-6);  // facing west
}

TEST(MavlinkFrames, BodyVelocitySetpointIsTheGoldenFrame) {
  // Forward 0.5 m/s turning right (clockwise) at 0.2 rad/s: ω_enu = −0.2 -> yaw_rate +0.2, the
  // §1.8 SET_POSITION_TARGET_LOCAL_NED golden frame exactly.
  const auto sp = body_velocity_setpoint(0.5, -0.2, 1, 1, 1000);
  EXPECT_EQ(sp.coordinate_frame, frame::kBodyNed);
  EXPECT_EQ(sp.type_mask, 1511);
  EXPECT_EQ(encode(sp, 255, 190, 1), kSetPositionTarget);
  // Turning left: a negative NED yaw rate; reversing: negative vx.
  const auto left = body_velocity_setpoint(-0.3, 0.4, 1, 1, 0, frame::kBodyOffsetNed);
  EXPECT_EQ(left.vx, -0.3F);
  EXPECT_EQ(left.vy, 0.0F);
  EXPECT_EQ(left.yaw_rate, -0.4F);
  EXPECT_EQ(left.coordinate_frame, 9);
}

TEST(MavlinkFrames, LocalVelocitySetpointSwapsAxes) {
  // 1 m/s east, 2 m/s north -> vx_ned (north) 2, vy_ned (east) 1.
  const auto sp = local_velocity_setpoint(1.0, 2.0, 3, 1, 7);
  EXPECT_EQ(sp.vx, 2.0F);
  EXPECT_EQ(sp.vy, 1.0F);
  EXPECT_EQ(sp.type_mask, 3559);
  EXPECT_EQ(sp.coordinate_frame, frame::kLocalNed);
  EXPECT_EQ(sp.target_system, 3);
}

// ---- MAVLink 2 signing (§1.4) ----------------------------------------------------------------

ParserConfig keyed(const SigningKey& key, bool accept_unsigned = false) {
  ParserConfig c;
  c.signing_key = key;
  c.accept_unsigned = accept_unsigned;
  return c;
}

std::string hexstr(const std::array<std::uint8_t, 32>& d) {
  std::string out;
  static const char* digits = "0123456789abcdef";
  for (auto b : d) { out += digits[b >> 4]; out += digits[b & 15]; }
  return out;
}

TEST(MavlinkSigning, Sha256MatchesTheFipsVectors) {
  const std::string abc = "abc";
  const std::string two_blocks = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";  // 56 bytes
  EXPECT_EQ(hexstr(sha256({})), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hexstr(sha256(Bytes(abc.begin(), abc.end()))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(hexstr(sha256(Bytes(two_blocks.begin(), two_blocks.end()))),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  const Bytes a200(200, 'a');  // several full blocks + a tail
  EXPECT_EQ(hexstr(sha256(a200)), "c2a908d98f5df987ade41b5fce213067efbcc21ef2240212a41e54b5e7c28ae5");
}

TEST(MavlinkSigning, VerifiedFramesAcceptedForgedAndReplayedDropped) {
  const SigningKey key = signing_key_from_passphrase("secret");
  Heartbeat hb;
  hb.type = 10;
  auto f1 = encode(hb, 1, 1, 0);
  ASSERT_TRUE(sign_frame(f1, key, 0, 1000));
  ASSERT_EQ(f1.size(), 10U + 9U + 2U + 13U);
  EXPECT_EQ(f1[2], 0x01);  // MAVLINK_IFLAG_SIGNED
  EXPECT_EQ(f1[10 + 9 + 2], 0);      // link_id
  EXPECT_EQ(f1[10 + 9 + 2 + 1], 0xE8);  // timestamp 1000 LE
  EXPECT_EQ(f1[10 + 9 + 2 + 2], 0x03);

  Parser without;  // no key: skipped, never trusted
  EXPECT_TRUE(without.parse_datagram(f1).empty());
  EXPECT_EQ(without.stats().signed_skipped, 1U);

  Parser p(keyed(key));
  auto frames = p.parse_datagram(f1);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(std::get<Heartbeat>(frames[0].message).type, 10);
  EXPECT_EQ(p.stats().signed_ok, 1U);
  EXPECT_TRUE(p.parse_datagram(f1).empty());  // the same timestamp again: a replay
  EXPECT_EQ(p.stats().replayed, 1U);
  auto f2 = encode(hb, 1, 1, 1);
  ASSERT_TRUE(sign_frame(f2, key, 0, 1001));
  EXPECT_EQ(p.parse_datagram(f2).size(), 1U);
  auto f3 = encode(hb, 1, 1, 2);
  ASSERT_TRUE(sign_frame(f3, key, 1, 5));  // another link_id: its own stream, own timestamps
  EXPECT_EQ(p.parse_datagram(f3).size(), 1U);
  auto forged = encode(hb, 1, 1, 3);
  ASSERT_TRUE(sign_frame(forged, key, 0, 2000));
  forged.back() ^= 0x01;  // one bit of the signature
  EXPECT_TRUE(p.parse_datagram(forged).empty());
  auto wrong_key = encode(hb, 1, 1, 4);
  ASSERT_TRUE(sign_frame(wrong_key, signing_key_from_passphrase("guess"), 0, 3000));
  EXPECT_TRUE(p.parse_datagram(wrong_key).empty());
  EXPECT_EQ(p.stats().bad_signatures, 2U);
  EXPECT_EQ(p.stats().signed_ok, 3U);
  EXPECT_EQ(p.stats().frames_ok, 3U);
  EXPECT_EQ(p.stats().garbage_bytes, 0U);  // a forged frame is dropped whole, not scanned as junk
  // With a key, unsigned frames (v2 and v1) are rejected unless accept_unsigned.
  Parser strict(keyed(key));
  EXPECT_TRUE(strict.parse_datagram(encode(hb, 1, 1, 0)).empty());
  EXPECT_TRUE(strict.parse_datagram(encode(hb, 1, 1, 1, Version::v1)).empty());
  EXPECT_EQ(strict.stats().unsigned_rejected, 2U);
  Parser lenient(keyed(key, true));
  EXPECT_EQ(lenient.parse_datagram(encode(hb, 1, 1, 0)).size(), 1U);
  auto v1 = encode(hb, 1, 1, 0, Version::v1);
  EXPECT_FALSE(sign_frame(v1, key, 0, 1));
}

}  // namespace
