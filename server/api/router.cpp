// The router's matching and decoding, the bearer token and its refusals (401, 403), and the
// shared response and parsing helpers (see router.hpp); also the public helpers of api.hpp
// (problem_response, constant_time_equal, percent_decode, ApiResponse::header).
#include "server/api/router.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <utility>

#include "server/core/json_parse.hpp"

namespace agv {

using json = nlohmann::json;

namespace {

constexpr const char* kProblemType = "application/problem+json";

std::vector<std::string_view> split_path(std::string_view p) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i <= p.size()) {
    std::size_t j = p.find('/', i);
    if (j == std::string_view::npos) j = p.size();
    out.push_back(p.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

bool is_parameter(std::string_view segment) { return segment.size() > 2 && segment.front() == '{'; }

// Matches decoded segments against a split template; fills params only on a match.
bool match_template(const std::vector<std::string_view>& tmpl,
                    const std::vector<std::string>& segments, std::vector<std::string>& params) {
  if (tmpl.size() != segments.size()) return false;
  std::vector<std::string> p;
  for (std::size_t i = 0; i < tmpl.size(); ++i) {
    if (is_parameter(tmpl[i])) {
      if (segments[i].empty()) return false;
      p.push_back(segments[i]);
    } else if (tmpl[i] != segments[i]) {
      return false;
    }
  }
  params = std::move(p);
  return true;
}

// "a=1&b=2": '&'-separated pairs, empty pairs skipped, '+' is a space; false on a bad escape.
bool decode_query(std::string_view raw, std::map<std::string, std::string>& query) {
  for (std::size_t i = 0; i < raw.size();) {
    std::size_t j = raw.find('&', i);
    if (j == std::string_view::npos) j = raw.size();
    const std::string_view kv = raw.substr(i, j - i);
    i = j + 1;
    if (kv.empty()) continue;
    const std::size_t eq = kv.find('=');
    auto k = percent_decode(kv.substr(0, eq), true);
    auto v =
        percent_decode(eq == std::string_view::npos ? std::string_view() : kv.substr(eq + 1), true);
    if (!k || !v) return false;
    query[*k] = *v;
  }
  return true;
}

}  // namespace

std::optional<std::string> ApiResponse::header(std::string_view name) const {
  for (const auto& [k, v] : headers) {
    if (k.size() != name.size()) continue;
    bool eq = true;
    for (std::size_t i = 0; i < k.size() && eq; ++i)
      eq = std::tolower(static_cast<unsigned char>(k[i])) ==
           std::tolower(static_cast<unsigned char>(name[i]));
    if (eq) return v;
  }
  return std::nullopt;
}

ApiResponse problem_response(int status, const std::string& title, const std::string& detail,
                             const json& errors) {
  json j = {{"type", "about:blank"}, {"title", title}, {"status", status}, {"detail", detail}};
  if (!errors.is_null()) j["errors"] = errors;
  ApiResponse r;
  r.status = status;
  r.headers.emplace_back("Content-Type", kProblemType);
  r.body = j.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

bool constant_time_equal(std::string_view a, std::string_view b) {
  // Length leaks (tokens have a fixed length); the content does not.
  unsigned diff = a.size() == b.size() ? 0U : 1U;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0U;
    const unsigned y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0U;
    diff |= x ^ y;
  }
  return diff == 0;
}

std::optional<std::string> percent_decode(std::string_view s, bool plus_is_space) {
  std::string out;
  out.reserve(s.size());
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%') {
      if (i + 2 >= s.size()) return std::nullopt;
      const int h = hex(s[i + 1]);
      const int l = hex(s[i + 2]);
      if (h < 0 || l < 0) return std::nullopt;
      const char c = static_cast<char>(h * 16 + l);
      if (c == '\0') return std::nullopt;
      out.push_back(c);
      i += 2;
    } else if (plus_is_space && s[i] == '+') {
      out.push_back(' ');
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

namespace api {

std::optional<std::string> RequestContext::query_value(const std::string& key) const {
  auto it = query.find(key);
  if (it == query.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> RequestContext::header(const std::string& lower_name) const {
  auto it = request.headers.find(lower_name);
  if (it == request.headers.end()) return std::nullopt;
  return it->second;
}

Router::Router(std::vector<Route> routes) : routes_(std::move(routes)) {
  for (const Route& r : routes_) segments_.push_back(split_path(r.path.substr(1)));
}

RouteMatch Router::match(std::string_view method, const std::vector<std::string>& segments) const {
  RouteMatch m;
  for (std::size_t i = 0; i < routes_.size(); ++i) {
    std::vector<std::string> p;
    if (!match_template(segments_[i], segments, p)) continue;
    m.allow += (m.allow.empty() ? "" : ", ") + std::string(routes_[i].method);
    if (routes_[i].method == method) {
      m.route = &routes_[i];
      m.params = std::move(p);
    }
  }
  return m;
}

Result<DecodedTarget> decode_target(std::string_view target) {
  const std::size_t qpos = target.find('?');
  const std::string_view raw_path = target.substr(0, qpos);
  const std::string_view raw_query =
      qpos == std::string_view::npos ? std::string_view() : target.substr(qpos + 1);
  if (raw_path.substr(0, kApiPrefix.size()) != kApiPrefix ||
      (raw_path.size() > kApiPrefix.size() && raw_path[kApiPrefix.size()] != '/')) {
    return Problem::of(Problem::Kind::not_found, "no such resource (the API is under /api/v1)");
  }
  DecodedTarget out;
  out.path = std::string(raw_path);
  for (std::string_view s :
       split_path(raw_path.substr(std::min(raw_path.size(), kApiPrefix.size() + 1)))) {
    auto d = percent_decode(s, false);
    if (!d)
      return Problem::of(Problem::Kind::bad_request, "malformed percent-encoding in the path");
    out.segments.push_back(std::move(*d));
  }
  if (!decode_query(raw_query, out.query))
    return Problem::of(Problem::Kind::bad_request, "malformed percent-encoding in the query");
  return out;
}

std::optional<std::string> bearer_token(const ApiRequest& request) {
  auto it = request.headers.find("authorization");
  if (it == request.headers.end()) return std::nullopt;
  const std::string prefix = "Bearer ";
  if (it->second.size() <= prefix.size() || it->second.compare(0, prefix.size(), prefix) != 0)
    return std::string();
  return it->second.substr(prefix.size());
}

ApiResponse unauthorized(bool missing, Role needed) {
  const std::string role = to_string(needed);
  const std::string why = missing ? "this route needs a token of the role " + role +
                                        ": send Authorization: Bearer <token>"
                                  : "the bearer token is wrong or revoked";
  ApiResponse r = problem_response(
      401, "Unauthorized",
      why +
          (!missing && needed != Role::viewer ? " (this route needs the role " + role + ")" : ""));
  r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"agv-station\"");
  if (needed == Role::viewer) return r;
  json j = json::parse(r.body);
  j["required_role"] = role;
  r.body = j.dump();
  return r;
}

ApiResponse forbidden(const Principal& who, Role needed, const std::string& what) {
  ApiResponse r = problem_response(403, "Forbidden",
                                   what + " needs the role " + to_string(needed) + "; the token " +
                                       who.name + " has the role " + to_string(who.role));
  json j = json::parse(r.body);
  j["required_role"] = to_string(needed);
  j["role"] = to_string(who.role);
  r.body = j.dump();
  return r;
}

ApiResponse json_response(int status, const json& body) {
  ApiResponse r;
  r.status = status;
  r.headers.emplace_back("Content-Type", kJsonType);
  r.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

ApiResponse empty_response(int status) {
  ApiResponse r;
  r.status = status;
  return r;
}

namespace {

const char* title_of(Problem::Kind kind) {
  switch (kind) {
    case Problem::Kind::malformed:
      return "Malformed JSON";  // every body the API reads is JSON
    case Problem::Kind::bad_request:
      return "Bad Request";
    case Problem::Kind::invalid:
      return "Validation failed";
    case Problem::Kind::not_found:
      return "Not Found";
    case Problem::Kind::conflict:
      return "Conflict";
    case Problem::Kind::unavailable:
      return "Service Unavailable";
    case Problem::Kind::internal:
      break;
  }
  return "Internal Server Error";
}

}  // namespace

ApiResponse respond(const Problem& problem) {
  const int status = status_of(problem.kind);
  ApiResponse r;
  if (problem.kind == Problem::Kind::invalid) {
    json errors = json::array();
    for (const Issue& i : problem.issues)
      errors.push_back({{"pointer", i.pointer}, {"detail", i.detail}});
    r = problem_response(
        status, title_of(problem.kind),
        std::to_string(problem.issues.size()) + " problem(s) in the request body; see errors",
        errors);
  } else {
    r = problem_response(status, title_of(problem.kind), problem.detail);
  }
  // RFC 9457 extension members, where the kind has them.
  const bool with_position = problem.kind == Problem::Kind::malformed && problem.position > 0;
  if (!with_position && problem.alarm_ids.empty()) return r;
  json j = json::parse(r.body);
  if (with_position) j["position"] = problem.position;
  if (!problem.alarm_ids.empty()) j["alarm_ids"] = problem.alarm_ids;
  r.body = j.dump();
  return r;
}

ApiResponse not_found(const std::string& detail) {
  return respond(Problem::of(Problem::Kind::not_found, detail));
}
ApiResponse bad_request(const std::string& detail) {
  return respond(Problem::of(Problem::Kind::bad_request, detail));
}
ApiResponse conflict(const std::string& detail) {
  return respond(Problem::of(Problem::Kind::conflict, detail));
}
ApiResponse internal_error(const std::string& detail) {
  return respond(Problem::of(Problem::Kind::internal, detail));
}

ApiResponse method_not_allowed(const std::string& method, const std::string& allow) {
  ApiResponse r = problem_response(405, "Method Not Allowed",
                                   method + " is not allowed here; allowed: " + allow);
  r.headers.emplace_back("Allow", allow);
  return r;
}

ApiResponse content_too_large(std::size_t limit) {
  return problem_response(413, "Content Too Large",
                          "the body exceeds " + std::to_string(limit) + " bytes");
}

ApiResponse unprocessable(std::vector<Issue> issues) {
  return respond(Problem::of(Problem::Kind::invalid, "", std::move(issues)));
}

Result<json> parse_body(const std::string& body) {
  JsonError e;
  std::optional<json> doc = parse_json(body, e);
  if (doc) return std::move(*doc);
  Problem p = Problem::of(Problem::Kind::malformed, "the body is not valid JSON: " + e.detail);
  p.position = e.byte;
  return p;
}

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

bool parse_int(const std::string& s, int& out) {
  if (s.empty()) return false;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size();
}

std::optional<int> page_size(const RequestContext& request) {
  int n = 50;
  const auto v = request.query_value("page_size");
  if (v && !(parse_int(*v, n) && n >= 1 && n <= 500)) return std::nullopt;
  return n;
}

}  // namespace api
}  // namespace agv
