#pragma once
// Motion-quality measures of one vehicle's commanded motion over a run: guidance mode changes,
// turn-rate reversals and linear/angular acceleration, for judging chatter (docs/algorithms.md,
// "Motion a real platform can drive").
#include <cstdint>

#include "control/geometry.hpp"
#include "control/guidance.hpp"

namespace agv {

/// A turn-rate reversal counts when ω changes sign and the swing from the peak of the previous
/// excursion to the new value exceeds this (rad/s).
inline constexpr double kTurnReversalSwingRadps = 0.5;

/// Motion-quality figures of one vehicle, or of a fleet (combine()).
struct MotionQuality {
  int mode_changes = 0;        ///< guidance mode changes (not counting the first from idle)
  int quick_mode_changes = 0;  ///< of those, the ones one control period after the previous
  int turn_reversals = 0;      ///< sign changes of ω with a swing > kTurnReversalSwingRadps
  double peak_linear_accel_mps2 = 0.0;     ///< max |Δv|/dt between successive commands
  double peak_angular_accel_radps2 = 0.0;  ///< max |Δω|/dt between successive commands
  double angular_accel_sq_sum = 0.0;       ///< Σ (Δω/dt)², for the RMS
  std::uint64_t samples = 0;               ///< commands seen

  double rms_angular_accel_radps2() const;
  /// Counts added, peaks maximised, the RMS over the samples of both.
  void combine(const MotionQuality& other);
};

/// Accumulates MotionQuality from the command applied at every step.
class MotionQualityMeter {
 public:
  /// The command applied from time t_s for dt_s, chosen in guidance mode `mode`.
  void add(double t_s, double dt_s, GuidanceMode mode, const Twist& command);
  const MotionQuality& result() const { return q_; }

 private:
  MotionQuality q_;
  Twist last_{};  ///< the previous command (at rest before the first)
  GuidanceMode mode_ = GuidanceMode::idle;
  double last_change_s_ = -1.0;
  double dt_last_ = 0.0;
  double previous_peak_ = 0.0;  ///< signed peak ω of the previous excursion
  double peak_ = 0.0;           ///< signed peak ω of the current excursion
  bool reversal_counted_ = true;
};

}  // namespace agv
