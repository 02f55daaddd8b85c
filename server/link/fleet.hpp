#pragma once
// The fleet table: every external (non-simulated) vehicle the station knows, what was last heard
// from it and how to command it. The UDP sources (server/link/mavlink, server/link/json)
// write poses into it from their I/O thread; the run thread reads poses, link states and sends
// commands through it. No sockets here: each protocol plugs in as a Commander.
//
// Thread safety: every member function may be called from any thread. Commander callbacks are
// invoked without the Fleet's lock held, so a Commander may call back into the Fleet.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"
#include "server/scenario/station_scenario.hpp"
#include "sim/scenario.hpp"

namespace agv {

/// ok: a pose within stale_after_s; stale: none for stale_after_s; lost: none for lost_after_s;
/// unknown: registered but never heard.
enum class LinkState { unknown, ok, stale, lost };
inline constexpr EnumName<LinkState> kLinkStateNames[] = {{LinkState::unknown, "unknown"},
                                                          {LinkState::ok, "ok"},
                                                          {LinkState::stale, "stale"},
                                                          {LinkState::lost, "lost"}};
/// The state's name ("?" for a value outside the table).
const char* to_string(LinkState s);

struct WatchdogParams {
  double stale_after_s = 0.5;  ///< [s] no pose for this long: stale (shown; the run goes on)
  double lost_after_s = 2.0;   ///< [s] no pose for this long: lost (its run stops and pauses)
};

/// What the station last heard from one external vehicle. ENU world frame, SI units.
struct ExternalPose {
  Pose2 pose{};      ///< x east, y north (m), theta CCW from east (rad)
  Twist velocity{};  ///< body frame: forward m/s, yaw rate CCW rad/s
  bool has_velocity = false;
  std::int64_t rx_ns = 0;  ///< Fleet::Clock time of reception (ns since the clock's epoch)
  std::uint64_t seq = 0;   ///< set by the Fleet: 1, 2, ... per vehicle
};

/// A velocity command (control mode), body frame, ENU conventions (CCW positive); each protocol
/// converts at its edge (MAVLink: FRD, yaw rate positive clockwise).
struct VelocityCommand {
  double v_mps = 0.0;
  double omega_radps = 0.0;
  double ttl_s = 0.5;  ///< the vehicle stops if no newer command arrives within ttl
};

/// Arming / mode change of a vehicle before a run moves it (MAVLink: GUIDED or OFFBOARD + arm,
/// each COMMAND_ACK checked; JSON vehicles need none and are engaged at once).
enum class Engagement { idle, pending, engaged, failed };
inline constexpr EnumName<Engagement> kEngagementNames[] = {{Engagement::idle, "idle"},
                                                            {Engagement::pending, "pending"},
                                                            {Engagement::engaged, "engaged"},
                                                            {Engagement::failed, "failed"}};
/// The engagement's name ("?" for a value outside the table).
const char* to_string(Engagement e);

/// The station's keep-out zones as the vehicle's own fence (MAVLink: the mission protocol with
/// mission_type FENCE), so that a vehicle that loses its link still keeps out of them.
enum class FenceState { none, uploading, uploaded, failed };
inline constexpr EnumName<FenceState> kFenceStateNames[] = {{FenceState::none, "none"},
                                                            {FenceState::uploading, "uploading"},
                                                            {FenceState::uploaded, "uploaded"},
                                                            {FenceState::failed, "failed"}};
const char* to_string(FenceState f);
struct FenceStatus {
  FenceState state = FenceState::none;
  std::string detail;  ///< "fence uploaded (7 items)", "fence upload failed: …"
};

/// Who sent a datagram, within its protocol.
struct SenderKey {
  VehicleSource source = VehicleSource::mavlink;
  int system_id = 0;  ///< mavlink
  std::string body;   ///< json
};

/// How one protocol delivers to its vehicles. Implementations must be thread-safe (they are
/// called from the run thread and from the I/O thread that called update_pose).
class Commander {
 public:
  virtual ~Commander() = default;
  virtual void send_velocity(const std::string& vehicle_id, const VelocityCommand& cmd) = 0;
  /// Zero velocity now (callers repeat it at the command rate while a run is paused).
  virtual void send_stop(const std::string& vehicle_id) = 0;
  /// Starts arming / mode change; reports progress with Fleet::set_engagement. Asynchronous.
  virtual void engage(const std::string& vehicle_id) = 0;
  /// Relay mode: deliver `from`'s state to vehicle `to` (one topology edge).
  virtual void forward_state(const std::string& to, const std::string& from,
                             const ExternalPose& state) = 0;
  /// Relay mode: the mission for the leader (waypoints, speed; followers get the formation).
  virtual void send_mission(const std::string& vehicle_id, const MissionSpec& mission) = 0;
  /// Relay mode, after a pause the operator resumed: the leader goes on with its mission where
  /// it stopped. Default: nothing (a vehicle that drives its mission on its own once the stop
  /// commands end).
  virtual void resume_mission(const std::string& vehicle_id) { (void)vehicle_id; }
  /// The keep-out zones of `zones` (slow zones are no fence and are left out) as the vehicle's
  /// own fence; reports progress with Fleet::set_fence. Asynchronous. Default: the protocol has
  /// no fence (the state stays `none`).
  virtual void send_fence(const std::string& vehicle_id, const std::vector<Zone>& zones) {
    (void)vehicle_id;
    (void)zones;
  }
  /// The run that gave the vehicle its mission ended without success (canceled, failed,
  /// aborted): its mission is dropped (VDA 5050: `cancelOrder`). Called after the run's stop.
  /// Default: nothing (the stop holds the vehicle; MAVLink and JSON vehicles keep no order).
  virtual void cancel_order(const std::string& vehicle_id) { (void)vehicle_id; }
};

/// One error a vehicle reports about itself (VDA 5050 `state.errors`), in its own words.
struct VehicleError {
  std::string type;              ///< errorType, e.g. "orderError"
  bool fatal = false;            ///< errorLevel FATAL (else WARNING)
  std::string description;       ///< errorDescription ("" = none given)
  std::string references;        ///< errorReferences as "key=value, ..." ("" = none)
  bool order_rejection = false;  ///< it refuses an order or order update the station sent
  bool operator==(const VehicleError&) const = default;
};

/// One registered external vehicle, for REST / the stream.
struct ExternalVehicleStatus {
  std::string id;
  VehicleSource source = VehicleSource::mavlink;
  int system_id = 0;
  std::string body;
  LinkState link = LinkState::unknown;
  std::optional<ExternalPose> pose;
  std::int64_t last_seen_wall_ms = 0;  ///< unix ms of the last pose, 0 = never
  std::string endpoint;                ///< "ip:port" learned from its datagrams ("" = none yet)
  Engagement engagement = Engagement::idle;
  std::string detail;  ///< protocol state, e.g. "GUIDED armed", last ack error
  std::uint64_t commands_sent = 0;
  FenceStatus fence;  ///< the last fence upload's state
};

/// A sender that is not registered: listed, never commanded.
struct UnregisteredSender {
  SenderKey key;
  std::string endpoint;
  std::uint64_t datagrams = 0;
  std::int64_t last_seen_wall_ms = 0;
};

/// Per-endpoint datagram counters (diagnostics).
struct SourceCounters {
  VehicleSource source = VehicleSource::mavlink;
  std::string endpoint;
  std::uint64_t datagrams = 0;     ///< accepted (parsed, within the rate limit)
  std::uint64_t malformed = 0;     ///< dropped: could not be parsed
  std::uint64_t rate_limited = 0;  ///< dropped: over the per-source rate limit
  std::string last_error;
  std::int64_t last_seen_wall_ms = 0;
};

/// Token bucket: `rate_hz` sustained, `burst` at once. Not thread-safe (one per source endpoint).
class TokenBucket {
 public:
  TokenBucket(double rate_hz = 500.0, double burst = 100.0)
      : rate_(rate_hz), burst_(burst), tokens_(burst) {}
  /// True when a datagram at time `now_s` (seconds, monotonic) is within the limit.
  bool admit(double now_s);

 private:
  double rate_, burst_, tokens_;
  double last_s_ = -1.0;
};

class Fleet {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Fleet(WatchdogParams watchdog = {});
  Fleet(const Fleet&) = delete;
  Fleet& operator=(const Fleet&) = delete;

  // --- configuration (run manager) ---
  /// The external vehicles of the active runs (StationScenario::external_vehicles); replaces the
  /// registered set. Poses of vehicles registered before and now are kept.
  void register_vehicles(const std::vector<ExternalVehicle>& vehicles);
  /// A protocol's commander (nullptr to remove; the caller keeps ownership). Calls into a
  /// commander happen outside the Fleet's lock; replacing or removing one waits until every such
  /// call into the old one has returned, so the caller may destroy it afterwards. Must not be
  /// called from inside a Commander method.
  void set_commander(VehicleSource source, Commander* commander);
  /// Relay mode edges as (to, from): a pose from `from` is forwarded to `to` as soon as it
  /// arrives. Empty = no relaying.
  void set_relay_edges(std::vector<std::pair<std::string, std::string>> to_from);
  /// Relay: the state of a vehicle that is not external (a simulated one) sent along the relay
  /// edges from it, as update_pose does for an external vehicle's pose. Returns how many
  /// vehicles it went to (0 when no edge leaves `from` or no commander serves the receivers).
  std::size_t relay_state(const std::string& from, const ExternalPose& state);

  // --- source side (I/O threads) ---
  /// The registered vehicle id of this sender, or nullopt (then it is listed as unregistered).
  /// Records the endpoint of a registered vehicle (where its commands go).
  std::optional<std::string> resolve(const SenderKey& key, const std::string& endpoint);
  /// The endpoint commands for `vehicle_id` go to ("" = never heard).
  std::string endpoint(const std::string& vehicle_id) const;
  /// A new pose of a registered vehicle (rx_ns filled with now when 0; seq assigned); forwards it
  /// along the relay edges; then offers it to the pose listeners, and wakes wait_for_pose unless
  /// one of them took it.
  void update_pose(const std::string& vehicle_id, ExternalPose pose);
  /// The poses of one datagram (a motion-capture frame, several MAVLink messages) at once: stored
  /// and forwarded one by one, offered to the listeners and woken once for all.
  void update_poses(std::vector<std::pair<std::string, ExternalPose>> poses);
  void set_detail(const std::string& vehicle_id, std::string detail);
  /// The errors the vehicle reports now (all of them, replacing the last list; empty = none).
  void set_errors(const std::string& vehicle_id, std::vector<VehicleError> errors);
  void set_engagement(const std::string& vehicle_id, Engagement e, std::string detail = {});
  void set_fence(const std::string& vehicle_id, FenceStatus fence);
  void count_datagram(VehicleSource source, const std::string& endpoint);
  void count_malformed(VehicleSource source, const std::string& endpoint, std::string why);
  void count_rate_limited(VehicleSource source, const std::string& endpoint);

  // --- run thread ---
  std::optional<ExternalPose> pose(const std::string& vehicle_id) const;
  LinkState link(const std::string& vehicle_id, Clock::time_point now = Clock::now()) const;
  /// Total pose updates so far (all vehicles).
  std::uint64_t pose_updates() const;
  /// Blocks until pose_updates() > seen or the deadline; returns pose_updates().
  std::uint64_t wait_for_pose(std::uint64_t seen, Clock::time_point deadline);
  /// Wakes every wait_for_pose (shutdown, cancel).
  void interrupt();
  /// Called on the source's thread, outside the Fleet's lock, with the ids of the vehicles whose
  /// poses just arrived; returns true when it has handled them (then wait_for_pose is not woken
  /// for them). A run uses it to decide and command at once on the receiving thread, without a
  /// thread wake-up on the pose → command path. Must not block.
  using PoseListener = std::function<bool(const std::vector<std::string>& vehicle_ids)>;
  std::uint64_t add_pose_listener(PoseListener listener);
  /// Removes it; waits until no call into it is in flight (then its captures may go).
  void remove_pose_listener(std::uint64_t token);
  /// Through the vehicle's commander; false when it has none or is not registered.
  bool command(const std::string& vehicle_id, const VelocityCommand& cmd);
  bool stop(const std::string& vehicle_id);
  bool engage(const std::string& vehicle_id);
  bool send_mission(const std::string& vehicle_id, const MissionSpec& mission);
  bool resume_mission(const std::string& vehicle_id);
  /// Hands the zones to the vehicle's commander (which reports with set_fence); false when the
  /// vehicle has no commander or is not registered.
  bool send_fence(const std::string& vehicle_id, const std::vector<Zone>& zones);
  bool cancel_order(const std::string& vehicle_id);
  /// The errors the vehicle last reported (set_errors; empty for one not registered).
  std::vector<VehicleError> errors(const std::string& vehicle_id) const;
  Engagement engagement(const std::string& vehicle_id) const;
  FenceStatus fence(const std::string& vehicle_id) const;
  /// The configured EKF origin of a registered vehicle (VehicleLink::gps_origin); nullopt when it
  /// has none or is not registered.
  std::optional<GpsOrigin> gps_origin(const std::string& vehicle_id) const;
  /// The map a registered vehicle's positions must be on (ExternalVehicle::map_name; "" = none
  /// named, or not registered).
  std::string map_name(const std::string& vehicle_id) const;

  // --- status (REST / stream) ---
  std::vector<ExternalVehicleStatus> vehicles(Clock::time_point now = Clock::now()) const;
  std::vector<UnregisteredSender> unregistered() const;
  std::vector<SourceCounters> counters() const;
  /// Senders / endpoints not listed because the lists are full (kMaxListed each).
  std::uint64_t listing_overflow() const;
  const WatchdogParams& watchdog() const { return watchdog_; }
  static constexpr std::size_t kMaxListed = 256;

  static std::int64_t to_ns(Clock::time_point t);

 private:
  struct Entry {
    ExternalVehicleStatus status;
    Autopilot autopilot = Autopilot::ardupilot;
    std::optional<GpsOrigin> gps_origin;
    std::string map_name;
    std::vector<VehicleError> errors;
  };
  Commander* commander_for(const std::string& vehicle_id) const;  // lock held
  /// Lock held: commander_for, counted as a call in flight (null: nothing counted). Each non-null
  /// result is matched by exactly one release().
  Commander* acquire_for(const std::string& vehicle_id);
  void release(Commander* c);  // takes the lock
  /// The calls into a vehicle's commander: `locked(status)` under the lock, then `call(commander)`
  /// outside it, counted in flight. False when the vehicle has no commander (or is unknown).
  template <class Locked, class Call>
  bool through_commander(const std::string& vehicle_id, Locked&& locked, Call&& call);
  struct Release;
  /// Relay receivers of `from` with their commanders, acquired (lock held); forward_to sends the
  /// state to each outside the lock and releases them.
  using RelayTargets = std::vector<std::pair<Commander*, std::string>>;
  RelayTargets acquire_relay_targets(const std::string& from);
  void forward_to(const RelayTargets& targets, const std::string& from, const ExternalPose& state);
  /// Lock held. The counters of (source, endpoint), created with both filled in, last_seen set to
  /// now; null when the listing is full (overflow counted).
  SourceCounters* counter_for(VehicleSource source, const std::string& endpoint);

  WatchdogParams watchdog_;
  mutable std::mutex mutex_;
  std::condition_variable pose_cv_;
  std::map<std::string, Entry> vehicles_;
  std::map<VehicleSource, Commander*> commanders_;
  std::map<const Commander*, int> in_flight_;  ///< calls into a commander outside the lock
  struct Listener {
    PoseListener fn;
    int in_flight = 0;
    bool removed = false;
  };
  std::map<std::uint64_t, Listener> listeners_;
  std::uint64_t next_listener_ = 1;
  std::condition_variable idle_cv_;                ///< a commander's in-flight count fell to zero
  std::multimap<std::string, std::string> relay_;  ///< from → to
  std::map<std::string, UnregisteredSender> unregistered_;  ///< key: "source/id@endpoint"
  std::map<std::string, SourceCounters> counters_;          ///< key: "source/endpoint"
  std::uint64_t updates_ = 0;
  std::uint64_t interrupts_ = 0;
  std::uint64_t overflow_ = 0;
};

/// "ip:port" of an Asio-style address (IPv6 in brackets).
std::string format_endpoint(const std::string& address, unsigned short port);

}  // namespace agv
