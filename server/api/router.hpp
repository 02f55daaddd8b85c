#pragma once
// The REST router and what every handler shares: the route table's row type (method, path
// template, the role it needs, handler), matching a decoded path against the table, decoding a
// request target (path segments and query, percent-decoded), the bearer token and its refusals
// (401, 403), and the building blocks of responses (JSON, problem+json, parsed bodies). Private
// to server/api/.
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/api/api.hpp"
#include "server/core/result.hpp"
#include "server/core/role.hpp"

namespace agv::api {

/// Every route is under this prefix; route templates are relative to it.
inline constexpr std::string_view kApiPrefix = "/api/v1";
inline constexpr const char* kJsonType = "application/json";

/// A request as a handler sees it: matched, decoded, authorized and within the body limit.
struct RequestContext {
  const ApiRequest& request;
  std::vector<std::string> params;           ///< the path's "{x}" segments, decoded, in order
  std::map<std::string, std::string> query;  ///< decoded; a repeated key keeps its last value
  /// Who it acts as: the token's holder on a route that needs operator or admin (its name is
  /// recorded with the operator actions); on a viewer route, anonymous (name "", viewer).
  Principal principal;

  const std::string& param(std::size_t i) const { return params.at(i); }
  std::optional<std::string> query_value(const std::string& key) const;
  /// A request header by its lower-case name.
  std::optional<std::string> header(const std::string& lower_name) const;
  const std::string& body() const { return request.body; }
};

struct ApiServices;  // server/api/handlers.hpp
using Handler = ApiResponse (*)(const ApiServices& api, const RequestContext& request);

/// How large a body a route takes: ApiOptions::body_limit, or ApiOptions::upload_body_limit for
/// the routes that take files (a site map's image).
enum class BodySize { normal, upload };

/// One row of the route table. `path` is relative to kApiPrefix; "{x}" matches one non-empty
/// segment and becomes a RequestContext::params entry. `role`: the least role that may call it;
/// viewer = anyone, no token (server/core/role.hpp).
struct Route {
  std::string_view method;
  std::string_view path;
  Role role;
  Handler handler;
  BodySize body = BodySize::normal;
};

/// The outcome of matching a path: `allow` lists the methods of every route whose path matches
/// (", "-separated, in table order; empty = no such resource), `route` is the one whose method
/// matches too (null = method not allowed).
struct RouteMatch {
  const Route* route = nullptr;
  std::vector<std::string> params;
  std::string allow;
};

/// The route table, with each template split into segments once.
class Router {
 public:
  explicit Router(std::vector<Route> routes);
  RouteMatch match(std::string_view method, const std::vector<std::string>& segments) const;
  const std::vector<Route>& routes() const { return routes_; }

 private:
  std::vector<Route> routes_;
  std::vector<std::vector<std::string_view>> segments_;  ///< per route, its template split at '/'
};

/// A request target split at '?' and decoded.
struct DecodedTarget {
  std::string path;                   ///< as received, e.g. "/api/v1/runs/r-1"
  std::vector<std::string> segments;  ///< the path under kApiPrefix split at '/', decoded
  std::map<std::string, std::string> query;
};

/// Decodes a target; not_found outside kApiPrefix, bad_request on a malformed escape.
Result<DecodedTarget> decode_target(std::string_view target);

/// The token of `Authorization: Bearer <token>`; nullopt without the header, "" when it is not a
/// bearer one.
std::optional<std::string> bearer_token(const ApiRequest& request);
/// 401 with `WWW-Authenticate: Bearer`: no token (`missing`), or one that is wrong or revoked.
ApiResponse unauthorized(bool missing, Role needed);
/// 403: the token `who` holds is valid but its role is below `needed`; the problem names both.
ApiResponse forbidden(const Principal& who, Role needed, const std::string& what);

// Responses.
ApiResponse json_response(int status, const nlohmann::json& body);
/// A response with a status and no body (204, 304).
ApiResponse empty_response(int status);
/// The one place a Problem becomes HTTP: problem+json with the status of its kind (status_of) and
/// the kind's title. An invalid problem lists its issues as "errors" ({pointer, detail} each,
/// pointers into the request body) under the detail "<n> problem(s) in the request body; see
/// errors"; every other kind carries the problem's own detail.
ApiResponse respond(const Problem& problem);
ApiResponse not_found(const std::string& detail);
ApiResponse bad_request(const std::string& detail);
ApiResponse conflict(const std::string& detail);
ApiResponse internal_error(const std::string& detail);
/// 405 with the Allow header.
ApiResponse method_not_allowed(const std::string& method, const std::string& allow);
/// 413 naming the limit in bytes.
ApiResponse content_too_large(std::size_t limit);
/// 422 with one {pointer, detail} per issue.
ApiResponse unprocessable(std::vector<Issue> issues);

// Request parsing.
/// Parses a JSON body; a parse error is a malformed Problem with the byte position.
Result<nlohmann::json> parse_body(const std::string& body);
/// A finite decimal number, the whole string.
bool parse_double(const std::string& s, double& out);
/// An integer, the whole string.
bool parse_int(const std::string& s, int& out);
/// The page_size query parameter: 50 when absent; nullopt when not an integer in 1..500.
std::optional<int> page_size(const RequestContext& request);

}  // namespace agv::api
