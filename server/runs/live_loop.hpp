#pragma once
// The real-time loop of a run with external vehicles: the watchdog, their measured poses into the
// simulator, one step, the commands out at once, then the recording and the snapshot. Steps follow
// the wall clock (dt = the time since the last step, at most max_step_s) and are woken by the
// vehicles' poses, at least once per control period.
//
// Threads. While run() runs, the run's Simulator is driven from two kinds of threads:
//  - the run thread, in run(): it sleeps until a pose that no listener took, the next control
//    period or the next command deadline (the >= 10 Hz keep-alive), then iterates; between
//    iterations it quantises the grid shown (refresh_grid()), outside the mutex;
//  - the UDP sources' receiving threads, in on_poses() (the Fleet's pose listener): a pose of one
//    of this run's vehicles is decided and commanded at once on the thread that received it (no
//    thread wake-up between the pose and its command), but only when the mutex is free: it
//    try_locks and, when the run thread is at it (or the run is paused), leaves the pose to it.
// One iteration runs under mu_ on whichever thread got there; the hooks (record, publish, emit)
// are called inside it, so the publisher reads the simulator under mu_ too.
//
// mu_ guards: the Simulator, every member under "Loop state" below, and the run's shown grid
// (ActiveRun::last_grid, last_grid_ms; grid_copy is written under it and read by the run thread).
// The run's controls (cancel, paused, resume, stop_all) are atomics; paused is written under the
// run's control_mutex, by the loop (under mu_) or by a stop-all (RunManager::stop_all), which the
// loop then records at its next iteration. Commands go out under control_mutex and not while
// paused, so none follows a stop-all's stops.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "server/alarms/alarm.hpp"
#include "server/link/fleet.hpp"
#include "server/runs/active_run.hpp"
#include "server/runs/event_log.hpp"
#include "sim/simulator.hpp"

namespace agv {

/// The loop's periods (RunManagerOptions; the control period is the scenario's).
struct LiveLoopTiming {
  double command_period_s =
      0.1;  ///< control mode: every external vehicle commanded at least this often
  double stop_period_s = 0.1;  ///< paused: stop repeated this often
  double max_step_s = 0.2;     ///< a longer gap between steps is stepped as this
};

/// An alarm the loop raises about one of the run's vehicles.
struct VehicleAlarm {
  AlarmKind kind = AlarmKind::link_stale;
  std::string vehicle;
  std::string message;
  std::string condition;                  ///< AlarmRecord::condition ("" = the kind alone)
  std::optional<AlarmSeverity> severity;  ///< nullopt = the kind's
};

/// What the loop asks of the run manager; each is called under the loop's mutex.
struct LiveLoopHooks {
  /// Records the vehicles' samples and the events of the last step (store + live log).
  std::function<void()> record_step;
  /// Publishes the run's world ("running"), with the grid shown as refresh_grid() left it.
  std::function<void()> publish;
  /// Records one event of the run (store + live log).
  std::function<void(LiveEvent)> emit;
  /// Relay mode: the run's relay edges, (to, from), into the Fleet.
  std::function<void(std::vector<std::pair<std::string, std::string>>)> set_relay_edges;
  /// An alarm about one of the run's vehicles is raised / the condition of (kind, vehicle,
  /// condition) is over.
  std::function<void(const VehicleAlarm&)> raise_alarm;
  std::function<void(AlarmKind kind, const std::string& vehicle, const std::string& condition)>
      clear_alarm;
};

class LiveLoop {
 public:
  using Clock = std::chrono::steady_clock;

  /// `sim` holds the run's world (its external vehicles at their measured poses); every
  /// reference must outlive run().
  LiveLoop(Simulator& sim, ActiveRun& run, Fleet& fleet, const std::atomic<bool>& abort_requested,
           const LiveLoopTiming& timing, LiveLoopHooks hooks);
  LiveLoop(const LiveLoop&) = delete;
  LiveLoop& operator=(const LiveLoop&) = delete;

  /// Run thread: until the mission ends, the run is canceled or the server stops. Installs the
  /// pose listener for its duration (removed before it returns).
  void run();

 private:
  // Run thread, before the loop: relay edges set, the mission sent to the external vehicles.
  void start_relay();
  // Run thread, before the loop: the keep-out zones sent as the fence of each MAVLink vehicle.
  void start_fences();
  // Receiving thread (the Fleet's pose listener): true when it iterated for these poses.
  bool on_poses(const std::vector<std::string>& vehicle_ids);
  // Run thread, mu_ held: when to wake up when no pose comes.
  Clock::time_point wake_deadline() const;
  // Run thread, outside an iteration: the grid shown, quantised from a copy taken under mu_.
  void refresh_grid();

  // One iteration and its parts, mu_ held, on either thread. False: the loop is over.
  bool iterate();
  std::string watch_links(Clock::time_point now);  ///< link transitions; returns the lost vehicles
  void link_alarms(std::size_t i, LinkState from, LinkState to);  ///< the link's alarms follow it
  /// The errors the vehicles report (Fleet::errors): each new errorType of a vehicle is an event
  /// (`vehicle_error` or `order_rejected`) and a vehicle_error alarm, each one gone an event
  /// `vehicle_error_cleared` and the alarm cleared.
  void watch_errors();
  void pause_or_resume(Clock::time_point now, const std::string& lost);
  void set_paused(bool paused);              ///< under the run's control_mutex
  void keep_stopped(Clock::time_point now);  ///< paused: stop repeated, the world published
  bool take_poses();                         ///< new poses into the sim; true if any
  /// True when the simulation advanced (false: no time passed since the last step).
  bool step(Clock::time_point now, std::uint64_t updates_at_start);
  void send_commands(const Simulator& s, Clock::time_point now, bool step_due);
  /// Relay states, recording (only a step that `advanced`), snapshot.
  void after_step(Clock::time_point now, bool advanced);
  void relay_sim_states(Clock::time_point now);
  void watch_fences();  ///< a fence upload's outcome: an event; a failure an alarm too

  void emit(const std::string& kind, const std::string& vehicle, const std::string& detail);
  const std::string& vehicle_id(std::size_t i) const { return sim_.vehicles()[i].id; }

  // Fixed for the loop.
  Simulator& sim_;
  ActiveRun& run_;
  Fleet& fleet_;
  const std::atomic<bool>& abort_requested_;  ///< the server stops
  LiveLoopHooks hooks_;
  const bool relay_;              ///< relay mode: the vehicles run the mission, we forward states
  const Clock::duration period_;  ///< the scenario's control period
  const Clock::duration command_period_;
  const Clock::duration stop_period_;
  const double max_step_s_;
  std::vector<std::size_t> external_;  ///< indices of the external vehicles in sim_.vehicles()
  std::set<std::string> own_ids_;      ///< their ids: the poses this run's listener answers to
  /// Relay mode: the mission graph's edges (to, from), and the simulated vehicles that one of
  /// them leaves for an external vehicle (their state goes out at the control rate; an external
  /// vehicle's is forwarded by the Fleet as it arrives).
  std::vector<std::pair<std::string, std::string>> relay_edges_;
  std::vector<std::size_t> sim_senders_;

  mutable std::mutex mu_;
  // Loop state (under mu_; per-vehicle vectors are indexed like sim_.vehicles()).
  bool done_ = false;                    ///< the loop is over (no more iterations)
  std::vector<std::uint64_t> last_seq_;  ///< seq of the last pose fed to the sim
  std::vector<LinkState> link_;          ///< link state at the last watchdog pass
  /// The errors each vehicle reported at the last pass, by errorType (the first of each type).
  std::vector<std::map<std::string, VehicleError>> errors_;
  std::vector<Clock::time_point> last_cmd_;  ///< when it was last commanded
  std::vector<std::uint8_t> fresh_;          ///< a new pose came in this iteration
  Clock::time_point t_last_;                 ///< the last step (the pause is not simulated time)
  Clock::time_point last_stop_;              ///< paused: the last stop, on the stop_period_ grid
  Clock::time_point last_publish_;           ///< snapshots at the control rate, not every pose
  Clock::time_point last_relay_;             ///< relay: the last send of the sim_senders_' states
  /// The vehicles sent a fence and the state of it last reported (uploaded / failed are final).
  std::vector<std::pair<std::string, FenceState>> fences_;
};

}  // namespace agv
