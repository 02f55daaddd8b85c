#pragma once
// The live stream's server → client messages (JSON text frames), built without Beast: the hello,
// snapshots and updates of the vehicles, vfh, grid, events and alarms topics, and the cadence rule
// of a subscription. Client → server messages: ws_protocol.hpp; both directions: docs/server.md.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/alarms/alarm_registry.hpp"
#include "server/http/ws_protocol.hpp"
#include "server/runs/event_log.hpp"
#include "server/runs/snapshot.hpp"

namespace agv {

/// A server message serialized without its per-connection `seq`: "{...}" (an object, never
/// empty), shared by every connection that sends it.
using WsMessage = std::shared_ptr<const std::string>;

WsMessage serialized(const nlohmann::json& m);  ///< invalid UTF-8 replaced, never throws
/// {"type": type, "topic": topic, "data": data}, serialized.
WsMessage topic_message(const char* type, const char* topic, nlohmann::json data);

/// The first message of every connection: session, server time, version and capabilities.
nlohmann::json hello_json(const std::string& session_id, std::size_t max_message_bytes);
/// The vehicles topic: REST's vehicle objects plus the stream-only VFH+ angles and repulsion.
nlohmann::json vehicles_json(const Snapshot& s);
nlohmann::json event_json(const LiveEvent& e);
/// The alarms topic: one change ({change: raised | acknowledged | cleared, alarm}).
nlohmann::json alarm_change_json(const AlarmChange& c);
/// The alarms topic's snapshot: {open: count, alarms: [the open alarms, oldest first]}.
nlohmann::json open_alarms_json(const std::vector<AlarmRecord>& open);
/// The vfh topic for one vehicle; nullopt when the snapshot has no histograms of `id`.
std::optional<nlohmann::json> vfh_json(const Snapshot& s, const std::string& id);

/// What a connection subscribed to one topic, and when its next update is due.
struct Subscription {
  bool on = false;
  double max_rate_hz = kDefaultRateHz;
  std::int64_t next_due_ms = 0;  ///< steady ms; 0 = now
  std::uint64_t last_seq = 0;    ///< snapshot seq (grid: revision) of the last frame sent
  std::string vehicle_id;
  std::string run_id;  ///< grid: an active run's grid ("" = the newest run's)

  /// True when an update is due at `now` (steady ms), and then moves the next due time on. Keeps
  /// the cadence (next due += period) rather than "period since the last send": the pump ticks
  /// every 20 ms, and "≥ 50 ms since the last send" would send every 60 ms (16.7 Hz for a 20 Hz
  /// subscription). A subscriber more than one period behind restarts from now.
  bool due(std::int64_t now);
};

}  // namespace agv
