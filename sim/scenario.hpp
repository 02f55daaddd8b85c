#pragma once
// A scenario: everything a run is a pure function of (world, vehicles, mission, parameters,
// seed). Plain data; loading and validation from JSON live in server/scenario_loader.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "control/formation.hpp"
#include "control/guidance.hpp"
#include "control/kinematics.hpp"
#include "control/recovery.hpp"
#include "control/repulsion.hpp"
#include "control/smc.hpp"
#include "control/vfh.hpp"
#include "sim/occupancy_grid.hpp"
#include "sim/world.hpp"

namespace agv {

struct LidarParams {
  int beams = 360;              ///< 1° resolution, paper Table 2
  double range_max_m = 4.0;     ///< L, paper Table 2
  double range_min_m = 0.05;    ///< our choice (matches VFH+ DistanceLimits(1))
  double noise_stddev_m = 0.0;  ///< Gaussian range noise, seeded; 0 = exact
  double period_s = 0.2;        ///< 5 Hz: TurtleBot3's LDS-01 spins at 300 rpm (§5.1 platform)
  /// Spread the fleet's scans over the lidar period instead of landing on one step (our choice;
  /// real lidars are not synchronised either): fixed-step runs scan vehicle i on the steps where
  /// (step + i) mod (period / control period) = 0, real-time runs (step(dt)) start vehicle i's
  /// period at period·i/n. false: every vehicle on the same step.
  bool stagger = true;
  /// Empty when valid; otherwise one message per field out of its range or ordering broken.
  std::vector<std::string> validate() const;
};

/// Every field of LidarParams with its range, in the order of a scenario file's "lidar" object.
inline constexpr ParamField<LidarParams> kLidarFields[] = {
    {.name = "beams",
     .integer = &LidarParams::beams,
     .range = kPositiveRange,
     .limit = {3.0, false, 10000.0, false}},
    {.name = "range_max_m", .real = &LidarParams::range_max_m, .range = kPositiveRange},
    {.name = "range_min_m", .real = &LidarParams::range_min_m, .range = kNonNegativeRange},
    {.name = "noise_stddev_m", .real = &LidarParams::noise_stddev_m, .range = kNonNegativeRange},
    {.name = "period_s", .real = &LidarParams::period_s, .range = kPositiveRange},
    {.name = "stagger", .boolean = &LidarParams::stagger}};

/// Orderings between LidarParams fields.
inline constexpr ParamOrder<LidarParams> kLidarOrders[] = {
    {.first = "range_min_m",
     .first_member = &LidarParams::range_min_m,
     .second = "range_max_m",
     .second_member = &LidarParams::range_max_m,
     .strict = true}};

struct SimParams {
  double control_period_s = 0.05;  ///< 20 Hz control (our choice; paper does not say)
  double duration_s = 120.0;       ///< hard stop
  double settle_time_s = 15.0;     ///< after the leader's goal: time for followers to settle
  /// A follower farther than this from its slot when the run ends is out of formation and the run
  /// fails naming it, m: the required final formation error, twice guidance.slot_tolerance_m
  /// (our choice).
  double formation_tolerance_m = 0.1;
  /// Age of the poses a decision reads, s: simulated vehicles' poses reach the decision this late
  /// (a real link's pose latency; 0 = none, the paper's reading). External vehicles' poses carry
  /// their real link's latency; for them this is the age assumed by the prediction.
  double pose_latency_s = 0.0;
  /// Delay from a decision to when its command acts, s: simulated vehicles apply commands this
  /// late (a real link's command latency; 0 = none). External vehicles: assumed by the prediction.
  double command_latency_s = 0.0;
  /// Decide from the pose dead-reckoned over pose + command latency with the commands already
  /// sent (control/latency.hpp); false: from the latest measured pose as it is.
  bool latency_prediction = true;
  /// Empty when valid; otherwise one message per field out of its range.
  std::vector<std::string> validate() const;
};

/// Every field of SimParams with its range, in the order of a scenario file's "sim" object.
inline constexpr ParamField<SimParams> kSimFields[] = {
    {.name = "control_period_s",
     .real = &SimParams::control_period_s,
     .range = kPositiveRange,
     .limit = {-kUnbounded, false, 1.0, false}},
    {.name = "duration_s",
     .real = &SimParams::duration_s,
     .range = kPositiveRange,
     .limit = {-kUnbounded, false, 86400.0, false}},
    {.name = "settle_time_s", .real = &SimParams::settle_time_s, .range = kNonNegativeRange},
    {.name = "formation_tolerance_m",
     .real = &SimParams::formation_tolerance_m,
     .range = kPositiveRange},
    {.name = "pose_latency_s",
     .real = &SimParams::pose_latency_s,
     .range = kNonNegativeRange,
     .limit = {-kUnbounded, false, 2.0, false},
     .note = "(0 = none)"},
    {.name = "command_latency_s",
     .real = &SimParams::command_latency_s,
     .range = kNonNegativeRange,
     .limit = {-kUnbounded, false, 2.0, false},
     .note = "(0 = none)"},
    {.name = "latency_prediction", .boolean = &SimParams::latency_prediction}};

/// Everything tunable, grouped per module; each group has in-class defaults with sources.
struct Parameters {
  DriveParams drive{};
  SmcParams smc{};
  VfhParams vfh{};
  RepulsionParams repulsion{};
  GuidanceParams guidance{};
  RecoveryParams recovery{};
  LidarParams lidar{};
  GridParams grid{};
  SimParams sim{};
  std::vector<std::string> validate() const;  ///< prefixed with the group ("smc.k1 must ...")
};

/// Where a vehicle's pose comes from and where its commands go.
enum class VehicleSource { sim, mavlink, json, vda5050 };
inline constexpr EnumName<VehicleSource> kVehicleSourceNames[] = {
    {VehicleSource::sim, "sim"},
    {VehicleSource::mavlink, "mavlink"},
    {VehicleSource::json, "json"},
    {VehicleSource::vda5050, "vda5050"}};
/// A vehicle as the simulator sees it. How the station reaches an external one (MAVLink system
/// id, JSON body name, ...) is the station's business (server/scenario/station_scenario.hpp).
struct VehicleSpec {
  std::string id;
  Pose2 initial_pose{};         ///< sim: start pose; external: only a placeholder until heard
  double body_radius_m = 0.15;  ///< r_in, paper Table 3
  VehicleSource source = VehicleSource::sim;  ///< not sim: the pose comes from outside
};

/// control: the station runs guidance + SMC for every vehicle and commands the external ones;
/// relay (paper Fig. 4): the station sends the mission to the leader and forwards states along
/// the topology's edges; external vehicles run their own control.
enum class RunMode { control, relay };
inline constexpr EnumName<RunMode> kRunModeNames[] = {{RunMode::control, "control"},
                                                      {RunMode::relay, "relay"}};

struct FormationSpec {
  FormationShape shape = FormationShape::triangle;
  double spacing_m = 1.5;     ///< > r_out so that neighbours feel no repulsion (our choice)
  std::vector<Vec2> offsets;  ///< custom: one per follower, leader body frame
  /// fixed: followers[k] takes slot k (the paper); optimal: min Σ squared start-to-slot distance
  SlotAssignment assignment = SlotAssignment::fixed;
};

struct MissionSpec {
  std::string leader;                  ///< vehicle id
  std::vector<std::string> followers;  ///< vehicle ids; slot k ↔ followers[k]
  FormationSpec formation{};
  /// Adjacency over [leader, followers...] in that order, a_ij > 0: i receives from j. Empty =
  /// star (every follower hears the leader), the paper's Fig. 4.
  std::vector<std::vector<double>> adjacency;
  std::vector<Vec2> waypoints;
  /// The leader's planned route on the site map, its start first and the last waypoint last
  /// (the scenario loader plans it when the world has a map: server/scenario/leader_route.hpp);
  /// empty = straight legs through the waypoints. Derived from the rest: not in the file format.
  std::vector<Vec2> route;
  double speed_mps = 0.6;
  RunMode mode = RunMode::control;
};

struct Scenario {
  std::string name;
  std::string description;
  World world{};
  std::vector<VehicleSpec> vehicles;
  MissionSpec mission{};
  Parameters params{};
  std::uint64_t seed = 1;
};

/// The mission's follower slots in `followers` order (leader body frame): the shape's slots, or
/// the custom offsets, matched to the followers by formation.assignment from the vehicles'
/// initial poses (for external vehicles: the measured poses once the run engaged them). Throws
/// std::invalid_argument when the mission names an unknown vehicle or the slots do not give one
/// per follower.
std::vector<Vec2> mission_follower_slots(const Scenario& sc);
/// The formation's slots in the leader's body frame before any assignment: the custom offsets,
/// or the shape's slots for the followers in order (slot k for follower k).
std::vector<Vec2> mission_shape_slots(const MissionSpec& m);

const char* to_string(VehicleSource s);  ///< "sim" | "mavlink" | "json" | "vda5050"
const char* to_string(RunMode m);        ///< "control" | "relay"
std::optional<VehicleSource> parse_vehicle_source(std::string_view text);
std::optional<RunMode> parse_run_mode(std::string_view text);

}  // namespace agv
