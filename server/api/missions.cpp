// Saved missions (a mission body: scenario, leader, followers, formation, waypoints, ...):
// list, create, read, replace and delete. A mission is validated against its scenario when it is
// created or replaced, so a saved mission can always be dispatched.
#include "server/api/handlers.hpp"
#include "server/api/mission_body.hpp"
#include "server/api/views.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

using json = nlohmann::json;

Result<MissionBody> read_mission_body(const ApiServices& api, const RequestContext& request) {
  Result<json> body = parse_body(request.body());
  if (!body) return std::move(body).take_problem();
  Result<StationScenario> l = api.runs.resolve_mission(*body, "");
  if (!l) return std::move(l).take_problem();
  return MissionBody{std::move(*body), std::move(l).value()};
}

ApiResponse list_missions(const ApiServices& api, const RequestContext&) {
  json list = json::array();
  for (const auto& rec : api.store.list_missions()) list.push_back(mission_json(rec));
  return json_response(200, {{"missions", list}});
}

ApiResponse create_mission(const ApiServices& api, const RequestContext& request) {
  const Result<MissionBody> mission = read_mission_body(api, request);
  if (!mission) return respond(mission.problem());
  const std::string name = mission->body.value("name", std::string("mission"));
  auto rec = api.store.create_mission(name, mission->body);
  if (!rec) return internal_error("could not store the mission");
  ApiResponse r = json_response(201, mission_json(*rec));
  r.headers.emplace_back("Location", std::string(kApiPrefix) + "/missions/" + rec->id);
  return r;
}

ApiResponse get_mission(const ApiServices& api, const RequestContext& request) {
  auto rec = api.store.get_mission(request.param(0));
  if (!rec) return not_found("no mission " + request.param(0));
  return json_response(200, mission_json(*rec));
}

ApiResponse replace_mission(const ApiServices& api, const RequestContext& request) {
  const std::string& id = request.param(0);
  auto rec = api.store.get_mission(id);
  if (!rec) return not_found("no mission " + id);
  const Result<MissionBody> mission = read_mission_body(api, request);
  if (!mission) return respond(mission.problem());
  const std::string name = mission->body.value("name", rec->name);
  if (!api.store.update_mission(id, name, mission->body))
    return internal_error("could not update the mission");
  return json_response(200, mission_json(*api.store.get_mission(id)));
}

ApiResponse delete_mission(const ApiServices& api, const RequestContext& request) {
  const std::string& id = request.param(0);
  if (!api.store.get_mission(id)) return not_found("no mission " + id);
  api.store.delete_mission(id);
  return empty_response(204);
}

}  // namespace agv::api
