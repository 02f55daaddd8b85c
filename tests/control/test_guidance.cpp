// Guidance (NOTES.md on eq. 13): path following, slot tracking, VFH+ deflection, stop and hold.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "control/guidance.hpp"

namespace agv {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Scan {
  std::vector<double> ranges, angles;
  explicit Scan(int n = 360) {
    for (int k = 0; k < n; ++k) {
      angles.push_back(-kPi + 2.0 * kPi * k / n);
      ranges.push_back(kNaN);
    }
  }
  // A wall of returns at distance r over |angle| <= half_width.
  void block(double r, double half_width) {
    for (std::size_t k = 0; k < ranges.size(); ++k)
      if (std::abs(angles[k]) <= half_width) ranges[k] = r;
  }
};

Guidance make() { return Guidance(GuidanceParams{}, SmcParams{}, DriveParams{}, VfhParams{}); }

// Input for a vehicle seeing `scan`: the leader on `path` when one is given, else a follower.
GuidanceInput input(const Scan& scan, const WaypointPath* path = nullptr) {
  GuidanceInput in;
  in.is_leader = path != nullptr;
  in.path = path;
  in.speed_mps = 0.6;
  in.vfh.ranges = scan.ranges;
  in.vfh.angles = scan.angles;
  return in;
}

TEST(WaypointPath, ProjectionPointAndTangent) {
  WaypointPath path({{0, 0}, {4, 0}, {4, 3}});
  EXPECT_DOUBLE_EQ(path.length(), 7.0);  // 4 + 3
  std::size_t seg = 0;
  EXPECT_DOUBLE_EQ(path.project({2.0, 0.5}, seg), 2.0);  // foot (2, 0)
  EXPECT_EQ(seg, 0u);
  EXPECT_DOUBLE_EQ(path.project({4.5, 1.0}, seg), 5.0);  // foot (4, 1) on the second segment
  EXPECT_EQ(seg, 1u);
  // Progress never goes back: a point near the first segment still projects on the second.
  EXPECT_DOUBLE_EQ(path.project({1.0, 0.0}, seg), 4.0);
  const Vec2 q = path.point_at(5.5);
  EXPECT_DOUBLE_EQ(q.x, 4.0);
  EXPECT_DOUBLE_EQ(q.y, 1.5);
  EXPECT_DOUBLE_EQ(path.tangent_at(1.0).x, 1.0);
  EXPECT_DOUBLE_EQ(path.tangent_at(6.0).y, 1.0);
  EXPECT_DOUBLE_EQ(path.point_at(99.0).y, 3.0);
}

TEST(Guidance, LeaderOnPathInFreeSpaceTracksAtMissionSpeed) {
  Guidance g = make();
  WaypointPath path({{0, 0}, {20, 0}});
  Scan scan;
  GuidanceInput in = input(scan, &path);
  GuidanceOutput out;
  g.step(in, out);
  // Zero pose error (on the path, aligned): eq. (8) gives v = v_r and ω = ω_r = 0 exactly.
  EXPECT_EQ(out.mode, GuidanceMode::track);
  EXPECT_DOUBLE_EQ(out.command.v_mps, 0.6);
  EXPECT_DOUBLE_EQ(out.command.omega_radps, 0.0);
  ASSERT_TRUE(out.steering_rad.has_value());
  EXPECT_DOUBLE_EQ(*out.steering_rad, 0.0);
  EXPECT_FALSE(out.goal_reached);
}

TEST(Guidance, LeaderSlowsNearGoalThenHolds) {
  Guidance g = make();
  WaypointPath path({{0, 0}, {10, 0}});
  Scan scan;
  GuidanceInput in = input(scan, &path);
  in.pose = {9.5, 0.0, 0.0};
  GuidanceOutput out;
  g.step(in, out);
  // 0.5 m to go: v_r = min(0.6, 0.8·0.5) = 0.4.
  EXPECT_NEAR(out.command.v_mps, 0.4, 1e-12);
  in.pose = {9.9, 0.0, 0.0};
  in.time_s = 1.0;  // after the mode dwell (GuidanceParams::mode_dwell_s)
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::hold);
  EXPECT_TRUE(out.goal_reached);
  EXPECT_DOUBLE_EQ(out.command.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(out.command.omega_radps, 0.0);
  // Holding is latched: drifting back out of tolerance does not restart the mission.
  in.pose = {9.7, 0.0, 0.0};
  g.step(in, out);
  EXPECT_TRUE(out.goal_reached);
}

TEST(Guidance, ObstacleAheadDeflectsAndLeavesTracking) {
  Guidance g = make();
  WaypointPath path({{0, 0}, {20, 0}});
  Scan scan;
  scan.block(1.0, 0.35);  // a 40° wide obstacle 1 m ahead
  GuidanceInput in = input(scan, &path);
  GuidanceOutput out;
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::avoid);
  ASSERT_TRUE(out.steering_rad.has_value());
  EXPECT_GT(std::abs(*out.steering_rad), 0.35);  // outside the obstacle's span
  // It turns towards the free direction and never reverses in avoid mode.
  EXPECT_GE(out.command.v_mps, 0.0);
  EXPECT_EQ(std::signbit(out.command.omega_radps), std::signbit(*out.steering_rad));
}

TEST(Guidance, NoFreeDirectionStopsAndTurnsInPlace) {
  Guidance g = make();
  WaypointPath path({{0, 0}, {20, 0}});
  Scan scan;
  scan.block(0.3, kPi);  // surrounded at 0.3 m
  GuidanceInput in = input(scan, &path);
  GuidanceOutput out;
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::blocked);
  EXPECT_TRUE(out.no_free_direction);
  EXPECT_FALSE(out.steering_rad.has_value());
  EXPECT_DOUBLE_EQ(out.command.v_mps, 0.0);
  EXPECT_DOUBLE_EQ(std::abs(out.command.omega_radps), GuidanceParams{}.turn_in_place_radps);
}

TEST(Guidance, FollowerInSlotTracksTheSlotVelocity) {
  Guidance g = make();
  Scan scan;
  GuidanceInput in = input(scan);
  in.pose = {-1.3, 0.75, 0.0};
  in.formation_error = {0.0, 0.0};
  in.slot_pose = {-1.3, 0.75, 0.0};
  in.slot_velocity = {0.6, 0.0};
  GuidanceOutput out;
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::track);
  EXPECT_DOUBLE_EQ(out.command.v_mps, 0.6);
  EXPECT_DOUBLE_EQ(out.command.omega_radps, 0.0);
}

TEST(Guidance, FollowerFarFromSlotHeadsTowardsIt) {
  Guidance g = make();
  Scan scan;
  GuidanceInput in = input(scan);
  in.pose = {0.0, 0.0, 0.0};
  in.formation_error = {0.0, 5.0};  // slot 5 m to the left
  in.slot_pose = {0.0, 5.0, 0.0};
  GuidanceOutput out;
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::approach);
  EXPECT_NEAR(out.target_rad, kPi / 2, 1e-12);
  EXPECT_GT(out.command.omega_radps, 0.0);  // turns left
}

TEST(Guidance, FollowerHoldsInSlotOnceTheLeaderHolds) {
  Guidance g = make();
  Scan scan;
  GuidanceInput in = input(scan);
  in.pose = {0.0, 0.0, 0.2};
  in.formation_error = {0.01, 0.0};
  in.slot_pose = {0.01, 0.0, 0.0};
  in.leader_holding = true;
  GuidanceOutput out;
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::hold);
  EXPECT_DOUBLE_EQ(out.command.v_mps, 0.0);
  EXPECT_LT(out.command.omega_radps, 0.0);  // turns to the leader's heading 0
}

TEST(GuidanceParams, ValidateNamesTheField) {
  GuidanceParams p;
  EXPECT_TRUE(p.validate().empty());
  p.capture_leave_m = 0.1;
  p.lookahead_m = -1;
  const auto e = p.validate();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_NE(e[0].find("lookahead_m"), std::string::npos);
  EXPECT_NE(e[1].find("capture_leave_m"), std::string::npos);
}

}  // namespace
}  // namespace agv

namespace agv {
namespace {

// The leader tracking a straight path in free space, then an obstacle ahead at `range`.
GuidanceMode mode_with_obstacle_after_tracking(double range, double half_width, double t_s) {
  Guidance g = make();
  WaypointPath path({{0, 0}, {20, 0}});
  Scan free;
  GuidanceInput in = input(free, &path);
  GuidanceOutput out;
  in.time_s = 0.0;
  g.step(in, out);
  EXPECT_EQ(out.mode, GuidanceMode::track);
  Scan blocked;
  blocked.block(range, half_width);
  GuidanceInput in2 = input(blocked, &path);
  in2.time_s = t_s;
  g.step(in2, out);
  return out.mode;
}

TEST(GuidanceDwell, KeepsTheModeForTheDwellTime) {
  // An obstacle 1 m ahead (beyond the 0.5 m override) asks for avoid: not within 0.5 s.
  EXPECT_EQ(mode_with_obstacle_after_tracking(1.0, 0.35, 0.05), GuidanceMode::track);
  EXPECT_EQ(mode_with_obstacle_after_tracking(1.0, 0.35, 0.45), GuidanceMode::track);
  EXPECT_EQ(mode_with_obstacle_after_tracking(1.0, 0.35, 0.5), GuidanceMode::avoid);
}

TEST(GuidanceDwell, ObstacleInsideTheOverrideDistanceSwitchesAtOnce) {
  EXPECT_EQ(mode_with_obstacle_after_tracking(0.4, 0.35, 0.05), GuidanceMode::avoid);
}

TEST(GuidanceDwell, NoFreeDirectionSwitchesAtOnce) {
  EXPECT_EQ(mode_with_obstacle_after_tracking(0.3, kPi, 0.05), GuidanceMode::blocked);
}

TEST(GuidanceDwell, NoSwitchBackWithinTheDwell) {
  Guidance g = make();
  WaypointPath path({{0, 0}, {20, 0}});
  Scan near;
  near.block(0.4, 0.35);
  Scan free;
  GuidanceOutput out;
  GuidanceInput a = input(near, &path);
  a.time_s = 0.0;
  g.step(a, out);
  EXPECT_EQ(out.mode, GuidanceMode::avoid);
  GuidanceInput b = input(free, &path);
  for (const double t : {0.05, 0.25, 0.45}) {
    b.time_s = t;
    g.step(b, out);
    EXPECT_EQ(out.mode, GuidanceMode::avoid) << t;
  }
  b.time_s = 0.5;
  g.step(b, out);
  EXPECT_EQ(out.mode, GuidanceMode::track);
}

TEST(GuidanceDwell, ZeroDwellSwitchesAtOnce) {
  GuidanceParams p;
  p.mode_dwell_s = 0.0;
  Guidance g(p, SmcParams{}, DriveParams{}, VfhParams{});
  WaypointPath path({{0, 0}, {20, 0}});
  Scan free, ahead;
  ahead.block(1.0, 0.35);
  GuidanceOutput out;
  g.step(input(free, &path), out);
  EXPECT_EQ(out.mode, GuidanceMode::track);
  g.step(input(ahead, &path), out);
  EXPECT_EQ(out.mode, GuidanceMode::avoid);
}

TEST(GuidanceDwell, ParamsValidated) {
  GuidanceParams p;
  EXPECT_TRUE(p.validate().empty());
  p.mode_dwell_s = -1.0;
  ASSERT_EQ(p.validate().size(), 1u);
  EXPECT_EQ(p.validate().front(), "mode_dwell_s must be >= 0 (0 = none)");
}

}  // namespace
}  // namespace agv
