#include "sim/occupancy_grid.hpp"

#include <gtest/gtest.h>
#include <octomap/octomap.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "tests/sim/scan_fixture.hpp"

namespace agv {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Closed forms with OctoMap's defaults (hit 0.7, miss 0.4, clamp [0.12, 0.97]): after n equal
// updates p = P^n / (P^n + (1-P)^n) until the clamp binds.
constexpr double kOneMiss = 0.4;
constexpr double kOneHit = 0.7;
constexpr double kTol = 1e-6;  // log-odds are float, as in OctoMap

// 4 m × 2 m at 0.1 m: 40 × 20 cells, origin (0, 0). Points at cell centres avoid boundary ties.
Bounds small_bounds() { return {0.0, 0.0, 4.0, 2.0}; }
GridParams params_01() {
  GridParams p;
  p.resolution_m = 0.1;
  return p;
}

double p_at(const OccupancyGrid& g, int ix, int iy) {
  return g.probability(g.cell_center({ix, iy}));
}
bool known(const OccupancyGrid& g, int ix, int iy) { return g.log_odds({ix, iy}).has_value(); }

TEST(OccupancyGrid, GeometrySnapsBoundsToResolution) {
  OccupancyGrid g(Bounds{-10, -10, 10, 10}, GridParams{});  // 20 m / 0.05 m = 400 cells
  EXPECT_EQ(g.width(), 400);
  EXPECT_EQ(g.height(), 400);
  EXPECT_DOUBLE_EQ(g.origin().x, -10.0);
  EXPECT_DOUBLE_EQ(g.origin().y, -10.0);
  // 0.02 snaps down to 0 and 1.01 up to 1.05: 21 × 20 cells of 0.05 m.
  OccupancyGrid h(Bounds{0.02, 0.0, 1.01, 1.0}, GridParams{});
  EXPECT_EQ(h.width(), 21);
  EXPECT_EQ(h.height(), 20);
  EXPECT_DOUBLE_EQ(h.origin().x, 0.0);
}

TEST(OccupancyGrid, SingleBeamHitMarksEndOccupiedAndPathFree) {
  OccupancyGrid g(small_bounds(), params_01());
  // Origin (0.25, 1.05) is cell (2, 10); the hit at 1 m is x = 1.25, cell (12, 10).
  TestScan s{{0.25, 1.05}, 0.0, {1.0}, {0.0}, {}, 4.0};
  g.insert_scan(s.insert());
  for (int ix = 2; ix <= 11; ++ix) EXPECT_NEAR(p_at(g, ix, 10), kOneMiss, kTol) << ix;
  EXPECT_NEAR(p_at(g, 12, 10), kOneHit, kTol);
  for (int ix = 13; ix < 40; ++ix) EXPECT_FALSE(known(g, ix, 10)) << ix;  // beyond the hit
  for (int ix = 0; ix < 2; ++ix) EXPECT_FALSE(known(g, ix, 10));          // behind the origin
  for (int ix = 0; ix < 40; ++ix) {
    EXPECT_FALSE(known(g, ix, 9));
    EXPECT_FALSE(known(g, ix, 11));
  }
  EXPECT_EQ(g.known_cell_count(), 11u);
  EXPECT_DOUBLE_EQ(p_at(g, 20, 10), 0.5);  // unknown reads 0.5
  EXPECT_GT(g.probability({1.25, 1.05}), 0.5);
  EXPECT_LT(g.probability({0.75, 1.05}), 0.5);
}

TEST(OccupancyGrid, NoReturnMarksFreeUpToMaxRangeAndNothingOccupied) {
  // NaN, +inf and a range beyond max_range all mean "no return".
  for (const double r : {kNaN, kInf, 5.0}) {
    OccupancyGrid g(small_bounds(), params_01());
    TestScan s{{0.25, 1.05}, 0.0, {r}, {0.0}, {}, 1.0};
    g.insert_scan(s.insert());
    // Free up to the max-range point x = 1.25 (cell 12), which itself is left alone like
    // OctoMap's computeRayKeys; nothing is occupied.
    for (int ix = 2; ix <= 11; ++ix) EXPECT_NEAR(p_at(g, ix, 10), kOneMiss, kTol) << r << " " << ix;
    EXPECT_FALSE(known(g, 12, 10)) << r;
    EXPECT_EQ(g.known_cell_count(), 10u) << r;
    const GridView v = g.view();
    // Free cells carry no obstacle evidence: certainty exactly 0.
    for (int i = 0; i < v.width * v.height; ++i) EXPECT_EQ(v.certainty[i], 0.0f);
  }
}

TEST(OccupancyGrid, InvalidRangesAndAnglesAreIgnored) {
  OccupancyGrid g(small_bounds(), params_01());
  TestScan s{{0.25, 1.05}, 0.0, {0.0, -1.0, -kInf, 1.0}, {0.0, 0.0, 0.0, kNaN}, {}, 4.0};
  g.insert_scan(s.insert());
  EXPECT_EQ(g.known_cell_count(), 0u);
  EXPECT_EQ(g.revision(), 0u);
}

TEST(OccupancyGrid, RepeatedHitsClampAtClampMaxAndRevisionStopsWhenNothingChanges) {
  OccupancyGrid g(small_bounds(), params_01());
  TestScan s{{0.25, 1.05}, 0.0, {1.0}, {0.0}, {}, 4.0};
  std::uint64_t rev = g.revision();
  for (int n = 1; n <= 4; ++n) {
    g.insert_scan(s.insert());
    EXPECT_GT(g.revision(), rev);
    rev = g.revision();
  }
  // 4 hits: log-odds 4·ln(0.7/0.3) = 3.38919 < ln(0.97/0.03) = 3.47610, so not clamped yet:
  // p = 0.7^4 / (0.7^4 + 0.3^4) = 0.2401 / 0.2482 = 0.967365.
  EXPECT_NEAR(p_at(g, 12, 10), 0.967365, kTol);
  // 4 misses: p = 0.4^4 / (0.4^4 + 0.6^4) = 0.0256 / 0.1552 = 0.164948 (> clamp_min 0.12).
  EXPECT_NEAR(p_at(g, 5, 10), 0.164948, kTol);
  g.insert_scan(s.insert());
  EXPECT_GT(g.revision(), rev);
  rev = g.revision();
  // 5 hits: 4.23649 > 3.47610 → clamped to logodds(0.97): p = 0.97 exactly (to float);
  // 5 misses: -2.02733 < logodds(0.12) = -1.99243 → p = 0.12.
  EXPECT_NEAR(p_at(g, 12, 10), 0.97, kTol);
  EXPECT_NEAR(p_at(g, 5, 10), 0.12, kTol);
  EXPECT_FLOAT_EQ(*g.log_odds({12, 10}), static_cast<float>(std::log(0.97 / 0.03)));
  for (int n = 0; n < 3; ++n) {
    g.insert_scan(s.insert());
    EXPECT_NEAR(p_at(g, 12, 10), 0.97, kTol);
    EXPECT_NEAR(p_at(g, 5, 10), 0.12, kTol);
    EXPECT_EQ(g.revision(), rev);  // every cell already at its clamp: no change, no bump
  }
}

TEST(OccupancyGrid, SkipMaskIgnoresBeams) {
  // Beam 0 east to x = 1.25, beam 1 north: from (0.25, 1.05) by 0.5 m to y = 1.55, cell (2, 15).
  TestScan s{{0.25, 1.05}, 0.0, {1.0, 0.5}, {0.0, kPi / 2}, {0, 1}, 4.0};
  {
    OccupancyGrid g(small_bounds(), params_01());
    g.insert_scan(s.insert());
    EXPECT_NEAR(p_at(g, 12, 10), kOneHit, kTol);
    for (int iy = 11; iy <= 15; ++iy) EXPECT_FALSE(known(g, 2, iy)) << iy;
    EXPECT_EQ(g.known_cell_count(), 11u);
  }
  {
    // A mask shorter than the scan: beams past its end are not skipped.
    s.skip = {1};
    OccupancyGrid g(small_bounds(), params_01());
    g.insert_scan(s.insert());
    EXPECT_FALSE(known(g, 12, 10));
    EXPECT_NEAR(p_at(g, 2, 15), kOneHit, kTol);
    for (int iy = 10; iy <= 14; ++iy) EXPECT_NEAR(p_at(g, 2, iy), kOneMiss, kTol) << iy;
    EXPECT_EQ(g.known_cell_count(), 6u);
  }
  {
    // Everything skipped: nothing changes, revision stays.
    s.skip = {1, 1};
    OccupancyGrid g(small_bounds(), params_01());
    g.insert_scan(s.insert());
    EXPECT_EQ(g.known_cell_count(), 0u);
    EXPECT_EQ(g.revision(), 0u);
  }
}

TEST(OccupancyGrid, MismatchedSpansUseTheCommonPrefix) {
  OccupancyGrid g(small_bounds(), params_01());
  TestScan s{{0.25, 1.05}, 0.0, {1.0, 0.5}, {0.0}, {}, 4.0};  // 2 ranges, 1 angle: one beam
  g.insert_scan(s.insert());
  EXPECT_EQ(g.known_cell_count(), 11u);
}

TEST(OccupancyGrid, DedupeAppliesEachCellOnceAndOccupiedWins) {
  // Beam A hits at 0.5 m (x = 0.75, cell 7); beam B along the same line hits at 1 m (cell 12)
  // and passes through cell 7. Occupied must win in either beam order.
  TestScan s{{0.25, 1.05}, 0.0, {0.5, 1.0}, {0.0, 0.0}, {}, 4.0};
  for (const bool a_first : {true, false}) {
    SCOPED_TRACE(a_first);
    if (!a_first) s.ranges = {1.0, 0.5};
    OccupancyGrid g(small_bounds(), params_01());
    g.insert_scan(s.insert());
    for (int ix = 2; ix <= 6; ++ix) EXPECT_NEAR(p_at(g, ix, 10), kOneMiss, kTol) << ix;  // one miss
    EXPECT_NEAR(p_at(g, 7, 10), kOneHit, kTol);  // occupied wins over B's miss
    for (int ix = 8; ix <= 11; ++ix) EXPECT_NEAR(p_at(g, ix, 10), kOneMiss, kTol) << ix;
    EXPECT_NEAR(p_at(g, 12, 10), kOneHit, kTol);
  }
  {
    GridParams p = params_01();
    p.dedupe_per_scan = false;
    OccupancyGrid g(small_bounds(), p);
    g.insert_scan(s.insert());
    // Two misses: 0.4² / (0.4² + 0.6²) = 0.16 / 0.52 = 0.307692.
    for (int ix = 2; ix <= 6; ++ix) EXPECT_NEAR(p_at(g, ix, 10), 0.307692, kTol) << ix;
    // Hit then miss: 0.7·0.4 / (0.7·0.4 + 0.3·0.6) = 0.28 / 0.46 = 0.608696.
    EXPECT_NEAR(p_at(g, 7, 10), 0.608696, kTol);
    EXPECT_NEAR(p_at(g, 12, 10), kOneHit, kTol);
  }
}

// Brute force: does the segment a→b cross cell (ix, iy) (grid units) with a t-interval of
// length > min_len? Liang–Barsky against the cell's box.
double overlap(double ax, double ay, double bx, double by, int ix, int iy) {
  const double dx = bx - ax, dy = by - ay;
  double t0 = 0.0, t1 = 1.0;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {ax - ix, ix + 1 - ax, ay - iy, iy + 1 - ay};
  for (int k = 0; k < 4; ++k) {
    if (p[k] == 0.0) {
      if (q[k] < 0.0) return -1.0;
    } else if (p[k] < 0.0) {
      t0 = std::max(t0, q[k] / p[k]);
    } else {
      t1 = std::min(t1, q[k] / p[k]);
    }
  }
  return t1 - t0;
}

TEST(OccupancyGrid, TraversalVisitsExactlyTheCellsTheBeamCrosses) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0.3, 3.7), uy(0.3, 1.7), ua(-kPi, kPi), ur(0.05, 3.0);
  for (int trial = 0; trial < 300; ++trial) {
    OccupancyGrid g(small_bounds(), params_01());
    const Vec2 o{ux(rng), uy(rng)};
    const double a = ua(rng), r = ur(rng);
    TestScan s{o, 0.0, {r}, {a}, {}, 4.0};
    g.insert_scan(s.insert());
    // Grid units (res 0.1); the end clipped to the grid like the implementation does.
    const double ax = o.x * 10, ay = o.y * 10;
    double bx = ax + r * 10 * std::cos(a), by = ay + r * 10 * std::sin(a);
    const bool inside = bx >= 0 && bx <= 40 && by >= 0 && by <= 20;
    if (!inside) continue;  // clipping is covered by its own test
    const int ex = std::min(static_cast<int>(std::floor(bx)), 39);
    const int ey = std::min(static_cast<int>(std::floor(by)), 19);
    EXPECT_NEAR(p_at(g, ex, ey), kOneHit, kTol) << trial;
    std::size_t crossed = 0;
    for (int iy = 0; iy < 20; ++iy) {
      for (int ix = 0; ix < 40; ++ix) {
        const double ov = overlap(ax, ay, bx, by, ix, iy);
        if (known(g, ix, iy)) {
          EXPECT_GE(ov, -1e-9) << trial << " visited a cell off the segment " << ix << "," << iy;
          if (ix != ex || iy != ey) {
            EXPECT_NEAR(p_at(g, ix, iy), kOneMiss, kTol);
          }
        } else {
          EXPECT_LE(ov, 1e-7) << trial << " missed a crossed cell " << ix << "," << iy;
        }
        if (ov > 1e-7) ++crossed;
      }
    }
    // 4-connected walk: |Δix| + |Δiy| + 1 cells.
    const auto c0 = g.cell_of(o);
    ASSERT_TRUE(c0.has_value());
    EXPECT_EQ(g.known_cell_count(),
              static_cast<std::size_t>(std::abs(ex - c0->ix) + std::abs(ey - c0->iy) + 1));
    EXPECT_LE(crossed, g.known_cell_count());
  }
}

TEST(OccupancyGrid, BeamsLeavingTheBoundsStopAtTheBoundary) {
  OccupancyGrid g(small_bounds(), params_01());
  // From cell (30, 10) east with a 10 m return (max range 20 m): the grid ends at x = 4.
  TestScan east{{3.05, 1.05}, 0.0, {10.0}, {0.0}, {}, 20.0};
  g.insert_scan(east.insert());
  for (int ix = 30; ix <= 39; ++ix) EXPECT_NEAR(p_at(g, ix, 10), kOneMiss, kTol) << ix;
  EXPECT_EQ(g.known_cell_count(), 10u);  // the boundary cell free, nothing occupied
  // From outside (-1.05, 1.05) east, hit at x = 0.95 (cell 9): the beam enters at x = 0.
  OccupancyGrid h(small_bounds(), params_01());
  TestScan in{{-1.05, 1.05}, 0.0, {2.0}, {0.0}, {}, 4.0};
  h.insert_scan(in.insert());
  for (int ix = 0; ix <= 8; ++ix) EXPECT_NEAR(p_at(h, ix, 10), kOneMiss, kTol) << ix;
  EXPECT_NEAR(p_at(h, 9, 10), kOneHit, kTol);
  EXPECT_EQ(h.known_cell_count(), 10u);
  // A hit exactly on the far edge x = 4 belongs to the last cell.
  OccupancyGrid e(small_bounds(), params_01());
  TestScan edge{{3.05, 1.05}, 0.0, {0.95}, {0.0}, {}, 4.0};
  e.insert_scan(edge.insert());
  EXPECT_GT(p_at(e, 39, 10), 0.5);
  // Outside, pointing away: nothing.
  OccupancyGrid k(small_bounds(), params_01());
  TestScan away{{-1.05, 1.05}, kPi, {2.0, kNaN}, {0.0, 0.3}, {}, 4.0};
  k.insert_scan(away.insert());
  EXPECT_EQ(k.known_cell_count(), 0u);
  EXPECT_EQ(k.revision(), 0u);
}

TEST(OccupancyGrid, NonFiniteScanIsIgnored) {
  OccupancyGrid g(small_bounds(), params_01());
  for (const TestScan& s : {TestScan{{kNaN, 1.0}, 0.0, {1.0}, {0.0}, {}, 4.0},
                            TestScan{{1.0, kInf}, 0.0, {1.0}, {0.0}, {}, 4.0},
                            TestScan{{1.0, 1.0}, kNaN, {1.0}, {0.0}, {}, 4.0},
                            TestScan{{1.0, 1.0}, 0.0, {kNaN}, {0.0}, {}, kInf},
                            TestScan{{1.0, 1.0}, 0.0, {kNaN}, {0.0}, {}, 0.0}}) {
    g.insert_scan(s.insert());
  }
  EXPECT_EQ(g.revision(), 0u);
  EXPECT_EQ(g.known_cell_count(), 0u);
}

TEST(OccupancyGrid, RandomGarbageScansStayInBounds) {
  // Run under ASan/UBSan: any out-of-range cell access aborts.
  OccupancyGrid g(small_bounds(), params_01());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-12.0, 16.0), ua(-10.0, 10.0), ur(-2.0, 30.0);
  std::uniform_int_distribution<int> pick(0, 9);
  const double specials[] = {kNaN, kInf, -kInf, 0.0, 1e300, -1e300, 1e-300};
  for (int n = 0; n < 300; ++n) {
    TestScan s;
    s.origin = pick(rng) == 0 ? Vec2{1e12, -1e12} : Vec2{u(rng), u(rng)};
    s.heading = ua(rng);
    s.max_range = pick(rng) == 0 ? 1e200 : std::abs(ur(rng));
    for (int i = 0; i < 50; ++i) {
      s.ranges.push_back(pick(rng) < 2 ? specials[pick(rng) % 7] : ur(rng));
      s.angles.push_back(pick(rng) == 0 ? specials[pick(rng) % 7] : ua(rng));
    }
    g.insert_scan(s.insert());
  }
  // Certainty 2p − 1 of the clamped probability: at most 2·0.97 − 1 = 0.94.
  const double lo = 0.0, hi = 2 * 0.97 - 1 + kTol;
  const GridView v = g.view();
  for (int iy = 0; iy < v.height; ++iy) {
    for (int ix = 0; ix < v.width; ++ix) {
      if (known(g, ix, iy)) {
        EXPECT_GE(v.at(ix, iy), lo);
        EXPECT_LE(v.at(ix, iy), hi);
      } else {
        EXPECT_EQ(v.at(ix, iy), 0.0f);
      }
    }
  }
  EXPECT_GT(g.known_cell_count(), 0u);
}

TEST(OccupancyGrid, SyncMakesOctomapEqualToTheDenseGrid) {
  // The room [0.5, 9.5] × [0.5, 5.5] inside bounds [0, 10] × [0, 6] at 0.05 m.
  OccupancyGrid g(Bounds{0, 0, 10, 6}, GridParams{});
  const auto check_all = [&](bool expect_equal) {
    std::size_t mismatches = 0;
    for (int iy = 0; iy < g.height(); ++iy) {
      for (int ix = 0; ix < g.width(); ++ix) {
        const Vec2 c = g.cell_center({ix, iy});
        const double dense = g.probability(c), octo = g.octomap_probability(c);
        if (!known(g, ix, iy)) {
          EXPECT_EQ(octo, 0.5);  // unknown stays unknown in OctoMap too
        } else if (std::abs(dense - octo) > kTol) {
          ++mismatches;
        }
      }
    }
    if (expect_equal) {
      EXPECT_EQ(mismatches, 0u);
    } else {
      EXPECT_GT(mismatches, 0u);
    }
  };
  g.insert_scan(room_scan({3.0, 2.5}, 0.3, 0.5, 0.5, 9.5, 5.5).insert());
  g.insert_scan(room_scan({3.2, 2.6}, 0.4, 0.5, 0.5, 9.5, 5.5).insert());
  // Nothing but sync writes OctoMap.
  EXPECT_EQ(g.octomap_leaf_count(), 0u);
  EXPECT_EQ(g.dirty_cell_count(), g.known_cell_count());
  EXPECT_GT(g.known_cell_count(), 1000u);
  EXPECT_EQ(g.octomap_probability(g.cell_center({60, 50})), 0.5);
  g.sync_octomap();
  EXPECT_EQ(g.dirty_cell_count(), 0u);
  EXPECT_EQ(g.octomap_leaf_count(), g.known_cell_count());  // one voxel per cell, no pruning
  check_all(true);
  // A scan from elsewhere changes cells: OctoMap lags until the next sync.
  g.insert_scan(room_scan({6.0, 3.5}, -1.0, 0.5, 0.5, 9.5, 5.5).insert());
  EXPECT_GT(g.dirty_cell_count(), 0u);
  check_all(false);
  g.sync_octomap();
  check_all(true);
  EXPECT_EQ(g.octomap_leaf_count(), g.known_cell_count());
  // A small change (one beam: far fewer dirty cells than leaves / 32) takes the eager
  // setNodeValue path; OctoMap must agree again.
  TestScan one{{2.0, 3.0}, 0.0, {0.5}, {0.0}, {}, 4.0};
  g.insert_scan(one.insert());
  EXPECT_GT(g.dirty_cell_count(), 0u);
  EXPECT_LT(g.dirty_cell_count() * 32, g.known_cell_count());
  g.sync_octomap();
  check_all(true);

  // The lazy syncs create leaves from cached inner nodes instead of through setNodeValue: the
  // tree must have exactly the nodes that setNodeValue for every known cell gives (no spare
  // or duplicate inner nodes).
  octomap::OcTree ref(0.05);
  for (int iy = 0; iy < g.height(); ++iy) {
    for (int ix = 0; ix < g.width(); ++ix) {
      const auto lo = g.log_odds({ix, iy});
      if (!lo) continue;
      const Vec2 c = g.cell_center({ix, iy});
      ref.setNodeValue(c.x, c.y, 0.025, *lo, true);
    }
  }
  EXPECT_EQ(g.octomap_node_count(), ref.size());
  EXPECT_EQ(g.octomap_leaf_count(), ref.getNumLeafNodes());
  EXPECT_GT(g.octomap_node_count(), g.octomap_leaf_count() + 1000);  // many inner nodes

  // Export: the .bt is OctoMap's maximum-likelihood format; read back, every known cell is
  // occupied exactly when its dense probability is above the threshold 0.5.
  const auto path = std::filesystem::temp_directory_path() / "agv_test_grid.bt";
  ASSERT_TRUE(g.write_octomap_binary(path.string()));
  octomap::OcTree back(path.string());
  std::filesystem::remove(path);
  EXPECT_EQ(back.getResolution(), 0.05);
  std::size_t checked = 0;
  for (int iy = 0; iy < g.height(); iy += 3) {
    for (int ix = 0; ix < g.width(); ix += 3) {
      const Vec2 c = g.cell_center({ix, iy});
      const octomap::OcTreeNode* n = back.search(c.x, c.y, 0.025);
      if (!known(g, ix, iy)) {
        EXPECT_EQ(n, nullptr);
        continue;
      }
      ASSERT_NE(n, nullptr) << ix << "," << iy;
      EXPECT_EQ(back.isNodeOccupied(n), g.probability(c) > 0.5) << ix << "," << iy;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100u);
  // The map of record itself was not converted to maximum likelihood by the export.
  check_all(true);
}

TEST(OccupancyGrid, ViewIsConsistentWithProbabilityLookups) {
  OccupancyGrid g(Bounds{-1, -2, 11, 7}, GridParams{});
  g.insert_scan(room_scan({3.0, 2.5}, 0.3, 0.0, 0.0, 10.0, 6.0).insert());
  const GridView v = g.view();
  ASSERT_NE(v.certainty, nullptr);
  EXPECT_EQ(v.width, g.width());
  EXPECT_EQ(v.height, g.height());
  EXPECT_EQ(v.width, 240);   // 12 m / 0.05
  EXPECT_EQ(v.height, 180);  // 9 m / 0.05
  EXPECT_DOUBLE_EQ(v.origin_x_m, -1.0);
  EXPECT_DOUBLE_EQ(v.origin_y_m, -2.0);
  EXPECT_DOUBLE_EQ(v.resolution_m, 0.05);
  std::size_t occupied = 0;
  for (int iy = 0; iy < v.height; ++iy) {
    for (int ix = 0; ix < v.width; ++ix) {
      // A GridView reader's own cell centre and lookup.
      const Vec2 c{v.origin_x_m + (ix + 0.5) * v.resolution_m,
                   v.origin_y_m + (iy + 0.5) * v.resolution_m};
      const auto cell = g.cell_of(c);
      ASSERT_TRUE(cell.has_value());
      ASSERT_EQ(*cell, (CellIndex{ix, iy}));
      if (known(g, ix, iy)) {
        EXPECT_FLOAT_EQ(v.at(ix, iy), static_cast<float>(certainty_of(g.probability(c))));
        if (g.probability(c) > 0.5) {
          ++occupied;
          EXPECT_GT(v.at(ix, iy), 0.0f);
        } else {
          EXPECT_EQ(v.at(ix, iy), 0.0f);
        }
      } else {
        EXPECT_EQ(v.at(ix, iy), 0.0f);
        EXPECT_EQ(g.probability(c), 0.5);
      }
    }
  }
  EXPECT_GT(occupied, 20u);  // wall cells within 4 m
  // The hit of the beam straight ahead (heading 0.3, beam angle 0) is on the wall y = 6 or
  // x = 10; the cell under the vehicle is free.
  EXPECT_LT(g.probability({3.0, 2.5}), 0.5);
  EXPECT_EQ(g.probability({-5.0, 0.0}), 0.5);        // outside
  EXPECT_FALSE(g.cell_of({11.0, 0.0}).has_value());  // the far edge is outside
}

TEST(OccupancyGrid, RoomWallsAreOccupiedAndInteriorFree) {
  OccupancyGrid g(Bounds{-1, -1, 11, 7}, GridParams{});
  // Walls and vehicle on cell centres (0.05 m grid from -1), so no end point is on an edge.
  const TestScan s = room_scan({3.025, 2.525}, 0.0, 0.025, 0.025, 9.975, 5.975);
  g.insert_scan(s.insert());
  // Beam straight west hits x = 0.025 at 3 m: that cell occupied, x = 1 free.
  EXPECT_NEAR(g.probability({0.025, 2.525}), kOneHit, kTol);
  EXPECT_NEAR(g.probability({1.0, 2.525}), kOneMiss, kTol);
  // South wall at 2.5 m: occupied, and the cell beyond it unknown.
  EXPECT_NEAR(g.probability({3.025, 0.025}), kOneHit, kTol);
  EXPECT_EQ(g.probability({3.025, -0.025}), 0.5);
  // East wall at 6.95 m is beyond 4 m: no return, free to x = 7.025, unknown past it.
  EXPECT_NEAR(g.probability({6.9, 2.525}), kOneMiss, kTol);
  EXPECT_EQ(g.probability({8.0, 2.525}), 0.5);
}

TEST(GridParams, ValidateReportsEachProblem) {
  EXPECT_TRUE(GridParams{}.validate().empty());
  const auto bad = [](auto mutate) {
    GridParams p;
    mutate(p);
    return p.validate().size();
  };
  EXPECT_EQ(bad([](GridParams& p) { p.resolution_m = 0.0; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.resolution_m = kNaN; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.prob_hit = 1.0; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.prob_hit = 0.4; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.prob_miss = 0.0; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.prob_miss = 0.6; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.clamp_min = 0.0; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.clamp_max = 1.0; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { std::swap(p.clamp_min, p.clamp_max); }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.occupied_threshold = 1.5; }), 1u);
  EXPECT_EQ(bad([](GridParams& p) { p.octomap_sync_period_s = -1.0; }), 1u);
  GridParams p;
  p.resolution_m = -1.0;
  EXPECT_THROW(OccupancyGrid(small_bounds(), p), std::invalid_argument);
  EXPECT_THROW(OccupancyGrid(Bounds{1, 0, 0, 1}, GridParams{}), std::invalid_argument);
  EXPECT_THROW(OccupancyGrid(Bounds{0, 0, kInf, 1}, GridParams{}), std::invalid_argument);
  // 2000 m at 0.05 m: beyond OctoMap's ±1638 m key range (and beyond kMaxCells).
  EXPECT_THROW(OccupancyGrid(Bounds{0, 0, 2000, 0.1}, GridParams{}), std::invalid_argument);
  EXPECT_THROW(OccupancyGrid(Bounds{0, 0, 1000, 1000}, GridParams{}), std::invalid_argument);
}

// The ray-template fast path against the exact traversal on the same scans: every occupied cell
// is marked in both maps (hits are always marked exactly), every free cell of the fast path lies
// within one cell of a cell the exact path observed, and the two agree on almost all cells.
TEST(OccupancyGrid, RayTemplatesMatchTheExactTraversalUpToOneCell) {
  GridParams exact_p, fast_p;
  exact_p.ray_templates = false;
  fast_p.ray_templates = true;
  const Bounds b{-1, -2, 11, 7};
  OccupancyGrid exact(b, exact_p), fast(b, fast_p);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(4.2, 5.8), uy(2.0, 3.0), uh(-3.1, 3.1);
  for (int n = 0; n < 20; ++n) {
    const TestScan s = room_scan({ux(rng), uy(rng)}, uh(rng), 0.0, 0.0, 10.0, 6.0);
    exact.insert_scan(s.insert());
    fast.insert_scan(s.insert());
  }
  std::size_t known_cells = 0, same = 0;
  for (int iy = 0; iy < exact.height(); ++iy) {
    for (int ix = 0; ix < exact.width(); ++ix) {
      const auto le = exact.log_odds({ix, iy}), lf = fast.log_odds({ix, iy});
      const bool occ_e = le && *le > 0.f, occ_f = lf && *lf > 0.f;
      if (le || lf) ++known_cells;
      if (le == lf) ++same;
      if (lf && *lf < 0.f && !occ_e) {
        bool near_free = false;
        for (int dy = -1; dy <= 1 && !near_free; ++dy)
          for (int dx = -1; dx <= 1 && !near_free; ++dx)
            if (ix + dx >= 0 && iy + dy >= 0 && ix + dx < exact.width() &&
                iy + dy < exact.height()) {
              const auto l = exact.log_odds({ix + dx, iy + dy});
              near_free = l.has_value();
            }
        EXPECT_TRUE(near_free) << ix << "," << iy;
      }
      // Hits: a cell the fast path marks occupied is occupied in the exact map and vice versa,
      // unless a neighbouring beam's free space crossed it in one map and not the other.
      if (occ_e != occ_f) {
        EXPECT_TRUE(le && lf) << "hit cell missing in one map at " << ix << "," << iy;
      }
    }
  }
  ASSERT_GT(known_cells, 5000u);
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(known_cells), 0.95);
}

TEST(OccupancyGrid, RayTemplatesNearTheBoundsFallBackToTheExactTraversal) {
  // A scan 0.3 m from the lower-left corner: every beam leaves the grid or ends near its edge,
  // so the fast path must not touch memory outside it (ASan) and must equal the exact map.
  GridParams exact_p, fast_p;
  exact_p.ray_templates = false;
  OccupancyGrid exact(Bounds{0, 0, 3, 3}, exact_p), fast(Bounds{0, 0, 3, 3}, fast_p);
  TestScan s = room_scan({0.3, 0.3}, 0.4, 0.0, 0.0, 3.0, 3.0);
  exact.insert_scan(s.insert());
  fast.insert_scan(s.insert());
  for (int iy = 0; iy < exact.height(); ++iy)
    for (int ix = 0; ix < exact.width(); ++ix)
      EXPECT_EQ(exact.log_odds({ix, iy}), fast.log_odds({ix, iy})) << ix << "," << iy;
}

}  // namespace
}  // namespace agv
