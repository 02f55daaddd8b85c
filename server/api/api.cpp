// The route table (every (method, path) of the API with the role it needs and its handler),
// Api::authenticate, and Api::handle, which decodes a request, matches it against the table,
// checks the token's role and calls the handler.
#include "server/api/api.hpp"

#include <algorithm>

#include "server/api/handlers.hpp"
#include "server/api/route_preview.hpp"
#include "server/api/router.hpp"
#include "server/api/site_maps.hpp"
#include "server/store/run_store.hpp"
#include "server/store/token_store.hpp"

namespace agv {

namespace {

constexpr Role kViewer = Role::viewer;
constexpr Role kOperator = Role::operator_;
constexpr Role kAdmin = Role::admin;
using api::BodySize;

// The one place that says who may call what (docs/server.md "Roles and tokens"). viewer (anyone,
// no token): every GET, and POST /formations/preview and /routes/preview (POSTs only because
// their input is a mission body; they change nothing). operator: what drives the vehicles
// (dispatch, cancel, resume, stop-all, acknowledge) and the saved missions it dispatches. admin:
// what the station runs on (scenarios, site maps, zones) and deleting a run's record.
const api::Router& router() {
  static const api::Router r({
      {"GET", "/health", kViewer, api::get_health},
      {"GET", "/whoami", kViewer, api::get_whoami},
      {"GET", "/vehicles", kViewer, api::list_vehicles},
      {"GET", "/scenarios", kViewer, api::list_scenarios},
      {"GET", "/scenarios/{name}", kViewer, api::get_scenario},
      {"PUT", "/scenarios/{name}", kAdmin, api::put_scenario},
      {"GET", "/missions", kViewer, api::list_missions},
      {"POST", "/missions", kOperator, api::create_mission},
      {"GET", "/missions/{id}", kViewer, api::get_mission},
      {"PUT", "/missions/{id}", kOperator, api::replace_mission},
      {"DELETE", "/missions/{id}", kOperator, api::delete_mission},
      {"GET", "/runs", kViewer, api::list_runs},
      {"POST", "/runs", kOperator, api::create_run},
      {"GET", "/runs/{id}", kViewer, api::get_run},
      {"DELETE", "/runs/{id}", kAdmin, api::delete_run},
      {"POST", "/runs/{id}/cancellation", kOperator, api::cancel_run},
      {"POST", "/runs/{id}/resumption", kOperator, api::resume_run},
      {"GET", "/runs/{id}/telemetry", kViewer, api::get_telemetry},
      {"GET", "/runs/{id}/events", kViewer, api::list_events},
      {"GET", "/runs/{id}/export.mcap", kViewer, api::get_run_mcap},
      {"POST", "/formations/preview", kViewer, api::preview_formation},
      {"POST", "/routes/preview", kViewer, api::preview_route},
      // Before /maps/occupancy: of two matching routes the later wins, so "occupancy" stays the
      // grid (PUT refuses it as a map name).
      {"GET", "/maps", kViewer, api::list_maps},
      {"GET", "/maps/{name}", kViewer, api::get_map},
      {"PUT", "/maps/{name}", kAdmin, api::put_map, BodySize::upload},
      {"GET", "/maps/{name}/image.pgm", kViewer, api::get_map_image},
      {"GET", "/maps/occupancy", kViewer, api::get_occupancy},
      {"GET", "/openapi.json", kViewer, api::get_openapi},
      // The stream's subscriptions are a viewer's; its commands need kStreamCommandRole.
      {"GET", "/stream", kViewer, api::get_stream},
      {"GET", "/diagnostics/udp", kViewer, api::get_udp_diagnostics},
      {"GET", "/alarms", kViewer, api::list_alarms},
      {"GET", "/alarms/{id}", kViewer, api::get_alarm},
      {"POST", "/alarms/{id}/acknowledgement", kOperator, api::acknowledge_alarm},
      {"POST", "/stop", kOperator, api::stop_all},
      {"GET", "/zones", kViewer, api::list_zones},
      {"GET", "/zones/{name}", kViewer, api::get_zone},
      {"PUT", "/zones/{name}", kAdmin, api::put_zone},
      {"DELETE", "/zones/{name}", kAdmin, api::delete_zone},
  });
  return r;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> api_routes() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const api::Route& r : router().routes()) out.emplace_back(r.method, r.path);
  return out;
}

std::vector<ApiRouteRole> api_route_roles() {
  std::vector<ApiRouteRole> out;
  for (const api::Route& r : router().routes())
    out.push_back({std::string(r.method), std::string(r.path), r.role});
  return out;
}

Api::Api(RunManager& runs, RunStore& store, ApiOptions options)
    : options_(std::move(options)),
      services_(new api::ApiServices{runs, store, options_, {}, {}, {}, {}}) {
  // Scenarios (REST and files alike) then find the maps stored in this database.
  install_stored_map_lookup(store);
  services_->open_tokens();
}

Result<std::optional<Principal>> Api::authenticate(std::string_view token) const {
  return api::authenticate(*services_, token);
}

Api::~Api() { clear_stored_map_lookup(); }

std::uint64_t Api::run_cache_hits() const { return services_->finished_runs.hits(); }

void Api::add_health_section(std::string name, std::function<nlohmann::json()> section) {
  services_->health.add(std::move(name), std::move(section));
}

namespace {

// Who the request acts as on a route that needs `route.role` (anonymous on a viewer route),
// or the refusal: 401 without a valid token, 403 with a token whose role is too low, 503 when the
// token store failed.
Result<Principal> authorize(const api::ApiServices& services, const ApiRequest& request,
                            const api::Route& route, ApiResponse& refusal) {
  if (route.role == Role::viewer) return Principal{};
  const std::optional<std::string> token = api::bearer_token(request);
  Result<std::optional<Principal>> who =
      token ? api::authenticate(services, *token) : std::optional<Principal>();
  if (!who) {
    refusal = api::respond(who.problem());
  } else if (!*who) {
    refusal = api::unauthorized(!token, route.role);
  } else if (!allows((*who)->role, route.role)) {
    refusal = api::forbidden(**who, route.role,
                             std::string(route.method) + " " + std::string(route.path));
  } else {
    return **who;
  }
  return Problem{};
}

}  // namespace

// Decode the target (404 outside the API, 400 on a bad escape), match it (404 no such path, 405
// with Allow), check the body limit (413) and the token's role (401, 403), then the route's
// handler. An exception anywhere is 500 naming it.
ApiResponse Api::handle(const ApiRequest& request) const {
  try {
    Result<api::DecodedTarget> target = api::decode_target(request.target);
    if (!target) return api::respond(target.problem());
    api::RouteMatch m = router().match(request.method, target->segments);
    if (m.allow.empty()) return api::not_found("no such resource: " + target->path);
    if (m.route == nullptr) return api::method_not_allowed(request.method, m.allow);
    const std::size_t limit = limit_of(*m.route);
    if (request.body.size() > limit) return api::content_too_large(limit);
    ApiResponse refusal;
    Result<Principal> who = authorize(*services_, request, *m.route, refusal);
    if (!who) return refusal;
    const api::RequestContext context{request, std::move(m.params), std::move(target->query),
                                      std::move(*who)};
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
