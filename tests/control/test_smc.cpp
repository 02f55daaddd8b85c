#include "control/smc.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "control/kinematics.hpp"

namespace agv {
namespace {

TEST(PoseError, RotatesIntoTheVehicleFrame) {
  // Vehicle at (1,1) facing +y; reference at (1,3) facing −x: 2 m straight ahead, e_θ = +π/2.
  const PoseError e = pose_error({1.0, 1.0, kPi / 2}, {1.0, 3.0, kPi});
  EXPECT_NEAR(e.ex_m, 2.0, 1e-15);
  EXPECT_NEAR(e.ey_m, 0.0, 1e-15);
  EXPECT_NEAR(e.etheta_rad, kPi / 2, 1e-15);
  // Reference to the right of a vehicle facing +x: e_y < 0.
  const PoseError r = pose_error({0.0, 0.0, 0.0}, {0.5, -0.25, 0.0});
  EXPECT_DOUBLE_EQ(r.ex_m, 0.5);
  EXPECT_DOUBLE_EQ(r.ey_m, -0.25);
}

TEST(PoseError, HeadingErrorIsWrapped) {
  // θ_r − θ = 3 − (−3) = 6 → 6 − 2π = −0.2832 (the short way round).
  EXPECT_NEAR(pose_error({0, 0, -3.0}, {0, 0, 3.0}).etheta_rad, 6.0 - 2 * kPi, 1e-15);
  EXPECT_EQ(pose_error({0, 0, 0.0}, {0, 0, kPi}).etheta_rad, kPi);
  EXPECT_EQ(pose_error({0, 0, kPi}, {0, 0, 0.0}).etheta_rad, kPi);  // −π maps to +π
}

TEST(SlidingSurface, Eq6WithLateralGain) {
  SmcParams p;
  const PoseError e{0.3, 0.5, 0.1};
  const SlidingSurface s = sliding_surface(e, 2.0, p);
  EXPECT_EQ(s.s1, 0.3);
  EXPECT_DOUBLE_EQ(s.s2, 0.1 + std::atan(1.0));  // arctan(v_r·e_y) = arctan(1)
  p.k_y = 3.0;
  EXPECT_DOUBLE_EQ(sliding_surface(e, 2.0, p).s2, 0.1 + std::atan(3.0));
}

TEST(Switching, SignAndSaturation) {
  EXPECT_EQ(switching(0.3, 0.1, SwitchingLaw::sign), 1.0);
  EXPECT_EQ(switching(-1e-300, 0.1, SwitchingLaw::sign), -1.0);
  EXPECT_EQ(switching(0.0, 0.1, SwitchingLaw::sign), 0.0);
  EXPECT_EQ(switching(0.05, 0.1, SwitchingLaw::saturation), 0.5);
  EXPECT_EQ(switching(-0.025, 0.1, SwitchingLaw::saturation), -0.25);
  EXPECT_EQ(switching(0.3, 0.1, SwitchingLaw::saturation), 1.0);
  EXPECT_EQ(switching(-7.0, 0.1, SwitchingLaw::saturation), -1.0);
  EXPECT_EQ(switching(0.0, 0.1, SwitchingLaw::saturation), 0.0);
  EXPECT_EQ(switching(0.05, 0.0, SwitchingLaw::saturation), 1.0);  // zero width = sign
}

TEST(SmcControl, ZeroErrorFeedsTheReferenceThroughExactly) {
  for (const SwitchingLaw law : {SwitchingLaw::sign, SwitchingLaw::saturation}) {
    SmcParams p;
    p.law = law;
    const TrackingReference ref{{1.0, 2.0, 0.3}, 0.7, -0.4, 0.25};
    const Twist u = smc_control({}, ref, p);
    EXPECT_EQ(u.v_mps, 0.7);
    EXPECT_EQ(u.omega_radps, -0.4);
  }
}

TEST(SmcControl, SignLawAheadAddsK1) {
  // e = (0.3, 0, 0), v_r = 0.5, ω_r = 0: numerator 0, so ω = 0; v = v_r·cos 0 + k1·sgn(0.3).
  SmcParams p;
  p.law = SwitchingLaw::sign;
  const Twist u = smc_control({0.3, 0.0, 0.0}, {{}, 0.5, 0.0, 0.0}, p);
  EXPECT_EQ(u.omega_radps, 0.0);
  EXPECT_EQ(u.v_mps, 0.5 + 2.0);
  const Twist behind = smc_control({-0.3, 0.0, 0.0}, {{}, 0.5, 0.0, 0.0}, p);
  EXPECT_EQ(behind.v_mps, 0.5 - 2.0);
}

TEST(SmcControl, BoundaryLayerIsProportionalInside) {
  // s1 = φ1/2 → sat = 1/2 → v = v_r + k1/2 = 0.5 + 1.
  SmcParams p;
  const Twist u = smc_control({0.5 * p.phi1_m, 0.0, 0.0}, {{}, 0.5, 0.0, 0.0}, p);
  EXPECT_EQ(u.v_mps, 1.5);
  // s2 = φ2/4 from the heading alone (e_y = 0): ω = k2/4 = 0.5, then v = v_r·cos e_θ.
  const double eth = 0.25 * p.phi2_rad;
  const Twist w = smc_control({0.0, 0.0, eth}, {{}, 0.5, 0.0, 0.0}, p);
  // numerator: ω_r + ∂α/∂e_y·v_r·sin e_θ + k2·sat = 0 + 0.5·0.5·sin(0.025) + 2·0.25
  EXPECT_DOUBLE_EQ(w.omega_radps, 0.25 * std::sin(eth) + 0.5);
  EXPECT_DOUBLE_EQ(w.v_mps, 0.5 * std::cos(eth));
}

TEST(SmcControl, FullEq8WorkedExample) {
  // e = (0.2, 0.4, 0.1), v_r = 1, ω_r = 0.3, dv_r = 0.5, k_y = 2, sign law.
  // k_y·v_r·e_y = 0.8, q = 1.64; ∂α/∂v_r = 0.8/1.64, ∂α/∂e_y = 2/1.64.
  // s2 = 0.1 + atan(0.8) > 0 → sgn = 1.
  // ω = (0.3 + 0.8/1.64·0.5 + 2/1.64·sin 0.1 + 2) / (1 + 2/1.64·0.2)
  // v = 0.4·ω + cos 0.1 + 2·sgn(0.2)
  SmcParams p;
  p.k_y = 2.0;
  p.law = SwitchingLaw::sign;
  const Twist u = smc_control({0.2, 0.4, 0.1}, {{}, 1.0, 0.3, 0.5}, p);
  const double omega =
      (0.3 + 0.8 / 1.64 * 0.5 + 2.0 / 1.64 * std::sin(0.1) + 2.0) / (1.0 + 2.0 / 1.64 * 0.2);
  EXPECT_NEAR(u.omega_radps, omega, 1e-14);
  EXPECT_NEAR(u.v_mps, 0.4 * omega + std::cos(0.1) + 2.0, 1e-14);
}

TEST(SmcControl, DenominatorGuard) {
  // k_y = 1, v_r = 1, e_y = 0 → ∂α/∂e_y = 1; denominator 1 + e_x.
  // Numerator = ω_r = 0.3 (e_θ = 0, s2 = 0 → sat 0). Guard 0.2.
  SmcParams p;
  const TrackingReference ref{{}, 1.0, 0.3, 0.0};
  EXPECT_NEAR(smc_control({-1.0, 0.0, 0.0}, ref, p).omega_radps, 0.3 / 0.2, 1e-15);  // den 0 → +0.2
  EXPECT_NEAR(smc_control({-0.9, 0.0, 0.0}, ref, p).omega_radps, 0.3 / 0.2, 1e-15);  // 0.1 → 0.2
  EXPECT_NEAR(smc_control({-1.1, 0.0, 0.0}, ref, p).omega_radps, -0.3 / 0.2, 1e-15);  // −0.1 → −0.2
  EXPECT_NEAR(smc_control({-2.0, 0.0, 0.0}, ref, p).omega_radps, -0.3, 1e-15);  // −1: untouched
  EXPECT_NEAR(smc_control({-0.5, 0.0, 0.0}, ref, p).omega_radps, 0.6, 1e-15);   // 0.5: untouched
  // v from the first row with the guarded ω: e_y = 0 so v = v_r + k1·sat(−1/0.1) = 1 − 2.
  EXPECT_NEAR(smc_control({-1.0, 0.0, 0.0}, ref, p).v_mps, -1.0, 1e-15);
}

TEST(SmcParams, Validate) {
  EXPECT_TRUE(SmcParams{}.validate().empty());
  SmcParams bad;
  bad.k1 = 0.0;
  bad.phi2_rad = -1.0;
  bad.min_denominator = 1.5;
  const auto e = bad.validate();
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[0], "k1 must be > 0");
  EXPECT_EQ(e[1], "phi2_rad must be > 0");
  EXPECT_EQ(e[2], "min_denominator must be in (0, 1]");
}

// ---------- closed loop: SMC + saturation + exact kinematics ----------

struct RefState {
  Pose2 pose;
  double v, omega;
};

struct LoopResult {
  double settle_time_s = -1.0;  ///< first time after which the position error stays < tol
  double final_position_error = 0.0;
  double final_heading_error = 0.0;
  double error_at_1s = 0.0;
};

LoopResult run_loop(Pose2 start, const std::function<RefState(double)>& reference,
                    const SmcParams& smc, double duration_s, double tol_m) {
  const DriveParams drive;
  constexpr double dt = 0.02;  // 50 Hz; boundary layers 0.1 >= k·dt = 0.04
  Pose2 pose = start;
  LoopResult r;
  const int steps = static_cast<int>(std::lround(duration_s / dt));
  for (int k = 0; k <= steps; ++k) {
    const double t = k * dt;
    const RefState ref = reference(t);
    const PoseError e = pose_error(pose, ref.pose);
    const double pos_err = std::hypot(e.ex_m, e.ey_m);
    if (pos_err >= tol_m)
      r.settle_time_s = -1.0;
    else if (r.settle_time_s < 0.0)
      r.settle_time_s = t;
    if (k == static_cast<int>(std::lround(1.0 / dt))) r.error_at_1s = pos_err;
    r.final_position_error = pos_err;
    r.final_heading_error = std::abs(e.etheta_rad);
    const Twist u = saturate(smc_control(e, {ref.pose, ref.v, ref.omega, 0.0}, smc), drive);
    pose = integrate(pose, u, dt);
  }
  return r;
}

RefState straight(double t) { return {{0.5 * t, 0.0, 0.0}, 0.5, 0.0}; }

TEST(SmcClosedLoop, StraightLineFromLateralOffsetConverges) {
  // Vehicle 0.5 m to the right of the reference (e_y = +0.5), reference at 0.5 m/s along +x.
  // Lateral dynamics on the surface: ė_y ≈ −v_r·sin(atan(k_y·v_r·e_y)) → time constant
  // 1/(k_y·v_r²) = 4 s, and ln(0.5/0.02) = 3.2 of them ≈ 13 s (measured: 13.0 s).
  SmcParams p;  // saturation law, k1 = k2 = 2, k_y = 1 (the paper)
  const LoopResult r = run_loop({0.0, -0.5, 0.0}, straight, p, 30.0, 0.02);
  EXPECT_GT(r.error_at_1s, 0.3);    // not trivially converged
  ASSERT_GE(r.settle_time_s, 0.0);  // converged and stayed converged
  EXPECT_LT(r.settle_time_s, 20.0);
  EXPECT_GT(r.settle_time_s, 5.0);  // the slow lateral mode is real
  EXPECT_LT(r.final_position_error, 1e-3);
  EXPECT_LT(r.final_heading_error, 1e-3);
}

TEST(SmcClosedLoop, LateralGainSpeedsUpConvergenceAtLowSpeed) {
  // k_y = 4 gives a time constant 1/(4·0.25) = 1 s (measured 3.8 s to 2 cm against 13.0 s).
  SmcParams paper;
  SmcParams fast;
  fast.k_y = 4.0;
  const LoopResult a = run_loop({0.0, -0.5, 0.0}, straight, paper, 30.0, 0.02);
  const LoopResult b = run_loop({0.0, -0.5, 0.0}, straight, fast, 30.0, 0.02);
  ASSERT_GE(a.settle_time_s, 0.0);
  ASSERT_GE(b.settle_time_s, 0.0);
  EXPECT_LT(b.settle_time_s, 0.5 * a.settle_time_s);
}

TEST(SmcClosedLoop, CircularReferenceConverges) {
  // Reference circles counter-clockwise about (0, 2): radius 2 m at 0.5 m/s, ω_r = 0.25 rad/s.
  const double R = 2.0, v = 0.5, w = v / R;
  auto circle = [=](double t) {
    const double th = w * t;
    return RefState{{R * std::sin(th), R * (1.0 - std::cos(th)), wrap_angle(th)}, v, w};
  };
  // Start 0.5 m off and 0.3 rad off (e = (0.40, 0.29, −0.3)); with the paper's k_y = 1 the
  // run measured 11.0 s to stay within 2 cm, k_y = 2 took 5.3 s.
  SmcParams p;
  const LoopResult r = run_loop({-0.3, -0.4, 0.3}, circle, p, 40.0, 0.02);
  EXPECT_GT(r.error_at_1s, 0.1);
  ASSERT_GE(r.settle_time_s, 0.0);
  EXPECT_LT(r.settle_time_s, 15.0);
  EXPECT_LT(r.final_position_error, 5e-3);
  EXPECT_LT(r.final_heading_error, 5e-3);
}

TEST(SmcClosedLoop, SignLawChattersWhereTheBoundaryLayerDoesNot) {
  // Same straight-line run; count sign changes of ω over the last 5 s (steady state). Measured:
  // 214 flips with sgn (|ω| up to 1.1 rad/s, e_x chattering at ±2 cm), none with sat.
  auto count_flips = [](SwitchingLaw law) {
    SmcParams p;
    p.law = law;
    const DriveParams drive;
    Pose2 pose{0.0, -0.5, 0.0};
    int flips = 0;
    double last = 0.0;
    for (int k = 0; k < 1500; ++k) {  // 30 s at 50 Hz
      const RefState ref = straight(k * 0.02);
      const Twist u = saturate(
          smc_control(pose_error(pose, ref.pose), {ref.pose, ref.v, ref.omega, 0.0}, p), drive);
      if (k >= 1250 && u.omega_radps * last < 0.0) ++flips;
      last = u.omega_radps;
      pose = integrate(pose, u, 0.02);
    }
    return flips;
  };
  EXPECT_GT(count_flips(SwitchingLaw::sign), 50);
  EXPECT_LT(count_flips(SwitchingLaw::saturation), 5);
}

}  // namespace
}  // namespace agv
