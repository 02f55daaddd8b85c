#pragma once
// The site map routes (site_maps.cpp): PUT /maps/{name}, GET /maps, GET /maps/{name}, GET
// /maps/{name}/image.pgm (the lookup that lets scenarios name stored maps is declared in
// api.hpp). Private to server/api/.
#include <string>

#include "server/api/router.hpp"

namespace agv {
class RunStore;
}  // namespace agv

namespace agv::api {

struct ApiServices;

ApiResponse put_map(const ApiServices& api, const RequestContext& request);
ApiResponse list_maps(const ApiServices& api, const RequestContext& request);
ApiResponse get_map(const ApiServices& api, const RequestContext& request);
ApiResponse get_map_image(const ApiServices& api, const RequestContext& request);

}  // namespace agv::api
