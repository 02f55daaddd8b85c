// Operator zones over REST: GET /zones (all, or ?scenario=), GET /zones/{name}, PUT /zones/{name}
// (validated by server/scenario/zone_json.hpp; 201 when new, 200 when replaced) and DELETE
// /zones/{name}. A zone belongs to one scenario, which must exist; runs dispatched from that
// scenario afterwards drive with it (docs/zones.md). A bad body changes nothing.
#include "server/api/handlers.hpp"
#include "server/runs/run_manager.hpp"
#include "server/scenario/zone_json.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

using json = nlohmann::json;

namespace {

json zone_view(const ZoneRecord& z) {
  json out = z.definition.is_object() ? z.definition : json::object();
  out["name"] = z.name;
  out["scenario"] = z.scenario;
  out["updated_at_ms"] = z.updated_at_ms;
  return out;
}

/// The PUT body as a zone named `name` of an existing scenario: the zone's JSON with "scenario";
/// "name", when given, must be the path's.
Result<std::pair<Zone, std::string>> read_zone_body(const ApiServices& api,
                                                    const RequestContext& request) {
  Result<json> body = parse_body(request.body());
  if (!body) return std::move(body).take_problem();
  if (!body->is_object())
    return Problem::of(Problem::Kind::invalid, "", {{"", "must be an object (a zone)"}});
  const std::string& name = request.param(0);
  std::vector<Issue> issues;
  if (const auto it = body->find("name"); it != body->end() && *it != json(name))
    issues.push_back({"/name", "must be the zone's name in the path (" + name + ") or left out"});
  (*body)["name"] = name;
  std::string scenario;
  if (const auto it = body->find("scenario"); it == body->end() || !it->is_string())
    issues.push_back({"/scenario", "is required: the name of the scenario the zone belongs to"});
  else if (scenario = it->get<std::string>(); !api.runs.scenario(scenario))
    issues.push_back({"/scenario", "unknown scenario \"" + scenario + "\""});
  Result<Zone> zone = zone_from_json(*body, "", ZoneJsonOptions{{"scenario"}});
  if (!zone)
    for (const Issue& i : zone.problem().issues) issues.push_back(i);
  if (!issues.empty()) return Problem::of(Problem::Kind::invalid, "", std::move(issues));
  return std::pair{std::move(*zone), scenario};
}

}  // namespace

ApiResponse list_zones(const ApiServices& api, const RequestContext& request) {
  const std::optional<std::string> scenario = request.query_value("scenario");
  json list = json::array();
  for (const ZoneRecord& z : scenario ? api.store.list_zones(*scenario) : api.store.list_zones())
    list.push_back(zone_view(z));
  return json_response(200, {{"zones", list}});
}

ApiResponse get_zone(const ApiServices& api, const RequestContext& request) {
  const std::optional<ZoneRecord> z = api.store.get_zone(request.param(0));
  if (!z) return not_found("no zone named " + request.param(0));
  return json_response(200, zone_view(*z));
}

ApiResponse put_zone(const ApiServices& api, const RequestContext& request) {
  const std::string& name = request.param(0);
  const Result<std::pair<Zone, std::string>> zone = read_zone_body(api, request);
  if (!zone) return respond(zone.problem());
  const bool existed = api.store.get_zone(name).has_value();
  if (!api.store.put_zone(name, zone->second, zone_to_json(zone->first)))
    return internal_error("could not store the zone");
  ApiResponse r = json_response(existed ? 200 : 201, zone_view(*api.store.get_zone(name)));
  r.headers.emplace_back("Location", std::string(kApiPrefix) + "/zones/" + name);
  return r;
}

ApiResponse delete_zone(const ApiServices& api, const RequestContext& request) {
  const std::string& name = request.param(0);
  if (!api.store.get_zone(name)) return not_found("no zone named " + name);
  if (!api.store.delete_zone(name)) return internal_error("could not delete the zone");
  return empty_response(204);
}

}  // namespace agv::api
