// The live stream's server → client messages (see ws_messages.hpp).
#include "server/http/ws_messages.hpp"

#include "server/alarms/alarm_json.hpp"

#include <cmath>
#include <cstdio>
#include <ctime>

#include "server/core/clock.hpp"

namespace agv {

using json = nlohmann::json;

namespace {

std::string iso_time(std::int64_t ms) {
  const std::time_t t = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(ms % 1000));
  return buf;
}

// The last lidar scan, compact: ranges in whole centimetres (null = no return), beam k at
// angle_min_rad + k × angle_step_rad in the robot frame. 360 beams ≈ 1.5 KB.
json scan_json(const VfhSnapshot& v) {
  json r = json::array();
  for (float x : v.scan_ranges)
    r.push_back(std::isfinite(x) ? json(std::lround(static_cast<double>(x) * 100.0)) : json());
  return {{"angle_min_rad", v.scan_angle_min_rad},
          {"angle_step_rad", v.scan_angle_step_rad},
          {"range_max_m", v.scan_range_max_m},
          {"ranges_cm", std::move(r)}};
}

}  // namespace

WsMessage serialized(const json& m) {
  return std::make_shared<const std::string>(
      m.dump(-1, ' ', false, json::error_handler_t::replace));
}

WsMessage topic_message(const char* type, const char* topic, json data) {
  return serialized({{"type", type}, {"topic", topic}, {"data", std::move(data)}});
}

json hello_json(const std::string& session_id, std::size_t max_message_bytes) {
  return {{"type", "hello"},
          {"session_id", session_id},
          {"server_time", iso_time(wall_ms())},
          {"server_time_ms", wall_ms()},
          {"version", AGV_VERSION},
          {"capabilities",
           {{"topics", {"vehicles", "events", "vfh", "grid", "alarms"}},
            {"messages", {"subscribe", "unsubscribe", "auth", "ping", "cancel"}},
            {"max_rate_hz", kMaxRateHz},
            {"max_message_bytes", max_message_bytes},
            {"commands_need_auth_first", true}}}};
}

json vehicles_json(const Snapshot& s) {
  json v = snapshot_vehicles_json(s);  // REST's vehicle objects (source, link state, measured pose)
  for (std::size_t i = 0; i < v.size() && i < s.vehicles.size(); ++i) {
    const VehicleState& x = s.vehicles[i];
    // Stream only (the live plots): VFH+ angles (robot frame) and the repulsion u_c
    // (docs/algorithms.md, eq. 12).
    v[i]["vfh"] = {{"target_rad", x.vfh_target_rad},
                   {"steering_rad", x.vfh_steering_rad ? json(*x.vfh_steering_rad) : json()}};
    v[i]["repulsion"] = {
        {"x", x.repulsion.x}, {"y", x.repulsion.y}, {"magnitude", x.repulsion_magnitude}};
  }
  return {{"snapshot_seq", s.seq},      {"run_id", s.run_id.empty() ? json() : json(s.run_id)},
          {"run_status", s.run_status}, {"scenario", s.scenario},
          {"sim_time_s", s.sim_time_s}, {"paused", s.paused},
          {"runs", runs_json(s)},       {"vehicles", std::move(v)}};
}

json event_json(const LiveEvent& e) {
  return {{"id", e.id},
          {"run_id", e.run_id},
          {"t_s", e.t_s},
          {"wall_ms", e.wall_ms},
          {"kind", e.kind},
          {"vehicle_id", e.vehicle_id.empty() ? json() : json(e.vehicle_id)},
          {"other", e.other.empty() ? json() : json(e.other)},
          {"detail", e.detail.empty() ? json() : json(e.detail)}};
}

json alarm_change_json(const AlarmChange& c) {
  return {{"change", to_string(c.what)}, {"alarm", alarm_json(c.alarm)}};
}

json open_alarms_json(const std::vector<AlarmRecord>& open) {
  json list = json::array();
  for (const AlarmRecord& a : open) list.push_back(alarm_json(a));
  return {{"open", open.size()}, {"alarms", list}};
}

std::optional<json> vfh_json(const Snapshot& s, const std::string& id) {
  for (std::size_t i = 0; i < s.vfh.size(); ++i) {
    const VfhSnapshot& v = s.vfh[i];
    if (v.vehicle_id != id) continue;
    // vfh[i] is vehicles[i]'s (one entry per vehicle, in the same order, in every world).
    const RunView* r = s.run_of_vehicle(i);
    return json{{"vehicle_id", id},
                {"sim_time_s", r ? r->sim_time_s : s.sim_time_s},
                {"run_id", r ? r->run_id : s.run_id},
                {"steering_rad", v.steering_rad ? json(*v.steering_rad) : json()},
                {"target_rad", v.target_rad},
                {"polar", v.polar},
                {"binary", v.binary},
                {"masked", v.masked},
                {"scan", scan_json(v)}};
  }
  return std::nullopt;
}

bool Subscription::due(std::int64_t now) {
  const auto period = static_cast<std::int64_t>(1000.0 / max_rate_hz);
  if (next_due_ms != 0 && now < next_due_ms) return false;
  next_due_ms =
      next_due_ms != 0 && now - next_due_ms < period ? next_due_ms + period : now + period;
  return true;
}

}  // namespace agv
