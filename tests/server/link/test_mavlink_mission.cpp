// MAVLink mission protocol messages (golden frames, round trips, hostile payloads), the EKF
// origin messages, the local ENU <-> global conversion and the ENU <-> NED conversions with every
// sign, which missions and setpoints rely on.
#include "server/link/mavlink/mavlink.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "tests/server/link/mavlink_test_frames.hpp"

namespace {

using namespace agv::mavlink_test;
constexpr double kPi = std::numbers::pi;

// Golden frames serialized by node-mavlink 2.3.0 (MavLinkProtocolV2.serialize, which truncates
// trailing zero bytes of the payload as MAVLink 2 requires).
const Bytes kMissionCount =  // count 5 to 1/1, from 255/190, seq 3
    hex("fd 04 00 00 03 ff be 2c 00 00 05 00 01 01 2c 89");
const Bytes kMissionItemInt =
    hex(  // seq 2, NAV_WAYPOINT, LOCAL_NED, x 20000, y -15000, autocontinue
        "fd 25 00 00 04 ff be 49 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 20 4e 00 00 "
        "68 c5 ff ff 00 00 00 00 02 00 10 00 01 01 01 00 01 2e 2e");
const Bytes kMissionRequestInt =  // seq 2 to 255/190, from 1/1, seq 9
    hex("fd 04 00 00 09 01 01 33 00 00 02 00 ff be b8 ba");
const Bytes kMissionAckNoSpace = hex("fd 03 00 00 0a 01 01 2f 00 00 ff be 04 12 88");
const Bytes kMissionAckAccepted =
    hex("fd 02 00 00 0b 01 01 2f 00 00 ff be 11 fd");  // len 2 < MIN_LEN 3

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

/// `d`, a datagram of `frames` frames, cut anywhere: no crash and never more frames; with any one
/// byte flipped (0x5A): the hit frame is lost and the others are found; `on_flip` checks the
/// parser of each flipped copy (i: the flipped byte) further.
void expect_cuts_and_flips_lose_only_the_hit_frame(
    const Bytes& d, std::size_t frames,
    const std::function<void(const Parser&, std::size_t)>& on_flip = {}) {
  for (std::size_t cut = 0; cut <= d.size(); ++cut) {
    Parser r;
    EXPECT_LE(parse(r, Bytes(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(cut))).size(),
              frames);
  }
  for (std::size_t i = 0; i < d.size(); ++i) {
    Bytes c = d;
    c[i] ^= 0x5A;
    Parser r;
    EXPECT_EQ(parse(r, c).size(), frames - 1) << i;
    if (on_flip) on_flip(r, i);
  }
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
  const auto frames = parse(p, cat({kMissionCount, kMissionItemInt, kMissionRequestInt,
                                    kMissionAckNoSpace, kMissionAckAccepted}));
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
  auto one = [&](const Message& m) {
    return parse(p, encode(m, 1, 1, 0, Version::v1)).at(0).message;
  };
  EXPECT_EQ(std::get<MissionCount>(one(c)), (MissionCount{300, 7, 1, 0, 0}));
  EXPECT_EQ(std::get<MissionAck>(one(a)),
            (MissionAck{255, 190, mission_result::kInvalidSequence, 0, 0}));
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
    // 3.0F = 00 00 40 40: a cut inside it leaves a tiny non-zero float, so only whole reads are
    // checked.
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
  expect_cuts_and_flips_lose_only_the_hit_frame(
      cat({kMissionCount, kMissionItemInt, kMissionRequestInt, kMissionAckNoSpace}), 4,
      [](const Parser& r, std::size_t i) {
        EXPECT_GE(r.stats().crc_errors + r.stats().garbage_bytes + r.stats().incomplete +
                      r.stats().unknown_ids,
                  1U)
            << i;
      });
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
  const auto items =
      local_waypoint_mission({{3, 4, 0}, {-1.23456, 0.5, 0}}, 0.6, Vec3{1, 2, 0}, 7, 1, &err);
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
  EXPECT_TRUE(
      local_waypoint_mission({{1, std::nan(""), 0}}, 0.6, std::nullopt, 7, 1, &err).empty());
  EXPECT_NE(err.find("waypoint 0"), std::string::npos) << err;
  EXPECT_TRUE(
      local_waypoint_mission({{0, 0, 0}, {300e3, 0, 0}}, 0.6, std::nullopt, 7, 1, &err).empty());
  EXPECT_NE(err.find("waypoint 1"), std::string::npos) << err;
}

// ---- EKF origin messages ----------------------------------------------------------------------
// Golden frames serialized by node-mavlink 2.3.0 (MavLinkProtocolV2/V1.serialize; see
// tests/interop for the same messages both ways with every field).
const Bytes kSetGpsGlobalOrigin =
    hex(  // 47.3977419 N, 8.5455938 E, 488 m, to 1, from 255/190, seq 5
        "fd 0d 00 00 05 ff be 30 00 00 4b 52 40 1c 42 f4 17 05 40 72 07 00 01 24 a4");
const Bytes kGpsGlobalOrigin = hex(  // 33.7 S, 151.1 E, −1.5 m, time_usec 1700000000123456, from
                                     // 1/1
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
  EXPECT_EQ(std::get<GpsGlobalOrigin>(back[0].message),
            (GpsGlobalOrigin{-337000000, 1511000000, -1500, 0}));
}

TEST(MavlinkOrigin, GoldenFramesDecode) {
  Parser p;
  const auto f =
      parse(p, cat({kSetGpsGlobalOrigin, kGpsGlobalOrigin, kGpsGlobalOriginV1, kRequestOrigin}));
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
  expect_cuts_and_flips_lose_only_the_hit_frame(cat({kSetGpsGlobalOrigin, kGpsGlobalOrigin}), 2);
}

// ---- Local ENU <-> global (ArduPilot's flat-earth formulas) -------------------------------------

TEST(MavlinkGlobal, HandComputedValuesOfArduPilotsFormulas) {
  // At the equator 1e-7 deg is LOCATION_SCALING_FACTOR metres both ways: 1 m = 89.83 units.
  const GeoOrigin eq{0, 0, 0};
  EXPECT_EQ(enu_to_global_e7(eq, 1.0, 1.0), (GlobalIntE7{90, 90}));
  EXPECT_EQ(enu_to_global_e7(eq, -1.0, 0.0), (GlobalIntE7{0, -90}));
  const Vec3 back = global_e7_to_enu(eq, 90, 90);           // get_distance_NE of the integer item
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
  EXPECT_NEAR(global_e7_to_enu(am, over->lat_e7, over->lon_e7).x, 90 * kLocationScalingFactor,
              1e-12);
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
  for (const GeoOrigin o :
       {GeoOrigin{473977419, 85455938, 488000}, GeoOrigin{-337000000, 1511000000, 0},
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
  const auto items =
      global_waypoint_mission({{3, 4, 0}, {-100, 250, 0}}, 0.6, Vec3{1, 2, 0}, o, 7, 1, &err);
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
  EXPECT_FALSE(global_item_enu(items[1], o));  // no position
  MissionItemInt local = items[2];
  local.frame = frame::kLocalNed;
  EXPECT_FALSE(global_item_enu(local, o));  // not a global frame
  EXPECT_FALSE(local_item_enu(items[2]));   // and the reverse
  for (int f : {0, 3, 5, 6}) EXPECT_TRUE(is_global_frame(static_cast<std::uint8_t>(f))) << f;
  for (int f : {1, 2, 4, 7, 10}) EXPECT_FALSE(is_global_frame(static_cast<std::uint8_t>(f))) << f;
  EXPECT_EQ(global_waypoint_mission({{3, 4, 0}}, 0.6, std::nullopt, o, 7, 1, &err).size(),
            2U);  // PX4
  EXPECT_TRUE(global_waypoint_mission({{3, 4, 0}}, 0.6, std::nullopt, GeoOrigin{910000000, 0, 0}, 7,
                                      1, &err)
                  .empty());
  EXPECT_NE(err.find("EKF origin is not a valid"), std::string::npos) << err;
  EXPECT_TRUE(
      global_waypoint_mission({{0, 0, 0}, {0, 2e5, 0}}, 0.6, std::nullopt, o, 7, 1, &err).empty());
  EXPECT_EQ(err, "waypoint 1 is not finite, beyond 100 km of the EKF origin or beyond a pole");
  EXPECT_TRUE(
      global_waypoint_mission({{0, 0, 0}}, 0.6, Vec3{std::nan(""), 0, 0}, o, 7, 1, &err).empty());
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
  EXPECT_NEAR(yaw_enu_to_ned(0.0), kPi / 2, 1e-12);      // east
  EXPECT_NEAR(yaw_enu_to_ned(kPi / 2), 0.0, 1e-12);      // north
  EXPECT_NEAR(yaw_enu_to_ned(kPi), -kPi / 2, 1e-12);     // west
  EXPECT_NEAR(yaw_enu_to_ned(-kPi / 2), kPi, 1e-12);     // south: π, not −π
  EXPECT_NEAR(yaw_enu_to_ned(kPi / 4), kPi / 4, 1e-12);  // north-east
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
  // The SET_POSITION_TARGET_LOCAL_NED golden frame exactly.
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
}  // namespace
