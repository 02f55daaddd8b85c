#pragma once
// A run's summary object, the same for `agv-station simulate` and for runs stored by the server.
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/simulator.hpp"

namespace agv {

/// Summary object: goal_reached, collisions, distances, formation errors (out_of_formation: one
/// {vehicle, error_m} per follower out of formation at the end), motion quality, times, state
/// hash.
nlohmann::json summary_json(const Simulator& sim, double wall_time_s);
/// The summary's "motion" object: {"total": {...}, "vehicles": {id: {...}}}, each with
/// mode_changes, quick_mode_changes, turn_rate_reversals, peak_linear_accel_mps2,
/// peak_angular_accel_radps2, rms_angular_accel_radps2.
nlohmann::json motion_summary_json(const Simulator& sim);
/// Why the run failed to restore its formation: "formation not restored within the settle time
/// (15 s): agv3 13.2 m from its slot, ..." naming every follower out of formation at the end
/// (RunMetrics::out_of_formation); nullopt when none was.
std::optional<std::string> formation_failure(const Simulator& sim);
/// 16 lower-case hex digits.
std::string hash_hex(std::uint64_t h);

}  // namespace agv
