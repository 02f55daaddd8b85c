#pragma once
// The JSON views of records the API answers with: a run, a mission, an event, a telemetry sample,
// a link's datagram counters. One function per record, so every route shows a record the same
// way. Private to server/api/.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/geometry.hpp"
#include "server/store/run_store.hpp"

namespace agv {
struct SourceCounters;  // server/link/fleet.hpp (through server/runs/run_manager.hpp)
struct UnregisteredSender;
}  // namespace agv

namespace agv::api {

/// The value, or null.
nlohmann::json opt_json(const std::optional<std::int64_t>& v);
nlohmann::json opt_json(const std::optional<std::string>& v);
/// The string, or null when it is empty (page tokens, optional event fields).
nlohmann::json null_if_empty(const std::string& s);
/// Points as [[x, y], ...] (slots, a route).
nlohmann::json points_json(const std::vector<Vec2>& points);

/// A run with its vehicles and the links to itself, its telemetry and its events.
nlohmann::json run_json(const RunRecord& r);
nlohmann::json mission_json(const MissionRecord& m);
nlohmann::json event_json(const EventRow& e);
/// One telemetry row; the slot is null unless the vehicle's role is "follower".
nlohmann::json sample_json(const SampleRow& r, const std::string& role);
/// One UDP endpoint's counters (GET /diagnostics/udp).
nlohmann::json source_counters_json(const SourceCounters& c);
/// A sender that is not registered (GET /diagnostics/udp).
nlohmann::json unregistered_sender_json(const UnregisteredSender& u);

}  // namespace agv::api
