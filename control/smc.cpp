#include "control/smc.hpp"

#include <algorithm>
#include <cmath>

namespace agv {

std::vector<std::string> SmcParams::validate() const {
  return check_params<SmcParams>(*this, kSmcFields);
}

// Eq. (3)/(4): the world-frame difference reference − actual, rotated into the vehicle's frame.
PoseError pose_error(const Pose2& actual, const Pose2& reference) {
  const double dx = reference.x - actual.x, dy = reference.y - actual.y;
  const double c = std::cos(actual.theta), s = std::sin(actual.theta);
  return {c * dx + s * dy, -s * dx + c * dy, wrap_angle(reference.theta - actual.theta)};
}

// Eq. (6), with the lateral gain k_y (k_y = 1 is the paper).
SlidingSurface sliding_surface(const PoseError& e, double v_r, const SmcParams& p) {
  return {e.ex_m, e.etheta_rad + std::atan(p.k_y * v_r * e.ey_m)};
}

double switching(double s, double phi, SwitchingLaw law) {
  if (std::isnan(s)) return s;
  // A boundary layer of zero width is the sign law.
  if (law == SwitchingLaw::saturation && phi > 0.0) return std::clamp(s / phi, -1.0, 1.0);
  return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
}

// Eq. (8). ω from the second row (ṡ2 = −k2·sw(s2) solved for ω), then v from the first row
// (ṡ1 = −k1·sw(s1)), which needs ω.
Twist smc_control(const PoseError& e, const TrackingReference& ref, const SmcParams& p) {
  const double v_r = ref.v_mps;
  const SlidingSurface s = sliding_surface(e, v_r, p);
  const double kve = p.k_y * v_r * e.ey_m;
  const double q = 1.0 + kve * kve;
  const double da_dvr = p.k_y * e.ey_m / q;  // ∂α/∂v_r, α = atan(k_y·v_r·e_y)
  const double da_dey = p.k_y * v_r / q;     // ∂α/∂e_y

  const double num = ref.omega_radps + da_dvr * ref.dv_mps2 +
                     da_dey * (v_r * std::sin(e.etheta_rad)) +
                     p.k2 * switching(s.s2, p.phi2_rad, p.law);
  double den = 1.0 + da_dey * e.ex_m;
  // The denominator vanishes at e_x = −1/(∂α/∂e_y) (reference far behind): keep its sign, bound
  // its size, so ω stays finite and turns the same way.
  if (std::abs(den) < p.min_denominator) den = den < 0.0 ? -p.min_denominator : p.min_denominator;
  const double omega = num / den;
  const double v =
      e.ey_m * omega + v_r * std::cos(e.etheta_rad) + p.k1 * switching(s.s1, p.phi1_m, p.law);
  return {v, omega};
}

}  // namespace agv
