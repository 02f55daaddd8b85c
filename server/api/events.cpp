// GET /runs/{id}/events: a run's event log in ascending seq, cursor-paginated.
#include "server/api/handlers.hpp"
#include "server/api/views.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse list_events(const ApiServices& api, const RequestContext& request) {
  auto run = api.store.get_run(request.param(0));
  if (!run) return not_found("no run " + request.param(0));
  const std::optional<int> size = page_size(request);
  if (!size) return bad_request("page_size must be an integer in 1..500");
  Result<EventPage> page =
      api.store.list_events(run->id, *size, request.query_value("page_token").value_or(""));
  if (!page) return respond(page.problem());
  json list = json::array();
  for (const auto& e : page->events) list.push_back(event_json(e));
  return json_response(
      200, {{"events", list}, {"next_page_token", null_if_empty(page->next_page_token)}});
}

}  // namespace agv::api
