#pragma once
// A read-only view of a 2D certainty grid, so that control/ can read the shared occupancy grid
// without knowing how it is stored (sim/ owns the grid).
#include <cstdint>

namespace agv {

struct GridView {
  double resolution_m = 0.05;  ///< cell edge
  double origin_x_m = 0.0;     ///< world x of the lower-left corner of cell (0, 0)
  double origin_y_m = 0.0;     ///< world y of the lower-left corner of cell (0, 0)
  int width = 0;               ///< cells along x
  int height = 0;              ///< cells along y
  /// Row-major (row = y index), width*height values: VFH+ certainty value c in [0, 1], the
  /// evidence that the cell is occupied (0 = free or unknown; sim/ stores max(0, 2p − 1) of the
  /// occupancy probability p). Null means an empty view.
  const float* certainty = nullptr;

  bool contains(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < width && iy < height; }
  float at(int ix, int iy) const { return certainty[static_cast<long>(iy) * width + ix]; }
};

}  // namespace agv
