#pragma once
// The station as master control of VDA 5050 vehicles: one MQTT client that subscribes to every
// vehicle's `state`, `visualization` and `connection` (wildcards under the interface name), feeds
// the Fleet with the positions of the registered vehicles (as the UDP sources of server/link do)
// and is the Fleet's Commander for `"source": "vda5050"` vehicles: a stop is the instant action
// `startPause` (2.0: it activates the pause mode), a resume `stopPause` (it deactivates it), a
// cancel `cancelOrder`. The rules (which mapId is accepted,
// what a connection state does to the watchdog) are in docs/vda5050.md "The station as master
// control".
//
// Threads: the MQTT client's network thread calls into the Fleet (poses, details); the run
// thread and the pose listener call the Commander methods. Everything here is guarded by mutex_.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "server/core/result.hpp"
#include "server/link/fleet.hpp"
#include "server/vda5050/formation_orders.hpp"
#include "server/vda5050/messages.hpp"
#include "server/vda5050/mqtt_client.hpp"
#include "server/vda5050/topics.hpp"

namespace agv::vda5050 {

/// Whether a position reported on `pose_map` is on the map the station runs the vehicle on:
/// yes when the scenario names no map (`scenario_map` empty), when the vehicle names none
/// (`pose_map` empty), or when both name the same one.
bool map_accepted(std::string_view pose_map, std::string_view scenario_map);

struct Vda5050SourceOptions {
  MqttOptions mqtt;  ///< the broker; the client id defaults to "agv-station-master"
  std::string interfaceName = std::string(kDefaultInterface);
};

/// What the source saw and sent (diagnostics and tests).
struct Vda5050SourceStats {
  std::uint64_t messages = 0;         ///< received on the subscribed topics
  std::uint64_t malformed = 0;        ///< refused by the parsers (counted per vehicle in the Fleet)
  std::uint64_t unregistered = 0;     ///< of a vehicle no run has registered
  std::uint64_t poses = 0;            ///< positions handed to Fleet::update_pose
  std::uint64_t off_map = 0;          ///< positions dropped: mapId is not the scenario's map
  std::uint64_t offline = 0;          ///< positions dropped: the vehicle's connection is not ONLINE
  std::uint64_t instant_actions = 0;  ///< instantActions published
  std::uint64_t orders = 0;           ///< orders and order updates published
  std::uint64_t send_errors = 0;      ///< publish refused (broker away)
  /// Follower order updates sent on a leader pose, and the time from that pose's reception to
  /// the update's publish (the order-update latency of docs/benchmarks.md).
  std::uint64_t order_updates = 0;
  std::uint64_t order_latency_ns_sum = 0;
  std::uint64_t order_latency_ns_max = 0;
};

class Vda5050Source final : public Commander {
 public:
  /// Connects (retrying until the broker is there), subscribes and plugs in as the Fleet's
  /// commander of VehicleSource::vda5050. `fleet` must outlive the source.
  static Result<std::unique_ptr<Vda5050Source>> start(Vda5050SourceOptions options, Fleet& fleet);
  ~Vda5050Source() override;
  Vda5050Source(const Vda5050Source&) = delete;
  Vda5050Source& operator=(const Vda5050Source&) = delete;
  /// Unplugs from the Fleet, then disconnects.
  void stop();
  Vda5050SourceStats stats() const;
  bool connected() const;

  // --- Commander (VDA 5050 vehicles drive orders, not velocities) ---
  /// A velocity is not sent (VDA 5050 has none); the first one after a stop resumes the vehicle
  /// with `stopPause`, as the run resumed.
  void send_velocity(const std::string& vehicle_id, const VelocityCommand& cmd) override;
  /// `startPause` (pause mode on), once per pause (the run repeats its stops at the command rate).
  void send_stop(const std::string& vehicle_id) override;
  /// A VDA 5050 vehicle needs no arming: engaged at once.
  void engage(const std::string& vehicle_id) override;
  /// Relay mode: a pose of the leader extends follower `to`'s rolling order along its slot
  /// (FormationOrders); poses of other vehicles carry nothing, nor do they while `to` is not
  /// ONLINE (an update it misses would break the stitching of the next one).
  void forward_state(const std::string& to, const std::string& from,
                     const ExternalPose& state) override;
  /// Relay mode: the leader's route order, or a follower's first rolling order (its slot from
  /// mission.formation.offsets, which the run resolved). The nodes' mapId is the scenario's map,
  /// or, when it names none, the mapId of the vehicle's last position.
  void send_mission(const std::string& vehicle_id, const MissionSpec& mission) override;
  /// `stopPause` (pause mode off) when the vehicle was paused by a stop.
  void resume_mission(const std::string& vehicle_id) override;
  /// `cancelOrder` (the run that sent the order ended without success).
  void cancel_order(const std::string& vehicle_id) override;

  /// Messages arrive here from the client's network thread (public for the tests).
  void on_message(const std::string& topic, std::string_view payload);

 private:
  /// What the source keeps per vehicle address ("{manufacturer}/{serialNumber}").
  struct Peer {
    std::unique_ptr<HeaderCounter> headers;
    bool online = true;   ///< last connection message ONLINE (or none yet)
    bool paused = false;  ///< a startPause went out and no stopPause since (nor a reconnection)
    std::vector<VehicleError> last_errors;  ///< as last handed to the Fleet
    std::string map_id;                     ///< the mapId of its last accepted position
  };
  Vda5050Source(Vda5050SourceOptions options, Fleet& fleet);
  void on_state(const std::string& id, const std::string& address, const State& s);
  void on_visualization(const std::string& id, const std::string& address, const Visualization& v);
  void on_connection(const std::string& id, const std::string& address, const Connection& c);
  /// A position of vehicle `id` into the Fleet, unless off its map or offline.
  void feed_pose(const std::string& id, const std::string& address, const AgvPosition& p,
                 const std::optional<Velocity>& v);
  /// The vehicle's address in the Fleet (its body name), or "" when it is not registered.
  std::string address_of(const std::string& vehicle_id) const;
  /// Publishes one instant action of `type` to the vehicle; false when it could not be sent.
  bool send_instant_action(const std::string& vehicle_id, std::string_view type);
  Peer& peer(const std::string& address);                                          // mutex_ held
  HeaderCounter& headers_of(const std::string& address, const VehicleAddress& a);  // mutex_ held
  /// Stamps the header and publishes; false when it could not be sent.
  bool publish_order(const std::string& vehicle_id, Order order);
  /// startPause / stopPause when the vehicle's paused state changes.
  void set_paused(const std::string& vehicle_id, bool paused);

  Vda5050SourceOptions options_;
  Fleet& fleet_;
  std::string endpoint_;  ///< the broker's URL, as the Fleet's endpoint of every vehicle
  std::unique_ptr<MqttClient> client_;
  mutable std::mutex mutex_;
  std::map<std::string, Peer, std::less<>> peers_;
  Vda5050SourceStats stats_;
  std::uint64_t next_action_ = 1;
  FormationOrders formation_;
  std::string leader_;  ///< the leader of the last mission sent
  bool plugged_ = false;
};

}  // namespace agv::vda5050
