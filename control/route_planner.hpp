#pragma once
// The leader's route planner: from a start pose through the operator's waypoints, in order, to
// the goal (the last waypoint) on a prepared site map (control/route_map.hpp), as a drivable
// polyline that keeps the footprint radius from every obstacle. A pure function: same map and
// input, same route. The rules (any-angle search, levels, corner arcs, stops) are in
// docs/algorithms.md, "The leader's route planner".
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "control/geometry.hpp"
#include "control/route_map.hpp"

namespace agv {

/// How corners are smoothed.
struct RoutePlannerParams {
  /// Radius of the arc fitted into every corner: the tightest turn the leader takes at cruise
  /// speed with its formation. Our choice: a follower at lateral offset e drives radius R + e,
  /// and 1 m keeps a 0.5 m-wide formation's outer follower within 1.5× the leader's speed.
  double turn_radius_m = 1.0;
  /// Smallest arc tried (the radius is halved from turn_radius_m while it does not fit, down to
  /// this); a corner no arc fits becomes a stop. DriveParams::min_turning_radius_m (paper
  /// Table 4): the tightest arc the vehicle drives at all.
  double min_turn_radius_m = 0.1;
  double arc_step_m = 0.1;  ///< arc chord length (at most): the polyline's resolution on arcs

  /// Empty when valid; otherwise what is wrong.
  std::string validate() const;
};

enum class RouteError : std::uint8_t {
  none,
  bad_input,    ///< map not prepared, bad parameters, no waypoint, non-finite point
  off_map,      ///< the point lies outside the map
  blocked,      ///< the point lies within the footprint radius of an obstacle
  unreachable,  ///< no path keeps the clearance from the previous point to this one
};
const char* to_string(RouteError e);

/// A drivable route.
struct Route {
  std::vector<Vec2> points;  ///< polyline, the start first and the goal last
  /// points[waypoint_points[i]] is waypoints[i], exactly; ascending.
  std::vector<std::size_t> waypoint_points;
  /// Indices of the points where the vehicle halts and turns on the spot (a differential drive
  /// can): via-points the route turns at, and corners no arc of at least min_turn_radius_m fits.
  std::vector<std::size_t> stops;
  double length_m = 0.0;  ///< along the polyline
};

/// A route, or which point failed and why.
struct RouteResult {
  RouteError error = RouteError::none;
  /// On an error: the point that failed, -1 for the start, i for waypoints[i] (for
  /// `unreachable`: the waypoint the leg towards it fails to reach).
  int waypoint = -1;
  std::string message;  ///< on an error: a sentence for the operator
  Route route;          ///< without an error

  bool ok() const { return error == RouteError::none; }
};

/// Plans from `start` (its position; the heading is not constrained: the vehicle turns on the
/// spot onto the first leg) through every waypoint in order. The goal is waypoints.back().
RouteResult plan_route(const RouteMap& map, const RoutePlannerParams& params, const Pose2& start,
                       std::span<const Vec2> waypoints);

}  // namespace agv
