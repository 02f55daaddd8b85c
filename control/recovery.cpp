// The recovery state machine (back off, rotate, wait, stand) and the free point of a blocked
// formation slot; the rules are documented on control/recovery.hpp and in docs/algorithms.md.
#include "control/recovery.hpp"

#include <algorithm>
#include <cmath>

namespace agv {

namespace {

/// Beams beyond this angle from straight ahead look behind the vehicle (±135°).
constexpr double kRearSectorRad = 0.75 * kPi;

}  // namespace

std::vector<std::string> RecoveryParams::validate() const {
  return check_params<RecoveryParams>(*this, kRecoveryFields);
}

const char* to_string(RecoveryPhase p) { return enum_name(kRecoveryPhaseNames, p, "none"); }

void Recovery::reset() {
  phase_ = RecoveryPhase::none;
  since_s_ = 0.0;
  attempts_ = 0;
  free_since_s_ = 0.0;
}

bool Recovery::rear_clear(const RecoveryInput& in) const {
  const std::size_t n = std::min(in.ranges.size(), in.angles.size());
  for (std::size_t k = 0; k < n; ++k)
    if (std::abs(in.angles[k]) > kRearSectorRad && in.ranges[k] < p_.rear_clearance_m)
      return false;  // NaN (no return) compares false
  return true;
}

void Recovery::enter(RecoveryPhase phase, const RecoveryInput& in) {
  if (phase == RecoveryPhase::none) free_since_s_ = in.time_s;
  if (phase == RecoveryPhase::back_off || phase == RecoveryPhase::rotate) {
    if (phase_ == RecoveryPhase::none) ++attempts_;
  }
  if (phase == RecoveryPhase::rotate) turn_sign_ = in.target_rad >= 0.0 ? 1.0 : -1.0;
  phase_ = phase;
  since_s_ = in.time_s;
  start_ = in.pose.position();
}

RecoveryPhase Recovery::next_phase(const RecoveryInput& in) const {
  const double elapsed = in.time_s - since_s_;
  switch (phase_) {
    case RecoveryPhase::none: {
      if (in.steering_rad) return RecoveryPhase::none;
      const bool fresh = in.time_s - free_since_s_ >= p_.attempts_reset_s;
      if (attempts_ >= p_.max_attempts && !fresh) return RecoveryPhase::stand;
      return p_.back_off_distance_m > 0.0 && rear_clear(in) ? RecoveryPhase::back_off
                                                            : RecoveryPhase::rotate;
    }
    case RecoveryPhase::back_off: {
      // Twice the nominal time at most: the acceleration limit and the arc slow the reverse.
      const bool far = norm(in.pose.position() - start_) >= p_.back_off_distance_m;
      const bool late = elapsed >= 2.0 * p_.back_off_distance_m / p_.back_off_speed_mps;
      return far || late || !rear_clear(in) ? RecoveryPhase::rotate : RecoveryPhase::back_off;
    }
    case RecoveryPhase::rotate: {
      const bool facing = in.steering_rad && std::abs(*in.steering_rad) <= p_.rotate_tolerance_rad;
      return facing || elapsed >= p_.max_rotate_s ? RecoveryPhase::wait : RecoveryPhase::rotate;
    }
    case RecoveryPhase::wait:
      return elapsed >= p_.wait_s ? RecoveryPhase::none : RecoveryPhase::wait;
    case RecoveryPhase::stand:
      return in.steering_rad ? RecoveryPhase::none : RecoveryPhase::stand;
  }
  return RecoveryPhase::none;
}

void Recovery::step(const RecoveryInput& in, RecoveryOutput& out) {
  // A fresh set of attempts once the vehicle has driven free for attempts_reset_s.
  if (phase_ == RecoveryPhase::none && in.time_s - free_since_s_ >= p_.attempts_reset_s)
    attempts_ = 0;
  const RecoveryPhase next = next_phase(in);
  if (next != phase_) enter(next, in);
  out = RecoveryOutput{};
  out.phase = phase_;
  switch (phase_) {
    case RecoveryPhase::back_off:
      out.command = {-p_.back_off_speed_mps, 0.0};
      break;
    case RecoveryPhase::rotate:
      out.command = {0.0, turn_sign_ * turn_radps_};
      break;
    case RecoveryPhase::none:
    case RecoveryPhase::wait:
    case RecoveryPhase::stand:
      break;
  }
}

bool near_obstacle(const GridView& grid, Vec2 point, const RecoveryParams& p) {
  if (grid.certainty == nullptr || !(grid.resolution_m > 0.0)) return false;
  const double res = grid.resolution_m;
  const double r = p.slot_clearance_m;
  const int x0 = static_cast<int>(std::floor((point.x - r - grid.origin_x_m) / res));
  const int x1 = static_cast<int>(std::floor((point.x + r - grid.origin_x_m) / res));
  const int y0 = static_cast<int>(std::floor((point.y - r - grid.origin_y_m) / res));
  const int y1 = static_cast<int>(std::floor((point.y + r - grid.origin_y_m) / res));
  for (int iy = std::max(y0, 0); iy <= std::min(y1, grid.height - 1); ++iy) {
    for (int ix = std::max(x0, 0); ix <= std::min(x1, grid.width - 1); ++ix) {
      if (grid.at(ix, iy) <= p.occupied_certainty) continue;
      // The cell's nearest point to `point` within r.
      const double cx =
          std::clamp(point.x, grid.origin_x_m + ix * res, grid.origin_x_m + (ix + 1) * res);
      const double cy =
          std::clamp(point.y, grid.origin_y_m + iy * res, grid.origin_y_m + (iy + 1) * res);
      if (norm(Vec2{cx, cy} - point) <= r) return true;
    }
  }
  return false;
}

std::optional<Vec2> slot_free_point(const GridView& grid, Vec2 leader, Vec2 slot,
                                    const RecoveryParams& p) {
  if (!near_obstacle(grid, slot, p)) return std::nullopt;
  const Vec2 back = leader - slot;
  const double length = norm(back);
  if (!(length > 0.0)) return std::nullopt;
  const Vec2 dir = (1.0 / length) * back;
  for (double s = p.pull_back_step_m; s <= length; s += p.pull_back_step_m) {
    const Vec2 q = slot + s * dir;
    if (!near_obstacle(grid, q, p)) return q;
  }
  return std::nullopt;
}

}  // namespace agv
