// The site map as world geometry: extent, lidar ray cast and clearance (sim/map_geometry.hpp).
#include "sim/map_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace agv {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite(Vec2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

bool occupied(const SiteMap& map, int ix, int iy) {
  return map.cells[map.index(ix, iy)] == SiteCell::occupied;
}

/// Clips the ray s + t·d (cell units), t in [t0, t1], to the map's box [0, w] × [0, h] on one
/// axis; false when it misses the box on that axis.
bool clip_axis(double s, double d, double size, double& t0, double& t1) {
  if (d == 0.0) return s >= 0.0 && s < size;
  const double ta = (0.0 - s) / d, tb = (size - s) / d;
  t0 = std::max(t0, std::min(ta, tb));
  t1 = std::min(t1, std::max(ta, tb));
  return t0 <= t1;
}

/// Distance from u to the interval [lo, hi] (0 inside).
double gap(double u, double lo, double hi) { return std::max({lo - u, 0.0, u - hi}); }

}  // namespace

Bounds map_extent(const SiteMap& map) {
  return {map.origin_x_m, map.origin_y_m, map.origin_x_m + map.width * map.resolution_m,
          map.origin_y_m + map.height * map.resolution_m};
}

Bounds world_bounds(const World& world) {
  Bounds b = world.bounds;
  if (!world.map || world.map->width <= 0 || world.map->height <= 0) return b;
  const Bounds m = map_extent(*world.map);
  return {std::min(b.min_x_m, m.min_x_m), std::min(b.min_y_m, m.min_y_m),
          std::max(b.max_x_m, m.max_x_m), std::max(b.max_y_m, m.max_y_m)};
}

std::optional<double> ray_cast_map(const SiteMap& map, Vec2 origin, Vec2 dir, double max_range) {
  if (map.width <= 0 || map.height <= 0 || !finite(origin) || !finite(dir) || !(max_range >= 0.0) ||
      !(map.resolution_m > 0.0))
    return std::nullopt;
  const double res = map.resolution_m;
  const double sx = (origin.x - map.origin_x_m) / res, sy = (origin.y - map.origin_y_m) / res;
  // t in cell units along dir (a unit vector, so a cell unit is resolution_m metres).
  double t0 = 0.0, t1 = max_range / res;
  if (!clip_axis(sx, dir.x, map.width, t0, t1) || !clip_axis(sy, dir.y, map.height, t0, t1))
    return std::nullopt;
  // Amanatides & Woo from the entry point to the end point, both inside the box; as in
  // OccupancyGrid's traversal each axis steps only towards the end cell, at most |jx - ix|
  // (|jy - iy|) times, so the walk ends on the end cell whatever the rounding, and the step is
  // branch-free (the x/y choice of a diagonal beam is a coin flip a predictor loses).
  const auto cell = [](double u, int n) {
    return std::clamp(static_cast<int>(std::floor(u)), 0, n - 1);
  };
  const double ax = sx + t0 * dir.x, ay = sy + t0 * dir.y;
  const int ix = cell(ax, map.width), iy = cell(ay, map.height);
  const int jx = cell(sx + t1 * dir.x, map.width), jy = cell(sy + t1 * dir.y, map.height);
  const double tdx = dir.x != 0.0 ? 1.0 / std::abs(dir.x) : 0.0;
  const double tdy = dir.y != 0.0 ? 1.0 / std::abs(dir.y) : 0.0;
  double tmx = dir.x > 0.0 ? t0 + (ix + 1 - ax) * tdx : dir.x < 0.0 ? t0 + (ax - ix) * tdx : kInf;
  double tmy = dir.y > 0.0 ? t0 + (iy + 1 - ay) * tdy : dir.y < 0.0 ? t0 + (ay - iy) * tdy : kInf;
  int nx = std::abs(jx - ix), ny = std::abs(jy - iy);
  const long w = map.width;
  const long dcx = jx > ix ? 1 : -1, dcy = jy > iy ? w : -w;
  const SiteCell* const cells = map.cells.data();
  long c = iy * w + ix;
  double t = t0;  // where the ray enters cell c
  for (int k = nx + ny; k > 0; --k) {
    if (cells[c] == SiteCell::occupied) return t * res;
    const bool xs = (ny == 0) | ((nx != 0) & (tmx < tmy));
    t = xs ? tmx : tmy;
    c += xs ? dcx : dcy;
    nx -= xs ? 1 : 0;
    ny -= xs ? 0 : 1;
    tmx += xs ? tdx : 0.0;
    tmy += xs ? 0.0 : tdy;
  }
  if (cells[c] == SiteCell::occupied) return std::min(t, t1) * res;
  return std::nullopt;
}

MapClearance map_clearance(const SiteMap& map, Vec2 p, double reach_m) {
  MapClearance best{kInf, -1, -1};
  if (map.width <= 0 || map.height <= 0 || !finite(p) || !(map.resolution_m > 0.0)) return best;
  const double res = map.resolution_m;
  const double ux = (p.x - map.origin_x_m) / res, uy = (p.y - map.origin_y_m) / res;
  const double reach = std::min(reach_m / res, 1e6);  // cells
  if (!(reach >= 0.0)) return best;
  const auto cx = static_cast<long>(std::floor(ux)), cy = static_cast<long>(std::floor(uy));
  const auto visit = [&](long ix, long iy) {
    if (ix < 0 || iy < 0 || ix >= map.width || iy >= map.height) return;
    const int i = static_cast<int>(ix), j = static_cast<int>(iy);
    if (!occupied(map, i, j)) return;
    const auto x0 = static_cast<double>(ix), y0 = static_cast<double>(iy);
    double d = std::hypot(gap(ux, x0, x0 + 1.0), gap(uy, y0, y0 + 1.0));
    if (d == 0.0)  // inside: minus the depth into the cell
      d = -std::min({ux - x0, x0 + 1.0 - ux, uy - y0, y0 + 1.0 - uy});
    if (d * res < best.distance_m && d <= reach) best = {d * res, i, j};
  };
  // Ring k holds the cells at Chebyshev distance k from p's cell; every point of them is at
  // least (k - 1) cells from p, so the search ends once that exceeds the best or the reach.
  for (long k = 0; static_cast<double>(k - 1) <= reach; ++k) {
    if (static_cast<double>(k - 1) * res > best.distance_m) break;
    if (k == 0) {
      visit(cx, cy);
      continue;
    }
    for (long d = -k; d <= k; ++d) {
      visit(cx + d, cy - k);
      visit(cx + d, cy + k);
    }
    for (long d = -k + 1; d <= k - 1; ++d) {
      visit(cx - k, cy + d);
      visit(cx + k, cy + d);
    }
  }
  return best;
}

}  // namespace agv
