// MissionUpload without sockets: the mission protocol's upload direction against a fake clock.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "server/link/mavlink/mission_upload.hpp"
#include "tests/server/link/recording_wire.hpp"

namespace agv {
namespace {

namespace ml = mavlink;

using Wire = test::RecordingWire<ml::Message, MissionUpload::Send>;

std::vector<ml::MissionItemInt> items(std::size_t n) {
  std::vector<ml::MissionItemInt> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i].seq = static_cast<std::uint16_t>(i);
  return v;
}

ml::MissionAck ack(std::uint8_t type, std::uint8_t target = 255) {
  ml::MissionAck a;
  a.type = type;
  a.target_system = target;
  return a;
}

constexpr MavlinkTarget kVehicle{3, 1};

/// An upload to kVehicle of `n` items started at t = 0, and the wire it sends on.
struct StartedUpload {
  MissionUpload u;
  Wire w;
  explicit StartedUpload(std::size_t n, MissionUploadOptions options = {}) : u(options) {
    u.start(items(n), kVehicle, 0, w.out());
  }
};

/// The upload ended, and failed saying `failure`.
void expect_failure(const std::optional<MissionUpload::Done>& done, const std::string& failure) {
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->accepted);
  EXPECT_EQ(done->failure, failure);
}

TEST(MissionUpload, StartSendsTheCount) {
  StartedUpload started(3);
  auto& [u, w] = started;
  EXPECT_TRUE(u.active());
  EXPECT_EQ(u.size(), 3U);
  ASSERT_EQ(w.sent.size(), 1U);
  const auto& c = std::get<ml::MissionCount>(w.sent[0]);
  EXPECT_EQ(c.count, 3);
  EXPECT_EQ(c.target_system, 3);
  EXPECT_EQ(c.target_component, 1);
  EXPECT_EQ(c.mission_type, 0);
}

TEST(MissionUpload, AnswersEveryRequestAndAcceptsTheAckAfterAllItems) {
  StartedUpload started(2);
  auto& [u, w] = started;
  u.on_request(0, 255, 0, kVehicle, 0.1, w.out());
  u.on_request(0, 0, 0, kVehicle, 0.2, w.out());  // repeated (our item was lost), target 0 = any
  u.on_request(1, 255, 0, kVehicle, 0.3, w.out());
  ASSERT_EQ(w.sent.size(), 4U);
  EXPECT_EQ(std::get<ml::MissionItemInt>(w.sent[1]).seq, 0);
  EXPECT_EQ(std::get<ml::MissionItemInt>(w.sent[2]).seq, 0);
  const auto& item1 = std::get<ml::MissionItemInt>(w.sent[3]);
  EXPECT_EQ(item1.seq, 1);
  EXPECT_EQ(item1.target_system, 3);
  EXPECT_EQ(item1.target_component, 1);
  const auto done = u.on_ack(ack(ml::mission_result::kAccepted));
  ASSERT_TRUE(done);
  EXPECT_TRUE(done->accepted);
  EXPECT_FALSE(u.active());
}

TEST(MissionUpload, IgnoresRequestsAndAcksNotOurs) {
  StartedUpload started(2);
  auto& [u, w] = started;
  u.on_request(0, 42, 0, kVehicle, 0.1, w.out());   // another GCS
  u.on_request(0, 255, 1, kVehicle, 0.1, w.out());  // the fence, not the mission
  u.on_request(2, 255, 0, kVehicle, 0.1, w.out());  // beyond the mission
  EXPECT_EQ(w.sent.size(), 1U);
  EXPECT_FALSE(u.on_ack(ack(0, 42)));
  ml::MissionAck fence = ack(0);
  fence.mission_type = 1;
  EXPECT_FALSE(u.on_ack(fence));
  EXPECT_TRUE(u.active());
}

TEST(MissionUpload, EarlyAcceptedAckFails) {
  StartedUpload started(3);
  auto& [u, w] = started;
  u.on_request(0, 255, 0, kVehicle, 0.1, w.out());
  expect_failure(u.on_ack(ack(ml::mission_result::kAccepted)),
                 "MISSION_ACK accepted after only 1 of 3 items were requested");
}

TEST(MissionUpload, RefusalIsNamed) {
  StartedUpload started(3);
  auto& [u, w] = started;
  expect_failure(u.on_ack(ack(ml::mission_result::kNoSpace)), "refused: MAV_MISSION_NO_SPACE (4)");
  EXPECT_FALSE(u.active());
}

TEST(MissionUpload, CountResentThenTimesOut) {
  StartedUpload started(2);
  auto& [u, w] = started;
  EXPECT_FALSE(u.poll(0.99, kVehicle, w.out()));
  EXPECT_FALSE(u.poll(1.0, kVehicle, w.out()));
  EXPECT_FALSE(u.poll(2.0, kVehicle, w.out()));
  ASSERT_EQ(w.sent.size(), 3U);
  for (const auto& m : w.sent) EXPECT_TRUE(std::holds_alternative<ml::MissionCount>(m));
  expect_failure(u.poll(3.0, kVehicle, w.out()),
                 "MISSION_COUNT timed out: no MISSION_REQUEST_INT after 3 attempts");
  EXPECT_FALSE(u.active());
}

TEST(MissionUpload, LastItemResentThenTimesOut) {
  StartedUpload started(3, MissionUploadOptions{0.5, 1, 255});
  auto& [u, w] = started;
  u.on_request(1, 255, 0, kVehicle, 0.2, w.out());
  EXPECT_FALSE(u.poll(0.7, kVehicle, w.out()));
  ASSERT_EQ(w.sent.size(), 3U);
  EXPECT_EQ(std::get<ml::MissionItemInt>(w.sent[2]).seq, 1);
  expect_failure(u.poll(1.2, kVehicle, w.out()),
                 "timed out after item 1: no MISSION_REQUEST_INT or MISSION_ACK after 2 attempts");
}

TEST(MissionUpload, CancelStopsEverything) {
  StartedUpload started(1);
  auto& [u, w] = started;
  u.cancel();
  EXPECT_FALSE(u.active());
  EXPECT_FALSE(u.poll(10, kVehicle, w.out()));
  u.on_request(0, 255, 0, kVehicle, 10, w.out());
  EXPECT_FALSE(u.on_ack(ack(0)));
  EXPECT_EQ(w.sent.size(), 1U);
}

}  // namespace
}  // namespace agv
