// The one translation unit with Beast in it (HTTP + WebSocket): ~15 s to compile, so keep it one.
//
// Threads: one io_context on one I/O thread. Every session owns its stream; its handlers run on
// its strand; other code only posts into it. Exactly one async_write is in flight per connection
// and only its completion handler starts the next. The simulation never touches this file: a
// pump timer reads the RunManager's latest snapshot and new events and posts them to sessions.
#include "server/http/http_server.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <pthread.h>

#include <spdlog/spdlog.h>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "server/api/api.hpp"
#include "server/core/clock.hpp"
#include "server/http/static_files.hpp"
#include "server/http/ws_protocol.hpp"
#include "server/runs/run_manager.hpp"

namespace agv {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using json = nlohmann::json;

namespace {

std::string iso_time(std::int64_t ms) {
  const std::time_t t = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(ms % 1000));
  return buf;
}

const char* kPlaceholder =
    "<!doctype html><html><head><meta charset=\"utf-8\"><title>agv-station</title></head><body>"
    "<h1>agv-station</h1><p>The dashboard (web/) is not installed. The REST API is under "
    "<a href=\"/api/v1/health\">/api/v1</a> (<a href=\"/api/v1/openapi.json\">OpenAPI</a>); the "
    "live "
    "stream is the WebSocket at /api/v1/stream.</p></body></html>";

}  // namespace

class WsSession;
class HttpSession;

// A server message serialized without its per-connection `seq`: "{...}" (an object, never empty).
using WsMessage = std::shared_ptr<const std::string>;

struct HttpServer::Impl {
  HttpServerOptions options;
  Api& api;
  RunManager& runs;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer pump_timer{ioc};
  std::thread thread;
  std::atomic<bool> stopping{false};
  unsigned short bound_port = 0;

  std::mutex sessions_mutex;  // the session sets (the I/O thread and shutdown())
  std::set<std::weak_ptr<WsSession>, std::owner_less<std::weak_ptr<WsSession>>> ws_sessions;
  std::set<std::weak_ptr<HttpSession>, std::owner_less<std::weak_ptr<HttpSession>>> http_sessions;
  std::uint64_t pump_event_cursor = 0;  // I/O thread only
  // The `vehicles` update of the latest snapshot, serialized once and shared by every session
  // (one I/O thread: no lock). Without it, 50 clients × 100 vehicles × 20 Hz meant 1000 JSON
  // builds of 37 KB a second.
  std::uint64_t vehicles_msg_seq = 0;
  std::shared_ptr<const std::string> vehicles_msg;
  std::uint64_t grid_msg_revision = 0;
  std::string grid_msg_run;
  std::shared_ptr<const std::string> grid_msg;

  std::atomic<std::uint64_t> http_requests{0}, ws_connections{0}, ws_open{0}, telemetry_dropped{0},
      slow_clients_closed{0}, bad_messages{0};

  Impl(HttpServerOptions o, Api& a, RunManager& r) : options(std::move(o)), api(a), runs(r) {}

  void do_accept();
  void pump();
  WsMessage shared_vehicles_update(const Snapshot& s);
  WsMessage shared_grid_update(const GridSnapshot& g);
  std::vector<std::shared_ptr<WsSession>> live_ws();
};

// ---------------------------------------------------------------------------------------------
// WebSocket session

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, HttpServer::Impl* server)
      : ws_(std::move(socket)), server_(server) {}

  void run(const http::request<http::string_body>& req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "agv-station"); }));
    ws_.read_message_max(server_->options.ws_read_max);
    if (server_->options.ws_send_buffer_bytes > 0) {
      beast::error_code ec;
      ws_.next_layer().socket().set_option(
          net::socket_base::send_buffer_size(server_->options.ws_send_buffer_bytes), ec);
    }
    ws_.async_accept(req, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  // Called on the session's executor by the pump.
  void on_tick(const std::shared_ptr<const Snapshot>& snap,
               const std::shared_ptr<const std::vector<LiveEvent>>& events) {
    if (!open_ || closing_) return;
    const std::int64_t now = steady_ms();
    if (events_sub_.on) {
      for (const LiveEvent& e : *events) {
        if (e.id <= event_cursor_) continue;
        event_cursor_ = e.id;
        if (!push_reliable(message("event", "events", event_json(e)))) return;
      }
    }
    if (vehicles_sub_.on && snap->seq != vehicles_sub_.last_seq && due(vehicles_sub_, now)) {
      vehicles_sub_.last_seq = snap->seq;
      put_slot(0, server_->shared_vehicles_update(*snap));
    }
    if (vfh_sub_.on && snap->seq != vfh_sub_.last_seq && due(vfh_sub_, now)) {
      vfh_sub_.last_seq = snap->seq;
      if (auto v = vfh_json(*snap, vfh_sub_.vehicle_id)) put_slot(1, message("update", "vfh", *v));
    }
    if (grid_sub_.on) {
      const auto g =
          grid_sub_.run_id.empty() ? snap->grid : server_->runs.live_grid(grid_sub_.run_id);
      if (g && g->revision != grid_sub_.last_seq && due(grid_sub_, now)) {
        grid_sub_.last_seq = g->revision;
        put_slot(2, server_->shared_grid_update(*g));
      }
    }
    do_write();
  }

  // Going away (server shutdown): close with 1001 after the write in flight, if any.
  void close(websocket::close_code code, const std::string& reason) {
    if (!open_ || closing_) return;
    closing_ = true;
    close_reason_ = websocket::close_reason(code, reason);
    if (!writing_) start_close();
  }

  net::any_io_executor executor() { return ws_.get_executor(); }

 private:
  struct Sub {
    bool on = false;
    double max_rate_hz = kDefaultRateHz;
    std::int64_t next_due_ms = 0;  ///< steady ms; 0 = now
    std::uint64_t last_seq = 0;
    std::string vehicle_id;
    std::string run_id;  ///< grid: an active run's grid ("" = the newest run's)
  };

  // Keeps the cadence (next due += period) rather than "period since the last send": the pump
  // ticks every 20 ms, and "≥ 50 ms since the last send" would send every 60 ms (16.7 Hz for a
  // 20 Hz subscription). A subscriber more than one period behind restarts from now.
  static bool due(Sub& s, std::int64_t now) {
    const auto period = static_cast<std::int64_t>(1000.0 / s.max_rate_hz);
    if (s.next_due_ms != 0 && now < s.next_due_ms) return false;
    s.next_due_ms =
        s.next_due_ms != 0 && now - s.next_due_ms < period ? s.next_due_ms + period : now + period;
    return true;
  }

  static WsMessage serialized(const json& m) {
    return std::make_shared<const std::string>(
        m.dump(-1, ' ', false, json::error_handler_t::replace));
  }

  static WsMessage message(const char* type, const char* topic, json data) {
    return serialized({{"type", type}, {"topic", topic}, {"data", std::move(data)}});
  }

 public:
  static json vehicles_json(const Snapshot& s) {
    json v =
        snapshot_vehicles_json(s);  // REST's vehicle objects (source, link state, measured pose)
    for (std::size_t i = 0; i < v.size() && i < s.vehicles.size(); ++i) {
      const VehicleState& x = s.vehicles[i];
      // Stream only (the live plots): VFH+ angles (robot frame) and the repulsion u_c (eq. 12).
      v[i]["vfh"] = {{"target_rad", x.vfh_target_rad},
                     {"steering_rad", x.vfh_steering_rad ? json(*x.vfh_steering_rad) : json()}};
      v[i]["repulsion"] = {
          {"x", x.repulsion.x}, {"y", x.repulsion.y}, {"magnitude", x.repulsion_magnitude}};
    }
    return {{"snapshot_seq", s.seq},      {"run_id", s.run_id.empty() ? json() : json(s.run_id)},
            {"run_status", s.run_status}, {"scenario", s.scenario},
            {"sim_time_s", s.sim_time_s}, {"paused", s.paused},
            {"runs", runs_json(s)},       {"vehicles", std::move(v)}};
  }
  static WsMessage update_message(const char* topic, json data) {
    return message("update", topic, std::move(data));
  }

 private:
  static json event_json(const LiveEvent& e) {
    return {{"id", e.id},
            {"run_id", e.run_id},
            {"t_s", e.t_s},
            {"wall_ms", e.wall_ms},
            {"kind", e.kind},
            {"vehicle_id", e.vehicle_id.empty() ? json() : json(e.vehicle_id)},
            {"other", e.other.empty() ? json() : json(e.other)},
            {"detail", e.detail.empty() ? json() : json(e.detail)}};
  }

  // The last lidar scan, compact: ranges in whole centimetres (null = no return), beam k at
  // angle_min_rad + k × angle_step_rad in the robot frame. 360 beams ≈ 1.5 KB.
  static json scan_json(const VfhSnapshot& v) {
    json r = json::array();
    for (float x : v.scan_ranges)
      r.push_back(std::isfinite(x) ? json(std::lround(static_cast<double>(x) * 100.0)) : json());
    return {{"angle_min_rad", v.scan_angle_min_rad},
            {"angle_step_rad", v.scan_angle_step_rad},
            {"range_max_m", v.scan_range_max_m},
            {"ranges_cm", std::move(r)}};
  }

  static std::optional<json> vfh_json(const Snapshot& s, const std::string& id) {
    for (std::size_t i = 0; i < s.vfh.size(); ++i) {
      const VfhSnapshot& v = s.vfh[i];
      if (v.vehicle_id != id) continue;
      // vfh[i] is vehicles[i]'s (one entry per vehicle, in the same order, in every world).
      const RunView* r = s.run_of_vehicle(i);
      return json{{"vehicle_id", id},
                  {"sim_time_s", r ? r->sim_time_s : s.sim_time_s},
                  {"run_id", r ? r->run_id : s.run_id},
                  {"steering_rad", v.steering_rad ? json(*v.steering_rad) : json()},
                  {"target_rad", v.target_rad},
                  {"polar", v.polar},
                  {"binary", v.binary},
                  {"masked", v.masked},
                  {"scan", scan_json(v)}};
    }
    return std::nullopt;
  }

  void on_accept(beast::error_code ec) {
    if (ec) return;
    open_ = true;
    server_->ws_connections++;
    server_->ws_open++;
    {
      std::lock_guard lock(server_->sessions_mutex);
      server_->ws_sessions.insert(weak_from_this());
    }
    if (server_->stopping) {
      close(websocket::close_code::going_away, "server shutting down");
      return;
    }
    push_reliable({{"type", "hello"},
                   {"session_id", server_->options.session_id},
                   {"server_time", iso_time(wall_ms())},
                   {"server_time_ms", wall_ms()},
                   {"version", AGV_VERSION},
                   {"capabilities",
                    {{"topics", {"vehicles", "events", "vfh", "grid"}},
                     {"messages", {"subscribe", "unsubscribe", "auth", "ping", "cancel"}},
                     {"max_rate_hz", kMaxRateHz},
                     {"max_message_bytes", server_->options.ws_read_max},
                     {"commands_need_auth_first", true}}}});
    do_write();
    do_read();
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      if (ec == websocket::error::message_too_big) server_->bad_messages++;
      finish();
      return;
    }
    const bool text = ws_.got_text();
    const std::string data = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    const bool first = first_message_;
    first_message_ = false;
    if (!text) {
      error_reply("bad_message", "send JSON text frames, not binary");
    } else {
      handle(parse_client_message(data), first);
    }
    do_write();
    if (open_ && !closing_) do_read();
  }

  void error_reply(const std::string& code, const std::string& detail) {
    server_->bad_messages++;
    push_reliable({{"type", "error"}, {"code", code}, {"detail", detail}});
  }

  void handle(const ClientMessage& m, bool first) {
    using T = ClientMessage::Type;
    switch (m.type) {
      case T::invalid:
        error_reply("bad_message", m.error);
        return;
      case T::ping:
        push_reliable({{"type", "pong"}, {"server_time_ms", wall_ms()}});
        return;
      case T::auth:
        if (!first) {
          error_reply("auth_not_first",
                      "the auth message must be the first message of the connection");
          return;
        }
        if (server_->options.token.empty() ||
            !constant_time_equal(m.token, server_->options.token)) {
          error_reply("unauthorized", "wrong token");
          return;
        }
        authed_ = true;
        push_reliable({{"type", "auth_ok"}});
        return;
      case T::cancel:
        if (!authed_) {
          error_reply("unauthorized",
                      "commands need {\"type\":\"auth\",\"token\":...} as the first message");
          return;
        }
        if (!server_->runs.cancel(m.run_id)) {
          error_reply("conflict", "run " + m.run_id + " is not active");
          return;
        }
        push_reliable({{"type", "ack"}, {"command", "cancel"}, {"run_id", m.run_id}});
        return;
      case T::unsubscribe: {
        sub_of(m.topic).on = false;
        push_reliable({{"type", "unsubscribed"}, {"topic", m.topic}});
        return;
      }
      case T::subscribe:
        break;
    }
    Sub& s = sub_of(m.topic);
    s = Sub{};
    s.on = true;
    s.max_rate_hz = m.max_rate_hz;
    s.vehicle_id = m.vehicle_id;
    s.run_id = m.run_id;
    const auto snap = server_->runs.snapshot();
    std::shared_ptr<const GridSnapshot> grid = snap->grid;
    if (m.topic == "grid" && !m.run_id.empty() && !(grid = server_->runs.live_grid(m.run_id))) {
      s.on = false;
      error_reply("not_found",
                  "run " + m.run_id +
                      " is not active (a finished run's grid: GET /api/v1/maps/occupancy?run_id=" +
                      m.run_id + ")");
      return;
    }
    if (m.topic == "vfh" && !vfh_json(*snap, m.vehicle_id) &&
        std::none_of(snap->vehicles.begin(), snap->vehicles.end(),
                     [&](const VehicleState& v) { return v.id == m.vehicle_id; })) {
      s.on = false;
      error_reply("not_found", "no vehicle " + m.vehicle_id);
      return;
    }
    push_reliable({{"type", "subscribed"}, {"topic", m.topic}, {"max_rate_hz", s.max_rate_hz}});
    // Every subscription starts with a snapshot (sent in order, never coalesced away).
    s.next_due_ms = steady_ms() + static_cast<std::int64_t>(1000.0 / s.max_rate_hz);
    if (m.topic == "vehicles") {
      s.last_seq = snap->seq;
      push_reliable(message("snapshot", "vehicles", vehicles_json(*snap)));
    } else if (m.topic == "vfh") {
      s.last_seq = snap->seq;
      json d = vfh_json(*snap, m.vehicle_id)
                   .value_or(json{{"vehicle_id", m.vehicle_id}, {"polar", json::array()}});
      push_reliable(message("snapshot", "vfh", d));
    } else if (m.topic == "grid") {
      if (grid) s.last_seq = grid->revision;
      push_reliable(message("snapshot", "grid", grid ? grid_json(*grid) : json()));
    } else {
      // Recent events of the current run, then every later one.
      const std::uint64_t upto = server_->pump_event_cursor;
      const std::uint64_t from = upto > 100 ? upto - 100 : 0;
      json list = json::array();
      for (const LiveEvent& e : server_->runs.events_since(from, 100))
        if (e.id <= upto && (snap->run_id.empty() ||
                             std::any_of(snap->runs.begin(), snap->runs.end(),
                                         [&](const RunView& r) { return r.run_id == e.run_id; })))
          list.push_back(event_json(e));
      event_cursor_ = upto;
      push_reliable(message("snapshot", "events",
                            {{"run_id", snap->run_id.empty() ? json() : json(snap->run_id)},
                             {"run_status", snap->run_status},
                             {"events", list}}));
    }
  }

  Sub& sub_of(const std::string& topic) {
    if (topic == "vehicles") return vehicles_sub_;
    if (topic == "vfh") return vfh_sub_;
    if (topic == "grid") return grid_sub_;
    return events_sub_;
  }

  // Never-dropped messages; a client that cannot take them is closed (1008).
  bool push_reliable(const json& m) { return push_reliable(serialized(m)); }
  bool push_reliable(WsMessage m) {
    if (closing_) return false;
    if (reliable_.size() >= server_->options.ws_event_queue) {
      server_->slow_clients_closed++;
      reliable_.clear();
      close(websocket::close_code::policy_error, "too slow: event queue full");
      return false;
    }
    reliable_.push_back(std::move(m));
    return true;
  }

  // Latest-value slot: an unsent older frame is replaced (and counted).
  void put_slot(std::size_t i, WsMessage m) {
    if (slots_[i]) server_->telemetry_dropped++;
    slots_[i] = std::move(m);
  }

  void do_write() {
    if (writing_ || !open_) return;
    if (closing_) {
      start_close();
      return;
    }
    WsMessage next;
    if (!reliable_.empty()) {
      next = std::move(reliable_.front());
      reliable_.pop_front();
    } else {
      for (auto& s : slots_) {
        if (s) {
          next = std::move(s);
          s.reset();
          break;
        }
      }
    }
    if (!next) return;
    // {"seq":N, + the shared body after its '{': the body is never copied per connection.
    out_prefix_ = "{\"seq\":" + std::to_string(++seq_) + (next->size() > 2 ? "," : "");
    out_body_ = std::move(next);
    writing_ = true;
    ws_.text(true);
    const std::array<net::const_buffer, 2> bufs{
        net::buffer(out_prefix_), net::buffer(out_body_->data() + 1, out_body_->size() - 1)};
    ws_.async_write(bufs, beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }

  void on_write(beast::error_code ec, std::size_t) {
    writing_ = false;
    out_body_.reset();
    if (ec) {
      finish();
      return;
    }
    do_write();
  }

  void start_close() {
    if (close_started_ || !open_) return;
    close_started_ = true;
    ws_.async_close(close_reason_,
                    [self = shared_from_this()](beast::error_code) { self->finish(); });
  }

  void finish() {
    if (!open_) return;
    open_ = false;
    server_->ws_open--;
  }

  websocket::stream<beast::tcp_stream> ws_;
  HttpServer::Impl* server_;  // outlives every session (they die with its io_context)
  beast::flat_buffer buffer_;
  std::deque<WsMessage> reliable_;
  WsMessage slots_[3];  // vehicles, vfh, grid
  std::string out_prefix_;
  WsMessage out_body_;
  std::uint64_t seq_ = 0;
  std::uint64_t event_cursor_ = 0;
  Sub vehicles_sub_, events_sub_, vfh_sub_, grid_sub_;
  bool open_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool close_started_ = false;
  bool authed_ = false;
  bool first_message_ = true;
  websocket::close_reason close_reason_;
};

// ---------------------------------------------------------------------------------------------
// HTTP session

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, HttpServer::Impl* server)
      : stream_(std::move(socket)), server_(server) {}

  void run() {
    {
      std::lock_guard lock(server_->sessions_mutex);
      server_->http_sessions.insert(weak_from_this());
    }
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.close();
  }

  net::any_io_executor executor() { return stream_.get_executor(); }

 private:
  void do_read() {
    if (server_->stopping) return close();
    parser_.emplace();
    parser_->body_limit(server_->options.body_limit);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) return close();
    if (ec == http::error::body_limit) {
      ApiResponse r = problem_response(
          413, "Content Too Large",
          "the body exceeds " + std::to_string(server_->options.body_limit) + " bytes");
      keep_alive_ = false;
      linger_ = true;  // the client is still sending the body: read it away so it sees the 413
      return send(r, 11, false);
    }
    if (ec) return close();
    server_->http_requests++;
    http::request<http::string_body> req = parser_->release();
    keep_alive_ = req.keep_alive();
    const int version = req.version();
    const std::string target(req.target());
    const std::string path = target.substr(0, target.find('?'));

    if (path == "/api/v1/stream" && websocket::is_upgrade(req)) {
      if (!origin_allowed(req)) {
        ApiResponse r =
            problem_response(403, "Forbidden", "Origin not allowed for the live stream");
        keep_alive_ = false;
        return send(r, version, false);
      }
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), server_)->run(req);
      return;
    }
    if (path.rfind("/api/", 0) == 0 || path == "/api") {
      ApiRequest a;
      a.method = std::string(req.method_string());
      a.target = target;
      for (const auto& f : req) {
        std::string name(f.name_string());
        for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        a.headers[name] = std::string(f.value());
      }
      a.body = std::move(req.body());
      ApiResponse r = server_->api.handle(a);
      return send(r, version, req.method() == http::verb::head);
    }
    serve_static(req);
  }

  bool origin_allowed(const http::request<http::string_body>& req) const {
    const auto origin = req[http::field::origin];
    if (origin.empty()) return true;  // not a browser
    const std::string o(origin);
    const std::string host(req[http::field::host]);
    if (o == "http://" + host || o == "https://" + host) return true;
    for (const auto& a : server_->options.allow_origins)
      if (a == "*" || a == o) return true;
    return false;
  }

  void serve_static(const http::request<http::string_body>& req) {
    const int version = req.version();
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      ApiResponse r = problem_response(405, "Method Not Allowed", "static files are GET/HEAD only");
      r.headers.emplace_back("Allow", "GET, HEAD");
      return send(r, version, false);
    }
    const std::string target(req.target());
    const std::string& root = server_->options.web_root;
    StaticLookup f = root.empty() ? StaticLookup{} : resolve_static(root, target);
    const std::string path = target.substr(0, target.find('?'));
    if (f.status == 404 && (path == "/" || path == "/index.html")) {
      ApiResponse r;
      r.headers.emplace_back("Content-Type", "text/html; charset=utf-8");
      r.body = kPlaceholder;
      return send(r, version, req.method() == http::verb::head);
    }
    if (f.status != 200) {
      ApiResponse r = problem_response(f.status,
                                       f.status == 403   ? "Forbidden"
                                       : f.status == 400 ? "Bad Request"
                                                         : "Not Found",
                                       f.status == 403 ? "outside the web root" : "no such file");
      return send(r, version, false);
    }
    std::ifstream in(f.path, std::ios::binary);
    ApiResponse r;
    r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    r.headers.emplace_back("Content-Type", f.content_type);
    r.headers.emplace_back("X-Content-Type-Options", "nosniff");
    send(r, version, req.method() == http::verb::head);
  }

  void send(ApiResponse& r, int version, bool head) {
    if (r.stream) return send_stream(r, version);
    auto res = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(r.status), version);
    res->set(http::field::server, "agv-station");
    for (const auto& [k, v] : r.headers) res->set(k, v);
    res->keep_alive(keep_alive_);
    if (head) {
      res->content_length(r.body.size());
    } else {
      res->body() = std::move(r.body);
      res->prepare_payload();
    }
    stream_.expires_after(std::chrono::seconds(30));
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
                        if (ec) return self->close();
                        self->after_response();
                      });
  }

  void after_response() {
    if (linger_ && !server_->stopping) return lingering_close();
    if (!keep_alive_ || server_->stopping) return close();
    do_read();
  }

  // Lingering close (as web servers do after an early error response): stop sending, then read
  // and discard what the client still sends (at most 4 MiB or 5 s), so that its write does not
  // fail with a reset before it has read the response.
  void lingering_close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.expires_after(std::chrono::seconds(5));
    drain_.resize(64 * 1024);
    drain_some();
  }

  void drain_some() {
    stream_.async_read_some(net::buffer(drain_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              self->drained_ += n;
                              if (ec || self->drained_ > 4 * 1024 * 1024) return self->close();
                              self->drain_some();
                            });
  }

  // Chunked transfer: the header, then one chunk per ChunkSource call, then the last chunk.
  void send_stream(ApiResponse& r, int version) {
    source_ = std::move(r.stream);
    stream_res_.emplace(static_cast<http::status>(r.status), version);
    stream_res_->set(http::field::server, "agv-station");
    for (const auto& [k, v] : r.headers) stream_res_->set(k, v);
    stream_res_->keep_alive(keep_alive_);
    stream_res_->chunked(true);
    serializer_.emplace(*stream_res_);
    stream_.expires_after(std::chrono::seconds(60));
    http::async_write_header(stream_, *serializer_,
                             [self = shared_from_this()](beast::error_code ec, std::size_t) {
                               if (ec) return self->close();
                               self->next_chunk();
                             });
  }

  void next_chunk() {
    bool more = false;
    try {
      more = source_(chunk_);
    } catch (const std::exception& e) {
      spdlog::warn("telemetry stream failed: {}", e.what());
      more = false;
      chunk_.clear();
      keep_alive_ = false;
    }
    stream_.expires_after(std::chrono::seconds(60));
    if (!chunk_.empty()) {
      net::async_write(stream_, http::make_chunk(net::buffer(chunk_)),
                       [self = shared_from_this(), more](beast::error_code ec, std::size_t) {
                         if (ec) return self->close();
                         if (more) return self->next_chunk();
                         self->last_chunk();
                       });
      return;
    }
    if (more) {
      // An empty chunk would end the body: ask again on the next turn of the loop.
      net::post(stream_.get_executor(), [self = shared_from_this()] { self->next_chunk(); });
      return;
    }
    last_chunk();
  }

  void last_chunk() {
    net::async_write(stream_, http::make_chunk_last(),
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       self->serializer_.reset();
                       self->stream_res_.reset();
                       self->source_ = nullptr;
                       if (ec) return self->close();
                       self->after_response();
                     });
  }

  beast::tcp_stream stream_;
  HttpServer::Impl* server_;  // outlives every session (they die with its io_context)
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  bool keep_alive_ = true;
  bool linger_ = false;
  std::vector<char> drain_;
  std::size_t drained_ = 0;
  ChunkSource source_;
  std::string chunk_;
  std::optional<http::response<http::empty_body>> stream_res_;
  std::optional<http::response_serializer<http::empty_body>> serializer_;
};

// ---------------------------------------------------------------------------------------------

void HttpServer::Impl::do_accept() {
  acceptor.async_accept(net::make_strand(ioc),
                        [self = this](beast::error_code ec, tcp::socket socket) {
                          if (self->stopping || !self->acceptor.is_open()) return;
                          if (!ec) std::make_shared<HttpSession>(std::move(socket), self)->run();
                          self->do_accept();
                        });
}

WsMessage HttpServer::Impl::shared_vehicles_update(const Snapshot& s) {
  if (!vehicles_msg || vehicles_msg_seq != s.seq) {
    vehicles_msg = WsSession::update_message("vehicles", WsSession::vehicles_json(s));
    vehicles_msg_seq = s.seq;
  }
  return vehicles_msg;
}

WsMessage HttpServer::Impl::shared_grid_update(const GridSnapshot& g) {
  if (!grid_msg || grid_msg_revision != g.revision || grid_msg_run != g.run_id) {
    grid_msg = WsSession::update_message("grid", grid_json(g));
    grid_msg_revision = g.revision;
    grid_msg_run = g.run_id;
  }
  return grid_msg;
}

std::vector<std::shared_ptr<WsSession>> HttpServer::Impl::live_ws() {
  std::vector<std::shared_ptr<WsSession>> out;
  std::lock_guard lock(sessions_mutex);
  for (auto it = ws_sessions.begin(); it != ws_sessions.end();) {
    if (auto s = it->lock()) {
      out.push_back(std::move(s));
      ++it;
    } else {
      it = ws_sessions.erase(it);
    }
  }
  return out;
}

void HttpServer::Impl::pump() {
  if (stopping) return;
  auto snap = runs.snapshot();
  auto events =
      std::make_shared<std::vector<LiveEvent>>(runs.events_since(pump_event_cursor, 4096));
  if (!events->empty()) pump_event_cursor = events->back().id;
  std::shared_ptr<const std::vector<LiveEvent>> ev = std::move(events);
  for (auto& s : live_ws()) net::post(s->executor(), [s, snap, ev] { s->on_tick(snap, ev); });
  const auto period =
      std::chrono::microseconds(static_cast<std::int64_t>(1e6 / std::max(options.pump_hz, 1.0)));
  pump_timer.expires_after(period);
  pump_timer.async_wait([self = this](beast::error_code ec) {
    if (!ec) self->pump();
  });
}

HttpServer::HttpServer(HttpServerOptions options, Api& api, RunManager& runs)
    : impl_(std::make_unique<Impl>(std::move(options), api, runs)) {}

// The io_context (inside Impl) is destroyed last: it destroys the handlers still queued, and with
// them the sessions they hold.
HttpServer::~HttpServer() { shutdown(); }

bool HttpServer::start(std::string* error) {
  beast::error_code ec;
  const auto addr = net::ip::make_address(impl_->options.host, ec);
  if (ec) {
    if (error) *error = "bad address " + impl_->options.host + ": " + ec.message();
    return false;
  }
  const tcp::endpoint ep(addr, impl_->options.port);
  impl_->acceptor.open(ep.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(ep, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    if (error)
      *error = "cannot listen on " + impl_->options.host + ":" +
               std::to_string(impl_->options.port) + ": " + ec.message();
    return false;
  }
  impl_->bound_port = impl_->acceptor.local_endpoint().port();
  impl_->pump_event_cursor = impl_->runs.last_event_id();
  impl_->do_accept();
  net::post(impl_->ioc, [i = impl_.get()] { i->pump(); });
  impl_->thread = std::thread([i = impl_.get()] {
    pthread_setname_np(pthread_self(), "agv-io");  // shows in /proc/PID/task/*/comm (load scripts)
    for (;;) {
      try {
        i->ioc.run();
        return;
      } catch (const std::exception& e) {
        spdlog::error("I/O thread: {}", e.what());
      }
    }
  });
  return true;
}

unsigned short HttpServer::port() const { return impl_->bound_port; }

void HttpServer::shutdown(int grace_ms) {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  Impl* i = impl_.get();
  // 1. Stop accepting and the pump; 2. close WebSockets with 1001 and HTTP connections.
  net::post(i->ioc, [i] {
    beast::error_code ec;
    i->acceptor.close(ec);
    i->pump_timer.cancel();
    for (auto& s : i->live_ws())
      net::post(s->executor(),
                [s] { s->close(websocket::close_code::going_away, "server shutting down"); });
    std::vector<std::shared_ptr<HttpSession>> hs;
    {
      std::lock_guard lock(i->sessions_mutex);
      for (auto& w : i->http_sessions)
        if (auto s = w.lock()) hs.push_back(std::move(s));
      i->http_sessions.clear();
    }
    for (auto& s : hs) net::post(s->executor(), [s] { s->close(); });
  });
  // 3. The close handshakes finish on their own; a backstop stops whatever is left.
  if (i->thread.joinable()) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(grace_ms);
    while (std::chrono::steady_clock::now() < deadline && i->ws_open > 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    i->ioc.stop();
    i->thread.join();
  }
}

HttpServerStats HttpServer::stats() const {
  HttpServerStats s;
  s.http_requests = impl_->http_requests;
  s.ws_connections = impl_->ws_connections;
  s.ws_open = impl_->ws_open;
  s.telemetry_dropped = impl_->telemetry_dropped;
  s.slow_clients_closed = impl_->slow_clients_closed;
  s.bad_messages = impl_->bad_messages;
  return s;
}

}  // namespace agv
