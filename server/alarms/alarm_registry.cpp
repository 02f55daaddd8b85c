// The alarm registry (see alarm_registry.hpp): dedupe by kind and source, the transitions through
// AlarmStateMachine, the write-through to the store and the ring of changes.
#include "server/alarms/alarm_registry.hpp"

#include <algorithm>
#include <iterator>
#include <utility>

namespace agv {

namespace {

constexpr const char* kSaveFailed = "an alarm could not be written to the database";

}  // namespace

const char* to_string(AlarmChange::What w) {
  switch (w) {
    case AlarmChange::What::raised:
      return "raised";
    case AlarmChange::What::acknowledged:
      return "acknowledged";
    case AlarmChange::What::cleared:
      break;
  }
  return "cleared";
}

AlarmRegistry::AlarmRegistry(std::vector<AlarmRecord> open, std::int64_t next_id, Save save,
                             std::size_t ring)
    : save_(std::move(save)), ring_(std::max<std::size_t>(ring, 1)), next_id_(next_id) {
  for (AlarmRecord& a : open) {
    next_id_ = std::max(next_id_, a.id + 1);
    if (AlarmStateMachine(a.state).open()) open_.emplace(a.id, std::move(a));
  }
}

bool AlarmRegistry::changed_locked(AlarmChange::What what, const AlarmRecord& a) {
  changes_.push_back({next_seq_++, what, a});
  while (changes_.size() > ring_) changes_.pop_front();
  return !save_ || save_(a);
}

AlarmRecord* AlarmRegistry::present_locked(AlarmKind kind, const AlarmSource& source,
                                           const std::string& condition) {
  for (auto& [id, a] : open_)
    if (a.kind == kind && a.source == source && a.condition == condition &&
        AlarmStateMachine(a.state).condition_present())
      return &a;
  return nullptr;
}

AlarmRegistry::Raised AlarmRegistry::raise(AlarmKind kind, AlarmSource source, std::string message,
                                           std::int64_t now_ms, const Detail& detail) {
  Raised r;
  bool ok = true;
  {
    std::lock_guard lock(mutex_);
    if (AlarmRecord* present = present_locked(kind, source, detail.condition)) {
      r.alarm = *present;
      return r;
    }
    AlarmRecord a;
    a.id = next_id_++;
    a.kind = kind;
    a.severity = detail.severity.value_or(severity_of(kind));
    a.condition = detail.condition;
    a.source = std::move(source);
    a.message = std::move(message);
    a.raised_at_ms = now_ms;
    ok = changed_locked(AlarmChange::What::raised, a);
    r.alarm = open_.emplace(a.id, a).first->second;
    r.created = true;
  }
  note_save(ok, now_ms);
  return r;
}

AlarmRecord AlarmRegistry::clear_locked(std::map<std::int64_t, AlarmRecord>::iterator it,
                                        std::int64_t now_ms, bool& save_ok) {
  AlarmRecord& a = it->second;
  AlarmStateMachine m(a.state);
  if (m.clear() != AlarmStateMachine::Result::done) return a;
  a.state = m.state();
  a.cleared_at_ms = now_ms;
  save_ok = changed_locked(AlarmChange::What::cleared, a) && save_ok;
  AlarmRecord after = a;
  if (!m.open()) open_.erase(it);
  return after;
}

std::optional<AlarmRecord> AlarmRegistry::clear(AlarmKind kind, const AlarmSource& source,
                                                std::int64_t now_ms, const std::string& condition) {
  std::optional<AlarmRecord> out;
  bool ok = true;
  {
    std::lock_guard lock(mutex_);
    AlarmRecord* present = present_locked(kind, source, condition);
    if (present == nullptr) return std::nullopt;
    out = clear_locked(open_.find(present->id), now_ms, ok);
  }
  note_save(ok, now_ms);
  return out;
}

std::vector<AlarmRecord> AlarmRegistry::clear_run(const std::string& run_id, std::int64_t now_ms) {
  std::vector<AlarmRecord> out;
  bool ok = true;
  {
    std::lock_guard lock(mutex_);
    for (auto it = open_.begin(); it != open_.end();) {
      auto next = std::next(it);
      const AlarmRecord& a = it->second;
      const bool of_run = run_id.empty() ? !a.source.run_id.empty() : a.source.run_id == run_id;
      if (of_run && AlarmStateMachine(a.state).condition_present())
        out.push_back(clear_locked(it, now_ms, ok));
      it = next;
    }
  }
  if (!out.empty()) note_save(ok, now_ms);
  return out;
}

AckOutcome AlarmRegistry::acknowledge(std::int64_t id, const std::string& by, std::int64_t now_ms) {
  AckOutcome r;
  bool ok = true;
  {
    std::lock_guard lock(mutex_);
    auto it = open_.find(id);
    if (it == open_.end()) return r;
    AlarmRecord& a = it->second;
    AlarmStateMachine m(a.state);
    if (m.acknowledge() != AlarmStateMachine::Result::done) {
      r.kind = AckOutcome::Kind::already_acknowledged;
      r.alarm = a;
      return r;
    }
    a.state = m.state();
    a.acknowledged_by = by;
    a.acknowledged_at_ms = now_ms;
    ok = changed_locked(AlarmChange::What::acknowledged, a);
    r.kind = AckOutcome::Kind::acknowledged;
    r.alarm = a;
    if (!m.open()) open_.erase(it);
  }
  note_save(ok, now_ms);
  return r;
}

void AlarmRegistry::note_save(bool ok, std::int64_t now_ms) {
  // A failed save of the store_error alarm itself finds it present and stops there.
  if (!ok)
    raise(AlarmKind::store_error, {}, kSaveFailed, now_ms);
  else
    clear(AlarmKind::store_error, {}, now_ms);
}

std::vector<AlarmRecord> AlarmRegistry::blocking(const std::string& run_id) const {
  std::lock_guard lock(mutex_);
  std::vector<AlarmRecord> out;
  for (const auto& [id, a] : open_)
    if (a.source.run_id == run_id && blocks_resume(a.kind) &&
        AlarmStateMachine(a.state).needs_acknowledgement())
      out.push_back(a);
  return out;
}

std::vector<AlarmRecord> AlarmRegistry::open_alarms() const {
  std::lock_guard lock(mutex_);
  std::vector<AlarmRecord> out;
  out.reserve(open_.size());
  for (const auto& [id, a] : open_) out.push_back(a);
  return out;
}

std::size_t AlarmRegistry::open_count() const {
  std::lock_guard lock(mutex_);
  return open_.size();
}

std::vector<AlarmChange> AlarmRegistry::changes_since(std::uint64_t after, std::size_t max) const {
  std::lock_guard lock(mutex_);
  std::vector<AlarmChange> out;
  for (const AlarmChange& c : changes_) {
    if (c.seq <= after) continue;
    if (out.size() >= max) break;
    out.push_back(c);
  }
  return out;
}

std::uint64_t AlarmRegistry::last_change() const {
  std::lock_guard lock(mutex_);
  return next_seq_ - 1;
}

}  // namespace agv
