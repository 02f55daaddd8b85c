// JsonSource: the station's JSON-over-UDP endpoint (docs/udp-protocol.md). One socket, one
// io_context, one thread: every datagram is rate limited per remote endpoint, parsed, sequence
// checked, and its poses handed to the Fleet (one update per datagram). Commander calls from any
// thread send at once with sendto(2) on the socket's descriptor, the destinations under a mutex;
// only the I/O thread uses the Asio socket object.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <thread>

#include <sys/socket.h>

#include <boost/asio.hpp>

#include "server/core/clock.hpp"
#include "server/link/json/json_source.hpp"
#include "server/link/json/json_udp.hpp"
#include "sim/scenario.hpp"

namespace agv {

namespace asio = boost::asio;
using asio::ip::udp;
namespace ju = json_udp;

struct JsonSource::Impl final : Commander {
  Impl(const JsonSourceOptions& o, Fleet& f) : options(o), fleet(f) {}

  JsonSourceOptions options;
  Fleet& fleet;
  asio::io_context ioc;
  udp::socket socket{ioc};
  std::thread thread;
  std::array<char, 4096>
      buffer{};  // > kMaxDatagram: a longer datagram is seen as longer, and rejected
  udp::endpoint remote;
  const std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  const std::uint64_t session = ju::new_session_id();
  bool stopped = false;
  unsigned short bound_port = 0;

  // --- I/O thread only ---
  struct Peer {
    TokenBucket bucket;
    ju::SequenceTracker seq;
    double last_s = 0.0;
  };
  static constexpr std::size_t kMaxPeers =
      1024;  // bounded: a spoofed-source flood cannot grow memory
  std::map<udp::endpoint, Peer> peers;
  struct Destination {
    udp::endpoint endpoint;
    std::uint64_t next_seq =
        0;  // per destination; restarts at 0 when the vehicle's endpoint changes
  };
  std::map<std::string, std::string> heartbeat_endpoint;  // body → "ip:port" of its heartbeats

  // --- any thread, under send_mutex: learned on the I/O thread, used by whoever sends ---
  // Commands go out on the caller's thread (the run thread, straight from its decision), not
  // posted to the I/O thread: a post would be one more thread wake-up on the pose → command path.
  std::mutex send_mutex;
  std::map<std::string, Destination> destinations;  // vehicle id → where its commands go
  std::map<std::string, std::string> body_of;       // vehicle id → body name

  mutable std::mutex stats_mutex;
  JsonSourceStats st;

  template <class F>
  void stat(F&& f) {
    std::lock_guard lock(stats_mutex);
    f(st);
  }

  double now_s() const { return seconds_since(t0); }

  void start_receive() {
    socket.async_receive_from(asio::buffer(buffer), remote,
                              [this](const boost::system::error_code& ec, std::size_t n) {
                                if (ec == asio::error::operation_aborted || !socket.is_open())
                                  return;
                                if (!ec) on_datagram(std::string_view(buffer.data(), n), remote);
                                start_receive();  // other errors (e.g. ICMP port unreachable
                                                  // reported late) do not stop us
                              });
  }

  Peer& peer_for(const udp::endpoint& ep, double now) {
    auto it = peers.find(ep);
    if (it == peers.end()) {
      if (peers.size() >= kMaxPeers) {  // evict the one heard least recently
        auto oldest = peers.begin();
        for (auto p = peers.begin(); p != peers.end(); ++p)
          if (p->second.last_s < oldest->second.last_s) oldest = p;
        peers.erase(oldest);
      }
      it = peers.emplace(ep, Peer{TokenBucket(options.rate_limit_hz, options.rate_burst), {}, now})
               .first;
    }
    it->second.last_s = now;
    return it->second;
  }

  void on_datagram(std::string_view data, const udp::endpoint& from) {
    const std::string ep = format_endpoint(from.address().to_string(), from.port());
    const double now = now_s();
    stat([](JsonSourceStats& s) { ++s.datagrams; });
    Peer& peer = peer_for(from, now);
    if (!peer.bucket.admit(now)) {
      fleet.count_rate_limited(VehicleSource::json, ep);
      stat([](JsonSourceStats& s) { ++s.rate_limited; });
      return;
    }
    ju::ParseResult r = ju::parse(data);
    if (r.ok() &&
        r.packet->payload.index() >= 2) {  // cmd_vel, state, mission: station → vehicle only
      r.error = std::string("unexpected packet type ") + ju::type_name(r.packet->payload) +
                " (station → vehicle only)";
      r.packet.reset();
    }
    if (!r.ok()) {
      fleet.count_malformed(VehicleSource::json, ep, r.error);
      stat([](JsonSourceStats& s) { ++s.malformed; });
      return;
    }
    fleet.count_datagram(VehicleSource::json, ep);
    const ju::SeqResult seq = peer.seq.observe(r.packet->envelope.session, r.packet->envelope.seq);
    stat([&](JsonSourceStats& s) {
      s.lost += seq.lost;
      s.duplicates += seq.verdict == ju::SeqVerdict::duplicate;
      s.reordered += seq.verdict == ju::SeqVerdict::reordered;
      s.restarts += seq.verdict == ju::SeqVerdict::restarted;
    });
    if (!seq.accept()) return;  // an old or repeated pose must not overwrite a newer one

    if (const auto* pose = std::get_if<ju::PosePacket>(&r.packet->payload)) {
      const bool own = pose->origin == ju::Origin::self;
      std::vector<std::pair<std::string, ExternalPose>> batch;  // one Fleet update for the frame
      for (const ju::BodyState& b : pose->bodies) {
        // A mocap bridge is not where the robot's commands go: keep the heartbeat's endpoint.
        std::string shown = ep;
        if (!own)
          if (auto hb = heartbeat_endpoint.find(b.name); hb != heartbeat_endpoint.end())
            shown = hb->second;
        const auto id = fleet.resolve(SenderKey{VehicleSource::json, 0, b.name}, shown);
        if (!id) {
          stat([](JsonSourceStats& s) { ++s.unregistered; });
          continue;
        }
        {
          std::lock_guard lock(send_mutex);
          body_of[*id] = b.name;
          if (own) learn(*id, from);
        }
        ExternalPose p;
        p.pose = b.pose2();
        if (b.velocity) {
          p.velocity = *b.velocity;
          p.has_velocity = true;
        }
        stat([](JsonSourceStats& s) { ++s.poses; });
        batch.emplace_back(*id, p);
      }
      // May call forward_state (relay) and a run's pose listener (its decision and commands),
      // both sending from this thread.
      if (!batch.empty()) fleet.update_poses(std::move(batch));
    } else if (const auto* hb = std::get_if<ju::HeartbeatPacket>(&r.packet->payload)) {
      const auto id = fleet.resolve(SenderKey{VehicleSource::json, 0, hb->vehicle}, ep);
      if (!id) {
        stat([](JsonSourceStats& s) { ++s.unregistered; });
        return;
      }
      heartbeat_endpoint[hb->vehicle] = ep;
      {
        std::lock_guard lock(send_mutex);
        body_of[*id] = hb->vehicle;
        learn(*id, from);
      }
      if (!hb->status.empty()) fleet.set_detail(*id, "json: " + hb->status);
    }
  }

  void learn(const std::string& id, const udp::endpoint& from) {  // send_mutex held
    Destination& d = destinations[id];
    if (d.endpoint != from) {
      d.endpoint = from;
      d.next_seq = 0;
    }
  }

  std::string body_name(const std::string& id) const {  // send_mutex held
    auto it = body_of.find(id);
    return it == body_of.end()
               ? id
               : it->second;  // a non-JSON vehicle (relay from a MAVLink leader): its id
  }

  // Any thread: `make` builds the payload once the recipient's body name is known (send_mutex
  // held while it runs). The datagram goes out at once with sendto(2) on the socket's descriptor
  // (the kernel serialises it with the I/O thread's receives; Asio's socket object is not touched
  // from here). UDP: a full send buffer is a lost datagram, counted as a send error.
  template <class Make>
  void send(const std::string& id, Make&& make) {
    std::lock_guard lock(send_mutex);
    auto it = destinations.find(id);
    if (it == destinations.end()) {
      stat([](JsonSourceStats& s) { ++s.no_endpoint; });
      return;
    }
    Destination& d = it->second;
    const ju::Envelope env{ju::kVersionMajor, ju::kVersionMinor, session, d.next_seq,
                           ju::stamp_now()};
    std::string err;
    const std::string text = ju::encode(env, make(body_name(id)), &err);
    if (text.empty()) {
      stat([](JsonSourceStats& s) { ++s.send_errors; });
      fleet.set_detail(id, "json: cannot send: " + err);
      return;
    }
    ++d.next_seq;
    const ssize_t n = ::sendto(socket.native_handle(), text.data(), text.size(), MSG_DONTWAIT,
                               d.endpoint.data(), static_cast<socklen_t>(d.endpoint.size()));
    stat([&](JsonSourceStats& s) { ++(n < 0 ? s.send_errors : s.sent); });
  }

  // --- Commander (any thread) ---
  void send_velocity(const std::string& vehicle_id, const VelocityCommand& cmd) override {
    const double ttl = std::clamp(std::isfinite(cmd.ttl_s) ? cmd.ttl_s : 0.5, 1e-3, ju::kMaxTtl_s);
    const double v = cmd.v_mps, w = cmd.omega_radps;
    send(vehicle_id, [&](const std::string& body) {
      return ju::Payload{ju::CmdVelPacket{body, v, w, ttl}};
    });
  }
  void send_stop(const std::string& vehicle_id) override {
    send_velocity(vehicle_id, VelocityCommand{0.0, 0.0, 0.5});
  }
  void engage(const std::string& vehicle_id) override {
    fleet.set_engagement(vehicle_id, Engagement::engaged, "json: no arming needed");
  }
  void forward_state(const std::string& to, const std::string& from,
                     const ExternalPose& state) override {
    send(to, [&](const std::string& body) {
      return ju::Payload{ju::StatePacket{
          body, ju::BodyState::from_pose(
                    body_name(from), state.pose,
                    state.has_velocity ? std::optional<Twist>(state.velocity) : std::nullopt)}};
    });
  }
  void send_mission(const std::string& vehicle_id, const MissionSpec& mission) override {
    std::string err;
    auto packet = mission_for(vehicle_id, mission, &err);
    if (!packet) {
      fleet.set_detail(vehicle_id, "json: no mission sent: " + err);
      return;
    }
    send(vehicle_id, [&](const std::string& body) {
      packet->vehicle = body;
      return ju::Payload{*packet};
    });
  }

  // The mission packet of one vehicle (docs/udp-protocol.md "mission"). Names are body names of
  // JSON vehicles, ids of others.
  std::optional<ju::MissionPacket> mission_for(const std::string& id, const MissionSpec& m,
                                               std::string* err) const {
    std::map<std::string, std::string> names;
    for (const auto& v : fleet.vehicles())
      if (v.source == VehicleSource::json) names[v.id] = v.body;
    auto name = [&](const std::string& vid) {
      auto it = names.find(vid);
      return it == names.end() ? vid : it->second;
    };
    std::vector<std::string> order{m.leader};
    order.insert(order.end(), m.followers.begin(), m.followers.end());
    std::size_t i = 0;
    while (i < order.size() && order[i] != id) ++i;
    if (i == order.size()) {
      *err = id + " is neither the leader nor a follower";
      return std::nullopt;
    }
    ju::MissionPacket p;
    p.vehicle = name(id);
    p.leader = name(m.leader);
    if (i == 0) {
      p.role = ju::Role::leader;
      p.waypoints = m.waypoints;
      p.speed_mps = m.speed_mps;
    } else {
      p.role = ju::Role::follower;
      // Slot k for follower k: the run manager sends the slots already matched
      // (formation.assignment resolved, as custom offsets); a shape is taken in follower order.
      const auto slots = mission_shape_slots(m);
      if (i - 1 >= slots.size()) {
        *err = "no formation slot for follower " + id;
        return std::nullopt;
      }
      p.slot = slots[i - 1];
    }
    if (m.adjacency.empty()) {  // star: every follower hears the leader
      if (i > 0) p.neighbours.push_back(p.leader);
    } else if (i < m.adjacency.size()) {
      for (std::size_t j = 0; j < m.adjacency[i].size() && j < order.size(); ++j)
        if (j != i && m.adjacency[i][j] > 0.0) p.neighbours.push_back(name(order[j]));
    }
    return p;
  }
};

std::unique_ptr<JsonSource> JsonSource::start(const JsonSourceOptions& options, Fleet& fleet,
                                              std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return std::unique_ptr<JsonSource>();
  };
  std::string host;
  unsigned short port = 0;
  if (!json_udp::split_host_port(options.bind, &host, &port))
    return fail("bad JSON UDP address '" + options.bind + "' (HOST:PORT)");
  if (!(options.rate_limit_hz > 0.0) || !(options.rate_burst >= 1.0))
    return fail("rate_limit_hz must be > 0 and rate_burst >= 1");
  auto impl = std::make_unique<Impl>(options, fleet);
  boost::system::error_code ec;
  udp::resolver resolver(impl->ioc);
  const auto results = resolver.resolve(host, std::to_string(port), ec);
  if (ec || results.empty()) return fail("cannot resolve " + options.bind + ": " + ec.message());
  const udp::endpoint local = results.begin()->endpoint();
  impl->socket.open(local.protocol(), ec);
  if (!ec) impl->socket.bind(local, ec);
  if (ec) return fail("cannot bind " + options.bind + ": " + ec.message());
  impl->bound_port = impl->socket.local_endpoint(ec).port();
  impl->start_receive();
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] {
    for (;;) {
      try {
        raw->ioc.run();
        return;
      } catch (const std::exception&) {
        // Nothing in a handler is expected to throw (the parser cannot); keep serving if it does.
      }
    }
  });
  fleet.set_commander(VehicleSource::json, raw);
  return std::unique_ptr<JsonSource>(new JsonSource(std::move(impl)));
}

JsonSource::JsonSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

JsonSource::~JsonSource() { stop(); }

void JsonSource::stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  impl_->fleet.set_commander(VehicleSource::json, nullptr);
  impl_->ioc.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  boost::system::error_code ec;
  impl_->socket.close(ec);
}

unsigned short JsonSource::port() const { return impl_->bound_port; }

JsonSourceStats JsonSource::stats() const {
  std::lock_guard lock(impl_->stats_mutex);
  return impl_->st;
}

}  // namespace agv
