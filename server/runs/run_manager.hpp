#pragma once
// The run manager: owns the scenario registry and the simulation thread. A dispatched mission
// runs on that thread in real time × speed; after every step the thread publishes an immutable
// Snapshot (the network only ever reads snapshots, so nothing it does can stall the sim) and
// enqueues every vehicle's sample and every event into the SampleWriter. No sockets here.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/link/fleet.hpp"
#include "server/store/run_store.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "sim/simulator.hpp"

namespace agv {

/// The live occupancy grid, quantised: one byte per cell (certainty × 255, rounded), row-major.
struct GridSnapshot {
  std::uint64_t revision = 0;  ///< OccupancyGrid::revision() it was taken at (the ETag)
  std::string run_id;          ///< "" = the idle scenario's empty grid
  double resolution_m = 0.05;
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> cells;
};

/// One vehicle's VFH+ histograms after the last step.
struct VfhSnapshot {
  std::string vehicle_id;
  std::optional<double> steering_rad;
  double target_rad = 0.0;
  std::vector<double> polar;
  std::vector<std::uint8_t> binary;
  std::vector<std::uint8_t> masked;
  /// The vehicle's last lidar scan: beam k at angle scan_angle_min_rad + k × scan_angle_step_rad
  /// (robot frame, as sim/lidar.cpp lays the beams out), range in m, NaN = no return.
  std::vector<float> scan_ranges;
  double scan_angle_min_rad = 0.0;
  double scan_angle_step_rad = 0.0;
  double scan_range_max_m = 0.0;
};

/// One world shown in a Snapshot: an active run (or the idle scenario, run_id ""). Its vehicles
/// are Snapshot::vehicles[first_vehicle, first_vehicle + vehicle_count).
struct RunView {
  std::string run_id;
  std::string status;  ///< "idle" or the run's status
  std::string scenario;
  double sim_time_s = 0.0;
  bool paused = false;
  std::size_t first_vehicle = 0;
  std::size_t vehicle_count = 0;
};

/// What the worlds look like after one step (or idle). Immutable once published. Each run
/// simulates its own world (its scenario); several runs on disjoint vehicle sets are shown
/// together: `runs` lists them (oldest first) and the scalar fields below are the newest
/// active run's (or, with none active, the last one that ended, or the idle scenario).
struct Snapshot {
  std::uint64_t seq = 0;              ///< publish counter, strictly increasing
  std::string run_id;                 ///< "" when idle
  std::string run_status;             ///< "idle" or the run's status
  std::string scenario;
  double sim_time_s = 0.0;
  std::int64_t wall_ms = 0;           ///< unix ms of the publish
  std::vector<VehicleState> vehicles;
  std::vector<VfhSnapshot> vfh;       ///< empty when idle
  std::shared_ptr<const GridSnapshot> grid;
  /// The run is paused by the watchdog (a vehicle lost) until the operator resumes or cancels.
  bool paused = false;
  /// What the Fleet knows about the external vehicles (source != sim) at the publish.
  std::vector<ExternalVehicleStatus> external;
  /// The worlds shown (at least one: the idle scenario when nothing ran yet).
  std::vector<RunView> runs;
  /// The run of vehicles[i] ("" = the idle scenario); nullptr when i is out of range.
  const RunView* run_of_vehicle(std::size_t i) const;
};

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

struct RunManagerOptions {
  std::string default_scenario_path;     ///< shown idle at start; its name is the default
  std::string scenario_dir;              ///< every *.json here is registered too ("" = none)
  double speed = 1.0;                    ///< real time × speed; 0 = as fast as possible
  std::size_t event_ring = 4096;         ///< live events kept for the stream
  /// The external vehicles' table (server/link/fleet.hpp); nullptr = simulation only (a run with
  /// external vehicles then fails at engagement). Not owned; must outlive the manager.
  Fleet* fleet = nullptr;
  double engage_timeout_s = 5.0;         ///< per run: every external vehicle engaged and heard within
  double command_period_s = 0.1;         ///< control mode: a command at least this often (>= 10 Hz)
  double stop_period_s = 0.1;            ///< paused: stop repeated this often (>= 10 Hz)
  double max_step_s = 0.2;               ///< real-time runs: a longer gap is stepped as this (see docs)
  /// Runs at once (each on its own thread, on disjoint vehicle sets); one more → conflict.
  std::size_t max_active_runs = 4;
};

/// Outcome of a resumption request (POST /runs/{id}/resumption).
struct ResumeResult {
  enum class Kind { accepted, not_active, not_paused, still_lost } kind = Kind::not_active;
  std::string detail;
};

/// Outcome of a dispatch request.
struct DispatchResult {
  enum class Kind { started, existing, invalid, not_found, conflict, error } kind = Kind::error;
  std::optional<RunRecord> run;
  std::vector<ScenarioProblem> problems;  ///< invalid: paths rooted at the request body
  std::string detail;
};

class RunManager {
 public:
  /// Loads the scenarios; false + *error when the default scenario is unusable.
  static std::unique_ptr<RunManager> create(const RunManagerOptions& options, RunStore& store,
                                            SampleWriter& writer, std::string* error);
  ~RunManager();  ///< stop()
  RunManager(const RunManager&) = delete;
  RunManager& operator=(const RunManager&) = delete;

  /// Latest published snapshot (never null).
  std::shared_ptr<const Snapshot> snapshot() const;
  /// Live events with id > after (at most `max`); *gap = how many were already overwritten.
  std::vector<LiveEvent> events_since(std::uint64_t after, std::size_t max = 1024,
                                      std::uint64_t* gap = nullptr) const;
  std::uint64_t last_event_id() const;

  // Scenario registry (files + database).
  std::vector<std::string> scenario_names() const;
  std::optional<Scenario> scenario(const std::string& name) const;
  const std::string& default_scenario() const { return default_scenario_; }
  /// Validates and stores (database + registry); problems when invalid.
  std::vector<ScenarioProblem> put_scenario(const std::string& name, const nlohmann::json& doc);

  /// Validates a mission definition (the REST body): `scenario` (name, default: the default
  /// scenario), `seed`, `params` (overrides), `name`, `description`, and the keys of a scenario's
  /// "mission" block. Problem paths are JSON Pointers into `mission`, prefixed with `prefix`.
  ScenarioLoad resolve_mission(const nlohmann::json& mission, const std::string& prefix) const;

  /// Dispatch of an inline mission / a stored run's config again.
  DispatchResult dispatch(const nlohmann::json& mission, const std::string& pointer_prefix,
                          const std::optional<std::string>& idempotency_key);
  DispatchResult rerun(const std::string& run_id, const std::optional<std::string>& idempotency_key);
  /// Asks an active run to stop as canceled. False when `run_id` is not active.
  bool cancel(const std::string& run_id);
  /// The newest active run (nullopt: none).
  std::optional<std::string> active_run() const;
  /// Every active run, oldest first.
  std::vector<std::string> active_runs() const;
  /// The live grid of an active run (nullptr when `run_id` is not active).
  std::shared_ptr<const GridSnapshot> live_grid(const std::string& run_id) const;
  /// True while `run_id` is active and the watchdog holds it paused.
  bool paused(const std::string& run_id) const;
  /// Resumes a paused run: refused (still_lost, naming the vehicle) while a vehicle is lost.
  ResumeResult resume(const std::string& run_id);
  Fleet* fleet() const { return options_.fleet; }

  /// Ends every active run as aborted (flushing its samples) and joins the threads. Idempotent.
  void stop();

  std::uint64_t samples_dropped() const;
  double speed() const { return options_.speed; }

 private:
  /// One active run: its claims (what a second dispatch conflicts with), its controls, its thread.
  struct ActiveRun {
    std::string id;
    std::optional<std::string> key;         ///< Idempotency-Key of its dispatch
    std::uint64_t order = 0;                ///< dispatch order (1, 2, ...): the newest is shown first
    std::vector<std::string> vehicles;      ///< every vehicle id of its scenario (its world)
    std::vector<VehicleSpec> external;      ///< its external vehicles (source != sim)
    std::vector<std::pair<std::string, std::string>> relay_edges;  ///< relay mode, (to, from)
    std::atomic<bool> cancel{false};
    std::atomic<bool> paused{false};
    std::atomic<bool> resume{false};
    std::thread thread;
    // Run thread only (real-time runs: under the loop's mutex).
    std::shared_ptr<const GridSnapshot> last_grid;
    std::int64_t last_grid_ms = 0;
    std::vector<float> grid_copy;  ///< real-time runs: the cells, copied to be quantised outside the mutex
  };
  using RunPtr = std::shared_ptr<ActiveRun>;
  RunManager(const RunManagerOptions& options, RunStore& store, SampleWriter& writer);
  DispatchResult start(Scenario scenario, nlohmann::json config, const std::optional<std::string>& key,
                       const std::optional<std::string>& rerun_of);
  /// Whether the grid shown (run.last_grid) is to be quantised again at wall time `t_ms`.
  static bool grid_refresh_due(const ActiveRun& run, const OccupancyGrid& grid, std::int64_t t_ms);
  /// Why `scenario` cannot run beside the active runs ("" = it can). job_mutex_ held.
  std::string conflict_with_active(const Scenario& scenario, RunPtr* with) const;
  void run_job(const RunPtr& run, Scenario scenario);
  /// The run leaves the active set (free for the next dispatch on its vehicles).
  void release_run(const RunPtr& run);
  /// The Fleet's registered vehicles and relay edges: the union over the active runs. job_mutex_ held.
  void update_fleet_locked();
  /// Joins the threads of runs that ended.
  void reap_finished();
  /// Engages every external vehicle and waits for it to be heard; the measured poses replace the
  /// scenario's placeholders. "" or why the run fails.
  std::string engage_external(ActiveRun& run, Scenario& scenario);
  /// The real-time loop of a run with external vehicles (woken by their poses).
  void run_real_time(Simulator& sim, ActiveRun& run, const std::function<void()>& record);
  void emit(const std::string& run_id, double t_s, const std::string& kind, const std::string& vehicle,
            const std::string& detail);
  void publish_idle(const Scenario& s);
  /// The run's world after a step; `final` = the run ended (its world stays shown until another
  /// run starts, when no other is active).
  /// `refresh_grid` false: the grid shown stays run.last_grid (a real-time run quantises it on its
  /// run thread, outside the mutex that the pose → command path takes).
  void publish(const Simulator& sim, ActiveRun& run, const std::string& status, bool with_grid, bool final = false,
               bool refresh_grid = true);
  /// snapshot_mutex_ held: composes the worlds into the published Snapshot (`fresh` = the part
  /// just built, published without a copy when it is the only world shown).
  void compose_locked(const std::shared_ptr<Snapshot>& fresh);
  void push_event(LiveEvent e);

  RunManagerOptions options_;
  RunStore& store_;
  SampleWriter& writer_;
  std::string default_scenario_;

  mutable std::mutex registry_mutex_;
  std::map<std::string, Scenario> registry_;

  mutable std::mutex snapshot_mutex_;  // guards the fields below
  std::shared_ptr<const Snapshot> snapshot_;
  std::uint64_t publish_seq_ = 0;
  std::map<std::uint64_t, std::shared_ptr<const Snapshot>> parts_;  ///< active worlds by dispatch order
  std::shared_ptr<const Snapshot> ended_part_;  ///< the idle scenario or the world that ended last

  mutable std::mutex events_mutex_;
  std::deque<LiveEvent> events_;
  std::uint64_t next_event_id_ = 1;

  mutable std::mutex job_mutex_;  // guards the fields below
  std::condition_variable job_cv_;
  std::map<std::string, RunPtr> runs_;  ///< active runs by id
  std::vector<RunPtr> finished_;        ///< ended, thread not yet joined
  std::uint64_t next_order_ = 1;
  bool stopping_ = false;
  std::atomic<bool> abort_requested_{false};
  std::atomic<bool> stopped_{false};
};

/// The grid quantised for snapshots and storage.
std::shared_ptr<GridSnapshot> quantise_grid(const OccupancyGrid& grid, const std::string& run_id);
/// The same from a view whose `certainty` points at a copy of the grid's cells.
std::shared_ptr<GridSnapshot> quantise_grid(const GridView& v, std::uint64_t revision, const std::string& run_id);
/// Run-length encoding of bytes as (count − 1, value) pairs, runs up to 256, then base64.
std::string rle_base64(const std::vector<std::uint8_t>& cells);
/// Inverse of rle_base64 (tests, clients); nullopt on malformed input.
std::optional<std::vector<std::uint8_t>> rle_base64_decode(const std::string& text);

/// The grid as REST and the stream show it (RLE + base64 cells, see docs/server.md).
nlohmann::json grid_json(const GridSnapshot& g);
/// JSON of one vehicle state (REST /vehicles and the live stream).
nlohmann::json vehicle_json(const VehicleState& v, std::int64_t last_seen_ms, const std::string& run_id);
/// The same for an external vehicle: source, link state, last seen, endpoint, engagement and
/// detail from the Fleet (`ext` null = a simulated vehicle: link "ok").
nlohmann::json vehicle_json(const VehicleState& v, std::int64_t last_seen_ms, const std::string& run_id,
                            const ExternalVehicleStatus* ext);
/// Every vehicle of a snapshot with its external status (REST /vehicles and the stream).
nlohmann::json snapshot_vehicles_json(const Snapshot& s);
/// The worlds of a snapshot (Snapshot::runs): run_id (null = idle), status, scenario, sim time,
/// paused and the ids of its vehicles.
nlohmann::json runs_json(const Snapshot& s);

}  // namespace agv
