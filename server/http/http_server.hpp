#pragma once
// The network edge: one Asio io_context on one thread serving HTTP/1.1 (REST via agv::Api,
// static files from the web root) and the WebSocket live stream on one port. Beast is confined
// to http_server.cpp and ws_session.cpp (their shared inside: server_impl.hpp); this header has
// none of it.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace agv {

class Api;
class RunManager;

struct HttpServerOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;  ///< 0 = any free port (see HttpServer::port())
  std::string web_root;        ///< "" or missing = a built-in placeholder page at /
  std::vector<std::string>
      allow_origins;                    ///< WebSocket Origins accepted besides same-host; "*" = any
  std::size_t ws_read_max = 64 * 1024;  ///< largest WebSocket message a client may send
  std::size_t ws_event_queue = 256;     ///< per-connection queue of never-dropped messages
  double pump_hz = 50.0;                ///< how often snapshots/events are fanned out
  int ws_send_buffer_bytes = 0;         ///< SO_SNDBUF of WebSocket sockets; 0 = OS default (tests)
  std::string session_id;               ///< in the hello
};

struct HttpServerStats {
  std::uint64_t http_requests = 0;
  std::uint64_t ws_connections = 0;       ///< accepted so far
  std::uint64_t ws_open = 0;              ///< open now
  std::uint64_t telemetry_dropped = 0;    ///< coalesced away (a newer frame replaced it unsent)
  std::uint64_t slow_clients_closed = 0;  ///< closed because their event queue was full
  std::uint64_t bad_messages = 0;         ///< client frames answered with an error
};

class HttpServer {
 public:
  HttpServer(HttpServerOptions options, Api& api, RunManager& runs);
  ~HttpServer();  ///< shutdown()
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Binds and starts the I/O thread. False + *error when the address cannot be bound.
  bool start(std::string* error);
  unsigned short port() const;  ///< the bound port (after start)
  /// Stops accepting, closes WebSockets with 1001 (going away) and HTTP connections, and joins
  /// the I/O thread; a backstop stops the io_context after `grace_ms`. Idempotent.
  void shutdown(int grace_ms = 700);
  HttpServerStats stats() const;

  struct Impl;  // public only so that the sessions (server_impl.hpp) can name it

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv
