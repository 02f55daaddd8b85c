// The VDA 5050 source (server/vda5050/vda5050_source) against a real broker: positions of the
// registered vehicles into the Fleet (state and visualization), the mapId rule, refused and
// unregistered messages, the vehicle's errors for the run, a connection OFFLINE silencing the
// vehicle for the watchdog, and the Commander: stop = one startPause (2.0: pause mode on), resume
// = one stopPause (off), cancel = cancelOrder, sent with the 2.0 key `actions`; no order update
// to a vehicle that is away.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/vda5050/vda5050_source.hpp"
#include "tests/server/vda5050/mosquitto_broker.hpp"

namespace agv::vda5050 {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using test::MosquittoBroker;

TEST(Vda5050MapRule, ScenarioMapOrNoneNamed) {
  EXPECT_TRUE(map_accepted("site", "site"));
  EXPECT_TRUE(map_accepted("anything", ""));  // the scenario names no map
  EXPECT_TRUE(map_accepted("", "site"));      // the vehicle names none
  EXPECT_FALSE(map_accepted("other", "site"));
}

/// Messages a test vehicle receives on its instantActions topic.
struct VehicleInbox {
  std::mutex m;
  std::condition_variable cv;
  std::vector<json> actions;
  bool wait_count(std::size_t n) {
    std::unique_lock lock(m);
    return cv.wait_for(lock, 5s, [&] { return actions.size() >= n; });
  }
};

ExternalVehicle vda_vehicle(const std::string& id, const std::string& map_name) {
  ExternalVehicle v;
  v.spec.id = id;
  v.spec.source = VehicleSource::vda5050;
  v.link.manufacturer = "acme";
  v.link.serial_number = id;
  v.map_name = map_name;
  return v;
}

std::string state_json(double x, const std::string& map, const std::string& errors = "[]") {
  return R"({"headerId":1,"timestamp":"2026-01-01T00:00:00.000Z","version":"2.0.0",
    "manufacturer":"acme","serialNumber":"agv1","orderId":"","orderUpdateId":0,"lastNodeId":"",
    "lastNodeSequenceId":0,"driving":false,"operatingMode":"AUTOMATIC","nodeStates":[],
    "edgeStates":[],"actionStates":[],"batteryState":{"batteryCharge":80,"charging":false},
    "errors":)" +
         errors + R"(,"safetyState":{"eStop":"NONE","fieldViolation":false},
    "agvPosition":{"x":)" +
         std::to_string(x) + R"(,"y":2,"theta":0.5,"mapId":")" + map +
         R"(","positionInitialized":true}})";
}

std::string connection_json(const std::string& state) {
  return R"({"headerId":2,"timestamp":"2026-01-01T00:00:00.000Z","version":"2.0.0",
    "manufacturer":"acme","serialNumber":"agv1","connectionState":")" +
         state + R"("})";
}

class Vda5050SourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!MosquittoBroker::available()) GTEST_SKIP() << "no /usr/sbin/mosquitto";
    broker_ = std::make_unique<MosquittoBroker>();
    fleet_.register_vehicles({vda_vehicle("agv1", "site"), vda_vehicle("agv2", "")});
    Vda5050SourceOptions o;
    o.mqtt.url = *parse_mqtt_url(broker_->url());
    auto s = Vda5050Source::start(o, fleet_);
    ASSERT_TRUE(s.ok()) << s.problem().detail;
    source_ = std::move(*s);
    MqttOptions vo;
    vo.url = o.mqtt.url;
    vo.client_id = "test-vehicle";
    auto v = MqttClient::start(
        vo,
        [this](const std::string&, std::string_view payload) {
          std::lock_guard lock(inbox_.m);
          inbox_.actions.push_back(json::parse(payload));
          inbox_.cv.notify_all();
        },
        [](bool, const std::string&) {});
    ASSERT_TRUE(v.ok());
    vehicle_ = std::move(*v);
    ASSERT_TRUE(vehicle_->subscribe("uagv/v2/acme/agv1/instantActions", 0).ok());
    ASSERT_TRUE(vehicle_->subscribe("uagv/v2/acme/+/order", 0).ok());
    ASSERT_TRUE(wait_until([&] { return vehicle_->connected() && source_->connected(); }));
    std::this_thread::sleep_for(100ms);  // the subscriptions reach the broker
  }
  template <class Pred>
  static bool wait_until(Pred pred) {
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (!pred()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(10ms);
    }
    return true;
  }
  /// Waits until the vehicle's detail in the Fleet is `detail`.
  bool wait_detail(const std::string& id, const std::string& detail) {
    return wait_until([&] {
      for (const auto& v : fleet_.vehicles())
        if (v.id == id && v.detail == detail) return true;
      return false;
    });
  }
  void publish(const std::string& subtopic, const std::string& payload,
               const std::string& serial = "agv1") {
    ASSERT_TRUE(
        vehicle_->publish("uagv/v2/acme/" + serial + "/" + subtopic, payload, 0, false).ok());
  }

  std::unique_ptr<MosquittoBroker> broker_;
  Fleet fleet_;
  std::unique_ptr<Vda5050Source> source_;
  std::unique_ptr<MqttClient> vehicle_;
  VehicleInbox inbox_;
};

TEST_F(Vda5050SourceTest, StatePositionOnTheScenarioMapFeedsTheFleet) {
  publish("state", state_json(1.5, "site"));
  ASSERT_TRUE(wait_until([&] { return fleet_.pose("agv1").has_value(); }));
  EXPECT_DOUBLE_EQ(fleet_.pose("agv1")->pose.x, 1.5);
  EXPECT_DOUBLE_EQ(fleet_.pose("agv1")->pose.theta, 0.5);
  EXPECT_EQ(fleet_.link("agv1"), LinkState::ok);
  // Another map: dropped, counted.
  publish("state", state_json(9.0, "elsewhere"));
  ASSERT_TRUE(wait_until([&] { return source_->stats().off_map == 1; }));
  EXPECT_DOUBLE_EQ(fleet_.pose("agv1")->pose.x, 1.5);
}

TEST_F(Vda5050SourceTest, ErrorsInTheVehiclesWordsMalformedAndUnregistered) {
  publish("state", state_json(1.0, "site",
                              R"([{"errorType":"orderError","errorLevel":"WARNING",
                                  "errorDescription":"edge e3 not reachable"}])"));
  ASSERT_TRUE(wait_until([&] {
    for (const auto& v : fleet_.vehicles())
      if (v.id == "agv1" && v.detail.find("edge e3 not reachable") != std::string::npos)
        return true;
    return false;
  }));
  // The errors as the run reads them (Fleet::errors, the run's events and alarms): an order
  // error refuses an order; an error referring to another topic does not.
  ASSERT_EQ(fleet_.errors("agv1").size(), 1u);
  EXPECT_EQ(fleet_.errors("agv1")[0],
            (VehicleError{"orderError", false, "edge e3 not reachable", "", true}));
  publish("state", state_json(1.0, "site",
                              R"([{"errorType":"validationError","errorLevel":"FATAL",
                                  "errorReferences":[{"referenceKey":"topic","referenceValue":
                                  "instantActions"},{"referenceKey":"headerId","referenceValue":"4"}]}])"));
  ASSERT_TRUE(wait_until([&] {
    const auto e = fleet_.errors("agv1");
    return e.size() == 1 && e[0].type == "validationError";
  }));
  EXPECT_EQ(fleet_.errors("agv1")[0],
            (VehicleError{"validationError", true, "", "topic=instantActions, headerId=4", false}));
  publish("state", state_json(1.0, "site"));
  ASSERT_TRUE(wait_until([&] { return fleet_.errors("agv1").empty(); }));
  publish("state", R"({"headerId":"one"})");
  ASSERT_TRUE(wait_until([&] { return source_->stats().malformed == 1; }));
  ASSERT_TRUE(vehicle_->publish("uagv/v2/acme/ghost/state", state_json(0, "site"), 0, false).ok());
  ASSERT_TRUE(wait_until([&] { return source_->stats().unregistered == 1; }));
  EXPECT_EQ(fleet_.unregistered().size(), 1u);
}

TEST_F(Vda5050SourceTest, OfflineSilencesTheVehicleUntilOnline) {
  publish("connection", connection_json("CONNECTIONBROKEN"));
  ASSERT_TRUE(wait_detail("agv1", "connection CONNECTIONBROKEN"));
  publish("visualization", R"({"headerId":3,"timestamp":"2026-01-01T00:00:00.000Z",
    "version":"2.0.0","manufacturer":"acme","serialNumber":"agv1",
    "agvPosition":{"x":4,"y":0,"theta":0,"mapId":"site","positionInitialized":true}})");
  ASSERT_TRUE(wait_until([&] { return source_->stats().offline == 1; }));
  EXPECT_FALSE(fleet_.pose("agv1").has_value());
  publish("connection", connection_json("ONLINE"));
  publish("state", state_json(2.0, "site"));
  ASSERT_TRUE(wait_until([&] { return fleet_.pose("agv1").has_value(); }));
}

TEST_F(Vda5050SourceTest, BackAfterABrokenConnectionTheNextStopPausesAgain) {
  // While away it missed what was sent (a clean session): its pause mode is not known.
  EXPECT_TRUE(fleet_.stop("agv1"));
  ASSERT_TRUE(inbox_.wait_count(1));
  publish("connection", connection_json("CONNECTIONBROKEN"));
  publish("connection", connection_json("ONLINE"));
  ASSERT_TRUE(wait_detail("agv1", "connection ONLINE"));
  EXPECT_TRUE(fleet_.stop("agv1"));
  ASSERT_TRUE(inbox_.wait_count(2));
  std::lock_guard lock(inbox_.m);
  EXPECT_EQ(inbox_.actions[1]["actions"][0]["actionType"], "startPause");
}

TEST_F(Vda5050SourceTest, StopStartsPauseOnceResumeStopsItOnceCancelOrder) {
  EXPECT_TRUE(fleet_.stop("agv1"));
  EXPECT_TRUE(fleet_.stop("agv1"));  // repeated while paused: not sent again
  ASSERT_TRUE(inbox_.wait_count(1));
  EXPECT_TRUE(fleet_.command("agv1", {0.3, 0.0, 0.5}));  // the run goes on: stopPause
  EXPECT_TRUE(fleet_.command("agv1", {0.3, 0.0, 0.5}));
  ASSERT_TRUE(inbox_.wait_count(2));
  source_->cancel_order("agv1");
  ASSERT_TRUE(inbox_.wait_count(3));
  std::this_thread::sleep_for(100ms);
  std::lock_guard lock(inbox_.m);
  ASSERT_EQ(inbox_.actions.size(), 3u);
  const char* types[] = {"startPause", "stopPause", "cancelOrder"};
  for (std::size_t i = 0; i < 3; ++i) {
    const json& m = inbox_.actions[i];
    EXPECT_EQ(m["headerId"], i);  // counts per topic from 0
    EXPECT_EQ(m["serialNumber"], "agv1");
    ASSERT_TRUE(m.contains("actions"));  // the 2.0 key
    EXPECT_EQ(m["actions"][0]["actionType"], types[i]);
  }
  EXPECT_EQ(fleet_.engagement("agv1"), Engagement::idle);
  EXPECT_TRUE(fleet_.engage("agv1"));
  EXPECT_EQ(fleet_.engagement("agv1"), Engagement::engaged);
}

TEST_F(Vda5050SourceTest, RelayLeaderRouteOrderAndFollowerRollingUpdates) {
  // agv2's map is unnamed; agv1's is "site".
  publish("state", state_json(0.0, "site"), "agv1");
  publish("state", state_json(-3.0, "site"), "agv2");
  ASSERT_TRUE(wait_until([&] { return fleet_.pose("agv1") && fleet_.pose("agv2"); }));
  MissionSpec m;
  m.leader = "agv1";
  m.followers = {"agv2"};
  m.formation.offsets = {{-1.5, 0.0}};
  m.waypoints = {{6.0, 0.0}};
  EXPECT_TRUE(fleet_.send_mission("agv1", m));
  EXPECT_TRUE(fleet_.send_mission("agv2", m));
  ASSERT_TRUE(inbox_.wait_count(2));
  fleet_.set_relay_edges({{"agv2", "agv1"}});
  publish("state", state_json(1.0, "site"), "agv1");  // the slot moved 1 m: an update
  ASSERT_TRUE(inbox_.wait_count(3));
  ASSERT_TRUE(wait_until([&] { return source_->stats().order_updates == 1; }));
  EXPECT_GT(source_->stats().order_latency_ns_max, 0u);
  // The follower away: no update (it would miss it and refuse the next); back, one update
  // stitched on the last base it received.
  publish("connection", connection_json("CONNECTIONBROKEN"), "agv2");
  ASSERT_TRUE(wait_detail("agv2", "connection CONNECTIONBROKEN"));
  publish("state", state_json(2.0, "site"), "agv1");
  ASSERT_TRUE(wait_until([&] { return std::abs(fleet_.pose("agv1")->pose.x - 2.0) < 1e-9; }));
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(source_->stats().order_updates, 1u);
  publish("connection", connection_json("ONLINE"), "agv2");
  ASSERT_TRUE(wait_detail("agv2", "connection ONLINE"));
  publish("state", state_json(3.0, "site"), "agv1");
  ASSERT_TRUE(inbox_.wait_count(4));
  std::lock_guard lock(inbox_.m);
  EXPECT_EQ(inbox_.actions[3]["orderUpdateId"], 2);
  EXPECT_EQ(inbox_.actions[3]["nodes"][0], inbox_.actions[2]["nodes"].back());  // the stitch
  const json& leader = inbox_.actions[0];
  EXPECT_EQ(leader["serialNumber"], "agv1");
  ASSERT_EQ(leader["nodes"].size(), 2u);  // its pose, the waypoint
  EXPECT_EQ(leader["nodes"][1]["nodePosition"]["mapId"], "site");
  const json& first = inbox_.actions[1];
  const json& update = inbox_.actions[2];
  EXPECT_EQ(first["serialNumber"], "agv2");
  EXPECT_EQ(first["orderUpdateId"], 0);
  // agv2's scenario names no map: its nodes are on the map its positions are on.
  EXPECT_EQ(first["nodes"][0]["nodePosition"]["mapId"], "site");
  EXPECT_EQ(update["orderId"], first["orderId"]);
  EXPECT_EQ(update["orderUpdateId"], 1);
  EXPECT_EQ(update["headerId"], 1);  // the second order message to agv2
  // The slot 1.5 m behind the leader at x = 1, heading 0.5 rad (state_json's theta).
  EXPECT_NEAR(update["nodes"].back()["nodePosition"]["x"].get<double>(), 1.0 - 1.5 * std::cos(0.5),
              1e-9);
}

}  // namespace
}  // namespace agv::vda5050
