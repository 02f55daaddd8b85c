// POST /formations/preview: the follower slots a mission body would run with, computed by the
// simulator's own functions (sim/scenario.hpp: mission_shape_slots, mission_follower_slots), so
// that a client draws the formation without a copy of the formation geometry. It changes
// nothing, so it needs no token. The mission is validated before the slots are computed, and
// validation rejects everything sim/ refuses to lay out (unknown vehicles, a custom shape without
// one offset per follower), so an exception from sim/ here is a programming error.
#include "server/api/handlers.hpp"
#include "server/api/mission_body.hpp"
#include "server/api/views.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse preview_formation(const ApiServices& api, const RequestContext& request) {
  const Result<MissionBody> mission = read_mission_body(api, request);
  if (!mission) return respond(mission.problem());
  const Scenario& scenario = mission->scenario;
  const MissionSpec& m = scenario.mission;
  const std::vector<Vec2> slots = mission_follower_slots(scenario);
  return json_response(200, {{"scenario", scenario.name},
                             {"leader", m.leader},
                             {"followers", m.followers},
                             {"slots", points_json(slots)},
                             {"shape_slots", points_json(mission_shape_slots(m))}});
}

}  // namespace agv::api
