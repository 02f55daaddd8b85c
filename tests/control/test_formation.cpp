#include "control/formation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <vector>

namespace agv {
namespace {

constexpr double kSqrt3 = 1.7320508075688772;

void expect_vec(Vec2 got, Vec2 want, double tol = 1e-12) {
  EXPECT_NEAR(got.x, want.x, tol);
  EXPECT_NEAR(got.y, want.y, tol);
}

constexpr FormationShape kShapes[] = {FormationShape::triangle, FormationShape::line_abreast,
                                      FormationShape::column, FormationShape::wedge,
                                      FormationShape::diamond};

TEST(FormationShape, NamesRoundTrip) {
  for (FormationShape s : kShapes) EXPECT_EQ(parse_formation_shape(to_string(s)), s);
  EXPECT_EQ(parse_formation_shape("custom"), FormationShape::custom);
  EXPECT_EQ(std::string(to_string(FormationShape::line_abreast)), "line_abreast");
  EXPECT_FALSE(parse_formation_shape("Triangle").has_value());
  EXPECT_FALSE(parse_formation_shape("").has_value());
}

TEST(FormationSlots, TriangleTwoFollowersLeftThenRight) {
  // Equilateral triangle of side d = 1.5 behind the leader: x = −1.5·√3/2 = −1.299.
  const auto s = formation_slots(FormationShape::triangle, 2, 1.5);
  ASSERT_EQ(s.size(), 2u);
  expect_vec(s[0], {-1.5 * kSqrt3 / 2, 0.75});
  expect_vec(s[1], {-1.5 * kSqrt3 / 2, -0.75});
}

TEST(FormationSlots, TriangleRowsFillLeftToRight) {
  // Row 2 (three slots) at x = −2·d·√3/2 = −d·√3, y = +d, 0, −d; the 6th follower opens row 3.
  const double d = 2.0;
  const auto s = formation_slots(FormationShape::triangle, 6, d);
  ASSERT_EQ(s.size(), 6u);
  expect_vec(s[2], {-d * kSqrt3, d});
  expect_vec(s[3], {-d * kSqrt3, 0.0});
  expect_vec(s[4], {-d * kSqrt3, -d});
  expect_vec(s[5], {-1.5 * d * kSqrt3, 1.5 * d});
}

TEST(FormationSlots, LineColumnWedgeDiamond) {
  const double d = 1.5;
  const auto line = formation_slots(FormationShape::line_abreast, 4, d);
  ASSERT_EQ(line.size(), 4u);
  expect_vec(line[0], {0.0, 1.5});
  expect_vec(line[1], {0.0, -1.5});
  expect_vec(line[2], {0.0, 3.0});
  expect_vec(line[3], {0.0, -3.0});

  const auto col = formation_slots(FormationShape::column, 3, d);
  ASSERT_EQ(col.size(), 3u);
  expect_vec(col[2], {-4.5, 0.0});

  // Wedge arms 35° off the rear axis; the 3rd follower is the second on the left arm.
  const double c = std::cos(35.0 * kPi / 180.0), sn = std::sin(35.0 * kPi / 180.0);
  const auto w = formation_slots(FormationShape::wedge, 3, d);
  ASSERT_EQ(w.size(), 3u);
  expect_vec(w[0], {-d * c, d * sn});
  expect_vec(w[1], {-d * c, -d * sn});
  expect_vec(w[2], {-2 * d * c, 2 * d * sn});

  // Diamond: square rhombus of side d, leader at the front: left, right, tail; then stacked.
  const double h = d / std::sqrt(2.0);
  const auto dm = formation_slots(FormationShape::diamond, 6, d);
  ASSERT_EQ(dm.size(), 6u);
  expect_vec(dm[0], {-h, h});
  expect_vec(dm[1], {-h, -h});
  expect_vec(dm[2], {-2 * h, 0.0});
  expect_vec(dm[3], {-3 * h, h});
  expect_vec(dm[4], {-3 * h, -h});
  expect_vec(dm[5], {-4 * h, 0.0});
  EXPECT_NEAR(norm(dm[0] - dm[2]), d, 1e-12);  // rhombus side
}

TEST(FormationSlots, EverySlotPairAndTheLeaderAreAtLeastSpacingApart) {
  const double d = 1.5;
  for (FormationShape shape : kShapes) {
    for (std::size_t n = 1; n <= 99; ++n) {  // up to 100 vehicles with the leader
      auto s = formation_slots(shape, n, d);
      ASSERT_EQ(s.size(), n) << to_string(shape);
      s.push_back({0.0, 0.0});  // the leader
      double closest = 1e300;
      for (std::size_t a = 0; a < s.size(); ++a) {
        EXPECT_LE(s[a].x, 1e-12) << to_string(shape) << " slot ahead of the leader";
        for (std::size_t b = a + 1; b < s.size(); ++b)
          closest = std::min(closest, norm(s[a] - s[b]));
      }
      EXPECT_GE(closest, d * (1.0 - 1e-12)) << to_string(shape) << " n=" << n;
    }
  }
}

TEST(FormationSlots, CustomAndBadSpacingGiveNothing) {
  EXPECT_TRUE(formation_slots(FormationShape::custom, 3, 1.5).empty());
  EXPECT_TRUE(formation_slots(FormationShape::triangle, 3, 0.0).empty());
  EXPECT_TRUE(formation_slots(FormationShape::triangle, 3, -1.0).empty());
  EXPECT_TRUE(formation_slots(FormationShape::triangle, 3, std::nan("")).empty());
  EXPECT_TRUE(formation_slots(FormationShape::triangle, 0, 1.5).empty());
}

TEST(SlotPosition, TurnsWithTheLeader) {
  // Leader at (1,2) facing +y (θ = 90°), triangle d = 2: body (−√3, ±1) rotates to (∓1, −√3).
  // Behind the leader is −y; its left is −x.
  const Pose2 leader{1.0, 2.0, kPi / 2};
  const auto s = formation_slots(FormationShape::triangle, 2, 2.0);
  expect_vec(slot_position(leader, s[0]), {0.0, 2.0 - kSqrt3});
  expect_vec(slot_position(leader, s[1]), {2.0, 2.0 - kSqrt3});
}

// ---------- the graph ----------

using Matrix = std::vector<std::vector<double>>;
const Matrix kPaperA = {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}};

TEST(FormationGraph, PaperTopologyAndLaplacian) {
  std::string err;
  const auto g = FormationGraph::create(kPaperA, 0, &err);
  ASSERT_TRUE(g.has_value()) << err;
  EXPECT_EQ(g->size(), 3u);
  EXPECT_EQ(g->leader(), 0u);
  EXPECT_EQ(g->leader_reception(1), 1.0);
  EXPECT_EQ(g->neighbours(2), (std::vector<std::size_t>{0}));
  EXPECT_TRUE(g->neighbours(0).empty());
  EXPECT_EQ(g->laplacian(), (Matrix{{0, 0, 0}, {-1, 1, 0}, {-1, 0, 1}}));
  // The star is the paper's graph.
  const FormationGraph star = FormationGraph::star(3, 0);
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(star.a(i, j), kPaperA[i][j]);
}

TEST(FormationGraph, ChainAndWeightedGraphsAreAccepted) {
  std::string err;
  // 0 → 1 → 2 → 3: each follower hears only the one ahead.
  const auto chain =
      FormationGraph::create({{0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}}, 0, &err);
  ASSERT_TRUE(chain.has_value()) << err;
  EXPECT_EQ(chain->laplacian()[3], (std::vector<double>{0, 0, -1, 1}));
  // Leader at index 2, weights other than 1, follower 0 hearing both others.
  const auto w = FormationGraph::create({{0, 0.5, 2.0}, {0, 0, 1.0}, {0, 0, 0}}, 2, &err);
  ASSERT_TRUE(w.has_value()) << err;
  EXPECT_EQ(w->neighbours(0), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(w->laplacian()[0], (std::vector<double>{2.5, -0.5, -2.0}));
  // A leader alone is a valid formation of one.
  EXPECT_TRUE(FormationGraph::create({{0}}, 0, &err).has_value());
}

TEST(FormationGraph, DisconnectedFollowerIsRejectedByIndex) {
  std::string err;
  EXPECT_FALSE(FormationGraph::create({{0, 0, 0}, {1, 0, 0}, {0, 0, 0}}, 0, &err).has_value());
  EXPECT_EQ(err,
            "vehicle 2 is not reachable from the leader: the topology has no spanning tree "
            "rooted at the leader");
  // Two followers hearing only each other: a cycle, but no path from the leader.
  EXPECT_FALSE(FormationGraph::create({{0, 0, 0}, {0, 0, 1}, {0, 1, 0}}, 0, &err).has_value());
  EXPECT_EQ(err.rfind("vehicle 1 is not reachable", 0), 0u) << err;
  // No edge at all: the single follower is unreachable.
  EXPECT_FALSE(FormationGraph::create({{0, 0}, {0, 0}}, 0, &err).has_value());
  EXPECT_EQ(err.rfind("vehicle 1 is not reachable", 0), 0u) << err;
}

TEST(FormationGraph, MalformedMatricesAreRejected) {
  std::string err;
  EXPECT_FALSE(FormationGraph::create({{0, 1, 0}, {1, 0, 0}, {1, 0, 0}}, 0, &err).has_value());
  EXPECT_EQ(err, "the leader (vehicle 0) must not receive from anyone, but a[0][1] > 0");
  EXPECT_FALSE(FormationGraph::create({{0, 0}, {1, 0, 0}}, 0, &err).has_value());
  EXPECT_NE(err.find("must be square"), std::string::npos) << err;
  EXPECT_FALSE(FormationGraph::create({{0, 0}, {-1, 0}}, 0, &err).has_value());
  EXPECT_EQ(err, "a[1][0] must be a finite weight >= 0");
  EXPECT_FALSE(FormationGraph::create({{0, 0}, {std::nan(""), 0}}, 0, &err).has_value());
  EXPECT_FALSE(FormationGraph::create({{0, 0}, {1, 1}}, 0, &err).has_value());
  EXPECT_EQ(err, "a[1][1] must be 0: a vehicle does not receive from itself");
  EXPECT_FALSE(FormationGraph::create(kPaperA, 3, &err).has_value());
  EXPECT_EQ(err, "leader index 3 is out of range for 3 vehicles");
  EXPECT_FALSE(FormationGraph::create({}, 0, &err).has_value());
  EXPECT_FALSE(FormationGraph::create({}, 0, nullptr).has_value());  // error pointer optional
  EXPECT_THROW(FormationGraph::star(3, 3), std::invalid_argument);
}

TEST(FormationGraph, FromFollowersBuildsTheFullMatrix) {
  std::string err;
  // Paper: no follower-to-follower links, C = diag(1, 1).
  const auto paper = FormationGraph::from_followers({{0, 0}, {0, 0}}, {1, 1}, 3, 0, &err);
  ASSERT_TRUE(paper.has_value()) << err;
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(paper->a(i, j), kPaperA[i][j]);
  // Leader at index 1: followers are vehicles 0 and 2. ζ: follower #1 (vehicle 2) hears
  // follower #0 (vehicle 0); only vehicle 0 hears the leader.
  const auto chain = FormationGraph::from_followers({{0, 0}, {1, 0}}, {1, 0}, 3, 1, &err);
  ASSERT_TRUE(chain.has_value()) << err;
  EXPECT_EQ(chain->a(0, 1), 1.0);
  EXPECT_EQ(chain->a(2, 0), 1.0);
  EXPECT_EQ(chain->a(2, 1), 0.0);
  EXPECT_EQ(chain->leader_reception(2), 0.0);
  // Nobody hears the leader: rejected by the spanning-tree check.
  EXPECT_FALSE(FormationGraph::from_followers({{0, 0}, {1, 0}}, {0, 0}, 3, 0, &err).has_value());
  EXPECT_EQ(err.rfind("vehicle 1 is not reachable", 0), 0u) << err;
  EXPECT_FALSE(FormationGraph::from_followers({{0, 0}}, {1, 1}, 3, 0, &err).has_value());
}

// ---------- eq. (9) ----------

TEST(FormationError, ZeroWhenEveryoneIsInSlot) {
  const Pose2 leader{3.0, 4.0, 0.7};
  const auto fslots = formation_slots(FormationShape::triangle, 3, 1.5);
  const auto slots = vehicle_slots(fslots, 4, 0);
  std::vector<Vec2> pos{leader.position()};
  for (const Vec2& s : fslots) pos.push_back(slot_position(leader, s));
  const FormationGraph star = FormationGraph::star(4, 0);
  std::string err;
  const auto chain =
      FormationGraph::create({{0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {0, 1, 1, 0}}, 0, &err);
  ASSERT_TRUE(chain.has_value()) << err;
  for (std::size_t i = 0; i < 4; ++i) {
    expect_vec(formation_error(star, i, pos, slots, leader.theta), {0.0, 0.0});
    expect_vec(formation_error(*chain, i, pos, slots, leader.theta), {0.0, 0.0});
  }
}

TEST(FormationError, PointsFromTheFollowerToItsSlot) {
  // Leader at the origin facing +y, follower 1's slot (−1, 1) in body frame = (−1, −1) world.
  // The follower stands at (0, −1): error = slot − position = (−1, 0).
  const auto g = FormationGraph::star(2, 0);
  const std::vector<Vec2> slots{{0, 0}, {-1, 1}};
  expect_vec(formation_error(g, 1, {{0, 0}, {0, -1}}, slots, kPi / 2), {-1.0, 0.0});
  expect_vec(formation_error(g, 0, {{0, 0}, {0, -1}}, slots, kPi / 2), {0.0, 0.0});  // leader
}

TEST(FormationError, ChainUsesTheNeighboursPosition) {
  // 0 → 1 → 2, leader heading 0, slots s1 = (−1, 1), s2 = (−2, 1). Vehicle 1 stands 0.3 m ahead
  // of and 0.2 m right of its slot; vehicle 2 is in its own (leader-relative) slot. Vehicle 2
  // follows 1: error = p1 + (s2 − s1) − p2 = (0.3, −0.2), not zero.
  std::string err;
  const auto g = FormationGraph::create({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, 0, &err);
  ASSERT_TRUE(g.has_value()) << err;
  const std::vector<Vec2> slots{{0, 0}, {-1, 1}, {-2, 1}};
  const std::vector<Vec2> pos{{0, 0}, {-0.7, 0.8}, {-2, 1}};
  expect_vec(formation_error(*g, 2, pos, slots, 0.0), {0.3, -0.2});
  expect_vec(formation_error(*g, 1, pos, slots, 0.0), {-0.3, 0.2});
}

TEST(FormationError, NormalisedByTheWeights) {
  // Vehicle 2 hears the leader with weight 3 (error 0) and vehicle 1 with weight 1
  // (error (0.4, 0)): (3·0 + 1·(0.4, 0)) / 4 = (0.1, 0).
  std::string err;
  const auto g = FormationGraph::create({{0, 0, 0}, {1, 0, 0}, {3, 1, 0}}, 0, &err);
  ASSERT_TRUE(g.has_value()) << err;
  const std::vector<Vec2> slots{{0, 0}, {-1, 1}, {-1, -1}};
  const std::vector<Vec2> pos{{0, 0}, {-0.6, 1}, {-1, -1}};
  expect_vec(formation_error(*g, 2, pos, slots, 0.0), {0.1, 0.0});
  // Scaling every weight leaves the term unchanged (it is a position error in metres).
  const auto g10 = FormationGraph::create({{0, 0, 0}, {10, 0, 0}, {30, 10, 0}}, 0, &err);
  expect_vec(formation_error(*g10, 2, pos, slots, 0.0), {0.1, 0.0});
  EXPECT_THROW(formation_error(*g, 2, {{0, 0}}, slots, 0.0), std::invalid_argument);
}

TEST(VehicleSlots, InsertsTheLeaderAtItsIndex) {
  const auto s = vehicle_slots({{-1, 1}, {-1, -1}}, 3, 1);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0], (Vec2{-1, 1}));
  EXPECT_EQ(s[1], (Vec2{0, 0}));
  EXPECT_EQ(s[2], (Vec2{-1, -1}));
  EXPECT_THROW(vehicle_slots({{-1, 1}}, 3, 0), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Slot assignment

double assignment_cost(const std::vector<std::vector<double>>& c,
                       const std::vector<std::size_t>& col) {
  double sum = 0.0;
  for (std::size_t r = 0; r < col.size(); ++r) sum += c[r][col[r]];
  return sum;
}

TEST(SlotAssignment, NamesRoundTrip) {
  EXPECT_EQ(parse_slot_assignment("fixed"), SlotAssignment::fixed);
  EXPECT_EQ(parse_slot_assignment("optimal"), SlotAssignment::optimal);
  EXPECT_EQ(std::string(to_string(SlotAssignment::optimal)), "optimal");
  EXPECT_FALSE(parse_slot_assignment("Optimal").has_value());
}

TEST(MinCostAssignment, WorkedExample) {
  // Rows 0..2, columns 0..2. The diagonal costs 4+5+9 = 18; the optimum is 0→1 (1), 1→0 (2),
  // 2→2 (2): 5. Every other permutation costs more (e.g. 0→2,1→1,2→0 = 3+5+3 = 11).
  const std::vector<std::vector<double>> c = {{4, 1, 3}, {2, 5, 6}, {3, 2, 2}};
  const auto col = min_cost_assignment(c);
  EXPECT_EQ(col, (std::vector<std::size_t>{1, 0, 2}));
  EXPECT_DOUBLE_EQ(assignment_cost(c, col), 5.0);
}

TEST(MinCostAssignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-5.0, 20.0);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(trial % 7);  // 1..7: 7! = 5040 permutations
    std::vector<std::vector<double>> c(n, std::vector<double>(n));
    for (auto& row : c)
      for (double& x : row)
        x = trial % 3 == 0 ? std::round(u(rng)) : u(rng);  // integers: many ties
    const auto col = min_cost_assignment(c);
    std::vector<std::size_t> sorted = col;
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    ASSERT_EQ(sorted, perm) << "not a permutation, trial " << trial;
    double best = std::numeric_limits<double>::infinity();
    do best = std::min(best, assignment_cost(c, perm));
    while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_NEAR(assignment_cost(c, col), best, 1e-9) << "trial " << trial << ", n " << n;
  }
}

TEST(MinCostAssignment, RejectsBadMatrices) {
  EXPECT_TRUE(min_cost_assignment({}).empty());
  EXPECT_THROW(min_cost_assignment({{1, 2}, {3}}), std::invalid_argument);
  EXPECT_THROW(min_cost_assignment({{1, 2}}), std::invalid_argument);
  EXPECT_THROW(min_cost_assignment({{1, std::nan("")}, {0, 1}}), std::invalid_argument);
  EXPECT_THROW(min_cost_assignment({{std::numeric_limits<double>::infinity()}}),
               std::invalid_argument);
}

TEST(OptimalSlotAssignment, SwapsCrossedFollowers) {
  // Leader at the origin facing +x; triangle slots: follower 0 left (+y), follower 1 right (-y).
  // Follower 0 starts on the right and follower 1 on the left: fixed order would cross their
  // paths, optimal gives each the slot on its own side.
  const auto slots = formation_slots(FormationShape::triangle, 2, 1.0);
  const Pose2 leader{0.0, 0.0, 0.0};
  const std::vector<Vec2> start = {{-1.0, -0.6}, {-1.0, 0.6}};
  const auto got = optimal_slot_assignment(slots, leader, start);
  ASSERT_EQ(got.size(), 2u);
  expect_vec(got[0], slots[1]);
  expect_vec(got[1], slots[0]);
  // Already on their own sides: unchanged.
  const auto same = optimal_slot_assignment(slots, leader, {{-1.0, 0.6}, {-1.0, -0.6}});
  expect_vec(same[0], slots[0]);
  expect_vec(same[1], slots[1]);
  EXPECT_THROW(optimal_slot_assignment(slots, leader, {{0, 0}}), std::invalid_argument);
  EXPECT_TRUE(optimal_slot_assignment({}, leader, {}).empty());
}

TEST(OptimalSlotAssignment, UsesTheLeadersPose) {
  // Leader rotated by 180°: the body-frame left slot (+y) is at world -y.
  const auto slots = formation_slots(FormationShape::triangle, 2, 1.0);
  const Pose2 leader{0.0, 0.0, kPi};
  const auto got = optimal_slot_assignment(slots, leader, {{1.0, -0.6}, {1.0, 0.6}});
  expect_vec(got[0], slots[0]);
  expect_vec(got[1], slots[1]);
}

TEST(OptimalSlotAssignment, SynchronisedStraightPathsKeepTheirSeparation) {
  // CAPT's property. Optimality against swapping the goals of i and j gives
  //   |s_i − g_i|² + |s_j − g_j|² ≤ |s_i − g_j|² + |s_j − g_i|²  ⇔  (s_i − s_j)·(g_i − g_j) ≥ 0,
  // so on synchronised straight paths x(t) = (1−t)·s + t·g the pair's distance satisfies
  //   |Δ(t)|² = (1−t)²|Δs|² + t²|Δg|² + 2t(1−t)·Δs·Δg ≥ min(|Δs|, |Δg|)² / 2.
  // 40 random scatters of 30 followers onto a 30-slot triangle (spacing 1.5 m).
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-15.0, 5.0);
  const auto slots = formation_slots(FormationShape::triangle, 30, 1.5);
  const Pose2 leader{2.0, 1.0, 0.3};
  int fixed_violations = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<Vec2> start(30);
    for (Vec2& p : start) p = {u(rng), u(rng)};
    const auto got = optimal_slot_assignment(slots, leader, start);
    for (std::size_t i = 0; i < start.size(); ++i)
      for (std::size_t j = i + 1; j < start.size(); ++j) {
        const Vec2 ds = start[i] - start[j];
        const Vec2 dg = slot_position(leader, got[i]) - slot_position(leader, got[j]);
        EXPECT_GE(dot(ds, dg), -1e-9) << "trial " << trial << ", pair " << i << ", " << j;
        const double bound =
            std::min(std::hypot(ds.x, ds.y), std::hypot(dg.x, dg.y)) / std::sqrt(2.0);
        for (int k = 0; k <= 20; ++k) {
          const double t = k / 20.0;
          const Vec2 d = (1.0 - t) * ds + t * dg;
          EXPECT_GE(std::hypot(d.x, d.y), bound - 1e-9) << "trial " << trial << " t " << t;
        }
        const Vec2 dg_fixed = slot_position(leader, slots[i]) - slot_position(leader, slots[j]);
        if (dot(ds, dg_fixed) < 0.0) ++fixed_violations;
      }
  }
  EXPECT_GT(fixed_violations, 1000)
      << "the fixed order should often violate it (the test would be vacuous)";
}

}  // namespace
}  // namespace agv
