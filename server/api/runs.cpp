// Runs: list (paginated, filtered by status), dispatch (a saved mission, an inline mission or a
// rerun of a stored run; idempotent under an Idempotency-Key), read (finished runs from a cache),
// delete (finished runs only), cancel and resume (refused while a vehicle is lost or a blocking
// alarm of the run is not acknowledged).
#include <array>
#include <string_view>

#include "server/api/handlers.hpp"
#include "server/api/views.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

using json = nlohmann::json;

std::shared_ptr<const std::string> FinishedRunCache::find(const std::string& run_id) {
  std::lock_guard lock(mutex_);
  auto it = bodies_.find(run_id);
  if (it == bodies_.end()) return nullptr;
  ++hits_;
  return it->second;
}

void FinishedRunCache::put(const std::string& run_id, const std::string& body) {
  std::lock_guard lock(mutex_);
  if (bodies_.size() >= kMaxEntries) bodies_.clear();
  bodies_[run_id] = std::make_shared<const std::string>(body);
}

void FinishedRunCache::erase(const std::string& run_id) {
  std::lock_guard lock(mutex_);
  bodies_.erase(run_id);
}

std::uint64_t FinishedRunCache::hits() const {
  std::lock_guard lock(mutex_);
  return hits_;
}

namespace {

// A POST /runs body names exactly one of these, the source of the run's mission.
constexpr std::array<std::string_view, 3> kRunSources = {"mission_id", "mission", "rerun_of"};

bool is_run_source(std::string_view key) {
  for (std::string_view k : kRunSources)
    if (k == key) return true;
  return false;
}

Problem invalid(std::vector<Issue> issues) {
  return Problem::of(Problem::Kind::invalid, "", std::move(issues));
}

// The shape of a POST /runs body: every key but the run sources is unknown, and exactly one
// source is given.
Status check_run_body(const json& body) {
  if (!body.is_object())
    return invalid({{"", "must be an object with mission_id, mission or rerun_of"}});
  int given = 0;
  std::vector<Issue> issues;
  for (auto it = body.begin(); it != body.end(); ++it) {
    if (is_run_source(it.key()))
      ++given;
    else
      issues.push_back({"/" + json_pointer_escape(it.key()), "unknown key"});
  }
  if (given != 1) issues.push_back({"", "give exactly one of mission_id, mission, rerun_of"});
  if (!issues.empty()) return invalid(std::move(issues));
  return Ok{};
}

// The Idempotency-Key header (nullopt when absent); bad_request when it is not 1..200
// characters.
Result<std::optional<std::string>> read_idempotency_key(const RequestContext& request) {
  std::optional<std::string> key = request.header("idempotency-key");
  if (key && (key->empty() || key->size() > 200))
    return Problem::of(Problem::Kind::bad_request, "Idempotency-Key must be 1..200 characters");
  return key;
}

// A run dispatched for a POST /runs body, and what the run's config holds when the body is the
// one that started it (a replay of its idempotency key).
struct Dispatched {
  Result<DispatchedRun> result = Problem{};
  json same_as;
};

Result<Dispatched> dispatch(const ApiServices& api, const json& body,
                            const std::optional<std::string>& key, const std::string& by) {
  Dispatched d;
  if (body.contains("rerun_of")) {
    const json& of = body.at("rerun_of");
    if (!of.is_string()) return invalid({{"/rerun_of", "must be a run id (string)"}});
    d.result = api.runs.rerun(of.get<std::string>(), key, by);
    if (!d.result && d.result.problem().kind == Problem::Kind::not_found)
      return invalid({{"/rerun_of", d.result.problem().detail}});
    d.same_as = {{"rerun_of", of}};
  } else if (body.contains("mission_id")) {
    const json& id = body.at("mission_id");
    if (!id.is_string()) return invalid({{"/mission_id", "must be a mission id (string)"}});
    auto rec = api.store.get_mission(id.get<std::string>());
    if (!rec) return invalid({{"/mission_id", "no mission " + id.get<std::string>()}});
    d.same_as = {{"mission", rec->definition}};
    d.result = api.runs.dispatch(rec->definition, "/mission_id", key, by);
  } else {
    d.same_as = {{"mission", body.at("mission")}};
    d.result = api.runs.dispatch(body.at("mission"), "/mission", key, by);
  }
  return d;
}

// An idempotency key is bound to its request: reused with a different payload it is 422, not a
// replay. The run's config holds what was sent (`mission` as sent, or `rerun_of`), so comparing
// needs no stored hash of the body.
bool is_same_request(const RunRecord& run, const json& same_as) {
  const json& cfg = run.config;
  bool same = cfg.is_object();
  for (auto it = same_as.begin(); same && it != same_as.end(); ++it)
    same = cfg.contains(it.key()) && cfg[it.key()] == it.value();
  return same;
}

ApiResponse dispatch_response(const DispatchedRun& d) {
  ApiResponse r = json_response(202, run_json(d.run));
  r.headers.emplace_back("Location", std::string(kApiPrefix) + "/runs/" + d.run.id);
  if (d.replayed) r.headers.emplace_back("Idempotent-Replayed", "true");
  return r;
}

ApiResponse no_run(const std::string& id) { return not_found("no run " + id); }

ApiResponse already_ended(const RunRecord& run) {
  return conflict("run " + run.id + " already ended (" + to_string(run.status) + ")");
}

}  // namespace

ApiResponse list_runs(const ApiServices& api, const RequestContext& request) {
  const std::optional<int> size = page_size(request);
  if (!size) return bad_request("page_size must be an integer in 1..500");
  std::optional<RunStatus> status;
  if (auto s = request.query_value("status")) {
    status = parse_run_status(*s);
    if (!status)
      return bad_request(
          "status must be one of queued, running, succeeded, failed, canceled, aborted");
  }
  Result<RunPage> page =
      api.store.list_runs(*size, request.query_value("page_token").value_or(""), status);
  if (!page) return respond(page.problem());
  json list = json::array();
  for (const auto& r : page->runs) list.push_back(run_json(r));
  return json_response(200,
                       {{"runs", list}, {"next_page_token", null_if_empty(page->next_page_token)}});
}

ApiResponse create_run(const ApiServices& api, const RequestContext& request) {
  Result<nlohmann::json> body = parse_body(request.body());
  if (!body) return respond(body.problem());
  if (Status shape = check_run_body(*body); !shape) return respond(shape.problem());
  Result<std::optional<std::string>> key = read_idempotency_key(request);
  if (!key) return respond(key.problem());
  Result<Dispatched> d = dispatch(api, *body, *key, request.principal.name);
  if (!d) return respond(d.problem());
  if (!d->result) return respond(d->result.problem());
  const DispatchedRun& run = *d->result;
  if (run.replayed && !is_same_request(run.run, d->same_as))
    return problem_response(
        422, "Idempotency-Key is already used",
        "the Idempotency-Key " + key->value_or("") + " was used for run " + run.run.id +
            " with a different request body; use a new key for a different request");
  return dispatch_response(run);
}

ApiResponse get_run(const ApiServices& api, const RequestContext& request) {
  const std::string& id = request.param(0);
  // A finished run is answered from its cached body, without a query of the store.
  if (auto cached = api.finished_runs.find(id)) {
    ApiResponse r;
    r.headers.emplace_back("Content-Type", kJsonType);
    r.body = *cached;
    return r;
  }
  auto run = api.store.get_run(id);
  if (!run) return no_run(id);
  json j = run_json(*run);
  j["paused"] = api.runs.paused(run->id);  // false once terminal, so the cached body stays true
  ApiResponse r = json_response(200, j);
  if (is_terminal(run->status)) api.finished_runs.put(run->id, r.body);
  return r;
}

ApiResponse delete_run(const ApiServices& api, const RequestContext& request) {
  auto run = api.store.get_run(request.param(0));
  if (!run) return no_run(request.param(0));
  if (!is_terminal(run->status))
    return conflict("run " + run->id + " is " + to_string(run->status) + "; cancel it first");
  api.finished_runs.erase(run->id);
  api.store.delete_run(run->id);
  return empty_response(204);
}

ApiResponse cancel_run(const ApiServices& api, const RequestContext& request) {
  auto run = api.store.get_run(request.param(0));
  if (!run) return no_run(request.param(0));
  if (is_terminal(run->status)) return already_ended(*run);
  if (!api.runs.cancel(run->id, request.principal.name))
    return conflict("run " + run->id + " is not active");
  return json_response(202, run_json(*run));
}

ApiResponse resume_run(const ApiServices& api, const RequestContext& request) {
  auto run = api.store.get_run(request.param(0));
  if (!run) return no_run(request.param(0));
  if (is_terminal(run->status)) return already_ended(*run);
  if (Status resumed = api.runs.resume(run->id, request.principal.name); !resumed)
    return respond(resumed.problem());
  json j = run_json(*run);
  j["paused"] = true;  // until the run thread takes the request (at once: it is woken)
  return json_response(202, j);
}

}  // namespace agv::api
