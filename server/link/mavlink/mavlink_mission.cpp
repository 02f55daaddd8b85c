// MAVLink mission items of a waypoint route, in MAV_FRAME_LOCAL_NED or as global items from an EKF
// origin, and the local ENU <-> global conversion of ArduPilot's flat-earth model they use.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "server/link/mavlink/mavlink.hpp"

namespace agv::mavlink {

namespace {
/// The route's items: [home,] DO_CHANGE_SPEED, one NAV_WAYPOINT per point; `place(enu, item)`
/// fills x, y, z and frame of a position item or returns why it cannot.
template <class Place>
std::vector<MissionItemInt> waypoint_mission(const std::vector<Vec3>& waypoints_enu,
                                             double speed_mps, const std::optional<Vec3>& home_enu,
                                             std::uint8_t target_system,
                                             std::uint8_t target_component, std::string* error,
                                             Place&& place) {
  auto fail = [&](std::string why) {
    if (error) *error = std::move(why);
    return std::vector<MissionItemInt>{};
  };
  if (waypoints_enu.empty()) return fail("the mission has no waypoints");
  if (waypoints_enu.size() > 60000)
    return fail("too many waypoints for a MAVLink mission (seq is 16 bits)");
  if (!(speed_mps > 0.0) || !std::isfinite(speed_mps))
    return fail("the mission speed must be > 0 m/s");
  std::vector<MissionItemInt> items;
  auto position = [&](const Vec3& enu) -> std::optional<std::string> {
    MissionItemInt it;
    it.command = cmd::kNavWaypoint;
    if (auto why = place(enu, it)) return why;
    items.push_back(it);
    return std::nullopt;
  };
  if (home_enu)
    if (auto why = position(*home_enu)) return fail("the home position " + *why);
  MissionItemInt speed;
  speed.command = cmd::kDoChangeSpeed;
  speed.frame = frame::kMission;
  speed.param1 = 1.0F;  // SPEED_TYPE_GROUNDSPEED
  speed.param2 = static_cast<float>(speed_mps);
  speed.param3 = -1.0F;  // throttle: no change
  items.push_back(speed);
  for (std::size_t k = 0; k < waypoints_enu.size(); ++k)
    if (auto why = position(waypoints_enu[k]))
      return fail("waypoint " + std::to_string(k) + " " + *why);
  for (std::size_t i = 0; i < items.size(); ++i) {
    items[i].seq = static_cast<std::uint16_t>(i);
    items[i].target_system = target_system;
    items[i].target_component = target_component;
    items[i].autocontinue = 1;
  }
  return items;
}
}  // namespace

std::vector<MissionItemInt> local_waypoint_mission(
    const std::vector<Vec3>& waypoints_enu, double speed_mps, const std::optional<Vec3>& home_enu,
    std::uint8_t target_system, std::uint8_t target_component, std::string* error) {
  constexpr double kLimit = 2147483647.0 / kLocalItemScale;  // ±214.7 km
  return waypoint_mission(waypoints_enu, speed_mps, home_enu, target_system, target_component,
                          error,
                          [](const Vec3& enu, MissionItemInt& it) -> std::optional<std::string> {
                            if (!std::isfinite(enu.x) || !std::isfinite(enu.y) ||
                                std::abs(enu.x) >= kLimit || std::abs(enu.y) >= kLimit)
                              return "is not finite or beyond ±214 km";
                            const Vec3 ned = enu_to_ned(enu);
                            it.x = static_cast<std::int32_t>(std::lround(ned.x * kLocalItemScale));
                            it.y = static_cast<std::int32_t>(std::lround(ned.y * kLocalItemScale));
                            it.z = 0.0F;
                            it.frame = frame::kLocalNed;
                            return std::nullopt;
                          });
}

std::optional<Vec3> local_item_enu(const MissionItemInt& item) {
  if (item.command != cmd::kNavWaypoint || item.frame != frame::kLocalNed) return std::nullopt;
  return ned_to_enu({item.x / kLocalItemScale, item.y / kLocalItemScale, item.z});
}

}  // namespace agv::mavlink

namespace agv::mavlink {

// ---- Local ENU <-> global (ArduPilot libraries/AP_Common/Location.cpp, see the header)
// -----------
namespace {
constexpr double kDegE7ToRad = 1.0e-7 * std::numbers::pi / 180.0;
constexpr double kLatLimitE7 = 900000000.0;
constexpr std::int64_t kLonHalfTurnE7 = 1800000000;
/// ArduPilot's wrap_longitude: into [−180°, 180°].
std::int64_t wrap_longitude_e7(std::int64_t lon) {
  if (lon > kLonHalfTurnE7) lon -= 2 * kLonHalfTurnE7;
  if (lon < -kLonHalfTurnE7) lon += 2 * kLonHalfTurnE7;
  return lon;
}
double wrap_longitude_e7(double lon) {
  constexpr double half = static_cast<double>(kLonHalfTurnE7);
  if (lon > half) lon -= 2 * half;
  if (lon < -half) lon += 2 * half;
  return lon;
}
}  // namespace

bool valid_origin(const GeoOrigin& o) {
  return std::abs(static_cast<std::int64_t>(o.lat_e7)) <= 900000000 &&
         std::abs(static_cast<std::int64_t>(o.lon_e7)) <= kLonHalfTurnE7;
}

std::string origin_text(const GeoOrigin& o) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "lat %.7f lon %.7f alt %.3f m", o.lat_e7 * 1e-7, o.lon_e7 * 1e-7,
                o.alt_mm * 1e-3);
  return buf;
}

double longitude_scale(double lat_e7) { return std::max(std::cos(lat_e7 * kDegE7ToRad), 0.01); }

std::int64_t diff_longitude_e7(std::int64_t lon1, std::int64_t lon2) {
  return wrap_longitude_e7(lon1 - lon2);
}

GlobalPointE7 enu_to_global(const GeoOrigin& o, double east_m, double north_m) {
  GlobalPointE7 g;
  g.lat_e7 = o.lat_e7 + north_m / kLocationScalingFactor;
  const double scale = longitude_scale((g.lat_e7 + o.lat_e7) / 2.0);
  g.lon_e7 = wrap_longitude_e7(o.lon_e7 + east_m / (kLocationScalingFactor * scale));
  return g;
}

Vec3 global_to_enu(const GeoOrigin& o, GlobalPointE7 g) {
  const double north = (g.lat_e7 - o.lat_e7) * kLocationScalingFactor;
  const double east = wrap_longitude_e7(g.lon_e7 - o.lon_e7) * kLocationScalingFactor *
                      longitude_scale((g.lat_e7 + o.lat_e7) / 2.0);
  return {east, north, 0.0};
}

std::optional<GlobalIntE7> enu_to_global_e7(const GeoOrigin& o, double east_m, double north_m) {
  if (!valid_origin(o) || !std::isfinite(east_m) || !std::isfinite(north_m) ||
      std::abs(east_m) > kMaxGlobalOffsetM || std::abs(north_m) > kMaxGlobalOffsetM)
    return std::nullopt;
  const double lat = std::round(o.lat_e7 + north_m / kLocationScalingFactor);
  if (std::abs(lat) > kLatLimitE7) return std::nullopt;
  GlobalIntE7 g;
  g.lat_e7 = static_cast<std::int32_t>(lat);
  // The mid-latitude exactly as ArduPilot computes it when it maps the item back: int32 sum / 2.
  const auto mid = (static_cast<std::int64_t>(g.lat_e7) + o.lat_e7) / 2;
  const double dlon =
      std::round(east_m / (kLocationScalingFactor * longitude_scale(static_cast<double>(mid))));
  g.lon_e7 = static_cast<std::int32_t>(
      wrap_longitude_e7(static_cast<std::int64_t>(o.lon_e7) + static_cast<std::int64_t>(dlon)));
  return g;
}

Vec3 global_e7_to_enu(const GeoOrigin& o, std::int32_t lat_e7, std::int32_t lon_e7) {
  const double north =
      static_cast<double>(static_cast<std::int64_t>(lat_e7) - o.lat_e7) * kLocationScalingFactor;
  const auto mid = (static_cast<std::int64_t>(lat_e7) + o.lat_e7) / 2;
  const double east = static_cast<double>(diff_longitude_e7(lon_e7, o.lon_e7)) *
                      kLocationScalingFactor * longitude_scale(static_cast<double>(mid));
  return {east, north, 0.0};
}

std::vector<MissionItemInt> global_waypoint_mission(
    const std::vector<Vec3>& waypoints_enu, double speed_mps, const std::optional<Vec3>& home_enu,
    const GeoOrigin& origin, std::uint8_t target_system, std::uint8_t target_component,
    std::string* error) {
  if (!valid_origin(origin)) {
    if (error)
      *error = "the EKF origin is not a valid latitude / longitude (" + origin_text(origin) + ")";
    return {};
  }
  return waypoint_mission(
      waypoints_enu, speed_mps, home_enu, target_system, target_component, error,
      [&](const Vec3& enu, MissionItemInt& it) -> std::optional<std::string> {
        const auto g = enu_to_global_e7(origin, enu.x, enu.y);
        if (!g) return "is not finite, beyond 100 km of the EKF origin or beyond a pole";
        it.x = g->lat_e7;
        it.y = g->lon_e7;
        it.z = 0.0F;  // on the ground: 0 m above home
        it.frame = frame::kGlobalRelativeAltInt;
        return std::nullopt;
      });
}

std::optional<Vec3> global_item_enu(const MissionItemInt& item, const GeoOrigin& origin) {
  if (item.command != cmd::kNavWaypoint || !is_global_frame(item.frame)) return std::nullopt;
  return global_e7_to_enu(origin, item.x, item.y);
}

}  // namespace agv::mavlink
