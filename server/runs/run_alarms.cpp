// The run manager's alarms: which conditions of a run raise and clear which alarm (see
// docs/server.md "Alarms"), the acknowledgement, the restart rule (the alarms of runs that are no
// longer active are cleared) and the stop-all.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "server/core/clock.hpp"
#include "server/runs/active_run.hpp"
#include "server/runs/run_manager.hpp"

namespace agv {

namespace {

bool is_collision(EventKind k) {
  return k == EventKind::collision_vehicle || k == EventKind::collision_obstacle;
}

}  // namespace

void RunManager::open_alarms() {
  std::vector<AlarmRecord> open = store_.open_alarms();
  const std::int64_t max_id = std::max<std::int64_t>(store_.max_alarm_id(), 0);
  alarms_ = std::make_unique<AlarmRegistry>(
      std::move(open), max_id + 1, [this](const AlarmRecord& a) { return store_.save_alarm(a); });
  // No run is active at start: the conditions of the runs of a previous process are over.
  alarms_->clear_run("", wall_ms());
}

void RunManager::raise_alarm(AlarmKind kind, const std::string& run_id, const std::string& vehicle,
                             const std::string& message, const std::string& condition,
                             std::optional<AlarmSeverity> severity) {
  alarms_->raise(kind, {run_id, vehicle}, message, wall_ms(), {condition, severity});
}

void RunManager::clear_alarm(AlarmKind kind, const std::string& run_id, const std::string& vehicle,
                             const std::string& condition) {
  alarms_->clear(kind, {run_id, vehicle}, wall_ms(), condition);
}

void RunManager::step_alarms(const Simulator& sim, ActiveRun& run) {
  for (const SimEvent& e : sim.step_events())
    if (is_collision(e.kind))
      raise_alarm(AlarmKind::collision, run.id, e.vehicle,
                  "vehicle " + e.vehicle + " collided with " + e.other);
  const std::vector<VehicleState>& vs = sim.vehicles();
  run.blocked.set_threshold(options_.alarms.no_free_direction_s);
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const bool blocked = vs[i].mode == GuidanceMode::blocked;
    switch (run.blocked.update(i, blocked, sim.time())) {
      case ConditionTimer::Change::raise: {
        char text[160];
        std::snprintf(text, sizeof text, "vehicle %s has found no free direction for %.3g s",
                      vs[i].id.c_str(), options_.alarms.no_free_direction_s);
        raise_alarm(AlarmKind::no_free_direction, run.id, vs[i].id, text);
        break;
      }
      case ConditionTimer::Change::clear:
        clear_alarm(AlarmKind::no_free_direction, run.id, vs[i].id);
        break;
      case ConditionTimer::Change::none:
        break;
    }
  }
  zone_alarms(sim, run);
}

void RunManager::end_alarms(const std::string& run_id, RunStatus status, const std::string& why) {
  const std::int64_t now = wall_ms();
  alarms_->clear_run(run_id, now);
  if (status != RunStatus::failed) return;
  // Over as soon as it is raised: it waits for an acknowledgement only.
  raise_alarm(AlarmKind::run_failed, run_id, "", "run " + run_id + " failed: " + why);
  alarms_->clear_run(run_id, now);
}

AckOutcome RunManager::acknowledge_alarm(std::int64_t id, const std::string& by) {
  AckOutcome r = alarms_->acknowledge(id, by, wall_ms());
  if (r.kind != AckOutcome::Kind::not_open) return r;
  // Not open: closed (cleared and acknowledged) in the store, or no such alarm.
  if (std::optional<AlarmRecord> closed = store_.get_alarm(id)) {
    r.kind = AckOutcome::Kind::already_acknowledged;
    r.alarm = std::move(closed);
  }
  return r;
}

double RunManager::shown_sim_time(const ActiveRun& run) const {
  std::lock_guard lock(snapshot_mutex_);
  auto it = parts_.find(run.order);
  return it == parts_.end() ? 0.0 : it->second->sim_time_s;
}

StopAllResult RunManager::stop_all(const std::string& by) {
  const auto t0 = std::chrono::steady_clock::now();
  StopAllResult out;
  std::vector<RunPtr> runs;
  {
    std::lock_guard lock(job_mutex_);
    for (const auto& [id, run] : runs_) runs.push_back(run);
  }
  std::sort(runs.begin(), runs.end(),
            [](const RunPtr& a, const RunPtr& b) { return a->order < b->order; });
  // Every stop first, nothing else in between: the alarms and events come after the last one.
  for (const RunPtr& run : runs) {
    std::lock_guard control(run->control_mutex);
    run->paused = true;
    run->stop_all = true;
    run->resume = false;
    if (options_.fleet)
      for (const ExternalVehicle& v : run->external) options_.fleet->stop(v.spec.id);
    out.external_vehicles += run->external.size();
  }
  out.stop_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  job_cv_.notify_all();
  if (options_.fleet) options_.fleet->interrupt();
  char detail[96];
  std::snprintf(detail, sizeof detail, "stop-all: %zu external vehicle(s) stopped in %.3f ms",
                out.external_vehicles, out.stop_ms);
  for (const RunPtr& run : runs) {
    out.runs.push_back(run->id);
    emit_action(run->id, shown_sim_time(*run), detail, by);
    AlarmRegistry::Raised a = alarms_->raise(
        AlarmKind::stop_all, {run->id, ""},
        "stop-all: every vehicle of run " + run->id + " stopped by the operator", wall_ms());
    out.alarm_ids.push_back(a.alarm.id);
  }
  spdlog::warn("{}; {} run(s) paused", detail, runs.size());
  return out;
}

}  // namespace agv
