#pragma once
// The live event log: the last events of every run (sim events, run state changes, operator
// actions) as the live stream reads them, numbered 1, 2, ... per server process. A ring of fixed
// capacity behind its own mutex: run threads push, the network reads.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "server/store/run_store.hpp"

namespace agv {

/// An event as the live stream shows it (sim events, run state changes, operator actions).
struct LiveEvent {
  std::uint64_t id = 0;  ///< 1, 2, ... per server process
  std::string run_id;
  double t_s = 0.0;
  std::int64_t wall_ms = 0;
  std::string kind;
  std::string vehicle_id;
  std::string other;
  std::string detail;
};

/// The row the store keeps of a live event (same fields; the store numbers it per run).
EventRow event_row(const LiveEvent& e);

class EventLog {
 public:
  /// Keeps the last `capacity` events (at least one).
  explicit EventLog(std::size_t capacity);

  /// Numbers the event (id = last_id() + 1), stamps it with the wall time when wall_ms is 0, and
  /// drops the oldest beyond the capacity.
  void push(LiveEvent e);
  /// Events with id > after (at most `max`); *gap = how many were already overwritten.
  std::vector<LiveEvent> since(std::uint64_t after, std::size_t max, std::uint64_t* gap) const;
  /// The id of the last event pushed (0: none yet).
  std::uint64_t last_id() const;

 private:
  const std::size_t capacity_;
  mutable std::mutex mutex_;  // guards the fields below
  std::deque<LiveEvent> events_;
  std::uint64_t next_id_ = 1;
};

}  // namespace agv
