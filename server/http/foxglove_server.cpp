// FoxgloveServer: Beast WebSocket transport of the live Foxglove protocol (server/foxglove/live).
#include "server/http/foxglove_server.hpp"

#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "server/foxglove/live.hpp"
#include "server/foxglove/run_export.hpp"
#include "server/http/beast.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv {

namespace {

/// True when the client offers the Foxglove subprotocol (Sec-WebSocket-Protocol is a list).
bool offers_foxglove(const http::request<http::string_body>& req) {
  const auto field = req[http::field::sec_websocket_protocol];
  std::string_view rest{field.data(), field.size()};
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    std::string_view token = rest.substr(0, comma);
    while (!token.empty() && token.front() == ' ') token.remove_prefix(1);
    while (!token.empty() && token.back() == ' ') token.remove_suffix(1);
    if (token == foxglove::kSubprotocol) return true;
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return false;
}

/// One outgoing frame: text, or a binary messageData head followed by a shared payload.
struct Frame {
  bool binary = false;
  std::string head;  ///< the text, or the 13-byte messageData head
  std::shared_ptr<const std::string> payload;
};

}  // namespace

class FoxgloveSession;

struct FoxgloveServer::Impl {
  FoxgloveServerOptions options;
  RunManager& runs;
  RunStore& store;  ///< a run's configuration: the mission its scene draws
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer pump_timer{ioc};
  std::thread thread;
  std::atomic<bool> stopping{false};
  unsigned short bound_port = 0;

  // I/O thread only.
  foxglove::LiveCatalog catalog;
  std::set<std::shared_ptr<FoxgloveSession>> sessions;
  std::uint64_t last_seq = 0;
  std::uint64_t event_cursor = 0;
  std::uint64_t grid_revision = 0;
  std::string grid_run;
  std::chrono::steady_clock::time_point last_grid{};
  /// (run id, scenario name) → what its scene draws; cleared when the worlds change.
  std::map<std::pair<std::string, std::string>, std::optional<foxglove::WorldScene>> scenes;

  std::atomic<std::uint64_t> connections{0}, open{0}, refused{0}, sent{0}, dropped{0}, bad{0};

  Impl(FoxgloveServerOptions o, RunManager& r, RunStore& s)
      : options(std::move(o)), runs(r), store(s) {}
  void do_accept();
  void pump();
  const foxglove::WorldScene* scene(const std::string& run_id, const std::string& scenario);
};

class FoxgloveSession : public std::enable_shared_from_this<FoxgloveSession> {
 public:
  FoxgloveSession(tcp::socket&& socket, FoxgloveServer::Impl* server)
      : stream_(std::move(socket)), server_(server) {}

  void run() {
    stream_.expires_after(std::chrono::seconds(10));
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(0);
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&FoxgloveSession::on_request, shared_from_this()));
  }

  /// A snapshot's news: channel changes (text frames first), then the messages.
  void on_tick(const std::vector<std::string>& texts, const std::vector<std::uint32_t>& removed,
               const std::vector<foxglove::LiveMessage>& messages, std::uint32_t events_channel) {
    if (!open_) return;
    client_.forget_channels(removed);
    for (const std::uint32_t c : removed) slots_.erase(c);
    for (const std::string& t : texts) push_text(t);
    for (const foxglove::LiveMessage& m : messages) {
      const auto sub = client_.subscription_of(m.channel_id);
      if (!sub) continue;
      Frame f{true, foxglove::message_data_head(*sub, m.t_ns), m.payload};
      if (m.channel_id == events_channel) {
        if (events_.size() >= server_->options.event_queue) {
          events_.pop_front();
          ++server_->dropped;
        }
        events_.push_back(std::move(f));
      } else {
        auto [it, fresh] = slots_.try_emplace(m.channel_id);
        if (!fresh) ++server_->dropped;  // the unsent older one is replaced
        it->second = std::move(f);
      }
    }
    do_write();
  }

  void close_going_away() {
    if (!open_ || closing_) return;
    closing_ = true;
    ws_->async_close(websocket::close_code::going_away,
                     [self = shared_from_this()](beast::error_code) { self->finish(); });
  }

 private:
  void on_request(beast::error_code ec, std::size_t) {
    if (ec) {
      server_->sessions.erase(shared_from_this());
      return;
    }
    auto req = parser_->release();
    if (!websocket::is_upgrade(req) || !offers_foxglove(req)) {
      refuse(req.version());
      return;
    }
    stream_.expires_never();
    ws_.emplace(std::move(stream_));
    ws_->set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_->set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::server, "agv-station");
      res.set(http::field::sec_websocket_protocol, std::string{foxglove::kSubprotocol});
    }));
    ws_->read_message_max(foxglove::kMaxClientMessageBytes);
    ws_->async_accept(req,
                      beast::bind_front_handler(&FoxgloveSession::on_accept, shared_from_this()));
  }

  void refuse(unsigned version) {
    ++server_->refused;
    auto res =
        std::make_shared<http::response<http::string_body>>(http::status::bad_request, version);
    res->set(http::field::content_type, "text/plain; charset=utf-8");
    res->body() = "This is the Foxglove WebSocket endpoint: connect with the subprotocol " +
                  std::string{foxglove::kSubprotocol} + ".\n";
    res->keep_alive(false);
    res->prepare_payload();
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res](beast::error_code, std::size_t) {
                        beast::error_code ignored;
                        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                        self->server_->sessions.erase(self);
                      });
  }

  void on_accept(beast::error_code ec) {
    if (ec) {
      server_->sessions.erase(shared_from_this());
      return;
    }
    open_ = true;
    ++server_->connections;
    ++server_->open;
    push_text(foxglove::server_info_json(server_->options.name, server_->options.session_id));
    push_text(foxglove::advertise_json(server_->catalog.all()));
    do_write();
    do_read();
  }

  void do_read() {
    ws_->async_read(read_buffer_,
                    beast::bind_front_handler(&FoxgloveSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      finish();
      return;
    }
    const std::string data = beast::buffers_to_string(read_buffer_.data());
    read_buffer_.consume(read_buffer_.size());
    const auto exists = [this](std::uint32_t c) { return server_->catalog.find(c).has_value(); };
    const auto replies =
        ws_->got_text() ? client_.handle_text(data, exists) : client_.handle_binary(data);
    if (!replies.empty()) ++server_->bad;
    for (const std::string& r : replies) push_text(r);
    do_write();
    do_read();
  }

  void push_text(std::string text) {
    if (texts_.size() >= server_->options.text_queue) {
      close_going_away();  // cannot keep up with the channel list: it would be wrong
      return;
    }
    texts_.push_back(Frame{false, std::move(text), nullptr});
  }

  bool take_next(Frame& out) {
    if (!texts_.empty()) {
      out = std::move(texts_.front());
      texts_.pop_front();
      return true;
    }
    if (!events_.empty()) {
      out = std::move(events_.front());
      events_.pop_front();
      return true;
    }
    if (slots_.empty()) return false;
    // Round robin over the channels, so one busy channel cannot starve the others.
    auto it = slots_.upper_bound(last_slot_);
    if (it == slots_.end()) it = slots_.begin();
    last_slot_ = it->first;
    out = std::move(it->second);
    slots_.erase(it);
    return true;
  }

  void do_write() {
    if (writing_ || !open_ || closing_) return;
    if (!take_next(out_)) return;
    writing_ = true;
    ws_->binary(out_.binary);
    std::array<net::const_buffer, 2> bufs{net::buffer(out_.head), net::const_buffer{}};
    if (out_.payload) bufs[1] = net::buffer(*out_.payload);
    ws_->async_write(bufs,
                     beast::bind_front_handler(&FoxgloveSession::on_write, shared_from_this()));
  }

  void on_write(beast::error_code ec, std::size_t) {
    writing_ = false;
    out_ = Frame{};
    if (ec) {
      finish();
      return;
    }
    ++server_->sent;
    do_write();
  }

  void finish() {
    if (open_) --server_->open;
    open_ = false;
    server_->sessions.erase(shared_from_this());
  }

  beast::tcp_stream stream_;
  std::optional<websocket::stream<beast::tcp_stream>> ws_;
  FoxgloveServer::Impl* server_;  // outlives every session
  beast::flat_buffer buffer_;
  beast::flat_buffer read_buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  foxglove::LiveClient client_;
  std::deque<Frame> texts_;
  std::deque<Frame> events_;
  std::map<std::uint32_t, Frame> slots_;  ///< channel → latest unsent message
  std::uint32_t last_slot_ = 0;
  Frame out_;
  bool open_ = false;
  bool writing_ = false;
  bool closing_ = false;
};

void FoxgloveServer::Impl::do_accept() {
  acceptor.async_accept(ioc, [this](beast::error_code ec, tcp::socket socket) {
    if (stopping || !acceptor.is_open()) return;
    if (!ec) {
      auto s = std::make_shared<FoxgloveSession>(std::move(socket), this);
      sessions.insert(s);
      s->run();
    }
    do_accept();
  });
}

// A run's scene comes from its stored configuration (the mission it was dispatched with), the
// idle world's from the scenario registry.
const foxglove::WorldScene* FoxgloveServer::Impl::scene(const std::string& run_id,
                                                        const std::string& scenario) {
  auto it = scenes.find({run_id, scenario});
  if (it == scenes.end()) {
    std::optional<Scenario> sc;
    if (run_id.empty()) {
      sc = runs.scenario(scenario);
    } else if (auto run = store.get_run(run_id)) {
      sc = foxglove::run_scenario(*run);
    }
    it = scenes
             .emplace(std::make_pair(run_id, scenario),
                      sc ? std::optional(foxglove::world_scene(*sc)) : std::nullopt)
             .first;
  }
  return it->second ? &*it->second : nullptr;
}

void FoxgloveServer::Impl::pump() {
  if (stopping) return;
  const auto snap = runs.snapshot();
  std::vector<std::string> texts;
  std::vector<std::uint32_t> removed;
  std::vector<foxglove::LiveMessage> messages;
  if (snap && snap->seq != last_seq) {
    const bool first = last_seq == 0;
    last_seq = snap->seq;
    const auto delta = catalog.update(*snap);
    if (!delta.removed.empty()) texts.push_back(foxglove::unadvertise_json(delta.removed));
    if (!delta.added.empty()) texts.push_back(foxglove::advertise_json(delta.added));
    if (!delta.empty()) scenes.clear();  // a world came or went: its scenario may be new
    removed = delta.removed;
    const auto now = std::chrono::steady_clock::now();
    const bool grid_due =
        snap->grid && (snap->grid->revision != grid_revision || snap->grid->run_id != grid_run) &&
        now - last_grid >= std::chrono::duration<double>(1.0 / options.grid_hz);
    if (grid_due) {
      grid_revision = snap->grid->revision;
      grid_run = snap->grid->run_id;
      last_grid = now;
    }
    messages = foxglove::live_messages(
        *snap, catalog, [this](const std::string& r, const std::string& s) { return scene(r, s); },
        first || !delta.empty(), grid_due);
  }
  const auto events = runs.events_since(event_cursor, 4096);
  if (!events.empty()) event_cursor = events.back().id;
  for (auto& m : foxglove::event_messages(events, catalog)) messages.push_back(std::move(m));
  const auto events_channel =
      catalog.id_of(std::string{foxglove::kEveryWorld}, std::string{foxglove::kEventsTopic})
          .value_or(0);
  if (!texts.empty() || !messages.empty()) {
    const auto copy = sessions;  // a session may leave while it is told
    for (const auto& s : copy) s->on_tick(texts, removed, messages, events_channel);
  }
  pump_timer.expires_after(
      std::chrono::microseconds(static_cast<std::int64_t>(1e6 / std::max(options.pump_hz, 1.0))));
  pump_timer.async_wait([this](beast::error_code ec) {
    if (!ec) pump();
  });
}

FoxgloveServer::FoxgloveServer(FoxgloveServerOptions options, RunManager& runs, RunStore& store)
    : impl_(std::make_unique<Impl>(std::move(options), runs, store)) {}

FoxgloveServer::~FoxgloveServer() { shutdown(); }

bool FoxgloveServer::start(std::string* error) {
  std::string why;
  if (!listen_on(impl_->acceptor, impl_->options.host, impl_->options.port, &why)) {
    if (error) *error = "--foxglove: " + why;
    return false;
  }
  impl_->bound_port = impl_->acceptor.local_endpoint().port();
  impl_->do_accept();
  impl_->pump();
  impl_->thread = std::thread([this] { impl_->ioc.run(); });
  return true;
}

unsigned short FoxgloveServer::port() const { return impl_->bound_port; }

void FoxgloveServer::shutdown() {
  if (!impl_->thread.joinable() || impl_->stopping.exchange(true)) return;
  net::post(impl_->ioc, [this] {
    beast::error_code ec;
    impl_->acceptor.close(ec);
    impl_->pump_timer.cancel();
    const auto copy = impl_->sessions;
    for (const auto& s : copy) s->close_going_away();
  });
  // A backstop: whatever has not closed in 300 ms is cut (serve's whole shutdown has 1.9 s).
  net::steady_timer backstop(impl_->ioc, std::chrono::milliseconds(300));
  backstop.async_wait([this](beast::error_code) { impl_->ioc.stop(); });
  impl_->thread.join();
}

FoxgloveServerStats FoxgloveServer::stats() const {
  FoxgloveServerStats s;
  s.connections = impl_->connections;
  s.open = impl_->open;
  s.refused = impl_->refused;
  s.messages_sent = impl_->sent;
  s.messages_dropped = impl_->dropped;
  s.bad_messages = impl_->bad;
  return s;
}

nlohmann::json stats_json(const FoxgloveServerStats& s) {
  return {{"connections", s.connections},
          {"open", s.open},
          {"refused", s.refused},
          {"messages_sent", s.messages_sent},
          {"messages_dropped", s.messages_dropped},
          {"bad_messages", s.bad_messages}};
}

}  // namespace agv
