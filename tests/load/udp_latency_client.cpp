// Pose in → command out latency over JSON UDP with a lean C++ client (goal: p99 <= 1 ms; the
// Node client tests/load/udp_latency.mjs measures the same, with its event loop in the figure).
// Plays N robots, one UDP socket each: a pose (origin "self") at RATE Hz per robot, phases
// spread evenly, heartbeats at 1 Hz, unicycle integration of the last cmd_vel (so the mission
// progresses). For every pose sent while measuring, the latency is the time until the next
// cmd_vel for that robot arrives (every earlier unanswered pose is answered by it). One thread,
// poll(2); steady_clock. The run is dispatched by the caller (tests/load/udp_latency.sh
// CLIENT=cpp) after the warm-up starts.
//
// usage: udp_latency_client --udp HOST:PORT --vehicle NAME,X,Y,THETA [--vehicle ...]
//          [--rate 50] [--warmup 2] [--seconds 20]
// Prints one JSON line: samples, p50/p90/p99/p999/max in ms, commands per robot.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/link/json/json_udp.hpp"

namespace ju = agv::json_udp;
using Clock = std::chrono::steady_clock;

namespace {

struct Robot {
  std::string name;
  agv::Pose2 pose{};
  agv::Twist cmd{};
  Clock::time_point cmd_until{};
  Clock::time_point next_pose{}, last_step{}, next_heartbeat{};
  std::uint64_t session = 0, seq = 0;
  std::deque<Clock::time_point> pending;  ///< send times of unanswered poses (measuring only)
  int fd = -1;
  long commands = 0;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "udp_latency_client: %s\n", why);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::string udp = "127.0.0.1:14560";
  double rate = 50.0, warmup_s = 2.0, seconds = 20.0;
  std::vector<Robot> robots;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(("missing value after " + a).c_str());
    const std::string v = argv[++i];
    if (a == "--udp")
      udp = v;
    else if (a == "--rate")
      rate = std::atof(v.c_str());
    else if (a == "--warmup")
      warmup_s = std::atof(v.c_str());
    else if (a == "--seconds")
      seconds = std::atof(v.c_str());
    else if (a == "--vehicle") {
      Robot r;
      char name[65] = {};
      if (std::sscanf(v.c_str(), "%64[^,],%lf,%lf,%lf", name, &r.pose.x, &r.pose.y,
                      &r.pose.theta) != 4)
        usage("--vehicle NAME,X,Y,THETA");
      r.name = name;
      robots.push_back(std::move(r));
    } else {
      usage(("unknown option " + a).c_str());
    }
  }
  if (robots.empty()) usage("no --vehicle");
  if (!(rate > 0.0 && rate <= 1000.0)) usage("--rate must be in (0, 1000]");
  std::string host;
  unsigned short port = 0;
  if (!ju::split_host_port(udp, &host, &port, false)) usage("--udp HOST:PORT");
  sockaddr_in station{};
  station.sin_family = AF_INET;
  station.sin_port = htons(port);
  if (inet_pton(AF_INET, host.c_str(), &station.sin_addr) != 1)
    usage("--udp needs an IPv4 address");

  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  const auto t0 = Clock::now();
  for (std::size_t k = 0; k < robots.size(); ++k) {
    Robot& r = robots[k];
    r.fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in any{};
    any.sin_family = AF_INET;
    any.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (r.fd < 0 || ::bind(r.fd, reinterpret_cast<sockaddr*>(&any), sizeof any) != 0)
      usage("socket/bind failed");
    r.session = ju::new_session_id();
    r.next_pose = t0 + period * static_cast<int>(k) / static_cast<int>(robots.size());
    r.last_step = t0;
    r.next_heartbeat = t0;
  }
  auto send = [&](Robot& r, const ju::Payload& p) {
    ju::Envelope e;
    e.session = r.session;
    e.seq = r.seq++;
    e.stamp = ju::stamp_now();
    const std::string d = ju::encode(e, p);
    ::sendto(r.fd, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&station),
             sizeof station);
  };

  const auto measure_from =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(warmup_s));
  const auto measure_to = measure_from + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(seconds));
  std::vector<double> lat_ms;
  std::vector<pollfd> fds;
  for (const Robot& r : robots) fds.push_back({r.fd, POLLIN, 0});
  char buf[2048];
  for (;;) {
    auto now = Clock::now();
    if (now >= measure_to) break;
    const bool measuring = now >= measure_from;
    for (Robot& r : robots) {
      if (now >= r.next_heartbeat) {
        send(r, ju::HeartbeatPacket{r.name, "ready"});
        r.next_heartbeat += std::chrono::seconds(1);
      }
      if (now >= r.next_pose) {
        const double dt = std::chrono::duration<double>(now - r.last_step).count();
        r.last_step = now;
        const agv::Twist t = now < r.cmd_until ? r.cmd : agv::Twist{};
        r.pose.x += t.v_mps * std::cos(r.pose.theta) * dt;
        r.pose.y += t.v_mps * std::sin(r.pose.theta) * dt;
        r.pose.theta += t.omega_radps * dt;
        ju::PosePacket p;
        p.bodies.push_back(ju::BodyState::from_pose(r.name, r.pose, t));
        // From before the send: on loopback sendto(2) may itself run the receive path and wake
        // the station, which can answer before the call returns.
        const auto sent_at = Clock::now();
        send(r, p);
        if (measuring) r.pending.push_back(sent_at);
        if (r.pending.size() > 100) r.pending.pop_front();
        r.next_pose += period;
        if (r.next_pose < now) r.next_pose = now + period;  // after a stall: no burst
      }
    }
    auto wake = measure_to;
    for (const Robot& r : robots) wake = std::min({wake, r.next_pose, r.next_heartbeat});
    const auto wait_ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(wake - Clock::now()).count();
    // poll's timeout is in ms: sleep at most until 1 ms before the next send, then spin.
    const int timeout = wait_ms > 1 ? static_cast<int>(wait_ms - 1) : 0;
    if (::poll(fds.data(), fds.size(), timeout) <= 0) continue;
    for (std::size_t k = 0; k < robots.size(); ++k) {
      if (!(fds[k].revents & POLLIN)) continue;
      Robot& r = robots[k];
      for (;;) {
        const ssize_t n = ::recv(r.fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n <= 0) break;
        const auto t = Clock::now();
        const ju::ParseResult pr = ju::parse(std::string_view(buf, static_cast<std::size_t>(n)));
        if (!pr.ok()) continue;
        const auto* c = std::get_if<ju::CmdVelPacket>(&pr.packet->payload);
        if (!c || c->vehicle != r.name) continue;
        r.cmd = {c->v_mps, c->omega_radps};
        r.cmd_until = t + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(c->ttl_s));
        ++r.commands;
        for (const auto& sent : r.pending)
          lat_ms.push_back(std::chrono::duration<double, std::milli>(t - sent).count());
        r.pending.clear();
      }
    }
  }
  for (Robot& r : robots) ::close(r.fd);
  std::sort(lat_ms.begin(), lat_ms.end());
  auto q = [&](double f) {
    return lat_ms.empty()
               ? 0.0
               : lat_ms[std::min(lat_ms.size() - 1,
                                 static_cast<std::size_t>(f * static_cast<double>(lat_ms.size())))];
  };
  nlohmann::json out = {
      {"client", "cpp"},          {"vehicles", robots.size()},
      {"rate_hz", rate},          {"seconds", seconds},
      {"samples", lat_ms.size()}, {"p50_ms", q(0.5)},
      {"p90_ms", q(0.9)},         {"p99_ms", q(0.99)},
      {"p999_ms", q(0.999)},      {"max_ms", lat_ms.empty() ? 0.0 : lat_ms.back()}};
  for (const Robot& r : robots) out["commands"][r.name] = r.commands;
  std::printf("%s\n", out.dump().c_str());
  return lat_ms.empty() ? 1 : 0;
}
