// MAVLink codec: golden frames (produced by node-mavlink 2.3.0), hostile datagrams with their
// exact counters, and MAVLink 2 signing. Mission messages and coordinate conversions:
// test_mavlink_mission.cpp.
#include "server/link/mavlink/mavlink.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tests/server/link/mavlink_test_frames.hpp"

namespace {

using namespace agv::mavlink_test;

Heartbeat gcs_heartbeat() {
  Heartbeat hb;
  hb.type = 6;       // MAV_TYPE_GCS
  hb.autopilot = 8;  // MAV_AUTOPILOT_INVALID
  return hb;
}

// The messages of the other golden frames, as node-mavlink was given them.
CommandAck golden_ack() {
  // 0x0190 -> 90 01; result 0 and all extensions zero are truncated: len 2
  return CommandAck{.command = 400, .result = 0};
}
CommandLong golden_arm() {
  // param1 00 00 80 3f; the trailing zero (confirmation) is truncated: len 32
  return CommandLong{.param = {1.0F},
                     .command = 400,
                     .target_system = 1,
                     .target_component = 1,
                     .confirmation = 0};
}
LocalPositionNed golden_local_position() {
  // vy, vz zero: truncated to len 20
  return LocalPositionNed{.time_boot_ms = 123456, .x = 1.5F, .y = -2.25F, .vx = 0.5F};
}
SetPositionTargetLocalNed golden_setpoint() {
  return SetPositionTargetLocalNed{.time_boot_ms = 1000,
                                   .vx = 0.5F,
                                   .yaw_rate = 0.2F,
                                   .type_mask = 1511,
                                   .target_system = 1,
                                   .target_component = 1,
                                   .coordinate_frame = 8};
}

/// The datagrams held nothing but frames that passed their CRC: no byte skipped, no CRC error.
void expect_every_byte_in_a_good_frame(const ParseStats& s) {
  EXPECT_EQ(s.garbage_bytes, 0U);
  EXPECT_EQ(s.crc_errors, 0U);
}

// ---- CRC ------------------------------------------------------------------------------------

TEST(MavlinkCrc, CheckValueOf123456789Is0x6F91) {
  const std::string s = "123456789";
  const Bytes b(s.begin(), s.end());
  EXPECT_EQ(crc16_mcrf4xx(b), 0x6F91);
}

TEST(MavlinkCrc, TableMatchesSpec) {
  // id, CRC_EXTRA, MIN_LEN, LEN of each message.
  struct Row {
    std::uint32_t id;
    int extra, min_len, len;
  };
  for (const Row r :
       {Row{0, 50, 9, 9}, Row{1, 124, 31, 43}, Row{30, 39, 28, 28}, Row{32, 185, 28, 28},
        Row{33, 104, 28, 28}, Row{69, 243, 11, 30}, Row{76, 152, 33, 33}, Row{77, 143, 3, 10},
        Row{84, 143, 53, 53}, Row{85, 140, 51, 51}, Row{331, 91, 230, 233},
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
  EXPECT_EQ(encode(golden_ack(), 1, 1, 7), kCommandAck);
}

TEST(MavlinkGolden, CommandLongArmEncodesByteExact) {
  EXPECT_EQ(encode(golden_arm(), 255, 190, 2), kCommandLong);
}

TEST(MavlinkGolden, LocalPositionNedEncodesByteExact) {
  EXPECT_EQ(encode(golden_local_position(), 1, 1, 42), kLocalPosition);
}

TEST(MavlinkGolden, SetPositionTargetEncodesByteExact) {
  EXPECT_EQ(encode(golden_setpoint(), 255, 190, 1), kSetPositionTarget);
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
  EXPECT_EQ(std::get<CommandAck>(frames[0].message), golden_ack());  // extensions zero-filled
  EXPECT_EQ(p.stats().truncated, 1U);                                // 2 < LEN 10
}

/// The golden frame `frame` decodes alone to `want`, with sequence number `seq`.
template <class M>
void expect_golden_decodes(const Bytes& frame, const M& want, int seq) {
  Parser p;
  const auto frames = parse(p, frame);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].header.seq, seq);
  EXPECT_EQ(std::get<M>(frames[0].message), want);
}

TEST(MavlinkGolden, CommandLongDecodes) { expect_golden_decodes(kCommandLong, golden_arm(), 2); }

TEST(MavlinkGolden, LocalPositionNedDecodes) {
  expect_golden_decodes(kLocalPosition, golden_local_position(), 42);
}

TEST(MavlinkGolden, SetPositionTargetDecodes) {
  expect_golden_decodes(kSetPositionTarget, golden_setpoint(), 1);
}

TEST(MavlinkGolden, AllGoldenFramesInOneDatagram) {
  Parser p;
  const Bytes d = cat(
      {kHeartbeatV2, kHeartbeatV1, kCommandAck, kCommandLong, kLocalPosition, kSetPositionTarget});
  const auto frames = parse(p, d);
  ASSERT_EQ(frames.size(), 6U);
  EXPECT_EQ(frames[5].header.msgid, msgid::kSetPositionTargetLocalNed);
  EXPECT_EQ(p.stats().frames_ok, 6U);
  expect_every_byte_in_a_good_frame(p.stats());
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
  expect_every_byte_in_a_good_frame(p.stats());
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

/// The v2 frame `frame_hex`, its CRC made right for `crc_extra`, decodes alone to `want`, and
/// the parser counts it in `counter`.
template <class M>
void expect_decodes_alone(const std::string& frame_hex, std::uint8_t crc_extra, const M& want,
                          std::uint64_t ParseStats::*counter) {
  Bytes f = hex(frame_hex);
  fix_crc_v2(f, crc_extra);
  Parser p;
  const auto frames = parse(p, f);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(std::get<M>(frames[0].message), want);
  EXPECT_EQ(p.stats().*counter, 1U);
}

TEST(MavlinkHostile, ZeroLengthPayloadZeroFilled) {
  // A HEARTBEAT of len 0: every field, mavlink_version too, decodes as 0.
  expect_decodes_alone("fd 00 00 00 05 01 01 00 00 00 00 00", 50, Heartbeat{0, 0, 0, 0, 0, 0},
                       &ParseStats::truncated);
}

TEST(MavlinkHostile, LongerPayloadThanKnownAccepted) {
  // COMMAND_ACK with LEN 10 + 2 bytes of a future extension: command 0x00b0 DO_SET_MODE, result
  // 4 FAILED, progress 0x32, result_param2 0x12345678, target 255/190.
  expect_decodes_alone("fd 0c 00 00 00 01 01 4d 00 00 b0 00 04 32 78 56 34 12 ff be aa bb 00 00",
                       143, CommandAck{176, 4, 0x32, 0x12345678, 255, 190}, &ParseStats::extended);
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
    for (const std::uint8_t v :
         {std::uint8_t{0x00}, std::uint8_t{0xFD}, std::uint8_t{0xFE}, std::uint8_t{0xFF}}) {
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
// ---- MAVLink 2 signing -------------------------------------------------------------------------

ParserConfig keyed(const SigningKey& key, bool accept_unsigned = false) {
  ParserConfig c;
  c.signing_key = key;
  c.accept_unsigned = accept_unsigned;
  return c;
}

std::string hexstr(const std::array<std::uint8_t, 32>& d) {
  std::string out;
  static const char* digits = "0123456789abcdef";
  for (auto b : d) {
    out += digits[b >> 4];
    out += digits[b & 15];
  }
  return out;
}

TEST(MavlinkSigning, Sha256MatchesTheFipsVectors) {
  const std::string abc = "abc";
  const std::string two_blocks =
      "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";  // 56 bytes
  EXPECT_EQ(hexstr(sha256({})), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hexstr(sha256(Bytes(abc.begin(), abc.end()))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(hexstr(sha256(Bytes(two_blocks.begin(), two_blocks.end()))),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  const Bytes a200(200, 'a');  // several full blocks + a tail
  EXPECT_EQ(hexstr(sha256(a200)),
            "c2a908d98f5df987ade41b5fce213067efbcc21ef2240212a41e54b5e7c28ae5");
}

TEST(MavlinkSigning, VerifiedFramesAcceptedForgedAndReplayedDropped) {
  const SigningKey key = signing_key_from_passphrase("secret");
  Heartbeat hb;
  hb.type = 10;
  auto f1 = encode(hb, 1, 1, 0);
  ASSERT_TRUE(sign_frame(f1, key, 0, 1000));
  ASSERT_EQ(f1.size(), 10U + 9U + 2U + 13U);
  EXPECT_EQ(f1[2], 0x01);               // MAVLINK_IFLAG_SIGNED
  EXPECT_EQ(f1[10 + 9 + 2], 0);         // link_id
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
