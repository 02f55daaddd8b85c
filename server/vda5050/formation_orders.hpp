#pragma once
// A formation over VDA 5050 orders (relay mode): VDA 5050 vehicles take no velocity commands, so
// the leader gets its route as one order (a node at its position, one at each waypoint, an edge
// between each two, all released) and each follower a RollingOrder along its slot's trajectory:
// the first order is its own position and its slot at the leader's pose; every time the leader's
// pose moves the slot by `step_m` or more the slot point is appended and an order update
// (orderUpdateId + 1) releases the route up to it. No horizon: the slot's future is not known,
// and a newest point held back as horizon left the followers one step short of their slots when
// the leader stopped (0.59 m in the end-to-end test, tests/vda5050/vda5050_formation.test.mjs).
// docs/vda5050.md "Formation over orders" and docs/algorithms.md say how this departs from the
// paper's per-tick control. Pure: no I/O, no clock, not thread-safe (the source calls it under its
// mutex).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "control/geometry.hpp"
#include "server/vda5050/rolling_order.hpp"
#include "sim/scenario.hpp"

namespace agv::vda5050 {

struct FormationOrderParams {
  double step_m = 0.5;  ///< [m] slot movement that makes a new follower node (≈ allowed deviation)
  double allowed_deviation_xy_m = 0.5;  ///< [m] each node's allowedDeviationXy
};

class FormationOrders {
 public:
  explicit FormationOrders(FormationOrderParams params = {}) : params_(params) {}

  /// The leader's order: its pose, then the mission's waypoints, all released, edges at the
  /// mission speed. Starts a new formation (the followers' orders are forgotten).
  Order leader_order(const std::string& leader, const Pose2& leader_pose,
                     const MissionSpec& mission, const std::string& map_id);
  /// A follower's first order: its pose and its slot at `leader_pose`, both released.
  /// `slot` is its offset in the leader's body frame. nullopt when the pose is not finite.
  std::optional<Order> follower_order(const std::string& follower, const Pose2& follower_pose,
                                      Vec2 slot, const Pose2& leader_pose,
                                      const std::string& map_id);
  /// The leader is at `leader_pose`: the order update of `follower` when its slot moved by
  /// step_m or more since its last node, else nullopt (also for a follower without an order).
  std::optional<Order> on_leader_pose(const std::string& follower, const Pose2& leader_pose);

 private:
  struct Follower {
    RollingOrder order;
    Vec2 slot;
    Vec2 last_point;
  };
  std::string next_order_id(const std::string& vehicle);

  FormationOrderParams params_;
  std::map<std::string, Follower> followers_;
  std::uint64_t orders_ = 0;
};

}  // namespace agv::vda5050
