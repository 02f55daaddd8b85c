// Recovery (control/recovery.hpp): back off, rotate, wait, stand; and the free point of a slot
// that lies in an obstacle. One test per rule.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "control/guidance.hpp"
#include "control/recovery.hpp"

namespace agv {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDt = 0.05;

struct Scan {
  std::vector<double> ranges, angles;
  Scan() {
    for (int k = 0; k < 360; ++k) {
      angles.push_back(-kPi + 2.0 * kPi * k / 360.0);
      ranges.push_back(kNaN);
    }
  }
  void block_rear(double r) {
    for (std::size_t k = 0; k < ranges.size(); ++k)
      if (std::abs(angles[k]) > 0.8 * kPi) ranges[k] = r;
  }
};

/// Drives a Recovery: `free` says whether VFH+ finds a direction; the pose follows the commands.
struct Driver {
  RecoveryParams p{};
  Recovery r{p, 1.0};
  Scan scan;
  double t = 0.0;
  Pose2 pose{};
  RecoveryOutput out;

  RecoveryPhase step(bool free, double target_rad = 0.5) {
    RecoveryInput in;
    in.time_s = t;
    in.pose = pose;
    if (free) in.steering_rad = 0.0;
    in.target_rad = target_rad;
    in.ranges = scan.ranges;
    in.angles = scan.angles;
    r.step(in, out);
    pose = integrate(pose, out.command, kDt);
    t += kDt;
    return out.phase;
  }
};

TEST(Recovery, FreeDirectionLeavesGuidanceInCharge) {
  Driver d;
  EXPECT_EQ(d.step(true), RecoveryPhase::none);
}

TEST(Recovery, NoFreeDirectionBacksOffFirst) {
  Driver d;
  EXPECT_EQ(d.step(false), RecoveryPhase::back_off);
  EXPECT_DOUBLE_EQ(d.out.command.v_mps, -RecoveryParams{}.back_off_speed_mps);
  EXPECT_DOUBLE_EQ(d.out.command.omega_radps, 0.0);
}

TEST(Recovery, BackOffEndsAfterItsDistanceThenRotatesTowardsTheTarget) {
  Driver d;
  int steps = 0;
  while (d.step(false, -1.0) == RecoveryPhase::back_off) ++steps;
  EXPECT_EQ(d.out.phase, RecoveryPhase::rotate);
  EXPECT_NEAR(std::hypot(d.pose.x, d.pose.y), d.p.back_off_distance_m, 0.02);
  EXPECT_NEAR(steps * kDt, d.p.back_off_distance_m / d.p.back_off_speed_mps, 2 * kDt);
  EXPECT_LT(d.out.command.omega_radps, 0.0);  // target on the right
  EXPECT_DOUBLE_EQ(d.out.command.v_mps, 0.0);
}

TEST(Recovery, ObstacleBehindSkipsTheBackOff) {
  Driver d;
  d.scan.block_rear(0.3);  // within rear_clearance_m
  EXPECT_EQ(d.step(false), RecoveryPhase::rotate);
  EXPECT_GT(d.out.command.omega_radps, 0.0);  // target on the left
}

TEST(Recovery, RotationEndsOnceAFreeDirectionIsAheadThenWaits) {
  Driver d;
  d.scan.block_rear(0.3);
  d.step(false);
  EXPECT_EQ(d.step(true), RecoveryPhase::wait);
  EXPECT_DOUBLE_EQ(d.out.command.omega_radps, 0.0);
  EXPECT_DOUBLE_EQ(d.out.command.v_mps, 0.0);
}

TEST(Recovery, NeverRotatesLongerThanMaxRotate) {
  Driver d;
  d.scan.block_rear(0.3);
  double rotating = 0.0, longest = 0.0;
  for (int k = 0; k < 1200; ++k) {  // 60 s with no free direction at all
    rotating = d.step(false) == RecoveryPhase::rotate ? rotating + kDt : 0.0;
    longest = std::max(longest, rotating);
  }
  EXPECT_LE(longest, d.p.max_rotate_s + kDt + 1e-9);
  EXPECT_GT(longest, 0.0);
}

TEST(Recovery, WaitEndsAfterWaitTime) {
  Driver d;
  d.scan.block_rear(0.3);
  d.step(false);
  d.step(true);  // rotate → wait
  int waiting = 1;
  while (d.step(false) == RecoveryPhase::wait) ++waiting;
  EXPECT_NEAR(waiting * kDt, d.p.wait_s, kDt + 1e-9);
}

TEST(Recovery, OutOfAttemptsItStandsUntilADirectionIsFree) {
  Driver d;
  d.scan.block_rear(0.3);
  int cycles = 0;
  RecoveryPhase last = RecoveryPhase::none;
  for (int k = 0; k < 400 && last != RecoveryPhase::stand; ++k) {
    const RecoveryPhase ph = d.step(false);
    if (ph == RecoveryPhase::rotate && last != RecoveryPhase::rotate) ++cycles;
    last = ph;
  }
  EXPECT_EQ(last, RecoveryPhase::stand);
  EXPECT_EQ(cycles, d.p.max_attempts);
  EXPECT_DOUBLE_EQ(d.out.command.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(d.out.command.omega_radps, 0.0);
  EXPECT_EQ(d.step(false), RecoveryPhase::stand);
  EXPECT_EQ(d.step(true), RecoveryPhase::none);
}

TEST(Recovery, DrivingFreeLongEnoughRestoresTheAttempts) {
  Driver d;
  d.scan.block_rear(0.3);
  for (int k = 0; k < 400 && d.out.phase != RecoveryPhase::stand; ++k) d.step(false);
  ASSERT_EQ(d.out.phase, RecoveryPhase::stand);
  d.step(true);                                    // free: back to guidance
  EXPECT_EQ(d.step(false), RecoveryPhase::stand);  // no attempts left yet
  d.step(true);
  for (double s = 0.0; s < d.p.attempts_reset_s + kDt; s += kDt) d.step(true);
  EXPECT_EQ(d.step(false), RecoveryPhase::rotate);  // a fresh cycle
}

/// A grid with an occupied disc (certainty 1) of radius r at c.
struct Grid {
  std::vector<float> cells;
  GridView view;
  Grid(Vec2 c, double r) {
    view.resolution_m = 0.05;
    view.origin_x_m = -5.0;
    view.origin_y_m = -5.0;
    view.width = view.height = 200;
    cells.assign(200 * 200, 0.0f);
    for (int iy = 0; iy < 200; ++iy)
      for (int ix = 0; ix < 200; ++ix) {
        const Vec2 q{-5.0 + (ix + 0.5) * 0.05, -5.0 + (iy + 0.5) * 0.05};
        if (norm(q - c) <= r) cells[static_cast<std::size_t>(iy * 200 + ix)] = 1.0f;
      }
    view.certainty = cells.data();
  }
};

TEST(SlotFreePoint, AFreeSlotIsKept) {
  Grid g({2.0, 2.0}, 0.5);
  EXPECT_FALSE(slot_free_point(g.view, {0.0, 0.0}, {-1.0, 1.0}, RecoveryParams{}).has_value());
}

TEST(SlotFreePoint, ASlotInAnObstacleIsPulledBackTowardsTheLeaderUntilClear) {
  const RecoveryParams p{};
  Grid g({2.0, 0.0}, 0.5);
  const auto q = slot_free_point(g.view, {0.0, 0.0}, {2.0, 0.0}, p);
  ASSERT_TRUE(q.has_value());
  EXPECT_NEAR(q->y, 0.0, 1e-12);                          // on the leader→slot line
  EXPECT_FALSE(near_obstacle(g.view, *q, p));             // clear
  EXPECT_GT(q->x, 2.0 - 0.5 - p.slot_clearance_m - 0.1);  // the nearest such point
  EXPECT_LT(q->x, 2.0 - 0.5 - p.slot_clearance_m + 0.05);
}

TEST(SlotFreePoint, NoFreePointOnTheLineKeepsTheSlot) {
  Grid g({1.0, 0.0}, 1.5);  // covers the leader too
  EXPECT_FALSE(slot_free_point(g.view, {0.0, 0.0}, {2.0, 0.0}, RecoveryParams{}).has_value());
}

TEST(SlotFreePoint, TheFollowerSteersToTheFreePoint) {
  Grid g({2.0, 0.0}, 0.5);
  Guidance guidance(GuidanceParams{}, SmcParams{}, DriveParams{}, VfhParams{});
  Scan scan;
  GuidanceInput in;
  in.pose = {-1.0, 0.0, 0.0};
  in.leader_position = {0.0, 0.0};
  in.slot_pose = {2.0, 0.0, 0.0};
  in.formation_error = {3.0, 0.0};
  in.vfh.ranges = scan.ranges;
  in.vfh.angles = scan.angles;
  in.vfh.grid = g.view;
  GuidanceOutput out;
  guidance.step(in, out);
  EXPECT_LT(out.target.x, 2.0 - 0.5);
  EXPECT_GT(out.target.x, 0.0);
  EXPECT_NEAR(out.target.y, 0.0, 1e-12);
}

}  // namespace
}  // namespace agv
