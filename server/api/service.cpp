// The service's own routes: GET /health (version, session, active runs, database state),
// GET /openapi.json (the embedded document) and GET /stream (the WebSocket endpoint, which the
// HTTP server upgrades before the router sees it: reaching the router means no Upgrade header).
#include "server/api/handlers.hpp"
#include "server/api/views.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

ApiResponse get_health(const ApiServices& api, const RequestContext&) {
  const auto snap = api.runs.snapshot();
  const ConnectionSettings cs = api.store.connection_settings();
  nlohmann::json health = {{"status", "ok"},
                           {"version", AGV_VERSION},
                           {"session_id", api.options.session_id},
                           {"active_run", opt_json(api.runs.active_run())},
                           {"active_runs", api.runs.active_runs()},
                           {"speed", api.runs.speed()},
                           {"sim_time_s", snap->sim_time_s},
                           {"database",
                            {{"schema_version", api.store.schema_version()},
                             {"journal_mode", cs.journal_mode},
                             {"errors", api.store.error_count()}}},
                           {"samples_dropped", api.runs.samples_dropped()}};
  api.health.fill(health);
  return json_response(200, health);
}

ApiResponse get_openapi(const ApiServices&, const RequestContext&) {
  ApiResponse r;
  r.headers.emplace_back("Content-Type", kJsonType);
  r.body = std::string(openapi_document());
  return r;
}

ApiResponse get_stream(const ApiServices&, const RequestContext&) {
  ApiResponse r = problem_response(
      426, "Upgrade Required", "this is the WebSocket endpoint; connect with Upgrade: websocket");
  r.headers.emplace_back("Upgrade", "websocket");
  return r;
}

}  // namespace agv::api
