#pragma once
// Operator zones: keep-out areas no vehicle may enter and slow areas with a speed limit, as
// polygons or circles, and the geometry every user of them shares: signed distance, inside (with
// the body radius as inflation), segment crossing, ray cast and validity. Pure: no I/O. The
// station stores and edits zones (docs/zones.md); the simulator feeds keep-out zones to VFH+ as
// virtual lidar returns and caps the speed in slow zones; the route check refuses legs through
// keep-out zones.
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"
#include "control/site_grid.hpp"

namespace agv {

enum class ZoneKind : std::uint8_t { keep_out, slow };
inline constexpr EnumName<ZoneKind> kZoneKindNames[] = {{ZoneKind::keep_out, "keep_out"},
                                                        {ZoneKind::slow, "slow"}};

/// What the station does to a real vehicle found breaching a zone.
enum class BreachAction : std::uint8_t { stop_formation, stop_vehicle };
inline constexpr EnumName<BreachAction> kBreachActionNames[] = {
    {BreachAction::stop_formation, "stop_formation"}, {BreachAction::stop_vehicle, "stop_vehicle"}};

/// A simple polygon, vertices in order (either orientation), implicitly closed.
struct ZonePolygon {
  std::vector<Vec2> vertices;
};
struct ZoneCircle {
  Vec2 center{};
  double radius_m = 1.0;
};
using ZoneShape = std::variant<ZonePolygon, ZoneCircle>;

struct Zone {
  std::string name;
  ZoneKind kind = ZoneKind::keep_out;
  ZoneShape shape = ZonePolygon{};
  /// slow only: the largest speed a vehicle may have with any part of its body inside, m/s.
  double speed_limit_mps = 0.3;
  BreachAction breach_action = BreachAction::stop_formation;
};

/// One problem of a zone: the field it concerns, as the zone's JSON names it relative to the
/// zone ("/name", "/speed_limit_mps", "/shape/vertices/2", "/shape/radius_m"), and what is wrong.
struct ZoneProblem {
  std::string field;
  std::string message;
};

/// Limits of a zone: names are 1..kMaxNameLength characters, polygons have 3..kMaxVertices
/// vertices (a fence of a MAVLink autopilot holds a few hundred points at most).
inline constexpr std::size_t kMaxZoneNameLength = 64;
inline constexpr std::size_t kMaxZoneVertices = 256;

/// Every problem of `z` (empty when valid): the name's length, finite coordinates, a polygon of
/// 3..kMaxZoneVertices vertices with a non-zero area and no two edges crossing or touching (other
/// than neighbours at their shared vertex), a circle with a finite radius > 0, a slow zone's
/// finite speed limit >= 0.
std::vector<ZoneProblem> validate_zone(const Zone& z);

/// Signed distance from `p` to the zone's boundary: negative inside, positive outside. Polygons
/// use the even-odd rule (for a valid polygon the same as non-zero).
double zone_signed_distance(const Zone& z, Vec2 p);

/// True when a disc of radius `inflation_m` at `p` overlaps the zone: `p` is inside, or closer
/// to it than `inflation_m` (touching is not inside).
bool zone_contains(const Zone& z, Vec2 p, double inflation_m = 0.0);

/// True when a disc of radius `inflation_m` moved along the segment a–b overlaps the zone at any
/// point: an end inside, the segment crossing the boundary, or passing closer than `inflation_m`.
bool segment_crosses_zone(const Zone& z, Vec2 a, Vec2 b, double inflation_m = 0.0);

/// Distance along the unit direction `dir` from `origin` (outside the zone) to the zone's
/// boundary, if within max_range (inclusive). An origin inside or on the boundary: 0.
std::optional<double> zone_ray_cast(const Zone& z, Vec2 origin, Vec2 dir, double max_range);

/// The slow zone with the smallest limit that a body of radius `inflation_m` at `p` overlaps, or
/// null.
const Zone* slow_zone_at(const std::vector<Zone>& zones, Vec2 p, double inflation_m);
/// That zone's speed limit, or nullopt when the body overlaps no slow zone.
std::optional<double> speed_limit_at(const std::vector<Zone>& zones, Vec2 p, double inflation_m);

/// The slow zones' cap on the commanded speed of a body of radius `inflation_m` at `p` moving at
/// `speed_mps`: the smallest limit of the slow zones it overlaps or would reach before it could
/// brake to that limit at `decel_mps2` (<= 0: no braking distance); nullopt when none applies.
/// Capping the wanted speed with it lets an acceleration limit slow the vehicle down in time.
std::optional<double> slow_zone_cap(const std::vector<Zone>& zones, Vec2 p, double inflation_m,
                                    double speed_mps, double decel_mps2);

/// `cmd` with |v| at most `limit_mps` (when set); ω is scaled by the same factor, so the path's
/// curvature stays.
Twist cap_speed(Twist cmd, std::optional<double> limit_mps);

/// The first keep-out zone a body of radius `inflation_m` overlaps at `p`, or null.
const Zone* keep_out_at(const std::vector<Zone>& zones, Vec2 p, double inflation_m);

/// A copy of `grid`'s cells with every cell a keep-out zone overlaps marked occupied (a cell
/// whose centre lies inside a zone inflated by half the cell's diagonal), so that a route planned
/// on it (control/route_map.hpp, which inflates obstacles by the footprint) keeps the footprint
/// clear of the zones too. Slow zones are left as they are.
std::vector<SiteCell> burn_keep_out_zones(const SiteGridView& grid, const std::vector<Zone>& zones);

}  // namespace agv
