// `agv-station vehicle --protocol json`: emulated JSON-over-UDP robots (docs/udp-protocol.md,
// "Emulator"). One robot streams its own pose; with --mocap one extra socket plays the
// motion-capture bridge for every id. Each robot integrates the unicycle model (eq. 2, exactly
// along the arc) under its last cmd_vel, saturated to DriveParams, until the command's ttl ends.
#include <poll.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>

#include "control/kinematics.hpp"
#include "server/core/clock.hpp"
#include "server/emulator/vehicle_command.hpp"
#include "server/link/json/json_udp.hpp"

namespace agv {

namespace {

namespace asio = boost::asio;
using asio::ip::udp;
namespace ju = json_udp;

constexpr double kHeartbeatPeriod_s = 1.0;

/// One sending socket: its own session and seq (a "sender" of the protocol).
struct Sender {
  explicit Sender(asio::io_context& ioc) : socket(ioc) {}
  udp::socket socket;
  std::uint64_t session = ju::new_session_id();
  std::uint64_t next_seq = 0;
  std::uint64_t send_errors = 0;

  void send(const udp::endpoint& to, const ju::Payload& p) {
    std::string err;
    const std::string text = ju::encode(
        {ju::kVersionMajor, ju::kVersionMinor, session, next_seq, ju::stamp_now()}, p, &err);
    if (text.empty()) {
      ++send_errors;
      return;
    }
    ++next_seq;
    boost::system::error_code ec;
    socket.send_to(asio::buffer(text), to, 0, ec);
    if (ec) ++send_errors;
  }
};

struct EmulatedVehicle {
  EmulatedVehicle(asio::io_context& ioc, std::string id_, Pose2 start)
      : id(std::move(id_)), pose(start), link(ioc) {}
  std::string id;
  Pose2 pose;
  double t_s = 0.0;       // time `pose` is for
  Twist applied{};        // saturated command being driven
  bool active = false;    // a command is in force
  double expiry_s = 0.0;  // ... until then (reception + ttl)
  Sender link;            // heartbeats (and, without --mocap, poses) out; commands in
  ju::SequenceTracker station_seq;
  std::uint64_t commands = 0, stops = 0, ttl_expiries = 0, missions = 0, malformed = 0,
                misaddressed = 0;
  std::map<std::string, std::uint64_t> states;  // relay: states received, by the body they are of
  nlohmann::json last_mission = nullptr;

  /// Integrates to time t: the command until its expiry, then standing still.
  void advance(double t, const DriveParams&) {
    if (t <= t_s) return;
    if (active) {
      const double end = std::min(t, expiry_s);
      if (end > t_s) pose = integrate(pose, applied, end - t_s);
      if (t >= expiry_s) {
        active = false;
        if (applied.v_mps != 0.0 || applied.omega_radps != 0.0) ++ttl_expiries;
        applied = {};
      }
    }
    t_s = t;
  }

  Twist velocity() const { return active ? applied : Twist{}; }

  void on_datagram(std::string_view data, double now, const DriveParams& drive) {
    const ju::ParseResult r = ju::parse(data);
    if (!r.ok()) {
      ++malformed;
      return;
    }
    if (!station_seq.observe(r.packet->envelope.session, r.packet->envelope.seq).accept()) return;
    advance(now, drive);
    if (const auto* c = std::get_if<ju::CmdVelPacket>(&r.packet->payload)) {
      if (c->vehicle != id) {
        ++misaddressed;
        return;
      }
      ++commands;
      if (c->v_mps == 0.0 && c->omega_radps == 0.0) ++stops;
      applied = saturate({c->v_mps, c->omega_radps}, drive);
      active = true;
      expiry_s = now + c->ttl_s;
    } else if (const auto* s = std::get_if<ju::StatePacket>(&r.packet->payload)) {
      if (s->vehicle != id) {
        ++misaddressed;
        return;
      }
      ++states[s->body.name];
    } else if (const auto* m = std::get_if<ju::MissionPacket>(&r.packet->payload)) {
      if (m->vehicle != id) {
        ++misaddressed;
        return;
      }
      ++missions;
      last_mission = nlohmann::json::parse(data, nullptr, false);
    } else {
      ++malformed;  // pose / heartbeat: not for a vehicle
    }
  }

  nlohmann::json report() const {
    const auto& c = station_seq.counters();
    return {{"id", id},
            {"final_pose", {{"x", pose.x}, {"y", pose.y}, {"theta", pose.theta}}},
            {"commands_received", commands},
            {"stops_received", stops},
            {"ttl_expiries", ttl_expiries},
            {"states_received", states},
            {"missions_received", missions},
            {"mission", last_mission},
            {"malformed", malformed},
            {"misaddressed", misaddressed},
            {"send_errors", link.send_errors},
            {"sequence",
             {{"accepted", c.accepted},
              {"lost", c.lost},
              {"duplicates", c.duplicates},
              {"reordered", c.reordered},
              {"restarts", c.restarts}}}};
  }
};

bool open_socket(udp::socket& s, const udp::endpoint& gcs, std::string* err) {
  boost::system::error_code ec;
  s.open(gcs.protocol(), ec);
  if (!ec) s.bind(udp::endpoint(gcs.protocol(), 0), ec);
  if (!ec) s.non_blocking(true, ec);
  if (ec) *err = ec.message();
  return !ec;
}

/// The station's endpoint from --gcs; nullopt (with the reason on stderr) when it is not one.
std::optional<udp::endpoint> resolve_gcs(asio::io_context& ioc, const std::string& gcs_text) {
  std::string host;
  unsigned short port = 0;
  if (!ju::split_host_port(gcs_text, &host, &port, /*allow_zero=*/false)) {
    std::cerr << "agv-station vehicle: --gcs must be HOST:PORT, got " << gcs_text << "\n";
    return std::nullopt;
  }
  boost::system::error_code ec;
  udp::resolver resolver(ioc);
  const auto results = resolver.resolve(host, std::to_string(port), ec);
  if (ec || results.empty()) {
    std::cerr << "agv-station vehicle: cannot resolve " << gcs_text << ": " << ec.message() << "\n";
    return std::nullopt;
  }
  return results.begin()->endpoint();
}

/// Each vehicle's pose on its own socket, or (the motion-capture bridge) all bodies in one
/// packet, or as few as fit in 1200 bytes each.
void stream_poses(const VehicleOptions& options,
                  const std::vector<std::unique_ptr<EmulatedVehicle>>& vehicles, Sender& mocap,
                  const udp::endpoint& gcs) {
  if (!options.mocap) {
    for (const auto& v : vehicles)
      v->link.send(gcs, ju::PosePacket{ju::Origin::self,
                                       {ju::BodyState::from_pose(v->id, v->pose, v->velocity())}});
    return;
  }
  ju::PosePacket chunk{ju::Origin::mocap, {}};
  for (const auto& v : vehicles) {
    chunk.bodies.push_back(ju::BodyState::from_pose(v->id, v->pose, v->velocity()));
    std::string e;
    if (chunk.bodies.size() > 1 &&
        ju::encode({1, 0, mocap.session, mocap.next_seq, ju::stamp_now()}, chunk, &e).empty()) {
      ju::BodyState last = chunk.bodies.back();
      chunk.bodies.pop_back();
      mocap.send(gcs, chunk);
      chunk.bodies = {std::move(last)};
    }
  }
  if (!chunk.bodies.empty()) mocap.send(gcs, chunk);
}

/// Every datagram waiting on the sockets that poll() marked readable, to its vehicle.
void receive_waiting(const std::vector<pollfd>& fds,
                     const std::vector<std::unique_ptr<EmulatedVehicle>>& vehicles, double now_s,
                     const DriveParams& drive) {
  std::array<char, 4096> buf{};
  boost::system::error_code ec;
  for (std::size_t i = 0; i < fds.size(); ++i) {
    if (!(fds[i].revents & POLLIN)) continue;
    EmulatedVehicle& v = *vehicles[i];
    for (;;) {
      udp::endpoint from;
      const std::size_t n = v.link.socket.receive_from(asio::buffer(buf), from, 0, ec);
      if (ec) break;  // would_block: drained
      v.on_datagram(std::string_view(buf.data(), n), now_s, drive);
    }
  }
}

}  // namespace

int run_json_vehicle(const VehicleOptions& options) {
  const std::string gcs_text = options.gcs.empty() ? "127.0.0.1:14560" : options.gcs;
  for (const auto& id : options.ids)
    if (id.empty() || id.size() > ju::kMaxName) {
      std::cerr << "agv-station vehicle: --id must be 1.." << ju::kMaxName << " bytes\n";
      return 2;
    }
  asio::io_context ioc;
  const std::optional<udp::endpoint> resolved = resolve_gcs(ioc, gcs_text);
  if (!resolved) return 2;
  const udp::endpoint& gcs = *resolved;

  std::vector<std::unique_ptr<EmulatedVehicle>> vehicles;
  std::string err;
  for (std::size_t i = 0; i < options.ids.size(); ++i) {
    auto v = std::make_unique<EmulatedVehicle>(
        ioc, options.ids[i], i < options.poses.size() ? options.poses[i] : Pose2{});
    if (!open_socket(v->link.socket, gcs, &err)) {
      std::cerr << "agv-station vehicle: cannot open a UDP socket: " << err << "\n";
      return 2;
    }
    vehicles.push_back(std::move(v));
  }
  Sender mocap(ioc);
  if (options.mocap && !open_socket(mocap.socket, gcs, &err)) {
    std::cerr << "agv-station vehicle: cannot open a UDP socket: " << err << "\n";
    return 2;
  }

  const StopSignals signals;  // SIGINT / SIGTERM end the loop below

  const auto t0 = std::chrono::steady_clock::now();
  auto now_s = [&] { return seconds_since(t0); };
  const double period = 1.0 / options.rate_hz;
  double next_pose = 0.0, next_heartbeat = 0.0;
  std::vector<pollfd> fds;
  fds.reserve(vehicles.size());
  for (const auto& v : vehicles) fds.push_back({v->link.socket.native_handle(), POLLIN, 0});

  while (!StopSignals::requested()) {
    const double now = now_s();
    if (options.duration_s > 0.0 && now >= options.duration_s) break;
    if (now >= next_heartbeat) {  // at start, then 1 Hz: tells the station where commands go
      for (auto& v : vehicles) v->link.send(gcs, ju::HeartbeatPacket{v->id, "emulated"});
      next_heartbeat += kHeartbeatPeriod_s;
    }
    if (now >= next_pose) {
      for (auto& v : vehicles) v->advance(now, options.drive);
      stream_poses(options, vehicles, mocap, gcs);
      next_pose += period;
      if (next_pose < now) next_pose = now + period;  // fell behind (suspended): do not burst
    }
    double wait_s = std::min(next_pose, next_heartbeat) - now_s();
    if (options.duration_s > 0.0) wait_s = std::min(wait_s, options.duration_s - now_s());
    const int timeout_ms = static_cast<int>(std::ceil(std::clamp(wait_s * 1000.0, 0.0, 50.0)));
    if (::poll(fds.data(), fds.size(), timeout_ms) <= 0) continue;  // timeout, or EINTR
    receive_waiting(fds, vehicles, now_s(), options.drive);
  }
  const double end = now_s();
  for (auto& v : vehicles) v->advance(end, options.drive);

  if (!options.report_path.empty()) {
    nlohmann::json report = {{"protocol", "json"},
                             {"mocap", options.mocap},
                             {"gcs", gcs_text},
                             {"duration_s", end},
                             {"vehicles", nlohmann::json::array()}};
    for (const auto& v : vehicles) report["vehicles"].push_back(v->report());
    report["mocap_send_errors"] = mocap.send_errors;
    return write_vehicle_report(options.report_path, report);
  }
  return 0;
}

}  // namespace agv
