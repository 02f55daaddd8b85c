// The HTTP side of the network edge (a Beast translation unit): the listener, one HttpSession per
// connection (request limits, REST through agv::Api, static files, chunked streams, lingering
// close, the upgrade to the live stream), and HttpServer's start and shutdown. The WebSocket
// sessions and the pump: ws_session.cpp; threads: server_impl.hpp.
#include <chrono>
#include <fstream>
#include <iterator>
#include <optional>
#include <string_view>

#include <pthread.h>

#include <spdlog/spdlog.h>

#include "server/api/api.hpp"
#include "server/http/server_impl.hpp"
#include "server/http/static_files.hpp"
#include "server/http/ws_protocol.hpp"
#include "server/runs/run_manager.hpp"

namespace agv {

namespace {

// Limits of one HTTP connection (the body limit is the route's, Api::body_limit; all of them are
// listed in docs/server.md). The request line and the header fields together may take
// kHeaderLimitBytes; the request line alone kRequestLineLimitBytes (414 beyond); at most
// kMaxHeaderFields fields (431 beyond, as for a header over its byte limit).
constexpr std::size_t kHeaderLimitBytes = 16 * 1024;
constexpr std::size_t kRequestLineLimitBytes = 8 * 1024;
constexpr std::size_t kMaxHeaderFields = 100;
constexpr std::chrono::seconds kRequestTimeout{30};  // to read a request, or write a response
constexpr std::chrono::seconds kChunkTimeout{60};    // per chunk of a streamed response
constexpr std::chrono::seconds kLingerTimeout{5};
constexpr std::size_t kLingerReadBytes = 64 * 1024;
constexpr std::size_t kLingerMaxBytes = 4 * 1024 * 1024;

}  // namespace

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
  // The header first, then the body up to the limit of the route it names (Api::body_limit):
  // a site map upload may be larger than any other request.
  void do_read() {
    if (server_->stopping) return close();
    parser_.emplace();
    parser_->body_limit(server_->api.largest_body_limit());
    parser_->header_limit(kHeaderLimitBytes);
    stream_.expires_after(kRequestTimeout);
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::on_header, shared_from_this()));
  }

  void on_header(beast::error_code ec, std::size_t) {
    if (ec) return on_read(ec, 0);
    const auto& req = parser_->get();
    body_limit_ = server_->api.body_limit(req.method_string(), req.target());
    const boost::optional<std::uint64_t> length = parser_->content_length();
    if (length && *length > body_limit_) return refuse_body();
    parser_->body_limit(body_limit_);  // a chunked body is counted as it arrives
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  // 413; the client is still sending the body: read it away so it sees the response.
  void refuse_body() {
    ApiResponse r = problem_response(413, "Content Too Large",
                                     "the body exceeds " + std::to_string(body_limit_) + " bytes");
    keep_alive_ = false;
    linger_ = true;
    send(r, 11, false);
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) return close();
    if (ec == http::error::body_limit) return refuse_body();
    if (ec == http::error::header_limit) return refuse_header(request_line_too_long());
    if (ec) return close();
    server_->http_requests++;
    http::request<http::string_body> req = parser_->release();
    if (req.target().size() > kRequestLineLimitBytes) return refuse_header(true);
    if (field_count(req) > kMaxHeaderFields) return refuse_header(false);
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
      server_->start_ws(stream_.release_socket(), req);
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

  // Beast hands the request line to the message as soon as it is complete: with no target yet,
  // the header limit was reached inside the request line.
  bool request_line_too_long() const {
    const std::string_view target = parser_->get().target();
    return target.empty() || target.size() > kRequestLineLimitBytes;
  }

  static std::size_t field_count(const http::request<http::string_body>& req) {
    return static_cast<std::size_t>(std::distance(req.begin(), req.end()));
  }

  // 414 for a request line over its limit, else 431; the client may still be sending the header,
  // so the connection closes the lingering way (it reads the response before a reset).
  void refuse_header(bool request_line) {
    ApiResponse r =
        request_line
            ? problem_response(
                  414, "URI Too Long",
                  "the request line exceeds " + std::to_string(kRequestLineLimitBytes) + " bytes")
            : problem_response(431, "Request Header Fields Too Large",
                               "the header exceeds " + std::to_string(kHeaderLimitBytes) +
                                   " bytes or " + std::to_string(kMaxHeaderFields) + " fields");
    keep_alive_ = false;
    linger_ = true;
    send(r, 11, false);
  }

  bool origin_allowed(const http::request<http::string_body>& req) const {
    return stream_origin_allowed(req[http::field::origin], req[http::field::host],
                                 server_->options.allow_origins);
  }

  void serve_static(const http::request<http::string_body>& req) {
    const bool head = req.method() == http::verb::head;
    ApiResponse r =
        static_response(server_->options.web_root, req.method_string(), std::string(req.target()));
    send(r, req.version(), head && r.status == 200);  // errors keep their body, even for HEAD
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
    stream_.expires_after(kRequestTimeout);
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
  // and discard what the client still sends (at most kLingerMaxBytes or kLingerTimeout), so that
  // its write does not fail with a reset before it has read the response.
  void lingering_close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.expires_after(kLingerTimeout);
    drain_.resize(kLingerReadBytes);
    drain_some();
  }

  void drain_some() {
    stream_.async_read_some(net::buffer(drain_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              self->drained_ += n;
                              if (ec || self->drained_ > kLingerMaxBytes) return self->close();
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
    stream_.expires_after(kChunkTimeout);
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
    stream_.expires_after(kChunkTimeout);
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
  std::size_t body_limit_ = 0;  ///< of the request being read (Api::body_limit)
  std::vector<char> drain_;
  std::size_t drained_ = 0;
  ChunkSource source_;
  std::string chunk_;
  std::optional<http::response<http::empty_body>> stream_res_;
  std::optional<http::response_serializer<http::empty_body>> serializer_;
};

void HttpServer::Impl::do_accept() {
  acceptor.async_accept(net::make_strand(ioc),
                        [self = this](beast::error_code ec, tcp::socket socket) {
                          if (self->stopping || !self->acceptor.is_open()) return;
                          if (!ec) std::make_shared<HttpSession>(std::move(socket), self)->run();
                          self->do_accept();
                        });
}

HttpServer::HttpServer(HttpServerOptions options, Api& api, RunManager& runs)
    : impl_(std::make_unique<Impl>(std::move(options), api, runs)) {}

// The io_context (inside Impl) is destroyed last: it destroys the handlers still queued, and with
// them the sessions they hold.
HttpServer::~HttpServer() { shutdown(); }

bool HttpServer::start(std::string* error) {
  if (!listen_on(impl_->acceptor, impl_->options.host, impl_->options.port, error)) return false;
  impl_->bound_port = impl_->acceptor.local_endpoint().port();
  impl_->pump_event_cursor = impl_->runs.last_event_id();
  impl_->pump_alarm_cursor = impl_->runs.alarms().last_change();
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
    i->close_ws_sessions();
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
