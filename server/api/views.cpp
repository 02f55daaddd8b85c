// The JSON views of records (see views.hpp).
#include "server/api/views.hpp"

#include "server/api/router.hpp"
#include "server/runs/run_manager.hpp"
#include "server/telemetry/sample.hpp"

namespace agv::api {

using json = nlohmann::json;

json opt_json(const std::optional<std::int64_t>& v) { return v ? json(*v) : json(); }
json opt_json(const std::optional<std::string>& v) { return v ? json(*v) : json(); }
json null_if_empty(const std::string& s) { return s.empty() ? json() : json(s); }

json points_json(const std::vector<Vec2>& points) {
  json out = json::array();
  for (const Vec2& p : points) out.push_back({p.x, p.y});
  return out;
}

json run_json(const RunRecord& r) {
  json v = json::array();
  for (const auto& x : r.vehicles)
    v.push_back({{"vehicle_id", x.vehicle_id}, {"role", x.role}, {"source", x.source}});
  const std::string self = std::string(kApiPrefix) + "/runs/" + r.id;
  return {{"id", r.id},
          {"status", to_string(r.status)},
          {"created_at_ms", r.created_at_ms},
          {"started_at_ms", opt_json(r.started_at_ms)},
          {"ended_at_ms", opt_json(r.ended_at_ms)},
          {"config", r.config},
          {"summary", r.summary},
          {"rerun_of", opt_json(r.rerun_of)},
          {"state_hash", opt_json(r.state_hash)},
          {"error", opt_json(r.error)},
          {"vehicles", v},
          {"links",
           {{"self", self}, {"telemetry", self + "/telemetry"}, {"events", self + "/events"}}}};
}

json mission_json(const MissionRecord& m) {
  return {{"id", m.id},
          {"name", m.name},
          {"definition", m.definition},
          {"created_at_ms", m.created_at_ms},
          {"updated_at_ms", m.updated_at_ms}};
}

json event_json(const EventRow& e) {
  return {{"seq", e.seq},
          {"t_s", e.t_s},
          {"kind", e.kind},
          {"vehicle_id", null_if_empty(e.vehicle_id)},
          {"other", null_if_empty(e.other)},
          {"detail", null_if_empty(e.detail)}};
}

json sample_json(const SampleRow& r, const std::string& role) {
  const bool follower = role == "follower";
  json j = {{"t_s", r.t_s}, {"id", r.vehicle_id}, {"role", role}};
  for (const SampleColumn& c : kSampleColumns) {
    json& v = j[std::string(c.name)];
    if (c.follower_only && !follower) continue;  // null
    if (c.number != nullptr) v = r.*c.number;
    if (c.maybe != nullptr && (r.*c.maybe).has_value()) v = *(r.*c.maybe);
    if (c.text != nullptr) v = r.*c.text;
  }
  return j;
}

json source_counters_json(const SourceCounters& c) {
  return {{"source", to_string(c.source)},      {"endpoint", c.endpoint},
          {"datagrams", c.datagrams},           {"malformed", c.malformed},
          {"rate_limited", c.rate_limited},     {"last_error", null_if_empty(c.last_error)},
          {"last_seen_ms", c.last_seen_wall_ms}};
}

json unregistered_sender_json(const UnregisteredSender& u) {
  json sender = {{"source", to_string(u.key.source)}};
  if (u.key.source == VehicleSource::mavlink)
    sender["system_id"] = u.key.system_id;
  else
    sender["body"] = u.key.body;
  return {{"sender", sender},
          {"endpoint", u.endpoint},
          {"datagrams", u.datagrams},
          {"last_seen_ms", u.last_seen_wall_ms}};
}

}  // namespace agv::api
