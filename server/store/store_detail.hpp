#pragma once
// What the store's source files share and nobody else sees: connection setup, the error wording,
// the binding and reading helpers, the run and sample column lists, and RunStore::guarded.
// SQLiteCpp appears here and in server/store/*.cpp only; run_store.hpp has none of it.
#include <SQLiteCpp/SQLiteCpp.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/store/run_store.hpp"

namespace agv::store_detail {

/// The two ways a list call fails: a page_token that is not one of ours, a database error.
inline Problem bad_page_token() {
  return Problem::of(Problem::Kind::bad_request, "invalid page_token");
}
/// A call the database failed (the cause is logged and counted by RunStore::report): 503, the
/// station cannot do it now.
inline Problem database_error() {
  return Problem::of(Problem::Kind::unavailable, "database error");
}

/// Page sizes are clamped to 1..kMaxPageSize.
inline constexpr int kMaxPageSize = 500;
inline int clamp_page(int page_size) { return std::clamp(page_size, 1, kMaxPageSize); }

/// The log when the options name none: one line on stderr.
void default_log(const std::string& line);
/// An SQLite exception as logged and reported: its message and extended error code.
std::string describe(const SQLite::Exception& e);

/// Opens a connection to `path` with the settings every connection gets (see
/// configure_connection in store_database.cpp): WAL, synchronous NORMAL, foreign keys, busy
/// timeout.
std::unique_ptr<SQLite::Database> open_connection(const std::string& path, int flags,
                                                  int busy_timeout_ms);
ConnectionSettings read_settings(SQLite::Database& db);
int user_version(SQLite::Database& db);  ///< PRAGMA user_version: the applied schema version

// --- binding ---------------------------------------------------------------------------------

inline void bind_value(SQLite::Statement& st, int i, const std::string& v) { st.bind(i, v); }
inline void bind_value(SQLite::Statement& st, int i, const char* v) { st.bind(i, v); }
inline void bind_value(SQLite::Statement& st, int i, std::int64_t v) { st.bind(i, v); }
inline void bind_value(SQLite::Statement& st, int i, double v) { st.bind(i, v); }
inline void bind_value(SQLite::Statement& st, int i, int v) { st.bind(i, v); }
/// An optional binds its value, or NULL when it is empty.
template <class T>
void bind_value(SQLite::Statement& st, int i, const std::optional<T>& v) {
  if (v)
    bind_value(st, i, *v);
  else
    st.bind(i);
}
/// An empty string binds as NULL (the event and summary columns keep "" as NULL).
inline void bind_text_or_null(SQLite::Statement& st, int i, const std::string& v) {
  if (v.empty())
    st.bind(i);
  else
    st.bindNoCopy(i, v);
}

/// Binds args to the parameters 1..N in order.
template <class... Args>
void bind_all(SQLite::Statement& st, const Args&... args) {
  int i = 0;
  (bind_value(st, ++i, args), ...);
}

/// Prepares `sql`, binds args to its parameters 1..N and runs it; returns the rows changed.
template <class... Args>
int exec(SQLite::Database& db, const std::string& sql, const Args&... args) {
  SQLite::Statement st(db, sql);
  bind_all(st, args...);
  return st.exec();
}

// --- reading ---------------------------------------------------------------------------------

/// The first row of `sql` with `key` bound to ?1, as read(statement) makes it; nullopt for none.
template <class Read>
auto select_one(SQLite::Database& db, const std::string& sql, const std::string& key, Read read)
    -> std::optional<decltype(read(std::declval<const SQLite::Statement&>()))> {
  SQLite::Statement st(db, sql);
  st.bind(1, key);
  if (!st.executeStep()) return std::nullopt;
  return read(st);
}

/// Every row of `sql`, as read(statement) makes it.
template <class Read>
auto select_all(SQLite::Database& db, const std::string& sql, Read read)
    -> std::vector<decltype(read(std::declval<const SQLite::Statement&>()))> {
  SQLite::Statement st(db, sql);
  std::vector<decltype(read(std::declval<const SQLite::Statement&>()))> out;
  while (st.executeStep()) out.push_back(read(st));
  return out;
}

std::optional<std::string> opt_text(const SQLite::Statement& st, int i);
std::optional<std::int64_t> opt_int64(const SQLite::Statement& st, int i);
/// A BLOB column's bytes (empty for NULL or an empty blob).
std::vector<std::uint8_t> read_blob(const SQLite::Statement& st, int i);
/// A JSON column: null for NULL, and null for text that does not parse (a hand-edited file).
nlohmann::json parse_json(const SQLite::Statement& st, int i);

// --- the runs and samples tables -------------------------------------------------------------

/// The runs columns read_run expects, in its order.
inline constexpr const char* kRunColumns =
    "id, status, created_at_ms, started_at_ms, ended_at_ms, config_json, summary_json, rerun_of, "
    "idempotency_key, state_hash, error";
RunRecord read_run(const SQLite::Statement& st);  ///< without vehicles

/// The samples columns: run_id, t_s, vehicle_id, then kSampleColumns in their order.
const std::string& sample_columns();
const std::string& insert_sample_sql();  ///< INSERT of one row, parameters as sample_columns
void read_sample(const SQLite::Statement& st, SampleRow& s);  ///< from SELECT sample_columns()
void bind_sample(SQLite::Statement& st, const SampleRow& s);  ///< for insert_sample_sql()

/// INSERT of one event; seq is 1 + the run's highest so far. Parameters as bind_event.
extern const char* const kInsertEvent;
void bind_event(SQLite::Statement& st, const EventRow& e);

}  // namespace agv::store_detail

namespace agv {

template <class R, class F>
R RunStore::guarded(const char* what, R fallback, F&& body) {
  try {
    return body();
  } catch (const SQLite::Exception& e) {
    report(std::string(what) + ": " + store_detail::describe(e));
  } catch (const std::exception& e) {
    report(std::string(what) + ": " + e.what());
  }
  return fallback;
}

}  // namespace agv
