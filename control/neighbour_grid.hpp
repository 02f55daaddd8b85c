#pragma once
// Uniform hash grid over points for fixed-radius neighbour queries: O(N) build, O(k) query, so
// neighbour search stays far below O(N²). Deterministic: queries visit points in ascending index.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "control/geometry.hpp"

namespace agv {

class NeighbourGrid {
 public:
  /// Rebuilds the grid for `points` with square cells of `cell_m` (use the query radius).
  void build(std::span<const Vec2> points, double cell_m) {
    points_.assign(points.begin(), points.end());
    cell_ = cell_m > 0.0 && std::isfinite(cell_m) ? cell_m : 1.0;
    entries_.clear();
    entries_.reserve(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i)
      entries_.push_back({key(cell_of(points_[i].x), cell_of(points_[i].y)), i});
    std::sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& b) {
      return a.key != b.key ? a.key < b.key : a.index < b.index;
    });
  }

  /// Calls f(j) for every point j with |p_j − p| <= radius (radius <= cell size), ascending j.
  template <class F>
  void query(Vec2 p, double radius, F&& f) const {
    found_.clear();
    const std::int64_t cx = cell_of(p.x), cy = cell_of(p.y);
    const std::int64_t reach = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(radius / cell_)));
    const double r2 = radius * radius;
    for (std::int64_t dy = -reach; dy <= reach; ++dy)
      for (std::int64_t dx = -reach; dx <= reach; ++dx) {
        const std::uint64_t k = key(cx + dx, cy + dy);
        auto it = std::lower_bound(entries_.begin(), entries_.end(), k,
                                   [](const Entry& e, std::uint64_t kk) { return e.key < kk; });
        for (; it != entries_.end() && it->key == k; ++it)
          if (squared_norm(points_[it->index] - p) <= r2) found_.push_back(it->index);
      }
    std::sort(found_.begin(), found_.end());
    for (std::size_t j : found_) f(j);
  }

 private:
  struct Entry {
    std::uint64_t key;
    std::size_t index;
  };
  std::int64_t cell_of(double v) const {
    const double c = std::floor(v / cell_);
    if (!(c > -1e15 && c < 1e15)) return 0;  // NaN/inf land in one cell, never UB
    return static_cast<std::int64_t>(c);
  }
  static std::uint64_t key(std::int64_t x, std::int64_t y) {
    return (static_cast<std::uint64_t>(x) << 32) ^ (static_cast<std::uint64_t>(y) & 0xffffffffULL);
  }
  std::vector<Vec2> points_;
  std::vector<Entry> entries_;
  double cell_ = 1.0;
  mutable std::vector<std::size_t> found_;
};

}  // namespace agv
