// The route table (every (method, path) of the API with who may call it and its handler) and
// Api::handle, which decodes a request, matches it against the table and calls the handler.
#include "server/api/api.hpp"

#include <algorithm>

#include "server/api/handlers.hpp"
#include "server/api/route_preview.hpp"
#include "server/api/router.hpp"
#include "server/api/site_maps.hpp"
#include "server/store/run_store.hpp"

namespace agv {

namespace {

using api::Auth;
using api::BodySize;

// A route that changes state needs the bearer token; one that only reads or computes does not:
// every GET, and POST /formations/preview and /routes/preview (POSTs only because their input
// is a mission body).
const api::Router& router() {
  static const api::Router r({
      {"GET", "/health", Auth::none, api::get_health},
      {"GET", "/vehicles", Auth::none, api::list_vehicles},
      {"GET", "/scenarios", Auth::none, api::list_scenarios},
      {"GET", "/scenarios/{name}", Auth::none, api::get_scenario},
      {"PUT", "/scenarios/{name}", Auth::bearer, api::put_scenario},
      {"GET", "/missions", Auth::none, api::list_missions},
      {"POST", "/missions", Auth::bearer, api::create_mission},
      {"GET", "/missions/{id}", Auth::none, api::get_mission},
      {"PUT", "/missions/{id}", Auth::bearer, api::replace_mission},
      {"DELETE", "/missions/{id}", Auth::bearer, api::delete_mission},
      {"GET", "/runs", Auth::none, api::list_runs},
      {"POST", "/runs", Auth::bearer, api::create_run},
      {"GET", "/runs/{id}", Auth::none, api::get_run},
      {"DELETE", "/runs/{id}", Auth::bearer, api::delete_run},
      {"POST", "/runs/{id}/cancellation", Auth::bearer, api::cancel_run},
      {"POST", "/runs/{id}/resumption", Auth::bearer, api::resume_run},
      {"GET", "/runs/{id}/telemetry", Auth::none, api::get_telemetry},
      {"GET", "/runs/{id}/events", Auth::none, api::list_events},
      {"GET", "/runs/{id}/export.mcap", Auth::none, api::get_run_mcap},
      {"POST", "/formations/preview", Auth::none, api::preview_formation},
      {"POST", "/routes/preview", Auth::none, api::preview_route},
      // Before /maps/occupancy: of two matching routes the later wins, so "occupancy" stays the
      // grid (PUT refuses it as a map name).
      {"GET", "/maps", Auth::none, api::list_maps},
      {"GET", "/maps/{name}", Auth::none, api::get_map},
      {"PUT", "/maps/{name}", Auth::bearer, api::put_map, BodySize::upload},
      {"GET", "/maps/{name}/image.pgm", Auth::none, api::get_map_image},
      {"GET", "/maps/occupancy", Auth::none, api::get_occupancy},
      {"GET", "/openapi.json", Auth::none, api::get_openapi},
      {"GET", "/stream", Auth::none, api::get_stream},
      {"GET", "/diagnostics/udp", Auth::none, api::get_udp_diagnostics},
      {"GET", "/alarms", Auth::none, api::list_alarms},
      {"GET", "/alarms/{id}", Auth::none, api::get_alarm},
      {"POST", "/alarms/{id}/acknowledgement", Auth::bearer, api::acknowledge_alarm},
      {"POST", "/stop", Auth::bearer, api::stop_all},
      {"GET", "/zones", Auth::none, api::list_zones},
      {"GET", "/zones/{name}", Auth::none, api::get_zone},
      {"PUT", "/zones/{name}", Auth::bearer, api::put_zone},
      {"DELETE", "/zones/{name}", Auth::bearer, api::delete_zone},
  });
  return r;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> api_routes() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const api::Route& r : router().routes()) out.emplace_back(r.method, r.path);
  return out;
}

Api::Api(RunManager& runs, RunStore& store, ApiOptions options)
    : options_(std::move(options)), services_(new api::ApiServices{runs, store, options_, {}, {}}) {
  // Scenarios (REST and files alike) then find the maps stored in this database.
  install_stored_map_lookup(store);
}

Api::~Api() { clear_stored_map_lookup(); }

std::uint64_t Api::run_cache_hits() const { return services_->finished_runs.hits(); }

void Api::add_health_section(std::string name, std::function<nlohmann::json()> section) {
  services_->health.add(std::move(name), std::move(section));
}

// Decode the target (404 outside the API, 400 on a bad escape), match it (404 no such path, 405
// with Allow), check the body limit (413) and the token (401), then the route's handler. An
// exception anywhere is 500 naming it.
ApiResponse Api::handle(const ApiRequest& request) const {
  try {
    Result<api::DecodedTarget> target = api::decode_target(request.target);
    if (!target) return api::respond(target.problem());
    api::RouteMatch m = router().match(request.method, target->segments);
    if (m.allow.empty()) return api::not_found("no such resource: " + target->path);
    if (m.route == nullptr) return api::method_not_allowed(request.method, m.allow);
    const std::size_t limit = limit_of(*m.route);
    if (request.body.size() > limit) return api::content_too_large(limit);
    if (m.route->auth == Auth::bearer)
      if (auto refusal = api::refuse_unauthorized(request, options_.token)) return *refusal;
    const api::RequestContext context{request, std::move(m.params), std::move(target->query)};
    return m.route->handler(*services_, context);
  } catch (const std::exception& e) {
    return api::internal_error(e.what());
  }
}

std::size_t Api::limit_of(const api::Route& route) const {
  return route.body == api::BodySize::upload ? options_.upload_body_limit : options_.body_limit;
}

std::size_t Api::body_limit(std::string_view method, std::string_view target) const {
  Result<api::DecodedTarget> decoded = api::decode_target(target);
  if (!decoded) return options_.body_limit;
  const api::RouteMatch m = router().match(method, decoded->segments);
  return m.route == nullptr ? options_.body_limit : limit_of(*m.route);
}

std::size_t Api::largest_body_limit() const {
  return std::max(options_.body_limit, options_.upload_body_limit);
}

}  // namespace agv
