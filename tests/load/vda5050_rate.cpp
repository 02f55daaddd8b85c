// Load tool for tests/load/vda5050_rate.sh (not a test): how many VDA 5050 visualization
// messages per second the station's receive path handles (MqttClient's network thread: topic
// read back, message parsed). One publisher client sends `vehicles` vehicles' visualization at
// `rate_hz` each for `seconds` (rate 0: as fast as it can); one subscriber client parses every
// message. Prints one JSON line: sent, received, parsed, messages/s, and the subscriber thread's
// CPU time per message; then the parser alone, in a loop, per message.
// Usage: vda5050_rate URL VEHICLES RATE_HZ SECONDS
#include <time.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "server/vda5050/message_json.hpp"
#include "server/vda5050/mqtt_client.hpp"
#include "server/vda5050/topics.hpp"

namespace {

namespace v = agv::vda5050;
using Clock = std::chrono::steady_clock;

double thread_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

struct Receiver {
  std::atomic<std::uint64_t> received{0}, parsed{0};
  double cpu_first = -1.0, cpu_last = 0.0;  // network thread only
  void on_message(const std::string& topic, std::string_view payload) {
    if (cpu_first < 0.0) cpu_first = thread_cpu_s();
    received.fetch_add(1, std::memory_order_relaxed);
    const auto t = v::parse_topic(topic);
    if (t && t->topic == v::Topic::visualization && v::parse_visualization(payload).ok())
      parsed.fetch_add(1, std::memory_order_relaxed);
    cpu_last = thread_cpu_s();
  }
};

v::Visualization sample(v::HeaderCounter& counter, double t) {
  v::Visualization m;
  m.header = counter.next(v::Topic::visualization);
  m.agvPosition = v::AgvPosition{t, 0.5 * t, 0.1, "world", {}, true, 0.9, {}};
  m.velocity = v::Velocity{0.5, 0.0, 0.01};
  return m;
}

std::unique_ptr<v::MqttClient> connect(const std::string& url, const std::string& id,
                                       v::MqttClient::MessageHandler on_message) {
  v::MqttOptions o;
  o.url = *v::parse_mqtt_url(url);
  o.client_id = id;
  auto c = v::MqttClient::start(o, std::move(on_message), nullptr);
  if (!c.ok()) {
    std::fprintf(stderr, "%s\n", c.problem().detail.c_str());
    std::exit(1);
  }
  for (int i = 0; i < 500 && !(*c)->connected(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return std::move(*c);
}

double parser_ns_per_message() {
  v::HeaderCounter counter("load", "agv_0");
  const std::string text = v::serialize(sample(counter, 1.0));
  const int n = 100000;
  std::uint64_t ok = 0;
  const auto t0 = Clock::now();
  for (int i = 0; i < n; ++i) ok += v::parse_visualization(text).ok() ? 1 : 0;
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  return ok == static_cast<std::uint64_t>(n) ? s / n * 1e9 : -1.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: vda5050_rate URL VEHICLES RATE_HZ SECONDS\n");
    return 2;
  }
  const std::string url = argv[1];
  const int vehicles = std::atoi(argv[2]);
  const double rate_hz = std::atof(argv[3]);
  const double seconds = std::atof(argv[4]);
  Receiver rx;
  auto sub = connect(url, "load-sub",
                     [&](const std::string& t, std::string_view p) { rx.on_message(t, p); });
  if (!sub->subscribe(v::wildcard_of("uagv", v::Topic::visualization), 0).ok()) return 1;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto pub = connect(url, "load-pub", nullptr);
  std::vector<std::unique_ptr<v::HeaderCounter>> counters;
  std::vector<std::string> topics;
  for (int i = 0; i < vehicles; ++i) {
    counters.push_back(std::make_unique<v::HeaderCounter>("load", "agv_" + std::to_string(i)));
    topics.push_back(
        v::topic_of({"uagv", "load", "agv_" + std::to_string(i)}, v::Topic::visualization));
  }
  std::uint64_t sent = 0;
  const auto t0 = Clock::now();
  for (int round = 0;; ++round) {
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    if (t >= seconds) break;
    for (int i = 0; i < vehicles; ++i)
      if (pub->publish(topics[i], v::serialize(sample(*counters[i], t)), 0, false).ok()) ++sent;
    if (rate_hz > 0.0)
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>((round + 1) / rate_hz)));
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  std::this_thread::sleep_for(std::chrono::seconds(1));  // let the last messages arrive
  sub->stop();
  pub->stop();
  const double cpu = rx.cpu_last - rx.cpu_first;
  const auto received = rx.received.load();
  std::printf(
      "{\"vehicles\":%d,\"rate_hz\":%g,\"seconds\":%.2f,\"sent\":%llu,\"received\":%llu,"
      "\"parsed\":%llu,\"received_per_s\":%.0f,\"subscriber_cpu_s\":%.3f,"
      "\"subscriber_cpu_us_per_message\":%.2f,\"parser_alone_ns_per_message\":%.0f}\n",
      vehicles, rate_hz, elapsed, static_cast<unsigned long long>(sent),
      static_cast<unsigned long long>(received), static_cast<unsigned long long>(rx.parsed.load()),
      static_cast<double>(received) / elapsed, cpu,
      received ? cpu / static_cast<double>(received) * 1e6 : 0.0, parser_ns_per_message());
  return 0;
}
