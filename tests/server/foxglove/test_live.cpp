// The live Foxglove protocol without sockets: a client's subscribe/unsubscribe rules and its
// answers to bad input, the messageData head, and the catalog's channels coming and going with
// the worlds of the snapshots. The transport and a client that is not ours:
// tests/foxglove/live.test.mjs.
#include "server/foxglove/live.hpp"

#include <gtest/gtest.h>

namespace agv::foxglove {
namespace {

using nlohmann::json;

const ChannelExists kUpTo10 = [](std::uint32_t c) { return c <= 10; };

json only(const std::vector<std::string>& replies) {
  EXPECT_EQ(replies.size(), 1u);
  return replies.empty() ? json() : json::parse(replies.front());
}

TEST(LiveClient, SubscribesAndUnsubscribes) {
  LiveClient c;
  EXPECT_TRUE(
      c.handle_text(
           R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":1,"channelId":5}]})",
           kUpTo10)
          .empty());
  EXPECT_EQ(c.subscription_of(3), 0u);
  EXPECT_EQ(c.subscription_of(5), 1u);
  EXPECT_FALSE(c.subscription_of(4));
  EXPECT_TRUE(c.handle_text(R"({"op":"unsubscribe","subscriptionIds":[0]})", kUpTo10).empty());
  EXPECT_FALSE(c.subscription_of(3));
  EXPECT_EQ(c.subscriptions(), 1u);
  // After unsubscribing, the id may be used again.
  EXPECT_TRUE(
      c.handle_text(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":4}]})", kUpTo10)
          .empty());
  EXPECT_EQ(c.subscription_of(4), 0u);
}

TEST(LiveClient, RefusesReusedIdsUnknownChannelsAndDoubleSubscriptions) {
  LiveClient c;
  ASSERT_TRUE(
      c.handle_text(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":2}]})", kUpTo10)
          .empty());
  const auto replies = c.handle_text(
      R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":3},{"id":2,"channelId":2},{"id":3,"channelId":99}]})",
      kUpTo10);
  ASSERT_EQ(replies.size(), 3u);
  EXPECT_NE(replies[0].find("subscription id 1 in use"), std::string::npos);
  EXPECT_NE(replies[1].find("channel 2 already subscribed"), std::string::npos);
  EXPECT_NE(replies[2].find("no channel 99"), std::string::npos);
  EXPECT_EQ(c.subscriptions(), 1u) << "nothing changed";
  EXPECT_EQ(only(c.handle_text(R"({"op":"unsubscribe","subscriptionIds":[42]})", kUpTo10))["level"],
            1);
}

TEST(LiveClient, AnswersBadInputWithAnErrorStatusAndChangesNothing) {
  LiveClient c;
  const std::string deep = std::string(20, '[') + std::string(20, ']');
  for (const std::string& text :
       {std::string("not json"), std::string("[1,2]"), std::string(R"({"op":7})"),
        std::string(R"({"op":"advertise","channels":[]})"), std::string(R"({"op":"subscribe"})"),
        std::string(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})"),
        std::string(R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})"),
        std::string(R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})"),
        deep, std::string(kMaxClientMessageBytes + 1, ' ')}) {
    const json r = only(c.handle_text(text, kUpTo10));
    EXPECT_EQ(r["op"], "status") << text.substr(0, 60);
    EXPECT_EQ(r["level"], 2) << text.substr(0, 60);
  }
  EXPECT_EQ(c.subscriptions(), 0u);
  EXPECT_EQ(only(c.handle_binary("\x01\x02"))["level"], 2);
}

TEST(LiveClient, CapsTheRepliesToOneMessage) {
  LiveClient c;
  json subs = json::array();
  for (int i = 0; i < 100; ++i) subs.push_back({{"id", i}, {"channelId", 1000 + i}});
  const auto replies =
      c.handle_text(json{{"op", "subscribe"}, {"subscriptions", subs}}.dump(), kUpTo10);
  ASSERT_EQ(replies.size(), 9u);
  EXPECT_NE(replies.back().find("and 92 more errors"), std::string::npos);
}

TEST(LiveClient, ForgetsChannelsThatWentAway) {
  LiveClient c;
  ASSERT_TRUE(
      c.handle_text(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":7}]})", kUpTo10)
          .empty());
  c.forget_channels({7});
  EXPECT_FALSE(c.subscription_of(7));
  EXPECT_EQ(c.subscriptions(), 0u);
}

TEST(LiveFrames, MessageDataHeadIsLittleEndian) {
  const std::string h = message_data_head(0x01020304u, 0x1122334455667788ull);
  EXPECT_EQ(h, std::string("\x01\x04\x03\x02\x01\x88\x77\x66\x55\x44\x33\x22\x11", 13));
}

Snapshot world_of(const std::string& run_id, const std::vector<std::string>& ids) {
  Snapshot s;
  for (const auto& id : ids) {
    VehicleState v;
    v.id = id;
    s.vehicles.push_back(v);
  }
  RunView r;
  r.run_id = run_id;
  r.vehicle_count = ids.size();
  s.runs.push_back(r);
  return s;
}

TEST(LiveCatalog, ChannelsComeAndGoWithTheWorlds) {
  LiveCatalog c;
  ASSERT_EQ(c.all().size(), 4u) << "/tf, /scene, /grid, /events";
  const auto idle = c.update(world_of("", {"a", "b"}));
  EXPECT_EQ(idle.added.size(), 6u);
  EXPECT_TRUE(idle.removed.empty());
  EXPECT_TRUE(c.update(world_of("", {"a", "b"})).empty()) << "same worlds, same channels";
  const auto pose_a = c.id_of("", "/vehicles/a/pose");
  ASSERT_TRUE(pose_a);
  const auto run = c.update(world_of("r-1", {"a", "b"}));
  EXPECT_EQ(run.added.size(), 6u);
  EXPECT_EQ(run.removed.size(), 6u);
  const auto run_pose_a = c.id_of("r-1", "/vehicles/a/pose");
  ASSERT_TRUE(run_pose_a);
  EXPECT_GT(*run_pose_a, *pose_a) << "ids are never reused";
  EXPECT_FALSE(c.find(*pose_a));
  EXPECT_EQ(c.all().size(), 10u);
  EXPECT_TRUE(c.id_of(std::string{kEveryWorld}, "/tf"));
}

TEST(LiveMessages, OnePosePerVehicleAndOneTransformMessage) {
  LiveCatalog c;
  Snapshot s = world_of("r-1", {"a", "b"});
  s.wall_ms = 1'700'000'000'000;
  s.vehicles[0].pose = {1.0, 2.0, 0.5};
  c.update(s);
  const auto msgs = live_messages(s, c, nullptr, true, false);
  std::map<std::uint32_t, int> per_channel;
  for (const auto& m : msgs) {
    ++per_channel[m.channel_id];
    EXPECT_EQ(m.t_ns, 1'700'000'000'000'000'000ull);
  }
  EXPECT_EQ(per_channel[*c.id_of("r-1", "/vehicles/a/pose")], 1);
  EXPECT_EQ(per_channel[*c.id_of("r-1", "/vehicles/b/state")], 1);
  EXPECT_EQ(per_channel[*c.id_of(std::string{kEveryWorld}, "/tf")], 1);
  EXPECT_EQ(per_channel.count(*c.id_of(std::string{kEveryWorld}, "/grid")), 0u) << "not due";
  for (const auto& m : msgs)
    if (m.channel_id == *c.id_of("r-1", "/vehicles/a/pose")) {
      const json p = json::parse(*m.payload);
      EXPECT_DOUBLE_EQ(p["pose"]["position"]["x"], 1.0);
      EXPECT_DOUBLE_EQ(p["pose"]["position"]["y"], 2.0);
      EXPECT_NEAR(p["pose"]["orientation"]["z"].get<double>(), std::sin(0.25), 1e-12);
    }
}

TEST(LiveMessages, TheSceneDrawsTheWorldsRouteAndClearsThePreviousWorlds) {
  LiveCatalog c;
  Snapshot s = world_of("r-1", {"a", "b"});
  c.update(s);
  WorldScene scene;
  scene.route = {{0.0, 0.0}, {6.0, 0.0}, {28.0, 0.0}};
  const SceneLookup lookup = [&](const std::string& run_id, const std::string&) {
    return run_id == "r-1" ? &scene : nullptr;
  };
  const auto scene_id = *c.id_of(std::string{kEveryWorld}, "/scene");
  int seen = 0;
  for (const auto& m : live_messages(s, c, lookup, true, false)) {
    if (m.channel_id != scene_id) continue;
    ++seen;
    const json u = json::parse(*m.payload);
    ASSERT_EQ(u["deletions"].size(), 1u);
    EXPECT_EQ(u["deletions"][0]["type"], 1) << "delete all: the worlds changed";
    bool route = false;
    for (const json& e : u["entities"])
      if (e["id"] == "obstacles/r-1")
        for (const json& l : e["lines"]) route = route || l["points"].size() == 3;
    EXPECT_TRUE(route) << u.dump().substr(0, 400);
  }
  EXPECT_EQ(seen, 1);
  // Without the world's statics (worlds unchanged) nothing is deleted.
  for (const auto& m : live_messages(s, c, lookup, false, false)) {
    if (m.channel_id == scene_id) {
      EXPECT_TRUE(json::parse(*m.payload)["deletions"].empty());
    }
  }
}

}  // namespace
}  // namespace agv::foxglove
