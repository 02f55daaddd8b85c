#include "control/motion_quality.hpp"

#include <gtest/gtest.h>

namespace agv {
namespace {

constexpr double kDt = 0.05;

TEST(MotionQuality, CountsModeChangesAndTheQuickOnes) {
  MotionQualityMeter m;
  const GuidanceMode modes[] = {GuidanceMode::idle,    GuidanceMode::approach,  // from idle: no
                                GuidanceMode::track,   GuidanceMode::avoid,     // quick
                                GuidanceMode::avoid,   GuidanceMode::avoid,
                                GuidanceMode::approach};
  for (int k = 0; k < 7; ++k) m.add(k * kDt, kDt, modes[k], {});
  EXPECT_EQ(m.result().mode_changes, 3);        // approach→track, track→avoid, avoid→approach
  EXPECT_EQ(m.result().quick_mode_changes, 1);  // track→avoid one period after approach→track
}

TEST(MotionQuality, TurnReversalsNeedASwingAboveTheThreshold) {
  MotionQualityMeter m;
  // +0.2 → −0.2: a swing of 0.4, not a reversal; −0.2 → +0.6: 0.8, one; +0.6 → −0.3: 0.9, one.
  // Zero between excursions belongs to none.
  const double w[] = {0.1, 0.2, -0.2, 0.0, 0.3, 0.6, 0.5, -0.3, -0.1};
  for (int k = 0; k < 9; ++k) m.add(k * kDt, kDt, GuidanceMode::approach, {0.0, w[k]});
  EXPECT_EQ(m.result().turn_reversals, 2);
}

TEST(MotionQuality, PeakAndRmsAcceleration) {
  MotionQualityMeter m;
  m.add(0.0, kDt, GuidanceMode::track, {0.1, 0.5});  // from rest: 2 m/s², 10 rad/s²
  m.add(kDt, kDt, GuidanceMode::track, {0.1, 0.5});  // 0
  const MotionQuality& q = m.result();
  EXPECT_NEAR(q.peak_linear_accel_mps2, 2.0, 1e-12);
  EXPECT_NEAR(q.peak_angular_accel_radps2, 10.0, 1e-12);
  EXPECT_NEAR(q.rms_angular_accel_radps2(), std::sqrt(50.0), 1e-12);
  MotionQuality total;
  total.combine(q);
  total.combine(MotionQuality{.mode_changes = 2, .samples = 2});
  EXPECT_EQ(total.mode_changes, 2);
  EXPECT_NEAR(total.rms_angular_accel_radps2(), 5.0, 1e-12);  // 100 / 4 samples
}

}  // namespace
}  // namespace agv
