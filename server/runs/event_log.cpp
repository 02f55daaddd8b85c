#include "server/runs/event_log.hpp"

#include <algorithm>

#include "server/core/clock.hpp"

namespace agv {

EventRow event_row(const LiveEvent& e) {
  return EventRow{e.run_id, e.t_s, e.kind, e.vehicle_id, e.other, e.detail, 0};
}

EventLog::EventLog(std::size_t capacity) : capacity_(std::max<std::size_t>(capacity, 1)) {}

void EventLog::push(LiveEvent e) {
  std::lock_guard lock(mutex_);
  e.id = next_id_++;
  if (e.wall_ms == 0) e.wall_ms = wall_ms();
  events_.push_back(std::move(e));
  while (events_.size() > capacity_) events_.pop_front();
}

std::vector<LiveEvent> EventLog::since(std::uint64_t after, std::size_t max,
                                       std::uint64_t* gap) const {
  std::lock_guard lock(mutex_);
  std::vector<LiveEvent> out;
  if (gap) *gap = 0;
  if (events_.empty()) return out;
  const std::uint64_t first = events_.front().id;
  if (after + 1 < first && gap) *gap = first - after - 1;
  const std::uint64_t start = std::max(after + 1, first);
  for (std::uint64_t id = start; id < next_id_ && out.size() < max; ++id)
    out.push_back(events_[static_cast<std::size_t>(id - first)]);
  return out;
}

std::uint64_t EventLog::last_id() const {
  std::lock_guard lock(mutex_);
  return next_id_ - 1;
}

}  // namespace agv
