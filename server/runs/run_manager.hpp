#pragma once
// The run manager: owns the scenario registry, the active runs (each on its own thread, on
// disjoint vehicle sets), the published Snapshot and the live event log. A dispatched mission runs
// on its thread (server/runs/run_job.cpp): headless in real time × speed, or, with external
// vehicles, in the real-time loop (server/runs/live_loop.hpp). After every step the thread
// publishes an immutable Snapshot (server/runs/snapshot.hpp; the network only ever reads
// snapshots, so nothing it does can stall the sim) and enqueues every vehicle's sample and every
// event into the SampleWriter. It also owns the alarm registry (server/alarms/alarm_registry.hpp):
// the runs raise and clear their alarms (server/runs/run_alarms.cpp), a paused run resumes only
// once its blocking alarms are acknowledged, and stop_all() stops every active run at once. No
// sockets here.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/alarms/alarm_registry.hpp"
#include "server/link/fleet.hpp"
#include "server/runs/event_log.hpp"
#include "server/runs/snapshot.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "server/store/run_store.hpp"
#include "sim/simulator.hpp"

namespace agv {

struct RunManagerOptions {
  std::string default_scenario_path;  ///< shown idle at start; its name is the default
  std::string scenario_dir;           ///< every *.json here is registered too ("" = none)
  double speed = 1.0;                 ///< real time × speed; 0 = as fast as possible
  /// Threads each run's Simulator steps with (sim/worker_pool.hpp; 0 = every core, 1 = its run
  /// thread only). A run's result does not depend on it.
  unsigned sim_threads = 1;
  std::size_t event_ring = 4096;  ///< live events kept for the stream
  /// The external vehicles' table (server/link/fleet.hpp); nullptr = simulation only (a run with
  /// external vehicles then fails at engagement). Not owned; must outlive the manager.
  Fleet* fleet = nullptr;
  double engage_timeout_s = 5.0;  ///< per run: every external vehicle engaged and heard within
  double command_period_s = 0.1;  ///< control mode: a command at least this often (>= 10 Hz)
  double stop_period_s = 0.1;     ///< paused: stop repeated this often (>= 10 Hz)
  double max_step_s = 0.2;        ///< real-time runs: a longer gap between steps is stepped as this
  /// Runs at once (each on its own thread, on disjoint vehicle sets); one more → conflict.
  std::size_t max_active_runs = 4;
  AlarmParams alarms;  ///< thresholds of the conditions that raise alarms
};

/// Outcome of a stop-all (POST /stop).
struct StopAllResult {
  std::vector<std::string> runs;        ///< the runs stopped and paused, oldest first
  std::size_t external_vehicles = 0;    ///< stop commands sent at once (one per external vehicle)
  std::vector<std::int64_t> alarm_ids;  ///< the stop_all alarms raised, one per run
  double stop_ms = 0.0;  ///< from the call to the last vehicle's stop command (steady clock)
};

/// A run a dispatch started, or the one its idempotency key already started (`replayed`).
struct DispatchedRun {
  RunRecord run;
  bool replayed = false;
};

struct ActiveRun;  // server/runs/active_run.hpp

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
  std::optional<StationScenario> scenario(const std::string& name) const;
  const std::string& default_scenario() const { return default_scenario_; }
  /// Validates and stores (database + registry). Problems: invalid (not a scenario, at its JSON
  /// Pointers), unavailable (the store failed).
  Status put_scenario(const std::string& name, const nlohmann::json& doc);

  /// Validates a mission definition (the REST body): `scenario` (name, default: the default
  /// scenario), `seed`, `params` (overrides), `name`, `description`, and the keys of a scenario's
  /// "mission" block. Failure: an invalid problem whose issues' pointers point into `mission`,
  /// prefixed with `prefix`.
  Result<StationScenario> resolve_mission(const nlohmann::json& mission,
                                          const std::string& prefix) const;

  /// Dispatch of an inline mission / a stored run's config again. Problems: invalid (the mission,
  /// at pointers under pointer_prefix; a rerun: at /rerun_of), not_found (no such run to rerun),
  /// conflict (a vehicle or the run slots are taken; a rerun of real vehicles), unavailable
  /// (shutting down, the store failed, no thread). `by`: who asked (the token's name), recorded
  /// as the `other` of the run's operator_action event, as for cancel, resume and stop_all.
  Result<DispatchedRun> dispatch(const nlohmann::json& mission, const std::string& pointer_prefix,
                                 const std::optional<std::string>& idempotency_key,
                                 const std::string& by);
  Result<DispatchedRun> rerun(const std::string& run_id,
                              const std::optional<std::string>& idempotency_key,
                              const std::string& by);
  /// Asks an active run to stop as canceled. False when `run_id` is not active.
  bool cancel(const std::string& run_id, const std::string& by);
  /// The newest active run (nullopt: none).
  std::optional<std::string> active_run() const;
  /// Every active run, oldest first.
  std::vector<std::string> active_runs() const;
  /// The live grid of an active run (nullptr when `run_id` is not active).
  std::shared_ptr<const GridSnapshot> live_grid(const std::string& run_id) const;
  /// True while `run_id` is active and the watchdog holds it paused.
  bool paused(const std::string& run_id) const;
  /// Resumes a paused run; the run's stop_all alarm is cleared. Refused (conflict) when the run
  /// is not active or not paused, while a vehicle is lost (naming it), and while an alarm of a
  /// blocking kind of the run is not acknowledged (naming them, and in Problem::alarm_ids).
  Status resume(const std::string& run_id, const std::string& by);
  /// Stops every vehicle of every active run at once and pauses the runs: each external vehicle
  /// gets its stop command on this thread, before it returns (a run thread keeps repeating it as
  /// in the watchdog's pause); a simulated world is frozen before its next step. Raises one
  /// stop_all alarm per run (which blocks its resumption until acknowledged).
  StopAllResult stop_all(const std::string& by);
  /// The alarms (open ones; the store keeps every one).
  AlarmRegistry& alarms() { return *alarms_; }
  const AlarmRegistry& alarms() const { return *alarms_; }
  /// `by` acknowledges alarm `id`; not_open when no alarm has that id, already_acknowledged
  /// for one acknowledged before (open or not).
  AckOutcome acknowledge_alarm(std::int64_t id, const std::string& by);
  Fleet* fleet() const { return options_.fleet; }

  /// Ends every active run as aborted (flushing its samples) and joins the threads. Idempotent.
  void stop();

  std::uint64_t samples_dropped() const;
  double speed() const { return options_.speed; }

 private:
  using RunPtr = std::shared_ptr<ActiveRun>;
  RunManager(const RunManagerOptions& options, RunStore& store, SampleWriter& writer);
  Result<DispatchedRun> start(StationScenario scenario, nlohmann::json config,
                              const std::optional<std::string>& key,
                              const std::optional<std::string>& rerun_of, const std::string& by);
  /// Why `scenario` cannot run beside the active runs ("" = it can). job_mutex_ held.
  std::string conflict_with_active(const StationScenario& scenario, RunPtr* with) const;
  /// The run leaves the active set (free for the next dispatch on its vehicles).
  void release_run(const RunPtr& run);
  /// The Fleet's registered vehicles and relay edges: the union over the active runs. job_mutex_
  /// held.
  void update_fleet_locked();
  /// Joins the threads of runs that ended.
  void reap_finished();
  // The run job (server/runs/run_job.cpp), on the run's thread.
  void run_job(const RunPtr& run, StationScenario scenario);
  /// The run's simulator, its external vehicles engaged first; nullptr and `fail` = why not.
  std::unique_ptr<Simulator> make_simulator(ActiveRun& run, StationScenario scenario,
                                            std::string& fail);
  /// Engages every external vehicle and waits for it to be heard; the measured poses replace the
  /// scenario's placeholders. "" or why the run fails.
  std::string engage_external(ActiveRun& run, StationScenario& scenario);
  /// What engagement still waits for ("" = nothing); `failed` = why it failed for good.
  std::string engagement_pending(const std::vector<VehicleSpec*>& ext, std::string& failed) const;
  /// A simulated world: fixed steps, step k due at t0 + its sim time / speed (0: at once).
  void run_headless(Simulator& sim, ActiveRun& run, std::chrono::steady_clock::time_point t0);
  /// The real-time loop of a run with external vehicles (server/runs/live_loop.hpp).
  void run_live(Simulator& sim, ActiveRun& run);
  /// Every vehicle's sample at the simulator's time, into the writer (dropped ones: an alarm).
  void record_samples(const Simulator& sim, const std::string& run_id);
  /// Headless: while a stop-all holds the run paused, its world frozen; returns how long it was
  /// held (the pacing moves on by as much). Woken by resume, cancel and stop.
  std::chrono::steady_clock::duration hold_paused(const Simulator& sim, ActiveRun& run);

  // Alarms (server/runs/run_alarms.cpp).
  void open_alarms();  ///< at create(): the store's open alarms; those of runs are cleared
  /// `condition`: AlarmRecord::condition ("" = the kind alone); `severity`: nullopt = the kind's.
  void raise_alarm(AlarmKind kind, const std::string& run_id, const std::string& vehicle,
                   const std::string& message, const std::string& condition = {},
                   std::optional<AlarmSeverity> severity = std::nullopt);
  void clear_alarm(AlarmKind kind, const std::string& run_id, const std::string& vehicle,
                   const std::string& condition = {});
  /// The alarms of the last step's events (collisions) and of the vehicles' guidance (no free
  /// direction for longer than options_.alarms says).
  void step_alarms(const Simulator& sim, ActiveRun& run);
  // Zones (server/runs/run_zones.cpp).
  /// The zone alarms of the vehicles' poses and speeds after a step, and their breach actions.
  void zone_alarms(const Simulator& sim, ActiveRun& run);
  /// Raises (zone set, first time) or clears (zone null) vehicle i's alarm of `kind`; a raise
  /// takes the zone's breach action for an external vehicle.
  void update_zone_alarm(const Simulator& sim, ActiveRun& run, std::size_t i, AlarmKind kind,
                         const Zone* zone, const std::string& message);
  void take_breach_action(const Simulator& sim, ActiveRun& run, std::size_t i, const Zone& zone);
  /// Held vehicles whose zone alarms are all acknowledged are commanded again.
  void release_held_vehicles(ActiveRun& run, const std::vector<VehicleState>& vs);
  /// The simulated time of the run's world as last published (0 before its first snapshot).
  double shown_sim_time(const ActiveRun& run) const;
  /// The end of a run: its alarms cleared; failed: a run_failed alarm (raised, then cleared).
  void end_alarms(const std::string& run_id, RunStatus status, const std::string& why);
  /// End of a run, whatever its status: no relay edges, every external vehicle told to stop;
  /// `cancel_orders` (a run that did not succeed): then told to drop its mission (cancelOrder).
  void stop_external(ActiveRun& run, bool cancel_orders);
  /// A run that failed (or was canceled) before its simulator ran: status and event.
  void end_unstarted(const RunPtr& run, const std::string& why);
  /// A run that ran: its outcome, summary, final grid and status, in the order a client relies
  /// on (samples, then the run released, then the status, then the live event).
  void end_run(const RunPtr& run, const Simulator& sim, double wall_s, RunStatus status,
               const std::optional<std::string>& why);
  /// The final grid quantised, stored with the run, and returned to be shown.
  std::shared_ptr<const GridSnapshot> store_final_grid(const Simulator& sim,
                                                       const std::string& run_id);
  /// Records an event of a run, the one way: its row into the store (through the writer, in order
  /// with the samples) and into the live log. The exception is a run's final state_change: its
  /// row is enqueued before the samples are flushed, its live event only after the final status
  /// is stored (a client that sees the event can read the run as ended).
  void emit(LiveEvent e);
  void emit(const std::string& run_id, double t_s, const std::string& kind,
            const std::string& vehicle, const std::string& detail);
  /// An operator_action event: `action` as its detail, `by` (who asked) as its other party.
  void emit_action(const std::string& run_id, double t_s, const std::string& action,
                   const std::string& by);
  /// The events of the simulator's last step.
  void emit_step_events(const Simulator& sim, const std::string& run_id);
  void publish_idle(const StationScenario& s);
  /// The run's world after a step; `final` = the run ended (its world stays shown until another
  /// run starts, when no other is active).
  /// `refresh_grid` false: the grid shown stays run.last_grid (a real-time run quantises it on its
  /// run thread, outside the mutex that the pose → command path takes).
  void publish(const Simulator& sim, ActiveRun& run, const std::string& status, bool with_grid,
               bool final = false, bool refresh_grid = true);
  /// snapshot_mutex_ held: composes the worlds into the published Snapshot (`fresh` = the part
  /// just built, published without a copy when it is the only world shown).
  void compose_locked(const std::shared_ptr<Snapshot>& fresh);

  RunManagerOptions options_;
  RunStore& store_;
  SampleWriter& writer_;
  std::string default_scenario_;

  mutable std::mutex registry_mutex_;
  std::map<std::string, StationScenario> registry_;

  mutable std::mutex snapshot_mutex_;  // guards the fields below
  std::shared_ptr<const Snapshot> snapshot_;
  std::uint64_t publish_seq_ = 0;
  std::map<std::uint64_t, std::shared_ptr<const Snapshot>>
      parts_;                                   ///< active worlds by dispatch order
  std::shared_ptr<const Snapshot> ended_part_;  ///< the idle scenario or the world that ended last

  EventLog events_;                        ///< the live stream's events (options_.event_ring kept)
  std::unique_ptr<AlarmRegistry> alarms_;  ///< set by create()

  mutable std::mutex job_mutex_;  // guards the fields below
  std::condition_variable job_cv_;
  std::map<std::string, RunPtr> runs_;  ///< active runs by id
  std::vector<RunPtr> finished_;        ///< ended, thread not yet joined
  std::uint64_t next_order_ = 1;
  bool stopping_ = false;
  std::atomic<bool> abort_requested_{false};
  std::atomic<bool> stopped_{false};
};

}  // namespace agv
