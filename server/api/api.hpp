#pragma once
// The REST API under /api/v1 as a pure function: Request in, Response out. No sockets: the HTTP
// server (server/http/http_server.cpp) adapts Beast messages to these structs, and tests call the
// router directly. Errors are RFC 9457 problem+json. The router and the handlers behind this
// interface are private to server/api/ (router.hpp, handlers.hpp, one .cpp per resource).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/core/result.hpp"
#include "server/core/role.hpp"

namespace agv {

class RunManager;
class RunStore;

struct ApiRequest {
  std::string method;                          ///< "GET", "POST", ...
  std::string target;                          ///< path and query, e.g. "/api/v1/runs?page_size=2"
  std::map<std::string, std::string> headers;  ///< names in lower case
  std::string body;
};

/// Fills `chunk` with the next piece of a streamed body; returns false when there is no more
/// (chunk is then empty). Called on the connection's strand, one call at a time.
using ChunkSource = std::function<bool(std::string& chunk)>;

struct ApiResponse {
  int status = 200;
  std::vector<std::pair<std::string, std::string>> headers;  ///< besides Content-Length
  std::string body;
  ChunkSource stream;  ///< set: the body is streamed chunk by chunk (body ignored)
  std::optional<std::string> header(std::string_view name) const;
};

struct ApiOptions {
  /// The station's own token (--token, $AGV_STATION_TOKEN or the token file): an admin token
  /// named `token_name`, beside the named tokens of the database (server/store/token_store.hpp).
  /// "" = none.
  std::string token;
  std::size_t body_limit = 1024 * 1024;     ///< bytes; more → 413
  std::string session_id;                   ///< shown by /health
  std::size_t telemetry_chunk_rows = 2000;  ///< rows per streamed chunk
  std::string token_name = "operator";      ///< the name `token` acts as (--token-name)
  /// bytes, for the routes that take files (PUT /maps/{name}); more → 413. A 300 m × 200 m site
  /// at 5 cm is 24 M cells: 24 MB as a PGM, 32 MB once base64-encoded in JSON.
  std::size_t upload_body_limit = 64 * 1024 * 1024;
};

namespace api {
struct ApiServices;  // server/api/handlers.hpp
struct Route;        // server/api/router.hpp
}  // namespace api

class Api {
 public:
  Api(RunManager& runs, RunStore& store, ApiOptions options);
  ~Api();
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;
  /// Routes the request (server/api/api.cpp holds the route table) and answers it.
  ApiResponse handle(const ApiRequest& request) const;
  /// The largest body the route of `method` `target` takes (ApiOptions::body_limit for a target
  /// no route matches): the HTTP server reads the header, asks, then reads at most this much.
  std::size_t body_limit(std::string_view method, std::string_view target) const;
  /// The largest body any route takes.
  std::size_t largest_body_limit() const;
  const ApiOptions& options() const { return options_; }
  /// Who presents `token`: the station's own token (admin, named options().token_name), else a
  /// valid named token of the database; nullopt for none (wrong or revoked). Problem:
  /// unavailable (the token store failed). For the WebSocket's auth message too.
  Result<std::optional<Principal>> authenticate(std::string_view token) const;
  /// How many GET /runs/{id} were answered from the cache of finished runs (tests, /health).
  std::uint64_t run_cache_hits() const;
  /// Adds the member `name` to GET /health, filled by `section` at each request, for a part
  /// above the API (the Foxglove server's counters). `section` runs on the HTTP thread: it must
  /// be thread-safe and outlive the Api's requests.
  void add_health_section(std::string name, std::function<nlohmann::json()> section);

 private:
  std::size_t limit_of(const api::Route& route) const;

  ApiOptions options_;
  std::unique_ptr<api::ApiServices> services_;  ///< what the handlers use
};

/// Every (method, path template) the router answers, paths relative to /api/v1
/// (e.g. {"GET", "/runs/{id}"}).
std::vector<std::pair<std::string, std::string>> api_routes();
/// One row of the route table as the tests and the OpenAPI check see it.
struct ApiRouteRole {
  std::string method;
  std::string path;  ///< relative to /api/v1
  Role role;         ///< the least role that may call it (viewer: no token needed)
};
/// Every route with the role it needs, in table order.
std::vector<ApiRouteRole> api_route_roles();
/// The role the WebSocket stream's commands (cancel) need; subscribing needs none (viewer).
inline constexpr Role kStreamCommandRole = Role::operator_;
/// Makes scenarios (server/scenario/map_catalog.hpp) find the site maps stored in `store`
/// (PUT /maps/{name}) before the map files, until clear_stored_map_lookup(). `store` must outlive
/// the lookup: Api's constructor installs it and its destructor clears it; a station installs it
/// once more before its run manager loads the stored scenarios, which may name stored maps.
void install_stored_map_lookup(RunStore& store);
void clear_stored_map_lookup();
/// server/api/openapi.json, embedded at build time.
std::string_view openapi_document();

/// An RFC 9457 problem response. `errors`: one {pointer, detail} per problem (422).
ApiResponse problem_response(int status, const std::string& title, const std::string& detail,
                             const nlohmann::json& errors = nullptr);
/// Constant-time comparison (no early exit on the first differing byte).
bool constant_time_equal(std::string_view a, std::string_view b);
/// Decodes %xx and (in queries) '+'; nullopt on a malformed escape or a decoded NUL.
std::optional<std::string> percent_decode(std::string_view s, bool plus_is_space);

}  // namespace agv
