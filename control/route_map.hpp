#pragma once
// A site's occupancy grid prepared once for route planning (control/route_planner.hpp): the
// obstacles inflated by the footprint radius with an exact Euclidean distance transform, a pyramid
// of conservatively coarsened copies for fast search, and the connected free regions, so that a
// query can tell "unreachable" without searching. Pure: no I/O.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "control/geometry.hpp"
#include "control/site_grid.hpp"

namespace agv {

/// How the planner treats unknown cells. `occupied` (the default) is the safe choice: a route
/// never crosses ground nobody has seen. `free` is for maps whose unknown cells are merely
/// unscanned floor the operator vouches for.
enum class UnknownCells : std::uint8_t { occupied, free };

/// Parameters of the preparation.
struct RouteMapParams {
  /// Clearance every route point keeps from every obstacle cell centre: the leader's body radius
  /// plus the formation's extent, so the followers fit too. The caller computes it.
  double footprint_radius_m = 0.5;
  UnknownCells unknown = UnknownCells::occupied;
  /// Edge of the coarsest search cell the pyramid goes up to (rounded down to the resolution
  /// times a power of two, at most 2^kMaxLevel). 0.4 m: a 300 m × 200 m site is 375 k search
  /// cells, which the search covers in tens of ms (docs/benchmarks.md, "Route planner"); a
  /// passage the coarse cells close is still found at a finer level.
  double coarse_cell_m = 0.4;

  static constexpr int kMaxLevel = 6;        ///< coarsest factor 64
  static constexpr int kMaxCells = 1 << 28;  ///< largest grid accepted (268 M cells)

  /// Empty when valid; otherwise what is wrong with these parameters.
  std::string validate() const;
};

/// One level of the pyramid: a grid of cells, each `factor` × `factor` fine cells. A cell is
/// free only when all of its fine cells lie on the map and are free, so a segment through free
/// cells of any level keeps the clearance.
struct ClearGrid {
  int factor = 1;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> free;  ///< row-major, 1 = free

  bool is_free(int x, int y) const {
    return x >= 0 && y >= 0 && x < width && y < height &&
           free[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                static_cast<std::size_t>(x)] != 0;
  }
};

/// The prepared map. Build with `prepare`, then plan any number of routes on it (const, so
/// several threads may plan at once).
class RouteMap {
 public:
  /// Prepares `grid` (copies what it needs; `grid` may go away afterwards). On a bad grid or bad
  /// parameters the map is empty and `problem()` says why.
  static RouteMap prepare(const SiteGridView& grid, const RouteMapParams& params);

  /// Empty when prepared; otherwise why not.
  const std::string& problem() const { return problem_; }
  const RouteMapParams& params() const { return params_; }
  double resolution_m() const { return resolution_; }
  Vec2 origin_m() const { return origin_; }

  /// Level 0 is the fine grid (factor 1); level i has factor 2^i.
  const std::vector<ClearGrid>& levels() const { return levels_; }
  /// Position in fine-cell units: cell (x, y) covers [x, x + 1) × [y, y + 1).
  Vec2 to_cells(Vec2 world) const { return (1.0 / resolution_) * (world - origin_); }
  Vec2 to_world(Vec2 cells) const { return origin_ + resolution_ * cells; }
  /// True when `world` lies on the map (closed on the lower and left edges).
  bool on_map(Vec2 world) const;
  /// True when `world` lies in a free fine cell: at least the footprint radius from every
  /// obstacle cell centre.
  bool is_clear(Vec2 world) const;
  /// The connected free region of the fine cell holding `world` (4-connected, the moves the
  /// search makes), or 0 when it is not clear.
  std::uint32_t region(Vec2 world) const;
  /// Bytes this map keeps (the grids and the region runs).
  std::size_t memory_bytes() const;

 private:
  /// A maximal horizontal run of free fine cells [x_begin, x_end) of one row and its region.
  struct Run {
    int x_begin;
    int x_end;
    std::uint32_t region;
  };
  void label_regions();

  std::string problem_;
  RouteMapParams params_;
  double resolution_ = 0.05;
  Vec2 origin_;
  std::vector<ClearGrid> levels_;
  std::vector<Run> runs_;              ///< row by row, ascending x
  std::vector<std::size_t> row_runs_;  ///< row y holds runs_[row_runs_[y], row_runs_[y + 1])
};

/// The fine grid's blocked cells for `params`: a cell is free when the distance from its centre
/// to every obstacle cell centre (occupied, unknown under UnknownCells::occupied, and then also
/// the cells just outside the map) is at least footprint_radius_m + resolution·√2/2, so every
/// point of the cell keeps footprint_radius_m. Exact Euclidean distance transform
/// (Felzenszwalb & Huttenlocher 2012, "Distance Transforms of Sampled Functions"), O(cells).
ClearGrid inflate_obstacles(const SiteGridView& grid, const RouteMapParams& params);

}  // namespace agv
