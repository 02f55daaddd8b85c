// The runs table and its vehicles: RunStatus and its names, creating runs (ids, idempotency
// keys, reruns), moving their status, summaries, reading, listing (keyset pages) and deleting.
#include <sqlite3.h>

#include <cstdio>
#include <stdexcept>
#include <utility>

#include "control/enum_names.hpp"
#include "server/core/base64.hpp"
#include "server/core/clock.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

// --- RunStatus --------------------------------------------------------------------------------

namespace {

constexpr EnumName<RunStatus> kRunStatusNames[] = {
    {RunStatus::queued, "queued"},       {RunStatus::running, "running"},
    {RunStatus::succeeded, "succeeded"}, {RunStatus::failed, "failed"},
    {RunStatus::canceled, "canceled"},   {RunStatus::aborted, "aborted"}};

}  // namespace

const char* to_string(RunStatus s) { return enum_name(kRunStatusNames, s, "aborted"); }

std::optional<RunStatus> parse_run_status(std::string_view s) {
  return enum_parse(kRunStatusNames, s);
}

bool is_terminal(RunStatus s) { return s != RunStatus::queued && s != RunStatus::running; }

// --- rows ---------------------------------------------------------------------------------------

namespace store_detail {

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

}  // namespace store_detail

namespace {

bool looks_like_id(std::string_view id, char prefix) {
  if (id.size() < 3 || id.size() > 64 || id[0] != prefix || id[1] != '-') return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || c == '-';
  });
}

std::vector<RunVehicle> load_vehicles(SQLite::Database& db, const std::string& run_id) {
  SQLite::Statement st(db,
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

/// The run whose `column` (id or idempotency_key) is `value`, with its vehicles.
std::optional<RunRecord> select_run(SQLite::Database& db, const char* column,
                                    const std::string& value) {
  std::optional<RunRecord> r =
      select_one(db, std::string("SELECT ") + kRunColumns + " FROM runs WHERE " + column + " = ?",
                 value, read_run);
  if (r) r->vehicles = load_vehicles(db, r->id);
  return r;
}

bool run_exists(SQLite::Database& db, const std::string& id) {
  SQLite::Statement st(db, "SELECT 1 FROM runs WHERE id = ?");
  st.bind(1, id);
  return st.executeStep();
}

/// The id of a new run from a fresh id: the id carries the creation time, so a run created at a
/// given time (imports, tests) keeps the fresh id's random tail behind that time.
std::string run_id_at(std::string fresh, const std::optional<std::int64_t>& created_at_ms) {
  if (!created_at_ms) return fresh;
  char buf[24];
  std::snprintf(buf, sizeof buf, "r-%013lld-", static_cast<long long>(*created_at_ms));
  return buf + fresh.substr(fresh.size() - 8);
}

/// Inserts the run row; false (nothing written) when its idempotency key is taken.
bool insert_run_row(SQLite::Database& db, const std::string& id, const NewRun& run,
                    std::int64_t created, const std::string& config) {
  std::optional<std::int64_t> started;  // a run created running or final started then
  std::optional<std::int64_t> ended;    // and a run created final ended then
  if (run.status != RunStatus::queued) started = created;
  if (is_terminal(run.status)) ended = created;
  return exec(db,
              "INSERT INTO runs (id, status, created_at_ms, started_at_ms, ended_at_ms, "
              "config_json, rerun_of, idempotency_key) VALUES (?, ?, ?, ?, ?, ?, ?, ?) "
              "ON CONFLICT (idempotency_key) DO NOTHING",
              id, to_string(run.status), created, started, ended, config, run.rerun_of,
              run.idempotency_key) != 0;
}

void insert_vehicles(SQLite::Database& db, const std::string& run_id,
                     const std::vector<RunVehicle>& vehicles) {
  SQLite::Statement st(db,
                       "INSERT INTO run_vehicles (run_id, vehicle_id, role, source) "
                       "VALUES (?, ?, ?, ?)");
  for (const RunVehicle& v : vehicles) {
    bind_all(st, run_id, v.vehicle_id, v.role, v.source);
    st.exec();
    st.reset();
  }
}

/// One attempt at creating `run` under `id`, in one transaction. Throws SQLite::Exception on a
/// constraint (taken id, unknown rerun_of, repeated vehicle id) with nothing written.
CreatedRun insert_run(SQLite::Database& db, const std::string& id, const NewRun& run,
                      std::int64_t created, const std::string& config) {
  SQLite::Transaction txn(db, SQLite::TransactionBehavior::IMMEDIATE);
  if (!insert_run_row(db, id, run, created, config)) {  // the key is taken: hand back that run
    std::optional<RunRecord> earlier = select_run(db, "idempotency_key", *run.idempotency_key);
    if (!earlier) throw std::runtime_error("idempotency key vanished");
    return CreatedRun{std::move(*earlier), true, {}};  // the transaction wrote nothing
  }
  insert_vehicles(db, id, run.vehicles);
  txn.commit();
  std::optional<RunRecord> fresh = select_run(db, "id", id);
  if (!fresh) throw std::runtime_error("new run vanished");
  return CreatedRun{std::move(*fresh), false, {}};
}

/// What a caller is told about a constraint failure of insert_run; "" for any other error.
std::string constraint_error(const SQLite::Exception& e, const NewRun& run) {
  if (e.getExtendedErrorCode() == SQLITE_CONSTRAINT_FOREIGNKEY)
    return "rerun_of: no run '" + run.rerun_of.value_or("") + "'";
  if (e.getExtendedErrorCode() == SQLITE_CONSTRAINT_PRIMARYKEY)
    return "vehicle ids of a run must be unique";
  return "";
}

}  // namespace

// --- RunStore: runs -----------------------------------------------------------------------------

CreatedRun RunStore::create_run(const NewRun& run) {
  CreatedRun fail;
  auto result =
      guarded("create_run", std::optional<CreatedRun>{}, [&]() -> std::optional<CreatedRun> {
        std::lock_guard lock(mutex_);
        const std::string config = run.config.dump();
        const std::int64_t created = run.created_at_ms.value_or(wall_ms());
        for (int attempt = 0;; ++attempt) {
          const std::string id = run_id_at(new_id('r'), run.created_at_ms);
          try {
            return insert_run(*db_, id, run, created, config);
          } catch (const SQLite::Exception& e) {
            // Two ids from the same millisecond and the same 32 random bits: try another.
            if (e.getExtendedErrorCode() == SQLITE_CONSTRAINT_PRIMARYKEY && attempt < 3 &&
                run_exists(*db_, id)) {
              continue;
            }
            fail.error = constraint_error(e, run);
            if (!fail.error.empty()) return std::nullopt;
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
    std::optional<std::int64_t> started = update.started_at_ms;
    if (!started && update.status == RunStatus::running) started = now;
    std::optional<std::int64_t> ended = update.ended_at_ms;
    if (!ended && is_terminal(update.status)) ended = now;
    return exec(*db_,
                std::string("UPDATE runs SET status = ?1, "
                            "started_at_ms = COALESCE(?2, started_at_ms), "
                            "ended_at_ms = COALESCE(?3, ended_at_ms), "
                            "error = COALESCE(?4, error) "
                            "WHERE id = ?5 AND status IN ") +
                    from,
                to_string(update.status), started, ended, update.error, id) == 1;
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
  return guarded("get_run", std::optional<RunRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_run(*db_, "id", id);
  });
}

Result<RunPage> RunStore::list_runs(int page_size, const std::string& page_token,
                                    std::optional<RunStatus> status) {
  // Keyset pagination on the id (which starts with the creation time): the token is the last
  // id of the page, base64url-encoded so that clients treat it as opaque. Stable under inserts
  // and deletes, unlike OFFSET.
  std::optional<std::string> after;
  if (!page_token.empty()) {
    after = base64url_decode(page_token);
    if (!after || !looks_like_id(*after, 'r')) return store_detail::bad_page_token();
  }
  const int n = clamp_page(page_size);
  return guarded<Result<RunPage>>("list_runs", store_detail::database_error(), [&] {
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
    for (RunRecord& r : page.runs) r.vehicles = load_vehicles(*db_, r.id);
    return page;
  });
}

bool RunStore::delete_run(const std::string& id) {
  return guarded("delete_run", false, [&] {
    std::lock_guard lock(mutex_);
    return exec(*db_, "DELETE FROM runs WHERE id = ?", id) == 1;  // cascades (foreign_keys=ON)
  });
}

int RunStore::mark_unfinished_runs_aborted() {
  return guarded("mark_unfinished_runs_aborted", -1, [&] {
    std::lock_guard lock(mutex_);
    return exec(*db_,
                "UPDATE runs SET status = 'aborted', ended_at_ms = ?1, "
                "error = CASE WHEN error IS NULL THEN '' ELSE error || '; ' END || "
                "'agv-station stopped while the run was ' || status "
                "WHERE status IN ('queued', 'running')",
                wall_ms());
  });
}

}  // namespace agv
