#pragma once
// The loopback fixture of the MavlinkSource tests: FakeVehicle (an in-test UDP socket playing the
// vehicle), SourceFixture (a Fleet and a started source) and the helpers the engagement, mission
// and emulator tests share. Test-only.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "server/link/fleet.hpp"
#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/mavlink_source.hpp"

namespace agv::mavlink_source_test {

namespace ml = mavlink;
using namespace std::chrono_literals;

/// Binds the UDP socket `fd` to 127.0.0.1 on a free port; `addr` gets the address it is bound to.
/// False if it cannot be bound.
inline bool bind_loopback(int fd, sockaddr_in& addr) {
  addr = {};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return false;
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  return true;
}

/// A vehicle's UDP socket on 127.0.0.1:0, sending to the source.
struct FakeVehicle {
  int fd = -1;
  unsigned short port = 0;
  sockaddr_in to{};
  std::uint8_t sysid;
  std::uint8_t seq = 0;
  ml::Parser parser;

  FakeVehicle(unsigned short source_port, std::uint8_t sys) : sysid(sys) {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    EXPECT_TRUE(bind_loopback(fd, a));
    port = ntohs(a.sin_port);
    to = a;
    to.sin_port = htons(source_port);
  }
  ~FakeVehicle() { ::close(fd); }
  std::string endpoint() const { return "127.0.0.1:" + std::to_string(port); }

  void send_raw(const std::vector<std::uint8_t>& b) {
    ::sendto(fd, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  }
  void send(std::initializer_list<ml::Message> msgs, int as_sysid = -1) {
    std::vector<std::uint8_t> dg;
    for (const auto& m : msgs) {
      auto f = ml::encode(m, as_sysid < 0 ? sysid : static_cast<std::uint8_t>(as_sysid), 1, seq++);
      dg.insert(dg.end(), f.begin(), f.end());
    }
    send_raw(dg);
  }
  /// A ground rover's HEARTBEAT (MAV_TYPE 10); autopilot 3 ArduPilot, 12 PX4.
  static ml::Heartbeat rover_heartbeat(std::uint8_t autopilot, std::uint32_t custom,
                                       std::uint8_t base) {
    ml::Heartbeat hb;
    hb.type = 10;
    hb.autopilot = autopilot;
    hb.custom_mode = custom;
    hb.base_mode = base;
    return hb;
  }
  void heartbeat(std::uint8_t autopilot = 3, std::uint32_t custom = 4, std::uint8_t base = 1) {
    send({rover_heartbeat(autopilot, custom, base)});
  }
  /// Raw datagrams received within `limit`.
  std::vector<std::vector<std::uint8_t>> recv_raw(std::chrono::milliseconds limit,
                                                  std::size_t max_n = 1000) {
    std::vector<std::vector<std::uint8_t>> out;
    const auto end = std::chrono::steady_clock::now() + limit;
    while (out.size() < max_n) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
      std::vector<std::uint8_t> b(2048);
      const auto n = ::recv(fd, b.data(), b.size(), 0);
      if (n <= 0) break;
      b.resize(static_cast<std::size_t>(n));
      out.push_back(std::move(b));
    }
    return out;
  }
  /// The first received frame for which `pred` holds, within `limit`.
  std::optional<ml::Frame> wait_frame(std::chrono::milliseconds limit,
                                      const std::function<bool(const ml::Frame&)>& pred) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      for (const auto& dg : recv_raw(left, 1))
        for (const auto& f : parser.parse_datagram(dg))
          if (pred(f)) return f;
    }
    return std::nullopt;
  }
  std::optional<ml::CommandLong> wait_command(std::chrono::milliseconds limit, std::uint16_t cmd) {
    auto f = wait_frame(limit, [&](const ml::Frame& fr) {
      const auto* c = std::get_if<ml::CommandLong>(&fr.message);
      return c && c->command == cmd;
    });
    if (!f) return std::nullopt;
    return std::get<ml::CommandLong>(f->message);
  }
  std::optional<ml::SetPositionTargetLocalNed> wait_setpoint(std::chrono::milliseconds limit) {
    auto f = wait_frame(limit, [](const ml::Frame& fr) {
      return std::holds_alternative<ml::SetPositionTargetLocalNed>(fr.message);
    });
    if (!f) return std::nullopt;
    return std::get<ml::SetPositionTargetLocalNed>(f->message);
  }
  void ack(std::uint16_t cmd, std::uint8_t result) {
    ml::CommandAck a;
    a.command = cmd;
    a.result = result;
    send({a});
  }
  /// HEARTBEAT and GPS_GLOBAL_ORIGIN in one datagram: once the heartbeat shows in the detail, the
  /// source knows the vehicle's EKF origin too.
  void heartbeat_with_origin(const ml::GeoOrigin& o, std::uint8_t autopilot = 3,
                             std::uint32_t custom = 4, std::uint8_t base = 1) {
    send({rover_heartbeat(autopilot, custom, base),
          ml::GpsGlobalOrigin{o.lat_e7, o.lon_e7, o.alt_mm, 0}});
  }
};

/// The EKF origin our fake vehicles report (Zurich, 488 m).
inline constexpr ml::GeoOrigin kOrigin{473977419, 85455938, 488000};

inline ExternalVehicle mav(const std::string& id, int sys, Autopilot ap = Autopilot::ardupilot) {
  ExternalVehicle v;
  v.spec.id = id;
  v.spec.source = VehicleSource::mavlink;
  v.link.system_id = sys;
  v.link.autopilot = ap;
  return v;
}

template <class F>
bool eventually(F&& cond, std::chrono::milliseconds limit = 2000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return cond();
}

/// Source options with COMMAND_LONG retransmitted every `timeout_s` while unacknowledged, up to
/// `retries` times: short, for the tests of retries and failures.
inline MavlinkSourceOptions command_timing(double timeout_s,
                                           int retries = MavlinkSourceOptions{}.command_retries) {
  MavlinkSourceOptions o;
  o.command_timeout_s = timeout_s;
  o.command_retries = retries;
  return o;
}

struct SourceFixture : ::testing::Test {
  Fleet fleet;
  std::unique_ptr<MavlinkSource> source;
  void start(MavlinkSourceOptions o = {}) {
    o.bind = "127.0.0.1:0";
    std::string err;
    source = MavlinkSource::start(o, fleet, &err);
    ASSERT_TRUE(source) << err;
    ASSERT_NE(source->port(), 0);
  }
  void TearDown() override {
    if (source) source->stop();
  }
};

inline std::string detail_of(Fleet& fleet, const std::string& id) {
  for (const auto& s : fleet.vehicles())
    if (s.id == id) return s.detail;
  return {};
}

/// Whether the source has heard vehicle `id` within 2 s: its detail shows a HEARTBEAT.
inline bool heard(Fleet& fleet, const std::string& id) {
  return eventually([&] { return !detail_of(fleet, id).empty(); });
}

/// Whether the detail of vehicle `id` contains `text`; a failure shows the detail.
inline ::testing::AssertionResult detail_has(Fleet& fleet, const std::string& id,
                                             const std::string& text) {
  const std::string detail = detail_of(fleet, id);
  if (detail.find(text) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "the detail of " << id << " is \"" << detail << "\", without \"" << text << "\"";
}

/// detail_has within `limit`.
inline ::testing::AssertionResult detail_comes_to_have(Fleet& fleet, const std::string& id,
                                                       const std::string& text,
                                                       std::chrono::milliseconds limit = 2000ms) {
  eventually([&] { return detail_of(fleet, id).find(text) != std::string::npos; }, limit);
  return detail_has(fleet, id, text);
}

inline MissionSpec route_mission_for(const std::string& leader) {
  MissionSpec m;
  m.leader = leader;
  m.followers = {"agv2"};
  m.waypoints = {{3.0, 4.0}, {6.0, 4.0}};  // ENU
  m.speed_mps = 0.6;
  m.mode = RunMode::relay;
  return m;
}
inline MissionSpec route_mission() { return route_mission_for("agv1"); }

template <class T>
std::optional<T> wait_msg(FakeVehicle& v, std::chrono::milliseconds limit) {
  auto f = v.wait_frame(limit,
                        [](const ml::Frame& fr) { return std::holds_alternative<T>(fr.message); });
  if (!f) return std::nullopt;
  return std::get<T>(f->message);
}

inline void request(FakeVehicle& v, std::uint16_t seq, bool legacy = false) {
  if (legacy)
    v.send({ml::MissionRequest{seq, 255, 190, 0}});
  else
    v.send({ml::MissionRequestInt{seq, 255, 190, 0}});
}

inline void mission_ack(FakeVehicle& v, std::uint8_t type) {
  v.send({ml::MissionAck{255, 190, type, 0, 0}});
}

/// The vehicle's side of a whole upload of route_mission() to ArduPilot (4 items): COUNT heard,
/// every item requested and received, then MISSION_ACK accepted.
inline void accept_route_upload(FakeVehicle& v) {
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  for (std::uint16_t seq = 0; seq < 4; ++seq) {
    request(v, seq);
    ASSERT_TRUE(wait_msg<ml::MissionItemInt>(v, 2000ms)) << seq;
  }
  mission_ack(v, 0);
}

/// agv1, already heard, engaged: GUIDED (or PX4 OFFBOARD), then armed, each acknowledged.
inline void engage_heard_agv1(Fleet& fleet, FakeVehicle& v) {
  fleet.engage("agv1");
  ASSERT_TRUE(v.wait_command(2000ms, 176));
  v.ack(176, 0);
  ASSERT_TRUE(v.wait_command(2000ms, 400));
  v.ack(400, 0);
  ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::engaged; }));
}

/// agv1 heard (HEARTBEAT with its EKF origin) and engaged.
inline void hear_and_engage_agv1(Fleet& fleet, FakeVehicle& v) {
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(heard(fleet, "agv1"));
  engage_heard_agv1(fleet, v);
}

/// route_mission() sent to agv1 once the source has heard it.
inline void send_route_once_heard(Fleet& fleet) {
  ASSERT_TRUE(heard(fleet, "agv1"));
  fleet.send_mission("agv1", route_mission());
}

/// agv1's plain HEARTBEAT (no EKF origin) heard, then route_mission() sent to it.
inline void hear_agv1_then_send_route(Fleet& fleet, FakeVehicle& v) {
  v.heartbeat();
  send_route_once_heard(fleet);
}

/// Every frame of the first datagram (within `limit`) that holds a frame of type T.
template <class T>
std::vector<ml::Frame> datagram_with(FakeVehicle& v, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        end - std::chrono::steady_clock::now());
    for (const auto& dg : v.recv_raw(left, 1)) {
      auto frames = v.parser.parse_datagram(dg);
      for (const auto& f : frames)
        if (std::holds_alternative<T>(f.message)) return frames;
    }
  }
  return {};
}

/// The next COMMAND_LONG MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN) the vehicle receives.
inline std::optional<ml::CommandLong> wait_origin_request(FakeVehicle& v,
                                                          std::chrono::milliseconds limit) {
  auto c = v.wait_command(limit, 512);
  if (c) {
    EXPECT_EQ(c->param[0], 49.0F);
  }
  return c;
}

}  // namespace agv::mavlink_source_test
