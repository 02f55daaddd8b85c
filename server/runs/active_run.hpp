#pragma once
// One active run as the run manager and the run's thread share it: its claims (what a second
// dispatch conflicts with), its controls (set by the operator's threads, read by the run's), its
// thread, and the grid its snapshots show. Internal to the runs part.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "server/alarms/alarm.hpp"
#include "server/alarms/condition_timer.hpp"
#include "server/runs/snapshot.hpp"
#include "server/scenario/station_scenario.hpp"
#include "sim/scenario.hpp"

namespace agv {

/// One vehicle's zone conditions as the run's breach alarms track them (server/runs/run_zones.cpp).
struct ZoneBreach {
  bool keep_out = false;   ///< its zone_breach alarm is raised
  bool overspeed = false;  ///< its zone_overspeed alarm is raised
  bool held = false;       ///< stop_vehicle: commanded to stop until its alarm is acknowledged
};

struct ActiveRun {
  std::string id;
  std::optional<std::string> key;         ///< Idempotency-Key of its dispatch
  std::uint64_t order = 0;                ///< dispatch order (1, 2, ...): the newest is shown first
  std::vector<std::string> vehicles;      ///< every vehicle id of its scenario (its world)
  std::vector<ExternalVehicle> external;  ///< its external vehicles (source != sim)
  std::vector<std::pair<std::string, std::string>>
      relay_edges;                  ///< relay mode, (to, from); job_mutex_
  std::atomic<bool> cancel{false};  ///< the operator canceled it
  /// Held while `paused` is written and while a command (not a stop) goes out to an external
  /// vehicle: a stop-all sets `paused` and sends its stops under it, so no command follows them.
  std::mutex control_mutex;
  /// Held paused: by the watchdog (a vehicle lost) or by a stop-all. Written under control_mutex.
  std::atomic<bool> paused{false};
  std::atomic<bool> resume{false};    ///< the operator asked to resume; the run thread takes it
  std::atomic<bool> stop_all{false};  ///< a stop-all paused it; the run thread records the pause
  /// Who asked for the cancellation and the resumption (a token's name), for the operator_action
  /// events the run thread records when it takes them. Written before the flag, under the mutex.
  struct Requesters {
    std::string cancel_by, resume_by;
  };
  void set_requester(std::string Requesters::*which, const std::string& name) {
    std::lock_guard lock(requesters_mutex_);
    requesters_.*which = name;
  }
  std::string requester(std::string Requesters::*which) const {
    std::lock_guard lock(requesters_mutex_);
    return requesters_.*which;
  }
  std::thread thread;
  // The grid shown. Run thread only (real-time runs: under the live loop's mutex).
  std::shared_ptr<const GridSnapshot> last_grid;
  /// The world's zones as every snapshot shows them (set by the first publish, on the run thread
  /// before any other thread publishes).
  std::shared_ptr<const std::vector<Zone>> zones_shown;
  std::int64_t last_grid_ms = 0;  ///< wall ms when last_grid was quantised
  std::vector<float>
      grid_copy;  ///< real-time runs: the cells, copied to be quantised outside the mutex
  /// Per vehicle (as the simulator orders them), how long guidance has had no free direction
  /// (the no_free_direction alarm). Run thread only (real-time runs: under the loop's mutex).
  ConditionTimer blocked{AlarmParams{}.no_free_direction_s};
  /// Per vehicle, its zone conditions. Run thread only (real-time runs: under the loop's mutex,
  /// which the live loop's command sender also holds when it reads `held`).
  std::vector<ZoneBreach> zone_breach;
  bool held(std::size_t i) const { return i < zone_breach.size() && zone_breach[i].held; }

  /// Whether the grid shown (last_grid) is to be quantised again from `grid` at wall time `t_ms`.
  /// Quantising costs a pass over every cell: at most every 200 ms of wall time, and for grids
  /// over 1 M cells (the 100-vehicle world has 10 M) at most once a second.
  bool grid_refresh_due(const OccupancyGrid& grid, std::int64_t t_ms) const {
    const GridView gv = grid.view();
    const std::int64_t period_ms =
        static_cast<std::int64_t>(gv.width) * gv.height > 1'000'000 ? 1000 : 200;
    return !last_grid ||
           (grid.revision() != last_grid->revision && t_ms - last_grid_ms >= period_ms);
  }

 private:
  mutable std::mutex requesters_mutex_;
  Requesters requesters_;
};

}  // namespace agv
