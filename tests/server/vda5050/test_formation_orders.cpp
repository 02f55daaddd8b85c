// FormationOrders (server/vda5050/formation_orders): the leader's route order, a follower's first
// rolling order at its slot, and its updates as the leader advances (orderUpdateId + 1, stitched
// at the last base node, released up to the newest slot point).
#include <gtest/gtest.h>

#include <cmath>

#include "server/vda5050/formation_orders.hpp"

namespace agv::vda5050 {
namespace {

MissionSpec mission() {
  MissionSpec m;
  m.leader = "agv1";
  m.followers = {"agv2"};
  m.waypoints = {{6.0, 0.0}, {28.0, 0.0}};
  m.speed_mps = 0.6;
  return m;
}

TEST(FormationOrders, LeaderGetsItsPoseAndTheWaypointsAllReleased) {
  FormationOrders f;
  const Order o = f.leader_order("agv1", {0.0, 0.0, 0.0}, mission(), "site");
  ASSERT_EQ(o.nodes.size(), 3u);
  ASSERT_EQ(o.edges.size(), 2u);
  EXPECT_EQ(o.orderUpdateId, 0u);
  EXPECT_DOUBLE_EQ(o.nodes[2].nodePosition->x, 28.0);
  EXPECT_EQ(o.nodes[1].nodePosition->mapId, "site");
  for (const Node& n : o.nodes) EXPECT_TRUE(n.released);
  EXPECT_EQ(o.edges[0].maxSpeed, 0.6);
  // Without a known pose, the waypoints alone.
  EXPECT_EQ(f.leader_order("agv1", {NAN, 0.0, 0.0}, mission(), "site").nodes.size(), 2u);
}

TEST(FormationOrders, FollowerRollsAlongItsSlotAsTheLeaderAdvances) {
  FormationOrders f;
  (void)f.leader_order("agv1", {0.0, 0.0, 0.0}, mission(), "");
  const Vec2 slot{-1.5, 1.5};  // behind and left of the leader
  const std::optional<Order> first = f.follower_order("agv2", {-5, 5, 0}, slot, {0, 0, 0}, "");
  ASSERT_TRUE(first);
  ASSERT_EQ(first->nodes.size(), 2u);
  EXPECT_TRUE(first->nodes[0].released);
  EXPECT_TRUE(first->nodes[1].released);  // the slot point
  EXPECT_DOUBLE_EQ(first->nodes[1].nodePosition->x, -1.5);
  EXPECT_DOUBLE_EQ(first->nodes[1].nodePosition->y, 1.5);
  // Less than a step: nothing.
  EXPECT_FALSE(f.on_leader_pose("agv2", {0.3, 0.0, 0.0}));
  const std::optional<Order> u = f.on_leader_pose("agv2", {1.0, 0.0, 0.0});
  ASSERT_TRUE(u);
  EXPECT_EQ(u->orderId, first->orderId);
  EXPECT_EQ(u->orderUpdateId, 1u);
  ASSERT_EQ(u->nodes.size(), 2u);
  EXPECT_EQ(u->nodes[0].nodeId, first->nodes[1].nodeId);  // stitched at the last base node
  EXPECT_TRUE(u->nodes[1].released);                      // the newest slot point
  EXPECT_DOUBLE_EQ(u->nodes[1].nodePosition->x, -0.5);
  // The leader turned: the slot turns with it (leader body frame).
  const std::optional<Order> turned = f.on_leader_pose("agv2", {1.0, 0.0, M_PI / 2});
  ASSERT_TRUE(turned);
  EXPECT_NEAR(turned->nodes.back().nodePosition->x, 1.0 - 1.5, 1e-9);
  EXPECT_NEAR(turned->nodes.back().nodePosition->y, -1.5, 1e-9);
  // Unknown follower, non-finite poses: nothing.
  EXPECT_FALSE(f.on_leader_pose("agv9", {5, 0, 0}));
  EXPECT_FALSE(f.on_leader_pose("agv2", {NAN, 0, 0}));
  EXPECT_FALSE(f.follower_order("agv3", {INFINITY, 0, 0}, slot, {0, 0, 0}, ""));
  // A new leader order forgets the followers.
  (void)f.leader_order("agv1", {0.0, 0.0, 0.0}, mission(), "");
  EXPECT_FALSE(f.on_leader_pose("agv2", {9, 0, 0}));
}

}  // namespace
}  // namespace agv::vda5050
