#pragma once
// POST /routes/preview (route_preview.cpp): the leader's planned route for a mission body on its
// scenario's site map, and the footprint the plan keeps clear. Private to server/api/.
#include "server/api/router.hpp"
#include "sim/scenario.hpp"

namespace agv::api {

struct ApiServices;

/// The clearance the leader's route keeps from every obstacle cell: the leader's body radius
/// plus the formation's extent (the largest slot distance from the leader plus that follower's
/// body radius), so the followers fit wherever the leader drives.
double formation_footprint_m(const Scenario& s);

ApiResponse preview_route(const ApiServices& api, const RequestContext& request);

}  // namespace agv::api
