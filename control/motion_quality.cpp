#include "control/motion_quality.hpp"

#include <algorithm>
#include <cmath>

namespace agv {

double MotionQuality::rms_angular_accel_radps2() const {
  return samples > 0 ? std::sqrt(angular_accel_sq_sum / static_cast<double>(samples)) : 0.0;
}

void MotionQuality::combine(const MotionQuality& o) {
  mode_changes += o.mode_changes;
  quick_mode_changes += o.quick_mode_changes;
  turn_reversals += o.turn_reversals;
  peak_linear_accel_mps2 = std::max(peak_linear_accel_mps2, o.peak_linear_accel_mps2);
  peak_angular_accel_radps2 = std::max(peak_angular_accel_radps2, o.peak_angular_accel_radps2);
  angular_accel_sq_sum += o.angular_accel_sq_sum;
  samples += o.samples;
}

void MotionQualityMeter::add(double t_s, double dt_s, GuidanceMode mode, const Twist& command) {
  // Mode changes, as the simulator's mode_change events count them (not the first from idle).
  if (mode != mode_ && mode_ != GuidanceMode::idle) {
    ++q_.mode_changes;
    // "One control period after the previous": the previous change was the step before.
    if (last_change_s_ >= 0.0 && t_s - last_change_s_ <= 1.5 * dt_last_) ++q_.quick_mode_changes;
    last_change_s_ = t_s;
  }
  mode_ = mode;
  dt_last_ = dt_s;
  if (dt_s > 0.0) {
    const double a = std::abs(command.v_mps - last_.v_mps) / dt_s;
    const double alpha = std::abs(command.omega_radps - last_.omega_radps) / dt_s;
    q_.peak_linear_accel_mps2 = std::max(q_.peak_linear_accel_mps2, a);
    q_.peak_angular_accel_radps2 = std::max(q_.peak_angular_accel_radps2, alpha);
    q_.angular_accel_sq_sum += alpha * alpha;
    ++q_.samples;
  }
  last_ = command;
  // Turn-rate reversals: ω runs in excursions of one sign; a new excursion counts once its swing
  // from the previous excursion's peak exceeds the threshold. ω = 0 belongs to no excursion.
  const double w = command.omega_radps;
  if (w == 0.0) return;
  if ((w > 0.0) != (peak_ > 0.0) || peak_ == 0.0) {
    previous_peak_ = peak_;
    peak_ = w;
    reversal_counted_ = previous_peak_ == 0.0;  // the first excursion is no reversal
  } else if (std::abs(w) > std::abs(peak_)) {
    peak_ = w;
  }
  if (!reversal_counted_ && std::abs(peak_ - previous_peak_) > kTurnReversalSwingRadps) {
    ++q_.turn_reversals;
    reversal_counted_ = true;
  }
}

}  // namespace agv
