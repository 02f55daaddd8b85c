#pragma once
// Uniform spatial hash grid over points for fixed-radius neighbour queries: O(N) build (counting
// sort into a power-of-two table of buckets), O(k) query, so neighbour search stays far below
// O(N²). Used by repulsion (eq. 12), the simulator's lidar culling and its collision checks.
// Deterministic: queries visit points in ascending index, each once.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "control/geometry.hpp"

namespace agv {

class NeighbourGrid {
 public:
  /// A query's working lists. The queries without one use the grid's own (one thread at a
  /// time); with one each, threads may query the same grid at once.
  struct Scratch {
    std::vector<std::size_t> buckets, found;
  };

  /// Rebuilds the grid for `points` with square cells of `cell_m` (use the query radius; a
  /// non-positive or non-finite size is taken as 1 m). Points with a non-finite coordinate are
  /// left out: no query finds them.
  void build(std::span<const Vec2> points, double cell_m);

  /// Calls f(j), ascending j and each once, for every point j in the cells within `reach` cells
  /// of p's cell (1 <= reach <= 16): a superset of the points within reach · cell_m of p, which
  /// may include far points whose cells share a bucket. For callers that test the distance
  /// themselves. A non-finite p finds nothing.
  template <class F>
  void candidates(Vec2 p, std::int64_t reach, F&& f) const {
    gather(p, reach, scratch_);
    for (const std::size_t j : scratch_.found) f(j);
  }

  /// Calls f(j), ascending j, for every point j with |p_j − p|² <= radius² (any radius; past
  /// 16 cells it tests every point).
  template <class F>
  void query(Vec2 p, double radius, F&& f) const {
    query(p, radius, scratch_, f);
  }
  /// The same with the caller's scratch (thread-safe between threads with their own).
  template <class F>
  void query(Vec2 p, double radius, Scratch& scratch, F&& f) const {
    gather(p, reach_for(radius), scratch);
    const double r2 = radius * radius;
    for (const std::size_t j : scratch.found)
      if (squared_norm(points_[j] - p) <= r2) f(j);
  }

  double cell_size() const { return cell_; }

 private:
  std::int64_t reach_for(double radius) const;
  std::int64_t cell_coord(double v) const;
  std::size_t bucket(std::int64_t cx, std::int64_t cy) const;
  /// Fills s.found with the sorted indices in the buckets of the cells within `reach` of p's.
  void gather(Vec2 p, std::int64_t reach, Scratch& s) const;

  std::vector<Vec2> points_;
  double cell_ = 1.0;
  std::uint64_t mask_ = 0;              // table size − 1 (power of two)
  std::vector<std::size_t> start_;      // bucket b holds entries_[start_[b], start_[b + 1])
  std::vector<std::size_t> entries_;    // point indices, ascending within each bucket
  std::vector<std::size_t> bucket_of_;  // scratch for build
  std::vector<std::size_t> cursor_;     // scratch for build
  mutable Scratch scratch_;             // for the queries without a scratch
};

}  // namespace agv
