// Latency (control/latency.hpp): the delay line, the command acting at a time, and the pose
// dead-reckoned over the latency.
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

}  // namespace
}  // namespace agv
