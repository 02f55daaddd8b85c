#pragma once
// The station's one MQTT client: a small class over Eclipse Mosquitto's C library (libmosquitto,
// docs/vda5050.md says why). It connects to `mqtt://host:port` or `mqtts://host:port` (TLS),
// with a last will when asked, the username and password of AGV_MQTT_USERNAME /
// AGV_MQTT_PASSWORD, reconnects with a growing backoff when the broker is away or goes away (and
// subscribes again), publishes with a QoS and retain flag, and hands every message and every
// connection change to the caller's callbacks on the client's own network thread.
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "server/core/result.hpp"

struct mosquitto;  // libmosquitto's handle; only mqtt_client.cpp includes its header

namespace agv::vda5050 {

/// Where the broker is. `mqtt://` is plain TCP (default port 1883), `mqtts://` TLS (8883).
struct MqttUrl {
  bool tls = false;
  std::string host;
  int port = 1883;
  friend bool operator==(const MqttUrl&, const MqttUrl&) = default;
};

/// `mqtt://127.0.0.1:1883`, `mqtts://broker.example:8883`, `mqtt://[::1]:1883`; a bare
/// `host:port` is read as `mqtt://host:port`. The Problem names what is wrong.
Result<MqttUrl> parse_mqtt_url(std::string_view text);

/// A message the broker sends on the client's behalf when the connection breaks.
struct MqttWill {
  std::string topic;
  std::string payload;
  int qos = 1;
  bool retain = true;
};

struct MqttOptions {
  MqttUrl url;
  std::string client_id;  ///< empty: the broker assigns one (clean session)
  std::optional<std::string> username;
  std::optional<std::string> password;
  std::optional<MqttWill> will;
  int keepalive_s = 10;      ///< 5..65535; the broker declares the client gone after 1.5 × this
  int reconnect_min_s = 1;   ///< first wait before reconnecting
  int reconnect_max_s = 30;  ///< the wait grows (min × n², libmosquitto's) up to this
  std::string ca_file;       ///< TLS: the CA bundle (empty: the system's certificates)
};

/// Sets username and password from AGV_MQTT_USERNAME and AGV_MQTT_PASSWORD when they are set
/// (the command line never carries a password).
void apply_environment_credentials(MqttOptions& options);

class MqttClient {
 public:
  /// Called on the client's network thread; must return quickly and must not call stop().
  using MessageHandler = std::function<void(const std::string& topic, std::string_view payload)>;
  /// `connected` true after every (re)connection, false after every loss; `reason` says why.
  using ConnectionHandler = std::function<void(bool connected, const std::string& reason)>;

  /// Starts the network thread and the first connection attempt. Fails only on options the
  /// library refuses (a bad will topic, a TLS file that cannot be read); a broker that is not
  /// there yet is retried with the backoff.
  static Result<std::unique_ptr<MqttClient>> start(MqttOptions options, MessageHandler on_message,
                                                   ConnectionHandler on_connection);
  ~MqttClient();
  MqttClient(const MqttClient&) = delete;
  MqttClient& operator=(const MqttClient&) = delete;

  /// Queues a message; `unavailable` while not connected (nothing is queued then).
  Status publish(const std::string& topic, std::string_view payload, int qos, bool retain);
  /// Subscribes now (when connected) and again after every reconnection.
  Status subscribe(const std::string& pattern, int qos);
  bool connected() const;
  /// Disconnects in order (the broker does not send the will) and joins the network thread.
  void stop();

  /// Messages received and published since start (for the diagnostics and benchmarks).
  std::uint64_t received() const;
  std::uint64_t published() const;

 private:
  struct Callbacks;
  MqttClient(MqttOptions options, MessageHandler on_message, ConnectionHandler on_connection);
  Status configure();
  int try_connect();
  void retry_first_connect();
  void on_connect(int rc);
  void on_disconnect(int rc);
  void on_message(const std::string& topic, std::string_view payload);

  MqttOptions options_;
  MessageHandler on_message_;
  ConnectionHandler on_connection_;
  mosquitto* mosq_ = nullptr;
  mutable std::mutex mutex_;  // guards subscriptions_, connected_, stopped_
  std::vector<std::pair<std::string, int>> subscriptions_;
  bool connected_ = false;
  bool stopped_ = false;
  bool loop_running_ = false;
  std::condition_variable stop_cv_;  // wakes retry_first_connect on stop()
  std::thread first_connect_;
  std::uint64_t received_ = 0;   // network thread only
  std::uint64_t published_ = 0;  // under mutex_
};

}  // namespace agv::vda5050
