#pragma once
// Scenario files (JSON) to and from agv::StationScenario (the simulator's Scenario and the links),
// with validation that reports every problem at its JSON Pointer (RFC 6901). The format is
// documented key by key in docs/scenarios.md. Nothing here throws: every failure is a Problem
// (server/core/result.hpp) whose issues are the problems found, each at the pointer the value has
// in a scenario file, in document order. Implemented in scenario_read.cpp (JSON → StationScenario
// over a base), scenario_validate.cpp (the semantic checks), scenario_write.cpp (StationScenario →
// JSON) and scenario_common.cpp (the helpers and parameter tables they share, declared in the
// private scenario_detail.hpp).
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/core/result.hpp"
#include "server/scenario/station_scenario.hpp"

namespace agv {

/// Parses and validates a scenario document. `base` supplies the value of every key the document
/// leaves out (objects merge key by key, arrays replace); nullptr = the built-in struct defaults.
/// Failure kinds: bad_request (not JSON: one issue at ""), invalid (one issue per problem),
/// internal (a fault of the loader).
Result<StationScenario> parse_scenario(std::string_view json_text,
                                       const StationScenario* base = nullptr);
/// Same, from an already parsed document.
Result<StationScenario> parse_scenario_json(const nlohmann::json& doc,
                                            const StationScenario* base = nullptr);
/// Reads and parses a file; a missing or unreadable file is a not_found or unavailable problem
/// with one issue at "" naming the path.
Result<StationScenario> load_scenario_file(const std::string& path);

/// Full snapshot: every field including every parameter, so that parse_scenario of the dump
/// yields the same scenario (same to_json dump).
nlohmann::json scenario_to_json(const StationScenario& s);
/// The "mission" block alone, as scenario_to_json writes it.
nlohmann::json mission_to_json(const MissionSpec& m);

/// Semantic checks of a scenario however it was built (ranges, geometry, ids, mission, topology,
/// every parameter group's ranges). Failure: an invalid problem whose issues' pointers are the
/// ones the fields have in a scenario file ("/params/smc/k1", "/vehicles/2/pose").
Status validate_scenario(const StationScenario& s);

/// The issues of a failed call; empty when it succeeded.
template <class T>
std::vector<Issue> issues_of(const Result<T>& r) {
  return r.ok() ? std::vector<Issue>{} : r.problem().issues;
}

/// "pointer: detail" lines ("(root)" for the empty pointer), each ending in '\n'.
std::string format_problems(const std::vector<Issue>& issues);

/// A new mission for an existing scenario (the REST API's body): same keys as the scenario's
/// "mission" block, overlaid on base.mission, and the merged scenario validated. Issue pointers
/// are rooted at the scenario ("/mission/leader").
Result<StationScenario> apply_mission_json(const StationScenario& base,
                                           const nlohmann::json& mission);

/// The invalid problem of a scenario with these issues (detail: how many).
Problem invalid_scenario(std::vector<Issue> issues);

/// RFC 6901 escaping of one reference token ("~" → "~0", "/" → "~1").
std::string json_pointer_escape(std::string_view token);

}  // namespace agv
