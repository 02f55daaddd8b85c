// The emulated MAVLink rover's model (see rover_model.hpp): setpoint interpretation, the pure
// pursuit of AUTO missions, and the report's mode names and mission.
#include "server/emulator/rover_model.hpp"

#include <algorithm>
#include <cmath>

#include "server/link/mavlink/fence_upload.hpp"

namespace agv::emulator {

namespace ml = mavlink;

namespace {

// AUTO driving: a plain pure pursuit (emulator behaviour, not the paper's method).
constexpr double kPursuitLookahead_m = 0.8;
constexpr double kWaypointRadius_m = 0.3;    // a waypoint closer than this is reached
constexpr double kSlowdownRadius_m = 1.0;    // the speed falls linearly to the last waypoint
constexpr double kTurnInPlace_radps = 1.5;   // a carrot behind the vehicle: turn on the spot
constexpr double kHeadingLookahead_s = 0.5;  // LOCAL_NED velocity: turn to its direction

/// One mission item as the report shows it.
nlohmann::json item_json(const ml::MissionItemInt& it) {
  return {{"seq", it.seq},
          {"command", it.command},
          {"mission_type", it.mission_type},
          {"frame", it.frame},
          {"x", it.x},
          {"y", it.y},
          {"z", it.z},
          {"param1", it.param1},
          {"param2", it.param2},
          {"param3", it.param3},
          {"param4", it.param4},
          {"autocontinue", it.autocontinue}};
}

}  // namespace

void Rover::start_route() {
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

Twist Rover::pursue(std::vector<std::uint16_t>& just_reached) {
  while (leg < route.size() && std::hypot(route[leg].second.x - pose.x,
                                          route[leg].second.y - pose.y) < kWaypointRadius_m) {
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
    const double along =
        std::clamp((pose.x - leg_start.x) * ux + (pose.y - leg_start.y) * uy, 0.0, seg);
    const double ahead = std::min(seg, along + kPursuitLookahead_m);
    cx = leg_start.x + ux * ahead;
    cy = leg_start.y + uy * ahead;
  }
  const double dx = cx - pose.x, dy = cy - pose.y;
  const double ld = std::max(std::hypot(dx, dy), 1e-6);
  const double alpha = std::remainder(std::atan2(dy, dx) - pose.theta, 2.0 * M_PI);
  if (std::abs(alpha) > M_PI / 2)
    return {0.0, alpha > 0 ? kTurnInPlace_radps : -kTurnInPlace_radps};
  double v = mission_speed;
  if (leg + 1 == route.size())
    v *= std::min(1.0, std::hypot(goal.x - pose.x, goal.y - pose.y) / kSlowdownRadius_m);
  return {v, v * 2.0 * std::sin(alpha) / ld};  // κ = 2 sin α / L_d
}

void Rover::record(double t) {
  history.push_back({{"t_s", t}, {"mode", mode_name(px4, mode)}, {"armed", armed}});
}

bool Rover::moving_allowed(double t) const {
  if (!armed) return false;
  if (in_auto()) return !mission_complete;
  if (px4) return mode == kPx4Offboard && t - last_sp_s < kPx4LossTimeout_s;
  return mode == kRoverGuided && t - last_sp_s < kArduSetpointTimeout_s;
}

Twist Rover::interpret(const ml::SetPositionTargetLocalNed& sp) const {
  const bool use_v = !(sp.type_mask & 8);
  const bool use_rate = !(sp.type_mask & 2048);
  if (sp.coordinate_frame == ml::frame::kBodyNed ||
      sp.coordinate_frame == ml::frame::kBodyOffsetNed) {
    // PX4 differential rovers ignore yaw / yaw_rate in offboard setpoints; ArduPilot honours
    // yaw_rate.
    return {use_v ? sp.vx : 0.0, (use_rate && !px4) ? ml::yaw_rate_ned_to_enu(sp.yaw_rate) : 0.0};
  }
  if (!use_v) return {};
  const auto enu = ml::ned_to_enu({sp.vx, sp.vy, sp.vz});  // LOCAL_NED world velocity
  const double speed = std::hypot(enu.x, enu.y);
  if (speed < 1e-6) return {};
  const double err = std::remainder(std::atan2(enu.y, enu.x) - pose.theta, 2.0 * M_PI);
  return {speed * std::max(0.0, std::cos(err)), err / kHeadingLookahead_s};
}

std::string mode_name(bool px4, std::uint32_t custom) {
  if (px4) {
    return custom == kPx4Offboard  ? "OFFBOARD"
           : custom == kPx4Hold    ? "HOLD"
           : custom == kPx4Mission ? "AUTO.MISSION"
                                   : "PX4:" + std::to_string(custom);
  }
  return custom == kRoverGuided ? "GUIDED"
         : custom == kRoverHold ? "HOLD"
         : custom == kRoverAuto ? "AUTO"
                                : "MODE" + std::to_string(custom);
}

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
  return {{"items", items},
          {"waypoints", wps},
          {"speed_mps", speed},
          {"reached", r.reached},
          {"complete", r.mission_complete && !r.route.empty()}};
}

nlohmann::json fence_report(const Rover& r) {
  if (r.fences_received == 0) return nullptr;
  nlohmann::json items = nlohmann::json::array(), points = nlohmann::json::array();
  for (const auto& it : r.fence) {
    items.push_back(item_json(it));
    if (!r.origin) continue;
    if (auto enu = ml::fence_item_enu(it, *r.origin))
      points.push_back({{"x", enu->x}, {"y", enu->y}});
  }
  return {{"items", items}, {"points", points}};
}

}  // namespace agv::emulator
