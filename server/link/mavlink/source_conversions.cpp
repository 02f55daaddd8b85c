// MavlinkSource's conversions between MAVLink messages and the Fleet's terms (ENU inside, NED on
// the wire).
#include "server/link/mavlink/source_conversions.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace agv {

namespace ml = mavlink;

namespace {

constexpr std::uint8_t kAutopilotPx4 = 12;
constexpr std::uint8_t kModeFlagCustom = 1;
constexpr std::uint8_t kModeFlagArmed = 128;
constexpr std::uint16_t kCmdDoSetMode = 176;

std::string rover_mode_name(std::uint32_t m) {
  switch (m) {
    case 0:
      return "MANUAL";
    case 1:
      return "ACRO";
    case 3:
      return "STEERING";
    case 4:
      return "HOLD";
    case 5:
      return "LOITER";
    case 6:
      return "FOLLOW";
    case 7:
      return "SIMPLE";
    case 8:
      return "DOCK";
    case 9:
      return "CIRCLE";
    case 10:
      return "AUTO";
    case 11:
      return "RTL";
    case 12:
      return "SMART_RTL";
    case 15:
      return "GUIDED";
    case 16:
      return "INITIALIZING";
    default:
      return "MODE" + std::to_string(m);
  }
}

std::string px4_mode_name(std::uint32_t custom) {
  const std::uint32_t main = (custom >> 16) & 0xFF;
  const std::uint32_t sub = (custom >> 24) & 0xFF;
  static const char* const mains[] = {"?",    "MANUAL", "ALTCTL",   "POSCTL",
                                      "AUTO", "ACRO",   "OFFBOARD", "STABILIZED"};
  std::string s = main < 8 ? mains[main] : "MAIN" + std::to_string(main);
  if (main == 4) {
    static const char* const subs[] = {"", ".READY", ".TAKEOFF", ".LOITER", ".MISSION", ".RTL"};
    s += sub < 6 ? std::string(subs[sub]) : "." + std::to_string(sub);
  }
  return s;
}

}  // namespace

bool is_px4(const ml::Heartbeat& hb) { return hb.autopilot == kAutopilotPx4; }

std::string heartbeat_detail(const ml::Heartbeat& hb) {
  std::string mode;
  if (!(hb.base_mode & kModeFlagCustom))
    mode = "base_mode " + std::to_string(hb.base_mode);
  else if (is_px4(hb))
    mode = px4_mode_name(hb.custom_mode);
  else
    mode = rover_mode_name(hb.custom_mode);
  return mode + ((hb.base_mode & kModeFlagArmed) ? " armed" : " disarmed");
}

std::optional<ExternalPose> pose_from_local(const ml::LocalPositionNed& lp,
                                            const std::optional<ml::Attitude>& attitude) {
  if (!attitude) return std::nullopt;
  const double psi = attitude->yaw;  // NED, from north towards east
  ExternalPose p;
  const auto enu = ml::ned_to_enu({lp.x, lp.y, lp.z});
  p.pose = {enu.x, enu.y, ml::yaw_ned_to_enu(psi)};
  // World NED velocity projected on the heading = body forward speed; r_ned clockwise.
  p.velocity = {lp.vx * std::cos(psi) + lp.vy * std::sin(psi),
                ml::yaw_rate_ned_to_enu(attitude->yawspeed)};
  p.has_velocity = true;
  return p;
}

ExternalPose pose_from_odometry(const ml::Odometry& od) {
  const double psi = ml::yaw_from_quaternion(od.q);
  ExternalPose p;
  const auto enu = ml::ned_to_enu({od.x, od.y, od.z});
  p.pose = {enu.x, enu.y, ml::yaw_ned_to_enu(psi)};
  constexpr std::uint8_t kBodyFrd = 12;
  const double v = od.child_frame_id == kBodyFrd ? od.vx  // FRD forward = FLU forward
                                                 : od.vx * std::cos(psi) + od.vy * std::sin(psi);
  p.velocity = {v, ml::yaw_rate_ned_to_enu(od.yawspeed)};
  p.has_velocity = true;
  return p;
}

std::pair<ml::LocalPositionNed, ml::Attitude> relay_state(const ExternalPose& state,
                                                          std::uint32_t time_boot_ms) {
  const auto ned = ml::enu_to_ned({state.pose.x, state.pose.y, 0.0});
  const double v = state.has_velocity ? state.velocity.v_mps : 0.0;
  const auto vel =
      ml::enu_to_ned({v * std::cos(state.pose.theta), v * std::sin(state.pose.theta), 0.0});
  ml::LocalPositionNed lp;
  lp.time_boot_ms = time_boot_ms;
  lp.x = static_cast<float>(ned.x);
  lp.y = static_cast<float>(ned.y);
  lp.vx = static_cast<float>(vel.x);
  lp.vy = static_cast<float>(vel.y);
  ml::Attitude att;
  att.time_boot_ms = time_boot_ms;
  att.yaw = static_cast<float>(ml::yaw_enu_to_ned(state.pose.theta));
  att.yawspeed = static_cast<float>(
      ml::yaw_rate_enu_to_ned(state.has_velocity ? state.velocity.omega_radps : 0.0));
  return {lp, att};
}

ml::CommandLong set_mode_command(std::uint32_t mode, std::uint32_t sub) {
  ml::CommandLong c;
  c.command = kCmdDoSetMode;
  c.param[0] = kModeFlagCustom;
  c.param[1] = static_cast<float>(mode);
  c.param[2] = static_cast<float>(sub);  // PX4 sub mode; ArduPilot ignores param3
  return c;
}

std::string describe_parse_errors(const ml::ParseStats& a, const ml::ParseStats& b) {
  std::ostringstream s;
  auto add = [&](std::uint64_t d, const char* what) {
    if (d == 0) return;
    if (s.tellp() > 0) s << ", ";
    s << what << " " << d;
  };
  add(b.crc_errors - a.crc_errors, "crc errors");
  add(b.unknown_ids - a.unknown_ids, "unknown message ids (skipped unverified)");
  add(b.signed_skipped - a.signed_skipped, "signed frames (no key configured, skipped)");
  add(b.bad_incompat_flags - a.bad_incompat_flags, "unknown incompat flags");
  add(b.incomplete - a.incomplete, "incomplete frames");
  add(b.v1_rejected - a.v1_rejected, "MAVLink 1 frames rejected");
  add(b.bad_signatures - a.bad_signatures, "bad signatures");
  add(b.replayed - a.replayed, "replayed signed frames");
  add(b.unsigned_rejected - a.unsigned_rejected, "unsigned frames rejected (signing on)");
  add(b.garbage_bytes - a.garbage_bytes, "garbage bytes");
  return s.str();
}

ml::GeoOrigin geo_origin_of(const GpsOrigin& g) {
  return ml::GeoOrigin{static_cast<std::int32_t>(std::lround(g.lat_deg * 1e7)),
                       static_cast<std::int32_t>(std::lround(g.lon_deg * 1e7)),
                       static_cast<std::int32_t>(std::lround(g.alt_m * 1e3))};
}

bool near_origin(const ml::GeoOrigin& a, const ml::GeoOrigin& b) {
  auto close = [](std::int64_t x, std::int64_t y) { return std::abs(x - y) <= 1; };
  return close(a.lat_e7, b.lat_e7) && close(a.lon_e7, b.lon_e7) && close(a.alt_mm, b.alt_mm);
}

}  // namespace agv
