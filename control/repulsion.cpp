#include "control/repulsion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "control/neighbour_grid.hpp"

namespace agv {

std::vector<std::string> RepulsionParams::validate() const {
  return check_params<RepulsionParams>(*this, kRepulsionFields, kRepulsionOrders);
}

// Eq. (10)-(11). Below 2·r_in the paper's zero would switch the push off exactly when bodies
// touch; we hold the value at 2·r_in instead (docs/algorithms.md, eq. 11).
double repulsion_magnitude(double distance_m, const RepulsionParams& p) {
  if (!(distance_m <= p.r_out_m)) return 0.0;  // also NaN
  const double d = std::max(distance_m, 2.0 * p.r_in_m);
  return std::exp(p.k * d);
}

// Eq. (12) over sensed neighbours. Spatial hashing (NeighbourGrid, cell size r_out): every
// neighbour within r_out lies in the 3×3 cells around a vehicle.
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

  // Non-finite positions are left out of the grid, and skipped as i.
  NeighbourGrid grid;
  grid.build(positions, cell);
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable(i)) continue;
    grid.candidates(positions[i], 1, [&](std::size_t j) {
      if (j > i) pair(i, j);
    });
  }
  for (std::size_t i = 0; i < n; ++i) out.magnitude[i] = norm(out.force[i]);
}

}  // namespace agv
