#include "control/repulsion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace agv {

std::vector<std::string> RepulsionParams::validate() const {
  std::vector<std::string> e;
  if (!std::isfinite(r_in_m) || r_in_m <= 0.0) e.emplace_back("r_in_m must be > 0");
  if (!std::isfinite(r_out_m) || r_out_m <= 0.0) {
    e.emplace_back("r_out_m must be > 0");
  } else if (std::isfinite(r_in_m) && r_out_m < 2.0 * r_in_m) {
    // Contacts (d < 2·r_in) are found among pairs within r_out, and eq. (11)'s band
    // [2·r_in, r_out] must exist.
    e.emplace_back("r_out_m must be >= 2·r_in_m");
  }
  if (!std::isfinite(k) || k > 0.0) e.emplace_back("k must be <= 0 (a decay)");
  return e;
}

// Eq. (10)-(11). Below 2·r_in the paper's zero would switch the push off exactly when bodies
// touch; we hold the value at 2·r_in instead (NOTES.md).
double repulsion_magnitude(double distance_m, const RepulsionParams& p) {
  if (!(distance_m <= p.r_out_m)) return 0.0;  // also NaN
  const double d = std::max(distance_m, 2.0 * p.r_in_m);
  return std::exp(p.k * d);
}

namespace {

constexpr double kMaxCell = 1e15;  // keeps cell coordinates (and ±1) inside int64

std::int64_t cell_coord(double v, double cell) {
  return static_cast<std::int64_t>(std::clamp(std::floor(v / cell), -kMaxCell, kMaxCell));
}

std::uint64_t cell_hash(std::int64_t cx, std::int64_t cy) {
  std::uint64_t h = static_cast<std::uint64_t>(cx) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(cy) * 0xC2B2AE3D27D4EB4FULL;
  return h ^ (h >> 29);
}

}  // namespace

// Eq. (12) over sensed neighbours. Spatial hashing (counting sort into a power-of-two table of
// buckets, cell size r_out): every neighbour within r_out lies in the 3×3 cells around a vehicle.
// Each pair i<j is evaluated once, +f to i and −f to j. Since i runs ascending and each i's
// partners j>i are sorted ascending, every vehicle receives its terms in ascending order of the
// other index — the order of the plain double loop — so the sums are bit-identical to it.
void compute_repulsion(const std::vector<Vec2>& positions, const RepulsionParams& p,
                       RepulsionResult& out) {
  const std::size_t n = positions.size();
  out.force.assign(n, Vec2{});
  out.magnitude.assign(n, 0.0);
  out.contacts.clear();
  out.min_distance_m = std::numeric_limits<double>::infinity();
  const double cell = p.r_out_m;
  if (n < 2 || !std::isfinite(cell) || cell <= 0.0) return;

  const double contact_m = 2.0 * p.r_in_m;
  // Vehicles with a non-finite position sense nothing and are sensed by no one.
  auto usable = [&](std::size_t i) {
    return std::isfinite(positions[i].x) && std::isfinite(positions[i].y);
  };
  // One pair i < j: +f to i, −f to j.
  auto pair = [&](std::size_t i, std::size_t j) {
    const Vec2 diff = positions[i] - positions[j];
    const double d = std::hypot(diff.x, diff.y);
    if (!(d <= p.r_out_m)) return;  // far vehicles from hash collisions or the small-N loop
    out.min_distance_m = std::min(out.min_distance_m, d);
    // Coincident vehicles have no direction: separate them along x, lower index to +x.
    const Vec2 unit = d > 0.0 ? Vec2{diff.x / d, diff.y / d} : Vec2{1.0, 0.0};
    const Vec2 f = repulsion_magnitude(d, p) * unit;  // eq. (10), pushes i away from j
    out.force[i] += f;
    out.force[j] -= f;
    if (d < contact_m) out.contacts.emplace_back(i, j);
  };

  // Below this size the grid costs more than it saves (measured: bench_repulsion.cpp). Same
  // pairs, same order, so the result does not depend on which path ran.
  constexpr std::size_t kDirectBelow = 16;
  if (n < kDirectBelow) {
    for (std::size_t i = 0; i < n; ++i)
      if (usable(i))
        for (std::size_t j = i + 1; j < n; ++j)
          if (usable(j)) pair(i, j);
    for (std::size_t i = 0; i < n; ++i) out.magnitude[i] = norm(out.force[i]);
    return;
  }

  std::size_t table = 1;
  while (table < 2 * n) table <<= 1;
  const std::uint64_t mask = table - 1;
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

  std::vector<std::size_t> bucket_of(n, kNone);
  std::vector<std::int64_t> cx(n), cy(n);
  std::vector<std::size_t> start(table + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable(i)) continue;
    cx[i] = cell_coord(positions[i].x, cell);
    cy[i] = cell_coord(positions[i].y, cell);
    bucket_of[i] = static_cast<std::size_t>(cell_hash(cx[i], cy[i]) & mask);
    ++start[bucket_of[i] + 1];
  }
  for (std::size_t b = 0; b < table; ++b) start[b + 1] += start[b];
  std::vector<std::size_t> entries(start[table]);
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)  // ascending i → each bucket's list ascending
      if (bucket_of[i] != kNone) entries[fill[bucket_of[i]]++] = i;
  }

  std::vector<std::size_t> partners;
  std::size_t buckets[9];
  for (std::size_t i = 0; i < n; ++i) {
    if (bucket_of[i] == kNone) continue;
    // The 9 cells may share buckets; visit each bucket once so no partner is counted twice.
    std::size_t nb = 0;
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        buckets[nb++] = static_cast<std::size_t>(cell_hash(cx[i] + dx, cy[i] + dy) & mask);
    std::sort(buckets, buckets + nb);
    nb = static_cast<std::size_t>(std::unique(buckets, buckets + nb) - buckets);

    partners.clear();
    for (std::size_t b = 0; b < nb; ++b)
      for (std::size_t e = start[buckets[b]]; e < start[buckets[b] + 1]; ++e)
        if (entries[e] > i) partners.push_back(entries[e]);
    std::sort(partners.begin(), partners.end());
    for (std::size_t j : partners) pair(i, j);
  }
  for (std::size_t i = 0; i < n; ++i) out.magnitude[i] = norm(out.force[i]);
}

}  // namespace agv
