// The JSON view of an alarm (see alarm_json.hpp).
#include "server/alarms/alarm_json.hpp"

namespace agv {

namespace {

nlohmann::json text_or_null(const std::string& s) {
  return s.empty() ? nlohmann::json() : nlohmann::json(s);
}

template <class T>
nlohmann::json value_or_null(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json();
}

}  // namespace

nlohmann::json alarm_json(const AlarmRecord& a) {
  return {{"id", a.id},
          {"kind", to_string(a.kind)},
          {"severity", to_string(a.severity)},
          {"blocks_resume", blocks_resume(a.kind)},
          {"source",
           {{"run_id", text_or_null(a.source.run_id)},
            {"vehicle_id", text_or_null(a.source.vehicle_id)}}},
          {"message", a.message},
          {"raised_at_ms", a.raised_at_ms},
          {"state", to_string(a.state)},
          {"acknowledged_by", value_or_null(a.acknowledged_by)},
          {"acknowledged_at_ms", value_or_null(a.acknowledged_at_ms)},
          {"cleared_at_ms", value_or_null(a.cleared_at_ms)}};
}

}  // namespace agv
