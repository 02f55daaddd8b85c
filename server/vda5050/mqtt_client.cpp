// MqttClient over libmosquitto: options set before the first connection, the threaded network
// loop (mosquitto_loop_start) that reconnects with the backoff by itself, callbacks forwarded to
// the caller, subscriptions renewed on every connection.
#include "server/vda5050/mqtt_client.hpp"

#include <mosquitto.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <limits>

namespace agv::vda5050 {

namespace {

Problem url_problem(std::string detail) {
  return Problem::of(Problem::Kind::invalid, "not an MQTT broker URL",
                     {Issue{"", std::move(detail)}});
}

std::string error_text(int rc) {
  if (rc == MOSQ_ERR_ERRNO) return "system error";
  return mosquitto_strerror(rc);
}

Problem library_problem(std::string_view what, int rc) {
  return Problem::of(rc == MOSQ_ERR_NO_CONN ? Problem::Kind::unavailable : Problem::Kind::internal,
                     std::string(what) + ": " + error_text(rc));
}

/// libmosquitto's global state, initialised once for the process (never cleaned up: other
/// clients may still run while one is destroyed).
void init_library_once() {
  static const int rc = mosquitto_lib_init();
  (void)rc;
}

}  // namespace

Result<MqttUrl> parse_mqtt_url(std::string_view text) {
  MqttUrl url;
  std::string_view rest = text;
  if (rest.starts_with("mqtts://")) {
    url.tls = true;
    url.port = 8883;
    rest.remove_prefix(8);
  } else if (rest.starts_with("mqtt://")) {
    rest.remove_prefix(7);
  } else if (rest.find("://") != std::string_view::npos) {
    return url_problem("the scheme must be mqtt:// or mqtts://");
  }
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  std::string_view port_text;
  if (rest.starts_with("[")) {  // [IPv6]:port
    const std::size_t close = rest.find(']');
    if (close == std::string_view::npos) return url_problem("an IPv6 address needs its ']'");
    url.host = std::string(rest.substr(1, close - 1));
    std::string_view after = rest.substr(close + 1);
    if (!after.empty() && !after.starts_with(":")) return url_problem("expected ':port' after ']'");
    if (!after.empty()) port_text = after.substr(1);
  } else {
    const std::size_t colon = rest.rfind(':');
    url.host = std::string(rest.substr(0, colon));
    if (colon != std::string_view::npos) port_text = rest.substr(colon + 1);
  }
  if (url.host.empty()) return url_problem("the host is missing");
  if (url.host.find_first_of("/@?# ") != std::string::npos)
    return url_problem("the host may not hold '/', '@', '?', '#' or spaces");
  if (!port_text.empty() || rest.ends_with(":")) {
    int port = 0;
    const auto [end, ec] =
        std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
    if (ec != std::errc{} || end != port_text.data() + port_text.size() || port < 1 || port > 65535)
      return url_problem("the port must be a number in 1..65535");
    url.port = port;
  }
  return url;
}

void apply_environment_credentials(MqttOptions& options) {
  if (const char* user = std::getenv("AGV_MQTT_USERNAME"); user != nullptr && *user != '\0')
    options.username = user;
  if (const char* pass = std::getenv("AGV_MQTT_PASSWORD"); pass != nullptr) options.password = pass;
}

/// The C callbacks: each finds its MqttClient in the handle's user data.
struct MqttClient::Callbacks {
  static void connect(mosquitto*, void* self, int rc) {
    static_cast<MqttClient*>(self)->on_connect(rc);
  }
  static void disconnect(mosquitto*, void* self, int rc) {
    static_cast<MqttClient*>(self)->on_disconnect(rc);
  }
  static void message(mosquitto*, void* self, const mosquitto_message* m) {
    if (m == nullptr || m->topic == nullptr) return;
    const std::string_view payload(static_cast<const char*>(m->payload),
                                   static_cast<std::size_t>(m->payloadlen));
    static_cast<MqttClient*>(self)->on_message(m->topic, payload);
  }
};

MqttClient::MqttClient(MqttOptions options, MessageHandler on_message,
                       ConnectionHandler on_connection)
    : options_(std::move(options)),
      on_message_(std::move(on_message)),
      on_connection_(std::move(on_connection)) {}

Result<std::unique_ptr<MqttClient>> MqttClient::start(MqttOptions options,
                                                      MessageHandler on_message,
                                                      ConnectionHandler on_connection) {
  init_library_once();
  std::unique_ptr<MqttClient> client(
      new MqttClient(std::move(options), std::move(on_message), std::move(on_connection)));
  const char* id =
      client->options_.client_id.empty() ? nullptr : client->options_.client_id.c_str();
  client->mosq_ = mosquitto_new(id, true, client.get());
  if (client->mosq_ == nullptr)
    return Problem::of(Problem::Kind::internal, "mosquitto_new failed (out of memory?)");
  if (Status s = client->configure(); !s) return std::move(s).take_problem();
  if (const int loop = mosquitto_loop_start(client->mosq_); loop != MOSQ_ERR_SUCCESS)
    return library_problem("cannot start the MQTT network thread", loop);
  client->loop_running_ = true;
  const int rc = client->try_connect();
  if (rc == MOSQ_ERR_INVAL)
    return Problem::of(Problem::Kind::invalid, "MQTT options refused (host, port, keepalive)");
  // libmosquitto's loop retries a connection it once had, but not a first attempt that failed
  // (its thread waits for a first connection), so until then this thread retries.
  if (rc != MOSQ_ERR_SUCCESS)
    client->first_connect_ = std::thread([c = client.get()] { c->retry_first_connect(); });
  return client;
}

int MqttClient::try_connect() {
  return mosquitto_connect_async(mosq_, options_.url.host.c_str(), options_.url.port,
                                 options_.keepalive_s);
}

void MqttClient::retry_first_connect() {
  int delay_s = std::max(1, options_.reconnect_min_s);
  std::unique_lock lock(mutex_);
  while (!stopped_) {
    if (stop_cv_.wait_for(lock, std::chrono::seconds(delay_s), [this] { return stopped_; })) return;
    lock.unlock();
    const int rc = try_connect();
    lock.lock();
    if (rc == MOSQ_ERR_SUCCESS) return;
    delay_s = std::min(delay_s * 2, std::max(delay_s, options_.reconnect_max_s));
  }
}

Status MqttClient::configure() {
  mosquitto_connect_callback_set(mosq_, &Callbacks::connect);
  mosquitto_disconnect_callback_set(mosq_, &Callbacks::disconnect);
  mosquitto_message_callback_set(mosq_, &Callbacks::message);
  mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
  int rc = mosquitto_reconnect_delay_set(mosq_, static_cast<unsigned>(options_.reconnect_min_s),
                                         static_cast<unsigned>(options_.reconnect_max_s), true);
  if (rc != MOSQ_ERR_SUCCESS) return library_problem("reconnect delay", rc);
  if (options_.username) {
    rc = mosquitto_username_pw_set(mosq_, options_.username->c_str(),
                                   options_.password ? options_.password->c_str() : nullptr);
    if (rc != MOSQ_ERR_SUCCESS) return library_problem("username/password", rc);
  }
  if (options_.will) {
    const MqttWill& w = *options_.will;
    if (w.payload.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      return Problem::of(Problem::Kind::invalid, "the last will is too large");
    rc = mosquitto_will_set(mosq_, w.topic.c_str(), static_cast<int>(w.payload.size()),
                            w.payload.data(), w.qos, w.retain);
    if (rc != MOSQ_ERR_SUCCESS) return library_problem("last will", rc);
  }
  if (options_.url.tls) {
    const char* ca_file = options_.ca_file.empty() ? nullptr : options_.ca_file.c_str();
    const char* ca_path = ca_file == nullptr ? "/etc/ssl/certs" : nullptr;
    rc = mosquitto_tls_set(mosq_, ca_file, ca_path, nullptr, nullptr, nullptr);
    if (rc != MOSQ_ERR_SUCCESS) return library_problem("TLS", rc);
  }
  return Ok{};
}

MqttClient::~MqttClient() {
  stop();
  if (mosq_ != nullptr) mosquitto_destroy(mosq_);
}

void MqttClient::stop() {
  {
    const std::lock_guard lock(mutex_);
    if (stopped_) return;
    stopped_ = true;
  }
  stop_cv_.notify_all();
  if (first_connect_.joinable()) first_connect_.join();
  if (mosq_ == nullptr) return;
  mosquitto_disconnect(mosq_);  // also ends a loop still waiting for its first connection
  // Not forced: the disconnect request ends the loop, and loop_stop wakes it from a backoff wait
  // (cancelling the thread could leave a callback's lock held).
  if (loop_running_) mosquitto_loop_stop(mosq_, false);
  loop_running_ = false;
  const std::lock_guard lock(mutex_);
  connected_ = false;
}

Status MqttClient::publish(const std::string& topic, std::string_view payload, int qos,
                           bool retain) {
  if (payload.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return Problem::of(Problem::Kind::invalid, "the message is too large");
  if (!connected())
    return Problem::of(Problem::Kind::unavailable, "not connected to the MQTT broker");
  const int rc = mosquitto_publish(mosq_, nullptr, topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), qos, retain);
  if (rc != MOSQ_ERR_SUCCESS) return library_problem("publish on " + topic, rc);
  const std::lock_guard lock(mutex_);
  ++published_;
  return Ok{};
}

Status MqttClient::subscribe(const std::string& pattern, int qos) {
  bool now = false;
  {
    const std::lock_guard lock(mutex_);
    subscriptions_.emplace_back(pattern, qos);
    now = connected_;
  }
  if (!now) return Ok{};  // on_connect subscribes
  const int rc = mosquitto_subscribe(mosq_, nullptr, pattern.c_str(), qos);
  if (rc != MOSQ_ERR_SUCCESS) return library_problem("subscribe to " + pattern, rc);
  return Ok{};
}

bool MqttClient::connected() const {
  const std::lock_guard lock(mutex_);
  return connected_;
}

std::uint64_t MqttClient::received() const {
  const std::lock_guard lock(mutex_);
  return received_;
}

std::uint64_t MqttClient::published() const {
  const std::lock_guard lock(mutex_);
  return published_;
}

void MqttClient::on_connect(int rc) {
  if (rc != 0) {
    if (on_connection_)
      on_connection_(false, std::string("refused: ") + mosquitto_connack_string(rc));
    return;
  }
  std::vector<std::pair<std::string, int>> subscriptions;
  {
    const std::lock_guard lock(mutex_);
    connected_ = true;
    subscriptions = subscriptions_;
  }
  for (const auto& [pattern, qos] : subscriptions)
    mosquitto_subscribe(mosq_, nullptr, pattern.c_str(), qos);
  if (on_connection_) on_connection_(true, "connected");
}

void MqttClient::on_disconnect(int rc) {
  {
    const std::lock_guard lock(mutex_);
    connected_ = false;
  }
  if (on_connection_) on_connection_(false, rc == 0 ? "disconnected" : "connection lost");
}

void MqttClient::on_message(const std::string& topic, std::string_view payload) {
  {
    const std::lock_guard lock(mutex_);
    ++received_;
  }
  if (on_message_) on_message_(topic, payload);
}

}  // namespace agv::vda5050
