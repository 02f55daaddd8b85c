// The alarm kinds' names and properties, read from kAlarmKinds, and the state machine.
#include "server/alarms/alarm.hpp"

namespace agv {

namespace {

const AlarmKindInfo* info_of(AlarmKind k) {
  for (const AlarmKindInfo& i : kAlarmKinds)
    if (i.kind == k) return &i;
  return nullptr;
}

}  // namespace

const char* to_string(AlarmKind k) {
  const AlarmKindInfo* i = info_of(k);
  return i ? i->name : "?";
}

std::optional<AlarmKind> parse_alarm_kind(std::string_view s) {
  for (const AlarmKindInfo& i : kAlarmKinds)
    if (s == i.name) return i.kind;
  return std::nullopt;
}

const char* to_string(AlarmSeverity s) { return enum_name(kAlarmSeverityNames, s); }
const char* to_string(AlarmState s) { return enum_name(kAlarmStateNames, s); }

std::optional<AlarmState> parse_alarm_state(std::string_view s) {
  return enum_parse(kAlarmStateNames, s);
}

AlarmSeverity severity_of(AlarmKind k) {
  const AlarmKindInfo* i = info_of(k);
  return i ? i->severity : AlarmSeverity::critical;
}

bool blocks_resume(AlarmKind k) {
  const AlarmKindInfo* i = info_of(k);
  return i == nullptr || i->blocks_resume;
}

AlarmStateMachine::Result AlarmStateMachine::acknowledge() {
  switch (state_) {
    case AlarmState::active:
      state_ = AlarmState::acknowledged;
      return Result::done;
    case AlarmState::cleared_unacknowledged:
      state_ = AlarmState::cleared;
      return Result::done;
    case AlarmState::acknowledged:
    case AlarmState::cleared:
      break;
  }
  return Result::already_acknowledged;
}

AlarmStateMachine::Result AlarmStateMachine::clear() {
  switch (state_) {
    case AlarmState::active:
      state_ = AlarmState::cleared_unacknowledged;
      return Result::done;
    case AlarmState::acknowledged:
      state_ = AlarmState::cleared;
      return Result::done;
    case AlarmState::cleared_unacknowledged:
    case AlarmState::cleared:
      break;
  }
  return Result::already_cleared;
}

bool AlarmStateMachine::condition_present() const {
  return state_ == AlarmState::active || state_ == AlarmState::acknowledged;
}

bool AlarmStateMachine::needs_acknowledgement() const {
  return state_ == AlarmState::active || state_ == AlarmState::cleared_unacknowledged;
}

}  // namespace agv
