#pragma once
// The site map (sim/site_map.hpp) as world geometry: its extent, a lidar ray against its occupied
// cells and a body's clearance from them. An occupied cell is an obstacle filling its whole
// square; free and unknown cells, and everything outside the map, are open (the map does not
// claim what it has not seen: drawn obstacles and the bounds cover the rest). Pure functions.
#include <optional>

#include "control/geometry.hpp"
#include "sim/site_map.hpp"
#include "sim/world.hpp"

namespace agv {

/// The world area the map covers: origin to origin + size · resolution.
Bounds map_extent(const SiteMap& map);

/// The area the simulator's occupancy grid covers: the world's bounds, grown to cover its map.
Bounds world_bounds(const World& world);

/// Distance along the unit direction `dir` from `origin` to the first occupied cell, if one is
/// within max_range (inclusive): an exact grid traversal (Amanatides & Woo 1987) that visits
/// every cell the ray crosses, so no wall is stepped over. An origin in an occupied cell hits at
/// 0 (as ray_cast in sim/world.hpp). A ray starting off the map enters where it crosses the
/// map's edge. Non-finite input: no hit.
std::optional<double> ray_cast_map(const SiteMap& map, Vec2 origin, Vec2 dir, double max_range);

/// A point's nearest occupied map cell.
struct MapClearance {
  double distance_m = 0.0;  ///< to the cell's square; negative inside it (minus the depth)
  int ix = -1;              ///< the cell; -1 when none lies within the reach
  int iy = -1;
};

/// The occupied cell nearest to p among those within `reach_m`, searched ring by ring outwards
/// from p's cell (so the cost follows the distance to the nearest wall, not the reach). None
/// within the reach: distance_m = +infinity and ix = iy = -1.
MapClearance map_clearance(const SiteMap& map, Vec2 p, double reach_m);

}  // namespace agv
