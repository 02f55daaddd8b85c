// RollingOrder: the order and its updates over a growing, progressively released route.
#include "server/vda5050/rolling_order.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace agv::vda5050 {

RollingOrder::RollingOrder(std::string orderId, OrderOptions options)
    : order_id_(std::move(orderId)), options_(std::move(options)) {}

Status RollingOrder::append(std::span<const RoutePoint> points) {
  std::vector<Issue> issues;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!std::isfinite(points[i].x) || !std::isfinite(points[i].y))
      issues.push_back({"/points/" + std::to_string(i), "x and y must be finite numbers"});
  if (!issues.empty())
    return Problem::of(Problem::Kind::invalid, "route points refused", std::move(issues));
  route_.insert(route_.end(), points.begin(), points.end());
  return Ok{};
}

Node RollingOrder::node(std::size_t k, bool released) const {
  Node n;
  n.nodeId = order_id_ + "-n" + std::to_string(k);
  n.sequenceId = static_cast<std::uint32_t>(2 * k);
  n.released = released;
  NodePosition p;
  p.x = route_[k].x;
  p.y = route_[k].y;
  p.allowedDeviationXy = options_.allowed_deviation_xy_m;
  p.mapId = options_.mapId;
  n.nodePosition = std::move(p);
  return n;
}

Edge RollingOrder::edge(std::size_t k, bool released) const {
  Edge e;
  e.edgeId = order_id_ + "-e" + std::to_string(k);
  e.sequenceId = static_cast<std::uint32_t>(2 * k + 1);
  e.released = released;
  e.startNodeId = order_id_ + "-n" + std::to_string(k);
  e.endNodeId = order_id_ + "-n" + std::to_string(k + 1);
  e.maxSpeed = options_.max_speed_mps;
  return e;
}

std::optional<Order> RollingOrder::next(std::size_t released_nodes) {
  if (route_.empty()) return std::nullopt;
  const std::size_t base_end = std::clamp<std::size_t>(released_nodes, 1, route_.size());
  if (last_update_id_ && base_end <= released_) return std::nullopt;  // the base cannot shrink
  // The first message starts at node 0; an update at the stitching node, the last base node
  // of the previous message.
  const std::size_t first = last_update_id_ ? released_ - 1 : 0;
  const std::size_t end = std::min(route_.size(), base_end + options_.horizon_nodes);
  Order o;
  o.orderId = order_id_;
  o.orderUpdateId = last_update_id_ ? *last_update_id_ + 1 : 0;
  for (std::size_t k = first; k < end; ++k) {
    o.nodes.push_back(node(k, k < base_end));
    if (k + 1 < end) o.edges.push_back(edge(k, k + 1 < base_end));
  }
  released_ = base_end;
  last_update_id_ = o.orderUpdateId;
  return o;
}

}  // namespace agv::vda5050
