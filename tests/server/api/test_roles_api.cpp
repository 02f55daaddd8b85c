// Roles and named tokens through the real route table: every route against every kind of caller
// (anonymous, viewer, operator, admin, a revoked token, the station's own token), 401 and 403 as
// problem+json naming the role, GET /whoami, and the token's name recorded with the operator
// actions (dispatch, cancel, stop-all, resume, acknowledge).
#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "server/store/token_store.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;

/// The tokens of one kind of caller each, made in the environment's database.
struct Callers {
  std::string viewer, operator_, admin, revoked;
  explicit Callers(const ApiEnv& env) {
    auto tokens = TokenStore::open(*env.store);
    EXPECT_TRUE(tokens) << tokens.problem().detail;
    auto make = [&](const std::string& name, Role role) {
      Result<IssuedToken> t = (*tokens)->add(name, role);
      EXPECT_TRUE(t) << t.problem().detail;
      return t ? t->token : std::string();
    };
    viewer = make("vera", Role::viewer);
    operator_ = make("otto", Role::operator_);
    admin = make("ada", Role::admin);
    revoked = make("rex", Role::admin);
    EXPECT_TRUE((*tokens)->revoke("rex"));
  }
};

ApiResponse call_as(const ApiEnv& env, const std::string& token, const std::string& method,
                    const std::string& target, const std::string& body = "{}") {
  std::map<std::string, std::string> headers;
  if (!token.empty()) headers["authorization"] = "Bearer " + token;
  return env.call(method, target, body, false, headers);
}

std::string placeholder_target(const std::string& path) {
  std::string target = "/api/v1" + path;
  for (std::size_t open; (open = target.find('{')) != std::string::npos;)
    target.replace(open, target.find('}', open) - open + 1, "x");
  return target;
}

// The walk of the table: a caller whose role is enough is never refused for its token (neither
// 401 nor 403; the handler answers whatever the placeholder request deserves), a valid token of a
// lower role is 403 naming the role needed, no token or a revoked one is 401.
TEST(RolesApi, EveryRouteAgainstEveryCaller) {
  ApiEnv env(0.0);
  const Callers c(env);
  struct Caller {
    const char* who;
    std::string token;
    std::optional<Role> role;  ///< nullopt: not authenticated
  };
  const std::vector<Caller> callers = {{"anonymous", "", std::nullopt},
                                       {"viewer", c.viewer, Role::viewer},
                                       {"operator", c.operator_, Role::operator_},
                                       {"admin", c.admin, Role::admin},
                                       {"revoked", c.revoked, std::nullopt},
                                       {"station token", test::kToken, Role::admin}};
  int checked = 0;
  for (const ApiRouteRole& route : api_route_roles()) {
    if (route.path == "/stop") continue;  // below: it would pause runs the walk does not make
    // A viewer route, but one that checks the token it is sent (401 when wrong): WhoamiNames...
    if (route.path == "/whoami") continue;
    for (const Caller& caller : callers) {
      const ApiResponse r =
          call_as(env, caller.token, route.method, placeholder_target(route.path));
      const std::string what = route.method + " " + route.path + " as " + caller.who + ": " +
                               std::to_string(r.status) + " " + r.body;
      ++checked;
      if (route.role == Role::viewer || (caller.role && allows(*caller.role, route.role))) {
        EXPECT_NE(r.status, 401) << what;
        EXPECT_NE(r.status, 403) << what;
        continue;
      }
      const json j = json::parse(r.body, nullptr, false);
      EXPECT_EQ(r.header("Content-Type").value_or(""), "application/problem+json") << what;
      EXPECT_EQ(j.value("required_role", ""), to_string(route.role)) << what;
      if (caller.role) {
        EXPECT_EQ(r.status, 403) << what;
        EXPECT_EQ(j.value("role", ""), to_string(*caller.role)) << what;
      } else {
        EXPECT_EQ(r.status, 401) << what;
        EXPECT_TRUE(r.header("WWW-Authenticate")) << what;
      }
    }
  }
  EXPECT_EQ(checked, static_cast<int>(api_route_roles().size() - 2) * 6);
  // POST /stop with nothing active: refused below operator, done (202, no runs) from operator up.
  for (const Caller& caller : callers) {
    const int status = call_as(env, caller.token, "POST", "/api/v1/stop", "").status;
    EXPECT_EQ(status, !caller.role ? 401 : caller.role == Role::viewer ? 403 : 202) << caller.who;
  }
}

TEST(RolesApi, WhoamiNamesTheTokensHolderAndRole) {
  ApiEnv env(0.0);
  const Callers c(env);
  auto whoami = [&](const std::string& token) {
    return call_as(env, token, "GET", "/api/v1/whoami", "");
  };
  EXPECT_EQ(test::body_json(whoami("")),
            (json{{"name", nullptr}, {"role", "viewer"}, {"authenticated", false}}));
  EXPECT_EQ(test::body_json(whoami(c.operator_)),
            (json{{"name", "otto"}, {"role", "operator"}, {"authenticated", true}}));
  EXPECT_EQ(test::body_json(whoami(test::kToken)),
            (json{{"name", "operator"}, {"role", "admin"}, {"authenticated", true}}))
      << "the station's own token is an admin token named --token-name";
  EXPECT_EQ(whoami(c.revoked).status, 401);
  EXPECT_EQ(whoami("not-a-token").status, 401);
}

TEST(RolesApi, ARevokedTokenIsRefusedFromTheNextRequest) {
  ApiEnv env(0.0);
  const Callers c(env);
  auto tokens = TokenStore::open(*env.store);
  ASSERT_TRUE(tokens);
  EXPECT_EQ(call_as(env, c.operator_, "POST", "/api/v1/stop", "").status, 202);
  ASSERT_TRUE((*tokens)->revoke("otto"));
  EXPECT_EQ(call_as(env, c.operator_, "POST", "/api/v1/stop", "").status, 401);
  EXPECT_EQ(test::body_json(call_as(env, c.operator_, "GET", "/api/v1/health", ""))["status"], "ok")
      << "reading needs no token, and a revoked one is simply ignored there";
}

std::vector<json> events_of(const ApiEnv& env, const std::string& run) {
  const json e = test::body_json(env.call("GET", "/api/v1/runs/" + run + "/events?page_size=500"));
  return {e["events"].begin(), e["events"].end()};
}

// The name of the token behind each operator action is the `other` of its operator_action event
// (dispatch, stop-all, resume, cancel) and the acknowledger of an alarm.
TEST(RolesApi, OperatorActionsRecordTheTokensName) {
  ApiEnv env(1.0);  // real time: the run is still active for the stop, the resume and the cancel
  const Callers c(env);
  json body = {{"mission", test::smallest_mission()}};
  const ApiResponse d = call_as(env, c.operator_, "POST", "/api/v1/runs", body.dump());
  ASSERT_EQ(d.status, 202) << d.body;
  const std::string run = test::body_json(d)["id"].get<std::string>();
  const ApiResponse s = call_as(env, c.admin, "POST", "/api/v1/stop", "");
  ASSERT_EQ(s.status, 202) << s.body;
  const std::string alarm = "/api/v1/alarms/" + test::body_json(s)["alarm_ids"][0].dump();
  const ApiResponse ack = call_as(env, c.operator_, "POST", alarm + "/acknowledgement", "");
  ASSERT_EQ(ack.status, 200) << ack.body;
  EXPECT_EQ(test::body_json(ack)["acknowledged_by"], "otto");
  EXPECT_EQ(call_as(env, c.viewer, "POST", "/api/v1/runs/" + run + "/resumption").status, 403);
  ASSERT_EQ(call_as(env, test::kToken, "POST", "/api/v1/runs/" + run + "/resumption").status, 202);
  // The run thread records the resume when it takes it; cancel once it has.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  auto has = [&](const std::string& detail) {
    const auto ev = events_of(env, run);
    return std::any_of(ev.begin(), ev.end(), [&](const json& e) { return e["detail"] == detail; });
  };
  while (!has("resume") && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(call_as(env, c.operator_, "POST", "/api/v1/runs/" + run + "/cancellation").status, 202);
  env.wait_final(run);
  std::map<std::string, std::string> by;  // detail (stop-all's: its prefix) -> other
  for (const json& e : events_of(env, run))
    if (e["kind"] == "operator_action")
      by[e["detail"].get<std::string>().substr(0, 8)] =
          e["other"].is_null() ? std::string() : e["other"].get<std::string>();
  EXPECT_EQ(by["dispatch"], "otto");
  EXPECT_EQ(by["stop-all"], "ada");
  EXPECT_EQ(by["resume"], "operator") << "the station's token acts as --token-name";
  EXPECT_EQ(by["cancel"], "otto");
}

}  // namespace
}  // namespace agv
