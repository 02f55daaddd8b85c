// GET /diagnostics/udp: the vehicle links' datagram counters per endpoint and the senders that
// are not registered (at most Fleet::kMaxListed; listing_overflow counts the rest).
#include "server/api/handlers.hpp"
#include "server/api/views.hpp"
#include "server/runs/run_manager.hpp"

namespace agv::api {

using json = nlohmann::json;

ApiResponse get_udp_diagnostics(const ApiServices& api, const RequestContext&) {
  Fleet* f = api.runs.fleet();
  json endpoints = json::array(), unregistered = json::array();
  std::uint64_t overflow = 0;
  if (f != nullptr) {
    for (const SourceCounters& c : f->counters()) endpoints.push_back(source_counters_json(c));
    for (const UnregisteredSender& u : f->unregistered())
      unregistered.push_back(unregistered_sender_json(u));
    overflow = f->listing_overflow();
  }
  return json_response(200, {{"fleet", f != nullptr},
                             {"endpoints", endpoints},
                             {"unregistered", unregistered},
                             {"listing_overflow", overflow},
                             {"max_listed", Fleet::kMaxListed}});
}

}  // namespace agv::api
