#include "control/route_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace agv {

namespace {

/// Largest footprint radius accepted, in cells: the column distances are 16-bit.
constexpr double kMaxRadiusCells = 30000.0;

std::size_t index(int x, int y, int width) {
  return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
         static_cast<std::size_t>(x);
}

bool is_obstacle(SiteCell c, UnknownCells unknown) {
  return c == SiteCell::occupied || (c == SiteCell::unknown && unknown == UnknownCells::occupied);
}

/// Per cell, the distance in cells to the nearest obstacle cell of its own column, at most
/// `cap`. With `border` the rows just below and above the map count as obstacles. Two sweeps
/// over whole rows, so memory is read in order.
std::vector<std::uint16_t> column_distances(const SiteGridView& grid, UnknownCells unknown,
                                            std::uint16_t cap, bool border) {
  const int w = grid.width, h = grid.height;
  std::vector<std::uint16_t> d(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  const auto step = [cap](std::uint16_t v) {
    return static_cast<std::uint16_t>(std::min<int>(cap, v + 1));
  };
  const std::uint16_t beyond = border ? std::uint16_t{0} : cap;  // the row outside the map
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = index(x, y, w);
      const std::uint16_t below = y == 0 ? beyond : d[i - static_cast<std::size_t>(w)];
      d[i] = is_obstacle(grid.cells[i], unknown) ? std::uint16_t{0} : step(below);
    }
  }
  for (int y = h - 1; y >= 0; --y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = index(x, y, w);
      const std::uint16_t above = y == h - 1 ? beyond : d[i + static_cast<std::size_t>(w)];
      d[i] = std::min(d[i], step(above));
    }
  }
  return d;
}

/// Scratch of the 1D lower envelope of parabolas, sized once per row length.
struct Envelope {
  std::vector<int> apex;       ///< v: the parabolas on the envelope
  std::vector<double> bounds;  ///< z: where each takes over
  std::vector<double> f;       ///< the sampled function (squared column distances)
};

/// Squared distance transform of one row: out[x] = min_q (x − q)² + f[q] (Felzenszwalb and
/// Huttenlocher's algorithm 1, O(n)).
void distance_transform_1d(Envelope& e, std::span<double> out) {
  const int n = static_cast<int>(out.size());
  const auto key = [&e](int q) { return e.f[static_cast<std::size_t>(q)] + double(q) * q; };
  const auto at = [](auto& v, int i) -> auto& { return v[static_cast<std::size_t>(i)]; };
  int k = 0;
  e.apex[0] = 0;
  e.bounds[0] = -std::numeric_limits<double>::infinity();
  e.bounds[1] = std::numeric_limits<double>::infinity();
  for (int q = 1; q < n; ++q) {
    double s = 0.0;
    for (;;) {  // bounds[0] = −∞ ends the loop: s is finite

      const int v = at(e.apex, k);
      s = (key(q) - key(v)) / (2.0 * (q - v));
      if (s > at(e.bounds, k)) break;
      --k;
    }
    ++k;
    at(e.apex, k) = q;
    at(e.bounds, k) = s;
    at(e.bounds, k + 1) = std::numeric_limits<double>::infinity();
  }
  k = 0;
  for (int x = 0; x < n; ++x) {
    while (e.bounds[static_cast<std::size_t>(k) + 1] < x) ++k;
    const int v = e.apex[static_cast<std::size_t>(k)];
    out[static_cast<std::size_t>(x)] = double(x - v) * (x - v) + e.f[static_cast<std::size_t>(v)];
  }
}

/// Level i + 1 from level i: a cell is free when its (up to) four children exist and are free.
ClearGrid coarsen(const ClearGrid& fine) {
  ClearGrid c;
  c.factor = fine.factor * 2;
  c.width = (fine.width + 1) / 2;
  c.height = (fine.height + 1) / 2;
  c.free.assign(static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height), 0);
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      const bool all = fine.is_free(2 * x, 2 * y) && fine.is_free(2 * x + 1, 2 * y) &&
                       fine.is_free(2 * x, 2 * y + 1) && fine.is_free(2 * x + 1, 2 * y + 1);
      c.free[index(x, y, c.width)] = all ? 1 : 0;
    }
  }
  return c;
}

std::string validate_grid(const SiteGridView& g) {
  if (g.width <= 0 || g.height <= 0) return "site grid: width and height must be positive";
  if (static_cast<double>(g.width) * g.height > RouteMapParams::kMaxCells)
    return "site grid: more than 2^28 cells";
  if (g.cells.size() != static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height))
    return "site grid: cells must hold width * height values";
  if (!(g.resolution_m > 0.0) || !std::isfinite(g.resolution_m))
    return "site grid: resolution_m must be positive";
  if (!std::isfinite(g.origin_m.x) || !std::isfinite(g.origin_m.y))
    return "site grid: origin_m must be finite";
  return {};
}

/// Finds the root of run `i` (path halving).
std::uint32_t find_root(std::vector<std::uint32_t>& parent, std::uint32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

}  // namespace

std::string RouteMapParams::validate() const {
  if (!(footprint_radius_m >= 0.0) || !std::isfinite(footprint_radius_m))
    return "footprint_radius_m must be finite and >= 0";
  if (!(coarse_cell_m >= 0.0) || !std::isfinite(coarse_cell_m))
    return "coarse_cell_m must be finite and >= 0";
  return {};
}

ClearGrid inflate_obstacles(const SiteGridView& grid, const RouteMapParams& params) {
  const int w = grid.width, h = grid.height;
  // Free when the centre distance d >= r + √2/2 (cells): every point of the cell keeps r.
  const double reach = params.footprint_radius_m / grid.resolution_m + std::sqrt(0.5);
  const double reach2 = reach * reach;
  // Column distances beyond `reach` only matter as "far enough": capping them keeps 16 bits.
  const auto cap = static_cast<std::uint16_t>(std::min(65535.0, std::ceil(reach) + 1.0));
  const bool border = params.unknown == UnknownCells::occupied;  // outside the map is unknown
  const std::vector<std::uint16_t> column = column_distances(grid, params.unknown, cap, border);
  ClearGrid out;
  out.width = w;
  out.height = h;
  out.free.assign(column.size(), 0);
  Envelope e{std::vector<int>(static_cast<std::size_t>(w)),
             std::vector<double>(static_cast<std::size_t>(w) + 1),
             std::vector<double>(static_cast<std::size_t>(w))};
  std::vector<double> row(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double d = column[index(x, y, w)];
      e.f[static_cast<std::size_t>(x)] = d * d;
    }
    distance_transform_1d(e, row);
    for (int x = 0; x < w; ++x) {
      double d2 = row[static_cast<std::size_t>(x)];
      if (border) d2 = std::min({d2, double(x + 1) * (x + 1), double(w - x) * (w - x)});
      out.free[index(x, y, w)] = d2 >= reach2 ? 1 : 0;
    }
  }
  return out;
}

RouteMap RouteMap::prepare(const SiteGridView& grid, const RouteMapParams& params) {
  RouteMap m;
  m.params_ = params;
  m.problem_ = validate_grid(grid);
  if (m.problem_.empty()) m.problem_ = params.validate();
  if (m.problem_.empty() && params.footprint_radius_m / grid.resolution_m > kMaxRadiusCells)
    m.problem_ = "footprint_radius_m must be at most 30000 cells";
  if (!m.problem_.empty()) return m;
  m.resolution_ = grid.resolution_m;
  m.origin_ = grid.origin_m;
  m.levels_.push_back(inflate_obstacles(grid, params));
  while (static_cast<int>(m.levels_.size()) <= RouteMapParams::kMaxLevel &&
         2.0 * m.levels_.back().factor * grid.resolution_m <= params.coarse_cell_m * (1 + 1e-9) &&
         m.levels_.back().width > 1 && m.levels_.back().height > 1) {
    m.levels_.push_back(coarsen(m.levels_.back()));
  }
  m.label_regions();
  return m;
}

void RouteMap::label_regions() {
  const ClearGrid& g = levels_.front();
  runs_.clear();
  row_runs_.assign(static_cast<std::size_t>(g.height) + 1, 0);
  std::vector<std::uint32_t> parent;
  std::size_t previous = 0;  // first run of the row below
  for (int y = 0; y < g.height; ++y) {
    const std::size_t first = runs_.size();
    row_runs_[static_cast<std::size_t>(y)] = first;
    for (int x = 0; x < g.width;) {
      if (!g.is_free(x, y)) {
        ++x;
        continue;
      }
      const int begin = x;
      while (x < g.width && g.is_free(x, y)) ++x;
      const auto id = static_cast<std::uint32_t>(runs_.size());
      runs_.push_back({begin, x, id});
      parent.push_back(id);
      // Union with every run of the row below that shares a column (4-connectivity). The last
      // of them may also touch the next run of this row, so `previous` stops before it.
      while (previous < first && runs_[previous].x_end <= begin) ++previous;
      for (std::size_t j = previous; j < first && runs_[j].x_begin < x; ++j) {
        const std::uint32_t a = find_root(parent, id), b = find_root(parent, runs_[j].region);
        parent[std::max(a, b)] = std::min(a, b);
      }
    }
    previous = first;
  }
  row_runs_.back() = runs_.size();
  for (Run& r : runs_) r.region = find_root(parent, r.region) + 1;  // 0 = not clear
}

bool RouteMap::on_map(Vec2 world) const {
  if (levels_.empty()) return false;
  const Vec2 c = to_cells(world);
  return c.x >= 0.0 && c.y >= 0.0 && c.x < levels_.front().width && c.y < levels_.front().height;
}

bool RouteMap::is_clear(Vec2 world) const {
  if (!on_map(world)) return false;
  const Vec2 c = to_cells(world);
  return levels_.front().is_free(static_cast<int>(c.x), static_cast<int>(c.y));
}

std::uint32_t RouteMap::region(Vec2 world) const {
  if (!is_clear(world)) return 0;
  const Vec2 c = to_cells(world);
  const int x = static_cast<int>(c.x), y = static_cast<int>(c.y);
  const auto first =
      runs_.begin() + static_cast<std::ptrdiff_t>(row_runs_[static_cast<std::size_t>(y)]);
  const auto last =
      runs_.begin() + static_cast<std::ptrdiff_t>(row_runs_[static_cast<std::size_t>(y) + 1]);
  const auto it =
      std::upper_bound(first, last, x, [](int v, const Run& r) { return v < r.x_begin; });
  return it == first ? 0 : std::prev(it)->region;
}

std::size_t RouteMap::memory_bytes() const {
  std::size_t bytes =
      sizeof(*this) + runs_.size() * sizeof(Run) + row_runs_.size() * sizeof(std::size_t);
  for (const ClearGrid& g : levels_) bytes += sizeof(g) + g.free.size();
  return bytes;
}

}  // namespace agv
