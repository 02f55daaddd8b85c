#pragma once
// A site's occupancy grid as control/ reads it: one state per cell, dense, row-major. sim/'s map
// reader (sim/site_map.hpp) produces grids of these cells and the route planner
// (control/route_map.hpp) reads them through SiteGridView.
#include <cstdint>
#include <span>

#include "control/geometry.hpp"

namespace agv {

/// What the site map knows about one cell.
enum class SiteCell : std::uint8_t { free = 0, occupied = 1, unknown = 2 };

/// A read-only view of a site's occupancy grid: dense, row-major (row = y index), cell (0, 0)
/// at the lower left, its lower-left corner at `origin_m`.
struct SiteGridView {
  std::span<const SiteCell> cells;  ///< width · height cells
  int width = 0;                    ///< cells along x
  int height = 0;                   ///< cells along y
  double resolution_m = 0.05;       ///< cell edge
  Vec2 origin_m;                    ///< world position of the lower-left corner of cell (0, 0)
};

}  // namespace agv
