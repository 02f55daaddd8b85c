// The VDA 5050 messages (server/vda5050): every seed of fuzz/corpus/vda5050 (each checked against
// the 2.0 JSON schemas of vda-5050-cli by tests/vda5050) parses and is written back as the same
// document; the readings of docs/vda5050.md (1.1 key, actionName); every mistake at its pointer;
// topics, QoS and the per-topic headerId.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/vda5050/message_json.hpp"
#include "server/vda5050/topics.hpp"

namespace agv::vda5050 {
namespace {

using nlohmann::json;

std::string seed(const std::string& name) {
  std::ifstream in(std::string(AGV_SOURCE_DIR) + "/fuzz/corpus/vda5050/" + name + ".json");
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_FALSE(ss.str().empty()) << name;
  return ss.str();
}

std::vector<std::string> pointers_of(const Problem& p) {
  std::vector<std::string> out;
  for (const Issue& i : p.issues) out.push_back(i.pointer);
  return out;
}

template <class Message, class Parse>
void expect_written_back(const std::string& name, Parse parse) {
  const std::string text = seed(name);
  const Result<Message> m = parse(text);
  ASSERT_TRUE(m.ok()) << name << ": " << m.problem().detail << " "
                      << (m.problem().issues.empty() ? "" : m.problem().issues[0].pointer);
  EXPECT_EQ(to_json(*m), json::parse(text)) << name;
  const Result<Message> again = parse(serialize(*m));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(*again, *m);
}

TEST(Vda5050Messages, EverySeedIsWrittenBackAsTheSameDocument) {
  expect_written_back<Order>("order", parse_order);
  expect_written_back<InstantActions>("instant_actions", parse_instant_actions);
  expect_written_back<State>("state", parse_state);
  expect_written_back<Connection>("connection", parse_connection);
  expect_written_back<Visualization>("visualization", parse_visualization);
  expect_written_back<Factsheet>("factsheet", parse_factsheet);
}

TEST(Vda5050Messages, OrderFieldsAreRead) {
  const Result<Order> o = parse_order(seed("order"));
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->header.serialNumber, "leader.1");
  EXPECT_EQ(o->orderId, "run-7-leader");
  ASSERT_EQ(o->nodes.size(), 3u);
  EXPECT_TRUE(o->nodes[1].released);
  EXPECT_FALSE(o->nodes[2].released);
  ASSERT_TRUE(o->nodes[0].nodePosition.has_value());
  EXPECT_EQ(o->nodes[0].nodePosition->allowedDeviationXy, 0.25);
  EXPECT_EQ(o->nodes[1].actions.at(0).blockingType, BlockingType::HARD);
  EXPECT_EQ(o->nodes[1].actions.at(0).actionParameters.at(0).value, json(2.5));
  EXPECT_EQ(o->edges.at(1).orientationType, OrientationType::TANGENTIAL);
  EXPECT_EQ(o->edges.at(1).trajectory->controlPoints.size(), 2u);
}

TEST(Vda5050Messages, StateFieldsAreRead) {
  const Result<State> s = parse_state(seed("state"));
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->driving);
  EXPECT_EQ(s->lastNodeId, "wp0");
  ASSERT_TRUE(s->agvPosition.has_value());
  EXPECT_EQ(s->agvPosition->mapId, "world");
  EXPECT_DOUBLE_EQ(s->agvPosition->x, 1.5);
  ASSERT_EQ(s->errors.size(), 1u);
  EXPECT_EQ(s->errors[0].errorDescription, "order update rejected: lower orderUpdateId");
  EXPECT_EQ(s->errors[0].errorReferences.at(0).referenceValue, "run-7-leader");
  EXPECT_EQ(s->actionStates.at(0).actionStatus, ActionStatus::WAITING);
}

TEST(Vda5050Messages, InstantActionsUnderTheOldKeyAreReadAndWrittenAsActions) {
  const Result<InstantActions> m = parse_instant_actions(seed("instant_actions_1_1"));
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(m->actions.size(), 1u);
  EXPECT_EQ(m->actions[0].actionType, "startPause");
  const json out = to_json(*m);
  EXPECT_TRUE(out.contains("actions"));
  EXPECT_FALSE(out.contains("instantActions"));
}

TEST(Vda5050Messages, InstantActionNamedByActionNameIsRead) {
  json j = json::parse(seed("instant_actions"));
  j["actions"][0].erase("actionType");
  j["actions"][0]["actionName"] = "stopPause";
  const Result<InstantActions> m = instant_actions_from_json(j);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->actions[0].actionType, "stopPause");
  EXPECT_TRUE(to_json(*m)["actions"][0].contains("actionType"));
  // In an order, only actionType names an action.
  json o = json::parse(seed("order"));
  o["nodes"][1]["actions"][0].erase("actionType");
  o["nodes"][1]["actions"][0]["actionName"] = "pick";
  const Result<Order> order = order_from_json(o);
  ASSERT_FALSE(order.ok());
  EXPECT_EQ(pointers_of(order.problem()),
            std::vector<std::string>{"/nodes/1/actions/0/actionType"});
}

TEST(Vda5050Messages, EveryMistakeIsNamedAtItsPointer) {
  json o = json::parse(seed("order"));
  o["nodes"][1].erase("nodeId");
  o["edges"][0]["sequenceId"] = -1;
  o["edges"][1]["orientationType"] = "SIDEWAYS";
  o["nodes"][0]["nodePosition"]["theta"] = 4.0;
  o["orderUpdateId"] = 1.5;
  o["nodes"][1]["actions"][0]["actionParameters"][0]["value"] = nullptr;
  const Result<Order> r = order_from_json(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.problem().kind, Problem::Kind::invalid);
  const std::vector<std::string> expected{
      "/orderUpdateId",      "/nodes/0/nodePosition/theta",
      "/nodes/1/nodeId",     "/nodes/1/actions/0/actionParameters/0/value",
      "/edges/0/sequenceId", "/edges/1/orientationType"};
  EXPECT_EQ(pointers_of(r.problem()), expected);
}

TEST(Vda5050Messages, StateRequiresItsFields) {
  json s = json::parse(seed("state"));
  s.erase("batteryState");
  s.erase("headerId");
  s["agvPosition"].erase("mapId");
  s["errors"][0]["errorLevel"] = "SEVERE";
  s["nodeStates"] = "none";
  const Result<State> r = state_from_json(s);
  ASSERT_FALSE(r.ok());
  const std::vector<std::string> expected{"/headerId", "/nodeStates", "/agvPosition/mapId",
                                          "/batteryState", "/errors/0/errorLevel"};
  EXPECT_EQ(pointers_of(r.problem()), expected);
}

TEST(Vda5050Messages, IntegersMayBeWrittenWithAFractionOfZero) {
  json c = json::parse(seed("connection"));
  c["headerId"] = 7.0;
  const Result<Connection> r = connection_from_json(c);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->header.headerId, 7u);
  c["headerId"] = 4294967296.0;  // one past uint32
  EXPECT_FALSE(connection_from_json(c).ok());
}

TEST(Vda5050Messages, TextThatIsNotAMessageIsRefused) {
  const Result<Connection> not_json = parse_connection("{\"headerId\":");
  ASSERT_FALSE(not_json.ok());
  EXPECT_EQ(not_json.problem().kind, Problem::Kind::malformed);
  const Result<Connection> not_object = parse_connection("[1,2]");
  ASSERT_FALSE(not_object.ok());
  EXPECT_EQ(pointers_of(not_object.problem()), std::vector<std::string>{""});
  const Result<Order> too_large = parse_order(std::string(kMaxMessageBytes + 1, ' '));
  ASSERT_FALSE(too_large.ok());
  EXPECT_EQ(too_large.problem().kind, Problem::Kind::bad_request);
  EXPECT_FALSE(parse_state(std::string(100, '[') + std::string(100, ']')).ok());
}

TEST(Vda5050Topics, TopicsAreBuiltAndReadBack) {
  const VehicleAddress a{"uagv", "KIT", "0001"};
  EXPECT_EQ(topic_of(a, Topic::order), "uagv/v2/KIT/0001/order");
  EXPECT_EQ(topic_of(a, Topic::instantActions), "uagv/v2/KIT/0001/instantActions");
  EXPECT_EQ(wildcard_of("uagv", Topic::state), "uagv/v2/+/+/state");
  const auto parsed = parse_topic("uagv/v2/KIT/0001/connection");
  ASSERT_TRUE(parsed.has_value());
  EXPECT_EQ(parsed->address, a);
  EXPECT_EQ(parsed->topic, Topic::connection);
  EXPECT_FALSE(parse_topic("uagv/v1/KIT/0001/state").has_value());
  EXPECT_FALSE(parse_topic("uagv/v2/KIT/0001/status").has_value());
  EXPECT_FALSE(parse_topic("uagv/v2/KIT/0001/state/extra").has_value());
  EXPECT_FALSE(parse_topic("uagv/v2//0001/state").has_value());
}

TEST(Vda5050Topics, AddressElementsAreChecked) {
  EXPECT_TRUE(check_address({"uagv", "KIT", "A-z_0.9:x"}).ok());
  const Status bad = check_address({"uagv", "K+T", "no space"});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(pointers_of(bad.problem()),
            (std::vector<std::string>{"/manufacturer", "/serialNumber"}));
  EXPECT_TRUE(topic_element_problem("", false).has_value());
  EXPECT_TRUE(topic_element_problem("a/b", false).has_value());
  EXPECT_TRUE(topic_element_problem("$SYS", false).has_value());
}

TEST(Vda5050Topics, QosIsOneAndRetainedForConnectionOnly) {
  for (std::size_t i = 0; i < kTopicCount; ++i) {
    const auto t = static_cast<Topic>(i);
    EXPECT_EQ(qos_of(t), t == Topic::connection ? 1 : 0) << name_of(t);
    EXPECT_EQ(retained(t), t == Topic::connection) << name_of(t);
  }
}

TEST(Vda5050Topics, HeaderIdCountsPerTopic) {
  HeaderCounter counter("agv-station", "leader.1");
  EXPECT_EQ(counter.next(Topic::order).headerId, 0u);
  EXPECT_EQ(counter.next(Topic::order).headerId, 1u);
  const Header h = counter.next(Topic::instantActions);
  EXPECT_EQ(h.headerId, 0u);
  EXPECT_EQ(h.version, "2.0.0");
  EXPECT_EQ(h.manufacturer, "agv-station");
  EXPECT_EQ(h.serialNumber, "leader.1");
  EXPECT_EQ(counter.next(Topic::order).headerId, 2u);
  // From several threads, every id once.
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      for (int i = 0; i < 1000; ++i) (void)counter.next(Topic::state);
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(counter.next(Topic::state).headerId, 4000u);
}

TEST(Vda5050Topics, TimestampsAreIso8601Utc) {
  EXPECT_EQ(iso8601_utc(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(iso8601_utc(1492256403120), "2017-04-15T11:40:03.120Z");
}

}  // namespace
}  // namespace agv::vda5050
