// Latency (control/latency.hpp): the delay line, the command acting at a time, and the pose
// dead-reckoned over the latency, a scan seen from another frame.
#include <gtest/gtest.h>

#include <cmath>

#include "control/kinematics.hpp"
#include "control/latency.hpp"

namespace agv {
namespace {

TEST(DelayLine, ValueAtIsTheLastTakenAtOrBefore) {
  DelayLine<double> d;
  EXPECT_DOUBLE_EQ(d.value_at(1.0, -1.0), -1.0);  // empty: the fallback
  d.push(0.0, 10.0, 1.0);
  d.push(0.1, 11.0, 1.0);
  d.push(0.2, 12.0, 1.0);
  EXPECT_DOUBLE_EQ(d.value_at(0.15, -1.0), 11.0);
  EXPECT_DOUBLE_EQ(d.value_at(0.3 - 0.1, -1.0), 12.0);  // 0.19999…: the slack
  EXPECT_DOUBLE_EQ(d.value_at(-5.0, -1.0), 10.0);       // all later: the oldest
}

TEST(DelayLine, ForgetsWhatIsOlderThanTheWindowButOne) {
  DelayLine<double> d;
  for (int k = 0; k <= 10; ++k) d.push(0.1 * k, k, 0.25);
  EXPECT_DOUBLE_EQ(d.value_at(0.75, -1.0), 7.0);  // 1.0 − 0.25 lies after sample 7
  EXPECT_LE(d.items().size(), 5u);
}

TEST(Latency, ACommandActsItsLatencyAfterItWasSent) {
  DelayLine<Twist> sent;
  sent.push(0.0, {0.5, 0.0}, 1.0);
  sent.push(0.05, {0.6, 0.0}, 1.0);
  EXPECT_DOUBLE_EQ(acting_command(sent, 0.05, 0.1).v_mps, 0.0);  // nothing acts yet
  EXPECT_DOUBLE_EQ(acting_command(sent, 0.1, 0.1).v_mps, 0.5);
  EXPECT_DOUBLE_EQ(acting_command(sent, 0.15, 0.1).v_mps, 0.6);
  EXPECT_DOUBLE_EQ(acting_command(sent, 0.05, 0.0).v_mps, 0.6);  // no latency: the last sent
}

TEST(Latency, PredictionMatchesTheDelayedMotion) {
  // A vehicle applies each command 0.1 s after it was sent; its pose reaches the decision 0.1 s
  // late. The prediction from that pose to when the next command acts is where it will be.
  constexpr double dt = 0.05, lp = 0.1, lc = 0.1;
  DelayLine<Twist> sent;
  DelayLine<Pose2> poses;
  Pose2 truth{};
  double t = 0.0;
  for (int k = 0; k < 40; ++k) {
    poses.push(t, truth, lp + lc + dt);
    const Twist cmd{0.5, 0.8 * std::sin(0.3 * k)};
    sent.push(t, cmd, lp + lc + dt);
    truth = integrate(truth, acting_command(sent, t, lc), dt);
    t += dt;
  }
  // Decision at t: the pose measured at t − lp, predicted to t + lc.
  poses.push(t, truth, lp + lc + dt);
  const auto* measured = poses.item_at(t - lp);
  const Pose2 predicted = predict_pose(measured->value, measured->time_s, t + lc, sent, lc);
  // The truth at t + lc: the commands sent by t − dt keep acting (the next one acts at t + lc).
  Pose2 ahead = truth;
  for (double s = t; s < t + lc - 1e-9; s += dt)
    ahead = integrate(ahead, acting_command(sent, s, lc), dt);
  EXPECT_NEAR(predicted.x, ahead.x, 1e-9);
  EXPECT_NEAR(predicted.y, ahead.y, 1e-9);
  EXPECT_NEAR(predicted.theta, ahead.theta, 1e-9);
  // Without the prediction the decision would be 0.2 s × 0.5 m/s behind.
  EXPECT_GT(norm(measured->value.position() - ahead.position()), 0.09);
}

TEST(Latency, NoHorizonNoChange) {
  DelayLine<Twist> sent;
  sent.push(0.0, {1.0, 0.0}, 1.0);
  const Pose2 p{1.0, 2.0, 0.5};
  const Pose2 q = predict_pose(p, 1.0, 1.0, sent, 0.0);
  EXPECT_DOUBLE_EQ(q.x, p.x);
  EXPECT_DOUBLE_EQ(q.y, p.y);
  EXPECT_DOUBLE_EQ(q.theta, p.theta);
}

TEST(ScanInFrame, ReturnsLandOnTheSameWorldPoints) {
  // A vehicle at (1, 2) heading 90° sees a wall point 2 m ahead (world (1, 4)) and one 1 m to
  // its left (world (0, 2)); from the frame at (1, 3) heading 0 they are 1 m at +90° and
  // sqrt(2) m at −135° (behind on its right).
  const Pose2 scan{1.0, 2.0, kPi / 2};
  const Pose2 frame{1.0, 3.0, 0.0};
  const double ranges[] = {2.0, 1.0, std::nan("")};
  const double angles[] = {0.0, kPi / 2, -kPi / 2};
  FrameScan out;
  scan_in_frame(scan, frame, ranges, angles, out);
  ASSERT_EQ(out.ranges.size(), 3u);
  EXPECT_NEAR(out.ranges[0], 1.0, 1e-12);
  EXPECT_NEAR(out.angles[0], kPi / 2, 1e-12);
  EXPECT_NEAR(out.ranges[1], std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(out.angles[1], -3 * kPi / 4, 1e-12);
  // No return: still none, its direction turned by the heading difference (world +x: ahead).
  EXPECT_TRUE(std::isnan(out.ranges[2]));
  EXPECT_NEAR(out.angles[2], 0.0, 1e-12);
}

TEST(ScanInFrame, SameFrameChangesNothingAndAnglesStayWrapped) {
  const Pose2 pose{-3.0, 0.5, 3.0};
  const double ranges[] = {0.7, 1.3, 2.2};
  const double angles[] = {-3.1, 0.4, 3.1};
  FrameScan out;
  scan_in_frame(pose, pose, ranges, angles, out);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(out.ranges[k], ranges[k], 1e-12);
    EXPECT_NEAR(std::remainder(out.angles[k] - angles[k], 2 * kPi), 0.0, 1e-12);
    EXPECT_GT(out.angles[k], -kPi);
    EXPECT_LE(out.angles[k], kPi);
  }
  // Spans of different lengths: the extra entries are ignored.
  scan_in_frame(pose, pose, std::span<const double>(ranges, 2), angles, out);
  EXPECT_EQ(out.ranges.size(), 2u);
  EXPECT_EQ(out.angles.size(), 2u);
}

}  // namespace
}  // namespace agv
