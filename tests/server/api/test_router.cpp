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
  const api::Router router({{"GET", "/runs", api::Auth::none, answer_a},
                            {"POST", "/runs", api::Auth::bearer, answer_b},
                            {"GET", "/runs/{id}", api::Auth::none, answer_a},
                            {"DELETE", "/runs/{id}", api::Auth::bearer, answer_b}});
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

TEST(Router, BearerCheck) {
  ApiRequest r;
  EXPECT_EQ(api::refuse_unauthorized(r, "t0k").value().status, 401);
  r.headers["authorization"] = "Bearer t0k";
  EXPECT_FALSE(api::refuse_unauthorized(r, "t0k"));
  EXPECT_TRUE(api::refuse_unauthorized(r, ""));  // no token configured: nothing is authorized
  r.headers["authorization"] = "Bearer t0K";
  EXPECT_EQ(api::refuse_unauthorized(r, "t0k").value().header("WWW-Authenticate").value_or(""),
            "Bearer realm=\"agv-station\"");
}

// A route needs the token exactly when the OpenAPI document marks its operation `security:
// bearer` (every route that changes state).
TEST(Router, TheRoutesThatNeedTheTokenAreTheDocumentedOnes) {
  const nlohmann::json doc = nlohmann::json::parse(openapi_document());
  test::ApiEnv env(0.0);
  for (const auto& [method, path] : api_routes()) {
    std::string op = method;
    for (char& c : op) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const bool documented = doc["paths"][path][op].contains("security");
    std::string target = "/api/v1" + path;
    for (std::size_t open; (open = target.find('{')) != std::string::npos;)
      target.replace(open, target.find('}', open) - open + 1, "x");
    const int status = env.call(method, target, "{}", false).status;
    EXPECT_EQ(status == 401, documented) << method << " " << path << ": " << status;
  }
}

}  // namespace
}  // namespace agv
