// The keep-out zones as a MAVLink fence without sockets: the items (fence_items) and the upload
// (FenceUpload: the mission protocol with mission_type FENCE, the EKF origin wait) on a fake clock.
#include <gtest/gtest.h>

#include <string>
#include <variant>
#include <vector>

#include "server/link/mavlink/fence_upload.hpp"
#include "tests/server/link/recording_wire.hpp"

namespace agv {
namespace {

namespace ml = mavlink;

using Wire = test::RecordingWire<ml::Message, FenceUpload::Send>;

constexpr MavlinkTarget kVehicle{3, 1};
const ml::GeoOrigin kOrigin{-353632610, 1491652300, 584000};  // ArduPilot SITL's CMAC

Zone square(const std::string& name, ZoneKind kind = ZoneKind::keep_out) {
  Zone z;
  z.name = name;
  z.kind = kind;
  z.shape = ZonePolygon{{{2, 1}, {4, 1}, {4, 3}, {2, 3}}};
  return z;
}

Zone circle(const std::string& name, Vec2 c, double r) {
  Zone z;
  z.name = name;
  z.shape = ZoneCircle{c, r};
  return z;
}

/// A square keep-out, a slow zone (no fence) and a keep-out circle: 4 + 1 items.
std::vector<Zone> site() {
  return {square("bay"), square("aisle", ZoneKind::slow), circle("pit", {-5, 7}, 1.5)};
}

TEST(FenceItems, PolygonVerticesAndCirclesInTheGlobalFrameSlowZonesLeftOut) {
  std::string err;
  const auto items = ml::fence_items(site(), kOrigin, 3, 1, &err);
  ASSERT_EQ(items.size(), 5U) << err;
  const std::vector<Vec2> at{{2, 1}, {4, 1}, {4, 3}, {2, 3}, {-5, 7}};
  for (std::size_t i = 0; i < items.size(); ++i) {
    const auto& it = items[i];
    SCOPED_TRACE(i);
    EXPECT_EQ(it.seq, i);
    EXPECT_EQ(it.command, i < 4 ? 5002 : 5004);  // POLYGON_VERTEX_EXCLUSION, CIRCLE_EXCLUSION
    EXPECT_EQ(it.param1, i < 4 ? 4.0F : 1.5F);   // vertex count; radius in metres
    EXPECT_EQ(it.param2, 0.0F);
    EXPECT_EQ(it.frame, 0);         // MAV_FRAME_GLOBAL
    EXPECT_EQ(it.mission_type, 1);  // MAV_MISSION_TYPE_FENCE
    EXPECT_EQ(it.z, 0.0F);
    EXPECT_EQ(it.autocontinue, 0);
    EXPECT_EQ(it.target_system, 3);
    EXPECT_EQ(it.target_component, 1);
    const auto g = ml::enu_to_global_e7(kOrigin, at[i].x, at[i].y);
    ASSERT_TRUE(g);
    EXPECT_EQ(it.x, g->lat_e7);
    EXPECT_EQ(it.y, g->lon_e7);
    const auto back = ml::fence_item_enu(it, kOrigin);
    ASSERT_TRUE(back);
    EXPECT_NEAR(back->x, at[i].x, 0.006);  // the 1e-7 deg quantisation: 5.6 mm
    EXPECT_NEAR(back->y, at[i].y, 0.006);
  }
  // Same latitude for the same northing, larger longitude further east.
  EXPECT_EQ(items[0].x, items[1].x);
  EXPECT_GT(items[1].y, items[0].y);
}

TEST(FenceItems, RefusedWithoutKeepOutZonesOrBeyondTheFlatEarthsReach) {
  std::string err;
  EXPECT_TRUE(ml::fence_items({square("aisle", ZoneKind::slow)}, kOrigin, 3, 1, &err).empty());
  EXPECT_EQ(err, "no keep-out zone (slow zones are not fences)");
  EXPECT_TRUE(ml::fence_items({circle("far", {150000, 0}, 2)}, kOrigin, 3, 1, &err).empty());
  EXPECT_EQ(err,
            "keep-out zone 'far' is not finite, beyond 100 km of the EKF origin or beyond a pole");
  EXPECT_TRUE(ml::fence_items(site(), ml::GeoOrigin{950000000, 0, 0}, 3, 1, &err).empty());
  EXPECT_NE(err.find("the EKF origin is not a valid latitude"), std::string::npos) << err;
}

ml::MissionAck ack(std::uint8_t result, std::uint8_t type) {
  ml::MissionAck a;
  a.type = result;
  a.target_system = 255;
  a.mission_type = type;
  return a;
}

TEST(FenceUpload, WithTheOriginKnownUploadsAsMissionTypeFenceAndIgnoresTheMissionsTransfer) {
  FenceUpload f({}, {});
  Wire w;
  f.start(site(), kOrigin, std::nullopt, kVehicle, 0, w.out());
  EXPECT_TRUE(f.take_changed());
  EXPECT_FALSE(f.take_changed());
  EXPECT_EQ(f.status().state, FenceState::uploading);
  EXPECT_EQ(f.status().detail, "uploading fence (5 items)");
  ASSERT_EQ(w.sent.size(), 1U);
  const auto& c = std::get<ml::MissionCount>(w.sent[0]);
  EXPECT_EQ(c.count, 5);
  EXPECT_EQ(c.mission_type, 1);
  EXPECT_EQ(c.target_system, 3);
  f.on_request(0, 255, 0, kVehicle, 0.1, w.out());  // the mission's transfer: not ours
  EXPECT_EQ(w.sent.size(), 1U);
  for (std::uint16_t seq = 0; seq < 5; ++seq) f.on_request(seq, 255, 1, kVehicle, 0.2, w.out());
  ASSERT_EQ(w.sent.size(), 6U);
  EXPECT_EQ(std::get<ml::MissionItemInt>(w.sent[5]).command, 5004);
  EXPECT_EQ(std::get<ml::MissionItemInt>(w.sent[5]).mission_type, 1);
  f.on_ack(ack(ml::mission_result::kAccepted, 0));  // the mission's ACK
  EXPECT_FALSE(f.take_changed());
  f.on_ack(ack(ml::mission_result::kAccepted, 1));
  EXPECT_TRUE(f.take_changed());
  EXPECT_EQ(f.status().state, FenceState::uploaded);
  EXPECT_EQ(f.status().detail, "fence uploaded (5 items)");
}

TEST(FenceUpload, ARefusalOrSilenceFailsNamed) {
  FenceUpload f({}, {});
  Wire w;
  f.start(site(), kOrigin, std::nullopt, kVehicle, 0, w.out());
  f.on_ack(ack(ml::mission_result::kNoSpace, 1));
  EXPECT_EQ(f.status().state, FenceState::failed);
  EXPECT_EQ(f.status().detail, "fence upload failed: refused: MAV_MISSION_NO_SPACE (4)");

  FenceUpload g({1.0, 2, 255}, {});
  Wire w2;
  g.start(site(), kOrigin, std::nullopt, kVehicle, 0, w2.out());
  for (double t = 0.5; t < 4.0; t += 0.5) g.poll(t, kVehicle, w2.out());
  EXPECT_EQ(w2.sent.size(), 3U);  // 1 + 2 retries of MISSION_COUNT
  EXPECT_EQ(g.status().state, FenceState::failed);
  EXPECT_EQ(
      g.status().detail,
      "fence upload failed: MISSION_COUNT timed out: no MISSION_REQUEST_INT after 3 attempts");
}

TEST(FenceUpload, WithoutKeepOutZonesNothingGoesOut) {
  FenceUpload f({}, {});
  Wire w;
  f.start({square("aisle", ZoneKind::slow)}, std::nullopt, std::nullopt, kVehicle, 0, w.out());
  EXPECT_TRUE(w.sent.empty());
  EXPECT_EQ(f.status().state, FenceState::failed);
  EXPECT_EQ(f.status().detail, "fence not uploaded: no keep-out zone (slow zones are not fences)");
}

TEST(FenceUpload, WaitsForTheEkfOriginSettingTheConfiguredOneFirst) {
  FenceUpload f({}, {1.0, 1});
  Wire w;
  const ml::GeoOrigin configured{515000000, -1000000, 10000};
  f.start(site(), std::nullopt, configured, kVehicle, 0, w.out());
  EXPECT_EQ(f.status().state, FenceState::uploading);
  EXPECT_EQ(f.status().detail, "fence waiting for the EKF origin (GPS_GLOBAL_ORIGIN)");
  ASSERT_EQ(w.sent.size(), 2U);
  const auto& set = std::get<ml::SetGpsGlobalOrigin>(w.sent[0]);
  EXPECT_EQ(set.latitude, configured.lat_e7);
  EXPECT_EQ(set.target_system, 3);
  const auto& rq = std::get<ml::CommandLong>(w.sent[1]);
  EXPECT_EQ(rq.command, 512);
  EXPECT_EQ(rq.param[0], 49.0F);
  f.on_origin(configured, kVehicle, 0.3, w.out());
  ASSERT_EQ(w.sent.size(), 3U);
  EXPECT_EQ(std::get<ml::MissionCount>(w.sent[2]).mission_type, 1);
  f.on_origin(configured, kVehicle, 0.4, w.out());  // not waiting any more: nothing
  EXPECT_EQ(w.sent.size(), 3U);
}

TEST(FenceUpload, NoOriginAfterTheRetriesFailsNamed) {
  FenceUpload f({}, {1.0, 1});
  Wire w;
  f.start(site(), std::nullopt, std::nullopt, kVehicle, 0, w.out());
  for (double t = 0.5; t < 3.0; t += 0.5) f.poll(t, kVehicle, w.out());
  EXPECT_EQ(w.sent.size(), 2U);  // 1 + 1 retry, no SET without a configured origin
  EXPECT_EQ(f.status().state, FenceState::failed);
  EXPECT_EQ(f.status().detail,
            "fence upload failed: no EKF origin: no GPS_GLOBAL_ORIGIN after 2 "
            "MAV_CMD_REQUEST_MESSAGE attempts");
}

}  // namespace
}  // namespace agv
