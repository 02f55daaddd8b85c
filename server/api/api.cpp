#include "server/api/api.hpp"

#include <charconv>
#include <cmath>
#include <memory>
#include <unordered_map>

#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"
#include "server/scenario/scenario_loader.hpp"

namespace agv {

namespace {

using json = nlohmann::json;

constexpr std::string_view kPrefix = "/api/v1";
constexpr const char* kJson = "application/json";
constexpr const char* kProblem = "application/problem+json";

struct Route {
  std::string method;
  std::string path;  // relative to /api/v1, "{x}" = one segment
};

const std::vector<Route>& routes() {
  static const std::vector<Route> r = {
      {"GET", "/health"},
      {"GET", "/vehicles"},
      {"GET", "/scenarios"},
      {"GET", "/scenarios/{name}"},
      {"PUT", "/scenarios/{name}"},
      {"GET", "/missions"},
      {"POST", "/missions"},
      {"GET", "/missions/{id}"},
      {"PUT", "/missions/{id}"},
      {"DELETE", "/missions/{id}"},
      {"GET", "/runs"},
      {"POST", "/runs"},
      {"GET", "/runs/{id}"},
      {"DELETE", "/runs/{id}"},
      {"POST", "/runs/{id}/cancellation"},
      {"POST", "/runs/{id}/resumption"},
      {"GET", "/runs/{id}/telemetry"},
      {"GET", "/runs/{id}/events"},
      {"GET", "/maps/occupancy"},
      {"GET", "/openapi.json"},
      {"GET", "/stream"},
      {"GET", "/diagnostics/udp"},
  };
  return r;
}

std::vector<std::string> split_path(std::string_view p) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i <= p.size()) {
    std::size_t j = p.find('/', i);
    if (j == std::string_view::npos) j = p.size();
    out.emplace_back(p.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

// The route templates split into segments once (not on every request).
const std::vector<std::string>& template_segments(const std::string& tmpl) {
  static const std::map<std::string, std::vector<std::string>> split = [] {
    std::map<std::string, std::vector<std::string>> m;
    for (const Route& r : routes()) m.emplace(r.path, split_path(std::string_view(r.path).substr(1)));
    return m;
  }();
  return split.at(tmpl);
}

// Matches decoded segments against a template; fills params.
bool match(const std::string& tmpl, const std::vector<std::string>& segs, std::vector<std::string>& params) {
  const std::vector<std::string>& t = template_segments(tmpl);
  if (t.size() != segs.size()) return false;
  std::vector<std::string> p;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i].size() > 2 && t[i].front() == '{') {
      if (segs[i].empty()) return false;
      p.push_back(segs[i]);
    } else if (t[i] != segs[i]) {
      return false;
    }
  }
  params = std::move(p);
  return true;
}

ApiResponse json_response(int status, const json& body) {
  ApiResponse r;
  r.status = status;
  r.headers.emplace_back("Content-Type", kJson);
  r.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

json opt_json(const std::optional<std::int64_t>& v) { return v ? json(*v) : json(); }
json opt_json(const std::optional<std::string>& v) { return v ? json(*v) : json(); }

json run_json(const RunRecord& r) {
  json v = json::array();
  for (const auto& x : r.vehicles) v.push_back({{"vehicle_id", x.vehicle_id}, {"role", x.role}, {"source", x.source}});
  return {{"id", r.id},
          {"status", to_string(r.status)},
          {"created_at_ms", r.created_at_ms},
          {"started_at_ms", opt_json(r.started_at_ms)},
          {"ended_at_ms", opt_json(r.ended_at_ms)},
          {"config", r.config},
          {"summary", r.summary},
          {"rerun_of", opt_json(r.rerun_of)},
          {"state_hash", opt_json(r.state_hash)},
          {"error", opt_json(r.error)},
          {"vehicles", v},
          {"links", {{"self", std::string(kPrefix) + "/runs/" + r.id},
                     {"telemetry", std::string(kPrefix) + "/runs/" + r.id + "/telemetry"},
                     {"events", std::string(kPrefix) + "/runs/" + r.id + "/events"}}}};
}

json mission_json(const MissionRecord& m) {
  return {{"id", m.id}, {"name", m.name}, {"definition", m.definition}, {"created_at_ms", m.created_at_ms},
          {"updated_at_ms", m.updated_at_ms}};
}

json problems_json(const std::vector<ScenarioProblem>& ps) {
  json e = json::array();
  for (const auto& p : ps) e.push_back({{"pointer", p.path}, {"detail", p.message}});
  return e;
}

ApiResponse unprocessable(const std::vector<ScenarioProblem>& ps) {
  return problem_response(422, "Validation failed",
                          std::to_string(ps.size()) + " problem(s) in the request body; see errors", problems_json(ps));
}

ApiResponse not_found(const std::string& what) { return problem_response(404, "Not Found", what); }
ApiResponse bad_request(const std::string& what) { return problem_response(400, "Bad Request", what); }

// Parses a JSON body; a parse error becomes 400 with the byte position.
std::optional<json> parse_body(const std::string& body, ApiResponse& error) {
  try {
    return json::parse(body);
  } catch (const json::parse_error& e) {
    error = problem_response(400, "Malformed JSON",
                             "the body is not valid JSON: parse error at byte " + std::to_string(e.byte));
    error.body = [&] {
      json j = json::parse(error.body);
      j["position"] = e.byte;
      return j.dump();
    }();
    return std::nullopt;
  }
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

void put_num(std::string& line, double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  line.append(buf, r.ptr);
}

// Telemetry streamed in chunks: each chunk is a fresh bounded query continuing after the last row
// passed on (t_s, then the count of rows already seen at that t_s), so neither the store nor this
// side ever holds more than one chunk. Decimation (max_rate_hz) is applied here, per vehicle.
struct TelemetryCursor {
  RunStore* store = nullptr;
  SampleQuery query;
  bool csv = true;
  std::size_t chunk_rows = 2000;
  std::unordered_map<std::string, std::string> roles;
  std::unordered_map<std::string, double> last_passed;
  double max_rate_hz = 0.0;
  std::optional<double> cursor_t;
  std::size_t seen_at_cursor = 0;
  bool started = false;
  bool done = false;
  bool first_row = true;

  bool next(std::string& chunk) {
    chunk.clear();
    if (done) return false;
    if (!started) {
      started = true;
      if (csv) {
        chunk += "t_s,id,role,x_m,y_m,theta_rad,v_mps,omega_radps,wheel_right_radps,wheel_left_radps,"
                 "vfh_target_rad,vfh_steering_rad,repulsion_x,repulsion_y,repulsion_magnitude,"
                 "formation_error_m,slot_x_m,slot_y_m,nearest_obstacle_m,mode\n";
      } else {
        chunk += "{\"samples\":[";
      }
    }
    SampleQuery q = query;
    q.max_rate_hz = 0.0;
    if (cursor_t) q.from_s = *cursor_t;
    std::size_t skip = cursor_t ? seen_at_cursor : 0;
    std::size_t taken = 0;
    bool hit_limit = false;
    const bool ok = store->for_each_sample(q, [&](const SampleRow& r) {
      if (skip > 0 && cursor_t && r.t_s == *cursor_t) {
        --skip;
        return true;
      }
      if (cursor_t && r.t_s == *cursor_t) {
        ++seen_at_cursor;
      } else {
        cursor_t = r.t_s;
        seen_at_cursor = 1;
      }
      if (max_rate_hz > 0.0) {
        auto it = last_passed.find(r.vehicle_id);
        if (it != last_passed.end() && r.t_s - it->second < 1.0 / max_rate_hz - 1e-6) return ++taken < chunk_rows || !(hit_limit = true);
        last_passed[r.vehicle_id] = r.t_s;
      }
      append(chunk, r);
      return ++taken < chunk_rows || !(hit_limit = true);
    });
    if (!ok || !hit_limit) {
      done = true;
      if (!csv) chunk += ok ? "]}" : "],\"error\":\"database error while streaming\"}";
    }
    return !chunk.empty() || !done;
  }

  void append(std::string& out, const SampleRow& r) {
    const auto role_it = roles.find(r.vehicle_id);
    const std::string role = role_it == roles.end() ? "idle" : role_it->second;
    const bool follower = role == "follower";
    if (csv) {
      auto num = [&](double v) {
        put_num(out, v);
        out.push_back(',');
      };
      num(r.t_s);
      out += r.vehicle_id + "," + role + ",";
      for (double v : {r.x_m, r.y_m, r.theta_rad, r.v_mps, r.omega_radps, r.wheel_right_radps, r.wheel_left_radps,
                       r.vfh_target_rad})
        num(v);
      if (r.vfh_steering_rad) put_num(out, *r.vfh_steering_rad);
      out.push_back(',');
      for (double v : {r.repulsion_x, r.repulsion_y, r.repulsion_magnitude, r.formation_error_m}) num(v);
      if (follower) put_num(out, r.slot_x_m);
      out.push_back(',');
      if (follower) put_num(out, r.slot_y_m);
      out.push_back(',');
      num(r.nearest_obstacle_m);
      out += r.mode;
      out.push_back('\n');
    } else {
      json j = {{"t_s", r.t_s}, {"id", r.vehicle_id}, {"role", role}, {"x_m", r.x_m}, {"y_m", r.y_m},
                {"theta_rad", r.theta_rad}, {"v_mps", r.v_mps}, {"omega_radps", r.omega_radps},
                {"wheel_right_radps", r.wheel_right_radps}, {"wheel_left_radps", r.wheel_left_radps},
                {"vfh_target_rad", r.vfh_target_rad},
                {"vfh_steering_rad", r.vfh_steering_rad ? json(*r.vfh_steering_rad) : json()},
                {"repulsion_x", r.repulsion_x}, {"repulsion_y", r.repulsion_y},
                {"repulsion_magnitude", r.repulsion_magnitude}, {"formation_error_m", r.formation_error_m},
                {"slot_x_m", follower ? json(r.slot_x_m) : json()}, {"slot_y_m", follower ? json(r.slot_y_m) : json()},
                {"nearest_obstacle_m", r.nearest_obstacle_m}, {"mode", r.mode}};
      if (!first_row) out.push_back(',');
      first_row = false;
      out += j.dump();
    }
  }
};

}  // namespace

std::optional<std::string> ApiResponse::header(std::string_view name) const {
  for (const auto& [k, v] : headers) {
    if (k.size() != name.size()) continue;
    bool eq = true;
    for (std::size_t i = 0; i < k.size() && eq; ++i)
      eq = std::tolower(static_cast<unsigned char>(k[i])) == std::tolower(static_cast<unsigned char>(name[i]));
    if (eq) return v;
  }
  return std::nullopt;
}

ApiResponse problem_response(int status, const std::string& title, const std::string& detail, const json& errors) {
  json j = {{"type", "about:blank"}, {"title", title}, {"status", status}, {"detail", detail}};
  if (!errors.is_null()) j["errors"] = errors;
  ApiResponse r;
  r.status = status;
  r.headers.emplace_back("Content-Type", kProblem);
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

std::vector<std::pair<std::string, std::string>> api_routes() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& r : routes()) out.emplace_back(r.method, r.path);
  return out;
}

ApiResponse Api::resumption(const RunRecord& run) const {
  if (is_terminal(run.status))
    return problem_response(409, "Conflict", "run " + run.id + " already ended (" + to_string(run.status) + ")");
  const ResumeResult r = runs_.resume(run.id);
  switch (r.kind) {
    case ResumeResult::Kind::accepted: {
      json j = run_json(run);
      j["paused"] = true;  // until the run thread takes the request (at once: it is woken)
      return json_response(202, j);
    }
    case ResumeResult::Kind::still_lost:
    case ResumeResult::Kind::not_paused:
    case ResumeResult::Kind::not_active: break;
  }
  return problem_response(409, "Conflict", r.detail);
}

ApiResponse Api::udp_diagnostics() const {
  Fleet* f = runs_.fleet();
  json endpoints = json::array(), unregistered = json::array();
  std::uint64_t overflow = 0;
  if (f != nullptr) {
    for (const SourceCounters& c : f->counters())
      endpoints.push_back({{"source", to_string(c.source)}, {"endpoint", c.endpoint}, {"datagrams", c.datagrams},
                           {"malformed", c.malformed}, {"rate_limited", c.rate_limited},
                           {"last_error", c.last_error.empty() ? json() : json(c.last_error)},
                           {"last_seen_ms", c.last_seen_wall_ms}});
    for (const UnregisteredSender& u : f->unregistered()) {
      json k = {{"source", to_string(u.key.source)}};
      if (u.key.source == VehicleSource::mavlink) k["system_id"] = u.key.system_id;
      else k["body"] = u.key.body;
      unregistered.push_back({{"sender", k}, {"endpoint", u.endpoint}, {"datagrams", u.datagrams},
                              {"last_seen_ms", u.last_seen_wall_ms}});
    }
    overflow = f->listing_overflow();
  }
  return json_response(200, {{"fleet", f != nullptr},
                             {"endpoints", endpoints},
                             {"unregistered", unregistered},
                             {"listing_overflow", overflow},
                             {"max_listed", Fleet::kMaxListed}});
}

Api::Api(RunManager& runs, RunStore& store, ApiOptions options)
    : runs_(runs), store_(store), options_(std::move(options)) {}

std::uint64_t Api::run_cache_hits() const {
  std::lock_guard lock(run_cache_mutex_);
  return run_cache_hits_;
}

ApiResponse Api::handle(const ApiRequest& req) const {
  try {
    // Split target into path and query.
    const std::string_view target(req.target);
    const std::size_t qpos = target.find('?');
    const std::string_view raw_path = target.substr(0, qpos);
    const std::string_view raw_query = qpos == std::string_view::npos ? std::string_view() : target.substr(qpos + 1);
    if (raw_path.substr(0, kPrefix.size()) != kPrefix ||
        (raw_path.size() > kPrefix.size() && raw_path[kPrefix.size()] != '/'))
      return not_found("no such resource (the API is under /api/v1)");
    std::vector<std::string> segs;
    for (const std::string& s : split_path(raw_path.substr(std::min(raw_path.size(), kPrefix.size() + 1)))) {
      auto d = percent_decode(s, false);
      if (!d) return bad_request("malformed percent-encoding in the path");
      segs.push_back(std::move(*d));
    }
    std::map<std::string, std::string> query;
    for (std::size_t i = 0; i < raw_query.size();) {
      std::size_t j = raw_query.find('&', i);
      if (j == std::string_view::npos) j = raw_query.size();
      const std::string_view kv = raw_query.substr(i, j - i);
      i = j + 1;
      if (kv.empty()) continue;
      const std::size_t eq = kv.find('=');
      auto k = percent_decode(kv.substr(0, eq), true);
      auto v = percent_decode(eq == std::string_view::npos ? std::string_view() : kv.substr(eq + 1), true);
      if (!k || !v) return bad_request("malformed percent-encoding in the query");
      query[*k] = *v;
    }

    const Route* route = nullptr;
    std::vector<std::string> params;
    std::string allow;
    for (const Route& r : routes()) {
      std::vector<std::string> p;
      if (!match(r.path, segs, p)) continue;
      allow += (allow.empty() ? "" : ", ") + r.method;
      if (r.method == req.method) {
        route = &r;
        params = std::move(p);
      }
    }
    if (allow.empty()) return not_found("no such resource: " + std::string(raw_path));
    if (route == nullptr) {
      ApiResponse r = problem_response(405, "Method Not Allowed", req.method + " is not allowed here; allowed: " + allow);
      r.headers.emplace_back("Allow", allow);
      return r;
    }
    const bool mutating = req.method != "GET";
    if (req.body.size() > options_.body_limit)
      return problem_response(413, "Content Too Large",
                              "the body exceeds " + std::to_string(options_.body_limit) + " bytes");
    if (mutating) {
      auto it = req.headers.find("authorization");
      const std::string prefix = "Bearer ";
      const bool ok = it != req.headers.end() && it->second.size() > prefix.size() &&
                      it->second.compare(0, prefix.size(), prefix) == 0 && !options_.token.empty() &&
                      constant_time_equal(std::string_view(it->second).substr(prefix.size()), options_.token);
      if (!ok) {
        ApiResponse r = problem_response(401, "Unauthorized",
                                         it == req.headers.end() ? "this route needs Authorization: Bearer <token>"
                                                                 : "the bearer token is wrong");
        r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"agv-station\"");
        return r;
      }
    }
    const std::string& path = route->path;
    const std::string& m = req.method;
    auto q = [&](const char* k) -> std::optional<std::string> {
      auto it = query.find(k);
      if (it == query.end()) return std::nullopt;
      return it->second;
    };
    auto page_size = [&](int& out) -> bool {
      out = 50;
      if (auto v = q("page_size")) return parse_int(*v, out) && out >= 1 && out <= 500;
      return true;
    };

    if (path == "/health") {
      const auto snap = runs_.snapshot();
      const ConnectionSettings cs = store_.connection_settings();
      return json_response(200, {{"status", "ok"},
                                 {"version", AGV_VERSION},
                                 {"session_id", options_.session_id},
                                 {"active_run", opt_json(runs_.active_run())},
                                 {"active_runs", runs_.active_runs()},
                                 {"speed", runs_.speed()},
                                 {"sim_time_s", snap->sim_time_s},
                                 {"database", {{"schema_version", store_.schema_version()},
                                               {"journal_mode", cs.journal_mode},
                                               {"errors", store_.error_count()}}},
                                 {"samples_dropped", runs_.samples_dropped()}});
    }
    if (path == "/vehicles") {
      const auto snap = runs_.snapshot();
      // External vehicles' link state is read live from the Fleet, not from the last publish.
      Snapshot live = *snap;
      if (Fleet* f = runs_.fleet()) live.external = f->vehicles();
      return json_response(200, {{"vehicles", snapshot_vehicles_json(live)},
                                 {"runs", runs_json(*snap)},
                                 {"paused", snap->paused},
                                 {"run_id", snap->run_id.empty() ? json() : json(snap->run_id)},
                                 {"run_status", snap->run_status},
                                 {"scenario", snap->scenario},
                                 {"sim_time_s", snap->sim_time_s}});
    }
    if (path == "/scenarios") {
      json list = json::array();
      for (const auto& name : runs_.scenario_names()) {
        auto s = runs_.scenario(name);
        if (!s) continue;
        json ids = json::array();
        for (const auto& v : s->vehicles) ids.push_back(v.id);
        list.push_back({{"name", name}, {"description", s->description}, {"vehicles", ids},
                        {"default", name == runs_.default_scenario()}});
      }
      return json_response(200, {{"scenarios", list}});
    }
    if (path == "/scenarios/{name}") {
      if (m == "GET") {
        auto s = runs_.scenario(params[0]);
        if (!s) return not_found("no scenario named " + params[0]);
        return json_response(200, scenario_to_json(*s));
      }
      ApiResponse err;
      auto body = parse_body(req.body, err);
      if (!body) return err;
      const bool existed = runs_.scenario(params[0]).has_value();
      auto problems = runs_.put_scenario(params[0], *body);
      if (!problems.empty()) return unprocessable(problems);
      ApiResponse r = json_response(existed ? 200 : 201, scenario_to_json(*runs_.scenario(params[0])));
      r.headers.emplace_back("Location", std::string(kPrefix) + "/scenarios/" + params[0]);
      return r;
    }
    if (path == "/missions") {
      if (m == "GET") {
        json list = json::array();
        for (const auto& rec : store_.list_missions()) list.push_back(mission_json(rec));
        return json_response(200, {{"missions", list}});
      }
      ApiResponse err;
      auto body = parse_body(req.body, err);
      if (!body) return err;
      ScenarioLoad l = runs_.resolve_mission(*body, "");
      if (!l.scenario) return unprocessable(l.problems);
      const std::string name = body->value("name", std::string("mission"));
      auto rec = store_.create_mission(name, *body);
      if (!rec) return problem_response(500, "Internal Server Error", "could not store the mission");
      ApiResponse r = json_response(201, mission_json(*rec));
      r.headers.emplace_back("Location", std::string(kPrefix) + "/missions/" + rec->id);
      return r;
    }
    if (path == "/missions/{id}") {
      auto rec = store_.get_mission(params[0]);
      if (!rec) return not_found("no mission " + params[0]);
      if (m == "GET") return json_response(200, mission_json(*rec));
      if (m == "DELETE") {
        store_.delete_mission(params[0]);
        ApiResponse r;
        r.status = 204;
        return r;
      }
      ApiResponse err;
      auto body = parse_body(req.body, err);
      if (!body) return err;
      ScenarioLoad l = runs_.resolve_mission(*body, "");
      if (!l.scenario) return unprocessable(l.problems);
      const std::string name = body->value("name", rec->name);
      if (!store_.update_mission(params[0], name, *body))
        return problem_response(500, "Internal Server Error", "could not update the mission");
      return json_response(200, mission_json(*store_.get_mission(params[0])));
    }
    if (path == "/runs") {
      if (m == "GET") {
        int ps = 0;
        if (!page_size(ps)) return bad_request("page_size must be an integer in 1..500");
        std::optional<RunStatus> st;
        if (auto s = q("status")) {
          st = parse_run_status(*s);
          if (!st) return bad_request("status must be one of queued, running, succeeded, failed, canceled, aborted");
        }
        RunPage page = store_.list_runs(ps, q("page_token").value_or(""), st);
        if (!page.error.empty()) {
          if (page.error.find("page_token") != std::string::npos) return bad_request(page.error);
          return problem_response(500, "Internal Server Error", page.error);
        }
        json list = json::array();
        for (const auto& r : page.runs) list.push_back(run_json(r));
        return json_response(200, {{"runs", list},
                                   {"next_page_token", page.next_page_token.empty() ? json() : json(page.next_page_token)}});
      }
      ApiResponse err;
      auto body = parse_body(req.body, err);
      if (!body) return err;
      if (!body->is_object()) return unprocessable({{"", "must be an object with mission_id, mission or rerun_of"}});
      int given = 0;
      for (const char* k : {"mission_id", "mission", "rerun_of"}) given += body->contains(k) ? 1 : 0;
      std::vector<ScenarioProblem> shape;
      for (auto it = body->begin(); it != body->end(); ++it)
        if (it.key() != "mission_id" && it.key() != "mission" && it.key() != "rerun_of")
          shape.push_back({"/" + json_pointer_escape(it.key()), "unknown key"});
      if (given != 1) shape.push_back({"", "give exactly one of mission_id, mission, rerun_of"});
      if (!shape.empty()) return unprocessable(shape);
      std::optional<std::string> key;
      if (auto it = req.headers.find("idempotency-key"); it != req.headers.end()) {
        if (it->second.empty() || it->second.size() > 200) return bad_request("Idempotency-Key must be 1..200 characters");
        key = it->second;
      }
      DispatchResult d;
      json same_as;  // what the stored run's config must hold for a replay of this key (see below)
      if (body->contains("rerun_of")) {
        if (!(*body)["rerun_of"].is_string()) return unprocessable({{"/rerun_of", "must be a run id (string)"}});
        d = runs_.rerun((*body)["rerun_of"].get<std::string>(), key);
        if (d.kind == DispatchResult::Kind::not_found) return unprocessable({{"/rerun_of", d.detail}});
      } else if (body->contains("mission_id")) {
        if (!(*body)["mission_id"].is_string()) return unprocessable({{"/mission_id", "must be a mission id (string)"}});
        auto rec = store_.get_mission((*body)["mission_id"].get<std::string>());
        if (!rec) return unprocessable({{"/mission_id", "no mission " + (*body)["mission_id"].get<std::string>()}});
        same_as = {{"mission", rec->definition}};
        d = runs_.dispatch(rec->definition, "/mission_id", key);
      } else {
        same_as = {{"mission", (*body)["mission"]}};
        d = runs_.dispatch((*body)["mission"], "/mission", key);
      }
      if (body->contains("rerun_of")) same_as = {{"rerun_of", (*body)["rerun_of"]}};
      // The key is bound to the request (IETF httpapi-idempotency-key draft, §2.7): a key reused
      // with a different payload is 422, not a replay. The run's config holds what was sent
      // (`mission` as sent, or `rerun_of`), so the comparison needs no stored hash.
      if (d.kind == DispatchResult::Kind::existing && d.run) {
        const json& cfg = d.run->config;
        bool same = cfg.is_object();
        for (auto it = same_as.begin(); same && it != same_as.end(); ++it)
          same = cfg.contains(it.key()) && cfg[it.key()] == it.value();
        if (!same)
          return problem_response(422, "Idempotency-Key is already used",
                                  "the Idempotency-Key " + *key + " was used for run " + d.run->id +
                                      " with a different request body; use a new key for a different request");
      }
      switch (d.kind) {
        case DispatchResult::Kind::started:
        case DispatchResult::Kind::existing: {
          ApiResponse r = json_response(202, run_json(*d.run));
          r.headers.emplace_back("Location", std::string(kPrefix) + "/runs/" + d.run->id);
          if (d.kind == DispatchResult::Kind::existing) r.headers.emplace_back("Idempotent-Replayed", "true");
          return r;
        }
        case DispatchResult::Kind::invalid: return unprocessable(d.problems);
        case DispatchResult::Kind::not_found: return not_found(d.detail);
        case DispatchResult::Kind::conflict: return problem_response(409, "Conflict", d.detail);
        case DispatchResult::Kind::error: break;
      }
      return problem_response(503, "Service Unavailable", d.detail);
    }
    // A finished run is answered from its cached body, without the store (issue 3: p99 < 5 ms).
    if (path == "/runs/{id}" && m == "GET") {
      std::lock_guard lock(run_cache_mutex_);
      if (auto it = run_cache_.find(params[0]); it != run_cache_.end()) {
        ++run_cache_hits_;
        ApiResponse r;
        r.headers.emplace_back("Content-Type", kJson);
        r.body = *it->second;
        return r;
      }
    }
    // Everything below is about one run.
    std::optional<RunRecord> run;
    if (path.rfind("/runs/{id}", 0) == 0) {
      run = store_.get_run(params[0]);
      if (!run) return not_found("no run " + params[0]);
    }
    if (path == "/runs/{id}") {
      if (m == "GET") {
        json j = run_json(*run);
        j["paused"] = runs_.paused(run->id);  // false once terminal, so the cached body stays true
        ApiResponse r = json_response(200, j);
        if (is_terminal(run->status)) {
          std::lock_guard lock(run_cache_mutex_);
          if (run_cache_.size() >= kRunCacheMax) run_cache_.clear();
          run_cache_[run->id] = std::make_shared<const std::string>(r.body);
        }
        return r;
      }
      if (!is_terminal(run->status))
        return problem_response(409, "Conflict", "run " + run->id + " is " + to_string(run->status) + "; cancel it first");
      {
        std::lock_guard lock(run_cache_mutex_);
        run_cache_.erase(run->id);
      }
      store_.delete_run(run->id);
      ApiResponse r;
      r.status = 204;
      return r;
    }
    if (path == "/runs/{id}/cancellation") {
      if (is_terminal(run->status))
        return problem_response(409, "Conflict", "run " + run->id + " already ended (" + to_string(run->status) + ")");
      if (!runs_.cancel(run->id)) return problem_response(409, "Conflict", "run " + run->id + " is not active");
      return json_response(202, run_json(*run));
    }
    if (path == "/runs/{id}/resumption") return resumption(*run);
    if (path == "/runs/{id}/telemetry") {
      auto cur = std::make_shared<TelemetryCursor>();
      cur->store = &store_;
      cur->chunk_rows = std::max<std::size_t>(options_.telemetry_chunk_rows, 1);
      cur->query.run_id = run->id;
      if (auto v = q("vehicle_id"); v && !v->empty()) cur->query.vehicle_id = *v;
      double d = 0.0;
      if (auto v = q("from")) {
        if (!parse_double(*v, d)) return bad_request("from must be a number (seconds of simulation time)");
        cur->query.from_s = d;
      }
      if (auto v = q("to")) {
        if (!parse_double(*v, d)) return bad_request("to must be a number (seconds of simulation time)");
        cur->query.to_s = d;
      }
      if (auto v = q("max_rate_hz")) {
        if (!parse_double(*v, d) || d < 0.0) return bad_request("max_rate_hz must be a number >= 0");
        cur->max_rate_hz = d;
      }
      std::string format = q("format").value_or("");
      if (format.empty()) {
        auto a = req.headers.find("accept");
        format = a != req.headers.end() && a->second.find("text/csv") != std::string::npos ? "csv" : "json";
      }
      if (format != "json" && format != "csv") return bad_request("format must be json or csv");
      cur->csv = format == "csv";
      for (const auto& v : run->vehicles) cur->roles[v.vehicle_id] = v.role;
      ApiResponse r;
      r.headers.emplace_back("Content-Type", cur->csv ? "text/csv; charset=utf-8" : kJson);
      r.stream = [cur](std::string& chunk) { return cur->next(chunk); };
      return r;
    }
    if (path == "/runs/{id}/events") {
      int ps = 0;
      if (!page_size(ps)) return bad_request("page_size must be an integer in 1..500");
      EventPage page = store_.list_events(run->id, ps, q("page_token").value_or(""));
      if (!page.error.empty()) {
        if (page.error.find("page_token") != std::string::npos) return bad_request(page.error);
        return problem_response(500, "Internal Server Error", page.error);
      }
      json list = json::array();
      for (const auto& e : page.events)
        list.push_back({{"seq", e.seq}, {"t_s", e.t_s}, {"kind", e.kind},
                        {"vehicle_id", e.vehicle_id.empty() ? json() : json(e.vehicle_id)},
                        {"other", e.other.empty() ? json() : json(e.other)},
                        {"detail", e.detail.empty() ? json() : json(e.detail)}});
      return json_response(200, {{"events", list},
                                 {"next_page_token", page.next_page_token.empty() ? json() : json(page.next_page_token)}});
    }
    if (path == "/maps/occupancy") {
      std::shared_ptr<const GridSnapshot> g;
      if (auto rid = q("run_id"); rid && !rid->empty() && (g = runs_.live_grid(*rid))) {
        // An active run: its live grid.
      } else if (rid && !rid->empty()) {
        auto rec = store_.get_grid(*rid);
        if (!rec) return not_found("no stored grid for run " + *rid);
        auto s = std::make_shared<GridSnapshot>();
        s->run_id = rec->run_id;
        s->revision = static_cast<std::uint64_t>(rec->stored_at_ms);
        s->resolution_m = rec->resolution_m;
        s->origin_x_m = rec->origin_x_m;
        s->origin_y_m = rec->origin_y_m;
        s->width = rec->width;
        s->height = rec->height;
        s->cells = rec->cells;
        g = s;
      } else {
        g = runs_.snapshot()->grid;
      }
      if (!g) return not_found("no grid yet");
      const std::string etag = "\"" + (g->run_id.empty() ? std::string("idle") : g->run_id) + "-" +
                               std::to_string(g->revision) + "\"";
      if (auto inm = req.headers.find("if-none-match"); inm != req.headers.end() &&
                                                         (inm->second == etag || inm->second == "*")) {
        ApiResponse r;
        r.status = 304;
        r.headers.emplace_back("ETag", etag);
        return r;
      }
      ApiResponse r = json_response(200, grid_json(*g));
      r.headers.emplace_back("ETag", etag);
      r.headers.emplace_back("Cache-Control", "no-cache");
      return r;
    }
    if (path == "/diagnostics/udp") return udp_diagnostics();
    if (path == "/openapi.json") {
      ApiResponse r;
      r.headers.emplace_back("Content-Type", kJson);
      r.body = std::string(openapi_document());
      return r;
    }
    if (path == "/stream") {
      ApiResponse r = problem_response(426, "Upgrade Required", "this is the WebSocket endpoint; connect with Upgrade: websocket");
      r.headers.emplace_back("Upgrade", "websocket");
      return r;
    }
    return problem_response(500, "Internal Server Error", "route without a handler: " + path);
  } catch (const std::exception& e) {
    return problem_response(500, "Internal Server Error", e.what());
  }
}

}  // namespace agv
