#include "control/neighbour_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tests/control/random_points.hpp"

namespace agv {
namespace {

std::vector<std::size_t> brute(const std::vector<Vec2>& pts, Vec2 p, double r) {
  std::vector<std::size_t> out;
  for (std::size_t j = 0; j < pts.size(); ++j)
    if (squared_norm(pts[j] - p) <= r * r) out.push_back(j);
  return out;
}

std::vector<std::size_t> grid_query(const NeighbourGrid& g, Vec2 p, double r) {
  std::vector<std::size_t> out;
  g.query(p, r, [&](std::size_t j) { out.push_back(j); });
  return out;
}

// 400 random points in 20 m × 20 m (about 1 per m²): every query equals brute force, in
// ascending index, for radii at, below and above the cell size (above: reach 3 cells).
TEST(NeighbourGrid, QueryEqualsBruteForceAscending) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  const std::vector<Vec2> pts = test::random_points(400, rng, u);
  NeighbourGrid g;
  g.build(pts, 1.0);
  for (const double r : {0.3, 1.0, 2.5}) {
    for (int k = 0; k < 50; ++k) {
      const Vec2 p{u(rng), u(rng)};
      EXPECT_EQ(grid_query(g, p, r), brute(pts, p, r)) << "r = " << r << " query " << k;
    }
  }
  // A radius of 40 cells is past the cell walk (16): every point is tested.
  EXPECT_EQ(grid_query(g, {0.0, 0.0}, 40.0).size(), pts.size());
}

// Points with a non-finite coordinate are never found; a non-finite query finds nothing.
TEST(NeighbourGrid, NonFinitePointsAreLeftOut) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vec2> pts{{0.0, 0.0}, {kNaN, 0.0}, {0.5, 0.0}, {0.0, INFINITY}};
  NeighbourGrid g;
  g.build(pts, 1.0);
  EXPECT_EQ(grid_query(g, {0.0, 0.0}, 1.0), (std::vector<std::size_t>{0, 2}));
  EXPECT_TRUE(grid_query(g, {kNaN, 0.0}, 1.0).empty());
  std::vector<std::size_t> cands;
  g.candidates({0.2, 0.0}, 1, [&](std::size_t j) { cands.push_back(j); });
  EXPECT_EQ(cands, (std::vector<std::size_t>{0, 2}));
}

// candidates() reports each point of the 3 × 3 cells once even when cells share a bucket: with
// two points the table has 4 buckets, so the 9 cells around the origin collide.
TEST(NeighbourGrid, CandidatesReportEachPointOnce) {
  const std::vector<Vec2> pts{{0.1, 0.1}, {-0.9, 0.9}};
  NeighbourGrid g;
  g.build(pts, 1.0);
  std::vector<std::size_t> cands;
  g.candidates({0.0, 0.0}, 1, [&](std::size_t j) { cands.push_back(j); });
  EXPECT_EQ(cands, (std::vector<std::size_t>{0, 1}));
}

}  // namespace
}  // namespace agv
