#include "control/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace agv {
namespace {

TEST(WheelSpeeds, PaperGeometryNumbers) {
  // v = 0.5, ω = 1, b/2 = 0.1435: v_R = 0.6435 m/s, v_L = 0.3565 m/s; over r = 0.033 m.
  const DriveParams p;
  const WheelSpeeds w = wheel_speeds({0.5, 1.0}, p);
  EXPECT_NEAR(w.right_radps, 0.6435 / 0.033, 1e-12);  // 19.5 rad/s
  EXPECT_NEAR(w.left_radps, 0.3565 / 0.033, 1e-12);   // 10.803 rad/s
  EXPECT_NEAR(w.right_radps, 19.5, 1e-12);
}

TEST(WheelSpeeds, BodyTwistIsTheInverse) {
  const DriveParams p;
  for (const Twist t : {Twist{0.5, 1.0}, Twist{-0.3, 2.5}, Twist{0.0, -4.0}, Twist{1.0, 0.0}}) {
    const Twist back = body_twist(wheel_speeds(t, p), p);
    EXPECT_NEAR(back.v_mps, t.v_mps, 1e-14);
    EXPECT_NEAR(back.omega_radps, t.omega_radps, 1e-13);
  }
  // And the other way: equal wheels → straight at r·ω_wheel.
  const Twist straight = body_twist({10.0, 10.0}, p);
  EXPECT_NEAR(straight.v_mps, 0.33, 1e-15);
  EXPECT_EQ(straight.omega_radps, 0.0);
}

void expect_within_limits(const Twist& t, const DriveParams& p) {
  constexpr double kTol = 1e-12;
  EXPECT_LE(std::abs(t.v_mps), p.max_speed_mps + kTol);
  EXPECT_LE(std::abs(t.omega_radps), p.max_yaw_rate_radps() + kTol);
  const WheelSpeeds w = wheel_speeds(t, p);
  EXPECT_LE(std::abs(w.right_radps), p.wheel_speed_limit_radps() + kTol);
  EXPECT_LE(std::abs(w.left_radps), p.wheel_speed_limit_radps() + kTol);
}

TEST(Saturate, KeepsCurvatureAndRespectsEveryLimit) {
  const DriveParams p;  // v_max 1, ω_max 1/0.1 = 10, wheel limit 1/0.033 rad/s (rim 1 m/s)
  for (const Twist cmd : {Twist{2.0, 0.0}, Twist{0.0, 20.0}, Twist{0.8, 3.0}, Twist{-3.0, 1.0},
                          Twist{5.0, -40.0}, Twist{0.2, 0.1}}) {
    const Twist s = saturate(cmd, p);
    expect_within_limits(s, p);
    // Same direction of travel, same curvature: cross product zero, scale in (0, 1].
    EXPECT_NEAR(s.v_mps * cmd.omega_radps - s.omega_radps * cmd.v_mps, 0.0, 1e-12);
    const double scale =
        std::abs(cmd.v_mps) > 0 ? s.v_mps / cmd.v_mps : s.omega_radps / cmd.omega_radps;
    EXPECT_GT(scale, 0.0);
    EXPECT_LE(scale, 1.0);
  }
}

TEST(Saturate, WorkedLimits) {
  const DriveParams p;
  // Pure speed: 2 m/s → 1 m/s.
  EXPECT_NEAR(saturate({2.0, 0.0}, p).v_mps, 1.0, 1e-15);
  // Pure rotation: the wheels bind first (rim 1 m/s at b/2): ω = 1/0.1435 = 6.9686 rad/s < 10.
  EXPECT_NEAR(saturate({0.0, 20.0}, p).omega_radps, 1.0 / 0.1435, 1e-12);
  // v = 0.8, ω = 3: v_R = 0.8 + 0.4305 = 1.2305 m/s > 1 → scale 1/1.2305.
  const Twist s = saturate({0.8, 3.0}, p);
  EXPECT_NEAR(s.v_mps, 0.8 / 1.2305, 1e-12);
  EXPECT_NEAR(s.omega_radps, 3.0 / 1.2305, 1e-12);
  // Within every limit: untouched, bit for bit.
  EXPECT_EQ(saturate({0.2, 0.1}, p), (Twist{0.2, 0.1}));
  // An explicit wheel limit above the derived one lets the yaw-rate limit bind: 20 → 10.
  DriveParams fast = p;
  fast.max_wheel_speed_radps = 100.0;
  EXPECT_NEAR(saturate({0.0, 20.0}, fast).omega_radps, 10.0, 1e-12);
  // Non-finite commands stop the vehicle.
  EXPECT_EQ(saturate({std::numeric_limits<double>::quiet_NaN(), 1.0}, p), Twist{});
}

TEST(DriveParams, Validate) {
  EXPECT_TRUE(DriveParams{}.validate().empty());
  DriveParams bad;
  bad.track_m = 0.0;
  bad.max_wheel_speed_radps = -1.0;
  const auto e = bad.validate();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0], "track_m must be > 0");
}

TEST(Integrate, StraightLine) {
  // θ = π/4, v = 2, dt = 0.5: 1 m along the diagonal.
  const Pose2 q = integrate({1.0, 1.0, kPi / 4}, {2.0, 0.0}, 0.5);
  EXPECT_NEAR(q.x, 1.0 + std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q.y, 1.0 + std::sqrt(0.5), 1e-15);
  EXPECT_EQ(q.theta, kPi / 4);
}

TEST(Integrate, QuarterCircleEndsExactlyOnTheArc) {
  // v = 1, ω = π/2 for 1 s: a quarter circle of radius 2/π from heading 0, ending at (R, R).
  const double r = 2.0 / kPi;
  const Pose2 q = integrate({0.0, 0.0, 0.0}, {1.0, kPi / 2}, 1.0);
  EXPECT_NEAR(q.x, r, 1e-15);
  EXPECT_NEAR(q.y, r, 1e-15);
  EXPECT_NEAR(q.theta, kPi / 2, 1e-15);
  // Exact arcs compose: 100 steps of 0.01 s land on the same point as one step of 1 s.
  Pose2 p{0.0, 0.0, 0.0};
  for (int k = 0; k < 100; ++k) p = integrate(p, {1.0, kPi / 2}, 0.01);
  EXPECT_NEAR(p.x, r, 1e-13);
  EXPECT_NEAR(p.y, r, 1e-13);
  EXPECT_NEAR(p.theta, kPi / 2, 1e-13);
}

TEST(Integrate, TinyTurnIsContinuousAcrossTheSeriesThreshold) {
  // For dθ = ω·dt around the 1e-6 switch to the series, the lateral displacement must follow
  // v·dt·(dθ/2 − dθ³/24) to full relative precision, on both sides of the switch. Computing
  // (1 − cos dθ)/dθ directly loses ~4 digits here (1 − cos 1e-6 ≈ 5e-13 sits at 1e-16 spacing).
  for (double dth : {0.5e-6, 0.999e-6, 1.001e-6, 2e-6, 1e-5, 1e-4}) {
    const Pose2 q = integrate({0.0, 0.0, 0.0}, {1.0, dth}, 1.0);
    const double want_y = dth / 2 - dth * dth * dth / 24;
    const double want_x = 1.0 - dth * dth / 6;
    EXPECT_NEAR(q.y / want_y, 1.0, 1e-12) << "dth=" << dth;
    EXPECT_NEAR(q.x, want_x, 1e-15) << "dth=" << dth;
  }
  // ω = 0 exactly is the straight line.
  const Pose2 s = integrate({0.0, 0.0, 0.0}, {1.0, 0.0}, 1.0);
  EXPECT_EQ(s.x, 1.0);
  EXPECT_EQ(s.y, 0.0);
}

TEST(Integrate, HeadingWrapsToMinusPiPi) {
  // θ = 3 turning at 1 rad/s for 1 s: 4 − 2π = −2.2832.
  EXPECT_NEAR(integrate({0.0, 0.0, 3.0}, {0.0, 1.0}, 1.0).theta, 4.0 - 2.0 * kPi, 1e-15);
  EXPECT_NEAR(integrate({0.0, 0.0, -3.0}, {0.0, -1.0}, 1.0).theta, 2.0 * kPi - 4.0, 1e-15);
  // Exactly π stays π (the interval is (−π, π]); a half turn from 0 clockwise gives +π too.
  EXPECT_EQ(integrate({0.0, 0.0, kPi / 2}, {0.0, kPi / 2}, 1.0).theta, kPi);
  EXPECT_EQ(integrate({0.0, 0.0, 0.0}, {0.0, -kPi}, 1.0).theta, kPi);
}

}  // namespace
}  // namespace agv

namespace agv {
namespace {

TEST(AccelerationLimit, EachAxisMovesAtMostLimitTimesDt) {
  const DriveParams p;  // 2.5 m/s², 10 rad/s²
  const Twist c = limit_acceleration({0.0, 0.0}, {0.5, 1.0}, 0.05, p);
  EXPECT_NEAR(c.v_mps, 0.125, 1e-12);
  EXPECT_NEAR(c.omega_radps, 0.5, 1e-12);
  const Twist back = limit_acceleration({0.5, 1.0}, {0.0, -1.0}, 0.05, p);  // braking too
  EXPECT_NEAR(back.v_mps, 0.375, 1e-12);
  EXPECT_NEAR(back.omega_radps, 0.5, 1e-12);
}

TEST(AccelerationLimit, WithinTheLimitsTheCommandIsKeptBitForBit) {
  const DriveParams p;
  const Twist w{0.51, 0.2};
  EXPECT_EQ(limit_acceleration({0.5, 0.1}, w, 0.05, p), w);
  DriveParams none;
  none.max_linear_accel_mps2 = 0.0;
  none.max_angular_accel_radps2 = 0.0;
  EXPECT_EQ(limit_acceleration({0.0, 0.0}, {1.0, -3.0}, 0.05, none), (Twist{1.0, -3.0}));
  EXPECT_EQ(limit_acceleration({0.0, 0.0}, {1.0, -3.0}, 0.0, p), (Twist{1.0, -3.0}));
}

TEST(AccelerationLimit, ResultStaysWithinTheVelocityLimits) {
  const DriveParams p;
  // At the wheel limit turning one way; the wanted command turns hard the other way.
  const Twist prev = saturate({1.0, 3.0}, p);
  const Twist c = limit_acceleration(prev, saturate({0.0, -6.0}, p), 0.05, p);
  expect_within_limits(c, p);
}

}  // namespace
}  // namespace agv
