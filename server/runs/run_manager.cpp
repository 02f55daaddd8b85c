#include "server/runs/run_manager.hpp"

#include "server/scenario/leader_route.hpp"

#include <algorithm>
#include <filesystem>

#include "server/core/clock.hpp"
#include "server/runs/active_run.hpp"
#include "server/runs/run_zones.hpp"
#include "sim/map_geometry.hpp"

namespace agv {

namespace {

using json = nlohmann::json;

// A scenario problem path ("/mission/leader", "/params/smc/k1") as a pointer into a mission
// definition body located at `prefix` ("/mission" for POST /runs, "" for POST /missions).
std::string mission_pointer(const std::string& prefix, const std::string& path) {
  if (path.rfind("/mission", 0) == 0 && (path.size() == 8 || path[8] == '/'))
    return prefix + path.substr(8);
  return prefix + path;
}

bool has_external(const StationScenario& s) {
  return std::any_of(s.vehicles.begin(), s.vehicles.end(),
                     [](const VehicleSpec& v) { return v.source != VehicleSource::sim; });
}

// The stored run of a dispatch: its configuration and its vehicles with their roles (leader,
// followers, then the scenario's other vehicles as "idle") and sources.
NewRun new_run_of(const StationScenario& scenario, json config,
                  const std::optional<std::string>& key,
                  const std::optional<std::string>& rerun_of) {
  NewRun nr;
  nr.config = std::move(config);
  nr.idempotency_key = key;
  nr.rerun_of = rerun_of;
  const MissionSpec& m = scenario.mission;
  auto source_of = [&](const std::string& id) -> std::string {
    for (const auto& v : scenario.vehicles)
      if (v.id == id) return to_string(v.source);
    return "sim";
  };
  nr.vehicles.push_back({m.leader, "leader", source_of(m.leader)});
  for (const auto& f : m.followers) nr.vehicles.push_back({f, "follower", source_of(f)});
  for (const auto& v : scenario.vehicles)
    if (v.id != m.leader &&
        std::find(m.followers.begin(), m.followers.end(), v.id) == m.followers.end())
      nr.vehicles.push_back({v.id, "idle", to_string(v.source)});
  return nr;
}

}  // namespace

std::unique_ptr<RunManager> RunManager::create(const RunManagerOptions& options, RunStore& store,
                                               SampleWriter& writer, std::string* error) {
  std::unique_ptr<RunManager> m(new RunManager(options, store, writer));
  Result<StationScenario> def = load_scenario_file(options.default_scenario_path);
  if (!def) {
    if (error)
      *error = options.default_scenario_path + " is not a valid scenario:\n" +
               format_problems(def.problem().issues);
    return nullptr;
  }
  m->default_scenario_ = def->name;
  if (!options.scenario_dir.empty()) {
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(options.scenario_dir, ec)) {
      if (entry.path().extension() != ".json") continue;
      Result<StationScenario> l = load_scenario_file(entry.path().string());
      if (l) m->registry_.emplace(l->name, std::move(*l));
    }
  }
  // Database scenarios override files of the same name (they were PUT later).
  for (const ScenarioRecord& r : store.list_scenarios()) {
    Result<StationScenario> l = parse_scenario_json(r.definition);
    if (l) m->registry_[r.name] = std::move(*l);
  }
  m->registry_[m->default_scenario_] = *def;
  m->open_alarms();
  if (options.fleet) options.fleet->register_vehicles(def->external_vehicles());  // shown idle
  m->publish_idle(*def);
  return m;
}

RunManager::RunManager(const RunManagerOptions& options, RunStore& store, SampleWriter& writer)
    : options_(options), store_(store), writer_(writer), events_(options.event_ring) {}

RunManager::~RunManager() { stop(); }

std::shared_ptr<const Snapshot> RunManager::snapshot() const {
  std::lock_guard lock(snapshot_mutex_);
  return snapshot_;
}

std::vector<LiveEvent> RunManager::events_since(std::uint64_t after, std::size_t max,
                                                std::uint64_t* gap) const {
  return events_.since(after, max, gap);
}

std::uint64_t RunManager::last_event_id() const { return events_.last_id(); }

std::vector<std::string> RunManager::scenario_names() const {
  std::lock_guard lock(registry_mutex_);
  std::vector<std::string> names;
  for (const auto& [name, s] : registry_) names.push_back(name);
  return names;
}

std::optional<StationScenario> RunManager::scenario(const std::string& name) const {
  std::lock_guard lock(registry_mutex_);
  auto it = registry_.find(name);
  if (it == registry_.end()) return std::nullopt;
  return it->second;
}

Status RunManager::put_scenario(const std::string& name, const json& doc) {
  if (!doc.is_object())
    return invalid_scenario({{"", "must be a JSON object (a scenario document)"}});
  json d = doc;
  if (d.contains("name") && d["name"] != name)
    return invalid_scenario(
        {{"/name", "must equal the name in the URL (" + name + ") or be left out"}});
  d["name"] = name;
  Result<StationScenario> l = parse_scenario_json(d);
  if (!l) return std::move(l).take_problem();
  // A valid scenario the store cannot keep is the station's failure, not the client's: 503.
  if (!store_.put_scenario(name, scenario_to_json(*l)))
    return Problem::of(Problem::Kind::unavailable,
                       "could not store the scenario: " + store_.last_error());
  std::lock_guard lock(registry_mutex_);
  registry_[name] = std::move(*l);
  return Ok{};
}

Result<StationScenario> RunManager::resolve_mission(const json& mission,
                                                    const std::string& prefix) const {
  auto one_issue = [](std::string pointer, std::string detail) {
    return invalid_scenario({{std::move(pointer), std::move(detail)}});
  };
  if (!mission.is_object())
    return one_issue(prefix, "must be a JSON object (a mission definition)");
  std::string name = default_scenario_;
  if (auto it = mission.find("scenario"); it != mission.end()) {
    if (!it->is_string())
      return one_issue(prefix + "/scenario", "must be a string (a scenario name)");
    name = it->get<std::string>();
  }
  std::optional<StationScenario> base = scenario(name);
  if (!base) return one_issue(prefix + "/scenario", "unknown scenario \"" + name + "\"");
  json block = json::object();
  json doc = json::object();
  for (auto it = mission.begin(); it != mission.end(); ++it) {
    const std::string& k = it.key();
    if (k == "scenario" || k == "name" || k == "description") continue;
    if (k == "params" || k == "seed") {
      doc[k] = it.value();
    } else {
      block[k] = it.value();
    }
  }
  std::vector<Issue> issues;
  if (auto it = mission.find("name"); it != mission.end() && !it->is_string())
    issues.push_back({prefix + "/name", "must be a string"});
  if (auto it = mission.find("description"); it != mission.end() && !it->is_string())
    issues.push_back({prefix + "/description", "must be a string"});
  doc["mission"] = std::move(block);
  Result<StationScenario> l = parse_scenario_json(doc, &*base);
  for (const Issue& i : issues_of(l))
    issues.push_back({mission_pointer(prefix, i.pointer), i.detail});
  Result<std::vector<Zone>> zones = stored_zones(store_, name, prefix + "/scenario");
  for (const Issue& i : issues_of(zones)) issues.push_back(i);
  if (!issues.empty()) return invalid_scenario(std::move(issues));
  const bool more_zones = !zones->empty();
  merge_zones(l->world, std::move(*zones));
  // The loader planned the route around the file's zones; the stored ones change the plan.
  if (more_zones && l->world.map)
    if (Status planned = attach_leader_route(*l); !planned) {
      for (const Issue& i : planned.problem().issues)
        issues.push_back({mission_pointer(prefix, i.pointer), i.detail});
      if (issues.empty()) return std::move(planned).take_problem();
      return invalid_scenario(std::move(issues));
    }
  return l;
}

Result<DispatchedRun> RunManager::dispatch(const json& mission, const std::string& pointer_prefix,
                                           const std::optional<std::string>& key,
                                           const std::string& by) {
  Result<StationScenario> l = resolve_mission(mission, pointer_prefix);
  if (!l) return std::move(l).take_problem();
  if (Status route = check_route_against_zones(*l, pointer_prefix); !route)
    return std::move(route).take_problem();
  json config;
  config["scenario"] = scenario_to_json(*l);
  config["mission"] = mission;
  // The planned route is derived (a rerun plans it again, the same); kept for the run's review.
  if (!l->mission.route.empty()) {
    json route = json::array();
    for (const Vec2& p : l->mission.route) route.push_back({p.x, p.y});
    config["leader_route"] = std::move(route);
  }
  config["seed"] = l->seed;
  config["code_version"] = AGV_VERSION;
  // Real vehicles move in real time: a run with any is stepped at speed 1 whatever --speed says.
  config["speed"] = has_external(*l) ? 1.0 : options_.speed;
  return start(std::move(*l), std::move(config), key, std::nullopt, by);
}

Result<DispatchedRun> RunManager::rerun(const std::string& run_id,
                                        const std::optional<std::string>& key,
                                        const std::string& by) {
  std::optional<RunRecord> old = store_.get_run(run_id);
  if (!old) return Problem::of(Problem::Kind::not_found, "no run " + run_id);
  const json* sc = old->config.is_object() && old->config.contains("scenario")
                       ? &old->config["scenario"]
                       : nullptr;
  Result<StationScenario> l =
      sc != nullptr ? parse_scenario_json(*sc) : Result<StationScenario>(Problem{});
  if (!l)
    return invalid_scenario(
        {{"/rerun_of", "the stored configuration of " + run_id + " is not a valid scenario"}});
  if (has_external(*l)) {
    std::string which;
    for (const VehicleSpec& v : l->vehicles)
      if (v.source != VehicleSource::sim)
        which += (which.empty() ? "" : ", ") + v.id + " (" + to_string(v.source) + ")";
    return Problem::of(Problem::Kind::conflict,
                       "run " + run_id + " drove real vehicles (" + which +
                           "); such runs are recorded, not re-simulated: replay its telemetry, "
                           "or dispatch its mission again");
  }
  json config = old->config;
  config["code_version"] = AGV_VERSION;
  config["rerun_of"] = run_id;
  return start(std::move(*l), std::move(config), key, run_id, by);
}

std::string RunManager::conflict_with_active(const StationScenario& scenario, RunPtr* with) const {
  // A run holds every vehicle of its scenario (its world, idle ones too) and, for an external
  // vehicle, the sender that speaks for it (MAVLink system id, JSON body): two runs never command
  // or read the same vehicle.
  auto sender = [](const ExternalVehicle& v) {
    return v.spec.source == VehicleSource::mavlink
               ? "mavlink system id " + std::to_string(v.link.system_id)
               : "json body \"" + v.body_name() + "\"";
  };
  for (const auto& [id, run] : runs_) {
    for (const VehicleSpec& v : scenario.vehicles) {
      if (std::find(run->vehicles.begin(), run->vehicles.end(), v.id) != run->vehicles.end()) {
        *with = run;
        return "vehicle " + v.id + " belongs to run " + id +
               " (active); a run holds every vehicle of its scenario";
      }
      if (v.source == VehicleSource::sim) continue;
      const ExternalVehicle x{v, scenario.link_of(v.id)};
      for (const ExternalVehicle& o : run->external)
        if (o.spec.source == v.source && sender(o) == sender(x)) {
          *with = run;
          return "vehicle " + v.id + ": " + sender(x) + " is vehicle " + o.spec.id + " of run " +
                 id + " (active)";
        }
    }
  }
  if (runs_.size() >= std::max<std::size_t>(options_.max_active_runs, 1)) {
    *with = runs_.rbegin()->second;
    return std::to_string(runs_.size()) +
           " runs are active, the most this station runs at once (--max-runs)";
  }
  return {};
}

Result<DispatchedRun> RunManager::start(StationScenario scenario, json config,
                                        const std::optional<std::string>& key,
                                        const std::optional<std::string>& rerun_of,
                                        const std::string& by) {
  auto unavailable = [](std::string detail) {
    return Problem::of(Problem::Kind::unavailable, std::move(detail));
  };
  reap_finished();
  std::unique_lock lock(job_mutex_);
  if (stopping_) return unavailable("the server is shutting down");
  if (key)
    for (const auto& [id, run] : runs_)
      if (run->key == key) {
        std::optional<RunRecord> same = store_.get_run(id);
        if (!same) return unavailable("could not read run " + id + ": " + store_.last_error());
        return DispatchedRun{std::move(*same), true};
      }
  RunPtr with;
  if (std::string why = conflict_with_active(scenario, &with); !why.empty())
    return Problem::of(Problem::Kind::conflict, std::move(why));
  CreatedRun created = store_.create_run(new_run_of(scenario, std::move(config), key, rerun_of));
  if (!created.ok()) return unavailable(created.error);
  if (created.existing) return DispatchedRun{std::move(created.run), true};
  auto run = std::make_shared<ActiveRun>();
  run->id = created.run.id;
  run->key = key;
  run->order = next_order_++;
  for (const VehicleSpec& v : scenario.vehicles) run->vehicles.push_back(v.id);  // its world's
  run->external = scenario.external_vehicles();
  // The operator action is recorded before the thread can see the run (event order = seq order).
  const std::string action = rerun_of ? "rerun of " + *rerun_of : "dispatch";
  emit_action(run->id, 0.0, action, by);
  runs_[run->id] = run;
  update_fleet_locked();
  try {
    run->thread = std::thread(
        [this, run, sc = std::move(scenario)]() mutable { run_job(run, std::move(sc)); });
  } catch (const std::system_error& e) {
    runs_.erase(run->id);
    update_fleet_locked();
    lock.unlock();
    store_.set_status(run->id, RunStatus::failed,
                      std::string("could not start the run's thread: ") + e.what());
    return unavailable(std::string("could not start the run's thread: ") + e.what());
  }
  return DispatchedRun{std::move(created.run), false};
}

void RunManager::update_fleet_locked() {
  Fleet* fleet = options_.fleet;
  if (!fleet) return;
  std::vector<ExternalVehicle> specs;
  std::vector<std::pair<std::string, std::string>> edges;
  for (const auto& [id, run] : runs_) {
    specs.insert(specs.end(), run->external.begin(), run->external.end());
    edges.insert(edges.end(), run->relay_edges.begin(), run->relay_edges.end());
  }
  fleet->set_relay_edges(std::move(edges));
  // With none active the last registration stays (its vehicles shown idle, still heard).
  if (!runs_.empty()) fleet->register_vehicles(specs);
}

void RunManager::release_run(const RunPtr& run) {
  std::lock_guard lock(job_mutex_);
  if (runs_.erase(run->id) == 0) return;
  finished_.push_back(run);
  update_fleet_locked();
}

void RunManager::reap_finished() {
  std::vector<RunPtr> done;
  {
    std::lock_guard lock(job_mutex_);
    done.swap(finished_);
  }
  for (const RunPtr& r : done)
    if (r->thread.joinable() && r->thread.get_id() != std::this_thread::get_id()) r->thread.join();
}

bool RunManager::cancel(const std::string& run_id, const std::string& by) {
  {
    std::lock_guard lock(job_mutex_);
    auto it = runs_.find(run_id);
    if (it == runs_.end()) return false;
    it->second->set_requester(&ActiveRun::Requesters::cancel_by, by);
    it->second->cancel = true;
  }
  job_cv_.notify_all();
  if (options_.fleet) options_.fleet->interrupt();
  return true;
}

bool RunManager::paused(const std::string& run_id) const {
  std::lock_guard lock(job_mutex_);
  auto it = runs_.find(run_id);
  return it != runs_.end() && it->second->paused.load();
}

Status RunManager::resume(const std::string& run_id, const std::string& by) {
  auto refused = [](std::string detail) {
    return Problem::of(Problem::Kind::conflict, std::move(detail));
  };
  RunPtr run;
  {
    std::lock_guard lock(job_mutex_);
    auto it = runs_.find(run_id);
    if (it == runs_.end()) return refused("run " + run_id + " is not active");
    run = it->second;
    if (!run->paused) return refused("run " + run_id + " is not paused");
  }
  std::string lost;
  for (const ExternalVehicle& v : run->external)
    if (options_.fleet && options_.fleet->link(v.spec.id) == LinkState::lost)
      lost += (lost.empty() ? "" : ", ") + v.spec.id;
  if (!lost.empty())
    return refused("vehicle(s) still lost (no pose for " +
                   std::to_string(options_.fleet->watchdog().lost_after_s) +
                   " s or more): " + lost + "; the run stays paused");
  if (std::vector<AlarmRecord> blocking = alarms_->blocking(run_id); !blocking.empty()) {
    std::string which;
    Problem p = refused("");
    for (const AlarmRecord& a : blocking) {
      p.alarm_ids.push_back(a.id);
      which += (which.empty() ? "" : ", ") + std::to_string(a.id) + " (" + to_string(a.kind) + ")";
    }
    p.detail = "alarm(s) not acknowledged: " + which + "; acknowledge them to resume run " + run_id;
    return p;
  }
  clear_alarm(AlarmKind::stop_all, run_id, "");
  run->set_requester(&ActiveRun::Requesters::resume_by, by);
  run->resume = true;
  job_cv_.notify_all();  // a headless run waits on it
  if (options_.fleet) options_.fleet->interrupt();
  return Ok{};
}

std::optional<std::string> RunManager::active_run() const {
  std::vector<std::string> all = active_runs();
  if (all.empty()) return std::nullopt;
  return all.back();
}

std::vector<std::string> RunManager::active_runs() const {
  std::lock_guard lock(job_mutex_);
  std::vector<const ActiveRun*> list;
  for (const auto& [id, run] : runs_) list.push_back(run.get());
  std::sort(list.begin(), list.end(),
            [](const ActiveRun* a, const ActiveRun* b) { return a->order < b->order; });
  std::vector<std::string> out;
  out.reserve(list.size());
  for (const ActiveRun* r : list) out.push_back(r->id);
  return out;
}

std::shared_ptr<const GridSnapshot> RunManager::live_grid(const std::string& run_id) const {
  std::lock_guard lock(snapshot_mutex_);
  for (const auto& [order, part] : parts_)
    if (part->run_id == run_id) return part->grid;
  return nullptr;
}

void RunManager::stop() {
  if (stopped_.exchange(true)) return;
  std::vector<RunPtr> all;
  {
    std::lock_guard lock(job_mutex_);
    stopping_ = true;
    abort_requested_ = true;
    for (const auto& [id, run] : runs_) all.push_back(run);
  }
  job_cv_.notify_all();
  if (options_.fleet) options_.fleet->interrupt();
  for (const RunPtr& r : all)
    if (r->thread.joinable()) r->thread.join();
  reap_finished();
}

std::uint64_t RunManager::samples_dropped() const { return writer_.stats().samples_dropped; }

void RunManager::publish_idle(const StationScenario& s) {
  auto snap = std::make_shared<Snapshot>();
  snap->run_status = "idle";
  snap->scenario = s.name;
  snap->wall_ms = wall_ms();
  for (const auto& v : s.vehicles) {
    VehicleState st;
    st.id = v.id;
    st.body_radius_m = v.body_radius_m;
    st.pose = v.initial_pose;
    st.source = v.source;
    snap->vehicles.push_back(std::move(st));
  }
  try {
    // The grid a run would start from: over the bounds and the map, the map as its prior.
    OccupancyGrid g(world_bounds(s.world), s.params.grid);
    if (s.world.map) g.seed_prior(s.world.map->view());
    snap->grid = quantise_grid(g, "");
  } catch (const std::exception&) {
    snap->grid = std::make_shared<GridSnapshot>();
  }
  if (options_.fleet) snap->external = options_.fleet->vehicles();
  snap->runs.push_back({"", "idle", s.name, 0.0, false, 0, snap->vehicles.size(),
                        std::make_shared<const std::vector<Zone>>(s.world.zones)});
  std::lock_guard lock(snapshot_mutex_);
  ended_part_ = snap;
  compose_locked(snap);
}

void RunManager::publish(const Simulator& sim, ActiveRun& run, const std::string& status,
                         bool with_grid, bool final, bool refresh_grid) {
  auto snap = std::make_shared<Snapshot>();
  snap->run_id = run.id;
  snap->run_status = status;
  snap->scenario = sim.scenario().name;
  snap->sim_time_s = sim.time();
  snap->wall_ms = wall_ms();
  snap->vehicles = sim.vehicles();
  snap->vfh.reserve(sim.vehicles().size());
  for (std::size_t i = 0; i < sim.vehicles().size(); ++i) snap->vfh.push_back(vfh_snapshot(sim, i));
  auto& last = run.last_grid;
  if (with_grid || !last || (refresh_grid && run.grid_refresh_due(sim.grid(), snap->wall_ms))) {
    if (!last || sim.grid().revision() != last->revision || last->run_id != run.id) {
      last = quantise_grid(sim.grid(), run.id);
      run.last_grid_ms = snap->wall_ms;
    }
  }
  snap->grid = last;
  snap->paused = run.paused.load();
  if (options_.fleet) snap->external = options_.fleet->vehicles();
  if (!run.zones_shown)
    run.zones_shown = std::make_shared<const std::vector<Zone>>(sim.scenario().world.zones);
  snap->runs.push_back({run.id, status, snap->scenario, snap->sim_time_s, snap->paused, 0,
                        snap->vehicles.size(), run.zones_shown});
  std::lock_guard lock(snapshot_mutex_);
  if (final) {
    parts_.erase(run.order);
    ended_part_ = snap;
  } else {
    parts_[run.order] = snap;
  }
  compose_locked(snap);
}

void RunManager::compose_locked(const std::shared_ptr<Snapshot>& fresh) {
  std::vector<const Snapshot*> shown;
  for (const auto& [order, part] : parts_) shown.push_back(part.get());
  if (shown.empty() && ended_part_) shown.push_back(ended_part_.get());
  if (shown.empty()) return;
  if (shown.size() == 1) {
    // The common case, one world: the part itself (a copy only when another part changed).
    std::shared_ptr<Snapshot> one =
        shown[0] == fresh.get() ? fresh : std::make_shared<Snapshot>(*shown[0]);
    one->seq = ++publish_seq_;
    snapshot_ = std::move(one);
    return;
  }
  auto m = std::make_shared<Snapshot>();
  const Snapshot& newest = *shown.back();
  m->run_id = newest.run_id;
  m->run_status = newest.run_status;
  m->scenario = newest.scenario;
  m->sim_time_s = newest.sim_time_s;
  m->wall_ms = wall_ms();
  m->grid = newest.grid;
  m->paused = newest.paused;
  m->external = fresh ? fresh->external : newest.external;
  for (const Snapshot* p : shown) {
    const std::size_t offset = m->vehicles.size();
    m->vehicles.insert(m->vehicles.end(), p->vehicles.begin(), p->vehicles.end());
    m->vfh.insert(m->vfh.end(), p->vfh.begin(), p->vfh.end());
    for (RunView r : p->runs) {
      r.first_vehicle += offset;
      m->runs.push_back(std::move(r));
    }
  }
  m->seq = ++publish_seq_;
  snapshot_ = std::move(m);
}
void RunManager::emit(LiveEvent e) {
  writer_.enqueue(event_row(e));
  events_.push(std::move(e));
}

void RunManager::emit(const std::string& run_id, double t_s, const std::string& kind,
                      const std::string& vehicle, const std::string& detail) {
  emit({0, run_id, t_s, 0, kind, vehicle, "", detail});
}

void RunManager::emit_action(const std::string& run_id, double t_s, const std::string& action,
                             const std::string& by) {
  emit({0, run_id, t_s, 0, "operator_action", "", by, action});
}

void RunManager::emit_step_events(const Simulator& sim, const std::string& run_id) {
  for (const SimEvent& e : sim.step_events())
    emit({0, run_id, e.time_s, 0, to_string(e.kind), e.vehicle, e.other, e.detail});
}

}  // namespace agv
