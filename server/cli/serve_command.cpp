#include "server/cli/serve_command.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "server/api/api.hpp"
#include "server/http/foxglove_server.hpp"
#include "server/http/http_server.hpp"
#include "server/link/fleet.hpp"
#include "server/link/json/json_source.hpp"
#include "server/link/json/json_udp.hpp"
#include "server/link/mavlink/mavlink_source.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"
#include "server/vda5050/vda5050_source.hpp"

namespace agv {

namespace fs = std::filesystem;

namespace {

std::string random_hex(std::size_t bytes) {
  std::random_device rd;
  std::string out;
  const char* hex = "0123456789abcdef";
  for (std::size_t i = 0; i < bytes; ++i) {
    const unsigned b = rd() & 0xffU;
    out.push_back(hex[b >> 4]);
    out.push_back(hex[b & 15U]);
  }
  return out;
}

// The token file beside the database: read it, or create it (0600, never overwritten).
bool load_or_create_token(const std::string& path, std::string& token, std::string* error) {
  {
    std::ifstream in(path);
    if (in && std::getline(in, token) && !token.empty()) return true;
  }
  token = random_hex(24);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    if (error) *error = "cannot create the token file " + path;
    return false;
  }
  const std::string line = token + "\n";
  const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  ::close(fd);
  if (!ok && error) *error = "cannot write the token file " + path;
  return ok;
}

/// Starts the UDP source `source` listening on `bind` (the value of `flag`; "off": none) and
/// feeding `fleet`. False, with *error naming the flag, when it cannot listen there.
template <class Options, class Source>
bool start_udp_source(const char* flag, const std::string& bind, Fleet& fleet,
                      std::unique_ptr<Source>& source, std::string* error) {
  if (bind == "off") return true;
  Options options;
  options.bind = bind;
  std::string err;
  source = Source::start(options, fleet, &err);
  if (source) return true;
  if (error) *error = flag + (" " + bind) + ": " + err + " (give another HOST:PORT, or off)";
  return false;
}

/// The VDA 5050 source on the broker `url` ("off": none), feeding `fleet`. False, with *error
/// naming the flag, when the URL is not one (a broker not there yet is retried, not an error).
bool start_vda5050_source(const std::string& url, Fleet& fleet,
                          std::unique_ptr<vda5050::Vda5050Source>& source, std::string* error) {
  if (url == "off") return true;
  vda5050::Vda5050SourceOptions options;
  Result<vda5050::MqttUrl> parsed = vda5050::parse_mqtt_url(url);
  if (!parsed.ok()) {
    if (error) *error = "--mqtt " + url + ": " + parsed.problem().detail;
    return false;
  }
  options.mqtt.url = *parsed;
  vda5050::apply_environment_credentials(options.mqtt);
  auto started = vda5050::Vda5050Source::start(std::move(options), fleet);
  if (!started.ok()) {
    if (error) *error = "--mqtt " + url + ": " + started.problem().detail;
    return false;
  }
  source = std::move(*started);
  return true;
}

/// What the VDA 5050 source did, at shutdown: the figures of docs/benchmarks.md come from here.
void log_vda5050_stats(const vda5050::Vda5050SourceStats& s) {
  const double mean_us = s.order_updates ? static_cast<double>(s.order_latency_ns_sum) / 1e3 /
                                               static_cast<double>(s.order_updates)
                                         : 0.0;
  spdlog::info(
      "vda5050: {} messages, {} poses, {} malformed, {} off map, {} orders, {} instant actions, "
      "{} follower order updates (leader pose in -> update out: mean {:.0f} us, max {:.0f} us)",
      s.messages, s.poses, s.malformed, s.off_map, s.orders, s.instant_actions, s.order_updates,
      mean_us, static_cast<double>(s.order_latency_ns_max) / 1e3);
}

}  // namespace

double parse_speed(const std::string& text) {
  if (text == "max") return 0.0;
  double v = -1.0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || !(v >= 0.0) || v > 1e9) return -1.0;
  return v;
}

struct Station::Impl {
  ServeOptions options;
  std::string host;
  std::string token;
  std::string token_file;
  std::unique_ptr<RunStore> store;
  std::unique_ptr<SampleWriter> writer;
  std::unique_ptr<Fleet> fleet;            // before runs: outlives the run manager that uses it
  std::unique_ptr<MavlinkSource> mavlink;  // before runs: the run's final stops go through them
  std::unique_ptr<JsonSource> json;
  std::unique_ptr<vda5050::Vda5050Source> vda5050;  // before runs, as the UDP sources
  std::unique_ptr<RunManager> runs;
  std::unique_ptr<Api> api;
  std::unique_ptr<HttpServer> http;
  std::unique_ptr<FoxgloveServer> foxglove;
  bool stopped = false;
  ~Impl() { clear_stored_map_lookup(); }  // the lookup refers to `store`, destroyed next
  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
};

namespace {

// The options that need no file, socket or database to be judged: "" when they are right, else
// the sentence that says which is wrong. Sets the host and port of --http.
std::string check_options(const ServeOptions& o, std::string& host, unsigned& port) {
  const std::size_t colon = o.http.rfind(':');
  if (colon == std::string::npos ||
      std::from_chars(o.http.data() + colon + 1, o.http.data() + o.http.size(), port).ec !=
          std::errc() ||
      port > 65535)
    return "--http must be HOST:PORT, got " + o.http;
  host = o.http.substr(0, colon);
  std::error_code ec;
  if (!o.web.empty() && !std::filesystem::is_directory(o.web, ec))
    return "--web " + o.web + " is not a directory";
  if (o.speed < 0.0) return "--speed must be a number >= 0 or max";
  return "";
}

}  // namespace

std::unique_ptr<Station> Station::start(const ServeOptions& o, std::string* error) {
  auto impl = std::make_unique<Impl>();
  impl->options = o;
  unsigned port = 0;
  if (std::string wrong = check_options(o, impl->host, port); !wrong.empty()) {
    if (error) *error = std::move(wrong);
    return nullptr;
  }

  // Token: option, environment, or the file beside the database.
  impl->token = o.token;
  if (impl->token.empty()) {
    if (const char* env = std::getenv("AGV_STATION_TOKEN"); env != nullptr) impl->token = env;
  }
  if (impl->token.empty()) {
    const fs::path db = fs::absolute(o.db).lexically_normal();
    impl->token_file = (db.parent_path() / "agv-station.token").string();
    if (!load_or_create_token(impl->token_file, impl->token, error)) return nullptr;
  }

  std::string err;
  impl->store = RunStore::open(o.db, &err);
  if (!impl->store) {
    if (error) *error = "cannot open the database " + o.db + ": " + err;
    return nullptr;
  }
  if (const int n = impl->store->mark_unfinished_runs_aborted(); n > 0)
    spdlog::warn("{} run(s) left unfinished by the previous process marked aborted", n);
  impl->writer = SampleWriter::start(o.db, &err);
  if (!impl->writer) {
    if (error) *error = "cannot start the sample writer: " + err;
    return nullptr;
  }
  RunManagerOptions ro;
  ro.default_scenario_path =
      o.scenario.empty() ? std::string(AGV_SOURCE_DIR) + "/sim/scenarios/paper.json" : o.scenario;
  ro.scenario_dir = o.scenario_dir.empty()
                        ? fs::path(ro.default_scenario_path).parent_path().string()
                        : o.scenario_dir;
  ro.speed = o.speed;
  ro.max_active_runs = o.max_runs;
  ro.sim_threads = o.threads;
  // The external vehicles' table; the UDP sources (server/link/udp_source.hpp) plug into it.
  impl->fleet = std::make_unique<Fleet>();
  ro.fleet = impl->fleet.get();
  if (!start_udp_source<MavlinkSourceOptions>("--mavlink-udp", o.mavlink_udp, *impl->fleet,
                                              impl->mavlink, error) ||
      !start_udp_source<JsonSourceOptions>("--json-udp", o.json_udp, *impl->fleet, impl->json,
                                           error))
    return nullptr;
  if (!start_vda5050_source(o.mqtt, *impl->fleet, impl->vda5050, error)) return nullptr;
  install_stored_map_lookup(*impl->store);  // before the stored scenarios are loaded
  impl->runs = RunManager::create(ro, *impl->store, *impl->writer, &err);
  if (!impl->runs) {
    if (error) *error = err;
    return nullptr;
  }
  const std::string session_id = random_hex(8);
  ApiOptions ao;
  ao.token = impl->token;
  ao.token_name = o.token_name;
  ao.session_id = session_id;
  impl->api = std::make_unique<Api>(*impl->runs, *impl->store, ao);
  HttpServerOptions ho;
  ho.host = impl->host;
  ho.port = static_cast<unsigned short>(port);
  ho.web_root = o.web.empty() ? std::string(AGV_SOURCE_DIR) + "/web" : o.web;
  ho.allow_origins = o.allow_origins;
  ho.session_id = session_id;
  impl->http = std::make_unique<HttpServer>(ho, *impl->api, *impl->runs);
  if (!impl->http->start(&err)) {
    if (error) *error = err;
    return nullptr;
  }
  if (o.foxglove != "off") {
    FoxgloveServerOptions fo;
    fo.session_id = session_id;
    if (!json_udp::split_host_port(o.foxglove, &fo.host, &fo.port)) {
      if (error) *error = "--foxglove must be HOST:PORT or off, got " + o.foxglove;
      return nullptr;
    }
    impl->foxglove = std::make_unique<FoxgloveServer>(fo, *impl->runs, *impl->store);
    if (!impl->foxglove->start(&err)) {
      if (error) *error = err;
      return nullptr;
    }
    // The HTTP server is shut down before the Foxglove server is destroyed (Station::stop).
    impl->api->add_health_section(
        "foxglove", [fox = impl->foxglove.get()] { return stats_json(fox->stats()); });
  }
  return std::unique_ptr<Station>(new Station(std::move(impl)));
}

Station::Station(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Station::~Station() { stop(); }

void Station::stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  impl_->http->shutdown();  // stop accepting, WebSockets closed with 1001
  if (impl_->foxglove) impl_->foxglove->shutdown();
  impl_->runs
      ->stop();  // the active run ends as aborted (its vehicles told to stop), samples flushed
  if (impl_->mavlink) impl_->mavlink->stop();  // after the run's stop commands went out
  if (impl_->json) impl_->json->stop();
  if (impl_->vda5050) {
    impl_->vda5050->stop();
    log_vda5050_stats(impl_->vda5050->stats());
  }
  impl_->writer->stop();  // drain and close the writer's connection
  impl_->foxglove.reset();
  impl_->http.reset();
  impl_->api.reset();
  impl_->runs.reset();
  impl_->writer.reset();
  impl_->store.reset();
}

unsigned short Station::port() const { return impl_->http ? impl_->http->port() : 0; }
const std::string& Station::token() const { return impl_->token; }
const std::string& Station::token_file() const { return impl_->token_file; }
unsigned short Station::mavlink_port() const { return impl_->mavlink ? impl_->mavlink->port() : 0; }
unsigned short Station::json_port() const { return impl_->json ? impl_->json->port() : 0; }
unsigned short Station::foxglove_port() const {
  return impl_->foxglove ? impl_->foxglove->port() : 0;
}
std::string Station::base_url() const {
  return "http://" + impl_->host + ":" + std::to_string(port());
}

int run_serve(const ServeOptions& options) {
  // Block the signals in every thread (threads inherit the mask) and take them with sigwait.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  // Logs go to stderr; stdout carries only the "listening on" line (scripts read the port there).
  spdlog::set_default_logger(spdlog::stderr_color_mt("agv-station"));
  std::string error;
  auto station = Station::start(options, &error);
  if (!station) {  // a path, an address or a scenario of the command line: exit code 2
    spdlog::error("{}", error);
    return 2;
  }
  if (!station->token_file().empty())
    spdlog::info("API token stored in {} (mode 0600)", station->token_file());
  spdlog::info("database {}, speed {}", options.db,
               options.speed == 0.0 ? std::string("max") : std::to_string(options.speed));
  spdlog::info("MAVLink UDP {}, JSON UDP {}",
               station->mavlink_port()
                   ? options.mavlink_udp + " (port " + std::to_string(station->mavlink_port()) + ")"
                   : "off",
               station->json_port()
                   ? options.json_udp + " (port " + std::to_string(station->json_port()) + ")"
                   : "off");
  if (options.mqtt != "off") spdlog::info("VDA 5050 over MQTT, broker {}", options.mqtt);
  if (station->foxglove_port() != 0)
    spdlog::info("Foxglove WebSocket ws://{}:{} (foxglove.websocket.v1)",
                 options.foxglove.substr(0, options.foxglove.rfind(':')), station->foxglove_port());
  std::cout << "listening on " << station->base_url() << std::endl;
  int sig = 0;
  sigwait(&set, &sig);
  spdlog::info("{}: shutting down", sig == SIGINT ? "SIGINT" : "SIGTERM");
  // Backstop: the ordered shutdown must finish within 2 s of the signal.
  std::thread([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1900));
    std::fputs("agv-station: shutdown took longer than 1.9 s; exiting\n", stderr);
    std::_Exit(1);
  }).detach();
  station->stop();
  spdlog::info("stopped");
  return 0;
}

}  // namespace agv
