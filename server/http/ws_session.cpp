// The WebSocket side of the network edge (a Beast translation unit): one WsSession per live
// stream connection — the handshake, client messages, subscriptions, and back-pressure (a queue
// of never-dropped messages, latest-value slots for telemetry, one write in flight) — and the
// pump that fans the RunManager's snapshots, events and alarm changes out to every session.
#include <algorithm>
#include <array>
#include <chrono>
#include <deque>

#include <nlohmann/json.hpp>

#include "server/api/api.hpp"
#include "server/core/clock.hpp"
#include "server/http/server_impl.hpp"
#include "server/http/ws_messages.hpp"
#include "server/http/ws_protocol.hpp"
#include "server/runs/run_manager.hpp"

namespace agv {

using json = nlohmann::json;

// One live stream connection. Its handlers run on its strand; the pump and shutdown only post to
// it. Telemetry topics keep the latest frame only (an unsent older one is replaced and counted);
// every other message is queued and never dropped: a client that cannot take them is closed.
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
               const std::shared_ptr<const std::vector<LiveEvent>>& events,
               const std::shared_ptr<const std::vector<WsMessage>>& alarm_changes,
               std::uint64_t alarm_cursor) {
    if (!open_ || closing_) return;
    const std::int64_t now = steady_ms();
    if (alarms_sub_.on && alarm_cursor > alarm_cursor_) {
      // One message per change since the last tick (changes the snapshot already held included:
      // a client keeps each alarm by id, so a repeated state is harmless).
      alarm_cursor_ = alarm_cursor;
      for (const WsMessage& m : *alarm_changes)
        if (!push_reliable(m)) return;
    }
    if (events_sub_.on) {
      for (const LiveEvent& e : *events) {
        if (e.id <= event_cursor_) continue;
        event_cursor_ = e.id;
        if (!push_reliable(topic_message("event", "events", event_json(e)))) return;
      }
    }
    if (vehicles_sub_.on && snap->seq != vehicles_sub_.last_seq && vehicles_sub_.due(now)) {
      vehicles_sub_.last_seq = snap->seq;
      put_slot(0, server_->shared_vehicles_update(*snap));
    }
    if (vfh_sub_.on && snap->seq != vfh_sub_.last_seq && vfh_sub_.due(now)) {
      vfh_sub_.last_seq = snap->seq;
      if (auto v = vfh_json(*snap, vfh_sub_.vehicle_id))
        put_slot(1, topic_message("update", "vfh", *v));
    }
    if (grid_sub_.on) {
      const auto g =
          grid_sub_.run_id.empty() ? snap->grid : server_->runs.live_grid(grid_sub_.run_id);
      if (g && g->revision != grid_sub_.last_seq && grid_sub_.due(now)) {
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
    push_reliable(hello_json(server_->options.session_id, server_->options.ws_read_max));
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
        return authenticate(m, first);
      case T::cancel:
        return cancel(m);
      case T::unsubscribe:
        sub_of(m.topic).on = false;
        push_reliable({{"type", "unsubscribed"}, {"topic", m.topic}});
        return;
      case T::subscribe:
        return subscribe(m);
    }
  }

  void authenticate(const ClientMessage& m, bool first) {
    if (!first) {
      error_reply("auth_not_first", "the auth message must be the first message of the connection");
      return;
    }
    Result<std::optional<Principal>> who = server_->api.authenticate(m.token);
    if (!who || !*who) {
      error_reply("unauthorized", who ? "wrong or revoked token" : who.problem().detail);
      return;
    }
    principal_ = **who;
    push_reliable(
        {{"type", "auth_ok"}, {"name", principal_->name}, {"role", to_string(principal_->role)}});
  }

  void cancel(const ClientMessage& m) {
    if (!principal_) {
      error_reply("unauthorized",
                  "commands need {\"type\":\"auth\",\"token\":...} as the first message");
      return;
    }
    if (!allows(principal_->role, kStreamCommandRole)) {
      error_reply("forbidden", std::string("cancel needs the role ") +
                                   to_string(kStreamCommandRole) + "; the token " +
                                   principal_->name + " has the role " +
                                   to_string(principal_->role));
      return;
    }
    if (!server_->runs.cancel(m.run_id, principal_->name)) {
      error_reply("conflict", "run " + m.run_id + " is not active");
      return;
    }
    push_reliable({{"type", "ack"}, {"command", "cancel"}, {"run_id", m.run_id}});
  }

  void subscribe(const ClientMessage& m) {
    Subscription& s = sub_of(m.topic);
    s = Subscription{};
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
      push_reliable(topic_message("snapshot", "vehicles", vehicles_json(*snap)));
    } else if (m.topic == "vfh") {
      s.last_seq = snap->seq;
      json d = vfh_json(*snap, m.vehicle_id)
                   .value_or(json{{"vehicle_id", m.vehicle_id}, {"polar", json::array()}});
      push_reliable(topic_message("snapshot", "vfh", d));
    } else if (m.topic == "grid") {
      if (grid) s.last_seq = grid->revision;
      push_reliable(topic_message("snapshot", "grid", grid ? grid_json(*grid) : json()));
    } else if (m.topic == "alarms") {
      // The open alarms now, then (from the pump) every change after the pump's cursor.
      alarm_cursor_ = server_->pump_alarm_cursor;
      push_reliable(topic_message("snapshot", "alarms",
                                  open_alarms_json(server_->runs.alarms().open_alarms())));
    } else {
      push_reliable(events_snapshot(*snap));
    }
  }

  // Recent events of the current run, then (from the pump) every later one.
  WsMessage events_snapshot(const Snapshot& snap) {
    const std::uint64_t upto = server_->pump_event_cursor;
    const std::uint64_t from = upto > 100 ? upto - 100 : 0;
    json list = json::array();
    for (const LiveEvent& e : server_->runs.events_since(from, 100))
      if (e.id <= upto && (snap.run_id.empty() ||
                           std::any_of(snap.runs.begin(), snap.runs.end(),
                                       [&](const RunView& r) { return r.run_id == e.run_id; })))
        list.push_back(event_json(e));
    event_cursor_ = upto;
    return topic_message("snapshot", "events",
                         {{"run_id", snap.run_id.empty() ? json() : json(snap.run_id)},
                          {"run_status", snap.run_status},
                          {"events", list}});
  }

  Subscription& sub_of(const std::string& topic) {
    if (topic == "vehicles") return vehicles_sub_;
    if (topic == "vfh") return vfh_sub_;
    if (topic == "grid") return grid_sub_;
    if (topic == "alarms") return alarms_sub_;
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
  std::uint64_t alarm_cursor_ = 0;  ///< the last alarm change sent (or in the snapshot)
  Subscription vehicles_sub_, events_sub_, vfh_sub_, grid_sub_, alarms_sub_;
  bool open_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool close_started_ = false;
  std::optional<Principal> principal_;  ///< set by a valid auth message
  bool first_message_ = true;
  websocket::close_reason close_reason_;
};

void HttpServer::Impl::start_ws(tcp::socket&& socket, const http::request<http::string_body>& req) {
  std::make_shared<WsSession>(std::move(socket), this)->run(req);
}

WsMessage HttpServer::Impl::shared_vehicles_update(const Snapshot& s) {
  if (!vehicles_msg || vehicles_msg_seq != s.seq) {
    vehicles_msg = topic_message("update", "vehicles", vehicles_json(s));
    vehicles_msg_seq = s.seq;
  }
  return vehicles_msg;
}

WsMessage HttpServer::Impl::shared_grid_update(const GridSnapshot& g) {
  if (!grid_msg || grid_msg_revision != g.revision || grid_msg_run != g.run_id) {
    grid_msg = topic_message("update", "grid", grid_json(g));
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
  // Alarm changes serialized once for every session.
  auto changes = std::make_shared<std::vector<WsMessage>>();
  for (const AlarmChange& c : runs.alarms().changes_since(pump_alarm_cursor, 4096)) {
    changes->push_back(topic_message("alarm", "alarms", alarm_change_json(c)));
    pump_alarm_cursor = c.seq;
  }
  std::shared_ptr<const std::vector<WsMessage>> al = std::move(changes);
  const std::uint64_t cursor = pump_alarm_cursor;
  for (auto& s : live_ws())
    net::post(s->executor(), [s, snap, ev, al, cursor] { s->on_tick(snap, ev, al, cursor); });
  const auto period =
      std::chrono::microseconds(static_cast<std::int64_t>(1e6 / std::max(options.pump_hz, 1.0)));
  pump_timer.expires_after(period);
  pump_timer.async_wait([self = this](beast::error_code ec) {
    if (!ec) self->pump();
  });
}

void HttpServer::Impl::close_ws_sessions() {
  for (auto& s : live_ws())
    net::post(s->executor(),
              [s] { s->close(websocket::close_code::going_away, "server shutting down"); });
}

}  // namespace agv
