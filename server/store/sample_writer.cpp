// The SampleWriter: the one writer of samples and events, a thread with its own connection that
// commits what producers enqueue in batched transactions (queues, batching, flush, pause, stop).
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <thread>
#include <utility>

#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

struct SampleWriter::Impl {
  WriterOptions opt;

  // Writer-thread side. db is declared before the statements so that it is destroyed after them.
  std::mutex db_mutex;  // the thread's batches vs. connection_settings() from other threads
  std::unique_ptr<SQLite::Database> db;
  std::unique_ptr<SQLite::Statement> insert_sample;
  std::unique_ptr<SQLite::Statement> insert_event;

  // Shared with producers, under `mutex`.
  std::mutex mutex;
  std::condition_variable wake;  // → writer: rows waiting, flush, stop, resume
  std::condition_variable done;  // → flush(): a batch was committed
  std::vector<SampleRow> samples;
  std::vector<EventRow> events;
  std::uint64_t accepted = 0;   // rows accepted so far (samples + events)
  std::uint64_t completed = 0;  // rows accepted before the last finished batch was taken
  int flush_waiters = 0;
  bool stopping = false;
  bool paused = false;

  std::atomic<std::uint64_t> samples_enqueued{0}, samples_dropped{0}, samples_written{0},
      events_enqueued{0}, events_written{0}, rows_failed{0}, batches{0}, max_event_queue{0};

  std::thread thread;

  void run();
  void write_batch(const std::vector<SampleRow>& s, const std::vector<EventRow>& e);
};

void SampleWriter::Impl::run() {
  std::vector<SampleRow> batch_samples;
  std::vector<EventRow> batch_events;
  std::unique_lock lock(mutex);
  for (;;) {
    const auto deadline = std::chrono::steady_clock::now() + opt.max_batch_delay;
    // Waits while nothing is due. (A flush with nothing left queued is not "due": its rows are
    // in the batch being finished, and waking for it would spin while holding the mutex.)
    wake.wait_until(lock, deadline, [&] {
      const std::size_t pending = samples.size() + events.size();
      return stopping ||
             (!paused && (pending >= opt.batch_rows || (flush_waiters > 0 && pending > 0)));
    });
    if (paused && !stopping) continue;
    if (samples.empty() && events.empty()) {
      if (stopping) break;
      continue;
    }
    // Take everything; the producers get the previous batch's (cleared) buffers back.
    batch_samples.clear();
    batch_events.clear();
    batch_samples.swap(samples);
    batch_events.swap(events);
    const std::uint64_t upto = accepted;
    lock.unlock();
    write_batch(batch_samples, batch_events);
    lock.lock();
    completed = upto;
    done.notify_all();
  }
}

void SampleWriter::Impl::write_batch(const std::vector<SampleRow>& s,
                                     const std::vector<EventRow>& e) {
  std::lock_guard db_lock(db_mutex);
  std::uint64_t ok_samples = 0, ok_events = 0, failed = 0;
  std::string first_error;
  // A row that breaks a constraint (e.g. its run was deleted meanwhile) fails alone; SQLite
  // rolls back that statement only and the batch goes on. If SQLite rolled back the whole
  // transaction (I/O error, disk full), the batch is lost and counted as failed.
  auto insert = [&](SQLite::Statement& st, auto&& bind, const auto& row) {
    try {
      bind(st, row);
      st.exec();
      st.reset();
      return true;
    } catch (const SQLite::Exception& ex) {
      st.tryReset();
      if (first_error.empty()) first_error = describe(ex);
      ++failed;
      if (sqlite3_get_autocommit(db->getHandle()) != 0) throw;
      return false;
    }
  };
  try {
    SQLite::Transaction txn(*db, SQLite::TransactionBehavior::IMMEDIATE);
    for (const SampleRow& row : s) ok_samples += insert(*insert_sample, bind_sample, row) ? 1 : 0;
    for (const EventRow& row : e) ok_events += insert(*insert_event, bind_event, row) ? 1 : 0;
    txn.commit();
    samples_written += ok_samples;
    events_written += ok_events;
    rows_failed += failed;
    batches += 1;
    if (failed > 0) {
      opt.log("sample writer: " + std::to_string(failed) + " of " +
              std::to_string(s.size() + e.size()) + " rows not written; first: " + first_error);
    }
  } catch (const SQLite::Exception& ex) {
    rows_failed += s.size() + e.size();
    opt.log("sample writer: batch of " + std::to_string(s.size() + e.size()) +
            " rows lost: " + (first_error.empty() ? describe(ex) : first_error));
  }
}

SampleWriter::SampleWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::unique_ptr<SampleWriter> SampleWriter::start(const std::string& path, std::string* error,
                                                  const WriterOptions& options) {
  std::string local_error;
  std::string& err = error ? *error : local_error;
  if (options.sample_capacity == 0 || options.batch_rows == 0 ||
      options.max_batch_delay.count() <= 0) {
    err = "sample writer: sample_capacity, batch_rows and max_batch_delay must be positive";
    return nullptr;
  }
  auto impl = std::make_unique<Impl>();
  impl->opt = options;
  if (!impl->opt.log) impl->opt.log = default_log;
  try {
    // No OPEN_CREATE: the file and its schema come from RunStore::open.
    impl->db = open_connection(path, SQLite::OPEN_READWRITE, options.busy_timeout_ms);
    const int version = user_version(*impl->db);
    const int known = embedded_migrations().empty() ? 0 : embedded_migrations().back().number;
    if (version != known) {
      err = "sample writer: database schema version " + std::to_string(version) + ", expected " +
            std::to_string(known) + " (open the file with RunStore first)";
      return nullptr;
    }
    impl->insert_sample = std::make_unique<SQLite::Statement>(*impl->db, insert_sample_sql());
    impl->insert_event = std::make_unique<SQLite::Statement>(*impl->db, kInsertEvent);
  } catch (const SQLite::Exception& e) {
    err = "sample writer: cannot open '" + path + "': " + describe(e);
    return nullptr;
  }
  impl->paused = options.start_paused;
  impl->samples.reserve(std::min(options.sample_capacity, options.batch_rows * 2));
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->run(); });
  return std::unique_ptr<SampleWriter>(new SampleWriter(std::move(impl)));
}

SampleWriter::~SampleWriter() { stop(); }

bool SampleWriter::enqueue(SampleRow row) {
  Impl& d = *impl_;
  bool wake = false;
  {
    std::lock_guard lock(d.mutex);
    if (d.stopping || d.samples.size() >= d.opt.sample_capacity) {
      d.samples_dropped += 1;
      return false;
    }
    d.samples.push_back(std::move(row));
    d.accepted += 1;
    d.samples_enqueued += 1;
    wake = d.samples.size() + d.events.size() == d.opt.batch_rows;
  }
  if (wake) d.wake.notify_one();
  return true;
}

bool SampleWriter::enqueue(EventRow row) {
  Impl& d = *impl_;
  bool wake = false;
  {
    std::lock_guard lock(d.mutex);
    if (d.stopping) return false;
    d.events.push_back(std::move(row));
    d.accepted += 1;
    d.events_enqueued += 1;
    if (d.events.size() > d.max_event_queue) d.max_event_queue = d.events.size();
    wake = d.samples.size() + d.events.size() == d.opt.batch_rows;
  }
  if (wake) d.wake.notify_one();
  return true;
}

bool SampleWriter::flush(std::chrono::milliseconds timeout) {
  Impl& d = *impl_;
  std::unique_lock lock(d.mutex);
  if (d.stopping) return false;
  const std::uint64_t target = d.accepted;
  if (d.completed >= target) return true;
  d.flush_waiters += 1;
  d.wake.notify_one();
  const bool ok = d.done.wait_for(lock, timeout, [&] { return d.completed >= target; });
  d.flush_waiters -= 1;
  return ok;
}

void SampleWriter::stop() {
  Impl& d = *impl_;
  {
    std::lock_guard lock(d.mutex);
    d.stopping = true;
  }
  d.wake.notify_all();
  if (d.thread.joinable()) d.thread.join();
  std::lock_guard db_lock(d.db_mutex);
  d.insert_sample.reset();
  d.insert_event.reset();
  d.db.reset();
}

void SampleWriter::set_paused(bool paused) {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->paused = paused;
  }
  impl_->wake.notify_all();
}

WriterStats SampleWriter::stats() const {
  const Impl& d = *impl_;
  WriterStats s;
  s.samples_enqueued = d.samples_enqueued.load();
  s.samples_dropped = d.samples_dropped.load();
  s.samples_written = d.samples_written.load();
  s.events_enqueued = d.events_enqueued.load();
  s.events_written = d.events_written.load();
  s.rows_failed = d.rows_failed.load();
  s.batches = d.batches.load();
  s.max_event_queue = d.max_event_queue.load();
  return s;
}

ConnectionSettings SampleWriter::connection_settings() {
  std::lock_guard lock(impl_->db_mutex);
  if (!impl_->db) return {};
  try {
    return read_settings(*impl_->db);
  } catch (const SQLite::Exception& e) {
    impl_->opt.log("sample writer: connection_settings: " + describe(e));
    return {};
  }
}

}  // namespace agv
