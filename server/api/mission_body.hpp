#pragma once
// A request body that is a mission (POST /missions, PUT /missions/{id}, POST /formations/preview):
// read as JSON and resolved against its scenario in one step, so that every such handler answers
// a bad body the same way. Private to server/api/.
#include <nlohmann/json.hpp>
#include <optional>

#include "server/api/handlers.hpp"
#include "server/scenario/scenario_loader.hpp"

namespace agv::api {

/// A mission body its scenario accepts, with the scenario it resolves to.
struct MissionBody {
  nlohmann::json body;
  StationScenario scenario;
};

/// The request's body as a MissionBody, or the Problem: malformed (with the byte position) for a
/// body that is not JSON, invalid (listing the problems) for an invalid mission.
Result<MissionBody> read_mission_body(const ApiServices& api, const RequestContext& request);

}  // namespace agv::api
