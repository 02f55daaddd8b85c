#include "control/guidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace agv {

namespace {

Vec2 unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

}  // namespace

std::vector<std::string> GuidanceParams::validate() const {
  return check_params<GuidanceParams>(*this, kGuidanceFields, kGuidanceOrders);
}

const char* to_string(GuidanceMode m) { return enum_name(kGuidanceModeNames, m, "idle"); }

// ---------------------------------------------------------------------------------------------
// WaypointPath

WaypointPath::WaypointPath(std::vector<Vec2> waypoints) : points_(std::move(waypoints)) {
  cumulative_.reserve(points_.size());
  double s = 0.0;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    if (i > 0) s += norm(points_[i] - points_[i - 1]);
    cumulative_.push_back(s);
  }
}

double WaypointPath::project(Vec2 p, std::size_t& segment) const {
  if (points_.size() < 2) {
    segment = 0;
    return 0.0;
  }
  const std::size_t last_segment = points_.size() - 2;
  segment = std::min(segment, last_segment);
  // Look at the current segment and the next one only: progress never goes back, and a path
  // that later passes near itself cannot capture the projection early.
  double best_d2 = std::numeric_limits<double>::infinity();
  double best_s = cumulative_[segment];
  std::size_t best_seg = segment;
  for (std::size_t k = segment; k <= std::min(segment + 1, last_segment); ++k) {
    const Vec2 a = points_[k], b = points_[k + 1];
    const Vec2 ab = b - a;
    const double len2 = squared_norm(ab);
    double t = len2 > 0.0 ? dot(p - a, ab) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    const Vec2 q = a + t * ab;
    const double d2 = squared_norm(p - q);
    // On equal distance (a corner) prefer the later segment so the vehicle moves on.
    if (d2 <= best_d2) {
      best_d2 = d2;
      best_seg = k;
      best_s = cumulative_[k] + t * std::sqrt(len2);
    }
  }
  segment = best_seg;
  return best_s;
}

Vec2 WaypointPath::point_at(double s) const {
  if (points_.empty()) return {};
  if (s <= 0.0) return points_.front();
  if (s >= length()) return points_.back();
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  const std::size_t k = static_cast<std::size_t>(it - cumulative_.begin());  // s < cumulative_[k]
  const double seg_len = cumulative_[k] - cumulative_[k - 1];
  const double t = seg_len > 0.0 ? (s - cumulative_[k - 1]) / seg_len : 0.0;
  return points_[k - 1] + t * (points_[k] - points_[k - 1]);
}

Vec2 WaypointPath::tangent_at(double s) const {
  if (points_.size() < 2) return {1.0, 0.0};
  std::size_t k = 1;
  while (k + 1 < points_.size() && cumulative_[k] <= s) ++k;
  // Skip zero-length segments.
  Vec2 d = points_[k] - points_[k - 1];
  while (squared_norm(d) == 0.0 && k + 1 < points_.size()) {
    ++k;
    d = points_[k] - points_[k - 1];
  }
  const Vec2 u = normalized(d);
  return squared_norm(u) > 0.0 ? u : Vec2{1.0, 0.0};
}

// ---------------------------------------------------------------------------------------------
// Guidance

Guidance::Guidance(const GuidanceParams& g, const SmcParams& smc, const DriveParams& drive,
                   const VfhParams& vfh, const RecoveryParams& recovery)
    : g_(g),
      smc_(smc),
      drive_(drive),
      vfh_(vfh),
      recovery_params_(recovery),
      recovery_(recovery, g.turn_in_place_radps) {}

void Guidance::reset() {
  vfh_.reset();
  recovery_.reset();
  segment_ = 0;
  goal_reached_ = false;
  mode_ = GuidanceMode::idle;
  mode_since_s_ = 0.0;
}

std::optional<Guidance::Plan> Guidance::plan_leader(const GuidanceInput& in) {
  const Pose2& pose = in.pose;
  const Vec2 p = pose.position();
  Plan plan;
  plan.hold_heading = pose.theta;
  if (in.path == nullptr || in.path->points().size() < 2) return std::nullopt;
  const WaypointPath& path = *in.path;
  const double s = path.project(p, segment_);
  const Vec2 goal = path.points().back();
  const double remaining = std::max(path.length() - s, norm(goal - p));
  if (goal_reached_ || norm(goal - p) < g_.goal_tolerance_m) {
    goal_reached_ = true;
    plan.hold = true;
  }
  const double v_des = std::min(in.speed_mps, g_.stop_gain_per_s * remaining);
  const Vec2 carrot = path.point_at(std::min(s + g_.lookahead_m, path.length()));
  const Vec2 to_carrot = carrot - p;
  const Vec2 dir = squared_norm(to_carrot) > 1e-12 ? normalized(to_carrot) : path.tangent_at(s);
  plan.desired = v_des * dir;
  const Vec2 foot = path.point_at(s);
  const Vec2 tangent = path.tangent_at(s);
  plan.track_error_m = norm(p - foot);
  plan.track_ref.pose = {foot.x, foot.y, std::atan2(tangent.y, tangent.x)};
  plan.track_ref.v_mps = v_des;
  plan.track_ref.omega_radps = 0.0;  // piecewise-linear path
  return plan;
}

Guidance::Plan Guidance::plan_follower(const GuidanceInput& in) const {
  Plan plan;
  plan.hold_heading = in.pose.theta;
  // Eq. (9), metres from the vehicle to its slot; to the slot's nearest free point instead when
  // the slot lies in an obstacle of the grid (control/recovery.hpp, slot_free_point).
  const std::optional<Vec2> free =
      slot_free_point(in.vfh.grid, in.leader_position, in.slot_pose.position(), recovery_params_);
  plan.target = free.value_or(in.slot_pose.position());
  const Vec2 e = free ? *free - in.pose.position() : in.formation_error;
  plan.track_error_m = norm(e);
  if (in.leader_holding && plan.track_error_m < g_.slot_tolerance_m) {
    plan.hold = true;
    plan.hold_heading = in.slot_pose.theta;
  }
  plan.desired = in.slot_velocity + g_.formation_gain_per_s * e;
  if (in.leader_holding && !plan.hold) {
    // The slot stands still: creep in at a floor speed, because ever smaller speeds converge
    // ever more slowly and the lateral term of eq. (6) vanishes with v_r (docs/algorithms.md).
    const double sp = norm(plan.desired);
    const double floor = std::min(2.0 * g_.min_speed_mps + 1e-9, 0.1);
    if (sp > 0.0 && sp < floor) plan.desired = (floor / sp) * plan.desired;
  }
  plan.track_ref.pose = {plan.target.x, plan.target.y, in.slot_pose.theta};
  const Vec2 heading = unit(in.slot_pose.theta);
  plan.track_ref.v_mps = dot(in.slot_velocity, heading);
  plan.track_ref.omega_radps = in.leader_omega_radps;
  return plan;
}

Vec2 Guidance::desired_velocity(const GuidanceInput& in, const Plan& plan) const {
  // Repulsion (eq. 12) joins as a velocity term, eq. (13) read as docs/algorithms.md explains.
  Vec2 desired = plan.desired + g_.repulsion_gain_mps * in.repulsion;
  const double v_cap = in.is_leader ? std::min(in.speed_mps, drive_.max_speed_mps)
                                    : drive_.max_speed_mps * g_.follower_speed_margin;
  const double speed = norm(desired);
  if (speed > v_cap) desired = (v_cap / speed) * desired;
  return desired;
}

Guidance::Wanted Guidance::wanted_mode(const GuidanceInput& in, const Plan& plan, double speed,
                                       const GuidanceOutput& out) const {
  if (plan.hold || speed < g_.min_speed_mps) return {GuidanceMode::hold, false};
  // No free direction: the recovery has taken it (Guidance::recover); a safety rule.
  if (!out.steering_rad) return {GuidanceMode::blocked, true};
  const bool deflected = std::abs(wrap_angle(*out.steering_rad - out.target_rad)) > 1e-3;
  const bool repelled = squared_norm(in.repulsion) > 0.0;
  // Full pose tracking near the path/slot with nothing in the way (capture hysteresis);
  // otherwise heading guidance along the VFH+ direction. Once the leader holds, the slot stands
  // still and eq. (6)-(8) cannot remove a lateral error (v_r = 0): creep in with heading
  // guidance instead.
  const bool creeping = !in.is_leader && in.leader_holding;
  const bool clear = !deflected && !repelled && !creeping;
  const bool tracking = mode_ == GuidanceMode::track;
  if (tracking ? clear && plan.track_error_m <= g_.capture_leave_m
               : clear && plan.track_error_m < g_.capture_enter_m)
    return {GuidanceMode::track, false};
  if (!deflected && !repelled) return {GuidanceMode::approach, false};
  // Avoid at once when an obstacle is within the override distance.
  double nearest = std::numeric_limits<double>::infinity();
  for (const double r : in.vfh.ranges)
    if (r < nearest) nearest = r;  // NaN (fleet vehicles) compares false
  return {GuidanceMode::avoid, nearest < g_.mode_dwell_override_m};
}

GuidanceMode Guidance::settle_mode(const Wanted& wanted, double time_s) {
  const bool free =
      mode_ == GuidanceMode::idle || wanted.safety || time_s - mode_since_s_ >= g_.mode_dwell_s;
  if (wanted.mode != mode_ && free) {
    mode_ = wanted.mode;
    mode_since_s_ = time_s;
  }
  return mode_;
}

void Guidance::command(const GuidanceInput& in, const Plan& plan, double speed,
                       GuidanceOutput& out) const {
  const Pose2& pose = in.pose;
  switch (out.mode) {
    case GuidanceMode::idle:
      return;
    case GuidanceMode::hold:
      // Stand still; turn to the hold heading with the SMC's heading row (v_r = 0,
      // e_x = e_y = 0). Without a hold heading the vehicle's own: it just stands.
      out.reference.pose = {pose.x, pose.y, plan.hold ? plan.hold_heading : pose.theta};
      out.error = pose_error(pose, out.reference.pose);
      if (std::abs(out.error.etheta_rad) > g_.hold_heading_tolerance_rad) {
        Twist c = smc_control(out.error, out.reference, smc_);
        c.v_mps = 0.0;
        out.command = saturate(c, drive_);
      }
      return;
    case GuidanceMode::blocked:
      // Commanded by the recovery (Guidance::recover); kept by the dwell only: stand.
      out.reference.pose = pose;
      return;
    case GuidanceMode::track:
      out.reference = plan.track_ref;
      out.error = pose_error(pose, plan.track_ref.pose);
      out.command = saturate(smc_control(out.error, plan.track_ref, smc_), drive_);
      return;
    case GuidanceMode::approach:
    case GuidanceMode::avoid:
      break;
  }
  // Heading guidance along the VFH+ direction (kept by the dwell only while one exists).
  const double steering = out.steering_rad.value_or(out.target_rad);
  out.reference.pose = {pose.x, pose.y, wrap_angle(pose.theta + steering)};
  out.reference.v_mps = speed;
  out.reference.omega_radps = in.is_leader ? 0.0 : in.leader_omega_radps;
  out.error = pose_error(pose, out.reference.pose);
  Twist c = smc_control(out.error, out.reference, smc_);
  // VFH+ picks forward directions; do not let v_r·cos(e_θ) reverse the vehicle: turn first.
  c.v_mps = std::max(0.0, c.v_mps);
  out.command = saturate(c, drive_);
}

bool Guidance::recover(const GuidanceInput& in, bool hold, GuidanceOutput& out) {
  RecoveryInput rin;
  rin.time_s = in.time_s;
  rin.pose = in.pose;
  // A vehicle that stands (goal, slot) needs no free direction.
  rin.steering_rad = hold ? std::optional<double>(0.0) : out.steering_rad;
  rin.target_rad = out.target_rad;
  rin.ranges = in.vfh.ranges;
  rin.angles = in.vfh.angles;
  RecoveryOutput rout;
  recovery_.step(rin, rout);
  out.recovery = rout.phase;
  if (rout.phase == RecoveryPhase::none) return false;
  if (mode_ != GuidanceMode::blocked) {
    mode_ = GuidanceMode::blocked;
    mode_since_s_ = in.time_s;
  }
  out.mode = GuidanceMode::blocked;
  out.no_free_direction = !out.steering_rad;
  out.reference.pose = in.pose;
  out.command = saturate(rout.command, drive_);
  return true;
}

void Guidance::step(const GuidanceInput& in, GuidanceOutput& out) {
  out = GuidanceOutput{};
  const Pose2& pose = in.pose;
  // 1. Desired planar velocity and the pose-tracking reference (used in track mode).
  const std::optional<Plan> plan = in.is_leader ? plan_leader(in) : plan_follower(in);
  if (!plan) {
    out.mode = mode_ = GuidanceMode::idle;
    return;
  }
  // 2. Repulsion, speed cap.
  const Vec2 desired = desired_velocity(in, *plan);
  out.desired_velocity = desired;
  out.goal_reached = goal_reached_;
  const double speed = norm(desired);

  // 3. VFH+ on the desired direction (always run, so every tick has its histograms).
  out.target_rad = speed > 0.0 ? wrap_angle(std::atan2(desired.y, desired.x) - pose.theta) : 0.0;
  VfhInput vin = in.vfh;
  vin.target_rad = out.target_rad;
  vin.pose = pose;
  vfh_.step(vin, vfh_result_);
  out.steering_rad = vfh_result_.steering_rad;

  out.target = plan->target;
  // 4. No free direction: the recovery commands (a safety rule, no dwell). Otherwise the mode
  // (hysteresis and dwell), then its command.
  if (recover(in, plan->hold || speed < g_.min_speed_mps, out)) return;
  out.mode = settle_mode(wanted_mode(in, *plan, speed, out), in.time_s);
  out.no_free_direction = out.mode == GuidanceMode::blocked && !out.steering_rad;
  command(in, *plan, speed, out);
}

}  // namespace agv
