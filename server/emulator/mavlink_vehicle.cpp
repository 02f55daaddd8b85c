// `agv-station vehicle --protocol mavlink`: one emulated rover speaking MAVLink 2 to the station,
// with an ArduPilot-like (GUIDED) or PX4-like (OFFBOARD) command interface and the simulator's
// kinematics (control/kinematics). What it accepts, refuses and sends: docs/mavlink.md, "Rover
// emulator". Plain POSIX UDP: one socket, poll() with the stream period.
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "control/kinematics.hpp"
#include "server/link/mavlink/mavlink.hpp"
#include "server/core/clock.hpp"
#include "server/emulator/vehicle_command.hpp"

namespace agv {

namespace ml = mavlink;

namespace {

constexpr std::uint8_t kTypeGroundRover = 10;
constexpr std::uint8_t kAutopilotArdupilot = 3;
constexpr std::uint8_t kAutopilotPx4 = 12;
constexpr std::uint8_t kFlagCustom = 1, kFlagGuided = 8, kFlagArmed = 128;
constexpr std::uint16_t kCmdDoSetMode = 176, kCmdArmDisarm = 400, kCmdRequestMessage = 512;
constexpr std::uint8_t kAccepted = 0, kTemporarilyRejected = 1, kDenied = 2, kUnsupported = 3, kFailed = 4;
constexpr std::uint32_t kRoverHold = 4, kRoverAuto = 10, kRoverGuided = 15;
// PX4 custom_mode: main mode in bits 16..23, sub mode in bits 24..31.
constexpr std::uint32_t kPx4Offboard = 6u << 16;             // main mode 6
constexpr std::uint32_t kPx4Hold = (4u << 16) | (3u << 24);  // AUTO.LOITER, PX4's rover "Hold"
constexpr std::uint32_t kPx4Mission = (4u << 16) | (4u << 24);  // AUTO.MISSION
// Mission upload (vehicle side): bounded, with the vehicle's retries.
constexpr std::size_t kMaxMissionItems = 1000;  // more: MAV_MISSION_NO_SPACE
constexpr double kMissionRequestTimeout_s = 0.5;  // re-request an item not received after this
constexpr int kMissionRequestRetries = 5;         // then the transfer is cancelled
// AUTO driving: a plain pure pursuit (emulator behaviour, not the paper's method).
constexpr double kPursuitLookahead_m = 0.8;
constexpr double kWaypointRadius_m = 0.3;   // a waypoint closer than this is reached
constexpr double kSlowdownRadius_m = 1.0;   // the speed falls linearly to the last waypoint
constexpr double kTurnInPlace_radps = 1.5;  // a carrot behind the vehicle: turn on the spot
// ArduPilot Rover in GUIDED: "the vehicle will stop after 3 seconds if no command is received".
constexpr double kArduSetpointTimeout_s = 3.0;
// PX4 offboard: the setpoint stream is the proof of life and must run at more than 2 Hz, so a gap
// over 0.5 s breaks it; OFFBOARD is accepted only after more than 1 s of unbroken stream.
constexpr double kPx4StreamGap_s = 0.5;
constexpr double kPx4StreamBeforeOffboard_s = 1.0;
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
  if (px4)
    return custom == kPx4Offboard ? "OFFBOARD" : custom == kPx4Hold ? "HOLD" : custom == kPx4Mission ? "AUTO.MISSION"
                                                                                 : "PX4:" + std::to_string(custom);
  return custom == kRoverGuided ? "GUIDED" : custom == kRoverHold ? "HOLD" : custom == kRoverAuto ? "AUTO"
                                                                          : "MODE" + std::to_string(custom);
}

/// One mission item as the report shows it.
nlohmann::json item_json(const ml::MissionItemInt& it) {
  return {{"seq", it.seq}, {"command", it.command}, {"frame", it.frame}, {"x", it.x}, {"y", it.y}, {"z", it.z},
          {"param1", it.param1}, {"param2", it.param2}, {"param3", it.param3}, {"param4", it.param4},
          {"autocontinue", it.autocontinue}};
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
  // mission upload (vehicle side)
  struct Transfer {
    bool active = false;
    std::uint16_t count = 0;
    std::uint16_t next = 0;  // seq requested
    std::vector<ml::MissionItemInt> items;
    int requests = 0;        // sends of the current request
    double next_request_s = 0;
    std::uint8_t gcs_sys = 0, gcs_comp = 0;
  } transfer;
  std::vector<ml::MissionItemInt> mission;  // the last accepted upload
  // EKF origin: where local NED (0, 0, 0) is; global mission items are placed from it
  std::optional<ml::GeoOrigin> origin;
  std::uint64_t origin_sets_taken = 0;     // SET_GPS_GLOBAL_ORIGIN taken (we had none)
  std::uint64_t origin_sets_ignored = 0;   // SET_GPS_GLOBAL_ORIGIN while we had one: kept ours
  std::uint64_t origin_requests = 0;       // MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN) received
  std::uint64_t missions_received = 0;
  std::map<std::string, std::uint64_t> mission_nacks;  // by MAV_MISSION_RESULT name, sent by us
  std::uint64_t mission_requests = 0;                  // MISSION_REQUEST_INT sent
  // AUTO: the route of the mission, driven with a pure pursuit
  std::vector<std::pair<std::uint16_t, Pose2>> route;  // (seq, ENU point) of its NAV_WAYPOINTs
  double mission_speed = 0.5;
  std::size_t leg = 0;     // index in route of the waypoint driven to
  Pose2 leg_start;         // where the current leg began
  bool mission_complete = false;
  std::vector<std::uint16_t> reached;

  bool in_auto() const { return px4 ? mode == kPx4Mission : mode == kRoverAuto; }
  /// A global NAV_WAYPOINT in our local frame (ENU), from the EKF origin; nullopt without one.
  std::optional<ml::Vec3> item_enu(const ml::MissionItemInt& it) const {
    if (!origin) return std::nullopt;
    return ml::global_item_enu(it, *origin);
  }
  void start_route() {
    route.clear();
    mission_speed = 0.5;
    // ArduPilot keeps item 0 for home and never executes it; PX4 runs every item.
    for (std::size_t i = px4 ? 0 : 1; i < mission.size(); ++i) {
      const auto& it = mission[i];
      if (it.command == ml::cmd::kDoChangeSpeed && it.param2 > 0) mission_speed = it.param2;
      if (auto enu = item_enu(it)) route.push_back({it.seq, Pose2{enu->x, enu->y, 0.0}});
    }
    leg = 0;
    leg_start = pose;
    mission_complete = route.empty();
    reached.clear();
  }
  /// Pure pursuit along the legs; returns the twist and advances legs (seq of a reached waypoint).
  Twist pursue(std::vector<std::uint16_t>& just_reached) {
    while (leg < route.size() && std::hypot(route[leg].second.x - pose.x, route[leg].second.y - pose.y) < kWaypointRadius_m) {
      just_reached.push_back(route[leg].first);
      reached.push_back(route[leg].first);
      leg_start = route[leg].second;
      ++leg;
    }
    if (leg >= route.size()) {
      mission_complete = true;
      return {};
    }
    const Pose2& goal = route[leg].second;
    const double sx = goal.x - leg_start.x, sy = goal.y - leg_start.y;
    const double seg = std::hypot(sx, sy);
    double cx = goal.x, cy = goal.y;  // the carrot: lookahead ahead of the projection on the leg
    if (seg > 1e-9) {
      const double ux = sx / seg, uy = sy / seg;
      const double along = std::clamp((pose.x - leg_start.x) * ux + (pose.y - leg_start.y) * uy, 0.0, seg);
      const double ahead = std::min(seg, along + kPursuitLookahead_m);
      cx = leg_start.x + ux * ahead;
      cy = leg_start.y + uy * ahead;
    }
    const double dx = cx - pose.x, dy = cy - pose.y;
    const double ld = std::max(std::hypot(dx, dy), 1e-6);
    const double alpha = std::remainder(std::atan2(dy, dx) - pose.theta, 2.0 * M_PI);
    if (std::abs(alpha) > M_PI / 2) return {0.0, alpha > 0 ? kTurnInPlace_radps : -kTurnInPlace_radps};
    double v = mission_speed;
    if (leg + 1 == route.size())
      v *= std::min(1.0, std::hypot(goal.x - pose.x, goal.y - pose.y) / kSlowdownRadius_m);
    return {v, v * 2.0 * std::sin(alpha) / ld};  // κ = 2 sin α / L_d
  }

  void record(double t) {
    history.push_back({{"t_s", t}, {"mode", mode_name(px4, mode)}, {"armed", armed}});
  }
  bool moving_allowed(double t) const {
    if (!armed) return false;
    if (in_auto()) return !mission_complete;
    if (px4) return mode == kPx4Offboard && t - last_sp_s < kPx4LossTimeout_s;
    return mode == kRoverGuided && t - last_sp_s < kArduSetpointTimeout_s;
  }

  /// (v, ω) an autopilot would follow for this setpoint (ENU/FLU, ω CCW).
  Twist interpret(const ml::SetPositionTargetLocalNed& sp) const {
    const bool use_v = !(sp.type_mask & 8);
    const bool use_rate = !(sp.type_mask & 2048);
    if (sp.coordinate_frame == ml::frame::kBodyNed || sp.coordinate_frame == ml::frame::kBodyOffsetNed) {
      // PX4 differential rovers ignore yaw / yaw_rate in offboard setpoints; ArduPilot honours yaw_rate.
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

/// The last accepted mission: its items and the ENU points of its waypoints; null if none.
nlohmann::json mission_report(const Rover& r) {
  if (r.mission.empty() && r.missions_received == 0) return nullptr;
  nlohmann::json items = nlohmann::json::array(), wps = nlohmann::json::array();
  double speed = 0.0;
  for (std::size_t i = 0; i < r.mission.size(); ++i) {
    const auto& it = r.mission[i];
    items.push_back(item_json(it));
    if (it.command == ml::cmd::kDoChangeSpeed) speed = it.param2;
    if (i == 0 && !r.px4) continue;  // ArduPilot: item 0 is home, not a waypoint
    if (auto enu = r.item_enu(it)) wps.push_back({{"x", enu->x}, {"y", enu->y}});
  }
  return {{"items", items}, {"waypoints", wps}, {"speed_mps", speed}, {"reached", r.reached},
          {"complete", r.mission_complete && !r.route.empty()}};
}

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
  if (options.origin)
    r.origin = ml::GeoOrigin{static_cast<std::int32_t>(std::lround(options.origin->lat_deg * 1e7)),
                             static_cast<std::int32_t>(std::lround(options.origin->lon_deg * 1e7)),
                             static_cast<std::int32_t>(std::lround(options.origin->alt_m * 1e3))};
  r.record(0.0);

  const StopSignals signals;  // SIGINT / SIGTERM end the loop below

  const auto t0 = std::chrono::steady_clock::now();
  auto now_s = [&] { return seconds_since(t0); };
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

  auto mission_ack = [&](std::uint8_t result, std::uint8_t to_sys, std::uint8_t to_comp) {
    ml::MissionAck a;
    a.target_system = to_sys;
    a.target_component = to_comp;
    a.type = result;
    if (result != ml::mission_result::kAccepted) ++r.mission_nacks[ml::mission_result_name(result)];
    send({a});
  };
  auto request_item = [&](double t) {  // (re)requests transfer.next
    auto& tr = r.transfer;
    ml::MissionRequestInt q;
    q.seq = tr.next;
    q.target_system = tr.gcs_sys;
    q.target_component = tr.gcs_comp;
    ++tr.requests;
    ++r.mission_requests;
    tr.next_request_s = t + kMissionRequestTimeout_s;
    send({q});
  };

  auto send_origin = [&] {  // GPS_GLOBAL_ORIGIN, if we have one
    if (!r.origin) return;
    send({ml::GpsGlobalOrigin{r.origin->lat_e7, r.origin->lon_e7, r.origin->alt_mm, 0}});
  };
  send_origin();  // once at start, as ArduPilot does when its EKF origin is set (may be lost: on request)

  ml::Parser parser;
  std::array<std::uint8_t, 2048> buf{};
  const double period = 1.0 / options.rate_hz;
  double next_pose = 0.0, next_hb = 0.0, last_step = 0.0;
  std::uint64_t malformed = 0;
  while (!StopSignals::requested()) {
    double t = now_s();
    if (options.duration_s > 0 && t >= options.duration_s) break;
    double wait = std::min(next_pose, next_hb) - t;
    if (r.transfer.active) wait = std::min(wait, r.transfer.next_request_s - t);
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
                  // OFFBOARD only while setpoints stream, and after more than 1 s of them.
                  const bool live = t - r.last_sp_s < kPx4StreamGap_s &&
                                    t - r.stream_start_s > kPx4StreamBeforeOffboard_s;
                  result = live ? kAccepted : kTemporarilyRejected;
                  if (live) r.mode = kPx4Offboard;
                } else if (want == 4 && static_cast<std::uint32_t>(c->param[2]) == 4) {
                  // AUTO.MISSION: refused without a mission (as PX4's mission checks would).
                  result = r.mission.empty() ? kDenied : kAccepted;
                  if (result == kAccepted) {
                    r.mode = kPx4Mission;
                    r.start_route();
                  }
                } else if (want == 4) {
                  r.mode = kPx4Hold;
                  result = kAccepted;
                }
              } else if (want == kRoverAuto) {
                result = r.mission.empty() ? kDenied : kAccepted;  // Rover: no AUTO without a mission
                if (result == kAccepted) {
                  r.mode = kRoverAuto;
                  r.start_route();
                }
              } else if (want == kRoverGuided || want == kRoverHold || want == 0) {
                r.mode = want;
                result = kAccepted;
              }
              if (result == kAccepted) r.record(t);
              if (result == kAccepted && !r.in_auto()) r.target = {};  // no pursuit twist left over
              ack(c->command, result, from_sys, from_comp);
            } else if (c->command == kCmdRequestMessage) {
              // Only GPS_GLOBAL_ORIGIN is served; without an origin there is nothing to send.
              if (static_cast<std::uint32_t>(c->param[0]) != ml::msgid::kGpsGlobalOrigin) {
                ack(c->command, kUnsupported, from_sys, from_comp);
              } else {
                ++r.origin_requests;
                ack(c->command, r.origin ? kAccepted : kFailed, from_sys, from_comp);
                send_origin();
              }
            } else if (c->command == kCmdArmDisarm) {
              r.armed = c->param[0] > 0.5F;
              r.record(t);
              ack(c->command, kAccepted, from_sys, from_comp);
            } else {
              ack(c->command, kUnsupported, from_sys, from_comp);
            }
          } else if (const auto* so = std::get_if<ml::SetGpsGlobalOrigin>(&f.message)) {
            if (so->target_system != 0 && so->target_system != r.sysid) return;
            // ArduPilot's EKF takes an origin only while it has none; the vehicle answers with the
            // origin in use either way (common.xml: GPS_GLOBAL_ORIGIN "irrespective of whether the
            // origin is changed").
            const ml::GeoOrigin o{so->latitude, so->longitude, so->altitude};
            if (!r.origin && ml::valid_origin(o)) {
              r.origin = o;
              ++r.origin_sets_taken;
            } else {
              ++r.origin_sets_ignored;
            }
            send_origin();
          } else if (std::get_if<ml::LocalPositionNed>(&f.message)) {
            if (f.header.sysid != r.sysid) ++r.states[std::to_string(f.header.sysid)];  // relay
          } else if (const auto* mc = std::get_if<ml::MissionCount>(&f.message)) {
            if (mc->target_system != r.sysid || mc->mission_type != 0) return;
            auto& tr = r.transfer;
            tr = {};
            tr.gcs_sys = f.header.sysid;
            tr.gcs_comp = f.header.compid;
            if (mc->count > kMaxMissionItems) {
              mission_ack(ml::mission_result::kNoSpace, tr.gcs_sys, tr.gcs_comp);
            } else if (mc->count == 0) {  // an empty upload clears the mission
              r.mission.clear();
              ++r.missions_received;
              mission_ack(ml::mission_result::kAccepted, tr.gcs_sys, tr.gcs_comp);
            } else {
              tr.active = true;
              tr.count = mc->count;
              request_item(t);
            }
          } else if (const auto* it = std::get_if<ml::MissionItemInt>(&f.message)) {
            auto& tr = r.transfer;
            if (it->target_system != r.sysid || it->mission_type != 0 || !tr.active) return;
            if (it->seq != tr.next) {
              // Out of order (a late duplicate or a skipped item): said so; the transfer goes on and
              // the item wanted is requested again on its timeout (ArduPilot does the same).
              mission_ack(ml::mission_result::kInvalidSequence, tr.gcs_sys, tr.gcs_comp);
              return;
            }
            std::uint8_t bad = ml::mission_result::kAccepted;
            if (it->command == ml::cmd::kNavWaypoint) {
              // As ArduPilot Rover and PX4: global frames only (LOCAL_NED is refused).
              if (!ml::is_global_frame(it->frame)) bad = ml::mission_result::kUnsupportedFrame;
            } else if (it->command != ml::cmd::kDoChangeSpeed) {
              bad = ml::mission_result::kUnsupported;
            }
            if (bad != ml::mission_result::kAccepted) {
              tr.active = false;
              mission_ack(bad, tr.gcs_sys, tr.gcs_comp);
              return;
            }
            tr.items.push_back(*it);
            ++tr.next;
            if (tr.next == tr.count) {
              tr.active = false;
              r.mission = std::move(tr.items);
              ++r.missions_received;
              if (r.in_auto()) r.start_route();  // a new mission while in AUTO: start it
              mission_ack(ml::mission_result::kAccepted, tr.gcs_sys, tr.gcs_comp);
            } else {
              tr.requests = 0;
              request_item(t);
            }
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
    if (r.transfer.active && t >= r.transfer.next_request_s) {
      if (r.transfer.requests > kMissionRequestRetries) {  // the station is gone: give up
        r.transfer.active = false;
        mission_ack(ml::mission_result::kOperationCancelled, r.transfer.gcs_sys, r.transfer.gcs_comp);
      } else {
        request_item(t);
      }
    }
    if (r.in_auto() && r.armed && !r.mission_complete) {
      std::vector<std::uint16_t> just;
      r.target = r.pursue(just);
      for (const auto seq_reached : just) {
        ml::MissionItemReached m;
        m.seq = seq_reached;
        send({m});
      }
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
        {"missions_received", r.missions_received},
        {"mission_requests_sent", r.mission_requests},
        {"mission_nacks_sent", r.mission_nacks},
        {"mission", mission_report(r)},
        {"origin", r.origin ? nlohmann::json{{"lat_e7", r.origin->lat_e7}, {"lon_e7", r.origin->lon_e7},
                                             {"alt_mm", r.origin->alt_mm}}
                            : nlohmann::json(nullptr)},
        {"origin_sets_taken", r.origin_sets_taken},
        {"origin_sets_ignored", r.origin_sets_ignored},
        {"origin_requests", r.origin_requests},
        {"final_mode", mode_name(r.px4, r.mode)},
        {"armed", r.armed},
        {"malformed", malformed},
        {"send_errors", send_errors}};
    nlohmann::json report = {{"protocol", "mavlink"}, {"gcs", gcs}, {"duration_s", now_s()},
                             {"vehicles", nlohmann::json::array({v})}};
    return write_vehicle_report(options.report_path, report);
  }
  return 0;
}

}  // namespace agv
