// The router on its own: matching a decoded path against a table (params, Allow in table order),
// decoding targets, the bearer check; and, through the real table, that the routes which need the
// token are the ones the OpenAPI document says.
#include <gtest/gtest.h>

#include "server/api/router.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

ApiResponse answer_a(const api::ApiServices&, const api::RequestContext&) {
  return api::empty_response(200);
}
ApiResponse answer_b(const api::ApiServices&, const api::RequestContext&) {
  return api::empty_response(201);
}

TEST(Router, MatchesTemplatesAndListsAllowedMethodsInTableOrder) {
  const api::Router router({{"GET", "/runs", Role::viewer, answer_a},
                            {"POST", "/runs", Role::operator_, answer_b},
                            {"GET", "/runs/{id}", Role::viewer, answer_a},
                            {"DELETE", "/runs/{id}", Role::admin, answer_b}});
  api::RouteMatch m = router.match("DELETE", {"runs", "r 1"});
  ASSERT_NE(m.route, nullptr);
  EXPECT_EQ(m.route->handler, &answer_b);
  EXPECT_EQ(m.params, std::vector<std::string>{"r 1"});
  EXPECT_EQ(m.allow, "GET, DELETE");
  m = router.match("PATCH", {"runs"});
  EXPECT_EQ(m.route, nullptr);
  EXPECT_EQ(m.allow, "GET, POST");
  EXPECT_TRUE(router.match("GET", {"runs", ""}).allow.empty());  // a parameter is never empty
  EXPECT_TRUE(router.match("GET", {"runs", "a", "b"}).allow.empty());
}

TEST(Router, DecodesTargetsUnderThePrefixOnly) {
  auto t = api::decode_target("/api/v1/scenarios/a%20b?x=1&&y=a+b&x=2&flag");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->path, "/api/v1/scenarios/a%20b");
  EXPECT_EQ(t->segments, (std::vector<std::string>{"scenarios", "a b"}));
  EXPECT_EQ(t->query, (std::map<std::string, std::string>{{"x", "2"}, {"y", "a b"}, {"flag", ""}}));
  auto status = [](std::string_view target) {
    auto d = api::decode_target(target);
    return d ? 200 : api::respond(d.problem()).status;
  };
  EXPECT_EQ(status("/api/v1x/health"), 404);
  EXPECT_EQ(status("/api/v1/ru%zzns"), 400);
  EXPECT_EQ(status("/api/v1/runs?a=%00"), 400);
}

TEST(Router, RespondsToEachProblemKindWithItsStatusAndTitle) {
  const auto title = [](const ApiResponse& r) { return nlohmann::json::parse(r.body)["title"]; };
  const ApiResponse gone = api::respond(Problem::of(Problem::Kind::not_found, "no run r-9"));
  EXPECT_EQ(gone.status, 404);
  EXPECT_EQ(title(gone), "Not Found");
  EXPECT_EQ(nlohmann::json::parse(gone.body)["detail"], "no run r-9");
  EXPECT_EQ(api::respond(Problem::of(Problem::Kind::conflict, "x")).status, 409);
  EXPECT_EQ(title(api::respond(Problem::of(Problem::Kind::unavailable, "x"))),
            "Service Unavailable");
  EXPECT_EQ(api::respond(Problem::of(Problem::Kind::internal, "x")).status, 500);
  // An invalid problem lists its issues; its own detail gives way to the count.
  const ApiResponse bad = api::respond(
      Problem::of(Problem::Kind::invalid, "ignored", {{"/a", "must be > 0"}, {"", "missing b"}}));
  const auto j = nlohmann::json::parse(bad.body);
  EXPECT_EQ(bad.status, 422);
  EXPECT_EQ(j["title"], "Validation failed");
  EXPECT_EQ(j["detail"], "2 problem(s) in the request body; see errors");
  EXPECT_EQ(j["errors"][0], (nlohmann::json{{"pointer", "/a"}, {"detail", "must be > 0"}}));
}

TEST(Router, BearerTokenAndItsRefusals) {
  ApiRequest r;
  EXPECT_FALSE(api::bearer_token(r));
  r.headers["authorization"] = "Bearer t0k";
  EXPECT_EQ(api::bearer_token(r).value(), "t0k");
  r.headers["authorization"] = "Basic dTpw";
  EXPECT_EQ(api::bearer_token(r).value(), "");  // present, not a bearer token
  const ApiResponse missing = api::unauthorized(true, Role::operator_);
  EXPECT_EQ(missing.status, 401);
  EXPECT_EQ(missing.header("WWW-Authenticate").value_or(""), "Bearer realm=\"agv-station\"");
  EXPECT_EQ(nlohmann::json::parse(missing.body)["required_role"], "operator");
  const ApiResponse low = api::forbidden({"ann", Role::viewer}, Role::admin, "PUT /maps/{name}");
  const auto j = nlohmann::json::parse(low.body);
  EXPECT_EQ(low.status, 403);
  EXPECT_EQ(low.header("Content-Type").value_or(""), "application/problem+json");
  EXPECT_EQ(j["required_role"], "admin");
  EXPECT_EQ(j["role"], "viewer");
  EXPECT_NE(j["detail"].get<std::string>().find("PUT /maps/{name} needs the role admin"),
            std::string::npos);
}

TEST(Roles, OrderAndNames) {
  EXPECT_TRUE(allows(Role::admin, Role::operator_));
  EXPECT_TRUE(allows(Role::operator_, Role::operator_));
  EXPECT_FALSE(allows(Role::operator_, Role::admin));
  EXPECT_FALSE(allows(Role::viewer, Role::operator_));
  for (Role r : {Role::viewer, Role::operator_, Role::admin})
    EXPECT_EQ(parse_role(to_string(r)), r);
  EXPECT_FALSE(parse_role("Admin"));
  EXPECT_FALSE(parse_role(""));
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Every route's role is the one its OpenAPI operation states (`x-required-role`), and exactly the
// routes above viewer carry `security: bearer`.
TEST(Router, EveryRouteStatesItsRoleInTheDocument) {
  const nlohmann::json doc = nlohmann::json::parse(openapi_document());
  for (const ApiRouteRole& r : api_route_roles()) {
    const nlohmann::json& op = doc.at("paths").at(r.path).at(lower(r.method));
    EXPECT_EQ(op.value("x-required-role", ""), to_string(r.role)) << r.method << " " << r.path;
    EXPECT_EQ(op.contains("security"), r.role != Role::viewer) << r.method << " " << r.path;
  }
}

}  // namespace
}  // namespace agv
