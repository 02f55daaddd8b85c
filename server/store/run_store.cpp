#include "server/store/run_store.hpp"
#include "server/core/base64.hpp"
#include "server/core/clock.hpp"

#include <sqlite3.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <limits>
#include <random>
#include <thread>
#include <unordered_map>
#include <utility>

namespace agv {

namespace {

constexpr int kMaxPageSize = 500;
// Decimation tolerance: rows whose spacing is the period up to floating-point noise still pass.
constexpr double kRateToleranceS = 1e-6;

void default_log(const std::string& line) {
  std::fprintf(stderr, "agv-station: %s\n", line.c_str());
}

std::string describe(const SQLite::Exception& e) {
  return std::string(e.what()) + " (sqlite error " + std::to_string(e.getExtendedErrorCode()) + ")";
}

// --- connection setup -------------------------------------------------------------------------

// Every connection gets the same settings: WAL (readers never block the writer), synchronous
// NORMAL (in WAL mode a crash may lose the last commits but never corrupts), foreign keys (for
// the ON DELETE CASCADE from runs) and a busy timeout (the two connections wait for each other
// instead of failing with SQLITE_BUSY).
void configure_connection(SQLite::Database& db, int busy_timeout_ms) {
  db.setBusyTimeout(busy_timeout_ms);
  const std::string mode = db.execAndGet("PRAGMA journal_mode = WAL").getString();
  if (mode != "wal") {
    throw SQLite::Exception("journal_mode is '" + mode + "', not 'wal' (in-memory database?)");
  }
  db.exec("PRAGMA synchronous = NORMAL");
  db.exec("PRAGMA foreign_keys = ON");
}

ConnectionSettings read_settings(SQLite::Database& db) {
  ConnectionSettings s;
  s.journal_mode = db.execAndGet("PRAGMA journal_mode").getString();
  s.synchronous = db.execAndGet("PRAGMA synchronous").getInt();
  s.foreign_keys = db.execAndGet("PRAGMA foreign_keys").getInt() != 0;
  s.busy_timeout_ms = db.execAndGet("PRAGMA busy_timeout").getInt();
  return s;
}

int user_version(SQLite::Database& db) { return db.execAndGet("PRAGMA user_version").getInt(); }

// Forward-only migrations: everything above the file's user_version is applied in ONE
// transaction that also sets user_version, so a failure leaves the file as it was.
bool migrate(SQLite::Database& db, std::span<const Migration> migrations, std::string* error) {
  for (std::size_t i = 0; i < migrations.size(); ++i) {
    if (migrations[i].number != static_cast<int>(i) + 1) {
      *error =
          "migration list is not numbered 1, 2, 3, ... (" + std::string(migrations[i].name) + ")";
      return false;
    }
  }
  const int known = migrations.empty() ? 0 : migrations.back().number;
  auto too_new = [&](int version) {
    *error = "database schema version " + std::to_string(version) +
             " is newer than this agv-station (knows up to " + std::to_string(known) +
             "); upgrade agv-station";
  };
  int version = user_version(db);
  if (version > known) {
    too_new(version);
    return false;
  }
  if (version == known) return true;

  // IMMEDIATE: take the write lock first, then re-read, so two processes cannot both migrate.
  SQLite::Transaction txn(db, SQLite::TransactionBehavior::IMMEDIATE);
  version = user_version(db);
  if (version > known) {
    too_new(version);
    return false;
  }
  for (const Migration& m : migrations) {
    if (m.number <= version) continue;
    try {
      db.exec(std::string(m.sql));
    } catch (const SQLite::Exception& e) {
      *error = "migration " + std::string(m.name) + " failed: " + describe(e);
      return false;  // ~Transaction rolls everything back
    }
    if (sqlite3_get_autocommit(db.getHandle()) != 0) {
      *error = "migration " + std::string(m.name) +
               " ended the migration transaction (no BEGIN/COMMIT in migration files)";
      return false;
    }
  }
  db.exec("PRAGMA user_version = " + std::to_string(known));
  txn.commit();
  return true;
}

// --- small encodings ----------------------------------------------------------------------------

bool looks_like_id(std::string_view id, char prefix) {
  if (id.size() < 3 || id.size() > 64 || id[0] != prefix || id[1] != '-') return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || c == '-';
  });
}

// --- binding and reading
// --------------------------------------------------------------------------

void bind_opt(SQLite::Statement& st, int i, const std::optional<std::string>& v) {
  if (v)
    st.bind(i, *v);
  else
    st.bind(i);
}
void bind_opt(SQLite::Statement& st, int i, const std::optional<std::int64_t>& v) {
  if (v)
    st.bind(i, static_cast<std::int64_t>(*v));
  else
    st.bind(i);
}
void bind_text_or_null(SQLite::Statement& st, int i, const std::string& v) {
  if (v.empty())
    st.bind(i);
  else
    st.bindNoCopy(i, v);
}

std::optional<std::string> opt_text(const SQLite::Statement& st, int i) {
  if (st.isColumnNull(i)) return std::nullopt;
  return st.getColumn(i).getString();
}
std::optional<std::int64_t> opt_int64(const SQLite::Statement& st, int i) {
  if (st.isColumnNull(i)) return std::nullopt;
  return st.getColumn(i).getInt64();
}

nlohmann::json parse_json(const SQLite::Statement& st, int i) {
  if (st.isColumnNull(i)) return nullptr;
  // The CHECK (json_valid(...)) constraints keep these parseable; a parse failure would mean
  // the file was edited by hand, and null is the honest answer then.
  nlohmann::json j = nlohmann::json::parse(st.getColumn(i).getString(), nullptr, false);
  return j.is_discarded() ? nlohmann::json() : j;
}

constexpr const char* kRunColumns =
    "id, status, created_at_ms, started_at_ms, ended_at_ms, config_json, summary_json, rerun_of, "
    "idempotency_key, state_hash, error";

RunRecord read_run(const SQLite::Statement& st) {
  RunRecord r;
  r.id = st.getColumn(0).getString();
  r.status = parse_run_status(st.getColumn(1).getString()).value_or(RunStatus::aborted);
  r.created_at_ms = st.getColumn(2).getInt64();
  r.started_at_ms = opt_int64(st, 3);
  r.ended_at_ms = opt_int64(st, 4);
  r.config = parse_json(st, 5);
  r.summary = parse_json(st, 6);
  r.rerun_of = opt_text(st, 7);
  r.idempotency_key = opt_text(st, 8);
  r.state_hash = opt_text(st, 9);
  r.error = opt_text(st, 10);
  return r;
}

// The samples table's columns: the row's keys, then kSampleColumns in their order.
constexpr int kSampleKeys = 3;  // run_id, t_s, vehicle_id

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
constexpr const char* kInsertEvent =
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

int clamp_page(int page_size) { return std::clamp(page_size, 1, kMaxPageSize); }

std::unique_ptr<SQLite::Database> open_connection(const std::string& path, int flags,
                                                  int busy_timeout_ms) {
  auto db = std::make_unique<SQLite::Database>(path, flags, busy_timeout_ms);
  configure_connection(*db, busy_timeout_ms);
  return db;
}

}  // namespace

// --- RunStatus --------------------------------------------------------------------------------

const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::queued:
      return "queued";
    case RunStatus::running:
      return "running";
    case RunStatus::succeeded:
      return "succeeded";
    case RunStatus::failed:
      return "failed";
    case RunStatus::canceled:
      return "canceled";
    case RunStatus::aborted:
      return "aborted";
  }
  return "aborted";
}

std::optional<RunStatus> parse_run_status(std::string_view s) {
  for (RunStatus v : {RunStatus::queued, RunStatus::running, RunStatus::succeeded,
                      RunStatus::failed, RunStatus::canceled, RunStatus::aborted}) {
    if (s == to_string(v)) return v;
  }
  return std::nullopt;
}

bool is_terminal(RunStatus s) { return s != RunStatus::queued && s != RunStatus::running; }

// --- RunStore ---------------------------------------------------------------------------------

RunStore::RunStore(std::string path, StoreOptions options, std::unique_ptr<SQLite::Database> db)
    : path_(std::move(path)), options_(std::move(options)), db_(std::move(db)) {
  std::random_device rd;
  rng_state_ =
      (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^ static_cast<std::uint64_t>(wall_ms());
  if (!options_.log) options_.log = default_log;
}

RunStore::~RunStore() = default;

std::unique_ptr<RunStore> RunStore::open(const std::string& path, std::string* error,
                                         const StoreOptions& options) {
  std::string local_error;
  std::string& err = error ? *error : local_error;
  if (path.empty() || path == ":memory:" || path.starts_with("file:")) {
    // The writer and the streaming reads open their own connections to the same file.
    err = "run store needs a database file path, not '" + path + "'";
    return nullptr;
  }
  try {
    auto db = open_connection(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE,
                              options.busy_timeout_ms);
    const std::span<const Migration> migrations =
        options.migrations.empty() ? embedded_migrations() : options.migrations;
    if (!migrate(*db, migrations, &err)) return nullptr;
    return std::unique_ptr<RunStore>(new RunStore(path, options, std::move(db)));
  } catch (const SQLite::Exception& e) {
    err = "cannot open run store '" + path + "': " + describe(e);
  } catch (const std::exception& e) {
    err = "cannot open run store '" + path + "': " + e.what();
  }
  return nullptr;
}

void RunStore::report(const std::string& what) {
  error_count_.fetch_add(1);
  {
    std::lock_guard lock(error_mutex_);
    last_error_ = what;
  }
  options_.log("run store: " + what);
}

std::string RunStore::last_error() const {
  std::lock_guard lock(error_mutex_);
  return last_error_;
}

template <class R, class F>
R RunStore::guarded(const char* what, R fallback, F&& body) {
  try {
    return body();
  } catch (const SQLite::Exception& e) {
    report(std::string(what) + ": " + describe(e));
  } catch (const std::exception& e) {
    report(std::string(what) + ": " + e.what());
  }
  return fallback;
}

std::string RunStore::new_id(char prefix) {
  // splitmix64: a few random bits so that ids made in the same millisecond differ.
  rng_state_ += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = rng_state_;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%c-%013lld-%08x", prefix, static_cast<long long>(wall_ms()),
                static_cast<unsigned>(z & 0xFFFFFFFFu));
  return buf;
}

int RunStore::schema_version() {
  return guarded("schema_version", -1, [&] {
    std::lock_guard lock(mutex_);
    return user_version(*db_);
  });
}

ConnectionSettings RunStore::connection_settings() {
  return guarded("connection_settings", ConnectionSettings{}, [&] {
    std::lock_guard lock(mutex_);
    return read_settings(*db_);
  });
}

std::vector<RunVehicle> RunStore::load_vehicles(const std::string& run_id) {
  SQLite::Statement st(*db_,
                       "SELECT vehicle_id, role, source FROM run_vehicles WHERE run_id = ? "
                       "ORDER BY vehicle_id");
  st.bind(1, run_id);
  std::vector<RunVehicle> out;
  while (st.executeStep()) {
    out.push_back(
        {st.getColumn(0).getString(), st.getColumn(1).getString(), st.getColumn(2).getString()});
  }
  return out;
}

CreatedRun RunStore::create_run(const NewRun& run) {
  CreatedRun fail;
  auto result =
      guarded("create_run", std::optional<CreatedRun>{}, [&]() -> std::optional<CreatedRun> {
        std::lock_guard lock(mutex_);
        const std::string config = run.config.dump();
        const std::int64_t created = run.created_at_ms.value_or(wall_ms());
        for (int attempt = 0;; ++attempt) {
          std::string id = new_id('r');
          if (run.created_at_ms) {  // the id carries the creation time, so it must be the given one
            char buf[24];
            std::snprintf(buf, sizeof buf, "r-%013lld-", static_cast<long long>(created));
            id = buf + id.substr(id.size() - 8);
          }
          try {
            SQLite::Transaction txn(*db_, SQLite::TransactionBehavior::IMMEDIATE);
            SQLite::Statement ins(*db_,
                                  "INSERT INTO runs (id, status, created_at_ms, started_at_ms, "
                                  "ended_at_ms, config_json, rerun_of, idempotency_key) "
                                  "VALUES (?, ?, ?, ?, ?, ?, ?, ?) "
                                  "ON CONFLICT (idempotency_key) DO NOTHING");
            ins.bind(1, id);
            ins.bind(2, to_string(run.status));
            ins.bind(3, static_cast<std::int64_t>(created));
            bind_opt(ins, 4,
                     run.status == RunStatus::queued ? std::nullopt
                                                     : std::optional<std::int64_t>(created));
            bind_opt(ins, 5,
                     is_terminal(run.status) ? std::optional<std::int64_t>(created) : std::nullopt);
            ins.bind(6, config);
            bind_opt(ins, 7, run.rerun_of);
            bind_opt(ins, 8, run.idempotency_key);
            if (ins.exec() == 0) {  // the idempotency key is taken: hand back that run
              SQLite::Statement sel(*db_, std::string("SELECT ") + kRunColumns +
                                              " FROM runs WHERE idempotency_key = ?");
              sel.bind(1, *run.idempotency_key);
              if (!sel.executeStep()) throw std::runtime_error("idempotency key vanished");
              CreatedRun out{read_run(sel), true, {}};
              out.run.vehicles = load_vehicles(out.run.id);
              return out;  // the transaction wrote nothing; rollback is fine
            }
            SQLite::Statement veh(*db_,
                                  "INSERT INTO run_vehicles (run_id, vehicle_id, role, source) "
                                  "VALUES (?, ?, ?, ?)");
            for (const RunVehicle& v : run.vehicles) {
              veh.bind(1, id);
              veh.bind(2, v.vehicle_id);
              veh.bind(3, v.role);
              veh.bind(4, v.source);
              veh.exec();
              veh.reset();
            }
            txn.commit();
            SQLite::Statement sel(*db_,
                                  std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?");
            sel.bind(1, id);
            if (!sel.executeStep()) throw std::runtime_error("new run vanished");
            CreatedRun out{read_run(sel), false, {}};
            out.run.vehicles = load_vehicles(id);
            return out;
          } catch (const SQLite::Exception& e) {
            // Two ids from the same millisecond and the same 32 random bits: try another.
            if (e.getExtendedErrorCode() == SQLITE_CONSTRAINT_PRIMARYKEY && attempt < 3) {
              SQLite::Statement chk(*db_, "SELECT 1 FROM runs WHERE id = ?");
              chk.bind(1, id);
              if (chk.executeStep()) continue;
            }
            if (e.getExtendedErrorCode() == SQLITE_CONSTRAINT_FOREIGNKEY) {
              fail.error = "rerun_of: no run '" + run.rerun_of.value_or("") + "'";
              return std::nullopt;
            }
            if (e.getExtendedErrorCode() == SQLITE_CONSTRAINT_PRIMARYKEY) {
              fail.error = "vehicle ids of a run must be unique";
              return std::nullopt;
            }
            throw;
          }
        }
      });
  if (result) return std::move(*result);
  if (fail.error.empty()) fail.error = last_error();
  return fail;
}

bool RunStore::set_status(const std::string& id, const StatusUpdate& update) {
  // Allowed moves as SQL: the previous statuses from which update.status may be reached.
  const char* from = nullptr;
  if (update.status == RunStatus::running)
    from = "('queued')";
  else if (is_terminal(update.status))
    from = "('queued', 'running')";
  else
    return false;  // nothing goes back to queued
  return guarded("set_status", false, [&] {
    std::lock_guard lock(mutex_);
    const std::int64_t now = wall_ms();
    SQLite::Statement st(*db_, std::string("UPDATE runs SET status = ?1, "
                                           "started_at_ms = COALESCE(?2, started_at_ms), "
                                           "ended_at_ms = COALESCE(?3, ended_at_ms), "
                                           "error = COALESCE(?4, error) "
                                           "WHERE id = ?5 AND status IN ") +
                                   from);
    st.bind(1, to_string(update.status));
    std::optional<std::int64_t> started = update.started_at_ms;
    if (!started && update.status == RunStatus::running) started = now;
    std::optional<std::int64_t> ended = update.ended_at_ms;
    if (!ended && is_terminal(update.status)) ended = now;
    bind_opt(st, 2, started);
    bind_opt(st, 3, ended);
    bind_opt(st, 4, update.error);
    st.bind(5, id);
    return st.exec() == 1;
  });
}

bool RunStore::set_status(const std::string& id, RunStatus status,
                          std::optional<std::string> error) {
  StatusUpdate u;
  u.status = status;
  u.error = std::move(error);
  return set_status(id, u);
}

bool RunStore::set_summary(const std::string& id, const nlohmann::json& summary,
                           const std::string& state_hash) {
  return guarded("set_summary", false, [&] {
    const std::string text = summary.dump();
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, "UPDATE runs SET summary_json = ?, state_hash = ? WHERE id = ?");
    st.bind(1, text);
    bind_text_or_null(st, 2, state_hash);
    st.bind(3, id);
    return st.exec() == 1;
  });
}

std::optional<RunRecord> RunStore::get_run(const std::string& id) {
  return guarded("get_run", std::optional<RunRecord>{}, [&]() -> std::optional<RunRecord> {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?");
    st.bind(1, id);
    if (!st.executeStep()) return std::nullopt;
    RunRecord r = read_run(st);
    r.vehicles = load_vehicles(id);
    return r;
  });
}

RunPage RunStore::list_runs(int page_size, const std::string& page_token,
                            std::optional<RunStatus> status) {
  // Keyset pagination on the id (which starts with the creation time): the token is the last
  // id of the page, base64url-encoded so that clients treat it as opaque. Stable under inserts
  // and deletes, unlike OFFSET.
  std::optional<std::string> after;
  if (!page_token.empty()) {
    after = base64url_decode(page_token);
    if (!after || !looks_like_id(*after, 'r')) return RunPage{{}, {}, "invalid page_token"};
  }
  const int n = clamp_page(page_size);
  RunPage failed;
  failed.error = "database error";
  return guarded("list_runs", failed, [&] {
    std::lock_guard lock(mutex_);
    std::string sql = std::string("SELECT ") + kRunColumns + " FROM runs WHERE 1";
    if (status) sql += " AND status = :status";
    if (after) sql += " AND id < :after";
    sql += " ORDER BY id DESC LIMIT :limit";
    SQLite::Statement st(*db_, sql);
    if (status) st.bind(":status", to_string(*status));
    if (after) st.bind(":after", *after);
    st.bind(":limit", n + 1);  // one extra row tells whether another page exists
    RunPage page;
    while (st.executeStep()) {
      if (static_cast<int>(page.runs.size()) == n) {
        page.next_page_token = base64url_encode(page.runs.back().id);
        break;
      }
      page.runs.push_back(read_run(st));
    }
    for (RunRecord& r : page.runs) r.vehicles = load_vehicles(r.id);
    return page;
  });
}

bool RunStore::delete_run(const std::string& id) {
  return guarded("delete_run", false, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, "DELETE FROM runs WHERE id = ?");  // cascades (foreign_keys=ON)
    st.bind(1, id);
    return st.exec() == 1;
  });
}

int RunStore::mark_unfinished_runs_aborted() {
  return guarded("mark_unfinished_runs_aborted", -1, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "UPDATE runs SET status = 'aborted', ended_at_ms = ?1, "
                         "error = CASE WHEN error IS NULL THEN '' ELSE error || '; ' END || "
                         "'agv-station stopped while the run was ' || status "
                         "WHERE status IN ('queued', 'running')");
    st.bind(1, static_cast<std::int64_t>(wall_ms()));
    return st.exec();
  });
}

bool RunStore::for_each_sample(const SampleQuery& q, const SampleCallback& callback,
                               std::string* error) {
  try {
    // A connection of its own: WAL lets this read run beside the writer, and a slow consumer
    // (a network client) does not hold the store's mutex.
    auto db = open_connection(path_, SQLite::OPEN_READWRITE, options_.busy_timeout_ms);
    std::string sql = "SELECT " + sample_columns() + " FROM samples WHERE run_id = :run";
    if (q.vehicle_id) sql += " AND vehicle_id = :vehicle";
    if (q.from_s) sql += " AND t_s >= :from";
    if (q.to_s) sql += " AND t_s <= :to";
    // Both indexes end in t_s and (implicitly) rowid, so this order needs no sort.
    sql += " ORDER BY t_s, rowid";
    SQLite::Statement st(*db, sql);
    st.bind(":run", q.run_id);
    if (q.vehicle_id) st.bind(":vehicle", *q.vehicle_id);
    if (q.from_s) st.bind(":from", *q.from_s);
    if (q.to_s) st.bind(":to", *q.to_s);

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

EventPage RunStore::list_events(const std::string& run_id, int page_size,
                                const std::string& page_token) {
  // Token: base64url("<run id>#<last seq>"); the run id in it catches a token from another run.
  std::int64_t after = 0;
  if (!page_token.empty()) {
    const std::optional<std::string> raw = base64url_decode(page_token);
    const std::size_t hash = raw ? raw->rfind('#') : std::string::npos;
    bool ok = hash != std::string::npos && raw->substr(0, hash) == run_id &&
              hash + 1 < raw->size() && raw->size() - hash <= 19;
    if (ok) {
      for (std::size_t i = hash + 1; i < raw->size(); ++i) {
        const char c = (*raw)[i];
        if (c < '0' || c > '9') {
          ok = false;
          break;
        }
        after = after * 10 + (c - '0');
      }
    }
    if (!ok) return EventPage{{}, {}, "invalid page_token"};
  }
  const int n = clamp_page(page_size);
  EventPage failed;
  failed.error = "database error";
  return guarded("list_events", failed, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "SELECT seq, t_s, kind, vehicle_id, other, detail FROM events "
                         "WHERE run_id = ? AND seq > ? ORDER BY seq LIMIT ?");
    st.bind(1, run_id);
    st.bind(2, static_cast<std::int64_t>(after));
    st.bind(3, n + 1);
    EventPage page;
    while (st.executeStep()) {
      if (static_cast<int>(page.events.size()) == n) {
        page.next_page_token =
            base64url_encode(run_id + "#" + std::to_string(page.events.back().seq));
        break;
      }
      EventRow e;
      e.run_id = run_id;
      e.seq = st.getColumn(0).getInt64();
      e.t_s = st.getColumn(1).getDouble();
      e.kind = st.getColumn(2).getString();
      e.vehicle_id = st.getColumn(3).getString();  // NULL reads as ""
      e.other = st.getColumn(4).getString();
      e.detail = st.getColumn(5).getString();
      page.events.push_back(std::move(e));
    }
    return page;
  });
}

// --- missions -----------------------------------------------------------------------------------

namespace {
constexpr const char* kMissionColumns = "id, name, definition_json, created_at_ms, updated_at_ms";
MissionRecord read_mission(const SQLite::Statement& st) {
  return {st.getColumn(0).getString(), st.getColumn(1).getString(), parse_json(st, 2),
          st.getColumn(3).getInt64(), st.getColumn(4).getInt64()};
}
}  // namespace

std::optional<MissionRecord> RunStore::create_mission(const std::string& name,
                                                      const nlohmann::json& definition) {
  return guarded("create_mission", std::optional<MissionRecord>{},
                 [&]() -> std::optional<MissionRecord> {
                   MissionRecord m{{}, name, definition, wall_ms(), 0};
                   m.updated_at_ms = m.created_at_ms;
                   const std::string text = definition.dump();
                   std::lock_guard lock(mutex_);
                   m.id = new_id('m');
                   SQLite::Statement st(*db_, std::string("INSERT INTO missions (") +
                                                  kMissionColumns + ") VALUES (?, ?, ?, ?, ?)");
                   st.bind(1, m.id);
                   st.bind(2, m.name);
                   st.bind(3, text);
                   st.bind(4, static_cast<std::int64_t>(m.created_at_ms));
                   st.bind(5, static_cast<std::int64_t>(m.updated_at_ms));
                   st.exec();
                   return m;
                 });
}

std::optional<MissionRecord> RunStore::get_mission(const std::string& id) {
  return guarded(
      "get_mission", std::optional<MissionRecord>{}, [&]() -> std::optional<MissionRecord> {
        std::lock_guard lock(mutex_);
        SQLite::Statement st(
            *db_, std::string("SELECT ") + kMissionColumns + " FROM missions WHERE id = ?");
        st.bind(1, id);
        if (!st.executeStep()) return std::nullopt;
        return read_mission(st);
      });
}

std::vector<MissionRecord> RunStore::list_missions() {
  return guarded("list_missions", std::vector<MissionRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(
        *db_, std::string("SELECT ") + kMissionColumns + " FROM missions ORDER BY id DESC");
    std::vector<MissionRecord> out;
    while (st.executeStep()) out.push_back(read_mission(st));
    return out;
  });
}

bool RunStore::update_mission(const std::string& id, const std::string& name,
                              const nlohmann::json& definition) {
  return guarded("update_mission", false, [&] {
    const std::string text = definition.dump();
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "UPDATE missions SET name = ?, definition_json = ?, "
                         "updated_at_ms = ? WHERE id = ?");
    st.bind(1, name);
    st.bind(2, text);
    st.bind(3, static_cast<std::int64_t>(wall_ms()));
    st.bind(4, id);
    return st.exec() == 1;
  });
}

bool RunStore::delete_mission(const std::string& id) {
  return guarded("delete_mission", false, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, "DELETE FROM missions WHERE id = ?");
    st.bind(1, id);
    return st.exec() == 1;
  });
}

// --- scenarios ----------------------------------------------------------------------------------

bool RunStore::put_scenario(const std::string& name, const nlohmann::json& definition) {
  if (name.empty()) return false;
  return guarded("put_scenario", false, [&] {
    const std::string text = definition.dump();
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "INSERT INTO scenarios (name, definition_json, updated_at_ms) "
                         "VALUES (?, ?, ?) ON CONFLICT (name) DO UPDATE SET "
                         "definition_json = excluded.definition_json, "
                         "updated_at_ms = excluded.updated_at_ms");
    st.bind(1, name);
    st.bind(2, text);
    st.bind(3, static_cast<std::int64_t>(wall_ms()));
    return st.exec() == 1;
  });
}

std::optional<ScenarioRecord> RunStore::get_scenario(const std::string& name) {
  return guarded(
      "get_scenario", std::optional<ScenarioRecord>{}, [&]() -> std::optional<ScenarioRecord> {
        std::lock_guard lock(mutex_);
        SQLite::Statement st(*db_,
                             "SELECT name, definition_json, updated_at_ms FROM scenarios "
                             "WHERE name = ?");
        st.bind(1, name);
        if (!st.executeStep()) return std::nullopt;
        return ScenarioRecord{st.getColumn(0).getString(), parse_json(st, 1),
                              st.getColumn(2).getInt64()};
      });
}

std::vector<ScenarioRecord> RunStore::list_scenarios() {
  return guarded("list_scenarios", std::vector<ScenarioRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "SELECT name, definition_json, updated_at_ms FROM scenarios "
                         "ORDER BY name");
    std::vector<ScenarioRecord> out;
    while (st.executeStep()) {
      out.push_back({st.getColumn(0).getString(), parse_json(st, 1), st.getColumn(2).getInt64()});
    }
    return out;
  });
}

bool RunStore::delete_scenario(const std::string& name) {
  return guarded("delete_scenario", false, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, "DELETE FROM scenarios WHERE name = ?");
    st.bind(1, name);
    return st.exec() == 1;
  });
}

// --- grids --------------------------------------------------------------------------------------

bool RunStore::store_grid(const GridRecord& g) {
  if (!(g.resolution_m > 0.0) || g.width <= 0 || g.height <= 0 || g.encoding.empty() ||
      g.cells.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return false;
  }
  return guarded("store_grid", false, [&] {
    std::lock_guard lock(mutex_);
    // One IMMEDIATE transaction: the write lock is taken first (waiting up to busy_timeout for the
    // sample writer's connection). A read (the check) followed by a write in autocommit mode
    // would upgrade a WAL read snapshot, which fails at once with SQLITE_BUSY, busy handler or
    // not, whenever the writer committed in between (seen under ASan: "database is locked").
    SQLite::Transaction txn(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement chk(*db_, "SELECT 1 FROM runs WHERE id = ?");
    chk.bind(1, g.run_id);
    if (!chk.executeStep()) return false;  // unknown run: a caller error, not a database error
    chk.reset();
    SQLite::Statement st(*db_,
                         "INSERT INTO run_grids (run_id, resolution_m, origin_x_m, origin_y_m, "
                         "width, height, encoding, cells, stored_at_ms) "
                         "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (run_id) DO UPDATE SET "
                         "resolution_m = excluded.resolution_m, origin_x_m = excluded.origin_x_m, "
                         "origin_y_m = excluded.origin_y_m, width = excluded.width, "
                         "height = excluded.height, encoding = excluded.encoding, "
                         "cells = excluded.cells, stored_at_ms = excluded.stored_at_ms");
    st.bind(1, g.run_id);
    st.bind(2, g.resolution_m);
    st.bind(3, g.origin_x_m);
    st.bind(4, g.origin_y_m);
    st.bind(5, g.width);
    st.bind(6, g.height);
    st.bind(7, g.encoding);
    // An empty vector's data() may be null, which SQLite would store as NULL, not an empty blob.
    static const std::uint8_t kEmpty = 0;
    st.bindNoCopy(8, g.cells.empty() ? &kEmpty : g.cells.data(), static_cast<int>(g.cells.size()));
    st.bind(9, static_cast<std::int64_t>(wall_ms()));
    const bool ok = st.exec() == 1;
    txn.commit();
    return ok;
  });
}

std::optional<GridRecord> RunStore::get_grid(const std::string& run_id) {
  return guarded("get_grid", std::optional<GridRecord>{}, [&]() -> std::optional<GridRecord> {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "SELECT resolution_m, origin_x_m, origin_y_m, width, height, encoding, "
                         "cells, stored_at_ms FROM run_grids WHERE run_id = ?");
    st.bind(1, run_id);
    if (!st.executeStep()) return std::nullopt;
    GridRecord g;
    g.run_id = run_id;
    g.resolution_m = st.getColumn(0).getDouble();
    g.origin_x_m = st.getColumn(1).getDouble();
    g.origin_y_m = st.getColumn(2).getDouble();
    g.width = st.getColumn(3).getInt();
    g.height = st.getColumn(4).getInt();
    g.encoding = st.getColumn(5).getString();
    const SQLite::Column cells = st.getColumn(6);
    const auto* p = static_cast<const std::uint8_t*>(cells.getBlob());
    const int size = cells.getBytes();
    if (p && size > 0) g.cells.assign(p, p + size);
    g.stored_at_ms = st.getColumn(7).getInt64();
    return g;
  });
}

// --- SampleWriter -------------------------------------------------------------------------------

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
