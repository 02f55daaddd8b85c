#include "control/neighbour_grid.hpp"

#include <cmath>
#include <limits>

namespace agv {

namespace {
constexpr double kMaxCell = 1e15;  // keeps cell coordinates (and ± reach) inside int64
constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
// Beyond this many cells of reach a query scans every point instead of (2·reach + 1)² cells.
constexpr double kMaxReach = 16.0;
constexpr std::int64_t kAll = -1;
}  // namespace

std::int64_t NeighbourGrid::cell_coord(double v) const {
  return static_cast<std::int64_t>(std::clamp(std::floor(v / cell_), -kMaxCell, kMaxCell));
}

std::size_t NeighbourGrid::bucket(std::int64_t cx, std::int64_t cy) const {
  std::uint64_t h = static_cast<std::uint64_t>(cx) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(cy) * 0xC2B2AE3D27D4EB4FULL;
  return static_cast<std::size_t>((h ^ (h >> 29)) & mask_);
}

std::int64_t NeighbourGrid::reach_for(double radius) const {
  const double r = std::ceil(radius / cell_);
  if (!(r <= kMaxReach)) return r > kMaxReach ? kAll : 1;  // NaN: nothing passes the r² test
  return std::max<std::int64_t>(1, static_cast<std::int64_t>(r));
}

void NeighbourGrid::build(std::span<const Vec2> points, double cell_m) {
  points_.assign(points.begin(), points.end());
  cell_ = cell_m > 0.0 && std::isfinite(cell_m) ? cell_m : 1.0;
  const std::size_t n = points_.size();
  std::size_t table = 1;
  while (table < 2 * n) table <<= 1;
  mask_ = table - 1;
  start_.assign(table + 1, 0);
  bucket_of_.assign(n, kNone);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 q = points_[i];
    if (!(std::isfinite(q.x) && std::isfinite(q.y))) continue;
    bucket_of_[i] = bucket(cell_coord(q.x), cell_coord(q.y));
    ++start_[bucket_of_[i] + 1];
  }
  for (std::size_t b = 0; b < table; ++b) start_[b + 1] += start_[b];
  entries_.resize(start_[table]);
  // Ascending i, so each bucket's list is ascending.
  cursor_.assign(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (bucket_of_[i] != kNone) entries_[cursor_[bucket_of_[i]]++] = i;
}

void NeighbourGrid::gather(Vec2 p, std::int64_t reach, Scratch& s) const {
  std::vector<std::size_t>& found = s.found;
  std::vector<std::size_t>& buckets = s.buckets;
  found.clear();
  if (entries_.empty() || !(std::isfinite(p.x) && std::isfinite(p.y))) return;
  if (reach == kAll) {
    found = entries_;
    std::sort(found.begin(), found.end());
    return;
  }
  const std::int64_t cx = cell_coord(p.x), cy = cell_coord(p.y);
  // Cells may share buckets: visit each bucket once so that no point is reported twice.
  buckets.clear();
  for (std::int64_t dx = -reach; dx <= reach; ++dx)
    for (std::int64_t dy = -reach; dy <= reach; ++dy) buckets.push_back(bucket(cx + dx, cy + dy));
  std::sort(buckets.begin(), buckets.end());
  buckets.erase(std::unique(buckets.begin(), buckets.end()), buckets.end());
  for (const std::size_t b : buckets)
    found.insert(found.end(), entries_.begin() + static_cast<std::ptrdiff_t>(start_[b]),
                 entries_.begin() + static_cast<std::ptrdiff_t>(start_[b + 1]));
  std::sort(found.begin(), found.end());
}

}  // namespace agv
