#pragma once
// The shared occupancy grid, fed by every vehicle's lidar. OctoMap (a single z slice) is the map
// of record; a dense 2D log-odds grid is the fast path for per-scan updates and VFH+ window
// reads (see docs/benchmarks.md for the numbers behind this choice).
//
// Scan semantics (each decision is explained in docs/benchmarks.md):
//  - Per beam, the cells from the origin to the end point are found by an exact grid traversal
//    (Amanatides & Woo 1987). Cells before the end cell get the miss update; the end cell gets
//    the hit update for a real return, and nothing for a beam without one (OctoMap's
//    computeRayKeys also stops before the end cell).
//  - NaN, +inf or a range beyond max_range_m = no return: free space up to max_range_m only.
//    A range <= 0 (or -inf, or a non-finite angle) is an invalid reading: the beam is ignored.
//  - Per scan the free and occupied cell sets are collected first, occupied winning, and each
//    cell is updated once (OctoMap's insertPointCloud semantics), unless dedupe_per_scan = false.
//  - Segments are clipped to the grid (= the world Bounds): a beam leaving the bounds marks free
//    up to the boundary and nothing beyond; a scan from outside marks from where it enters.
//  - Non-finite origin, heading or max range: the whole scan is ignored. Beams beyond
//    min(ranges.size(), angles.size()) are ignored; beams beyond skip.size() are not skipped.
//  - Log-odds are float, clamped to [logodds(clamp_min), logodds(clamp_max)] after every update,
//    exactly as OctoMap's OcTreeNode does, so a synced OctoMap holds the identical value.
// Not thread-safe (neither is OctoMap): one owner calls every member.
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "control/geometry.hpp"
#include "control/grid_view.hpp"
#include "control/param_range.hpp"
#include "control/site_grid.hpp"
#include "sim/world.hpp"

namespace agv {

class WorkerPool;

struct GridParams {
  double resolution_m = 0.05;  ///< cell edge; OctoMap resolution too (our choice)
  double prob_hit = 0.7;       ///< OctoMap default
  double prob_miss = 0.4;      ///< OctoMap default
  double clamp_min = 0.12;     ///< OctoMap default clamping thresholds
  double clamp_max = 0.97;
  double occupied_threshold = 0.5;  ///< OctoMap default
  double octomap_sync_period_s =
      5.0;  ///< how often dirty cells are pushed into OctoMap (our choice)
  /// Collect each scan's free/occupied cells and update each once, occupied winning (OctoMap's
  /// insertPointCloud). false = update per beam visit (cells near the origin get many misses).
  bool dedupe_per_scan = true;
  /// Free-space cells of beams that stay inside the grid come from precomputed ray templates
  /// (exact supercover traversal from the origin cell's centre, one per 2π/4096 of direction)
  /// instead of a traversal from the exact origin: 3–4× cheaper per scan, and a free cell may
  /// differ by one cell sideways from the exact traversal. Hit cells are always exact.
  /// false = exact traversal for every beam (see docs/benchmarks.md).
  bool ray_templates = true;
  /// Empty when valid; otherwise one message per field out of its range or ordering broken.
  std::vector<std::string> validate() const;
};

/// Every field of GridParams with its range, in the order of a scenario file's "grid" object.
inline constexpr ParamField<GridParams> kGridFields[] = {
    {.name = "resolution_m", .real = &GridParams::resolution_m, .range = kPositiveRange},
    // Log-odds updates need a hit to raise and a miss to lower the probability.
    {.name = "prob_hit",
     .real = &GridParams::prob_hit,
     .range = {0.5, true, 1.0, true},
     .note = "(a hit has to raise the occupancy)"},
    {.name = "prob_miss",
     .real = &GridParams::prob_miss,
     .range = {0.0, true, 0.5, true},
     .note = "(a miss has to lower the occupancy)"},
    {.name = "clamp_min", .real = &GridParams::clamp_min, .range = kOpenUnitRange},
    {.name = "clamp_max", .real = &GridParams::clamp_max, .range = kOpenUnitRange},
    {.name = "occupied_threshold",
     .real = &GridParams::occupied_threshold,
     .range = kOpenUnitRange},
    {.name = "octomap_sync_period_s",
     .real = &GridParams::octomap_sync_period_s,
     .range = kPositiveRange},
    {.name = "dedupe_per_scan", .boolean = &GridParams::dedupe_per_scan},
    {.name = "ray_templates", .boolean = &GridParams::ray_templates}};

/// Orderings between GridParams fields.
inline constexpr ParamOrder<GridParams> kGridOrders[] = {{.first = "clamp_min",
                                                          .first_member = &GridParams::clamp_min,
                                                          .second = "clamp_max",
                                                          .second_member = &GridParams::clamp_max,
                                                          .strict = true}};

/// Cell indices of the dense grid, (0, 0) = lower-left cell.
struct CellIndex {
  int ix = 0;
  int iy = 0;
  friend constexpr bool operator==(CellIndex, CellIndex) = default;
};

/// One lidar scan in the world frame, as the grid consumes it.
struct ScanInsert {
  Vec2 origin{};
  double heading_rad = 0.0;
  std::span<const double> ranges;  ///< NaN = no return (inserted as free space up to max_range)
  std::span<const double> angles;  ///< robot frame
  double max_range_m = 4.0;
  /// Optional mask: beams to skip entirely (e.g. returns on other fleet vehicles).
  std::span<const std::uint8_t> skip;
};

/// VFH+ certainty value of a cell with occupancy probability p: max(0, 2p − 1).
double certainty_of(double probability);

class OccupancyGrid {
 public:
  /// Largest grid accepted (cells), so that a typo in the bounds cannot allocate gigabytes.
  static constexpr long kMaxCells = 1L << 24;

  /// The grid covers `bounds` snapped outwards to multiples of the resolution, so that each
  /// dense cell is exactly one OctoMap voxel of the z = 0 slice. Throws std::invalid_argument
  /// when params.validate() fails, the bounds are empty or non-finite, the grid would exceed
  /// kMaxCells or leave OctoMap's key range (±32768 cells around 0).
  OccupancyGrid(const Bounds& bounds, const GridParams& params);
  /// Why a grid over `bounds` with `params` cannot be built, in words ("" = it can): the checks
  /// the constructor makes, for validation to judge a scenario as the simulator will.
  static std::string why_not(const Bounds& bounds, const GridParams& params);
  ~OccupancyGrid();
  OccupancyGrid(const OccupancyGrid&) = delete;
  OccupancyGrid& operator=(const OccupancyGrid&) = delete;

  /// Adds a site map as evidence, each grid cell judged by the map cell holding its centre:
  /// occupied → the full clamp range (a fresh cell lands on clamp_max), free → one miss, unknown
  /// or off the map → nothing. Called on a fresh grid, before any scan, this makes the map the
  /// prior. Free cells are seeded, not left unknown, so the grid (and its OctoMap, and the
  /// dashboard) show the mapped floor as known; they start at one miss rather than at
  /// clamp_min so that an object placed since the map was drawn is occupied at its first hit,
  /// as in unmapped space. Seeded cells are dirty: the next sync_octomap writes them.
  void seed_prior(const SiteGridView& map);
  /// Integrates one scan into the dense grid (ray traversal, hit and miss log-odds updates).
  void insert_scan(const ScanInsert& scan);
  /// The same as insert_scan for each scan in order, on `pool`'s threads (null or one thread:
  /// on the caller): each thread owns a band of grid rows and applies every scan that reaches
  /// its band, in order, to its band's cells only. Every cell therefore sees the same updates in
  /// the same order as in the serial loop, and ends with the same value, bit for bit; only the
  /// order of the cells waiting for the OctoMap sync differs (docs/algorithms.md "Parallel
  /// stepping").
  void insert_scans(std::span<const ScanInsert> scans, WorkerPool* pool);
  /// Pushes the cells changed since the last sync into OctoMap (the map of record), with
  /// setNodeValue(dense log-odds), so OctoMap then holds exactly the dense value. The caller
  /// (the stepper) calls it every params().octomap_sync_period_s.
  void sync_octomap();
  std::size_t dirty_cell_count() const;  ///< cells changed since the last sync
  std::size_t known_cell_count() const;  ///< cells observed at least once
  /// Dense certainty view: certainty_of(probability) per cell, i.e. 0 for free and unknown cells
  /// and 2p − 1 for cells more likely occupied than not.
  GridView view() const;
  double probability(Vec2 p) const;                     ///< 0.5 for unknown; outside → 0.5
  std::uint64_t revision() const { return revision_; }  ///< bumps on every change

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return params_.resolution_m; }
  Vec2 origin() const { return origin_; }
  const GridParams& params() const { return params_; }
  /// Dense cell containing p (floor((p - origin) / resolution), as a GridView reader computes
  /// it); empty outside the grid or for non-finite p.
  std::optional<CellIndex> cell_of(Vec2 p) const;
  Vec2 cell_center(CellIndex c) const;
  /// Log-odds of a cell; empty when never observed.
  std::optional<float> log_odds(CellIndex c) const;

  /// OctoMap access for export (.bt) and tests. Not thread-safe, like OctoMap itself.
  std::size_t octomap_leaf_count() const;
  std::size_t octomap_node_count() const;    ///< leaves and inner nodes (OcTree::size())
  double octomap_probability(Vec2 p) const;  ///< 0.5 when the node is unknown
  /// Syncs, then writes the tree as .bt (OctoMap's binary, maximum-likelihood format) with
  /// writeBinaryConst: writeBinary would first convert the map of record to maximum likelihood
  /// and prune it, destroying the log-odds that must equal the dense grid's.
  bool write_octomap_binary(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  GridParams params_;
  Vec2 origin_{};
  int width_ = 0, height_ = 0;
  std::uint64_t revision_ = 0;
};

}  // namespace agv
