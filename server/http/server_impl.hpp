#pragma once
// HttpServer's inside, shared by its two Beast translation units: http_server.cpp (the listener,
// the HTTP sessions, start and shutdown) and ws_session.cpp (the WebSocket sessions and the pump
// that fans snapshots and events out to them).
//
// Threads: one io_context on one I/O thread. Every session owns its stream; its handlers run on
// its strand; other code only posts into it. Exactly one async_write is in flight per connection
// and only its completion handler starts the next. The simulation never touches these files: a
// pump timer reads the RunManager's latest snapshot and new events and posts them to sessions.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "server/http/beast.hpp"
#include "server/http/http_server.hpp"
#include "server/http/ws_messages.hpp"

namespace agv {

class WsSession;
class HttpSession;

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
  std::uint64_t pump_alarm_cursor = 0;  // I/O thread only: the last alarm change sent
  // The `vehicles` update of the latest snapshot, serialized once and shared by every session
  // (one I/O thread: no lock). Without it, 50 clients × 100 vehicles × 20 Hz meant 1000 JSON
  // builds of 37 KB a second.
  std::uint64_t vehicles_msg_seq = 0;
  WsMessage vehicles_msg;
  std::uint64_t grid_msg_revision = 0;
  std::string grid_msg_run;
  WsMessage grid_msg;

  std::atomic<std::uint64_t> http_requests{0}, ws_connections{0}, ws_open{0}, telemetry_dropped{0},
      slow_clients_closed{0}, bad_messages{0};

  Impl(HttpServerOptions o, Api& a, RunManager& r) : options(std::move(o)), api(a), runs(r) {}

  void do_accept();  // http_server.cpp
  // ws_session.cpp:
  /// Hands an upgraded connection to a new WebSocket session, which accepts `req`.
  void start_ws(tcp::socket&& socket, const http::request<http::string_body>& req);
  void pump();
  /// Shutdown: every open WebSocket closes with 1001 (going away) on its own strand.
  void close_ws_sessions();
  WsMessage shared_vehicles_update(const Snapshot& s);
  WsMessage shared_grid_update(const GridSnapshot& g);
  std::vector<std::shared_ptr<WsSession>> live_ws();
};

}  // namespace agv
