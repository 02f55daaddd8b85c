#pragma once
// The alarm registry: the open alarms (not yet both cleared and acknowledged) in memory, every
// change written through to the store by a callback, and the last changes as the live stream
// reads them. Raising a condition that is already present (same kind and source, active or
// acknowledged) returns that alarm instead of a second one. Thread-safe: one mutex; the save
// callback is called under it, so the store sees one alarm's changes in order.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "server/alarms/alarm.hpp"

namespace agv {

/// One change of an alarm as the live stream shows it.
struct AlarmChange {
  enum class What { raised, acknowledged, cleared };
  std::uint64_t seq = 0;  ///< 1, 2, ... per registry (per server process)
  What what = What::raised;
  AlarmRecord alarm;  ///< as it is after the change
};

const char* to_string(AlarmChange::What w);

/// Outcome of an acknowledgement.
struct AckOutcome {
  enum class Kind { acknowledged, not_open, already_acknowledged } kind = Kind::not_open;
  std::optional<AlarmRecord> alarm;  ///< acknowledged / already_acknowledged: the alarm
};

class AlarmRegistry {
 public:
  /// Writes one alarm as it now is (insert or replace). False: it was not stored; the registry
  /// then raises a store_error alarm (source none) and clears it at the next save that works.
  using Save = std::function<bool(const AlarmRecord&)>;

  /// `open`: the open alarms the store holds (after a restart); `next_id`: the id of the next
  /// alarm (above every stored one); `ring`: changes kept for the live stream (at least one).
  AlarmRegistry(std::vector<AlarmRecord> open, std::int64_t next_id, Save save,
                std::size_t ring = 1024);
  AlarmRegistry(const AlarmRegistry&) = delete;
  AlarmRegistry& operator=(const AlarmRegistry&) = delete;

  struct Raised {
    AlarmRecord alarm;
    bool created = false;  ///< false: the condition was already present (that alarm)
  };
  /// Of two conditions of one kind and source, which one (AlarmRecord::condition), and the
  /// severity when not the kind's.
  struct Detail {
    std::string condition;
    std::optional<AlarmSeverity> severity;
  };
  Raised raise(AlarmKind kind, AlarmSource source, std::string message, std::int64_t now_ms,
               const Detail& detail = {});
  /// The condition of (kind, source, condition) is over: its present alarm is cleared (nullopt:
  /// none).
  std::optional<AlarmRecord> clear(AlarmKind kind, const AlarmSource& source, std::int64_t now_ms,
                                   const std::string& condition = {});
  /// Every present alarm of `run_id` (or, with "", of every run) is cleared: the run ended.
  std::vector<AlarmRecord> clear_run(const std::string& run_id, std::int64_t now_ms);
  /// `by` acknowledges the open alarm `id`. not_open: no open alarm has that id (the caller may
  /// look for a closed one in the store).
  AckOutcome acknowledge(std::int64_t id, const std::string& by, std::int64_t now_ms);

  /// The alarms of `run_id` that keep it paused (blocking kinds not acknowledged), oldest first.
  std::vector<AlarmRecord> blocking(const std::string& run_id) const;
  /// Every open alarm, oldest first.
  std::vector<AlarmRecord> open_alarms() const;
  std::size_t open_count() const;
  /// Changes with seq > after (at most `max`), oldest first.
  std::vector<AlarmChange> changes_since(std::uint64_t after, std::size_t max) const;
  std::uint64_t last_change() const;

 private:
  /// mutex_ held: records the change (ring, store); false when the save failed.
  bool changed_locked(AlarmChange::What what, const AlarmRecord& a);
  /// mutex_ held: the open alarm of (kind, source, condition) whose condition is present, or null.
  AlarmRecord* present_locked(AlarmKind kind, const AlarmSource& source,
                              const std::string& condition);
  /// mutex_ held: clears the alarm at `it` (state, time), records the change and drops it when
  /// it is closed; returns it as it now is. `save_ok` becomes false when the save failed.
  AlarmRecord clear_locked(std::map<std::int64_t, AlarmRecord>::iterator it, std::int64_t now_ms,
                           bool& save_ok);
  /// After a save: a failure raises the store_error alarm, a success clears it. mutex_ not held.
  void note_save(bool ok, std::int64_t now_ms);

  const Save save_;
  const std::size_t ring_;
  mutable std::mutex mutex_;                  // guards the fields below
  std::map<std::int64_t, AlarmRecord> open_;  ///< by id
  std::int64_t next_id_;
  std::deque<AlarmChange> changes_;
  std::uint64_t next_seq_ = 1;
};

}  // namespace agv
