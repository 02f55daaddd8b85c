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
#include "server/emulator/rover_model.hpp"
#include "server/emulator/vehicle_command.hpp"

namespace agv {

namespace ml = mavlink;

namespace {

using namespace emulator;  // the rover model, its modes and timing constants

constexpr std::uint8_t kTypeGroundRover = 10;
constexpr std::uint8_t kAutopilotArdupilot = 3;
constexpr std::uint8_t kAutopilotPx4 = 12;
constexpr std::uint8_t kFlagCustom = 1, kFlagGuided = 8, kFlagArmed = 128;
constexpr std::uint16_t kCmdDoSetMode = 176, kCmdArmDisarm = 400, kCmdRequestMessage = 512;
constexpr std::uint8_t kAccepted = 0, kTemporarilyRejected = 1, kDenied = 2, kUnsupported = 3, kFailed = 4;
// Mission upload (vehicle side): bounded, with the vehicle's retries.
constexpr std::size_t kMaxMissionItems = 1000;  // more: MAV_MISSION_NO_SPACE
constexpr double kMissionRequestTimeout_s = 0.5;  // re-request an item not received after this
constexpr int kMissionRequestRetries = 5;         // then the transfer is cancelled

int system_id_of(const VehicleOptions& o) {
  if (o.system_id != 0) return o.system_id;
  const std::string& id = o.ids.front();
  std::size_t i = id.size();
  while (i > 0 && std::isdigit(static_cast<unsigned char>(id[i - 1]))) --i;
  if (i == id.size() || id.size() - i > 3) return 0;
  return std::stoi(id.substr(i));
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
