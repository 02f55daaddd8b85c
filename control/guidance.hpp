#pragma once
// The guidance module, eq. (13) with the equation numbers of docs/algorithms.md: composes path
// following (leader), slot tracking (followers, eq. 9), repulsion (eq. 10-12) and VFH+ into the
// reference that the sliding-mode controller (eq. 6-8) tracks.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"
#include "control/kinematics.hpp"
#include "control/param_range.hpp"
#include "control/recovery.hpp"
#include "control/smc.hpp"
#include "control/vfh.hpp"

namespace agv {

struct GuidanceParams {
  double lookahead_m = 0.8;           ///< carrot distance along the path, leader (our choice)
  double goal_tolerance_m = 0.15;     ///< leader holds within this of the last waypoint
  double stop_gain_per_s = 0.8;       ///< v_r <= gain·(remaining path) near the goal
  double formation_gain_per_s = 0.8;  ///< k_f: slot error (m) → velocity (m/s)
  double repulsion_gain_mps = 2.0;    ///< k_c: repulsion (eq. 10 units) → velocity (m/s)
  double capture_enter_m = 0.4;       ///< enter tracking mode when slot/path error is below
  double capture_leave_m = 0.8;       ///< leave tracking mode when above (hysteresis)
  double slot_tolerance_m = 0.05;     ///< follower holds when within this of its slot, leader held
  double hold_heading_tolerance_rad = 0.05;
  double turn_in_place_radps = 1.0;    ///< yaw rate of a recovery's rotation (control/recovery)
  double min_speed_mps = 0.05;         ///< below this, a desired velocity means "stand"
  double follower_speed_margin = 1.0;  ///< followers may drive up to v_max (catch up)
  /// Minimum time in a guidance mode before another is taken, s, unless a safety rule demands
  /// the switch (mode_dwell_override_m, no free direction). Our choice, against chatter: 0.5 s,
  /// ten control periods at 20 Hz; 0 = switch at once (the paper's reading).
  double mode_dwell_s = 0.5;
  /// A switch into avoid overrides the dwell when an obstacle return is this close to the vehicle
  /// centre, m: operating speed × dwell (paper Table 4: 1 m/s × 0.5 s), our choice.
  double mode_dwell_override_m = 0.5;

  /// Empty when valid; otherwise one message per field out of its range or ordering broken.
  std::vector<std::string> validate() const;
};

/// Every field of GuidanceParams with its range, in the order of a scenario file's "guidance"
/// object.
inline constexpr ParamField<GuidanceParams> kGuidanceFields[] = {
    {.name = "lookahead_m", .real = &GuidanceParams::lookahead_m, .range = kPositiveRange},
    {.name = "goal_tolerance_m",
     .real = &GuidanceParams::goal_tolerance_m,
     .range = kPositiveRange},
    {.name = "stop_gain_per_s", .real = &GuidanceParams::stop_gain_per_s, .range = kPositiveRange},
    {.name = "formation_gain_per_s",
     .real = &GuidanceParams::formation_gain_per_s,
     .range = kPositiveRange},
    {.name = "repulsion_gain_mps",
     .real = &GuidanceParams::repulsion_gain_mps,
     .range = kNonNegativeRange},
    {.name = "capture_enter_m", .real = &GuidanceParams::capture_enter_m, .range = kPositiveRange},
    {.name = "capture_leave_m", .real = &GuidanceParams::capture_leave_m, .range = kPositiveRange},
    {.name = "slot_tolerance_m",
     .real = &GuidanceParams::slot_tolerance_m,
     .range = kPositiveRange},
    {.name = "hold_heading_tolerance_rad",
     .real = &GuidanceParams::hold_heading_tolerance_rad,
     .range = kPositiveRange},
    {.name = "turn_in_place_radps",
     .real = &GuidanceParams::turn_in_place_radps,
     .range = kPositiveRange},
    {.name = "min_speed_mps", .real = &GuidanceParams::min_speed_mps, .range = kNonNegativeRange},
    {.name = "follower_speed_margin",
     .real = &GuidanceParams::follower_speed_margin,
     .range = kPositiveRange},
    {.name = "mode_dwell_s",
     .real = &GuidanceParams::mode_dwell_s,
     .range = kNonNegativeRange,
     .note = "(0 = none)"},
    {.name = "mode_dwell_override_m",
     .real = &GuidanceParams::mode_dwell_override_m,
     .range = kNonNegativeRange}};

/// Orderings between GuidanceParams fields.
inline constexpr ParamOrder<GuidanceParams> kGuidanceOrders[] = {
    {.first = "capture_enter_m",
     .first_member = &GuidanceParams::capture_enter_m,
     .second = "capture_leave_m",
     .second_member = &GuidanceParams::capture_leave_m,
     .strict = false,
     .note = "for the hysteresis"}};

/// The leader's mission path: waypoints followed in order from the vehicle's start.
class WaypointPath {
 public:
  WaypointPath() = default;
  explicit WaypointPath(std::vector<Vec2> waypoints);
  bool empty() const { return points_.empty(); }
  const std::vector<Vec2>& points() const { return points_; }
  /// Closest point on the path to p, at or after segment `from_segment` (progress never goes
  /// back). Returns the arc length s of that point.
  double project(Vec2 p, std::size_t& segment) const;
  Vec2 point_at(double s) const;
  /// Unit tangent at arc length s.
  Vec2 tangent_at(double s) const;
  double length() const { return cumulative_.empty() ? 0.0 : cumulative_.back(); }

 private:
  std::vector<Vec2> points_;
  std::vector<double> cumulative_;
};

enum class GuidanceMode {
  idle,      ///< no mission
  approach,  ///< heading guidance: desired velocity → VFH+ → reference heading
  track,     ///< full pose tracking of the path point / slot by the SMC
  avoid,     ///< VFH+ deflects the desired direction or repulsion acts
  blocked,   ///< no free direction: the recovery drives (control/recovery.hpp)
  hold,      ///< at goal / in slot: stand still
};
inline constexpr EnumName<GuidanceMode> kGuidanceModeNames[] = {
    {GuidanceMode::idle, "idle"},       {GuidanceMode::approach, "approach"},
    {GuidanceMode::track, "track"},     {GuidanceMode::avoid, "avoid"},
    {GuidanceMode::blocked, "blocked"}, {GuidanceMode::hold, "hold"}};
/// The mode's name ("idle" for a value outside the table).
const char* to_string(GuidanceMode m);

/// What one vehicle knows at a decision instant (one snapshot for all vehicles).
struct GuidanceInput {
  Pose2 pose{};
  bool is_leader = false;
  // leader
  const WaypointPath* path = nullptr;
  // follower
  Vec2 formation_error{};           ///< eq. (9) term, metres (slot − position)
  Pose2 slot_pose{};                ///< slot position (position + formation error), leader heading
  Vec2 leader_position{};           ///< a blocked slot is pulled back towards it (slot_free_point)
  Vec2 slot_velocity{};             ///< world velocity of the slot (feed-forward)
  double leader_omega_radps = 0.0;  ///< the formation's yaw rate (feed-forward ω_r)
  bool leader_holding = false;
  // both
  Vec2 repulsion{};        ///< eq. (12) sum
  double speed_mps = 0.6;  ///< mission speed
  // VFH+
  VfhInput vfh{};       ///< ranges/angles/grid; target is filled in by guidance
  double time_s = 0.0;  ///< the decision instant (for the mode dwell)
};

struct GuidanceOutput {
  Twist command{};  ///< after the SMC and saturation
  GuidanceMode mode = GuidanceMode::idle;
  TrackingReference reference{};
  Vec2 desired_velocity{};             ///< before VFH+
  double target_rad = 0.0;             ///< VFH+ target (robot frame)
  std::optional<double> steering_rad;  ///< VFH+ output (robot frame)
  PoseError error{};
  bool goal_reached = false;  ///< leader: within goal tolerance of its last waypoint
  bool no_free_direction = false;
  RecoveryPhase recovery = RecoveryPhase::none;  ///< the phase when mode is blocked
  Vec2 target{};  ///< follower: the point steered to (its slot, or the slot's free point)
};

/// Per-vehicle guidance state: mode hysteresis, path progress, the VFH+ object.
class Guidance {
 public:
  Guidance(const GuidanceParams& g, const SmcParams& smc, const DriveParams& drive,
           const VfhParams& vfh, const RecoveryParams& recovery = {});
  /// One decision from the snapshot `in`. Memoryless apart from the mode (hysteresis, dwell
  /// from in.time_s) and path progress.
  void step(const GuidanceInput& in, GuidanceOutput& out);
  const VfhResult& vfh_result() const { return vfh_result_; }
  void reset();

 private:
  /// Step 1 of a decision: where the vehicle wants to go and the reference it would track.
  struct Plan {
    Vec2 desired{};                 ///< desired planar velocity, m/s, before repulsion
    TrackingReference track_ref{};  ///< the pose-tracking reference of track mode
    double track_error_m = 0.0;     ///< the error that decides capture (path lateral / slot)
    bool hold = false;              ///< stand still (leader at its goal, follower in its slot)
    double hold_heading = 0.0;      ///< the heading to turn to while holding
    Vec2 target{};                  ///< follower: the point it closes on
  };
  /// The leader follows the path (pure pursuit on a carrot); nullopt without a path.
  std::optional<Plan> plan_leader(const GuidanceInput& in);
  /// A follower closes its formation error (eq. 9) with the slot's velocity as feed-forward.
  Plan plan_follower(const GuidanceInput& in) const;
  /// Step 2: the plan's velocity plus repulsion (eq. 12/13), capped at the vehicle's speed.
  Vec2 desired_velocity(const GuidanceInput& in, const Plan& plan) const;
  /// Step 3: the mode the situation asks for (capture hysteresis included) and whether a safety
  /// rule demands it at once.
  struct Wanted {
    GuidanceMode mode = GuidanceMode::idle;
    bool safety = false;
  };
  Wanted wanted_mode(const GuidanceInput& in, const Plan& plan, double speed,
                     const GuidanceOutput& out) const;
  /// Step 4: the wanted mode, unless the current one is younger than mode_dwell_s and no safety
  /// rule demands the switch.
  GuidanceMode settle_mode(const Wanted& wanted, double time_s);
  /// Steps 3-4 when VFH+ finds no free direction, or a recovery is under way: true when the
  /// recovery commands this decision (mode blocked, out filled in).
  bool recover(const GuidanceInput& in, bool hold, GuidanceOutput& out);
  /// Step 5: the command (and reference, error) of `out.mode`.
  void command(const GuidanceInput& in, const Plan& plan, double speed, GuidanceOutput& out) const;

  GuidanceParams g_;
  SmcParams smc_;
  DriveParams drive_;
  Vfh vfh_;
  VfhResult vfh_result_;
  RecoveryParams recovery_params_;
  Recovery recovery_;
  std::size_t segment_ = 0;
  bool goal_reached_ = false;
  GuidanceMode mode_ = GuidanceMode::idle;  ///< the mode of the last decision
  double mode_since_s_ = 0.0;               ///< when mode_ was taken
};

}  // namespace agv
