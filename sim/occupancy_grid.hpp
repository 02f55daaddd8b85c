#pragma once
// The shared occupancy grid, fed by every vehicle's lidar. OctoMap (a single z slice) is the map
// of record; a dense 2D log-odds grid is the fast path for per-scan updates and VFH+ window
// reads (see docs/benchmarks.md for the numbers behind this choice).
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "control/geometry.hpp"
#include "control/grid_view.hpp"
#include "sim/world.hpp"

namespace agv {

struct GridParams {
  double resolution_m = 0.05;      ///< cell edge; OctoMap resolution too (our choice)
  double prob_hit = 0.7;           ///< OctoMap default
  double prob_miss = 0.4;          ///< OctoMap default
  double clamp_min = 0.12;         ///< OctoMap default clamping thresholds
  double clamp_max = 0.97;
  double occupied_threshold = 0.5; ///< OctoMap default
  double octomap_sync_period_s = 1.0;  ///< how often dirty cells are pushed into OctoMap
  std::vector<std::string> validate() const;
};

/// One lidar scan in the world frame, as the grid consumes it.
struct ScanInsert {
  Vec2 origin{};
  double heading_rad = 0.0;
  std::span<const double> ranges;   ///< NaN = no return (inserted as free space up to max_range)
  std::span<const double> angles;   ///< robot frame
  double max_range_m = 4.0;
  /// Optional mask: beams to skip entirely (e.g. returns on other fleet vehicles).
  std::span<const std::uint8_t> skip;
};

class OccupancyGrid {
 public:
  OccupancyGrid(const Bounds& bounds, const GridParams& params);
  ~OccupancyGrid();
  OccupancyGrid(const OccupancyGrid&) = delete;
  OccupancyGrid& operator=(const OccupancyGrid&) = delete;

  /// Integrates one scan into the dense grid (ray traversal, hit and miss log-odds updates).
  void insert_scan(const ScanInsert& scan);
  /// Pushes the cells changed since the last sync into OctoMap (the map of record).
  void sync_octomap();
  /// Dense certainty view: occupancy probability per cell, 0 for unknown (never observed).
  GridView view() const;
  double probability(Vec2 p) const;  ///< 0.5 for unknown; outside → 0.5
  std::uint64_t revision() const { return revision_; }  ///< bumps on every change

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return params_.resolution_m; }
  Vec2 origin() const { return origin_; }

  /// OctoMap access for export (.bt) and tests. Not thread-safe, like OctoMap itself.
  std::size_t octomap_leaf_count() const;
  double octomap_probability(Vec2 p) const;  ///< 0.5 when the node is unknown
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
