// POST /stop: stop-all. Every vehicle of every active run is stopped at once and the runs are
// paused (each with a stop_all alarm that blocks its resumption until acknowledged); the token's
// name is recorded with the operator_action event of each run.
#include "server/api/handlers.hpp"
#include "server/runs/run_manager.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse stop_all(const ApiServices& api, const RequestContext& request) {
  const StopAllResult r = api.runs.stop_all(request.principal.name);
  return json_response(202, {{"runs", r.runs},
                             {"external_vehicles", r.external_vehicles},
                             {"alarm_ids", r.alarm_ids},
                             {"stop_ms", r.stop_ms}});
}

}  // namespace agv::api
