// RollingOrder (server/vda5050/rolling_order): the first order and its updates follow the 2.0
// order-update rules: base then horizon, sequenceIds that never change, each update starting at
// the stitching node (resent unchanged), orderUpdateId + 1, and no message when the base does
// not grow.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "server/vda5050/message_json.hpp"
#include "server/vda5050/rolling_order.hpp"

namespace agv::vda5050 {
namespace {

std::vector<RoutePoint> line(int n, double x0 = 0.0) {
  std::vector<RoutePoint> out;
  for (int i = 0; i < n; ++i) out.push_back({x0 + i, 0.5 * i});
  return out;
}

std::vector<std::string> ids(const std::vector<Node>& nodes) {
  std::vector<std::string> out;
  for (const Node& n : nodes) out.push_back(n.nodeId + (n.released ? "" : "?"));
  return out;
}
std::vector<std::string> ids(const std::vector<Edge>& edges) {
  std::vector<std::string> out;
  for (const Edge& e : edges) out.push_back(e.edgeId + (e.released ? "" : "?"));
  return out;
}

OrderOptions options() {
  OrderOptions o;
  o.mapId = "world";
  o.allowed_deviation_xy_m = 0.3;
  o.max_speed_mps = 0.8;
  o.horizon_nodes = 2;
  return o;
}

TEST(RollingOrder, FirstOrderHasTheBaseThenTheHorizon) {
  RollingOrder r("run1-leader", options());
  const std::vector<RoutePoint> route = line(5);
  ASSERT_TRUE(r.append(route).ok());
  const auto o = r.next(2);
  ASSERT_TRUE(o.has_value());
  EXPECT_EQ(o->orderId, "run1-leader");
  EXPECT_EQ(o->orderUpdateId, 0u);
  EXPECT_EQ(ids(o->nodes), (std::vector<std::string>{"run1-leader-n0", "run1-leader-n1",
                                                     "run1-leader-n2?", "run1-leader-n3?"}));
  EXPECT_EQ(ids(o->edges),
            (std::vector<std::string>{"run1-leader-e0", "run1-leader-e1?", "run1-leader-e2?"}));
  for (std::size_t k = 0; k < o->nodes.size(); ++k) {
    EXPECT_EQ(o->nodes[k].sequenceId, 2 * k);
    ASSERT_TRUE(o->nodes[k].nodePosition.has_value());
    EXPECT_EQ(o->nodes[k].nodePosition->x, route[k].x);
    EXPECT_EQ(o->nodes[k].nodePosition->y, route[k].y);
    EXPECT_EQ(o->nodes[k].nodePosition->mapId, "world");
    EXPECT_EQ(o->nodes[k].nodePosition->allowedDeviationXy, 0.3);
  }
  EXPECT_EQ(o->edges[1].sequenceId, 3u);
  EXPECT_EQ(o->edges[1].startNodeId, "run1-leader-n1");
  EXPECT_EQ(o->edges[1].endNodeId, "run1-leader-n2");
  EXPECT_EQ(o->edges[0].maxSpeed, 0.8);
  // What we write is a valid order of ours.
  EXPECT_TRUE(order_from_json(to_json(*o)).ok());
}

TEST(RollingOrder, UpdatesStitchOnTheLastBaseNodeAndKeepSequenceIds) {
  RollingOrder r("f1", options());
  ASSERT_TRUE(r.append(line(3)).ok());
  const auto first = r.next(2);
  ASSERT_TRUE(first.has_value());
  ASSERT_TRUE(r.append(line(3, 3.0)).ok());  // the slot trajectory grows as the leader advances
  const auto update = r.next(4);
  ASSERT_TRUE(update.has_value());
  EXPECT_EQ(update->orderUpdateId, 1u);
  EXPECT_EQ(ids(update->nodes),
            (std::vector<std::string>{"f1-n1", "f1-n2", "f1-n3", "f1-n4?", "f1-n5?"}));
  EXPECT_EQ(ids(update->edges), (std::vector<std::string>{"f1-e1", "f1-e2", "f1-e3?", "f1-e4?"}));
  // The stitching node is resent unchanged.
  EXPECT_EQ(update->nodes.front(), first->nodes[1]);
  EXPECT_EQ(update->nodes[1].sequenceId, 4u);
  EXPECT_EQ(r.released(), 4u);
  EXPECT_EQ(r.last_update_id(), 1u);
}

TEST(RollingOrder, NoMessageWhenTheBaseDoesNotGrow) {
  RollingOrder r("f2", options());
  EXPECT_FALSE(r.next(3).has_value());  // no route yet
  ASSERT_TRUE(r.append(line(4)).ok());
  ASSERT_TRUE(r.next(3).has_value());
  EXPECT_FALSE(r.next(3).has_value());
  EXPECT_FALSE(r.next(2).has_value());  // the base cannot shrink
  EXPECT_EQ(r.last_update_id(), 0u);
  const auto last = r.next(99);  // clamped to the route
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(ids(last->nodes), (std::vector<std::string>{"f2-n2", "f2-n3"}));
  EXPECT_EQ(ids(last->edges), (std::vector<std::string>{"f2-e2"}));
  EXPECT_FALSE(r.next(99).has_value());
}

TEST(RollingOrder, TheFirstOrderReleasesAtLeastOneNode) {
  RollingOrder r("f3", options());
  ASSERT_TRUE(r.append(line(3)).ok());
  const auto o = r.next(0);
  ASSERT_TRUE(o.has_value());
  EXPECT_EQ(ids(o->nodes), (std::vector<std::string>{"f3-n0", "f3-n1?", "f3-n2?"}));
}

TEST(RollingOrder, PointsThatAreNotFiniteAreRefusedWhole) {
  RollingOrder r("f4", options());
  const std::vector<RoutePoint> bad{
      {0, 0}, {std::nan(""), 1}, {1, std::numeric_limits<double>::infinity()}};
  const Status s = r.append(bad);
  ASSERT_FALSE(s.ok());
  ASSERT_EQ(s.problem().issues.size(), 2u);
  EXPECT_EQ(s.problem().issues[0].pointer, "/points/1");
  EXPECT_EQ(s.problem().issues[1].pointer, "/points/2");
  EXPECT_EQ(r.size(), 0u);
}

}  // namespace
}  // namespace agv::vda5050
