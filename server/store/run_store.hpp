#pragma once
// The run store: SQLite database of runs, their samples, events and final grids, plus saved
// missions and scenarios (schema: migrations/, choices: docs/storage.md).
//
// Two classes, two connections:
//  - RunStore: the request-side API (create/list/get/delete runs, missions, scenarios, grids,
//    streaming reads). Thread-safe; calls are serialised on one connection, except
//    for_each_sample, which streams on a connection of its own so a slow reader does not hold
//    up other calls.
//  - SampleWriter: the one writer of samples and events, on its own thread and connection; the
//    simulation thread enqueues rows without waiting for the disk.
// Neither throws out of its API: SQLite errors are caught at the boundary, logged, counted and
// reported as false / nullopt / an error string.
//
// The sources: store_database.cpp (connections, migrations, opening), store_runs.cpp (runs),
// store_catalog.cpp (missions, scenarios, grids), store_maps.cpp (site maps), store_zones.cpp
// (zones), store_alarms.cpp (alarms), store_samples.cpp (sample and event rows and their reads),
// sample_writer.cpp; store_detail.hpp holds what they share.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/alarms/alarm.hpp"
#include "server/core/result.hpp"
#include "server/store/migrations.hpp"
#include "server/telemetry/sample.hpp"

namespace SQLite {
class Database;
}

namespace agv {

enum class RunStatus { queued, running, succeeded, failed, canceled, aborted };

const char* to_string(RunStatus s);
std::optional<RunStatus> parse_run_status(std::string_view s);
/// succeeded, failed, canceled and aborted are final: set_status never leaves them.
bool is_terminal(RunStatus s);

/// One vehicle taking part in a run.
struct RunVehicle {
  std::string vehicle_id;
  std::string role;    ///< e.g. "leader", "follower"
  std::string source;  ///< e.g. "sim", "udp"
  bool operator==(const RunVehicle&) const = default;
};

struct NewRun {
  nlohmann::json config;  ///< full snapshot (scenario, mission, params, seed, version)
  std::optional<std::string> idempotency_key;  ///< same key again → the run created the first time
  std::optional<std::string> rerun_of;         ///< id of the run this one repeats (must exist)
  std::vector<RunVehicle> vehicles;
  RunStatus status = RunStatus::queued;
  std::optional<std::int64_t> created_at_ms;  ///< unix ms; now when unset (set for imports, tests)
};

struct RunRecord {
  std::string id;  ///< "r-" + 13-digit creation ms + "-" + 8 hex
  RunStatus status = RunStatus::queued;
  std::int64_t created_at_ms = 0;  ///< unix epoch ms, UTC
  std::optional<std::int64_t> started_at_ms;
  std::optional<std::int64_t> ended_at_ms;
  nlohmann::json config;
  nlohmann::json summary;  ///< null until set_summary
  std::optional<std::string> rerun_of;
  std::optional<std::string> idempotency_key;
  std::optional<std::string> state_hash;
  std::optional<std::string> error;
  std::vector<RunVehicle> vehicles;  ///< ordered by vehicle_id
};

struct CreatedRun {
  RunRecord run;
  bool existing = false;  ///< true: the idempotency key was known; `run` is the earlier run
  std::string error;      ///< non-empty: nothing was created and `run` is empty
  bool ok() const { return error.empty(); }
};

struct StatusUpdate {
  RunStatus status = RunStatus::running;
  std::optional<std::string> error;           ///< stored when set (kept otherwise)
  std::optional<std::int64_t> started_at_ms;  ///< default: now, when moving to running
  std::optional<std::int64_t> ended_at_ms;    ///< default: now, when moving to a final status
};

struct RunPage {
  std::vector<RunRecord> runs;  ///< newest first
  std::string next_page_token;  ///< empty: no more pages
};

struct EventRow {
  std::string run_id;
  double t_s = 0.0;
  std::string kind;
  std::string vehicle_id;  ///< empty ↔ NULL in the database
  std::string other;       ///< empty ↔ NULL
  std::string detail;      ///< empty ↔ NULL
  std::int64_t seq = 0;    ///< set by the store (1, 2, ... per run); ignored on enqueue
  bool operator==(const EventRow&) const = default;
};

struct EventPage {
  std::vector<EventRow> events;  ///< ascending seq
  std::string next_page_token;   ///< empty: no more pages
};

struct SampleQuery {
  std::string run_id;
  std::optional<std::string> vehicle_id;  ///< only this vehicle
  std::optional<double> from_s;           ///< t_s >= from_s
  std::optional<double> to_s;             ///< t_s <= to_s
  /// 0 = every row. Otherwise at most this many rows per second per vehicle: a row is passed
  /// on when at least 1/max_rate_hz (less 1 µs for rounding) has passed since that vehicle's
  /// last row passed on.
  double max_rate_hz = 0.0;
};

struct MissionRecord {
  std::string id;  ///< "m-" + 13-digit creation ms + "-" + 8 hex
  std::string name;
  nlohmann::json definition;
  std::int64_t created_at_ms = 0;
  std::int64_t updated_at_ms = 0;
};

struct ScenarioRecord {
  std::string name;
  nlohmann::json definition;
  std::int64_t updated_at_ms = 0;
};

/// A site map as uploaded: the map_server YAML text, the image bytes it names, and the facts a
/// list shows without decoding.
struct MapRecord {
  std::string name;
  std::string yaml;                 ///< empty in a list
  std::vector<std::uint8_t> image;  ///< empty in a list
  std::size_t image_bytes = 0;      ///< the image's size, also in a list
  int width = 0;                    ///< cells along x
  int height = 0;                   ///< cells along y
  double resolution_m = 0.0;
  double origin_x_m = 0.0;  ///< world x of the lower-left corner of cell (0, 0)
  double origin_y_m = 0.0;
  std::int64_t updated_at_ms = 0;
};

/// An operator zone (migrations/0004_zones.sql): its name, the scenario it belongs to and its
/// definition as the API validated it (server/scenario/zone_json.hpp).
struct ZoneRecord {
  std::string name;
  std::string scenario;
  nlohmann::json definition;
  std::int64_t updated_at_ms = 0;
};

/// A run's final occupancy grid. The store does not interpret `cells`; `encoding` says how to.
struct GridRecord {
  std::string run_id;
  double resolution_m = 0.05;
  double origin_x_m = 0.0;  ///< world x of the lower-left corner of cell (0, 0)
  double origin_y_m = 0.0;
  int width = 0;         ///< cells along x
  int height = 0;        ///< cells along y
  std::string encoding;  ///< e.g. "u8-certainty": one byte per cell, row-major, 255 = 1.0
  std::vector<std::uint8_t> cells;
  std::int64_t stored_at_ms = 0;  ///< set by the store
};

/// Which alarms a listing shows (GET /alarms?state=): active = the condition holds and nobody
/// acknowledged it; acknowledged = the condition holds, acknowledged; cleared = the condition is
/// over (acknowledged or not); open = not yet both cleared and acknowledged.
enum class AlarmFilter { any, active, acknowledged, cleared, open };
std::optional<AlarmFilter> parse_alarm_filter(std::string_view s);

struct AlarmPage {
  std::vector<AlarmRecord> alarms;  ///< newest first
  std::string next_page_token;      ///< empty: no more pages
};

/// Settings read back from a live connection (health checks, tests).
struct ConnectionSettings {
  std::string journal_mode;  ///< "wal"
  int synchronous = -1;      ///< 1 = NORMAL
  bool foreign_keys = false;
  int busy_timeout_ms = -1;
};

struct StoreOptions {
  int busy_timeout_ms = 5000;  ///< how long a statement waits for the other connection's lock
  /// Migrations to apply; empty = the embedded ones. Tests pass their own.
  std::span<const Migration> migrations;
  /// Where errors are logged; default: one line on stderr.
  std::function<void(const std::string&)> log;
};

using SampleCallback = std::function<bool(const SampleRow&)>;  ///< return false to stop

class RunStore {
 public:
  /// Opens (creating if needed) the database file and brings its schema up to date. Returns
  /// null and sets *error when the file cannot be opened, a migration fails (nothing of it is
  /// kept) or the file's schema is newer than this binary knows.
  static std::unique_ptr<RunStore> open(const std::string& path, std::string* error,
                                        const StoreOptions& options = {});
  ~RunStore();
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;

  int schema_version();  ///< PRAGMA user_version; -1 on error
  ConnectionSettings connection_settings();
  const std::string& path() const { return path_; }

  CreatedRun create_run(const NewRun& run);
  /// Moves a run to update.status. Allowed: queued → running | any final status;
  /// running → any final status. Returns false for an unknown id or any other move.
  bool set_status(const std::string& id, const StatusUpdate& update);
  bool set_status(const std::string& id, RunStatus status,
                  std::optional<std::string> error = std::nullopt);
  bool set_summary(const std::string& id, const nlohmann::json& summary,
                   const std::string& state_hash);
  std::optional<RunRecord> get_run(const std::string& id);
  /// Newest first. page_size is clamped to 1..500; page_token is "" or a next_page_token from
  /// an earlier call with the same status filter. Problems: bad_request (a page_token that is not
  /// one of ours), unavailable (a database error).
  Result<RunPage> list_runs(int page_size, const std::string& page_token,
                            std::optional<RunStatus> status = std::nullopt);
  bool delete_run(const std::string& id);  ///< with its vehicles, samples, events and grid
  /// Crash recovery, at startup: queued and running runs left by a previous process become
  /// aborted (ended now, with an error note). Returns how many; -1 on error.
  int mark_unfinished_runs_aborted();

  /// Streams samples ordered by t_s (then insertion order), one callback per row, without
  /// building the result in memory. Returns false on a database error (rows may already have
  /// been passed on); an unknown run streams nothing and returns true.
  bool for_each_sample(const SampleQuery& query, const SampleCallback& callback,
                       std::string* error = nullptr);
  bool for_each_sample(const std::string& run_id, std::optional<std::string> vehicle_id,
                       std::optional<double> from_s, std::optional<double> to_s, double max_rate_hz,
                       const SampleCallback& callback);
  std::int64_t count_samples(const std::string& run_id);  ///< -1 on error
  /// Ascending seq; page_size clamped to 1..500. Problems as list_runs.
  Result<EventPage> list_events(const std::string& run_id, int page_size,
                                const std::string& page_token);

  std::optional<MissionRecord> create_mission(const std::string& name,
                                              const nlohmann::json& definition);
  std::optional<MissionRecord> get_mission(const std::string& id);
  std::vector<MissionRecord> list_missions();  ///< newest first
  bool update_mission(const std::string& id, const std::string& name,
                      const nlohmann::json& definition);
  bool delete_mission(const std::string& id);

  bool put_scenario(const std::string& name, const nlohmann::json& definition);  ///< upsert
  std::optional<ScenarioRecord> get_scenario(const std::string& name);
  std::vector<ScenarioRecord> list_scenarios();  ///< by name
  bool delete_scenario(const std::string& name);

  // Site maps (store_maps.cpp), by name. A put is one transaction: nothing is half-stored.
  /// Inserts or replaces the map `m.name`; true when it was new. Problems: invalid (an empty
  /// name or image, a size that is not positive), unavailable (the database failed).
  Result<bool> put_map(const MapRecord& m);
  /// The map with its YAML and image; nullopt when none is stored under `name`.
  Result<std::optional<MapRecord>> get_map(const std::string& name);
  /// Every stored map without its YAML and image, by name.
  Result<std::vector<MapRecord>> list_maps();

  // Zones (store_zones.cpp), by name.
  bool put_zone(const std::string& name, const std::string& scenario,
                const nlohmann::json& definition);  ///< upsert
  std::optional<ZoneRecord> get_zone(const std::string& name);
  std::vector<ZoneRecord> list_zones();                             ///< by name
  std::vector<ZoneRecord> list_zones(const std::string& scenario);  ///< that scenario's, by name
  bool delete_zone(const std::string& name);

  bool store_grid(const GridRecord& grid);  ///< replaces the run's grid; false: unknown run
  std::optional<GridRecord> get_grid(const std::string& run_id);

  // Alarms (store_alarms.cpp): one row per alarm, written again at each transition.
  bool save_alarm(const AlarmRecord& alarm);  ///< insert or replace
  std::optional<AlarmRecord> get_alarm(std::int64_t id);
  /// Every alarm not yet both cleared and acknowledged, oldest first.
  std::vector<AlarmRecord> open_alarms();
  std::int64_t max_alarm_id();  ///< 0 when there is none; -1 on error
  /// Newest first; page_size clamped to 1..500; page_token "" or a next_page_token of an earlier
  /// call with the same filter.
  Result<AlarmPage> list_alarms(int page_size, const std::string& page_token,
                                AlarmFilter filter = AlarmFilter::any);

  /// The last error reported by any call ("" if none) and how many there were.
  std::string last_error() const;
  std::uint64_t error_count() const { return error_count_.load(); }

 private:
  RunStore(std::string path, StoreOptions options, std::unique_ptr<SQLite::Database> db);
  void report(const std::string& what);
  // Runs body, turning any exception into report(what: ...) and `fallback`.
  template <class R, class F>
  R guarded(const char* what, R fallback, F&& body);
  std::string new_id(char prefix);

  std::string path_;
  StoreOptions options_;
  std::mutex mutex_;  // guards db_ and rng_state_: one call at a time on the connection
  std::unique_ptr<SQLite::Database> db_;
  std::uint64_t rng_state_ = 0;
  mutable std::mutex error_mutex_;  // guards last_error_
  std::string last_error_;
  std::atomic<std::uint64_t> error_count_{0};
};

struct WriterOptions {
  std::size_t sample_capacity = std::size_t{1} << 16;  ///< queued samples; beyond: dropped
  std::size_t batch_rows = 4096;                       ///< wake the writer once this many rows wait
  std::chrono::milliseconds max_batch_delay{250};  ///< commit at least this often while rows wait
  int busy_timeout_ms = 5000;
  bool start_paused = false;                    ///< see set_paused
  std::function<void(const std::string&)> log;  ///< default: stderr
};

struct WriterStats {
  std::uint64_t samples_enqueued = 0;  ///< accepted into the queue
  std::uint64_t samples_dropped = 0;   ///< refused: queue full (or writer stopped)
  std::uint64_t samples_written = 0;   ///< committed
  std::uint64_t events_enqueued = 0;
  std::uint64_t events_written = 0;
  std::uint64_t rows_failed = 0;      ///< taken from the queue but not committed (errors)
  std::uint64_t batches = 0;          ///< committed transactions
  std::uint64_t max_event_queue = 0;  ///< high-water mark of the (unbounded) event queue
};

/// The single writer of samples and events: a thread with its own connection that commits what
/// was enqueued in batched transactions. enqueue() never waits for the disk; it only takes a
/// mutex for the time of a push_back. Samples beyond sample_capacity are dropped and counted;
/// events are never dropped (their queue is unbounded: events are rare and small).
class SampleWriter {
 public:
  static std::unique_ptr<SampleWriter> start(const std::string& path, std::string* error,
                                             const WriterOptions& options = {});
  ~SampleWriter();  ///< stop()
  SampleWriter(const SampleWriter&) = delete;
  SampleWriter& operator=(const SampleWriter&) = delete;

  bool enqueue(SampleRow row);  ///< false: dropped (counted)
  bool enqueue(EventRow row);   ///< false only after stop()
  /// Waits until every row enqueued before the call is committed or has failed. False on
  /// timeout (e.g. while paused) or after stop().
  bool flush(std::chrono::milliseconds timeout = std::chrono::seconds(30));
  /// Drains the queues, commits, closes the connection, joins the thread. Idempotent.
  void stop();
  /// Test and maintenance hook: while paused the thread takes nothing from the queues (stop()
  /// still drains them). Used by tests to fill the queue deterministically.
  void set_paused(bool paused);

  WriterStats stats() const;
  ConnectionSettings connection_settings();

 private:
  struct Impl;
  explicit SampleWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv
