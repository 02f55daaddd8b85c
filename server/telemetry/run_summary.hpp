#pragma once
// A run's summary object, the same for `agv-station simulate` and for runs stored by the server.
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/simulator.hpp"

namespace agv {

/// Summary object: goal_reached, collisions, distances, formation errors, times, state hash.
nlohmann::json summary_json(const Simulator& sim, double wall_time_s);
/// 16 lower-case hex digits.
std::string hash_hex(std::uint64_t h);

}  // namespace agv
