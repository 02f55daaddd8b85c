#pragma once
// POST /routes/preview (route_preview.cpp): the leader's planned route for a mission body on its
// scenario's site map, the one a dispatch of that body drives. Private to server/api/.
#include "server/api/router.hpp"

namespace agv::api {

struct ApiServices;

ApiResponse preview_route(const ApiServices& api, const RequestContext& request);

}  // namespace agv::api
