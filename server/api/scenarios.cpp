// The scenarios the run manager knows: GET /scenarios (names, descriptions, vehicle ids, which is
// the default), GET /scenarios/{name} (the full document) and PUT /scenarios/{name} (validated
// like a scenario file; 201 when new, 200 when replaced).
#include "server/api/handlers.hpp"
#include "server/runs/run_manager.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse list_scenarios(const ApiServices& api, const RequestContext&) {
  json list = json::array();
  for (const auto& name : api.runs.scenario_names()) {
    auto s = api.runs.scenario(name);
    if (!s) continue;
    json ids = json::array();
    for (const auto& v : s->vehicles) ids.push_back(v.id);
    list.push_back({{"name", name},
                    {"description", s->description},
                    {"vehicles", ids},
                    {"default", name == api.runs.default_scenario()}});
  }
  return json_response(200, {{"scenarios", list}});
}

ApiResponse get_scenario(const ApiServices& api, const RequestContext& request) {
  const std::string& name = request.param(0);
  auto s = api.runs.scenario(name);
  if (!s) return not_found("no scenario named " + name);
  return json_response(200, scenario_to_json(*s));
}

ApiResponse put_scenario(const ApiServices& api, const RequestContext& request) {
  const std::string& name = request.param(0);
  Result<nlohmann::json> body = parse_body(request.body());
  if (!body) return respond(body.problem());
  const bool existed = api.runs.scenario(name).has_value();
  if (Status stored = api.runs.put_scenario(name, *body); !stored) return respond(stored.problem());
  ApiResponse r = json_response(existed ? 200 : 201, scenario_to_json(*api.runs.scenario(name)));
  r.headers.emplace_back("Location", std::string(kApiPrefix) + "/scenarios/" + name);
  return r;
}

}  // namespace agv::api
