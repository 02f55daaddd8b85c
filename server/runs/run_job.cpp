// The run job: what a run's thread does from dispatch to its final status. It engages the
// external vehicles, builds the simulator, runs it headless (fixed steps, paced at real time ×
// speed) or in the real-time loop (server/runs/live_loop.hpp), and stores the outcome: summary,
// final grid and status, in the order a client relies on.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include "server/core/clock.hpp"
#include "server/runs/active_run.hpp"
#include "server/runs/live_loop.hpp"
#include "server/runs/run_manager.hpp"
#include "server/scenario/leader_route.hpp"
#include "server/telemetry/run_summary.hpp"
#include "server/telemetry/telemetry_csv.hpp"

namespace agv {

namespace {

using clock_type = std::chrono::steady_clock;

clock_type::duration seconds(double s) {
  return std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(s));
}

std::string fmt_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", s);
  return buf;
}

/// How a run that got to simulate ended, and why when not succeeded.
struct Outcome {
  RunStatus status = RunStatus::succeeded;
  std::optional<std::string> why;
};

Outcome outcome_of(const Simulator& sim, bool aborted, bool canceled) {
  if (aborted) return {RunStatus::aborted, "server shutdown during the run"};
  if (canceled) return {RunStatus::canceled, "canceled by the operator"};
  // Succeeded only with the goal reached, no collision and every follower in formation at the
  // end: a leader at its goal alone is not success.
  const RunMetrics& m = sim.metrics();
  const std::optional<std::string> formation = formation_failure(sim);
  if (m.goal_reached && m.collisions == 0 && !formation) return {};
  std::string w;
  if (!m.goal_reached)
    w = "goal not reached within " + std::to_string(sim.scenario().params.sim.duration_s) + " s";
  if (m.collisions > 0)
    w += (w.empty() ? "" : "; ") + std::to_string(m.collisions) + " collision(s)";
  if (formation) w += (w.empty() ? "" : "; ") + *formation;
  return {RunStatus::failed, w};
}

}  // namespace

void RunManager::run_job(const RunPtr& run_ptr, StationScenario scenario) {
  ActiveRun& run = *run_ptr;
  store_.set_status(run.id, RunStatus::running);
  emit(run.id, 0.0, "state_change", "", "running");
  std::string fail;
  std::unique_ptr<Simulator> sim = make_simulator(run, std::move(scenario), fail);
  if (!sim) {
    end_unstarted(run_ptr, fail);
    return;
  }
  record_samples(*sim, run.id);
  publish(*sim, run, "running", true);
  // Real vehicles move in real time, woken by their poses; a simulated world steps on its own.
  const auto t0 = clock_type::now();
  if (!run.external.empty())
    run_live(*sim, run);
  else
    run_headless(*sim, run, t0);
  const double wall_s = std::chrono::duration<double>(clock_type::now() - t0).count();
  const Outcome out = outcome_of(*sim, abort_requested_, run.cancel);
  stop_external(run, out.status != RunStatus::succeeded);
  run.paused = false;
  end_run(run_ptr, *sim, wall_s, out.status, out.why);
}

std::unique_ptr<Simulator> RunManager::make_simulator(ActiveRun& run, StationScenario scenario,
                                                      std::string& fail) {
  if (!run.external.empty()) fail = engage_external(run, scenario);
  // On a site map, the leader's route starts where the leader was measured to be.
  if (fail.empty() && !run.external.empty() && scenario.world.map) {
    if (const Status route = attach_leader_route(scenario); !route)
      fail = "the leader's route from its measured pose: " +
             (route.problem().issues.empty() ? route.problem().detail
                                             : route.problem().issues.front().detail);
  }
  if (!fail.empty()) {
    if (!run.cancel && !abort_requested_)
      raise_alarm(AlarmKind::engage_refused, run.id, "", "engagement refused: " + fail);
    return nullptr;
  }
  try {
    return std::make_unique<Simulator>(std::move(scenario), options_.sim_threads);
  } catch (const std::exception& e) {
    fail = std::string("the simulator refused the scenario: ") + e.what();
    return nullptr;
  }
}

std::string RunManager::engage_external(ActiveRun& run, StationScenario& scenario) {
  Fleet* fleet = options_.fleet;
  std::vector<VehicleSpec*> ext;
  for (VehicleSpec& v : scenario.vehicles)
    if (v.source != VehicleSource::sim) ext.push_back(&v);
  if (fleet == nullptr)
    return "vehicle " + ext.front()->id + " is " + to_string(ext.front()->source) +
           " but this station has no fleet (simulation only)";
  for (VehicleSpec* v : ext)
    if (!fleet->engage(v->id))
      return "vehicle " + v->id + ": no " + std::string(to_string(v->source)) +
             " source is running to command it (started with it off?)";
  // Engaged (armed / mode set, or at once for JSON) and heard, each within the timeout.
  const auto deadline = clock_type::now() + seconds(options_.engage_timeout_s);
  std::uint64_t seen = fleet->pose_updates();
  for (;;) {
    std::string failed;
    std::string waiting = engagement_pending(ext, failed);
    if (!failed.empty()) return failed;
    if (waiting.empty()) break;
    if (run.cancel || abort_requested_) return "canceled before every vehicle was engaged";
    if (clock_type::now() >= deadline) return waiting;
    seen = fleet->wait_for_pose(
        seen, std::min(deadline, clock_type::now() + std::chrono::milliseconds(20)));
  }
  // The measured poses replace the placeholders: the leader's path starts where it really is.
  for (VehicleSpec* v : ext)
    if (auto p = fleet->pose(v->id)) v->initial_pose = p->pose;
  return {};
}

std::string RunManager::engagement_pending(const std::vector<VehicleSpec*>& ext,
                                           std::string& failed) const {
  Fleet& fleet = *options_.fleet;
  for (VehicleSpec* v : ext) {
    const Engagement e = fleet.engagement(v->id);
    if (e == Engagement::failed) {
      std::string detail;
      for (const auto& st : fleet.vehicles())
        if (st.id == v->id) detail = st.detail;
      failed = "vehicle " + v->id + ": engagement failed" + (detail.empty() ? "" : ": " + detail);
      return {};
    }
    if (e != Engagement::engaged)
      return "vehicle " + v->id + ": not engaged within " + fmt_seconds(options_.engage_timeout_s) +
             " (engagement " + to_string(e) + ")";
    if (fleet.link(v->id) != LinkState::ok)
      return "vehicle " + v->id + ": no pose received within " +
             fmt_seconds(options_.engage_timeout_s);
  }
  return {};
}

void RunManager::run_headless(Simulator& sim, ActiveRun& run,
                              std::chrono::steady_clock::time_point t0) {
  const double speed = options_.speed;
  while (!sim.finished() && !run.cancel && !abort_requested_) {
    if (run.paused) {  // a stop-all: no step until the operator resumes
      t0 += hold_paused(sim, run);
      continue;
    }
    sim.step();
    record_samples(sim, run.id);
    emit_step_events(sim, run.id);
    step_alarms(sim, run);
    publish(sim, run, "running", false);
    if (speed > 0.0) {
      // Step k is due at t0 + its sim time / speed; cancel, stop and a stop-all wake the wait.
      const auto due = t0 + seconds(sim.time() / speed);
      std::unique_lock lock(job_mutex_);
      job_cv_.wait_until(lock, due, [&] {
        return run.cancel.load() || abort_requested_.load() || run.paused.load();
      });
    }
  }
}

std::chrono::steady_clock::duration RunManager::hold_paused(const Simulator& sim, ActiveRun& run) {
  const auto from = clock_type::now();
  if (run.stop_all.exchange(false))
    emit(run.id, sim.time(), "paused", "", "stop-all: simulation frozen; resume or cancel");
  publish(sim, run, "running", false);  // shown paused
  {
    std::unique_lock lock(job_mutex_);
    job_cv_.wait(lock, [&] { return run.resume.load() || run.cancel.load() || abort_requested_; });
  }
  if (run.resume.exchange(false)) {
    {
      std::lock_guard control(run.control_mutex);
      run.paused = false;
    }
    emit_action(run.id, sim.time(), "resume", run.requester(&ActiveRun::Requesters::resume_by));
    emit(run.id, sim.time(), "resumed", "", "");
  }
  return clock_type::now() - from;
}

void RunManager::run_live(Simulator& sim, ActiveRun& run) {
  LiveLoopHooks hooks;
  hooks.record_step = [&] {
    record_samples(sim, run.id);
    emit_step_events(sim, run.id);
    step_alarms(sim, run);
  };
  hooks.publish = [&] { publish(sim, run, "running", false, false, false); };
  hooks.emit = [this](LiveEvent e) { emit(std::move(e)); };
  hooks.set_relay_edges = [&](std::vector<std::pair<std::string, std::string>> edges) {
    std::lock_guard lock(job_mutex_);
    run.relay_edges = std::move(edges);
    update_fleet_locked();
  };
  hooks.raise_alarm = [&](const VehicleAlarm& a) {
    raise_alarm(a.kind, run.id, a.vehicle, a.message, a.condition, a.severity);
  };
  hooks.clear_alarm = [&](AlarmKind kind, const std::string& vehicle,
                          const std::string& condition) {
    clear_alarm(kind, run.id, vehicle, condition);
  };
  const LiveLoopTiming timing{options_.command_period_s, options_.stop_period_s,
                              options_.max_step_s};
  LiveLoop(sim, run, *options_.fleet, abort_requested_, timing, std::move(hooks)).run();
}

void RunManager::record_samples(const Simulator& sim, const std::string& run_id) {
  std::size_t dropped = 0;
  for (const VehicleState& s : sim.vehicles())
    if (!writer_.enqueue(sample_of(run_id, sim.time(), s))) ++dropped;
  if (dropped > 0)
    raise_alarm(AlarmKind::store_error, run_id, "",
                "telemetry samples dropped: the database writer's queue is full");
}

void RunManager::stop_external(ActiveRun& run, bool cancel_orders) {
  Fleet* fleet = options_.fleet;
  if (!fleet) return;
  {
    std::lock_guard lock(job_mutex_);
    run.relay_edges.clear();
    update_fleet_locked();
  }
  for (const ExternalVehicle& v : run.external) fleet->stop(v.spec.id);
  if (cancel_orders)
    for (const ExternalVehicle& v : run.external) fleet->cancel_order(v.spec.id);
}

void RunManager::end_unstarted(const RunPtr& run, const std::string& why) {
  stop_external(*run, false);  // no mission was sent yet
  const bool canceled = run->cancel && !abort_requested_;
  const RunStatus st = abort_requested_ ? RunStatus::aborted
                       : canceled       ? RunStatus::canceled
                                        : RunStatus::failed;
  if (canceled)
    emit_action(run->id, 0.0, "cancel", run->requester(&ActiveRun::Requesters::cancel_by));
  const LiveEvent ended{0, run->id, 0.0, 0, "state_change", "", "", to_string(st)};  // see emit()
  writer_.enqueue(event_row(ended));
  writer_.flush(std::chrono::seconds(2));
  release_run(run);
  store_.set_status(run->id, st, why);
  end_alarms(run->id, st, why);
  events_.push(ended);
}

void RunManager::end_run(const RunPtr& run_ptr, const Simulator& sim, double wall_s,
                         RunStatus status, const std::optional<std::string>& why) {
  ActiveRun& run = *run_ptr;
  const std::string& id = run.id;
  const Outcome out{status, why};
  if (out.status == RunStatus::canceled)
    emit_action(id, sim.time(), "cancel", run.requester(&ActiveRun::Requesters::cancel_by));
  const LiveEvent ended{0,  id, sim.time(),           0, "state_change",
                        "", "", to_string(out.status)};  // see emit()
  writer_.enqueue(event_row(ended));
  store_.set_summary(id, summary_json(sim, wall_s), hash_hex(sim.state_hash()));
  std::shared_ptr<const GridSnapshot> grid = store_final_grid(sim, id);
  // Samples first, then the final status: a client that sees "succeeded" can read them all.
  const bool aborted = out.status == RunStatus::aborted;
  writer_.flush(aborted ? std::chrono::milliseconds(800) : std::chrono::milliseconds(30000));
  // Free for the next dispatch on these vehicles before the final status is visible (a client
  // that sees it may dispatch at once).
  release_run(run_ptr);
  store_.set_status(id, out.status, out.why);
  end_alarms(id, out.status, out.why.value_or(""));
  run.last_grid = std::move(grid);
  publish(sim, run, to_string(out.status), false, true);
  events_.push(ended);
}

std::shared_ptr<const GridSnapshot> RunManager::store_final_grid(const Simulator& sim,
                                                                 const std::string& run_id) {
  auto grid = quantise_grid(sim.grid(), run_id);
  GridRecord gr;
  gr.run_id = run_id;
  gr.resolution_m = grid->resolution_m;
  gr.origin_x_m = grid->origin_x_m;
  gr.origin_y_m = grid->origin_y_m;
  gr.width = grid->width;
  gr.height = grid->height;
  gr.encoding = "u8-certainty";
  gr.cells = grid->cells;
  if (gr.width > 0 && gr.height > 0) store_.store_grid(gr);
  return grid;
}

}  // namespace agv
