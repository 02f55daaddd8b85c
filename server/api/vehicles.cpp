// GET /vehicles: every vehicle of the live snapshot and the runs that hold them.
#include "server/api/handlers.hpp"
#include "server/runs/run_manager.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse list_vehicles(const ApiServices& api, const RequestContext&) {
  const auto snap = api.runs.snapshot();
  // External vehicles' link state is read live from the Fleet, not from the last publish.
  Snapshot live = *snap;
  if (Fleet* f = api.runs.fleet()) live.external = f->vehicles();
  return json_response(200, {{"vehicles", snapshot_vehicles_json(live)},
                             {"runs", runs_json(*snap)},
                             {"paused", snap->paused},
                             {"run_id", snap->run_id.empty() ? json() : json(snap->run_id)},
                             {"run_status", snap->run_status},
                             {"scenario", snap->scenario},
                             {"sim_time_s", snap->sim_time_s}});
}

}  // namespace agv::api
