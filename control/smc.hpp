#pragma once
// Pose error (eq. 3-5) and the sliding-mode tracking law (eq. 6-8).
#include <string>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"
#include "control/param_range.hpp"

namespace agv {

/// Pose error in the vehicle's body frame, eq. (3)/(4); e_theta wrapped to (-pi, pi].
struct PoseError {
  double ex_m = 0.0;
  double ey_m = 0.0;
  double etheta_rad = 0.0;
};

PoseError pose_error(const Pose2& actual, const Pose2& reference);

/// Reaching-law switching function.
enum class SwitchingLaw {
  sign,        ///< sgn(s): the paper's constant-rate reaching law, eq. (7)
  saturation,  ///< sat(s/phi): boundary layer against discrete-time chattering (docs/algorithms.md)
};
inline constexpr EnumName<SwitchingLaw> kSwitchingLawNames[] = {
    {SwitchingLaw::sign, "sign"}, {SwitchingLaw::saturation, "saturation"}};

struct SmcParams {
  double k1 = 2.0;   ///< eq. (7) gain on s1, m/s; paper §5.1
  double k2 = 2.0;   ///< eq. (7) gain on s2, rad/s; paper §5.1
  double k_y = 1.0;  ///< lateral gain in arctan(k_y·v_r·e_y); 1 = paper eq. (6)
  SwitchingLaw law = SwitchingLaw::saturation;  ///< our default; sign = paper
  double phi1_m = 0.1;           ///< boundary layer width for s1 (>= k1·dt recommended)
  double phi2_rad = 0.1;         ///< boundary layer width for s2 (>= k2·dt recommended)
  double min_denominator = 0.2;  ///< guard for 1 + (∂α/∂e_y)·e_x in eq. (8), our choice

  /// Empty when valid; otherwise one message per field out of its range ("k1 must be > 0").
  std::vector<std::string> validate() const;
};

/// Every numeric field of SmcParams with its range, in the order of a scenario file's "smc"
/// object (`law` is an enumeration, spelled by the scenario format).
inline constexpr ParamField<SmcParams> kSmcFields[] = {
    {.name = "k1", .real = &SmcParams::k1, .range = kPositiveRange},
    {.name = "k2", .real = &SmcParams::k2, .range = kPositiveRange},
    {.name = "k_y", .real = &SmcParams::k_y, .range = kPositiveRange},
    // The widths are checked under either law, so that switching the law later cannot expose a
    // bad width.
    {.name = "phi1_m", .real = &SmcParams::phi1_m, .range = kPositiveRange},
    {.name = "phi2_rad", .real = &SmcParams::phi2_rad, .range = kPositiveRange},
    // At zero error the denominator is exactly 1; a guard above 1 would distort every command.
    {.name = "min_denominator",
     .real = &SmcParams::min_denominator,
     .range = {0.0, true, 1.0, false}}};

/// What the controller tracks: the reference vehicle of eq. (3)-(8).
struct TrackingReference {
  Pose2 pose{};              ///< (x_r, y_r, θ_r)
  double v_mps = 0.0;        ///< v_r
  double omega_radps = 0.0;  ///< ω_r
  double dv_mps2 = 0.0;      ///< dv_r/dt
};

/// The two sliding surfaces of eq. (6).
struct SlidingSurface {
  double s1 = 0.0;
  double s2 = 0.0;
};

SlidingSurface sliding_surface(const PoseError& e, double v_r, const SmcParams& p);

/// Eq. (8): ω first (second row), then v = e_y·ω + v_r·cos e_θ + k1·sw(s1).
Twist smc_control(const PoseError& e, const TrackingReference& ref, const SmcParams& p);

/// Switching function value for `s` with boundary width `phi` under `law` (sgn(0) = 0).
double switching(double s, double phi, SwitchingLaw law);

}  // namespace agv
