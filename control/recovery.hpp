#pragma once
// Recovery of a vehicle that VFH+ leaves with no free direction, in the manner of Nav2's
// recovery behaviours (BackUp, Spin, Wait): back off a short way, rotate towards a free
// direction, wait, then hand back to guidance; and the free point a follower heads for when its
// formation slot lies inside an obstacle. Pure: no I/O.
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"
#include "control/grid_view.hpp"
#include "control/param_range.hpp"

namespace agv {

struct RecoveryParams {
  /// Reverse this far before rotating, m: Nav2's default behaviour tree (BackUp backup_dist).
  double back_off_distance_m = 0.30;
  /// Reverse speed, m/s: Nav2's default behaviour tree (BackUp backup_speed, Jazzy).
  double back_off_speed_mps = 0.15;
  /// Back off only while no lidar return behind the vehicle (beyond ±135°) is closer than this
  /// to its centre, m: body radius 0.15 + back-off distance 0.30, our choice.
  double rear_clearance_m = 0.45;
  /// A rotation (at GuidanceParams::turn_in_place_radps) ends at the latest after this, s: π/2 at
  /// 1 rad/s (Nav2 Spin spin_dist 1.57) plus margin; the vehicle never spins in place for longer.
  /// Our choice.
  double max_rotate_s = 2.0;
  /// A rotation ends early once VFH+ steers within this of straight ahead, rad. Our choice.
  double rotate_tolerance_rad = 0.2;
  /// Stand still this long after rotating, s (Nav2 waits 5 s; ours is shorter, our choice).
  double wait_s = 1.0;
  /// Recovery cycles in a row before the vehicle gives up and stands (mode blocked) until a
  /// free direction appears, our choice (Nav2's number_of_retries is 6 for a whole navigation).
  int max_attempts = 3;
  /// A vehicle that found a free direction for this long starts again with a full set of
  /// attempts, s. Our choice.
  double attempts_reset_s = 10.0;
  /// A grid cell whose VFH+ certainty exceeds this is an obstacle for slot_free_point: one
  /// OctoMap hit at prob_hit 0.7 gives 0.4. Our choice.
  double occupied_certainty = 0.3;
  /// A slot point is free when no obstacle cell lies within this of it, m: the body radius
  /// (paper Table 3, r_in = 0.15), so a slot is moved only when a vehicle standing on it would
  /// touch an obstacle; 0.30 (a margin more) moved the paper run's slots near o1 and added mode
  /// changes and turn reversals.
  double slot_clearance_m = 0.15;
  /// Step of the search along the leader→slot line, m (one grid cell).
  double pull_back_step_m = 0.05;

  /// Empty when valid; otherwise one message per field out of its range.
  std::vector<std::string> validate() const;
};

/// Every field of RecoveryParams with its range.
inline constexpr ParamField<RecoveryParams> kRecoveryFields[] = {
    {.name = "back_off_distance_m",
     .real = &RecoveryParams::back_off_distance_m,
     .range = kNonNegativeRange,
     .note = "(0 = no back-off)"},
    {.name = "back_off_speed_mps",
     .real = &RecoveryParams::back_off_speed_mps,
     .range = kPositiveRange},
    {.name = "rear_clearance_m",
     .real = &RecoveryParams::rear_clearance_m,
     .range = kNonNegativeRange},
    {.name = "max_rotate_s", .real = &RecoveryParams::max_rotate_s, .range = kNonNegativeRange},
    {.name = "rotate_tolerance_rad",
     .real = &RecoveryParams::rotate_tolerance_rad,
     .range = kPositiveRange},
    {.name = "wait_s", .real = &RecoveryParams::wait_s, .range = kNonNegativeRange},
    {.name = "max_attempts", .integer = &RecoveryParams::max_attempts, .range = kPositiveRange},
    {.name = "attempts_reset_s",
     .real = &RecoveryParams::attempts_reset_s,
     .range = kNonNegativeRange},
    {.name = "occupied_certainty",
     .real = &RecoveryParams::occupied_certainty,
     .range = {0.0, false, 1.0, true}},
    {.name = "slot_clearance_m",
     .real = &RecoveryParams::slot_clearance_m,
     .range = kNonNegativeRange},
    {.name = "pull_back_step_m",
     .real = &RecoveryParams::pull_back_step_m,
     .range = kPositiveRange}};

enum class RecoveryPhase {
  none,      ///< guidance drives
  back_off,  ///< reversing straight back
  rotate,    ///< turning in place towards the target
  wait,      ///< standing still before guidance takes over again
  stand,     ///< out of attempts: standing until a free direction appears
};
inline constexpr EnumName<RecoveryPhase> kRecoveryPhaseNames[] = {
    {RecoveryPhase::none, "none"},
    {RecoveryPhase::back_off, "back_off"},
    {RecoveryPhase::rotate, "rotate"},
    {RecoveryPhase::wait, "wait"},
    {RecoveryPhase::stand, "stand"}};
/// The phase's name ("none" for a value outside the table).
const char* to_string(RecoveryPhase p);

/// What the recovery reads at one decision instant.
struct RecoveryInput {
  double time_s = 0.0;
  Pose2 pose{};
  /// VFH+'s free direction (robot frame); empty = none free.
  std::optional<double> steering_rad;
  /// Where the vehicle wants to go (robot frame): the rotation turns towards it.
  double target_rad = 0.0;
  /// Lidar ranges from the vehicle centre (NaN = no return) and their robot-frame angles.
  std::span<const double> ranges;
  std::span<const double> angles;
};

struct RecoveryOutput {
  RecoveryPhase phase = RecoveryPhase::none;
  Twist command{};  ///< meaningful unless phase is none
};

/// The recovery state machine of one vehicle. none → (no free direction) back_off → rotate →
/// wait → none; after max_attempts cycles without attempts_reset_s of free driving in between,
/// stand until a free direction appears.
class Recovery {
 public:
  /// `turn_radps`: the yaw rate of the rotation (GuidanceParams::turn_in_place_radps).
  Recovery(const RecoveryParams& p, double turn_radps) : p_(p), turn_radps_(turn_radps) {}
  void step(const RecoveryInput& in, RecoveryOutput& out);
  RecoveryPhase phase() const { return phase_; }
  void reset();

 private:
  void enter(RecoveryPhase phase, const RecoveryInput& in);
  /// The phase after `phase_` given the input (transitions only, no command).
  RecoveryPhase next_phase(const RecoveryInput& in) const;
  bool rear_clear(const RecoveryInput& in) const;

  RecoveryParams p_;
  double turn_radps_ = 1.0;
  RecoveryPhase phase_ = RecoveryPhase::none;
  double since_s_ = 0.0;       ///< when phase_ was entered
  Vec2 start_{};               ///< position when the phase was entered
  double turn_sign_ = 1.0;     ///< direction of the rotation, fixed when it starts
  int attempts_ = 0;           ///< recovery cycles since the last attempts_reset_s of free driving
  double free_since_s_ = 0.0;  ///< when the vehicle last left recovery
};

/// The point a follower heads for instead of its slot when an obstacle cell of `grid` lies within
/// p.slot_clearance_m of the slot: the first free point on the line from the slot back towards
/// the leader, in steps of p.pull_back_step_m. Nullopt when the slot is free, or when the whole
/// line is blocked (the follower keeps its slot).
std::optional<Vec2> slot_free_point(const GridView& grid, Vec2 leader, Vec2 slot,
                                    const RecoveryParams& p);

/// Whether an obstacle cell of `grid` (certainty above p.occupied_certainty) lies within
/// p.slot_clearance_m of `point`.
bool near_obstacle(const GridView& grid, Vec2 point, const RecoveryParams& p);

}  // namespace agv
