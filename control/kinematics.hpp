#pragma once
// Differential-drive kinematics: wheel mapping (eq. 1, as docs/algorithms.md reads it) and the
// unicycle model (eq. 2), integrated exactly along the arc.
#include <string>
#include <vector>

#include "control/geometry.hpp"
#include "control/param_range.hpp"

namespace agv {

/// Geometry and limits of one vehicle. Defaults: TurtleBot3 Waffle geometry (paper §5.1) and the
/// paper's operating limits (Table 4).
struct DriveParams {
  double wheel_radius_m = 0.033;       ///< r, paper §5.1
  double track_m = 0.287;              ///< b, wheel separation, paper §5.1
  double max_speed_mps = 1.0;          ///< operating speed, paper Table 4
  double min_turning_radius_m = 0.1;   ///< paper Table 4; gives max yaw rate v_max / r_min
  double max_wheel_speed_radps = 0.0;  ///< 0 = derived: v_max / r, rim <= v_max (our choice)
  /// |dv/dt| limit of the commanded speed, m/s² (speeding up and braking); 0 = none. The paper
  /// gives no accelerations; Nav2's velocity_smoother default max_accel/max_decel (2.5 m/s²).
  double max_linear_accel_mps2 = 2.5;
  /// |dω/dt| limit of the commanded yaw rate, rad/s²; 0 = none. Our choice: Nav2's
  /// velocity_smoother default for θ (3.2 rad/s²) turned VFH+ away too late in the paper
  /// scenario (a collision, docs/algorithms.md); 10 rad/s² keeps it collision-free.
  double max_angular_accel_radps2 = 10.0;

  /// Yaw-rate limit implied by the minimum turning radius: v_max / r_min (paper Table 4 note).
  double max_yaw_rate_radps() const { return max_speed_mps / min_turning_radius_m; }
  /// Wheel angular-speed limit, derived when not set.
  double wheel_speed_limit_radps() const;
  /// Empty when valid; otherwise one message per problem ("track_m must be > 0").
  std::vector<std::string> validate() const;
};

/// Every field of DriveParams with its range, in the order of a scenario file's "drive" object.
inline constexpr ParamField<DriveParams> kDriveFields[] = {
    {.name = "wheel_radius_m", .real = &DriveParams::wheel_radius_m, .range = kPositiveRange},
    {.name = "track_m", .real = &DriveParams::track_m, .range = kPositiveRange},
    {.name = "max_speed_mps", .real = &DriveParams::max_speed_mps, .range = kPositiveRange},
    {.name = "min_turning_radius_m",
     .real = &DriveParams::min_turning_radius_m,
     .range = kPositiveRange},
    {.name = "max_wheel_speed_radps",
     .real = &DriveParams::max_wheel_speed_radps,
     .range = kNonNegativeRange,
     .note = "(0 = derived)"},
    {.name = "max_linear_accel_mps2",
     .real = &DriveParams::max_linear_accel_mps2,
     .range = kNonNegativeRange,
     .note = "(0 = none)"},
    {.name = "max_angular_accel_radps2",
     .real = &DriveParams::max_angular_accel_radps2,
     .range = kNonNegativeRange,
     .note = "(0 = none)"}};

struct WheelSpeeds {
  double right_radps = 0.0;
  double left_radps = 0.0;
};

/// Eq. (1), corrected: v_R = v + ω·b/2, v_L = v − ω·b/2, wheel rate = v_wheel / r.
WheelSpeeds wheel_speeds(const Twist& body, const DriveParams& p);
/// Inverse of eq. (1).
Twist body_twist(const WheelSpeeds& w, const DriveParams& p);
/// Applies the speed, yaw-rate and wheel limits by scaling v and ω by one common factor, so the
/// commanded curvature ω/v is preserved.
Twist saturate(const Twist& cmd, const DriveParams& p);
/// The command that follows `wanted` (saturate()d) from `previous` (the command applied over the
/// last dt_s) within the acceleration limits: v and ω each move at most max_*_accel·dt_s towards
/// it (per axis, as Nav2's velocity_smoother does), then saturate() again when that moved it. The
/// one limiter of commanded motion, for simulated and real vehicles alike. A limit of 0: that
/// axis unlimited; dt_s <= 0: `wanted`.
Twist limit_acceleration(const Twist& previous, const Twist& wanted, double dt_s,
                         const DriveParams& p);
/// Eq. (2) integrated exactly over dt for constant (v, ω): an arc, or a line when ω = 0.
Pose2 integrate(const Pose2& pose, const Twist& cmd, double dt_s);

}  // namespace agv
