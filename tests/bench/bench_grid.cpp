// Shared occupancy grid: OctoMap ray-cast insertion vs the dense 2D path, OctoMap sync, and the
// VFH+ window read. Numbers and the decision they support: docs/benchmarks.md.
#include <benchmark/benchmark.h>
#include <octomap/octomap.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "sim/occupancy_grid.hpp"
#include "tests/sim/scan_fixture.hpp"

namespace agv {
namespace {

constexpr double kRes = 0.05;
constexpr double kMaxRange = 4.0;
constexpr int kBeams = 360;
// A 10 m × 6 m room, walls on its edges; the grid covers it with 0.5 m to spare.
constexpr double kRoomX = 10.0, kRoomY = 6.0;
const Bounds kBounds{-0.5, -0.5, kRoomX + 0.5, kRoomY + 0.5};
constexpr float kSliceZ = static_cast<float>(kRes / 2);  // centre of the z = 0 slice

TestScan room_scan(Vec2 o, double heading) {
  return room_scan(o, heading, 0.0, 0.0, kRoomX, kRoomY, kMaxRange, kBeams);
}

// Eight poses spread over the room; a persistent map cycles through them so that the cells are
// not all saturated at their clamps (which would make OctoMap's early abort look too good).
const std::vector<TestScan>& scans() {
  static const std::vector<TestScan> s = [] {
    const Vec2 poses[] = {{2.0, 1.5}, {3.0, 3.0}, {5.0, 2.0}, {7.0, 4.0},
                          {8.0, 3.0}, {4.0, 4.5}, {6.0, 1.0}, {9.0, 5.0}};
    std::vector<TestScan> v;
    double h = 0.0;
    for (const Vec2 p : poses) v.push_back(room_scan(p, h += 0.7));
    return v;
  }();
  return s;
}

void configure(octomap::OcTree& t) {
  const GridParams p;
  t.setProbHit(p.prob_hit);
  t.setProbMiss(p.prob_miss);
  t.setClampingThresMin(p.clamp_min);
  t.setClampingThresMax(p.clamp_max);
  t.setOccupancyThres(p.occupied_threshold);
}

octomap::point3d world(Vec2 p) {
  return {static_cast<float>(p.x), static_cast<float>(p.y), kSliceZ};
}

octomap::point3d beam_end(const TestScan& s, std::size_t i, double len) {
  const double th = s.heading + s.angles[i];
  return world({s.origin.x + len * std::cos(th), s.origin.y + len * std::sin(th)});
}

// All beams as one cloud; a no-return beam is a point past max range, which insertPointCloud
// (maxrange = 4) inserts as free space up to 4 m only.
octomap::Pointcloud cloud_all(const TestScan& s) {
  octomap::Pointcloud pc;
  for (std::size_t i = 0; i < s.ranges.size(); ++i)
    pc.push_back(beam_end(s, i, std::isnan(s.ranges[i]) ? 2.0 * kMaxRange : s.ranges[i]));
  return pc;
}
octomap::Pointcloud cloud_returns(const TestScan& s) {
  octomap::Pointcloud pc;
  for (std::size_t i = 0; i < s.ranges.size(); ++i)
    if (!std::isnan(s.ranges[i])) pc.push_back(beam_end(s, i, s.ranges[i]));
  return pc;
}

void set_scan_counters(benchmark::State& state) {
  const auto& s = scans();
  int returns = 0;
  for (const auto& x : s) returns += x.returns();
  state.counters["beams"] = kBeams;
  state.counters["returns"] = static_cast<double>(returns) / static_cast<double>(s.size());
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

// (a1) OctoMap alone, the way the library is meant to be fed: insertPointCloud with maxrange.
// `fresh` = into an empty tree (first sight of the room), else into a persistent tree.
void BM_GridOctomapInsertPointCloud(benchmark::State& state) {
  const bool fresh = state.range(0) != 0;
  std::vector<octomap::Pointcloud> clouds;
  for (const auto& s : scans()) clouds.push_back(cloud_all(s));
  auto tree = std::make_unique<octomap::OcTree>(kRes);
  configure(*tree);
  std::size_t k = 0;
  for (auto _ : state) {
    if (fresh) {
      state.PauseTiming();
      tree = std::make_unique<octomap::OcTree>(kRes);
      configure(*tree);
      state.ResumeTiming();
    }
    const auto& s = scans()[k % scans().size()];
    tree->insertPointCloud(clouds[k % clouds.size()], world(s.origin), kMaxRange);
    ++k;
  }
  state.counters["leaves"] = static_cast<double>(tree->getNumLeafNodes());
  set_scan_counters(state);
}
BENCHMARK(BM_GridOctomapInsertPointCloud)
    ->ArgName("fresh")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMicrosecond);

// (a2) OctoMap alone, returns through insertPointCloud, no-return beams as free-only rays
// (computeRayKeys + updateNode(free)), as STYLE.md says they must be inserted. Persistent tree.
void BM_GridOctomapReturnsPlusFreeRays(benchmark::State& state) {
  std::vector<octomap::Pointcloud> clouds;
  for (const auto& s : scans()) clouds.push_back(cloud_returns(s));
  octomap::OcTree tree(kRes);
  configure(tree);
  octomap::KeyRay ray;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& s = scans()[k % scans().size()];
    const octomap::point3d o = world(s.origin);
    tree.insertPointCloud(clouds[k % clouds.size()], o, kMaxRange);
    for (std::size_t i = 0; i < s.ranges.size(); ++i) {
      if (!std::isnan(s.ranges[i])) continue;
      if (tree.computeRayKeys(o, beam_end(s, i, kMaxRange), ray))
        for (const auto& key : ray) tree.updateNode(key, false);
    }
    ++k;
  }
  set_scan_counters(state);
}
BENCHMARK(BM_GridOctomapReturnsPlusFreeRays)->Unit(benchmark::kMicrosecond);

// (b) The dense path: insert_scan for the same scans. Args: fresh, dedupe.
void BM_GridDenseInsertScan(benchmark::State& state) {
  const bool fresh = state.range(0) != 0;
  GridParams p;
  p.dedupe_per_scan = state.range(1) != 0;
  auto grid = std::make_unique<OccupancyGrid>(kBounds, p);
  std::vector<ScanInsert> ins;
  for (const auto& s : scans()) ins.push_back(s.insert());
  std::size_t k = 0;
  for (auto _ : state) {
    if (fresh) {
      state.PauseTiming();
      grid = std::make_unique<OccupancyGrid>(kBounds, p);
      state.ResumeTiming();
    }
    grid->insert_scan(ins[k % ins.size()]);
    ++k;
  }
  state.counters["known_cells"] = static_cast<double>(grid->known_cell_count());
  set_scan_counters(state);
}
BENCHMARK(BM_GridDenseInsertScan)
    ->ArgNames({"fresh", "dedupe"})
    ->Args({1, 1})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({0, 0})
    ->Unit(benchmark::kMicrosecond);

// (c) sync_octomap after one scan's changes. fresh = first scan into an empty tree (every
// touched cell is a new voxel); else a warmed-up map (8 scans synced) and one scan from a
// random pose in the room, the steady state of a running simulation.
void BM_GridSyncOctomap(benchmark::State& state) {
  const bool fresh = state.range(0) != 0;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0.5, kRoomX - 0.5), uy(0.5, kRoomY - 0.5),
      uh(-kPi, kPi);
  auto grid = std::make_unique<OccupancyGrid>(kBounds, GridParams{});
  if (!fresh) {
    for (const auto& s : scans()) grid->insert_scan(s.insert());
    grid->sync_octomap();
  }
  double dirty = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    if (fresh) {
      grid = std::make_unique<OccupancyGrid>(kBounds, GridParams{});
      grid->insert_scan(scans()[0].insert());
    } else {
      const TestScan s = room_scan({ux(rng), uy(rng)}, uh(rng));
      grid->insert_scan(s.insert());
    }
    dirty += static_cast<double>(grid->dirty_cell_count());
    state.ResumeTiming();
    grid->sync_octomap();
  }
  state.counters["dirty_cells"] = benchmark::Counter(dirty, benchmark::Counter::kAvgIterations);
  state.counters["leaves"] = static_cast<double>(grid->octomap_leaf_count());
}
BENCHMARK(BM_GridSyncOctomap)->ArgName("fresh")->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

// (c') How sync writes OctoMap: setNodeValue per dirty cell with lazy_eval and one
// updateInnerOccupancy (what sync_octomap does) vs eager setNodeValue (16 ancestors per cell).
// The tree holds the warmed-up room (24k leaves); the first max_cells cells of one scan are
// rewritten each iteration.
void BM_GridOctomapSetNodeValue(benchmark::State& state) {
  const bool lazy = state.range(0) != 0;
  const auto max_cells = static_cast<std::size_t>(state.range(1));
  OccupancyGrid grid(kBounds, GridParams{});
  for (const auto& s : scans()) grid.insert_scan(s.insert());
  octomap::OcTree tree(kRes);
  configure(tree);
  struct Cell {
    octomap::OcTreeKey key;
    float lo;
  };
  std::vector<Cell> all, one_scan;
  OccupancyGrid single(kBounds, GridParams{});
  single.insert_scan(scans()[2].insert());
  for (int iy = 0; iy < grid.height(); ++iy) {
    for (int ix = 0; ix < grid.width(); ++ix) {
      const Vec2 c = grid.cell_center({ix, iy});
      const auto lo = grid.log_odds({ix, iy});
      const octomap::OcTreeKey key = tree.coordToKey(world(c));
      if (lo) all.push_back({key, *lo});
      if (const auto l1 = single.log_odds({ix, iy})) one_scan.push_back({key, *l1});
    }
  }
  if (one_scan.size() > max_cells) one_scan.resize(max_cells);
  for (const Cell& c : all) tree.setNodeValue(c.key, c.lo, true);
  tree.updateInnerOccupancy();
  float jitter = 0.0f;
  for (auto _ : state) {
    jitter = jitter == 0.0f ? 0.01f : 0.0f;  // a real change each time
    for (const Cell& c : one_scan) tree.setNodeValue(c.key, c.lo + jitter, lazy);
    if (lazy) tree.updateInnerOccupancy();
  }
  state.counters["cells"] = static_cast<double>(one_scan.size());
  state.counters["leaves"] = static_cast<double>(tree.getNumLeafNodes());
}
BENCHMARK(BM_GridOctomapSetNodeValue)
    ->ArgNames({"lazy", "max_cells"})
    ->ArgsProduct({{1, 0}, {100, 1000, 100000}})
    ->Unit(benchmark::kMicrosecond);

// (d) What one VFH+ call reads: view() and the 161 × 161 active window (2·4 m / 0.05 m + 1)
// around the vehicle, clipped to the grid.
void BM_GridViewWindow161(benchmark::State& state) {
  OccupancyGrid grid(kBounds, GridParams{});
  for (const auto& s : scans()) grid.insert_scan(s.insert());
  const auto centre = grid.cell_of({5.0, 3.0});
  constexpr int kHalf = 80;
  for (auto _ : state) {
    const GridView v = grid.view();
    float sum = 0.0f;
    for (int iy = centre->iy - kHalf; iy <= centre->iy + kHalf; ++iy)
      for (int ix = centre->ix - kHalf; ix <= centre->ix + kHalf; ++ix)
        if (v.contains(ix, iy)) sum += v.at(ix, iy) * v.at(ix, iy);
    benchmark::DoNotOptimize(sum);
  }
  state.counters["cells"] = 161.0 * 161.0;
}
BENCHMARK(BM_GridViewWindow161)->Unit(benchmark::kMicrosecond);

// (d') The same window read cell by cell from OctoMap (search per cell), for comparison.
void BM_GridOctomapWindow161(benchmark::State& state) {
  OccupancyGrid grid(kBounds, GridParams{});
  for (const auto& s : scans()) grid.insert_scan(s.insert());
  grid.sync_octomap();
  const Vec2 c{5.025, 3.025};  // cell centres, not edges
  for (auto _ : state) {
    double sum = 0.0;
    for (int dy = -80; dy <= 80; ++dy)
      for (int dx = -80; dx <= 80; ++dx)
        sum += grid.octomap_probability({c.x + dx * kRes, c.y + dy * kRes});
    benchmark::DoNotOptimize(sum);
  }
  state.counters["cells"] = 161.0 * 161.0;
}
BENCHMARK(BM_GridOctomapWindow161)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace agv
