#pragma once
// Scenario files (JSON) to and from agv::Scenario, with validation that reports every problem at
// its JSON Pointer (RFC 6901). The format is documented key by key in docs/scenarios.md.
// Nothing here throws: every failure becomes a ScenarioProblem.
// Implemented in scenario_read.cpp (JSON → Scenario over a base), scenario_validate.cpp (the
// semantic checks), scenario_write.cpp (Scenario → JSON) and scenario_common.cpp (the helpers and
// parameter tables they share, declared in the private scenario_detail.hpp).
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/scenario.hpp"

namespace agv {

struct ScenarioProblem {
  std::string path;     ///< JSON Pointer into the document, "" for the root
  std::string message;  ///< what is wrong, e.g. "must be a finite number > 0"
  friend bool operator==(const ScenarioProblem&, const ScenarioProblem&) = default;
};

/// `scenario` is set exactly when `problems` is empty.
struct ScenarioLoad {
  std::optional<Scenario> scenario;
  std::vector<ScenarioProblem> problems;
};

/// Parses and validates a scenario document. `base` supplies the value of every key the document
/// leaves out (objects merge key by key, arrays replace); nullptr = the built-in struct defaults.
ScenarioLoad parse_scenario(std::string_view json_text, const Scenario* base = nullptr);
/// Same, from an already parsed document.
ScenarioLoad parse_scenario_json(const nlohmann::json& doc, const Scenario* base = nullptr);
/// Reads and parses a file; a missing or unreadable file is one problem at "" naming the path.
ScenarioLoad load_scenario_file(const std::string& path);

/// Full snapshot: every field including every parameter, so that parse_scenario of the dump
/// yields the same scenario (same to_json dump).
nlohmann::json scenario_to_json(const Scenario& s);
/// The "mission" block alone, as scenario_to_json writes it.
nlohmann::json mission_to_json(const MissionSpec& m);

/// Semantic checks of a scenario however it was built (ranges, geometry, ids, mission, topology)
/// plus each parameter group's own validate(). Paths are the JSON Pointers the field has in a
/// scenario file ("/params/smc/k1", "/vehicles/2/pose").
std::vector<ScenarioProblem> validate_scenario(const Scenario& s);

/// "path: message" lines ("(root)" for the empty path), each ending in '\n'.
std::string format_problems(const std::vector<ScenarioProblem>& problems);

/// A new mission for an existing scenario (the REST API's body): same keys as the scenario's
/// "mission" block, overlaid on base.mission, and the merged scenario validated. Problem paths are
/// rooted at the scenario ("/mission/leader").
ScenarioLoad apply_mission_json(const Scenario& base, const nlohmann::json& mission);

/// RFC 6901 escaping of one reference token ("~" → "~0", "/" → "~1").
std::string json_pointer_escape(std::string_view token);

}  // namespace agv
