#pragma once
// A zone as JSON (control/zones.hpp's Zone): the one reader and writer, shared by a scenario
// file's "world": {"zones": [...]} and the REST body of PUT /zones/{name}. Every mistake is an
// Issue at its JSON Pointer (below the pointer the zone has in the document), the geometry's own
// checks (validate_zone) included.
//
//   {"name": "dock", "kind": "keep_out" | "slow",
//    "shape": {"type": "polygon", "vertices": [[x, y], ...]}
//           | {"type": "circle", "center": [x, y], "radius_m": r},
//    "speed_limit_mps": 0.3,              (slow zones; default 0.3)
//    "breach_action": "stop_formation" | "stop_vehicle"}   (default stop_formation)
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/zones.hpp"
#include "server/core/result.hpp"

namespace agv {

/// The zone keys a reader accepts besides the zone's own (a REST body adds "scenario").
struct ZoneJsonOptions {
  std::vector<std::string> extra_keys;
};

/// Reads and validates a zone; every problem as an issue at `pointer` + its place in `j`.
Result<Zone> zone_from_json(const nlohmann::json& j, const std::string& pointer,
                            const ZoneJsonOptions& options = {});
/// Reads "zones": an array of zones with distinct names.
Result<std::vector<Zone>> zones_from_json(const nlohmann::json& j, const std::string& pointer);

nlohmann::json zone_to_json(const Zone& z);
nlohmann::json zones_to_json(const std::vector<Zone>& zones);

}  // namespace agv
