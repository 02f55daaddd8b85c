#include "server/runs/live_loop.hpp"

#include <algorithm>
#include <cstdio>
#include <map>

#include "server/core/clock.hpp"

namespace agv {

namespace {

LiveLoop::Clock::duration seconds(double s) {
  return std::chrono::duration_cast<LiveLoop::Clock::duration>(std::chrono::duration<double>(s));
}

std::string fmt_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g s", s);
  return buf;
}

/// The mission graph over [leader, followers...] as (to, from) edges: a_ij > 0 means i receives
/// from j, so j's state goes to i. An empty adjacency is the star (every follower hears the
/// leader).
std::vector<std::pair<std::string, std::string>> mission_edges(const MissionSpec& m) {
  std::vector<std::string> nodes{m.leader};
  nodes.insert(nodes.end(), m.followers.begin(), m.followers.end());
  std::vector<std::pair<std::string, std::string>> edges;
  if (m.adjacency.empty()) {
    for (std::size_t k = 1; k < nodes.size(); ++k) edges.emplace_back(nodes[k], nodes[0]);
    return edges;
  }
  for (std::size_t i = 0; i < m.adjacency.size() && i < nodes.size(); ++i)
    for (std::size_t j = 0; j < m.adjacency[i].size() && j < nodes.size(); ++j)
      if (m.adjacency[i][j] > 0.0) edges.emplace_back(nodes[i], nodes[j]);
  return edges;
}

/// A vehicle's error in its own words: "FATAL orderError: edge e3 not reachable (topic=order,
/// orderId=o1)".
std::string error_words(const VehicleError& e) {
  std::string out = std::string(e.fatal ? "FATAL " : "WARNING ") + e.type;
  if (!e.description.empty()) out += ": " + e.description;
  if (!e.references.empty()) out += " (" + e.references + ")";
  return out;
}

}  // namespace

LiveLoop::LiveLoop(Simulator& sim, ActiveRun& run, Fleet& fleet,
                   const std::atomic<bool>& abort_requested, const LiveLoopTiming& timing,
                   LiveLoopHooks hooks)
    : sim_(sim),
      run_(run),
      fleet_(fleet),
      abort_requested_(abort_requested),
      hooks_(std::move(hooks)),
      relay_(sim.scenario().mission.mode == RunMode::relay),
      period_(seconds(sim.scenario().params.sim.control_period_s)),
      command_period_(seconds(timing.command_period_s)),
      stop_period_(seconds(timing.stop_period_s)),
      max_step_s_(timing.max_step_s) {
  const std::size_t n = sim_.vehicles().size();
  for (std::size_t i = 0; i < n; ++i)
    if (sim_.is_external(i)) external_.push_back(i);
  for (std::size_t i : external_) own_ids_.insert(vehicle_id(i));
  last_seq_.assign(n, 0);
  link_.assign(n, LinkState::ok);
  errors_.assign(n, {});
  last_cmd_.assign(n, Clock::time_point{});
  fresh_.assign(n, 0);
  if (!relay_) return;
  relay_edges_ = mission_edges(sim_.scenario().mission);
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < n; ++i) index[vehicle_id(i)] = i;
  std::set<std::size_t> senders;
  for (const auto& [to, from] : relay_edges_) {
    const std::size_t f = index.at(from), t = index.at(to);
    if (!sim_.is_external(f) && sim_.is_external(t)) senders.insert(f);
  }
  sim_senders_.assign(senders.begin(), senders.end());
}

void LiveLoop::run() {
  if (relay_) start_relay();
  start_fences();
  // No listener yet: the loop state is this thread's alone until add_pose_listener.
  last_relay_ = Clock::now() - period_;
  for (std::size_t i : external_)
    if (auto p = fleet_.pose(vehicle_id(i))) last_seq_[i] = p->seq;  // already the initial pose
  t_last_ = Clock::now();
  last_stop_ = t_last_ - stop_period_;
  last_publish_ = t_last_;

  const std::uint64_t listener = fleet_.add_pose_listener(
      [this](const std::vector<std::string>& ids) { return on_poses(ids); });
  std::uint64_t seen = fleet_.pose_updates();
  for (;;) {
    Clock::time_point deadline;
    {
      std::lock_guard lock(mu_);
      if (done_) break;
      deadline = wake_deadline();
    }
    seen = fleet_.wait_for_pose(seen, deadline);
    refresh_grid();
    std::lock_guard lock(mu_);
    if (done_ || !iterate()) {
      done_ = true;
      break;
    }
  }
  fleet_.remove_pose_listener(listener);  // waits for a listener call in flight
}

void LiveLoop::start_relay() {
  const MissionSpec& m = sim_.scenario().mission;
  std::string text;
  for (const auto& [to, from] : relay_edges_) {
    if (!text.empty()) text += ", ";
    text += from;
    text += "->";
    text += to;
  }
  hooks_.set_relay_edges(relay_edges_);
  // The leader gets the route; each external follower its slot and neighbours (JSON vehicles;
  // see docs/udp-protocol.md "mission"). Simulated ones are not in the Fleet (false, skipped).
  // Slots resolved here (shape's slots matched by formation.assignment from the measured
  // poses) and sent as explicit offsets: a vehicle never redoes the matching on its own.
  MissionSpec sent = m;
  sent.formation.offsets = mission_follower_slots(sim_.scenario());
  sent.formation.shape = FormationShape::custom;
  sent.formation.assignment = SlotAssignment::fixed;
  fleet_.send_mission(m.leader, sent);
  for (const std::string& v : m.followers) fleet_.send_mission(v, sent);
  emit("relay", m.leader,
       "mission sent to the leader and the external followers; forwarding " + text);
}

void LiveLoop::start_fences() {
  const std::vector<Zone>& zones = sim_.scenario().world.zones;
  if (std::none_of(zones.begin(), zones.end(),
                   [](const Zone& z) { return z.kind == ZoneKind::keep_out; }))
    return;  // slow zones are no fence
  std::string ids;
  for (const ExternalVehicle& x : run_.external) {
    if (x.spec.source != VehicleSource::mavlink || !fleet_.send_fence(x.spec.id, zones)) continue;
    fences_.emplace_back(x.spec.id, FenceState::none);
    ids += (ids.empty() ? "" : ", ") + x.spec.id;
  }
  if (!ids.empty()) emit("fence", "", "keep-out zones sent as the autopilot fence of " + ids);
}

void LiveLoop::watch_fences() {
  for (auto& [id, seen] : fences_) {
    if (seen == FenceState::uploaded || seen == FenceState::failed) continue;
    const FenceStatus f = fleet_.fence(id);
    if (f.state == seen) continue;
    seen = f.state;
    if (f.state == FenceState::uploaded) emit("fence_uploaded", id, f.detail);
    if (f.state != FenceState::failed) continue;
    emit("fence_upload_failed", id, f.detail);
    hooks_.raise_alarm({AlarmKind::fence_upload_failed, id,
                        "vehicle " + id + ": " + f.detail +
                            "; the run goes on, guarded by the station's own zone check",
                        "", std::nullopt});
  }
}

bool LiveLoop::on_poses(const std::vector<std::string>& vehicle_ids) {
  const auto ours = [&](const std::string& v) { return own_ids_.count(v) > 0; };
  if (std::none_of(vehicle_ids.begin(), vehicle_ids.end(), ours)) return false;
  std::unique_lock lock(mu_, std::try_to_lock);
  if (!lock.owns_lock() || done_ || run_.paused)
    return false;  // the run thread is at it, or pauses
  if (!iterate()) {
    done_ = true;
    return false;  // wakes the run thread, which ends the loop
  }
  return true;
}

LiveLoop::Clock::time_point LiveLoop::wake_deadline() const {
  // Woken by a pose no listener took, else at the next control period or command deadline.
  if (run_.paused) return Clock::now() + stop_period_;
  Clock::time_point deadline = t_last_ + period_;
  if (!relay_)
    for (std::size_t i : external_) deadline = std::min(deadline, last_cmd_[i] + command_period_);
  return deadline;
}

void LiveLoop::refresh_grid() {
  // Quantised here on the run thread, from a copy of the cells taken under the mutex (a memcpy),
  // not on the receiving thread inside an iteration: quantising the paper world's 288,000 cells
  // took 0.5–1.1 ms there, which the next pose then waited for.
  GridView gv;
  std::uint64_t revision = 0;
  {
    std::lock_guard lock(mu_);
    const std::int64_t t = wall_ms();
    if (!run_.grid_refresh_due(sim_.grid(), t)) return;
    gv = sim_.grid().view();
    revision = sim_.grid().revision();
    const std::size_t cells =
        static_cast<std::size_t>(gv.width) * static_cast<std::size_t>(gv.height);
    if (gv.certainty) run_.grid_copy.assign(gv.certainty, gv.certainty + cells);
    run_.last_grid_ms = t;
  }
  gv.certainty = run_.grid_copy.empty() ? nullptr : run_.grid_copy.data();
  auto g = quantise_grid(gv, revision, run_.id);
  std::lock_guard lock(mu_);
  run_.last_grid = std::move(g);
}

bool LiveLoop::iterate() {
  const auto now = Clock::now();
  if (sim_.finished() || run_.cancel || abort_requested_) return false;
  const std::uint64_t updates_at_start = fleet_.pose_updates();
  watch_fences();
  watch_errors();
  pause_or_resume(now, watch_links(now));
  if (run_.paused) {
    keep_stopped(now);
    return true;
  }
  const bool any_fresh = take_poses();
  if (any_fresh || now >= t_last_ + period_) {
    after_step(now, step(now, updates_at_start));
  } else {
    send_commands(sim_, now, false);  // the >= 10 Hz keep-alive between poses
  }
  return true;
}

std::string LiveLoop::watch_links(Clock::time_point now) {
  std::string lost;
  for (std::size_t i : external_) {
    const LinkState l = fleet_.link(vehicle_id(i), now);
    if (l != link_[i]) {
      const char* kind = l == LinkState::lost    ? "link_lost"
                         : l == LinkState::stale ? "link_stale"
                                                 : "link_ok";
      emit(kind, vehicle_id(i), std::string(to_string(link_[i])) + "->" + to_string(l));
      link_alarms(i, link_[i], l);
      link_[i] = l;
    }
    if (l == LinkState::lost) lost += (lost.empty() ? "" : ", ") + vehicle_id(i);
  }
  return lost;
}

void LiveLoop::link_alarms(std::size_t i, LinkState from, LinkState to) {
  // One alarm per present condition: lost replaces stale, ok clears both.
  const std::string& v = vehicle_id(i);
  const WatchdogParams& w = fleet_.watchdog();
  if (to == LinkState::stale) {
    hooks_.raise_alarm({AlarmKind::link_stale, v,
                        "vehicle " + v + " not heard for " + fmt_seconds(w.stale_after_s), "",
                        std::nullopt});
  } else if (to == LinkState::lost) {
    hooks_.raise_alarm({AlarmKind::link_lost, v,
                        "vehicle " + v + " lost (not heard for " + fmt_seconds(w.lost_after_s) +
                            "); the run is paused",
                        "", std::nullopt});
  }
  if (to != LinkState::stale && from == LinkState::stale)
    hooks_.clear_alarm(AlarmKind::link_stale, v, "");
  if (to == LinkState::ok) hooks_.clear_alarm(AlarmKind::link_lost, v, "");
}

void LiveLoop::watch_errors() {
  for (std::size_t i : external_) {
    const std::string& v = vehicle_id(i);
    std::map<std::string, VehicleError> now;
    for (const VehicleError& e : fleet_.errors(v)) now.try_emplace(e.type, e);
    for (const auto& [type, e] : now) {
      if (errors_[i].count(type) > 0) continue;
      const std::string words = error_words(e);
      emit(e.order_rejection ? "order_rejected" : "vehicle_error", v, words);
      std::string message = "vehicle " + v;
      message += " reports ";
      message += words;
      hooks_.raise_alarm({AlarmKind::vehicle_error, v, std::move(message), type,
                          e.fatal ? AlarmSeverity::critical : AlarmSeverity::warning});
    }
    for (const auto& [type, e] : errors_[i]) {
      if (now.count(type) > 0) continue;
      emit("vehicle_error_cleared", v, type);
      hooks_.clear_alarm(AlarmKind::vehicle_error, v, type);
    }
    errors_[i] = std::move(now);
  }
}

void LiveLoop::set_paused(bool paused) {
  std::lock_guard lock(run_.control_mutex);
  run_.paused = paused;
}

void LiveLoop::pause_or_resume(Clock::time_point now, const std::string& lost) {
  // A stop-all paused the run from the operator's thread (its stops are sent): recorded here.
  if (run_.stop_all.exchange(false)) {
    last_stop_ = now - stop_period_;  // and repeated from now on
    emit("paused", "",
         "stop-all: every vehicle commanded to stop, simulation frozen; resume or cancel");
  }
  // A lost vehicle pauses the run; the operator's resume is taken once none is lost.
  if (!lost.empty() && !run_.paused) {
    set_paused(true);
    run_.resume = false;
    last_stop_ = now - stop_period_;  // stop at once
    emit(
        "paused", "",
        "lost: " + lost + "; every vehicle commanded to stop, simulation frozen; resume or cancel");
  }
  if (!run_.paused || !run_.resume.exchange(false)) return;
  if (!lost.empty()) {
    emit("resume_refused", "", "still lost: " + lost);
    return;
  }
  set_paused(false);
  t_last_ = now;  // the pause is not simulated time
  hooks_.emit({0, run_.id, sim_.time(), 0, "operator_action", "",
               run_.requester(&ActiveRun::Requesters::resume_by), "resume"});
  emit("resumed", "", "");
  // Relay: the leader runs its own mission and went to HOLD at the pause; it goes on.
  if (relay_)
    for (std::size_t i : external_) fleet_.resume_mission(vehicle_id(i));
}

void LiveLoop::keep_stopped(Clock::time_point now) {
  if (now - last_stop_ < stop_period_) return;
  for (std::size_t i : external_) fleet_.stop(vehicle_id(i));
  last_stop_ += stop_period_;  // on the 10 Hz grid, no drift; after a stall, from now
  if (now - last_stop_ >= stop_period_) last_stop_ = now;
  hooks_.publish();
}

bool LiveLoop::take_poses() {
  bool any_fresh = false;
  for (std::size_t i : external_) {
    fresh_[i] = 0;
    if (auto p = fleet_.pose(vehicle_id(i)); p && p->seq != last_seq_[i]) {
      sim_.set_external_pose(i, p->pose, p->has_velocity ? p->velocity : Twist{});
      last_seq_[i] = p->seq;
      fresh_[i] = 1;
      any_fresh = true;
    }
  }
  return any_fresh;
}

bool LiveLoop::step(Clock::time_point now, std::uint64_t updates_at_start) {
  // Commands go out as soon as they are decided (Simulator::step_decide), before the step's
  // lidar scans, grid update and OctoMap sync (step_sense): those are not on the pose-in →
  // command-out path. Another pose arrived meanwhile: its decision goes first, this step's lidar
  // scans and OctoMap sync follow on a later step (Simulator::kMaxDeferredSteps at most).
  const double dt = std::min(std::chrono::duration<double>(now - t_last_).count(), max_step_s_);
  bool advanced = false;
  if (dt <= 0.0) {
    send_commands(sim_, now, true);
  } else if (sim_.step_decide(dt)) {
    advanced = true;
    send_commands(sim_, now, true);
    sim_.step_sense(fleet_.pose_updates() != updates_at_start);
  }
  t_last_ = now;
  return advanced;
}

void LiveLoop::send_commands(const Simulator& s, Clock::time_point now, bool step_due) {
  // Control mode: a vehicle whose pose just came is commanded from this step; every vehicle at
  // least every command_period_. Relay mode: the vehicles run the mission themselves.
  if (relay_) return;
  std::lock_guard lock(run_.control_mutex);
  if (run_.paused) return;  // a stop-all since the iteration began
  for (std::size_t i : external_) {
    if ((fresh_[i] && step_due) || now - last_cmd_[i] >= command_period_) {
      const Twist& c = s.vehicles()[i].command;
      if (run_.held(i))  // a zone's stop_vehicle action (server/runs/run_zones.cpp)
        fleet_.stop(vehicle_id(i));
      else
        fleet_.command(vehicle_id(i), {c.v_mps, c.omega_radps, 0.5});
      last_cmd_[i] = now;
    }
  }
}

void LiveLoop::after_step(Clock::time_point now, bool advanced) {
  if (!sim_senders_.empty() && now - last_relay_ >= period_) relay_sim_states(now);
  // A step that did not advance the simulation (the first one after a resume: no time has
  // passed) records nothing: its tick is recorded already, and a second copy of its samples
  // would make the stored telemetry longer than the run.
  if (advanced) hooks_.record_step();
  // Snapshots at the control rate, not at every pose: publishing (and now and then quantising
  // the grid) would add to the next pose's latency.
  if (now - last_publish_ >= period_) {
    hooks_.publish();
    last_publish_ = now;
  }
}

void LiveLoop::relay_sim_states(Clock::time_point now) {
  for (std::size_t i : sim_senders_) {
    ExternalPose p;
    p.pose = sim_.vehicles()[i].pose;
    p.velocity = sim_.vehicles()[i].command;
    p.has_velocity = true;
    p.rx_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count();
    fleet_.relay_state(vehicle_id(i), p);
  }
  last_relay_ = now;
}

void LiveLoop::emit(const std::string& kind, const std::string& vehicle,
                    const std::string& detail) {
  hooks_.emit({0, run_.id, sim_.time(), 0, kind, vehicle, "", detail});
}

}  // namespace agv
