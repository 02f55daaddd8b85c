#pragma once
// One vehicle's VDA 5050 order over a route that grows and is released step by step: the leader's
// route at once, a follower's slot trajectory point by point as the leader advances. The first
// message is the order (orderUpdateId 0); each later one is an order update (orderUpdateId + 1)
// that starts at the last base node of the previous message (the stitching node, resent
// unchanged), releases the nodes up to the new base end and carries the next few nodes as the
// horizon. The base never changes and every node and edge keeps its sequenceId (nodes 0, 2,
// 4, …, edges 1, 3, …), as the 2.0 order-update rules require (docs/vda5050.md "How orders are
// built"). Pure: no I/O, no clock.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "server/core/result.hpp"
#include "server/vda5050/messages.hpp"

namespace agv::vda5050 {

/// A point of a route in the map frame (m).
struct RoutePoint {
  double x = 0.0;
  double y = 0.0;
  friend bool operator==(const RoutePoint&, const RoutePoint&) = default;
};

struct OrderOptions {
  std::string mapId;                    ///< the map every node position is on
  double allowed_deviation_xy_m = 0.5;  ///< [m] how near a node counts as traversed
  std::optional<double> max_speed_mps;  ///< [m/s] on every edge (unset: the vehicle's own)
  std::size_t horizon_nodes = 2;        ///< unreleased nodes sent after the base
};

class RollingOrder {
 public:
  /// `orderId` names every message; node ids are `{orderId}-n{k}`, edge ids `{orderId}-e{k}`
  /// (edge k joins node k to node k + 1).
  RollingOrder(std::string orderId, OrderOptions options);

  /// Appends points to the route; refused whole (an issue at /points/i) when one is not finite.
  Status append(std::span<const RoutePoint> points);

  /// The next message when the base grows: releases the route up to `released_nodes` nodes
  /// (clamped to 1..size()); nullopt when nothing new would be released (or the route is empty).
  /// The header is left empty: the sender stamps it when it sends (headerId counts sent
  /// messages only).
  std::optional<Order> next(std::size_t released_nodes);

  const std::string& order_id() const { return order_id_; }
  std::size_t size() const { return route_.size(); }
  /// Nodes released so far (0 before the first message).
  std::size_t released() const { return released_; }
  /// The orderUpdateId of the last message (nullopt before the first).
  std::optional<std::uint32_t> last_update_id() const { return last_update_id_; }

 private:
  Node node(std::size_t k, bool released) const;
  Edge edge(std::size_t k, bool released) const;

  std::string order_id_;
  OrderOptions options_;
  std::vector<RoutePoint> route_;
  std::size_t released_ = 0;
  std::optional<std::uint32_t> last_update_id_;
};

}  // namespace agv::vda5050
