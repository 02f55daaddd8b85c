#pragma once
// Reading a run's samples in batches. Each batch is a fresh bounded query that continues after
// the last row read (its t_s, then how many rows at that t_s were already read), so a long run
// streams out without the store or the reader holding more than one batch, and without a read
// transaction left open between batches (which would keep the WAL from being checkpointed).
#include <cstddef>
#include <optional>
#include <string>

#include "server/store/run_store.hpp"

namespace agv {

class SampleCursor {
 public:
  /// query.max_rate_hz is ignored: decimation is the reader's (it sees every row).
  SampleCursor(RunStore& store, SampleQuery query);
  /// Passes up to `max_rows` further rows, in t_s order, to `callback` (whose false ends the
  /// batch early, the row counted as read). Returns false on a database error (`error` set).
  bool next_batch(std::size_t max_rows, const SampleCallback& callback,
                  std::string* error = nullptr);
  /// True once a batch came back short: every row has been read.
  bool done() const { return done_; }

 private:
  RunStore* store_;
  SampleQuery query_;
  std::optional<double> cursor_t_;  ///< t_s of the last row read
  std::size_t seen_at_cursor_ = 0;  ///< rows read at cursor_t_
  bool done_ = false;
};

}  // namespace agv
