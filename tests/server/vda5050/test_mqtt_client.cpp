// The MQTT client wrapper (server/vda5050/mqtt_client) against a real broker (mosquitto on a
// loopback port, mosquitto_broker.hpp): URLs, publish/subscribe, retained QoS 1, the last will
// of a client that dies, reconnection with its subscriptions after the broker comes back, and
// credentials from the environment.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/vda5050/mqtt_client.hpp"
#include "tests/server/vda5050/mosquitto_broker.hpp"

namespace agv::vda5050 {
namespace {

using namespace std::chrono_literals;
using test::MosquittoBroker;

/// What a client saw, with waits for it.
struct Inbox {
  std::mutex m;
  std::condition_variable cv;
  std::vector<std::pair<std::string, std::string>> messages;
  std::vector<std::pair<bool, std::string>> changes;

  MqttClient::MessageHandler on_message() {
    return [this](const std::string& topic, std::string_view payload) {
      const std::lock_guard lock(m);
      messages.emplace_back(topic, std::string(payload));
      cv.notify_all();
    };
  }
  MqttClient::ConnectionHandler on_connection() {
    return [this](bool up, const std::string& reason) {
      const std::lock_guard lock(m);
      changes.emplace_back(up, reason);
      cv.notify_all();
    };
  }
  template <class Pred>
  bool wait(Pred pred, std::chrono::milliseconds timeout = 5000ms) {
    std::unique_lock lock(m);
    return cv.wait_for(lock, timeout, [&] { return pred(); });
  }
  bool wait_message(const std::string& topic, const std::string& payload) {
    return wait([&] {
      for (const auto& [t, p] : messages)
        if (t == topic && p == payload) return true;
      return false;
    });
  }
  bool wait_connected(bool up, std::size_t nth = 1) {
    return wait([&] {
      std::size_t n = 0;
      for (const auto& c : changes) n += c.first == up ? 1 : 0;
      return n >= nth;
    });
  }
};

MqttOptions options_for(const MosquittoBroker& broker, const std::string& id) {
  MqttOptions o;
  o.url = *parse_mqtt_url(broker.url());
  o.client_id = id;
  return o;
}

std::unique_ptr<MqttClient> connect(const MqttOptions& o, Inbox& inbox) {
  Result<std::unique_ptr<MqttClient>> c =
      MqttClient::start(o, inbox.on_message(), inbox.on_connection());
  EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.problem().detail);
  EXPECT_TRUE(inbox.wait_connected(true));
  return std::move(*c);
}

#define REQUIRE_BROKER()                                                           \
  if (!MosquittoBroker::available()) GTEST_SKIP() << "mosquitto is not installed"; \
  static_assert(true)

TEST(MqttUrl, ReadsSchemesHostsAndPorts) {
  EXPECT_EQ(*parse_mqtt_url("mqtt://127.0.0.1:1883"), (MqttUrl{false, "127.0.0.1", 1883}));
  EXPECT_EQ(*parse_mqtt_url("mqtts://broker.example"), (MqttUrl{true, "broker.example", 8883}));
  EXPECT_EQ(*parse_mqtt_url("127.0.0.1:1884"), (MqttUrl{false, "127.0.0.1", 1884}));
  EXPECT_EQ(*parse_mqtt_url("mqtt://[::1]:1885/"), (MqttUrl{false, "::1", 1885}));
  for (const char* bad : {"http://x:1", "mqtt://:1883", "mqtt://host:0", "mqtt://host:70000",
                          "mqtt://host:", "mqtt://host:12a", "mqtt://[::1", "mqtt://u@host:1"}) {
    const Result<MqttUrl> r = parse_mqtt_url(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.problem().kind, Problem::Kind::invalid) << bad;
    EXPECT_FALSE(r.problem().issues.empty()) << bad;
  }
}

TEST(MqttClient, PublishesAndReceivesThroughTheBroker) {
  REQUIRE_BROKER();
  MosquittoBroker broker;
  Inbox a, b;
  auto sub = connect(options_for(broker, "sub"), a);
  ASSERT_TRUE(sub->subscribe("uagv/v2/+/+/state", 0).ok());
  auto pub = connect(options_for(broker, "pub"), b);
  // The subscription is in place once a message published after it arrives; retry until then.
  ASSERT_TRUE(a.wait(
                  [&] {
                    (void)pub->publish("uagv/v2/KIT/0001/state", "{\"n\":1}", 0, false);
                    return !a.messages.empty();
                  },
                  100ms) ||
              a.wait([&] { return !a.messages.empty(); }));
  EXPECT_EQ(a.messages.front().first, "uagv/v2/KIT/0001/state");
  EXPECT_EQ(a.messages.front().second, "{\"n\":1}");
  EXPECT_GE(sub->received(), 1u);
  EXPECT_GE(pub->published(), 1u);
}

TEST(MqttClient, RetainedQos1MessageReachesALaterSubscriber) {
  REQUIRE_BROKER();
  MosquittoBroker broker;
  Inbox a, b;
  auto pub = connect(options_for(broker, "pub"), a);
  ASSERT_TRUE(pub->publish("uagv/v2/KIT/0001/connection", "ONLINE", 1, true).ok());
  std::this_thread::sleep_for(100ms);
  auto sub = connect(options_for(broker, "sub"), b);
  ASSERT_TRUE(sub->subscribe("uagv/v2/KIT/0001/connection", 1).ok());
  EXPECT_TRUE(b.wait_message("uagv/v2/KIT/0001/connection", "ONLINE"));
}

TEST(MqttClient, OptionsTheLibraryRefusesAreAProblem) {
  MqttOptions o;
  o.url = MqttUrl{false, "127.0.0.1", 1883};
  o.keepalive_s = 2;  // below the library's minimum of 5 s
  const auto c = MqttClient::start(o, nullptr, nullptr);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.problem().kind, Problem::Kind::invalid);
}

TEST(MqttClient, PublishWhileDisconnectedIsUnavailable) {
  MqttOptions o;
  o.url = MqttUrl{false, "127.0.0.1", 1};  // nothing listens on port 1
  Inbox inbox;
  auto c = MqttClient::start(o, inbox.on_message(), inbox.on_connection());
  ASSERT_TRUE(c.ok());
  const Status s = (*c)->publish("t", "x", 0, false);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.problem().kind, Problem::Kind::unavailable);
  const auto t0 = std::chrono::steady_clock::now();
  (*c)->stop();  // does not wait for the backoff
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
}

TEST(MqttClient, TheBrokerSendsTheWillOfAClientThatDies) {
  REQUIRE_BROKER();
  MosquittoBroker broker;
  Inbox watcher;
  auto sub = connect(options_for(broker, "watcher"), watcher);
  ASSERT_TRUE(sub->subscribe("uagv/v2/KIT/0002/connection", 1).ok());
  std::this_thread::sleep_for(100ms);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // a vehicle that connects with a will and then dies without DISCONNECT
    MqttOptions o = options_for(broker, "dying");
    o.will = MqttWill{"uagv/v2/KIT/0002/connection", "CONNECTIONBROKEN", 1, true};
    std::atomic<bool> up{false};
    auto c = MqttClient::start(o, nullptr, [&](bool u, const std::string&) { up = u; });
    for (int i = 0; i < 300 && !up; ++i) std::this_thread::sleep_for(10ms);
    ::_exit(up ? 0 : 3);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_TRUE(watcher.wait_message("uagv/v2/KIT/0002/connection", "CONNECTIONBROKEN"));
}

TEST(MqttClient, ReconnectsAndSubscribesAgainAfterTheBrokerComesBack) {
  REQUIRE_BROKER();
  MosquittoBroker broker;
  Inbox a, b;
  auto sub = connect(options_for(broker, "sub"), a);
  ASSERT_TRUE(sub->subscribe("x/#", 0).ok());
  broker.stop();
  ASSERT_TRUE(a.wait_connected(false));
  EXPECT_FALSE(sub->connected());
  // A client started while the broker is away connects once it is back.
  Inbox early;
  auto late =
      MqttClient::start(options_for(broker, "early"), early.on_message(), early.on_connection());
  ASSERT_TRUE(late.ok());
  broker.start();
  ASSERT_TRUE(a.wait_connected(true, 2));
  EXPECT_TRUE(early.wait_connected(true));
  auto pub = connect(options_for(broker, "pub"), b);
  ASSERT_TRUE(a.wait(
                  [&] {
                    (void)pub->publish("x/y", "again", 0, false);
                    return !a.messages.empty();
                  },
                  100ms) ||
              a.wait([&] { return !a.messages.empty(); }));
  EXPECT_EQ(a.messages.front().second, "again");
}

TEST(MqttClient, CredentialsComeFromTheEnvironment) {
  REQUIRE_BROKER();
  MosquittoBroker broker("station", "s3cret");
  Inbox refused;
  auto anonymous =
      MqttClient::start(options_for(broker, "anon"), refused.on_message(), refused.on_connection());
  ASSERT_TRUE(anonymous.ok());
  ASSERT_TRUE(refused.wait([&] { return !refused.changes.empty(); }));
  EXPECT_FALSE(refused.changes.front().first);
  EXPECT_NE(refused.changes.front().second.find("refused"), std::string::npos);
  (*anonymous)->stop();

  ::setenv("AGV_MQTT_USERNAME", "station", 1);
  ::setenv("AGV_MQTT_PASSWORD", "s3cret", 1);
  MqttOptions o = options_for(broker, "station");
  apply_environment_credentials(o);
  ::unsetenv("AGV_MQTT_USERNAME");
  ::unsetenv("AGV_MQTT_PASSWORD");
  EXPECT_EQ(o.username, "station");
  Inbox ok;
  auto c = connect(o, ok);
  EXPECT_TRUE(c->connected());
}

}  // namespace
}  // namespace agv::vda5050
