// FormationOrders: the leader's route order and the followers' rolling orders along their slots.
#include "server/vda5050/formation_orders.hpp"

#include <cmath>

#include "control/formation.hpp"

namespace agv::vda5050 {

namespace {

bool finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

}  // namespace

std::string FormationOrders::next_order_id(const std::string& vehicle) {
  return "agv-station-" + vehicle + "-" + std::to_string(++orders_);
}

Order FormationOrders::leader_order(const std::string& leader, const Pose2& leader_pose,
                                    const MissionSpec& mission, const std::string& map_id) {
  followers_.clear();
  OrderOptions o;
  o.mapId = map_id;
  o.allowed_deviation_xy_m = params_.allowed_deviation_xy_m;
  if (mission.speed_mps > 0.0) o.max_speed_mps = mission.speed_mps;
  RollingOrder order(next_order_id(leader), o);
  std::vector<RoutePoint> route;
  if (finite(leader_pose)) route.push_back({leader_pose.x, leader_pose.y});
  for (const Vec2& w : mission.waypoints) route.push_back({w.x, w.y});
  (void)order.append(route);  // the loader refused non-finite waypoints; a bad pose was left out
  std::optional<Order> first = order.next(order.size());
  return first ? std::move(*first) : Order{};
}

std::optional<Order> FormationOrders::follower_order(const std::string& follower,
                                                     const Pose2& follower_pose, Vec2 slot,
                                                     const Pose2& leader_pose,
                                                     const std::string& map_id) {
  if (!finite(follower_pose) || !finite(leader_pose)) return std::nullopt;
  OrderOptions o;
  o.mapId = map_id;
  o.allowed_deviation_xy_m = params_.allowed_deviation_xy_m;
  o.horizon_nodes = 0;  // the slot's future is not known; see the header
  const Vec2 target = slot_position(leader_pose, slot);
  Follower f{RollingOrder(next_order_id(follower), o), slot, target};
  const RoutePoint points[] = {{follower_pose.x, follower_pose.y}, {target.x, target.y}};
  if (!f.order.append(points).ok()) return std::nullopt;
  std::optional<Order> first = f.order.next(2);
  followers_.insert_or_assign(follower, std::move(f));
  return first;
}

std::optional<Order> FormationOrders::on_leader_pose(const std::string& follower,
                                                     const Pose2& leader_pose) {
  auto it = followers_.find(follower);
  if (it == followers_.end() || !finite(leader_pose)) return std::nullopt;
  Follower& f = it->second;
  const Vec2 target = slot_position(leader_pose, f.slot);
  if (std::hypot(target.x - f.last_point.x, target.y - f.last_point.y) < params_.step_m)
    return std::nullopt;
  const RoutePoint point[] = {{target.x, target.y}};
  if (!f.order.append(point).ok()) return std::nullopt;
  f.last_point = target;
  return f.order.next(f.order.size());
}

}  // namespace agv::vda5050
