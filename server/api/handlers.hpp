#pragma once
// What the route handlers share (ApiServices: the run manager, the store, the options, the cache
// of finished runs) and every handler, one per (method, path) of the route table in api.cpp. Each
// resource's handlers are in its own file (service.cpp, auth.cpp, vehicles.cpp, scenarios.cpp,
// missions.cpp, runs.cpp, telemetry.cpp, events.cpp, formations.cpp, maps.cpp, diagnostics.cpp,
// alarms.cpp, stop.cpp, zones.cpp). Private to server/api/.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "server/api/api.hpp"
#include "server/api/router.hpp"

namespace agv {
class RunManager;
class RunStore;
class TokenStore;
}  // namespace agv

namespace agv::api {

/// Serialized GET /runs/{id} bodies of finished runs. A terminal run never changes again (the
/// summary is stored before the terminal status), so only DELETE drops an entry. Bounded: the
/// map is cleared when it reaches kMaxEntries. Thread-safe.
class FinishedRunCache {
 public:
  static constexpr std::size_t kMaxEntries = 1024;
  /// The cached body (counted as a hit), or null.
  std::shared_ptr<const std::string> find(const std::string& run_id);
  void put(const std::string& run_id, const std::string& body);
  void erase(const std::string& run_id);
  std::uint64_t hits() const;

 private:
  mutable std::mutex mutex_;
  std::unordered_map<std::string, std::shared_ptr<const std::string>> bodies_;
  std::uint64_t hits_ = 0;
};

/// Members of GET /health that parts above the API add (Api::add_health_section).
class HealthSections {
 public:
  void add(std::string name, std::function<nlohmann::json()> section) {
    std::lock_guard lock(mutex_);
    sections_.emplace_back(std::move(name), std::move(section));
  }
  void fill(nlohmann::json& health) const {
    std::lock_guard lock(mutex_);
    for (const auto& [name, section] : sections_) health[name] = section();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::pair<std::string, std::function<nlohmann::json()>>> sections_;
};

struct ApiServices {
  RunManager& runs;
  RunStore& store;
  const ApiOptions& options;
  mutable FinishedRunCache finished_runs;
  HealthSections health;
  std::shared_ptr<TokenStore> tokens;  ///< the named tokens; null: open_tokens failed
  std::string tokens_error;            ///< why open_tokens failed
  void open_tokens();                  ///< auth.cpp
};

// auth.cpp
/// The station's own token (admin, options.token_name) or a valid named token; nullopt: none.
Result<std::optional<Principal>> authenticate(const ApiServices& api, std::string_view token);
ApiResponse get_whoami(const ApiServices& api, const RequestContext& request);

// service.cpp
ApiResponse get_health(const ApiServices& api, const RequestContext& request);
ApiResponse get_openapi(const ApiServices& api, const RequestContext& request);
ApiResponse get_stream(const ApiServices& api, const RequestContext& request);
// vehicles.cpp
ApiResponse list_vehicles(const ApiServices& api, const RequestContext& request);
// scenarios.cpp
ApiResponse list_scenarios(const ApiServices& api, const RequestContext& request);
ApiResponse get_scenario(const ApiServices& api, const RequestContext& request);
ApiResponse put_scenario(const ApiServices& api, const RequestContext& request);
// missions.cpp
ApiResponse list_missions(const ApiServices& api, const RequestContext& request);
ApiResponse create_mission(const ApiServices& api, const RequestContext& request);
ApiResponse get_mission(const ApiServices& api, const RequestContext& request);
ApiResponse replace_mission(const ApiServices& api, const RequestContext& request);
ApiResponse delete_mission(const ApiServices& api, const RequestContext& request);
// runs.cpp
ApiResponse list_runs(const ApiServices& api, const RequestContext& request);
ApiResponse create_run(const ApiServices& api, const RequestContext& request);
ApiResponse get_run(const ApiServices& api, const RequestContext& request);
ApiResponse delete_run(const ApiServices& api, const RequestContext& request);
ApiResponse cancel_run(const ApiServices& api, const RequestContext& request);
ApiResponse resume_run(const ApiServices& api, const RequestContext& request);
// telemetry.cpp
ApiResponse get_telemetry(const ApiServices& api, const RequestContext& request);
// export.cpp
ApiResponse get_run_mcap(const ApiServices& api, const RequestContext& request);
// events.cpp
ApiResponse list_events(const ApiServices& api, const RequestContext& request);
// formations.cpp
ApiResponse preview_formation(const ApiServices& api, const RequestContext& request);
// maps.cpp
ApiResponse get_occupancy(const ApiServices& api, const RequestContext& request);
// diagnostics.cpp
ApiResponse get_udp_diagnostics(const ApiServices& api, const RequestContext& request);
// alarms.cpp
ApiResponse list_alarms(const ApiServices& api, const RequestContext& request);
ApiResponse get_alarm(const ApiServices& api, const RequestContext& request);
ApiResponse acknowledge_alarm(const ApiServices& api, const RequestContext& request);
// stop.cpp
ApiResponse stop_all(const ApiServices& api, const RequestContext& request);
// zones.cpp
ApiResponse list_zones(const ApiServices& api, const RequestContext& request);
ApiResponse get_zone(const ApiServices& api, const RequestContext& request);
ApiResponse put_zone(const ApiServices& api, const RequestContext& request);
ApiResponse delete_zone(const ApiServices& api, const RequestContext& request);

}  // namespace agv::api
