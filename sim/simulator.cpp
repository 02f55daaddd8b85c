#include "sim/simulator.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "control/neighbour_grid.hpp"
#include "sim/map_geometry.hpp"
#include "sim/worker_pool.hpp"

namespace agv {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Standard normal sample from a 64-bit engine by Box–Muller, written out so that the sequence
/// does not depend on the standard library's distribution implementation.
double standard_normal(std::mt19937_64& rng) {
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;          // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

void hash_double(std::uint64_t& h, double v) {
  const auto bits = std::bit_cast<std::uint64_t>(v);
  h = fnv1a(&bits, sizeof bits, h);
}

double steps_ratio(double a, double b) { return std::max(1.0, std::round(a / b)); }

/// The leader's path: from where it is, then the planned route (past its start) or, without one,
/// the waypoints.
WaypointPath build_leader_path(Vec2 start, const MissionSpec& m) {
  std::vector<Vec2> pts{start};
  if (m.route.size() >= 2)
    pts.insert(pts.end(), m.route.begin() + 1, m.route.end());
  else
    pts.insert(pts.end(), m.waypoints.begin(), m.waypoints.end());
  return WaypointPath(std::move(pts));
}

}  // namespace

std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

const char* to_string(VehicleRole r) { return enum_name(kVehicleRoleNames, r, "idle"); }

const char* to_string(EventKind k) { return enum_name(kEventKindNames, k, "finished"); }

Simulator::Simulator(Scenario scenario, unsigned threads)
    : scenario_(std::move(scenario)),
      lidar_(scenario_.params.lidar),
      pool_(std::make_unique<WorkerPool>(threads)) {
  scan_scratch_.resize(pool_->size());
  const Parameters& prm = scenario_.params;
  if (auto problems = prm.validate(); !problems.empty())
    throw std::invalid_argument("invalid parameters: " + problems.front());
  if (scenario_.vehicles.empty()) throw std::invalid_argument("scenario has no vehicles");

  // The grid covers the bounds and the map, and starts from the map (OccupancyGrid::seed_prior).
  grid_ = std::make_unique<OccupancyGrid>(world_bounds(scenario_.world), prm.grid);
  if (scenario_.world.map) grid_->seed_prior(scenario_.world.map->view());
  lidar_every_ =
      static_cast<std::uint64_t>(steps_ratio(prm.lidar.period_s, prm.sim.control_period_s));
  sync_every_ = static_cast<std::uint64_t>(
      steps_ratio(prm.grid.octomap_sync_period_s, prm.sim.control_period_s));

  const std::size_t n = scenario_.vehicles.size();
  std::unordered_map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < n; ++i) {
    const VehicleSpec& v = scenario_.vehicles[i];
    if (!index.emplace(v.id, i).second) throw std::invalid_argument("duplicate vehicle id " + v.id);
    VehicleState s;
    s.id = v.id;
    s.body_radius_m = v.body_radius_m;
    max_body_radius_m_ = std::max(max_body_radius_m_, v.body_radius_m);
    s.pose = v.initial_pose;
    s.source = v.source;
    states_.push_back(s);
    guidance_.emplace_back(prm.guidance, prm.smc, prm.drive, prm.vfh, prm.recovery);
    rng_.emplace_back(splitmix64(scenario_.seed ^ splitmix64(i)));
  }
  scans_.resize(n);
  scan_pose_.resize(n);
  decision_scan_.resize(n);
  motion_.resize(n);
  graph_node_.assign(n, -1);

  // Mission: graph nodes are [leader, followers...].
  const MissionSpec& m = scenario_.mission;
  auto lookup = [&](const std::string& id) {
    auto it = index.find(id);
    if (it == index.end()) throw std::invalid_argument("mission names unknown vehicle " + id);
    return it->second;
  };
  leader_ = lookup(m.leader);
  mission_index_.push_back(leader_);
  for (const auto& f : m.followers) mission_index_.push_back(lookup(f));
  for (std::size_t k = 0; k < mission_index_.size(); ++k) {
    graph_node_[mission_index_[k]] = static_cast<int>(k);
    states_[mission_index_[k]].role = k == 0 ? VehicleRole::leader : VehicleRole::follower;
  }
  const std::size_t nodes = mission_index_.size();
  if (m.adjacency.empty()) {
    graph_ = FormationGraph::star(nodes, 0);
  } else {
    std::string err;
    graph_ = FormationGraph::create(m.adjacency, 0, &err);
    if (!graph_) throw std::invalid_argument("topology: " + err);
  }
  const std::vector<Vec2> follower_slots = mission_follower_slots(scenario_);
  slots_.push_back({0.0, 0.0});
  slots_.insert(slots_.end(), follower_slots.begin(), follower_slots.end());

  path_ = build_leader_path(states_[leader_].pose.position(), m);

  measured_velocity_.assign(n, Twist{});
  decision_pose_.resize(n);
  sent_.assign(n, Twist{});
  pose_history_.resize(n);
  sent_history_.resize(n);
  // step(dt): vehicle i's first scan at period·(1 + i/n) when staggered (spread over one period).
  next_lidar_s_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    next_lidar_s_[i] =
        prm.lidar.period_s *
        (1.0 + (prm.lidar.stagger ? static_cast<double>(i) / static_cast<double>(n) : 0.0));
  next_sync_s_ = prm.grid.octomap_sync_period_s;
  obstacle_contact_.assign(n, 0);
  blocked_.assign(n, 0);
  metrics_.min_inter_agv_distance_m = kInf;
  metrics_.min_obstacle_clearance_m = kInf;
  metrics_.state_hash = fnv1a(scenario_.name.data(), scenario_.name.size());
  lidar_deferred_.assign(n, 0);
  lidar_due_.assign(n, 1);
  sense(lidar_due_);  // a first scan of every vehicle before the first decision
  update_metrics_and_events();
}

Simulator::~Simulator() = default;

MotionQuality Simulator::motion_total() const {
  MotionQuality total;
  for (const MotionQualityMeter& m : motion_) total.combine(m.result());
  return total;
}

const std::vector<Vec2>& Simulator::refresh_positions() {
  pos_.resize(states_.size());
  for (std::size_t i = 0; i < states_.size(); ++i) pos_[i] = states_[i].pose.position();
  return pos_;
}

std::vector<Disc> Simulator::dynamic_obstacles() const {
  std::vector<Disc> out;
  dynamic_obstacles(out);
  return out;
}

void Simulator::dynamic_obstacles(std::vector<Disc>& out) const {
  out.clear();
  for (const auto& d : scenario_.world.dynamic_obstacles)
    out.push_back({d.position_at(time_s_), d.radius_m});
}

void Simulator::scan_vehicle(std::size_t i, ScanScratch& scratch) {
  const World& w = scenario_.world;
  const double range = scenario_.params.lidar.range_max_m;
  const std::vector<Vec2>& pos = pos_;
  const Vec2 o = pos[i];
  std::vector<std::size_t>& statics = scratch.statics;
  statics.clear();
  for (std::size_t k = 0; k < w.obstacles.size(); ++k) {
    const Circle bc = bounding_circle(w.obstacles[k].shape);
    if (norm(bc.center - o) <= range + bc.radius_m) statics.push_back(k);
  }
  std::vector<Disc>& near_moving = scratch.near_moving;
  near_moving.clear();
  for (const Disc& d : moving_)
    if (norm(d.center - o) <= range + d.radius_m) near_moving.push_back(d);
  std::vector<Disc>& near_vehicles = scratch.near_vehicles;
  near_vehicles.clear();
  neighbours_.query(o, range + max_body_radius_m_, scratch.query, [&](std::size_t j) {
    if (j != i) near_vehicles.push_back({pos[j], states_[j].body_radius_m});
  });
  auto& rng = rng_[i];
  scan_pose_[i] = states_[i].pose;  // a decision under latency reads the scan from its own pose
  lidar_.scan(
      states_[i].pose, w, statics, near_moving, near_vehicles,
      [&rng] { return standard_normal(rng); }, scans_[i]);
}

void Simulator::sense(const std::vector<std::uint8_t>& due) {
  if (std::find(due.begin(), due.end(), std::uint8_t{1}) == due.end()) return;
  const std::size_t n = states_.size();
  const double range = scenario_.params.lidar.range_max_m;
  dynamic_obstacles(moving_);

  const std::vector<Vec2>& pos = refresh_positions();
  neighbours_.build(pos, range + max_body_radius_m_);

  scan_vehicles(due);
  // All scans come from one snapshot; they enter the shared grid in vehicle order. Returns on
  // fleet vehicles are skipped: vehicles are handled by repulsion, and would smear the map.
  inserts_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!due[i]) continue;
    ScanInsert ins;
    ins.origin = pos[i];
    ins.heading_rad = states_[i].pose.theta;
    ins.ranges = scans_[i].ranges;
    ins.angles = lidar_.angles();
    ins.max_range_m = range;
    ins.skip = scans_[i].vehicle_mask;
    inserts_.push_back(ins);
  }
  grid_->insert_scans(inserts_, pool_.get());
}

bool Simulator::set_external_pose(std::size_t i, const Pose2& pose, const Twist& velocity) {
  if (!is_external(i)) return false;
  states_[i].pose = pose;
  measured_velocity_[i] = velocity;
  return true;
}

void Simulator::step() {
  if (decide_phase(scenario_.params.sim.control_period_s, true)) sense_phase(true, false);
}

void Simulator::step(double dt_s) {
  if (step_decide(dt_s)) step_sense(false);
}

bool Simulator::step_decide(double dt_s) {
  if (!(dt_s > 0.0)) return false;
  sense_pending_ = decide_phase(dt_s, false);
  return sense_pending_;
}

void Simulator::step_sense(bool defer) {
  if (!sense_pending_) return;
  sense_pending_ = false;
  sense_phase(false, defer);
}

bool Simulator::decide_phase(double dt, bool fixed) {
  if (finished_) return false;
  step_events_.clear();
  decide_all(dt);
  integrate_all(dt);
  sync_due_ = schedule_sensing(dt, fixed);
  return true;
}

void Simulator::sense_phase(bool fixed, bool defer) {
  // 4. Sense the new state (lidar at its own rate), then metrics and events. A real-time step
  // may postpone the sensing by a few steps while the caller has the next decision waiting.
  bool sync_due = sync_due_;
  if (!fixed) sync_due = defer_sensing(sync_due, defer);
  sense(lidar_due_);
  if (sync_due) grid_->sync_octomap();
  update_metrics_and_events();
  if (relay()) judge_measured_goal();
  finish_if_done();
}

void Simulator::perceive_poses(double dt) {
  const SimParams& sp = scenario_.params.sim;
  const bool latency = has_latency();
  const double keep = sp.pose_latency_s + sp.command_latency_s + dt;
  for (std::size_t i = 0; i < states_.size(); ++i) {
    const VehicleState& s = states_[i];
    if (!latency) {
      decision_pose_[i] = s.pose;
      continue;
    }
    Pose2 measured = s.pose;  // external: as measured, its link's latency included
    double measured_s = time_s_ - sp.pose_latency_s;
    if (s.source == VehicleSource::sim) {
      pose_history_[i].push(time_s_, s.pose, keep);
      const auto* taken = pose_history_[i].item_at(measured_s);
      measured = taken->value;
      measured_s = taken->time_s;
    }
    decision_pose_[i] = sp.latency_prediction
                            ? predict_pose(measured, measured_s, time_s_ + sp.command_latency_s,
                                           sent_history_[i], sp.command_latency_s)
                            : measured;
  }
}

Twist Simulator::applied_command(std::size_t i) const {
  const SimParams& sp = scenario_.params.sim;
  if (!has_latency() || states_[i].source != VehicleSource::sim) return commands_[i];
  return acting_command(sent_history_[i], time_s_, sp.command_latency_s);
}

void Simulator::decide_all(double dt) {
  const std::size_t n = states_.size();
  // 1. Snapshot quantities shared by every decision, from the decision poses.
  perceive_poses(dt);
  pos_.resize(n);
  for (std::size_t i = 0; i < n; ++i) pos_[i] = decision_pose_[i].position();
  const std::vector<Vec2>& pos = pos_;
  compute_repulsion(pos, scenario_.params.repulsion, repulsion_);
  node_pos_.resize(mission_index_.size());
  for (std::size_t k = 0; k < mission_index_.size(); ++k) node_pos_[k] = pos[mission_index_[k]];
  const VehicleState& lead = states_[leader_];
  const Pose2& lead_pose = decision_pose_[leader_];
  const DecisionContext ctx{lead,
                            lead_pose,
                            sent_[leader_],
                            pos,
                            grid_->view(),
                            relay(),
                            lead.mode == GuidanceMode::hold,
                            Vec2{std::cos(lead_pose.theta), std::sin(lead_pose.theta)}};
  // 2. Decide (all from the snapshot).
  commands_.assign(n, Twist{});
  decide_vehicles(ctx, dt);
}

void Simulator::decide(std::size_t i, const DecisionContext& ctx, double dt,
                       std::vector<SimEvent>& events) {
  const Pose2& lead_pose = ctx.lead_pose;
  const Twist& lead_command = ctx.lead_command;
  const std::vector<Vec2>& pos = ctx.pos;
  const std::vector<Vec2>& node_pos = node_pos_;
  std::vector<Twist>& commands = commands_;
  VehicleState& s = states_[i];
  const int node = graph_node_[i];
  s.repulsion = repulsion_.force[i];
  s.repulsion_magnitude = repulsion_.magnitude[i];
  if (node < 0) {  // not in the mission: stands still
    s.mode = GuidanceMode::idle;
    commands[i] = {};
    return;
  }
  GuidanceInput in;
  in.pose = decision_pose_[i];
  in.is_leader = node == 0;
  in.path = &path_;
  in.repulsion = s.repulsion;
  in.speed_mps = scenario_.mission.speed_mps;
  in.vfh.ranges = scans_[i].vfh_ranges;
  in.vfh.angles = lidar_.angles();
  if (has_latency()) {  // the scan as seen from the decision pose (docs/algorithms.md, Latency)
    scan_in_frame(scan_pose_[i], decision_pose_[i], in.vfh.ranges, in.vfh.angles,
                  decision_scan_[i]);
    in.vfh.ranges = decision_scan_[i].ranges;
    in.vfh.angles = decision_scan_[i].angles;
  }
  in.vfh.grid = ctx.view;
  in.time_s = time_s_;
  if (!in.is_leader) {
    const auto k = static_cast<std::size_t>(node);
    const Vec2 e = formation_error(*graph_, k, node_pos, slots_, lead_pose.theta);
    in.formation_error = e;
    const Vec2 slot = pos[i] + e;
    in.slot_pose = {slot.x, slot.y, lead_pose.theta};
    in.leader_position = lead_pose.position();
    // Slot velocity: the leader's velocity plus ω × (slot offset), eq. (9) differentiated.
    const Vec2 r = rotate(slots_[k], lead_pose.theta);
    in.slot_velocity =
        lead_command.v_mps * ctx.lead_dir + lead_command.omega_radps * Vec2{-r.y, r.x};
    in.leader_omega_radps = lead_command.omega_radps;
    in.leader_holding = ctx.leader_holding;
    s.slot = slot;
    s.formation_error_m = norm(e);
  }
  if (ctx.relay_mode && s.source != VehicleSource::sim) {  // it runs its own control
    s.mode = GuidanceMode::idle;
    commands[i] = measured_velocity_[i];
    return;
  }
  GuidanceOutput out;
  guidance_[i].step(in, out);
  if (out.mode != s.mode && s.mode != GuidanceMode::idle)
    events.push_back({time_s_, EventKind::mode_change, s.id, "",
                      std::string(to_string(s.mode)) + "->" + to_string(out.mode)});
  s.mode = out.mode;
  if (!in.is_leader) s.slot = out.target;  // the slot, or its free point (slot_free_point)
  s.vfh_target_rad = out.target_rad;
  s.vfh_steering_rad = out.steering_rad;
  // What a platform can follow: the command changes by at most the acceleration limits. External
  // vehicles are sent this same command (the live loop sends vehicles()[i].command).
  commands[i] = zone_limited(i, out.command, dt);
  if (out.no_free_direction && !blocked_[i])  // counted in decide_vehicles, in order
    events.push_back({time_s_, EventKind::no_free_direction, s.id, "", ""});
  blocked_[i] = out.no_free_direction ? 1 : 0;
  if (in.is_leader && out.goal_reached && !metrics_.goal_reached) {
    metrics_.goal_reached = true;
    goal_time_s_ = time_s_;
    events.push_back({time_s_, EventKind::goal_reached, s.id, "", ""});
  }
}

Twist Simulator::zone_limited(std::size_t i, const Twist& wanted, double dt) const {
  const DriveParams& drive = scenario_.params.drive;
  const std::vector<Zone>& zones = scenario_.world.zones;
  if (zones.empty()) return limit_acceleration(sent_[i], wanted, dt, drive);
  // Slow zones: the wanted speed is capped from the braking distance on, so the acceleration
  // limit slows the vehicle down before it enters; inside, the command itself is capped.
  const Vec2 p = pos_[i];
  const double r = states_[i].body_radius_m;
  const Twist capped =
      cap_speed(wanted, slow_zone_cap(zones, p, r, sent_[i].v_mps, drive.max_linear_accel_mps2));
  return cap_speed(limit_acceleration(sent_[i], capped, dt, drive), speed_limit_at(zones, p, r));
}

void Simulator::integrate_all(double dt) {
  const Parameters& prm = scenario_.params;
  // 3. Integrate all (external vehicles move by themselves: their next pose is measured).
  for (std::size_t i = 0; i < states_.size(); ++i) {
    VehicleState& s = states_[i];
    sent_[i] = commands_[i];
    if (has_latency()) {
      const SimParams& sp = prm.sim;
      sent_history_[i].push(time_s_, commands_[i], sp.pose_latency_s + sp.command_latency_s + dt);
    }
    s.command = applied_command(i);
    s.wheels = wheel_speeds(s.command, prm.drive);
    if (s.source == VehicleSource::sim) s.pose = integrate(s.pose, s.command, dt);
    motion_[i].add(time_s_, dt, s.mode, s.command);
  }
}

bool Simulator::schedule_sensing(double dt, bool fixed) {
  const Parameters& prm = scenario_.params;
  const std::size_t n = states_.size();
  ++steps_;
  bool sync_due = false;
  if (fixed) {
    time_s_ = static_cast<double>(steps_) * dt;
    const bool all_due = steps_ % lidar_every_ == 0;
    for (std::size_t i = 0; i < n; ++i)
      lidar_due_[i] = prm.lidar.stagger
                          ? static_cast<std::uint8_t>((steps_ + i) % lidar_every_ == 0)
                          : static_cast<std::uint8_t>(all_due);
    sync_due = steps_ % sync_every_ == 0;
  } else {
    time_s_ += dt;
    // Periods in time, per vehicle; after a long gap one scan, not a burst of catch-up scans.
    constexpr double kSlack = 1e-9;
    for (std::size_t i = 0; i < n; ++i) {
      lidar_due_[i] = time_s_ >= next_lidar_s_[i] - kSlack ? 1 : 0;
      if (lidar_due_[i])
        next_lidar_s_[i] = std::max(next_lidar_s_[i] + prm.lidar.period_s, time_s_ + kSlack);
    }
    if (time_s_ >= next_sync_s_ - kSlack) {
      sync_due = true;
      next_sync_s_ = std::max(next_sync_s_ + prm.grid.octomap_sync_period_s, time_s_ + kSlack);
    }
  }
  return sync_due;
}

bool Simulator::defer_sensing(bool sync_due, bool defer) {
  const std::size_t n = states_.size();
  for (std::size_t i = 0; i < n; ++i)
    lidar_due_[i] = static_cast<std::uint8_t>(lidar_due_[i] | lidar_deferred_[i]);
  sync_due = sync_due || sync_deferred_;
  const bool any_due = sync_due || std::find(lidar_due_.begin(), lidar_due_.end(),
                                             std::uint8_t{1}) != lidar_due_.end();
  if (any_due && deferred_steps_ < kMaxDeferredSteps && defer) {
    lidar_deferred_ = lidar_due_;
    sync_deferred_ = sync_due;
    ++deferred_steps_;
    std::fill(lidar_due_.begin(), lidar_due_.end(), std::uint8_t{0});
    sync_due = false;
  } else {
    std::fill(lidar_deferred_.begin(), lidar_deferred_.end(), std::uint8_t{0});
    sync_deferred_ = false;
    deferred_steps_ = 0;
  }
  return sync_due;
}

// Relay mode: an external leader or follower runs its own control, so "at the goal" and "in
// the slot" are judged from the measured poses (capture_enter_m: the guidance's own "close").
void Simulator::judge_measured_goal() {
  const Parameters& prm = scenario_.params;
  const double close_m = prm.guidance.capture_enter_m;
  const VehicleState& l = states_[leader_];
  if (l.source != VehicleSource::sim && !metrics_.goal_reached &&
      !scenario_.mission.waypoints.empty() &&
      norm(l.pose.position() - scenario_.mission.waypoints.back()) <= close_m) {
    metrics_.goal_reached = true;
    goal_time_s_ = time_s_;
    step_events_.push_back({time_s_, EventKind::goal_reached, l.id, "", "measured"});
  }
}

void Simulator::judge_formation() {
  const Parameters& prm = scenario_.params;
  const bool relay_mode = relay();
  double final_err = 0.0;
  metrics_.out_of_formation.clear();
  for (std::size_t k = 1; k < mission_index_.size(); ++k) {
    const VehicleState& f = states_[mission_index_[k]];
    final_err = std::max(final_err, f.formation_error_m);
    // An external follower in relay mode runs its own control: judged as for settling.
    const double tolerance = relay_mode && f.source != VehicleSource::sim
                                 ? prm.guidance.capture_enter_m
                                 : prm.sim.formation_tolerance_m;
    if (f.formation_error_m > tolerance)
      metrics_.out_of_formation.push_back({f.id, f.formation_error_m});
  }
  metrics_.final_formation_error_m = final_err;
}

void Simulator::finish_if_done() {
  const Parameters& prm = scenario_.params;
  const bool relay_mode = relay();
  // 5. End of run.
  bool settled = metrics_.goal_reached;
  for (std::size_t k = 1; k < mission_index_.size() && settled; ++k) {
    const VehicleState& f = states_[mission_index_[k]];
    settled = relay_mode && f.source != VehicleSource::sim
                  ? f.formation_error_m <= prm.guidance.capture_enter_m
                  : f.mode == GuidanceMode::hold;
  }
  const bool settle_timeout = goal_time_s_ && time_s_ - *goal_time_s_ >= prm.sim.settle_time_s;
  if (settled || settle_timeout || time_s_ >= prm.sim.duration_s - 1e-9) {
    finished_ = true;
    grid_->sync_octomap();
    judge_formation();
    step_events_.push_back(
        {time_s_, EventKind::finished, "", "",
         settled ? "settled" : (settle_timeout ? "settle_timeout" : "duration")});
  }
}

void Simulator::update_metrics_and_events() {
  const std::size_t n = states_.size();
  dynamic_obstacles(moving_);

  // Obstacle clearance and collisions with obstacles.
  find_nearest_obstacles();
  for (std::size_t i = 0; i < n; ++i) {
    VehicleState& s = states_[i];
    const auto& [best, best_id] = nearest_[i];
    s.nearest_obstacle_m = best;
    metrics_.min_obstacle_clearance_m = std::min(metrics_.min_obstacle_clearance_m, best);
    const bool contact = best < 0.0;
    if (contact && !obstacle_contact_[i]) {
      ++metrics_.collisions;
      step_events_.push_back({time_s_, EventKind::collision_obstacle, s.id, best_id, ""});
    }
    obstacle_contact_[i] = contact ? 1 : 0;
  }

  // Vehicle–vehicle distances and collisions (hash grid, not all pairs).
  const std::vector<Vec2>& pos = refresh_positions();
  const double reach = std::max(2.0 * max_body_radius_m_, scenario_.params.repulsion.r_out_m);
  neighbours_.build(pos, reach);
  metrics_.min_inter_agv_distance_m =
      std::min(metrics_.min_inter_agv_distance_m, find_vehicle_contacts(reach));
  std::vector<std::pair<std::size_t, std::size_t>>& contacts = contacts_;
  for (const auto& c : contacts) {
    if (std::find(vehicle_contacts_.begin(), vehicle_contacts_.end(), c) ==
        vehicle_contacts_.end()) {
      ++metrics_.collisions;
      step_events_.push_back(
          {time_s_, EventKind::collision_vehicle, states_[c.first].id, states_[c.second].id, ""});
    }
  }
  vehicle_contacts_.swap(contacts);

  // Formation error statistics while the mission moves (before the leader's goal).
  if (!metrics_.goal_reached) {
    for (std::size_t k = 1; k < mission_index_.size(); ++k) {
      const double e = states_[mission_index_[k]].formation_error_m;
      formation_sq_sum_ += e * e;
      ++formation_samples_;
    }
  }
  metrics_.formation_rms_error_m =
      formation_samples_ ? std::sqrt(formation_sq_sum_ / static_cast<double>(formation_samples_))
                         : 0.0;

  // State hash: every vehicle's pose and command, bit for bit, every tick.
  std::uint64_t h = metrics_.state_hash;
  for (const VehicleState& s : states_) {
    hash_double(h, s.pose.x);
    hash_double(h, s.pose.y);
    hash_double(h, s.pose.theta);
    hash_double(h, s.command.v_mps);
    hash_double(h, s.command.omega_radps);
  }
  metrics_.state_hash = h;
  metrics_.sim_time_s = time_s_;
  metrics_.steps = steps_;
}

}  // namespace agv
