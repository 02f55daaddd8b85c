#pragma once
// Deterministic fixed-step multi-AGV simulator: every vehicle senses and decides from one
// snapshot, then all integrate (RVO2/Box2D style). A run is a pure function of the scenario
// (world, vehicles, mission, parameters, seed); the state hash proves it bit for bit.
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "control/enum_names.hpp"
#include "control/formation.hpp"
#include "control/guidance.hpp"
#include "control/latency.hpp"
#include "control/motion_quality.hpp"
#include "control/neighbour_grid.hpp"
#include "control/repulsion.hpp"
#include "sim/lidar.hpp"
#include "sim/occupancy_grid.hpp"
#include "sim/scenario.hpp"

namespace agv {

class WorkerPool;

enum class VehicleRole { leader, follower, idle };
inline constexpr EnumName<VehicleRole> kVehicleRoleNames[] = {{VehicleRole::leader, "leader"},
                                                              {VehicleRole::follower, "follower"},
                                                              {VehicleRole::idle, "idle"}};
/// The role's name ("idle" for a value outside the table).
const char* to_string(VehicleRole r);

/// One vehicle after a step: pose, command and what its guidance saw and decided.
struct VehicleState {
  std::string id;
  VehicleRole role = VehicleRole::idle;
  double body_radius_m = 0.15;
  Pose2 pose{};
  Twist command{};  ///< applied over the last step (after saturation)
  WheelSpeeds wheels{};
  GuidanceMode mode = GuidanceMode::idle;
  double vfh_target_rad = 0.0;             ///< robot frame
  std::optional<double> vfh_steering_rad;  ///< robot frame; empty = no free direction
  Vec2 repulsion{};                        ///< u_c (eq. 12)
  double repulsion_magnitude = 0.0;
  double formation_error_m = 0.0;   ///< |slot − position| for followers, 0 for the leader
  Vec2 slot{};                      ///< where a follower is steering to (world)
  double nearest_obstacle_m = 0.0;  ///< body surface to the nearest obstacle surface
  VehicleSource source = VehicleSource::sim;  ///< external (not sim): pose measured, not integrated
};

enum class EventKind {
  collision_vehicle,
  collision_obstacle,
  no_free_direction,
  goal_reached,
  mode_change,
  finished
};
inline constexpr EnumName<EventKind> kEventKindNames[] = {
    {EventKind::collision_vehicle, "collision_vehicle"},
    {EventKind::collision_obstacle, "collision_obstacle"},
    {EventKind::no_free_direction, "no_free_direction"},
    {EventKind::goal_reached, "goal_reached"},
    {EventKind::mode_change, "mode_change"},
    {EventKind::finished, "finished"}};
/// The kind's name ("finished" for a value outside the table).
const char* to_string(EventKind k);

struct SimEvent {
  double time_s = 0.0;
  EventKind kind = EventKind::finished;
  std::string vehicle;
  std::string other;  ///< other vehicle or obstacle id
  std::string detail;
};

/// A follower that ended the run farther than sim.formation_tolerance_m from its slot.
struct FormationMiss {
  std::string vehicle;
  double error_m = 0.0;  ///< |slot − position| at the end
};

/// Running metrics of a run (the summary of `agv-station simulate`).
struct RunMetrics {
  bool goal_reached = false;
  int collisions = 0;
  double min_inter_agv_distance_m = 0.0;        ///< centre to centre
  double min_obstacle_clearance_m = 0.0;        ///< body surface to obstacle surface
  double formation_rms_error_m = 0.0;           ///< over followers and ticks with a moving mission
  double final_formation_error_m = 0.0;         ///< max over followers at the end
  std::vector<FormationMiss> out_of_formation;  ///< set when the run ends, in follower order
  int no_free_direction_events = 0;
  double sim_time_s = 0.0;
  std::uint64_t steps = 0;
  std::uint64_t state_hash = 0;
};

class Simulator {
 public:
  /// The scenario must be valid (server/scenario_loader validates files); throws
  /// std::invalid_argument with the reason otherwise. `threads`: how many threads a step uses
  /// (sim/worker_pool.hpp; 0 = every core); the run is bit for bit the same for any count.
  explicit Simulator(Scenario scenario, unsigned threads = 1);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// Advances one control period (the fixed step: a run is bit for bit reproducible).
  void step();
  /// Advances dt_s of real time (runs with external vehicles, woken by their poses): the lidar
  /// scans and the grid syncs when their periods have elapsed in time, not in steps. Not
  /// reproducible bit for bit (dt follows the poses' arrival); dt_s <= 0 does nothing.
  /// The same as step_decide(dt_s) followed by step_sense(false).
  void step(double dt_s);
  /// Real-time step, first phase: every vehicle decides, the commands (vehicles()[i].command) are
  /// applied, time advances and the due sensing is scheduled. A ground station sends its commands
  /// between the two phases, so sensing is not on the pose-in → command-out path. False (nothing
  /// done, no second phase due) when dt_s <= 0 or the run has finished.
  bool step_decide(double dt_s);
  /// Real-time step, second phase (after step_decide returned true): `defer` (e.g. another pose
  /// is already waiting) postpones the due lidar scans and OctoMap sync to the next step, at most
  /// kMaxDeferredSteps steps in a row, so that the next decision does not wait behind them; then
  /// metrics, events and the end-of-run check.
  void step_sense(bool defer);
  static constexpr int kMaxDeferredSteps = 3;
  /// External vehicles (source != sim) are not integrated: their pose is what was measured, set
  /// here before a step (velocity: the measured body twist, used as their velocity in relay mode).
  /// Their simulated lidar is taken against the scenario's world at this pose. False (and no
  /// effect) for a simulated vehicle or an index out of range.
  bool set_external_pose(std::size_t i, const Pose2& pose, const Twist& velocity = {});
  /// External vehicle i's last measured body twist (zero when its poses carry none).
  const Twist& measured_velocity(std::size_t i) const { return measured_velocity_[i]; }
  bool is_external(std::size_t i) const {
    return i < states_.size() && states_[i].source != VehicleSource::sim;
  }
  /// Relay mode (MissionSpec::mode): external vehicles run their own control, so no guidance is
  /// run for them; their command is their measured velocity.
  bool relay() const { return scenario_.mission.mode == RunMode::relay; }
  /// Leader at goal and followers settled (or settle time / duration exhausted).
  bool finished() const { return finished_; }
  double time() const { return time_s_; }
  std::uint64_t steps() const { return steps_; }

  const Scenario& scenario() const { return scenario_; }
  /// The path the leader follows: its start, then the planned route or the waypoints.
  const WaypointPath& leader_path() const { return path_; }
  const std::vector<VehicleState>& vehicles() const { return states_; }
  /// Events recorded in the last step.
  const std::vector<SimEvent>& step_events() const { return step_events_; }
  const RunMetrics& metrics() const { return metrics_; }
  /// Motion quality of vehicle i's applied commands so far (chatter, accelerations).
  const MotionQuality& motion(std::size_t i) const { return motion_[i].result(); }
  /// The same over every vehicle.
  MotionQuality motion_total() const;
  std::uint64_t state_hash() const { return metrics_.state_hash; }
  const OccupancyGrid& grid() const { return *grid_; }
  OccupancyGrid& grid() { return *grid_; }
  /// Positions of the dynamic obstacles now.
  std::vector<Disc> dynamic_obstacles() const;
  void dynamic_obstacles(std::vector<Disc>& out) const;
  /// The last lidar scan and VFH+ histograms of vehicle i (for dashboards).
  const LidarScan& scan(std::size_t i) const { return scans_[i]; }
  const VfhResult& vfh(std::size_t i) const { return guidance_[i].vfh_result(); }
  const FormationGraph& graph() const { return *graph_; }
  /// Threads a step uses (the constructor's `threads`, 0 resolved to the core count).
  unsigned threads() const;

 private:
  /// First phase of a step of dt: decide_all, integrate_all, schedule_sensing. `fixed`: time =
  /// steps × dt and the periods counted in steps (step()). False when the run has finished.
  bool decide_phase(double dt, bool fixed);
  /// Second phase: the (possibly deferred, real-time steps only) lidar scans and grid sync,
  /// metrics and events, the end-of-run check.
  void sense_phase(bool fixed, bool defer);
  /// What every vehicle's decision of one step reads: the snapshot taken before the first.
  struct DecisionContext {
    const VehicleState& lead;
    const Pose2& lead_pose;        ///< the leader's decision pose (decision_pose_)
    Twist lead_command;            ///< the leader's last command sent
    const std::vector<Vec2>& pos;  ///< every vehicle's position
    GridView view;                 ///< the shared grid as VFH+ reads it
    bool relay_mode;
    bool leader_holding;
    Vec2 lead_dir;  ///< unit vector of the leader's heading
  };
  /// Repulsion for all, then each vehicle's guidance and command (commands_) from one snapshot;
  /// the commands are acceleration-limited over dt against the ones applied last.
  void decide_all(double dt);
  /// Vehicle i's decision; its events go to `events` (its block's, merged in vehicle order).
  void decide(std::size_t i, const DecisionContext& ctx, double dt, std::vector<SimEvent>& events);
  /// Every vehicle's decide() on the pool (sim/parallel_step.cpp), then the events in order.
  void decide_vehicles(const DecisionContext& ctx, double dt);
  /// Guidance's command for vehicle i made one a platform follows: acceleration-limited against
  /// the one applied last, and capped in and before the world's slow zones.
  Twist zone_limited(std::size_t i, const Twist& wanted, double dt) const;
  /// Every vehicle's decision pose (decision_pose_): the pose measured sim.pose_latency_s ago
  /// (simulated vehicles; external ones as measured), dead-reckoned to when the new command acts
  /// (latency_prediction); the current pose when both latencies are 0.
  void perceive_poses(double dt);
  /// The command vehicle i applies over the coming step: the one sent sim.command_latency_s ago
  /// (simulated vehicles), the one just decided otherwise.
  Twist applied_command(std::size_t i) const;
  bool has_latency() const {
    return scenario_.params.sim.pose_latency_s > 0.0 ||
           scenario_.params.sim.command_latency_s > 0.0;
  }
  /// Commands to wheel speeds; simulated vehicles' poses integrated over dt.
  void integrate_all(double dt);
  /// Counts the step, advances time and marks which lidars (lidar_due_) and whether the OctoMap
  /// sync are due; returns the latter.
  bool schedule_sensing(double dt, bool fixed);
  /// Real-time steps only: puts off due scans and sync (at most kMaxDeferredSteps in a row) when
  /// `defer`; returns whether the sync is still due now.
  bool defer_sensing(bool sync_due, bool defer);
  /// Relay mode: the goal judged from the external leader's measured pose.
  void judge_measured_goal();
  /// The final formation error and the followers out of formation (RunMetrics).
  void judge_formation();
  /// Settled, settle timeout or duration: the run ends, final metrics and event.
  void finish_if_done();
  /// Lidar scans (then grid inserts, in vehicle order) of the vehicles with due[i] != 0; the
  /// first scan before any decision passes all ones.
  void sense(const std::vector<std::uint8_t>& due);
  /// What one thread's scans reuse (the culled obstacles and discs near the vehicle).
  struct ScanScratch {
    std::vector<std::size_t> statics;
    std::vector<Disc> near_moving, near_vehicles;
    NeighbourGrid::Scratch query;  ///< for neighbours_ (also the contact search's)
  };
  /// Vehicle i's lidar scan into scans_[i], from the positions in pos_ (neighbours_ built over
  /// them), the dynamic obstacles in moving_.
  void scan_vehicle(std::size_t i, ScanScratch& scratch);
  /// scan_vehicle for every vehicle with due[i] != 0, on the pool (sim/parallel_step.cpp).
  void scan_vehicles(const std::vector<std::uint8_t>& due);
  /// Every vehicle's nearest obstacle (nearest_[i]), on the pool, from moving_.
  void find_nearest_obstacles();
  /// Pairs of vehicles in contact (contacts_, ordered by i then query order) and the least
  /// centre distance among pairs within `reach`, on the pool; neighbours_ built over pos_.
  double find_vehicle_contacts(double reach);
  /// Every vehicle's position now, in pos_.
  const std::vector<Vec2>& refresh_positions();
  void update_metrics_and_events();

  Scenario scenario_;
  std::unique_ptr<OccupancyGrid> grid_;
  std::optional<FormationGraph> graph_;
  Lidar lidar_;
  WaypointPath path_;
  std::vector<VehicleState> states_;
  std::vector<Guidance> guidance_;
  std::vector<LidarScan> scans_;
  std::vector<Pose2> scan_pose_;          ///< per vehicle: the pose its last scan was taken at
  std::vector<FrameScan> decision_scan_;  ///< per vehicle, with latency: scan_in_frame's result
  std::vector<std::mt19937_64> rng_;
  std::vector<std::size_t> mission_index_;  ///< vehicle index of [leader, followers...]
  std::vector<int> graph_node_;             ///< vehicle → graph node or -1
  std::vector<Vec2> slots_;                 ///< per graph node, leader body frame
  std::size_t leader_ = 0;
  double max_body_radius_m_ = 0.0;
  RepulsionResult repulsion_;
  std::vector<SimEvent> step_events_;
  std::vector<std::pair<std::size_t, std::size_t>> vehicle_contacts_;  ///< pairs in contact now
  std::vector<std::uint8_t> obstacle_contact_;
  std::vector<std::uint8_t> blocked_;
  RunMetrics metrics_;
  std::vector<MotionQualityMeter> motion_;  ///< per vehicle
  double time_s_ = 0.0;
  std::uint64_t steps_ = 0;
  std::uint64_t lidar_every_ = 1;
  std::vector<std::uint8_t> lidar_due_;  ///< per vehicle, this step (reused)
  std::uint64_t sync_every_ = 1;
  std::vector<double> next_lidar_s_;  ///< step(dt): time of each vehicle's next scan
  bool sense_pending_ = false;        ///< step_decide ran; step_sense is due
  bool sync_due_ = false;             ///< the OctoMap sync is due in this step's sense phase
  std::vector<std::uint8_t> lidar_deferred_;  ///< per vehicle: a due scan postponed (defer)
  bool sync_deferred_ = false;
  int deferred_steps_ = 0;                      ///< consecutive steps that postponed sensing
  double next_sync_s_ = 0.0;                    ///< step(dt): time of the next octomap sync
  std::vector<Twist> measured_velocity_;        ///< external vehicles: last measured body twist
  std::vector<Pose2> decision_pose_;            ///< per vehicle: the pose its decision reads
  std::vector<Twist> sent_;                     ///< per vehicle: the last command decided (sent)
  std::vector<DelayLine<Pose2>> pose_history_;  ///< per vehicle, with latency: poses taken
  std::vector<DelayLine<Twist>> sent_history_;  ///< per vehicle, with latency: commands sent
  double formation_sq_sum_ = 0.0;
  std::uint64_t formation_samples_ = 0;
  std::optional<double> goal_time_s_;
  bool finished_ = false;
  // Scratch buffers reused every step (no allocation in the steady state).
  std::vector<Vec2> pos_, node_pos_;
  std::vector<Twist> commands_;
  std::vector<Disc> moving_;
  std::vector<std::pair<std::size_t, std::size_t>> contacts_;
  NeighbourGrid neighbours_;
  // Parallel stepping (sim/parallel_step.cpp): the pool, per-thread scratch, per-block results.
  std::unique_ptr<WorkerPool> pool_;
  std::vector<ScanScratch> scan_scratch_;                ///< per thread
  std::vector<std::vector<SimEvent>> block_events_;      ///< per block of vehicles
  std::vector<ScanInsert> inserts_;                      ///< this step's scans, in order
  std::vector<std::pair<double, std::string>> nearest_;  ///< per vehicle
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> block_contacts_;
  std::vector<double> block_min_distance_;
};

/// FNV-1a over raw bytes, continued from `h` (the state hash's primitive).
std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 0xcbf29ce484222325ULL);

}  // namespace agv
