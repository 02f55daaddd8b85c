#pragma once
// The station's zones around a run: the stored zones a dispatched scenario drives with, and the
// check that the leader's route never crosses a keep-out zone (docs/zones.md). The breach
// alarms and actions of a running run are RunManager members (run_zones.cpp).
#include <string>
#include <vector>

#include "control/zones.hpp"
#include "server/core/result.hpp"
#include "server/scenario/station_scenario.hpp"

namespace agv {

class RunStore;

/// The zones `store` holds for scenario `name`, parsed; a stored zone that no longer reads is an
/// issue at `pointer` (a dispatch is refused rather than run without a safety zone).
Result<std::vector<Zone>> stored_zones(RunStore& store, const std::string& name,
                                       const std::string& pointer);

/// `zones` added to the scenario's world: a stored zone replaces the scenario file's zone of the
/// same name.
void merge_zones(World& world, std::vector<Zone> zones);

/// The leader's straight legs (its start, then each waypoint in order) against the world's
/// keep-out zones, inflated by the leader's body radius: every leg that crosses one is an issue
/// at `prefix` + "/waypoints/i" naming the zone (a start inside one: at `prefix` + "/leader").
/// The one check a dispatch makes; a route planned on a site map is checked by planning it on
/// the map with the zones burnt in (burn_keep_out_zones).
Status check_route_against_zones(const StationScenario& s, const std::string& prefix);

}  // namespace agv
