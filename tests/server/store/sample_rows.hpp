#pragma once
// A SampleRow with every recorded quantity set, for the run store's tests and its benchmark:
// a round trip of it proves that no column is lost. Test-only.
#include <string>

#include "server/telemetry/sample.hpp"

namespace agv::test {

/// A sample of `vehicle` in run `run_id` at `t_s`: every quantity set, each to its own value, the
/// position moving with the time (x = 2·t, y = −t).
inline SampleRow full_sample(const std::string& run_id, const std::string& vehicle, double t_s) {
  return SampleRow{.run_id = run_id,
                   .t_s = t_s,
                   .vehicle_id = vehicle,
                   .x_m = t_s * 2.0,
                   .y_m = -t_s,
                   .theta_rad = 0.25,
                   .v_mps = 0.5,
                   .omega_radps = -0.125,
                   .wheel_right_radps = 3.0,
                   .wheel_left_radps = 2.5,
                   .vfh_target_rad = 1.0,
                   .vfh_steering_rad = 0.75,
                   .repulsion_x = 0.1,
                   .repulsion_y = 0.2,
                   .repulsion_magnitude = 0.3,
                   .formation_error_m = 0.04,
                   .slot_x_m = 1.5,
                   .slot_y_m = -1.5,
                   .nearest_obstacle_m = 2.25,
                   .mode = "track"};
}

}  // namespace agv::test
