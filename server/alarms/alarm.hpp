#pragma once
// The one alarm model: every condition that needs an operator (a link stale or lost, a collision,
// a vehicle without a free direction, a run that failed, an engagement refused, a store error, a
// stop-all) is an alarm of one kind, with a severity, a source (run, vehicle or none), words for
// a person and a state. The kinds are a table (kAlarmKinds): one row per kind with its name, its
// severity and whether it blocks a paused run's resumption, so a new kind is one enum value and
// one row. The state machine (AlarmStateMachine) is pure: the registry (alarm_registry.hpp) and
// the tests drive it.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "control/enum_names.hpp"

namespace agv {

/// What needs the operator. Append new kinds here and in kAlarmKinds.
enum class AlarmKind {
  link_stale,         ///< a vehicle silent for the watchdog's stale time
  link_lost,          ///< a vehicle silent for the watchdog's lost time (the run pauses)
  collision,          ///< a vehicle touched another vehicle or an obstacle
  no_free_direction,  ///< VFH+ found no free direction for longer than AlarmParams says
  run_failed,         ///< a run ended failed (goal not reached, collisions, refused to start)
  engage_refused,     ///< an external vehicle refused engagement or was not heard in time
  store_error,        ///< samples dropped or a store write failed
  stop_all,           ///< the operator stopped every run (POST /stop)
  zone_breach,        ///< a vehicle's body overlaps a keep-out zone (control/zones.hpp)
  zone_overspeed,     ///< a vehicle in a slow zone is faster than its limit
  /// a MAVLink vehicle did not take the keep-out zones as its own fence
  fence_upload_failed,
  vehicle_error,  ///< a vehicle reports an error of its own (VDA 5050 state.errors)
};

enum class AlarmSeverity { info, warning, critical };

/// active → acknowledged → cleared, or active → cleared_unacknowledged → cleared. "cleared" is
/// final: the condition is over and an operator has seen it.
enum class AlarmState { active, acknowledged, cleared_unacknowledged, cleared };

/// One row per kind: its name (REST, WebSocket, database), its severity, and whether an
/// unacknowledged alarm of this kind keeps its paused run paused.
struct AlarmKindInfo {
  AlarmKind kind;
  const char* name;
  AlarmSeverity severity;
  bool blocks_resume;
};

// Severity: critical = a vehicle may be out of control or was stopped (the operator must act);
// warning = degraded but under control; info = for the record. Blocking: the kinds after which
// driving on needs a person's decision (a vehicle vanished, touched something, or was stopped by
// the operator, or entered ground it must never enter).
inline constexpr AlarmKindInfo kAlarmKinds[] = {
    {AlarmKind::link_stale, "link_stale", AlarmSeverity::warning, false},
    {AlarmKind::link_lost, "link_lost", AlarmSeverity::critical, true},
    {AlarmKind::collision, "collision", AlarmSeverity::critical, true},
    {AlarmKind::no_free_direction, "no_free_direction", AlarmSeverity::warning, false},
    {AlarmKind::run_failed, "run_failed", AlarmSeverity::warning, false},
    {AlarmKind::engage_refused, "engage_refused", AlarmSeverity::critical, false},
    {AlarmKind::store_error, "store_error", AlarmSeverity::warning, false},
    {AlarmKind::stop_all, "stop_all", AlarmSeverity::critical, true},
    {AlarmKind::zone_breach, "zone_breach", AlarmSeverity::critical, true},
    {AlarmKind::zone_overspeed, "zone_overspeed", AlarmSeverity::warning, false},
    {AlarmKind::fence_upload_failed, "fence_upload_failed", AlarmSeverity::warning, false},
    // The kind's severity is that of a WARNING; a FATAL error is raised critical (its level).
    {AlarmKind::vehicle_error, "vehicle_error", AlarmSeverity::warning, false},
};

inline constexpr EnumName<AlarmSeverity> kAlarmSeverityNames[] = {
    {AlarmSeverity::info, "info"},
    {AlarmSeverity::warning, "warning"},
    {AlarmSeverity::critical, "critical"}};

inline constexpr EnumName<AlarmState> kAlarmStateNames[] = {
    {AlarmState::active, "active"},
    {AlarmState::acknowledged, "acknowledged"},
    {AlarmState::cleared_unacknowledged, "cleared_unacknowledged"},
    {AlarmState::cleared, "cleared"}};

const char* to_string(AlarmKind k);
std::optional<AlarmKind> parse_alarm_kind(std::string_view s);
const char* to_string(AlarmSeverity s);
const char* to_string(AlarmState s);
std::optional<AlarmState> parse_alarm_state(std::string_view s);
AlarmSeverity severity_of(AlarmKind k);
bool blocks_resume(AlarmKind k);

/// Parameters of the conditions that raise alarms.
struct AlarmParams {
  /// s of simulated time a vehicle may go without a free VFH+ direction (guidance mode
  /// "blocked") before a no_free_direction alarm is raised. Default 3 s: a vehicle turning in
  /// place out of a dead end takes 1–2 s at the paper's turn rate; longer is stuck.
  double no_free_direction_s = 3.0;
  /// m/s a vehicle in a slow zone may exceed the zone's limit before zone_overspeed is raised: a
  /// measured speed is noisy, and a simulated vehicle entering at the limit may be over it by
  /// the one control period of acceleration the cap acts after. Our choice: 0.05 m/s.
  double zone_speed_tolerance_mps = 0.05;
};

/// The transitions of one alarm. Pure: no clock, no I/O.
class AlarmStateMachine {
 public:
  enum class Result { done, already_acknowledged, already_cleared };

  explicit AlarmStateMachine(AlarmState state = AlarmState::active) : state_(state) {}
  AlarmState state() const { return state_; }

  /// An operator saw it: active → acknowledged, cleared_unacknowledged → cleared. Refused
  /// (already_acknowledged) from acknowledged and cleared.
  Result acknowledge();
  /// The condition is over: active → cleared_unacknowledged, acknowledged → cleared. Refused
  /// (already_cleared) from the two cleared states.
  Result clear();

  /// The condition still holds (active or acknowledged): raising it again is the same alarm.
  bool condition_present() const;
  /// Nobody acknowledged it yet (active or cleared_unacknowledged).
  bool needs_acknowledgement() const;
  /// Not yet both cleared and acknowledged.
  bool open() const { return state_ != AlarmState::cleared; }

 private:
  AlarmState state_;
};

/// What raised an alarm: a run, a vehicle of a run, or nothing ("" = none).
struct AlarmSource {
  std::string run_id;
  std::string vehicle_id;
  bool operator==(const AlarmSource&) const = default;
};

/// One alarm as stored, listed and streamed. Times are unix epoch ms, UTC.
struct AlarmRecord {
  std::int64_t id = 0;  ///< 1, 2, ... per database
  AlarmKind kind = AlarmKind::store_error;
  AlarmSeverity severity = AlarmSeverity::warning;
  AlarmSource source;
  std::string message;  ///< for a person
  std::int64_t raised_at_ms = 0;
  AlarmState state = AlarmState::active;
  std::optional<std::string> acknowledged_by;  ///< the acknowledger's name (--token-name)
  std::optional<std::int64_t> acknowledged_at_ms;
  std::optional<std::int64_t> cleared_at_ms;
  /// Which of its source's conditions of this kind it is ("" = the kind alone; a vehicle_error:
  /// the vehicle's errorType). It tells alarms apart in memory only: not stored (the message
  /// names it), and the alarms of runs are cleared at a restart anyway.
  std::string condition;
  bool operator==(const AlarmRecord&) const = default;
};

}  // namespace agv
