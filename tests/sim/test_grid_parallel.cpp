// OccupancyGrid::insert_scans on a pool: the same cells, bit for bit, as insert_scan in order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "sim/occupancy_grid.hpp"
#include "sim/worker_pool.hpp"
#include "tests/sim/scan_fixture.hpp"

namespace agv {
namespace {

/// Random scans: origins clustered (so many reach across the bands' cuts), some near or past
/// the bounds, ranges with no-returns, invalid readings and skipped beams.
std::vector<TestScan> random_scans(std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> cx(-1.0, 21.0), cy(-1.0, 13.0), near(-2.0, 2.0);
  std::uniform_real_distribution<double> r(0.0, 5.0), u(0.0, 1.0), th(-kPi, kPi);
  std::vector<TestScan> out;
  const Vec2 centre{cx(rng), cy(rng)};
  for (int k = 0; k < count; ++k) {
    TestScan s;
    s.origin = k % 3 == 0 ? Vec2{cx(rng), cy(rng)} : centre + Vec2{near(rng), near(rng)};
    s.heading = th(rng);
    for (int b = 0; b < 180; ++b) {
      s.angles.push_back(-kPi + b * (2.0 * kPi / 180));
      const double p = u(rng);
      s.ranges.push_back(p < 0.2    ? std::numeric_limits<double>::quiet_NaN()
                         : p < 0.22 ? -1.0
                                    : r(rng));
      s.skip.push_back(u(rng) < 0.05 ? 1 : 0);
    }
    out.push_back(std::move(s));
  }
  return out;
}

void expect_same_grid(const OccupancyGrid& a, const OccupancyGrid& b, const char* what) {
  ASSERT_EQ(a.width(), b.width());
  EXPECT_EQ(a.known_cell_count(), b.known_cell_count()) << what;
  EXPECT_EQ(a.dirty_cell_count(), b.dirty_cell_count()) << what;
  EXPECT_EQ(a.revision(), b.revision()) << what;
  int differ = 0;
  for (int iy = 0; iy < a.height(); ++iy)
    for (int ix = 0; ix < a.width(); ++ix)
      if (a.log_odds({ix, iy}) != b.log_odds({ix, iy})) ++differ;
  EXPECT_EQ(differ, 0) << what;
  const GridView va = a.view(), vb = b.view();
  const auto cells = static_cast<std::size_t>(va.width) * static_cast<std::size_t>(va.height);
  EXPECT_TRUE(std::equal(va.certainty, va.certainty + cells, vb.certainty)) << what;
}

void check(const GridParams& params, const char* what) {
  const Bounds bounds{0.0, 0.0, 20.0, 12.0};
  OccupancyGrid serial(bounds, params);
  std::vector<std::unique_ptr<OccupancyGrid>> banded;
  std::vector<std::unique_ptr<WorkerPool>> pools;
  for (unsigned t : {2u, 3u, 4u}) {
    banded.push_back(std::make_unique<OccupancyGrid>(bounds, params));
    pools.push_back(std::make_unique<WorkerPool>(t));
  }
  std::mt19937_64 rng(5);
  for (int batch = 0; batch < 12; ++batch) {
    const std::vector<TestScan> scans = random_scans(rng, 1 + batch * 5);
    std::vector<ScanInsert> inserts;
    for (const TestScan& s : scans) inserts.push_back(s.insert());
    for (const ScanInsert& s : inserts) serial.insert_scan(s);
    for (std::size_t g = 0; g < banded.size(); ++g)
      banded[g]->insert_scans(inserts, pools[g].get());
  }
  for (const auto& g : banded) expect_same_grid(serial, *g, what);
  EXPECT_GT(serial.known_cell_count(), 10000u) << "the scans should have reached most cells";
  serial.sync_octomap();
  for (const auto& g : banded) {
    g->sync_octomap();
    EXPECT_EQ(serial.octomap_leaf_count(), g->octomap_leaf_count()) << what;
    EXPECT_EQ(serial.octomap_node_count(), g->octomap_node_count()) << what;
    for (double x = 0.025; x < 20.0; x += 0.35)
      for (double y = 0.025; y < 12.0; y += 0.35)
        EXPECT_EQ(serial.octomap_probability({x, y}), g->octomap_probability({x, y})) << what;
  }
}

TEST(GridInsertScans, BandsGiveTheSerialCellsBitForBit) {
  GridParams p;
  p.resolution_m = 0.05;
  check(p, "templates + dedupe (default)");
}

TEST(GridInsertScans, ExactTraversalAndNoDedupeToo) {
  GridParams exact;
  exact.ray_templates = false;
  check(exact, "exact traversal");
  GridParams per_visit;
  per_visit.dedupe_per_scan = false;
  check(per_visit, "no dedupe");
}

TEST(GridInsertScans, NoPoolOrOneThreadIsTheSerialLoop) {
  const Bounds bounds{0.0, 0.0, 20.0, 12.0};
  OccupancyGrid a(bounds, {}), b(bounds, {}), c(bounds, {});
  WorkerPool one(1);
  std::mt19937_64 rng(9);
  const auto scans = random_scans(rng, 30);
  std::vector<ScanInsert> inserts;
  for (const TestScan& s : scans) inserts.push_back(s.insert());
  for (const ScanInsert& s : inserts) a.insert_scan(s);
  b.insert_scans(inserts, nullptr);
  c.insert_scans(inserts, &one);
  expect_same_grid(a, b, "no pool");
  expect_same_grid(a, c, "one thread");
  b.insert_scans({}, nullptr);  // nothing to do
  expect_same_grid(a, b, "empty batch");
}

}  // namespace
}  // namespace agv
