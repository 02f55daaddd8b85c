#include "control/kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace agv {

double DriveParams::wheel_speed_limit_radps() const {
  if (max_wheel_speed_radps > 0.0) return max_wheel_speed_radps;
  // Derived so that the speed and yaw-rate limits, not the wheels, bind for pure translation or
  // pure rotation: (v_max + ω_max·b/2)/r would let the wheels spin far faster than v_max allows;
  // we take v_max / r, i.e. no wheel rim faster than the operating speed (our choice).
  return max_speed_mps / wheel_radius_m;
}

std::vector<std::string> DriveParams::validate() const {
  return check_params<DriveParams>(*this, kDriveFields);
}

// Eq. (1) as we read it (docs/algorithms.md): v_R = v + ω·b/2, v_L = v − ω·b/2, divided by the
// wheel radius.
WheelSpeeds wheel_speeds(const Twist& body, const DriveParams& p) {
  const double half = 0.5 * p.track_m;
  return {(body.v_mps + body.omega_radps * half) / p.wheel_radius_m,
          (body.v_mps - body.omega_radps * half) / p.wheel_radius_m};
}

Twist body_twist(const WheelSpeeds& w, const DriveParams& p) {
  const double vr = w.right_radps * p.wheel_radius_m;
  const double vl = w.left_radps * p.wheel_radius_m;
  return {0.5 * (vr + vl), (vr - vl) / p.track_m};
}

Twist saturate(const Twist& cmd, const DriveParams& p) {
  if (!std::isfinite(cmd.v_mps) || !std::isfinite(cmd.omega_radps)) return {};
  // One common scale factor keeps ω/v, the commanded curvature.
  double scale = 1.0;
  const double av = std::abs(cmd.v_mps), aw = std::abs(cmd.omega_radps);
  if (av > p.max_speed_mps) scale = std::min(scale, p.max_speed_mps / av);
  const double w_max = p.max_yaw_rate_radps();
  if (aw > w_max) scale = std::min(scale, w_max / aw);
  const WheelSpeeds w = wheel_speeds(cmd, p);
  const double wheel = std::max(std::abs(w.right_radps), std::abs(w.left_radps));
  const double wheel_max = p.wheel_speed_limit_radps();
  if (wheel > wheel_max) scale = std::min(scale, wheel_max / wheel);
  return {cmd.v_mps * scale, cmd.omega_radps * scale};
}

namespace {
/// `to`, but at most `max_step` away from `from` (max_step <= 0: unlimited).
double step_towards(double from, double to, double max_step) {
  return max_step > 0.0 ? std::clamp(to, from - max_step, from + max_step) : to;
}
}  // namespace

Twist limit_acceleration(const Twist& previous, const Twist& wanted, double dt_s,
                         const DriveParams& p) {
  if (!(dt_s > 0.0)) return wanted;
  const Twist limited{
      step_towards(previous.v_mps, wanted.v_mps, p.max_linear_accel_mps2 * dt_s),
      step_towards(previous.omega_radps, wanted.omega_radps, p.max_angular_accel_radps2 * dt_s)};
  if (limited == wanted) return wanted;  // within the limits: bit for bit the command
  // Per axis, the result may leave the wheel limit where the previous command was at it.
  return saturate(limited, p);
}

// Eq. (2) integrated exactly for constant (v, ω) over dt: the vehicle moves on an arc of radius
// v/ω. For small |ω·dt| the series form avoids the 0/0 of sin(ω dt)/ω.
Pose2 integrate(const Pose2& pose, const Twist& cmd, double dt_s) {
  const double v = cmd.v_mps, w = cmd.omega_radps;
  const double dth = w * dt_s;
  double fx, fy;  // displacement in the frame of the initial heading, divided by v·dt
  if (std::abs(dth) < 1e-6) {
    fx = 1.0 - dth * dth / 6.0;
    fy = 0.5 * dth;
  } else {
    // 1 − cos x written as 2·sin²(x/2): the direct difference cancels catastrophically for small
    // x (at x = 1e-6 it kept only ~4 significant digits).
    const double h = std::sin(0.5 * dth);
    fx = std::sin(dth) / dth;
    fy = 2.0 * h * h / dth;
  }
  const double d = v * dt_s;
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  return {pose.x + d * (c * fx - s * fy), pose.y + d * (s * fx + c * fy),
          wrap_angle(pose.theta + dth)};
}

}  // namespace agv
