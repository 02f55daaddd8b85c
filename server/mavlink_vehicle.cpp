// `agv-station vehicle --protocol mavlink`: one emulated rover speaking MAVLink 2 to the station,
// with an ArduPilot-like (GUIDED) or PX4-like (OFFBOARD) command interface and the simulator's
// kinematics (control/kinematics). Rules followed: ../shared/protocols/MAVLINK.md §2; behaviour:
// docs/mavlink.md "Emulator". Plain POSIX UDP: one socket, poll() with the stream period.
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "control/kinematics.hpp"
#include "server/mavlink.hpp"
#include "server/vehicle_command.hpp"

namespace agv {

namespace ml = mavlink;

namespace {

volatile std::sig_atomic_t g_mav_stop = 0;
void on_mav_stop_signal(int) { g_mav_stop = 1; }

constexpr std::uint8_t kTypeGroundRover = 10;
constexpr std::uint8_t kAutopilotArdupilot = 3;
constexpr std::uint8_t kAutopilotPx4 = 12;
constexpr std::uint8_t kFlagCustom = 1, kFlagGuided = 8, kFlagArmed = 128;
constexpr std::uint16_t kCmdDoSetMode = 176, kCmdArmDisarm = 400;
constexpr std::uint8_t kAccepted = 0, kTemporarilyRejected = 1, kDenied = 2, kUnsupported = 3;
constexpr std::uint32_t kRoverHold = 4, kRoverGuided = 15;
constexpr std::uint32_t kPx4Offboard = 6u << 16;             // main mode 6 (§1.7)
constexpr std::uint32_t kPx4Hold = (4u << 16) | (3u << 24);  // AUTO.LOITER, PX4's rover "Hold"
constexpr double kArduSetpointTimeout_s = 3.0;  // "the vehicle will stop after 3 seconds" (§2)
constexpr double kPx4StreamGap_s = 0.5;         // proof of life must be > 2 Hz (§2.3)
constexpr double kPx4StreamBeforeOffboard_s = 1.0;  // offboard only after > 1 s of stream (§2.3)
constexpr double kPx4LossTimeout_s = 1.0;       // COM_OF_LOSS_T default
constexpr double kHeadingLookahead_s = 0.5;     // LOCAL_NED velocity: turn to its direction

int system_id_of(const VehicleOptions& o) {
  if (o.system_id != 0) return o.system_id;
  const std::string& id = o.ids.front();
  std::size_t i = id.size();
  while (i > 0 && std::isdigit(static_cast<unsigned char>(id[i - 1]))) --i;
  if (i == id.size() || id.size() - i > 3) return 0;
  return std::stoi(id.substr(i));
}

std::string mode_name(bool px4, std::uint32_t custom) {
  if (px4) return custom == kPx4Offboard ? "OFFBOARD" : custom == kPx4Hold ? "HOLD" : "PX4:" + std::to_string(custom);
  return custom == kRoverGuided ? "GUIDED" : custom == kRoverHold ? "HOLD" : "MODE" + std::to_string(custom);
}

struct Rover {
  bool px4 = false;
  std::uint8_t sysid = 1;
  DriveParams drive;
  Pose2 pose;
  Twist applied;       // after saturation, what the kinematics integrate
  Twist target;        // from the last setpoint
  std::uint32_t mode = kRoverHold;
  bool armed = false;
  double last_sp_s = -1e9;
  double stream_start_s = -1e9;  // PX4: start of the current unbroken setpoint stream
  // report
  std::uint64_t setpoints = 0;
  std::map<std::string, std::uint64_t> command_longs;  // by MAV_CMD number
  std::uint64_t gcs_heartbeats = 0;
  std::map<std::string, std::uint64_t> states;  // relay: LOCAL_POSITION_NED by sender sysid
  nlohmann::json history = nlohmann::json::array();

  void record(double t) {
    history.push_back({{"t_s", t}, {"mode", mode_name(px4, mode)}, {"armed", armed}});
  }
  bool moving_allowed(double t) const {
    if (!armed) return false;
    if (px4) return mode == kPx4Offboard && t - last_sp_s < kPx4LossTimeout_s;
    return mode == kRoverGuided && t - last_sp_s < kArduSetpointTimeout_s;
  }

  /// (v, ω) an autopilot would follow for this setpoint (ENU/FLU, ω CCW).
  Twist interpret(const ml::SetPositionTargetLocalNed& sp) const {
    const bool use_v = !(sp.type_mask & 8);
    const bool use_rate = !(sp.type_mask & 2048);
    if (sp.coordinate_frame == ml::frame::kBodyNed || sp.coordinate_frame == ml::frame::kBodyOffsetNed) {
      // PX4 differential rovers ignore yaw / yaw_rate (§2.3); ArduPilot honours yaw_rate.
      return {use_v ? sp.vx : 0.0, (use_rate && !px4) ? ml::yaw_rate_ned_to_enu(sp.yaw_rate) : 0.0};
    }
    if (!use_v) return {};
    const auto enu = ml::ned_to_enu({sp.vx, sp.vy, sp.vz});  // LOCAL_NED world velocity
    const double speed = std::hypot(enu.x, enu.y);
    if (speed < 1e-6) return {};
    const double err = std::remainder(std::atan2(enu.y, enu.x) - pose.theta, 2.0 * M_PI);
    return {speed * std::max(0.0, std::cos(err)), err / kHeadingLookahead_s};
  }
};

}  // namespace

int run_mavlink_vehicle(const VehicleOptions& options) {
  const int sysid = system_id_of(options);
  if (sysid < 1 || sysid > 255) {
    std::cerr << "agv-station vehicle: MAVLink system id must be 1..255 (--system-id, or digits "
                 "ending --id)\n";
    return 2;
  }
  const std::string gcs = options.gcs.empty() ? "127.0.0.1:14550" : options.gcs;
  const auto colon = gcs.rfind(':');
  if (colon == std::string::npos) {
    std::cerr << "agv-station vehicle: --gcs must be HOST:PORT\n";
    return 2;
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  if (::getaddrinfo(gcs.substr(0, colon).c_str(), gcs.substr(colon + 1).c_str(), &hints, &res) != 0 || !res) {
    std::cerr << "agv-station vehicle: cannot resolve --gcs " << gcs << "\n";
    return 2;
  }
  const int fd = ::socket(res->ai_family, SOCK_DGRAM, 0);
  // connect(): the station's replies come from the port we send to, and only from there.
  if (fd < 0 || ::connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
    std::cerr << "agv-station vehicle: cannot open a UDP socket to " << gcs << "\n";
    ::freeaddrinfo(res);
    if (fd >= 0) ::close(fd);
    return 2;
  }
  ::freeaddrinfo(res);

  Rover r;
  r.px4 = options.autopilot == Autopilot::px4;
  r.sysid = static_cast<std::uint8_t>(sysid);
  r.drive = options.drive;
  if (!options.poses.empty()) r.pose = options.poses.front();
  r.mode = r.px4 ? kPx4Hold : kRoverHold;
  r.record(0.0);

  g_mav_stop = 0;
  auto old_int = std::signal(SIGINT, on_mav_stop_signal);
  auto old_term = std::signal(SIGTERM, on_mav_stop_signal);

  const auto t0 = std::chrono::steady_clock::now();
  auto now_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  std::uint8_t seq = 0;
  std::uint64_t send_errors = 0;
  auto send = [&](std::initializer_list<ml::Message> msgs) {
    std::vector<std::uint8_t> dg;
    for (const auto& m : msgs) {
      auto f = ml::encode(m, r.sysid, 1, seq++);
      dg.insert(dg.end(), f.begin(), f.end());
    }
    if (::send(fd, dg.data(), dg.size(), 0) < 0) ++send_errors;  // e.g. ECONNREFUSED: station not up yet
  };
  auto ack = [&](std::uint16_t cmd, std::uint8_t result, std::uint8_t to_sys, std::uint8_t to_comp) {
    ml::CommandAck a;
    a.command = cmd;
    a.result = result;
    a.target_system = to_sys;
    a.target_component = to_comp;
    send({a});
  };

  ml::Parser parser;
  std::array<std::uint8_t, 2048> buf{};
  const double period = 1.0 / options.rate_hz;
  double next_pose = 0.0, next_hb = 0.0, last_step = 0.0;
  std::uint64_t malformed = 0;
  while (!g_mav_stop) {
    double t = now_s();
    if (options.duration_s > 0 && t >= options.duration_s) break;
    const double wait = std::min(next_pose, next_hb) - t;
    pollfd pfd{fd, POLLIN, 0};
    if (wait > 0 && ::poll(&pfd, 1, static_cast<int>(std::ceil(wait * 1000.0))) > 0) {
      while (true) {
        const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_DONTWAIT);
        if (n <= 0) break;
        t = now_s();
        const auto before = parser.stats().frames_ok;
        parser.parse_datagram(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)),
                              [&](const ml::Frame& f) {
          if (const auto* hb = std::get_if<ml::Heartbeat>(&f.message)) {
            if (hb->type == 6) ++r.gcs_heartbeats;
          } else if (const auto* sp = std::get_if<ml::SetPositionTargetLocalNed>(&f.message)) {
            if (sp->target_system != 0 && sp->target_system != r.sysid) return;
            ++r.setpoints;
            if (t - r.last_sp_s > kPx4StreamGap_s) r.stream_start_s = t;
            r.last_sp_s = t;
            r.target = r.interpret(*sp);
          } else if (const auto* c = std::get_if<ml::CommandLong>(&f.message)) {
            if (c->target_system != 0 && c->target_system != r.sysid) return;
            ++r.command_longs[std::to_string(c->command)];
            const auto from_sys = f.header.sysid, from_comp = f.header.compid;
            if (c->command == kCmdDoSetMode) {
              const auto want = static_cast<std::uint32_t>(c->param[1]);
              std::uint8_t result = kDenied;
              if (!(static_cast<int>(c->param[0]) & kFlagCustom)) {
                result = kDenied;
              } else if (r.px4) {
                if (want == 6) {
                  // OFFBOARD only while setpoints stream, and after more than 1 s of them (§2.3).
                  const bool live = t - r.last_sp_s < kPx4StreamGap_s &&
                                    t - r.stream_start_s > kPx4StreamBeforeOffboard_s;
                  result = live ? kAccepted : kTemporarilyRejected;
                  if (live) r.mode = kPx4Offboard;
                } else if (want == 4) {
                  r.mode = kPx4Hold;
                  result = kAccepted;
                }
              } else if (want == kRoverGuided || want == kRoverHold || want == 0) {
                r.mode = want;
                result = kAccepted;
              }
              if (result == kAccepted) r.record(t);
              ack(c->command, result, from_sys, from_comp);
            } else if (c->command == kCmdArmDisarm) {
              r.armed = c->param[0] > 0.5F;
              r.record(t);
              ack(c->command, kAccepted, from_sys, from_comp);
            } else {
              ack(c->command, kUnsupported, from_sys, from_comp);
            }
          } else if (std::get_if<ml::LocalPositionNed>(&f.message)) {
            if (f.header.sysid != r.sysid) ++r.states[std::to_string(f.header.sysid)];  // relay
          }
        });
        if (parser.stats().frames_ok == before) ++malformed;
      }
    }
    t = now_s();
    // PX4 leaves OFFBOARD when the stream stops (COM_OF_LOSS_T failsafe → Hold).
    if (r.px4 && r.mode == kPx4Offboard && t - r.last_sp_s >= kPx4LossTimeout_s) {
      r.mode = kPx4Hold;
      r.record(t);
    }
    r.applied = r.moving_allowed(t) ? saturate(r.target, r.drive) : Twist{};
    r.pose = integrate(r.pose, r.applied, t - last_step);  // eq. (2), exact arc
    last_step = t;
    if (t >= next_hb) {
      next_hb = t + 1.0;
      ml::Heartbeat hb;
      hb.custom_mode = r.mode;
      hb.type = kTypeGroundRover;
      hb.autopilot = r.px4 ? kAutopilotPx4 : kAutopilotArdupilot;
      hb.base_mode = static_cast<std::uint8_t>(kFlagCustom | (r.armed ? kFlagArmed : 0) |
                                               (r.mode == kRoverGuided && !r.px4 ? kFlagGuided : 0));
      hb.system_status = r.armed ? 4 : 3;  // ACTIVE / STANDBY
      send({hb});
    }
    if (t >= next_pose) {
      next_pose += period;
      if (next_pose < t) next_pose = t + period;  // fell behind (loaded machine): do not burst
      const auto tms = static_cast<std::uint32_t>(t * 1000.0);
      const auto ned = ml::enu_to_ned({r.pose.x, r.pose.y, 0.0});
      const auto vel = ml::enu_to_ned({r.applied.v_mps * std::cos(r.pose.theta),
                                       r.applied.v_mps * std::sin(r.pose.theta), 0.0});
      ml::LocalPositionNed lp;
      lp.time_boot_ms = tms;
      lp.x = static_cast<float>(ned.x);
      lp.y = static_cast<float>(ned.y);
      lp.vx = static_cast<float>(vel.x);
      lp.vy = static_cast<float>(vel.y);
      ml::Attitude att;
      att.time_boot_ms = tms;
      att.yaw = static_cast<float>(ml::yaw_enu_to_ned(r.pose.theta));
      att.yawspeed = static_cast<float>(ml::yaw_rate_enu_to_ned(r.applied.omega_radps));
      send({att, lp});  // ATTITUDE first: the station pairs a position with the latest attitude
    }
  }
  ::close(fd);
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);

  if (!options.report_path.empty()) {
    nlohmann::json v = {
        {"id", options.ids.front()},
        {"system_id", sysid},
        {"autopilot", to_string(options.autopilot)},
        {"final_pose", {{"x", r.pose.x}, {"y", r.pose.y}, {"theta", r.pose.theta}}},
        {"commands_received", r.setpoints},
        {"command_long_received", r.command_longs},
        {"gcs_heartbeats", r.gcs_heartbeats},
        {"states_received", r.states},
        {"mode_history", r.history},
        {"final_mode", mode_name(r.px4, r.mode)},
        {"armed", r.armed},
        {"malformed", malformed},
        {"send_errors", send_errors}};
    nlohmann::json report = {{"protocol", "mavlink"}, {"gcs", gcs}, {"duration_s", now_s()},
                             {"vehicles", nlohmann::json::array({v})}};
    std::ofstream out(options.report_path);
    out << report.dump(2) << "\n";
    if (!out) {
      std::cerr << "agv-station vehicle: cannot write " << options.report_path << "\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace agv
