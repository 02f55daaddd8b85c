// The samples and events tables: how a SampleRow and an EventRow map to their columns (shared
// with the SampleWriter) and the request-side reads: streaming samples (with decimation),
// counting them and paging through events.
#include <cmath>
#include <unordered_map>
#include <utility>

#include "server/core/base64.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

// --- rows ---------------------------------------------------------------------------------------

namespace store_detail {

namespace {
constexpr int kSampleKeys = 3;  // run_id, t_s, vehicle_id
}  // namespace

const std::string& sample_columns() {
  static const std::string cols = [] {
    std::string c = "run_id, t_s, vehicle_id";
    for (const SampleColumn& col : kSampleColumns) c += ", " + std::string(col.name);
    return c;
  }();
  return cols;
}

const std::string& insert_sample_sql() {
  static const std::string sql = [] {
    std::string q = "INSERT INTO samples (" + sample_columns() + ") VALUES (?";
    for (std::size_t i = 1; i < kSampleKeys + kSampleColumns.size(); ++i) q += ", ?";
    return q + ")";
  }();
  return sql;
}

void read_sample(const SQLite::Statement& st, SampleRow& s) {
  s.run_id = st.getColumn(0).getText();
  s.t_s = st.getColumn(1).getDouble();
  s.vehicle_id = st.getColumn(2).getText();
  int i = kSampleKeys;
  for (const SampleColumn& c : kSampleColumns) {
    if (c.number != nullptr) s.*c.number = st.getColumn(i).getDouble();
    if (c.maybe != nullptr) {
      if (st.isColumnNull(i))
        (s.*c.maybe).reset();
      else
        s.*c.maybe = st.getColumn(i).getDouble();
    }
    if (c.text != nullptr) s.*c.text = st.getColumn(i).getText();
    ++i;
  }
}

void bind_sample(SQLite::Statement& st, const SampleRow& s) {
  st.bindNoCopy(1, s.run_id);
  st.bind(2, s.t_s);
  st.bindNoCopy(3, s.vehicle_id);
  int i = kSampleKeys + 1;  // SQLite parameters count from 1
  for (const SampleColumn& c : kSampleColumns) {
    if (c.number != nullptr) st.bind(i, s.*c.number);
    if (c.maybe != nullptr) {
      if ((s.*c.maybe).has_value())
        st.bind(i, *(s.*c.maybe));
      else
        st.bind(i);
    }
    if (c.text != nullptr) st.bindNoCopy(i, s.*c.text);
    ++i;
  }
}

// seq is 1 + the run's highest so far: one index probe on the (run_id, seq) primary key, correct
// whichever connection writes.
const char* const kInsertEvent =
    "INSERT INTO events (run_id, seq, t_s, kind, vehicle_id, other, detail) VALUES "
    "(?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM events WHERE run_id = ?1), ?2, ?3, ?4, ?5, ?6)";

void bind_event(SQLite::Statement& st, const EventRow& e) {
  st.bindNoCopy(1, e.run_id);
  st.bind(2, e.t_s);
  st.bindNoCopy(3, e.kind);
  bind_text_or_null(st, 4, e.vehicle_id);
  bind_text_or_null(st, 5, e.other);
  bind_text_or_null(st, 6, e.detail);
}

}  // namespace store_detail

// --- reads --------------------------------------------------------------------------------------

namespace {

// Decimation tolerance: rows whose spacing is the period up to floating-point noise still pass.
constexpr double kRateToleranceS = 1e-6;

/// The SELECT of a sample query, its parameters bound (named :run, :vehicle, :from, :to).
SQLite::Statement select_samples(SQLite::Database& db, const SampleQuery& q) {
  std::string sql = "SELECT " + sample_columns() + " FROM samples WHERE run_id = :run";
  if (q.vehicle_id) sql += " AND vehicle_id = :vehicle";
  if (q.from_s) sql += " AND t_s >= :from";
  if (q.to_s) sql += " AND t_s <= :to";
  // Both indexes end in t_s and (implicitly) rowid, so this order needs no sort.
  sql += " ORDER BY t_s, rowid";
  SQLite::Statement st(db, sql);
  st.bind(":run", q.run_id);
  if (q.vehicle_id) st.bind(":vehicle", *q.vehicle_id);
  if (q.from_s) st.bind(":from", *q.from_s);
  if (q.to_s) st.bind(":to", *q.to_s);
  return st;
}

/// The seq after which an events page starts: 0 for "", nullopt for a token that is not
/// base64url("<run_id>#<last seq>") of this run (the run id catches a token from another run).
std::optional<std::int64_t> events_after(const std::string& run_id, const std::string& token) {
  if (token.empty()) return 0;
  const std::optional<std::string> raw = base64url_decode(token);
  const std::size_t hash = raw ? raw->rfind('#') : std::string::npos;
  if (hash == std::string::npos || raw->substr(0, hash) != run_id || hash + 1 >= raw->size() ||
      raw->size() - hash > 19) {
    return std::nullopt;
  }
  std::int64_t after = 0;
  for (std::size_t i = hash + 1; i < raw->size(); ++i) {
    const char c = (*raw)[i];
    if (c < '0' || c > '9') return std::nullopt;
    after = after * 10 + (c - '0');
  }
  return after;
}

EventRow read_event(const SQLite::Statement& st, const std::string& run_id) {
  EventRow e;
  e.run_id = run_id;
  e.seq = st.getColumn(0).getInt64();
  e.t_s = st.getColumn(1).getDouble();
  e.kind = st.getColumn(2).getString();
  e.vehicle_id = st.getColumn(3).getString();  // NULL reads as ""
  e.other = st.getColumn(4).getString();
  e.detail = st.getColumn(5).getString();
  return e;
}

}  // namespace

bool RunStore::for_each_sample(const SampleQuery& q, const SampleCallback& callback,
                               std::string* error) {
  try {
    // A connection of its own: WAL lets this read run beside the writer, and a slow consumer
    // (a network client) does not hold the store's mutex.
    auto db = open_connection(path_, SQLite::OPEN_READWRITE, options_.busy_timeout_ms);
    SQLite::Statement st = select_samples(*db, q);
    const bool decimate = std::isfinite(q.max_rate_hz) && q.max_rate_hz > 0.0;
    const double min_gap_s = decimate ? 1.0 / q.max_rate_hz - kRateToleranceS : 0.0;
    std::unordered_map<std::string, double> last_passed;  // vehicle → t_s of its last row out
    SampleRow row;                                        // reused: one row in memory at a time
    while (st.executeStep()) {
      read_sample(st, row);
      if (decimate) {
        auto [it, first] = last_passed.try_emplace(row.vehicle_id, row.t_s);
        if (!first) {
          if (row.t_s - it->second < min_gap_s) continue;
          it->second = row.t_s;
        }
      }
      if (!callback(row)) break;
    }
    return true;
  } catch (const SQLite::Exception& e) {
    const std::string what = "for_each_sample(" + q.run_id + "): " + describe(e);
    report(what);
    if (error) *error = what;
  }
  return false;
}

bool RunStore::for_each_sample(const std::string& run_id, std::optional<std::string> vehicle_id,
                               std::optional<double> from_s, std::optional<double> to_s,
                               double max_rate_hz, const SampleCallback& callback) {
  return for_each_sample(SampleQuery{run_id, std::move(vehicle_id), from_s, to_s, max_rate_hz},
                         callback);
}

std::int64_t RunStore::count_samples(const std::string& run_id) {
  return guarded("count_samples", std::int64_t{-1}, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, "SELECT count(*) FROM samples WHERE run_id = ?");
    st.bind(1, run_id);
    st.executeStep();
    return static_cast<std::int64_t>(st.getColumn(0).getInt64());
  });
}

Result<EventPage> RunStore::list_events(const std::string& run_id, int page_size,
                                        const std::string& page_token) {
  const std::optional<std::int64_t> after = events_after(run_id, page_token);
  if (!after) return store_detail::bad_page_token();
  const int n = clamp_page(page_size);
  return guarded<Result<EventPage>>("list_events", store_detail::database_error(), [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "SELECT seq, t_s, kind, vehicle_id, other, detail FROM events "
                         "WHERE run_id = ? AND seq > ? ORDER BY seq LIMIT ?");
    bind_all(st, run_id, *after, n + 1);
    EventPage page;
    while (st.executeStep()) {
      if (static_cast<int>(page.events.size()) == n) {
        page.next_page_token =
            base64url_encode(run_id + "#" + std::to_string(page.events.back().seq));
        break;
      }
      page.events.push_back(read_event(st, run_id));
    }
    return page;
  });
}

}  // namespace agv
