#pragma once
// The JSON view of an alarm, the one shape REST (GET /alarms) and the WebSocket alarms topic
// answer with.
#include <nlohmann/json.hpp>

#include "server/alarms/alarm.hpp"

namespace agv {

/// {id, kind, severity, blocks_resume, source: {run_id, vehicle_id}, message, raised_at_ms,
/// state, acknowledged_by, acknowledged_at_ms, cleared_at_ms}; absent values are null.
nlohmann::json alarm_json(const AlarmRecord& a);

}  // namespace agv
