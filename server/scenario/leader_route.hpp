#pragma once
// The leader's route on a scenario's site map: the clearance rule (how far the route keeps from
// the map's obstacles for this formation), the plan through the mission's waypoints
// (control/route_planner.hpp) and the prepared maps it reuses. The scenario loader fills
// MissionSpec::route with it, so every consumer of a scenario with a map (dispatch, rerun,
// `agv-station simulate`, the route preview) drives and shows the same route. The rule and its
// reason are in docs/algorithms.md, "The leader's route planner", "The clearance rule".
#include "control/route_planner.hpp"
#include "server/core/result.hpp"
#include "sim/scenario.hpp"

namespace agv {

/// What the leader's route keeps from the map beyond the formation's half-width: the leader's
/// path tracking error and the followers' lag at corners, which VFH+ and the potential field
/// correct. Our choice: 0.3 m, twice the body radius of paper Table 3.
inline constexpr double kRouteMarginM = 0.3;

/// The clearance the leader's route keeps from every obstacle cell centre: the formation's
/// half-width across the direction of travel (the largest lateral slot offset plus that
/// follower's body radius, at least the leader's body radius) plus kRouteMarginM. Followers
/// behind the leader drive the same corridor; the ones beside it need its width. Requires a
/// scenario that validates (every mission vehicle known).
double route_clearance_m(const Scenario& s);

/// The leader's route from its initial pose through the mission's waypoints on s.world.map
/// (which must be set), smoothed by RoutePlannerParams' defaults. A point the plan cannot serve
/// is an invalid problem at "/mission/leader" (the start) or "/mission/waypoints/<k>"; a map the
/// planner cannot prepare is an internal problem.
Result<Route> plan_leader_route(const Scenario& s);

/// Sets s.mission.route: the planned route's points with a map, nothing (straight legs) without
/// one. On failure the route is left empty and the problem is plan_leader_route's.
Status attach_leader_route(Scenario& s);

}  // namespace agv
