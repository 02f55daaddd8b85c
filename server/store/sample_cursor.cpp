// SampleCursor: batches of a run's samples, each a bounded query continuing after the last row.
#include "server/store/sample_cursor.hpp"

#include <utility>

namespace agv {

SampleCursor::SampleCursor(RunStore& store, SampleQuery query)
    : store_(&store), query_(std::move(query)) {
  query_.max_rate_hz = 0.0;
}

bool SampleCursor::next_batch(std::size_t max_rows, const SampleCallback& callback,
                              std::string* error) {
  if (done_) return true;
  SampleQuery q = query_;
  if (cursor_t_) q.from_s = *cursor_t_;
  std::size_t skip = cursor_t_ ? seen_at_cursor_ : 0;
  std::size_t taken = 0;
  bool full = false;
  bool stopped = false;
  const bool ok = store_->for_each_sample(
      q,
      [&](const SampleRow& r) {
        if (skip > 0 && r.t_s == *cursor_t_) {  // read by an earlier batch
          --skip;
          return true;
        }
        if (cursor_t_ && r.t_s == *cursor_t_) {
          ++seen_at_cursor_;
        } else {
          cursor_t_ = r.t_s;
          seen_at_cursor_ = 1;
        }
        stopped = !callback(r);
        full = ++taken >= max_rows;
        return !stopped && !full;
      },
      error);
  if (!ok || (!full && !stopped)) done_ = true;
  return ok;
}

}  // namespace agv
