#include "control/assignment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <vector>

#include "control/formation.hpp"

namespace agv {
namespace {

double cost_of(const std::vector<Vec2>& from, const std::vector<Vec2>& to,
               const std::vector<std::size_t>& a) {
  double sum = 0.0;
  for (std::size_t k = 0; k < from.size(); ++k) sum += squared_norm(from[k] - to[a[k]]);
  return sum;
}

std::vector<std::size_t> hungarian(const std::vector<Vec2>& from, const std::vector<Vec2>& to) {
  std::vector<std::vector<double>> c(from.size(), std::vector<double>(to.size()));
  for (std::size_t k = 0; k < from.size(); ++k)
    for (std::size_t m = 0; m < to.size(); ++m) c[k][m] = squared_norm(from[k] - to[m]);
  return min_cost_assignment(c);
}

bool is_permutation(std::vector<std::size_t> a) {
  std::sort(a.begin(), a.end());
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k] != k) return false;
  return true;
}

/// The bound of AuctionParams::last_epsilon_fraction: n·ε with ε a fraction of the squared
/// diagonal of both sets' bounding box.
double epsilon_bound(const std::vector<Vec2>& from, const std::vector<Vec2>& to) {
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
  for (const auto* pts : {&from, &to})
    for (const Vec2& v : *pts) {
      lo_x = std::min(lo_x, v.x);
      hi_x = std::max(hi_x, v.x);
      lo_y = std::min(lo_y, v.y);
      hi_y = std::max(hi_y, v.y);
    }
  const double c_max = (hi_x - lo_x) * (hi_x - lo_x) + (hi_y - lo_y) * (hi_y - lo_y);
  return static_cast<double>(from.size()) * c_max * AuctionParams{}.last_epsilon_fraction;
}

TEST(AuctionAssignment, WithinItsBoundOfTheHungarianOptimum) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(trial);
    std::vector<Vec2> from(n), to(n);
    for (Vec2& p : from) p = {u(rng), u(rng)};
    for (Vec2& p : to) p = {std::round(u(rng)), std::round(u(rng))};  // lattice: ties
    const auto got = auction_assignment(from, to);
    ASSERT_TRUE(is_permutation(got)) << "trial " << trial;
    const double opt = cost_of(from, to, hungarian(from, to));
    const double c = cost_of(from, to, got);
    EXPECT_GE(c, opt - 1e-9) << "trial " << trial;
    EXPECT_LE(c, opt + epsilon_bound(from, to) + 1e-9) << "trial " << trial;
    EXPECT_TRUE(is_swap_stable(from, to, got)) << "trial " << trial;
  }
}

// CAPT's property, as tests/control/test_formation.cpp checks it for the exact matching
// (SynchronisedStraightPathsKeepTheirSeparation): swap stability gives (s_i − s_j)·(g_i − g_j)
// ≥ 0, so synchronised straight paths keep min(|Δs|, |Δg|)/√2.
TEST(AuctionAssignment, SynchronisedStraightPathsKeepTheirSeparation) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-15.0, 5.0);
  const auto slots = formation_slots(FormationShape::triangle, 30, 1.5);
  int fixed_violations = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<Vec2> start(30);
    for (Vec2& p : start) p = {u(rng), u(rng)};
    const auto got = auction_assignment(start, slots);
    for (std::size_t i = 0; i < start.size(); ++i)
      for (std::size_t j = i + 1; j < start.size(); ++j) {
        const Vec2 ds = start[i] - start[j];
        const Vec2 dg = slots[got[i]] - slots[got[j]];
        EXPECT_GE(dot(ds, dg), 0.0) << "trial " << trial << ", pair " << i << ", " << j;
        const double bound = std::min(norm(ds), norm(dg)) / std::sqrt(2.0);
        for (int k = 0; k <= 20; ++k) {
          const double t = k / 20.0;
          EXPECT_GE(norm((1.0 - t) * ds + t * dg), bound - 1e-9) << "trial " << trial;
        }
        if (dot(ds, slots[i] - slots[j]) < 0.0) ++fixed_violations;
      }
  }
  EXPECT_GT(fixed_violations, 1000) << "the fixed order should often violate it";
}

TEST(AuctionAssignment, LargeFleetsUseItAndStaySwapStable) {
  // 400 followers (above kExactAssignmentMaxFollowers) on a square start grid at 2 m pitch,
  // as hundred_vehicles.json's, onto a 1.5 m triangle: the slot list optimal_slot_assignment
  // returns is a permutation of the slots, swap-stable, and within the auction's bound.
  const std::size_t n = 400;
  ASSERT_GT(n, kExactAssignmentMaxFollowers);
  const auto slots = formation_slots(FormationShape::triangle, n, 1.5);
  std::vector<Vec2> start;
  for (std::size_t i = 1; i <= n; ++i)
    start.push_back({-2.0 * static_cast<double>(i / 21), 2.0 * static_cast<double>(i % 21)});
  const Pose2 leader{1.0, 3.0, 0.4};
  const auto got = optimal_slot_assignment(slots, leader, start);
  std::vector<Vec2> goals(n), assigned(n);
  for (std::size_t k = 0; k < n; ++k) {
    goals[k] = slot_position(leader, slots[k]);
    assigned[k] = slot_position(leader, got[k]);
  }
  std::vector<std::size_t> identity(n);
  std::iota(identity.begin(), identity.end(), std::size_t{0});
  EXPECT_TRUE(is_swap_stable(start, assigned, identity));
  const double opt = cost_of(start, goals, hungarian(start, goals));
  const double c = cost_of(start, assigned, identity);
  EXPECT_GE(c, opt - 1e-6);
  EXPECT_LE(c, opt + epsilon_bound(start, goals) + 1e-6);
  EXPECT_FALSE(is_swap_stable(start, goals, identity)) << "fixed order would be stable: vacuous";
}

TEST(AuctionAssignment, SwapPassUncrossesAPair) {
  const std::vector<Vec2> from = {{0.0, 1.0}, {0.0, -1.0}};
  const std::vector<Vec2> to = {{5.0, 1.0}, {5.0, -1.0}};
  std::vector<std::size_t> a = {1, 0};  // crossed
  EXPECT_FALSE(is_swap_stable(from, to, a));
  EXPECT_EQ(make_swap_stable(from, to, a, 4), 1u);
  EXPECT_EQ(a, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(make_swap_stable(from, to, a, 4), 0u);
  EXPECT_EQ(auction_assignment(from, to), (std::vector<std::size_t>{0, 1}));
}

TEST(AuctionAssignment, EdgeCasesAndBadInput) {
  EXPECT_TRUE(auction_assignment({}, {}).empty());
  const std::vector<Vec2> one = {{1.0, 1.0}};
  EXPECT_EQ(auction_assignment(one, one), (std::vector<std::size_t>{0}));
  const std::vector<Vec2> same = {{2.0, 2.0}, {2.0, 2.0}, {2.0, 2.0}};
  EXPECT_TRUE(is_permutation(auction_assignment(same, same)));
  EXPECT_THROW(auction_assignment(one, same), std::invalid_argument);
  const std::vector<Vec2> bad = {{std::nan(""), 0.0}};
  EXPECT_THROW(auction_assignment(bad, one), std::invalid_argument);
  EXPECT_THROW(auction_assignment(one, bad), std::invalid_argument);
}

}  // namespace
}  // namespace agv
