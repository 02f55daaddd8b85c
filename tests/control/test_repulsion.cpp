#include "control/repulsion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tests/control/random_points.hpp"

namespace agv {
namespace {

TEST(RepulsionMagnitude, Eq10And11) {
  const RepulsionParams p;                                      // r_in 0.15, r_out 1, k −2
  EXPECT_EQ(repulsion_magnitude(0.5, p), 0.36787944117144233);  // e^{−1}
  EXPECT_EQ(repulsion_magnitude(1.0, p), std::exp(-2.0));       // r_out is inside (eq. 11 ≤)
  EXPECT_EQ(repulsion_magnitude(0.3, p), std::exp(-0.6));       // exactly 2·r_in
  EXPECT_EQ(repulsion_magnitude(std::nextafter(1.0, 2.0), p), 0.0);
  EXPECT_EQ(repulsion_magnitude(1.5, p), 0.0);
  EXPECT_EQ(repulsion_magnitude(std::numeric_limits<double>::quiet_NaN(), p), 0.0);
}

TEST(RepulsionMagnitude, SaturatedBelowTwiceTheBodyRadius) {
  // The paper's eq. (11) would give 0 here; we hold e^{k·2r_in} = e^{−0.6} = 0.5488.
  const RepulsionParams p;
  for (double d : {0.0, 0.1, 0.29999}) EXPECT_EQ(repulsion_magnitude(d, p), std::exp(-0.6)) << d;
}

TEST(RepulsionParams, Validate) {
  EXPECT_TRUE(RepulsionParams{}.validate().empty());
  RepulsionParams bad;
  bad.r_out_m = 0.2;  // < 2·r_in = 0.3
  bad.k = 1.0;
  const auto e = bad.validate();
  ASSERT_EQ(e.size(), 2u);  // fields first, then orderings (check_params)
  EXPECT_EQ(e[0], "k must be <= 0 (a decay)");
  EXPECT_EQ(e[1], "r_out_m must be >= 2·r_in_m");
  RepulsionParams zero;
  zero.r_in_m = 0.0;
  EXPECT_EQ(zero.validate(), (std::vector<std::string>{"r_in_m must be > 0"}));
}

TEST(ComputeRepulsion, TwoVehiclesEqualAndOpposite) {
  // Distance 0.5 along a 3-4-5 direction: magnitude e^{−1}, i pushed away from j.
  const RepulsionParams p;
  RepulsionResult r;
  compute_repulsion({{1.0, 1.0}, {1.3, 1.4}}, p, r);
  const double m = std::exp(-1.0);
  EXPECT_NEAR(r.force[0].x, -0.6 * m, 1e-15);
  EXPECT_NEAR(r.force[0].y, -0.8 * m, 1e-15);
  EXPECT_EQ(r.force[1].x, -r.force[0].x);
  EXPECT_EQ(r.force[1].y, -r.force[0].y);
  EXPECT_NEAR(r.magnitude[0], m, 1e-15);
  EXPECT_NEAR(r.min_distance_m, 0.5, 1e-15);
  EXPECT_TRUE(r.contacts.empty());
}

TEST(ComputeRepulsion, OutsideRangeExactlyZero) {
  // The paper's formation spacing case: neighbours beyond r_out feel nothing.
  RepulsionResult r;
  compute_repulsion({{0.0, 0.0}, {1.0000001, 0.0}, {-1.3, 0.75}}, RepulsionParams{}, r);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.force[i], (Vec2{}));
    EXPECT_EQ(r.magnitude[i], 0.0);
  }
  EXPECT_EQ(r.min_distance_m, std::numeric_limits<double>::infinity());
  compute_repulsion({}, RepulsionParams{}, r);
  EXPECT_TRUE(r.force.empty());
  compute_repulsion({{5.0, 5.0}}, RepulsionParams{}, r);
  EXPECT_EQ(r.force, (std::vector<Vec2>{{0.0, 0.0}}));
}

TEST(ComputeRepulsion, ContactsSaturateAndAreListedInOrder) {
  // 0–2 at 0.2 m and 1–3 coincident are contacts (< 0.3); 0–1 at 0.5 is not.
  const RepulsionParams p;
  RepulsionResult r;
  compute_repulsion({{0.0, 0.0}, {0.0, 0.5}, {0.2, 0.0}, {0.0, 0.5}}, p, r);
  using Pair = std::pair<std::size_t, std::size_t>;
  EXPECT_EQ(r.contacts, (std::vector<Pair>{{0, 2}, {1, 3}}));
  EXPECT_EQ(r.min_distance_m, 0.0);
  // Coincident 1 and 3: saturated value e^{−0.6}, lower index to +x, higher to −x.
  // Vehicle 1 also feels 0 (at 0.5, straight below: +y·e^{−1}) and 2 (at √0.29).
  const double sat = std::exp(-0.6);
  const double d12 = std::sqrt(0.29);
  const Vec2 from2 = std::exp(-2.0 * d12) * Vec2{-0.2 / d12, 0.5 / d12};
  EXPECT_NEAR(r.force[1].x, sat + from2.x, 1e-15);
  EXPECT_NEAR(r.force[1].y, std::exp(-1.0) + from2.y, 1e-15);
  EXPECT_NEAR(r.force[3].x, -sat + from2.x, 1e-15);
  // Vehicle 0 vs 2 at 0.2 m: saturated push towards −x.
  EXPECT_NEAR(r.force[2].x, sat + std::exp(-2.0 * d12) * 0.2 / d12 * 2.0, 1e-15);
}

// The plain O(N²) double loop, summing each vehicle's terms in ascending order of j.
RepulsionResult brute_force(const std::vector<Vec2>& pos, const RepulsionParams& p) {
  RepulsionResult r;
  const std::size_t n = pos.size();
  r.force.assign(n, Vec2{});
  r.magnitude.assign(n, 0.0);
  r.min_distance_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const Vec2 diff = pos[i] - pos[j];
      const double d = std::hypot(diff.x, diff.y);
      if (!(d <= p.r_out_m)) continue;
      r.min_distance_m = std::min(r.min_distance_m, d);
      const Vec2 unit = d > 0.0 ? Vec2{diff.x / d, diff.y / d} : Vec2{i < j ? 1.0 : -1.0, 0.0};
      r.force[i] += repulsion_magnitude(d, p) * unit;
      if (i < j && d < 2.0 * p.r_in_m) r.contacts.emplace_back(i, j);
    }
    r.magnitude[i] = norm(r.force[i]);
  }
  return r;
}

TEST(ComputeRepulsion, HashGridEqualsBruteForceOn500RandomPoints) {
  std::mt19937_64 rng(12345);
  // 500 points in a 12 m square (about 3.5 neighbours within 1 m each), some negative
  // coordinates so cells on both sides of zero are exercised, plus duplicates.
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  std::vector<Vec2> pos = test::random_points(500, rng, u);
  pos[17] = pos[3];
  pos[400] = {0.0, 0.0};
  pos[401] = {1.0, 0.0};  // exactly r_out from 400, on a cell boundary
  const RepulsionParams p;
  RepulsionResult grid;
  compute_repulsion(pos, p, grid);
  const RepulsionResult ref = brute_force(pos, p);
  std::size_t interacting = 0;
  for (std::size_t i = 0; i < pos.size(); ++i) {
    EXPECT_NEAR(grid.force[i].x, ref.force[i].x, 1e-12) << i;
    EXPECT_NEAR(grid.force[i].y, ref.force[i].y, 1e-12) << i;
    EXPECT_NEAR(grid.magnitude[i], ref.magnitude[i], 1e-12) << i;
    // Same order of summation, so in fact bit-identical.
    EXPECT_EQ(grid.force[i], ref.force[i]) << i;
    if (ref.magnitude[i] > 0.0) ++interacting;
  }
  EXPECT_GT(interacting, 300u);  // the comparison is not vacuous
  EXPECT_EQ(grid.contacts, ref.contacts);
  EXPECT_FALSE(ref.contacts.empty());
  EXPECT_EQ(grid.min_distance_m, ref.min_distance_m);
}

TEST(ComputeRepulsion, BothCodePathsAgreeWithBruteForceAroundTheSwitch) {
  // Below 16 vehicles the pairs are enumerated directly, from 16 on through the grid. Crowded
  // 3 m box: every vehicle has several neighbours and many are in contact.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (std::size_t n : {2u, 5u, 15u, 16u, 17u, 40u}) {
    const std::vector<Vec2> pos = test::random_points(n, rng, u);
    RepulsionResult r;
    compute_repulsion(pos, RepulsionParams{}, r);
    const RepulsionResult ref = brute_force(pos, RepulsionParams{});
    EXPECT_EQ(r.force, ref.force) << n;
    EXPECT_EQ(r.contacts, ref.contacts) << n;
    EXPECT_EQ(r.min_distance_m, ref.min_distance_m) << n;
  }
}

TEST(ComputeRepulsion, DeterministicAndRobustToBadPositions) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vec2> pos{{0.0, 0.0}, {nan, 0.0}, {0.5, 0.0}, {1e300, -1e300}};
  RepulsionResult a, b;
  compute_repulsion(pos, RepulsionParams{}, a);
  compute_repulsion(pos, RepulsionParams{}, b);
  EXPECT_EQ(a.force, b.force);
  EXPECT_EQ(a.force[1], (Vec2{}));  // NaN vehicle takes no part
  EXPECT_NEAR(a.force[0].x, -std::exp(-1.0), 1e-15);
  EXPECT_EQ(a.force[3], (Vec2{}));
}

}  // namespace
}  // namespace agv
