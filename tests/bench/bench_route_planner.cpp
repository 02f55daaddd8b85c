// Route planner cost on a generated warehouse: the one-time preparation of a map and the plan
// per query. Target (docs/benchmarks.md, "Route planner"): 300 m × 200 m at 5 cm (24 M cells),
// corner to corner, <= 100 ms per plan on one core.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "control/route_map.hpp"
#include "control/route_planner.hpp"

namespace {

using agv::SiteCell;
using agv::Vec2;

constexpr double kResolution = 0.05;
constexpr int kWidth = 6000, kHeight = 4000;  // 300 m × 200 m
constexpr double kFootprint = 0.8;            // leader body 0.3 m + formation extent 0.5 m

/// A 300 m × 200 m warehouse: 0.2 m outer walls; blocks of 30 m racks, 1.2 m deep, along x with
/// 3 m aisles between them and 4 m cross aisles between blocks; a wall across the middle of the
/// west half with two 3 m doors; a closed 40 m × 30 m office room in the north-east; an unscanned
/// (unknown) 20 m × 20 m patch in the south-east.
class Warehouse {
 public:
  Warehouse() : cells_(static_cast<std::size_t>(kWidth) * kHeight, SiteCell::free) {
    const auto m = [](double metres) { return static_cast<int>(metres / kResolution); };
    fill(0, 0, kWidth, m(0.2));
    fill(0, kHeight - m(0.2), kWidth, kHeight);
    fill(0, 0, m(0.2), kHeight);
    fill(kWidth - m(0.2), 0, kWidth, kHeight);
    for (double x = 8.0; x + 30.0 <= 292.0; x += 34.0)     // blocks of racks
      for (double y = 8.0; y + 1.2 <= 192.0; y += 4.2) {   // rack, then a 3 m aisle
        if (y > 98.0 && y < 104.0 && x < 150.0) continue;  // room for the wall
        fill(m(x), m(y), m(x + 30.0), m(y + 1.2));
      }
    fill(0, m(100.0), m(150.0), m(100.4));  // the wall, doors at x = 40 m and 110 m
    fill(m(40.0), m(100.0), m(43.0), m(100.4), SiteCell::free);
    fill(m(110.0), m(100.0), m(113.0), m(100.4), SiteCell::free);
    fill(m(250.0), m(165.0), m(290.0), m(195.0));  // offices: a closed room, 0.2 m walls
    fill(m(250.2), m(165.2), m(289.8), m(194.8), SiteCell::free);
    fill(m(270.0), m(10.0), m(290.0), m(30.0), SiteCell::unknown);  // unscanned
  }
  agv::SiteGridView view() const { return {cells_, kWidth, kHeight, kResolution, {0.0, 0.0}}; }

 private:
  void fill(int x0, int y0, int x1, int y1, SiteCell c = SiteCell::occupied) {
    for (int y = std::max(0, y0); y < std::min(kHeight, y1); ++y)
      std::fill_n(cells_.begin() + static_cast<std::ptrdiff_t>(y) * kWidth + std::max(0, x0),
                  std::min(kWidth, x1) - std::max(0, x0), c);
  }
  std::vector<SiteCell> cells_;
};

const Warehouse& warehouse() {
  static const Warehouse w;
  return w;
}

agv::RouteMapParams params() {
  agv::RouteMapParams p;
  p.footprint_radius_m = kFootprint;
  return p;
}

const agv::RouteMap& prepared() {
  static const agv::RouteMap map = agv::RouteMap::prepare(warehouse().view(), params());
  return map;
}

/// Once per map: inflation (distance transform), the pyramid and the regions.
void BM_RouteMapPrepare(benchmark::State& state) {
  const Warehouse& w = warehouse();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const agv::RouteMap map = agv::RouteMap::prepare(w.view(), params());
    bytes = map.memory_bytes();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["bytes_per_cell"] = static_cast<double>(bytes) / (double(kWidth) * kHeight);
}
BENCHMARK(BM_RouteMapPrepare)->Unit(benchmark::kMillisecond)->Iterations(3);

/// Per query on the prepared map, from `start` through `waypoints`.
void plan(benchmark::State& state, Vec2 start, const std::vector<Vec2>& waypoints) {
  const agv::RouteMap& map = prepared();
  const agv::RoutePlannerParams p;
  agv::RouteResult r;
  for (auto _ : state) {
    r = agv::plan_route(map, p, {start.x, start.y, 0.0}, waypoints);
    // A pointer, not the double length_m: under GCC, DoNotOptimize's "+m,r" constraint can
    // leave a wrong value in a double (length_m then read as garbage).
    benchmark::DoNotOptimize(r.route.points.data());
  }
  state.SetLabel(r.ok() ? "ok" : to_string(r.error));
  state.counters["length_m"] = r.route.length_m;
  state.counters["points"] = static_cast<double>(r.route.points.size());
  state.counters["stops"] = static_cast<double>(r.route.stops.size());
}

void BM_RoutePlanCornerToCorner(benchmark::State& state) {
  plan(state, {1.5, 1.5}, {{298.5, 198.5}});
}
BENCHMARK(BM_RoutePlanCornerToCorner)->Unit(benchmark::kMillisecond);

/// The other diagonal, through the wall's western door and back east: four legs.
void BM_RoutePlanViaPoints(benchmark::State& state) {
  plan(state, {1.5, 198.5}, {{41.5, 102.0}, {150.0, 61.1}, {200.0, 149.3}, {298.5, 1.5}});
}
BENCHMARK(BM_RoutePlanViaPoints)->Unit(benchmark::kMillisecond);

/// A goal 0.1 m inside the edge of an aisle's free band: its 0.4 m search cell is not all free,
/// so the leg joins the coarse level at a free cell nearby.
void BM_RoutePlanNearRack(benchmark::State& state) { plan(state, {1.5, 1.5}, {{150.0, 61.7}}); }
BENCHMARK(BM_RoutePlanNearRack)->Unit(benchmark::kMillisecond);

/// A goal inside the closed office room: answered by the regions, without a search.
void BM_RoutePlanUnreachable(benchmark::State& state) { plan(state, {1.5, 1.5}, {{270.0, 180.0}}); }
BENCHMARK(BM_RoutePlanUnreachable)->Unit(benchmark::kMicrosecond);

}  // namespace
