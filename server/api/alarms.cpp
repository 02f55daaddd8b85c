// Alarms: list (newest first, cursor-paginated, filtered by state), read one, acknowledge one
// (the name of the token that acknowledges it is recorded as the acknowledger).
#include <charconv>

#include "server/alarms/alarm_json.hpp"
#include "server/api/handlers.hpp"
#include "server/api/views.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

using json = nlohmann::json;

namespace {

// The {id} of an alarm route: a positive integer, else nullopt (answered 404 like an unknown id).
std::optional<std::int64_t> alarm_id(const RequestContext& request) {
  const std::string& s = request.param(0);
  std::int64_t id = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), id);
  if (ec != std::errc() || p != s.data() + s.size() || id <= 0) return std::nullopt;
  return id;
}

ApiResponse no_alarm(const RequestContext& request) {
  return not_found("no alarm " + request.param(0));
}

}  // namespace

ApiResponse list_alarms(const ApiServices& api, const RequestContext& request) {
  const std::optional<int> size = page_size(request);
  if (!size) return bad_request("page_size must be an integer in 1..500");
  AlarmFilter filter = AlarmFilter::any;
  if (auto s = request.query_value("state")) {
    const std::optional<AlarmFilter> f = parse_alarm_filter(*s);
    if (!f || *f == AlarmFilter::any)
      return bad_request("state must be one of active, acknowledged, cleared, open");
    filter = *f;
  }
  Result<AlarmPage> page =
      api.store.list_alarms(*size, request.query_value("page_token").value_or(""), filter);
  if (!page) return respond(page.problem());
  json list = json::array();
  for (const AlarmRecord& a : page->alarms) list.push_back(alarm_json(a));
  return json_response(200, {{"alarms", list},
                             {"open", api.runs.alarms().open_count()},
                             {"next_page_token", null_if_empty(page->next_page_token)}});
}

ApiResponse get_alarm(const ApiServices& api, const RequestContext& request) {
  const std::optional<std::int64_t> id = alarm_id(request);
  if (!id) return no_alarm(request);
  std::optional<AlarmRecord> a = api.store.get_alarm(*id);
  if (!a) return no_alarm(request);
  return json_response(200, alarm_json(*a));
}

ApiResponse acknowledge_alarm(const ApiServices& api, const RequestContext& request) {
  const std::optional<std::int64_t> id = alarm_id(request);
  if (!id) return no_alarm(request);
  const AckOutcome r = api.runs.acknowledge_alarm(*id, request.principal.name);
  switch (r.kind) {
    case AckOutcome::Kind::acknowledged:
      return json_response(200, alarm_json(*r.alarm));
    case AckOutcome::Kind::already_acknowledged:
      return conflict("alarm " + request.param(0) + " is already acknowledged (by " +
                      r.alarm->acknowledged_by.value_or("?") + ")");
    case AckOutcome::Kind::not_open:
      break;
  }
  return no_alarm(request);
}

}  // namespace agv::api
