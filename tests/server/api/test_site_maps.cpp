// The site map routes: PUT /maps/{name} round trip, every bad upload refused with the field
// named and nothing stored, the list (stored and file maps), metadata, the PGM, and a scenario
// naming a stored map.
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "server/core/base64.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using test::ApiEnv;

/// A 4 × 2 PGM at 0.5 m: the top row free, the bottom row occupied but for its last pixel.
std::string tiny_pgm() {
  std::string s = "P5\n4 2\n255\n";
  s += std::string("\xfe\xfe\xfe\xfe", 4);
  s += std::string("\x00\x00\x00\xfe", 4);
  return s;
}

const char* const kYaml =
    "image: tiny.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n";

std::string upload(const std::string& yaml, const std::string& image) {
  return json{{"yaml", yaml}, {"image_base64", base64_encode(image)}}.dump();
}

std::string first_pointer(const std::string& body) {
  const json j = json::parse(body);
  return j.contains("errors") && !j["errors"].empty() ? j["errors"][0]["pointer"].get<std::string>()
                                                      : std::string("(none)");
}

TEST(SiteMapRoutes, UploadRoundTrip) {
  ApiEnv env(0.0);
  auto r = env.call("PUT", "/api/v1/maps/tiny", upload(kYaml, tiny_pgm()), true);
  ASSERT_EQ(r.status, 201) << r.body;
  json j = json::parse(r.body);
  EXPECT_EQ(j["width"], 4);
  EXPECT_EQ(j["height"], 2);
  EXPECT_EQ(j["resolution_m"], 0.5);
  EXPECT_EQ(j["origin"], json::array({1.0, 2.0}));
  EXPECT_EQ(j["source"], "stored");
  r = env.call("PUT", "/api/v1/maps/tiny", upload(kYaml, tiny_pgm()), true);
  EXPECT_EQ(r.status, 200) << r.body;  // replaced

  r = env.call("GET", "/api/v1/maps/tiny", "", false);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(json::parse(r.body)["size_m"], json::array({2.0, 1.0}));
  r = env.call("GET", "/api/v1/maps/tiny/image.pgm", "", false);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "P5\n4 2\n255\n" + std::string("\xfe\xfe\xfe\xfe", 4) +
                        std::string("\x00\x00\x00\xfe", 4));

  r = env.call("GET", "/api/v1/maps", "", false);
  ASSERT_EQ(r.status, 200);
  bool tiny = false, warehouse = false;
  const json list = json::parse(r.body);
  for (const json& m : list["maps"]) {
    tiny = tiny || (m["name"] == "tiny" && m["source"] == "stored");
    warehouse = warehouse || (m["name"] == "warehouse" && m["source"] == "file");
  }
  EXPECT_TRUE(tiny) << r.body;
  EXPECT_TRUE(warehouse) << r.body;
  // The occupancy grid's route is still the grid.
  EXPECT_EQ(env.call("GET", "/api/v1/maps/occupancy", "", false).status, 200);
}

TEST(SiteMapRoutes, BadUploadsNameTheFieldAndStoreNothing) {
  ApiEnv env(0.0);
  struct Case {
    std::string body;
    std::string pointer;
  };
  const std::string no_resolution = "image: t.pgm\norigin: [0, 0, 0]\n";
  std::string bad_thresh = kYaml;
  bad_thresh.replace(bad_thresh.find("0.65"), 4, "1.5");
  const Case cases[] = {
      {upload(kYaml, "not an image at all"), "/image_base64"},
      {upload(no_resolution, tiny_pgm()), "/yaml/resolution"},
      {upload(bad_thresh, tiny_pgm()), "/yaml/occupied_thresh"},
      {json{{"yaml", kYaml}, {"image_base64", "***"}}.dump(), "/image_base64"},
      {json{{"yaml", kYaml}}.dump(), "/image_base64"},
      {json{{"image_base64", base64_encode(tiny_pgm())}}.dump(), "/yaml"},
  };
  for (const Case& c : cases) {
    const auto r = env.call("PUT", "/api/v1/maps/bad", c.body, true);
    EXPECT_EQ(r.status, 422) << c.body << "\n" << r.body;
    EXPECT_EQ(first_pointer(r.body), c.pointer) << r.body;
  }
  EXPECT_EQ(env.call("PUT", "/api/v1/maps/bad", "{not json", true).status, 400);
  EXPECT_EQ(env.call("PUT", "/api/v1/maps/bad", upload(kYaml, tiny_pgm()), false).status, 401);
  EXPECT_EQ(env.call("PUT", "/api/v1/maps/a.b", upload(kYaml, tiny_pgm()), true).status, 422);
  EXPECT_EQ(env.call("PUT", "/api/v1/maps/occupancy", upload(kYaml, tiny_pgm()), true).status, 422);
  EXPECT_EQ(env.call("GET", "/api/v1/maps/bad", "", false).status, 404);
}

/// A multipart/form-data body with one part per (name, bytes), as `curl -F` sends it.
std::string form(const std::vector<std::pair<std::string, std::string>>& parts) {
  std::string body;
  for (const auto& [name, bytes] : parts)
    body += "--b0undary\r\nContent-Disposition: form-data; name=\"" + name + "\"; filename=\"" +
            name + ".bin\"\r\nContent-Type: application/octet-stream\r\n\r\n" + bytes + "\r\n";
  return body + "--b0undary--\r\n";
}

const std::map<std::string, std::string> kFormHeaders = {
    {"content-type", "multipart/form-data; boundary=b0undary"}};

TEST(SiteMapRoutes, MultipartUploadStoresTheSameMap) {
  ApiEnv env(0.0);
  auto r = env.call("PUT", "/api/v1/maps/tiny", form({{"yaml", kYaml}, {"image", tiny_pgm()}}),
                    true, kFormHeaders);
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(json::parse(r.body)["width"], 4);
  r = env.call("GET", "/api/v1/maps/tiny/image.pgm", "", false);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, tiny_pgm());  // the reader's colours are the PGM's own
}

TEST(SiteMapRoutes, BadMultipartUploadsNameThePartAndStoreNothing) {
  ApiEnv env(0.0);
  struct Case {
    std::string body;
    std::string pointer;
  };
  const Case cases[] = {
      {form({{"yaml", kYaml}, {"image", "not an image"}}), "/image"},
      {form({{"yaml", "image: t.pgm\norigin: [0, 0, 0]\n"}, {"image", tiny_pgm()}}),
       "/yaml/resolution"},
      {form({{"yaml", kYaml}}), "/image"},
      {form({{"image", tiny_pgm()}}), "/yaml"},
      {form({{"yaml", kYaml}, {"image", tiny_pgm()}, {"extra", "x"}}), "/extra"},
  };
  for (const Case& c : cases) {
    const auto r = env.call("PUT", "/api/v1/maps/bad", c.body, true, kFormHeaders);
    EXPECT_EQ(r.status, 422) << c.body << "\n" << r.body;
    EXPECT_EQ(first_pointer(r.body), c.pointer) << r.body;
  }
  // Not multipart at all, or no boundary: 400 naming the byte or the header.
  auto r = env.call("PUT", "/api/v1/maps/bad", "garbage", true, kFormHeaders);
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(json::parse(r.body)["position"], 1) << r.body;
  r = env.call("PUT", "/api/v1/maps/bad", form({{"yaml", kYaml}}), true,
               {{"content-type", "multipart/form-data"}});
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(env.call("GET", "/api/v1/maps/bad", "", false).status, 404);
}

// An upload route takes ApiOptions::upload_body_limit; every other route the body limit.
TEST(SiteMapRoutes, UploadsTakeTheLargerBodyLimit) {
  ApiEnv env(0.0);
  const ApiOptions& o = env.api->options();
  ASSERT_GT(o.upload_body_limit, o.body_limit);
  EXPECT_EQ(env.api->body_limit("PUT", "/api/v1/maps/site"), o.upload_body_limit);
  EXPECT_EQ(env.api->body_limit("PUT", "/api/v1/scenarios/site"), o.body_limit);
  EXPECT_EQ(env.api->body_limit("GET", "/index.html"), o.body_limit);
  EXPECT_EQ(env.api->body_limit("PUT", "/api/v1/maps/%zz"), o.body_limit);
  EXPECT_EQ(env.api->largest_body_limit(), o.upload_body_limit);
  // Over the normal limit: a scenario is refused, a map is read (and refused only as no map).
  const std::string big(o.body_limit + 1, 'x');
  EXPECT_EQ(env.call("PUT", "/api/v1/scenarios/big", big).status, 413);
  EXPECT_EQ(env.call("PUT", "/api/v1/maps/big", big).status, 400);
  EXPECT_EQ(env.call("PUT", "/api/v1/maps/big", std::string(o.upload_body_limit + 1, 'x')).status,
            413);
}

TEST(SiteMapRoutes, AScenarioNamesAStoredMap) {
  ApiEnv env(0.0);
  // 5 m × 3 m at 0.5 m (x 1..6, y 2..5), its bottom row (y 2..2.5) occupied but for its last
  // pixel: room for the leader's route, which keeps 0.45 m from obstacles and the map's edge.
  std::string room = "P5\n10 6\n255\n" + std::string(50, '\xfe');
  room += std::string(9, '\x00') + std::string(1, '\xfe');
  const std::string yaml = std::string(kYaml).replace(7, 8, "room.pgm");
  ASSERT_EQ(env.call("PUT", "/api/v1/maps/tiny2", upload(yaml, room), true).status, 201);
  json s = {{"name", "on_tiny"},
            {"world", {{"map", "tiny2"}}},
            {"vehicles", json::array({{{"id", "a"}, {"pose", {2.0, 3.5, 0.0}}}})},
            {"mission", {{"leader", "a"}, {"waypoints", json::array({{4.0, 3.5}})}}}};
  auto r = env.call("PUT", "/api/v1/scenarios/on_tiny", s.dump(), true);
  EXPECT_EQ(r.status, 201) << r.body;
  s["vehicles"][0]["pose"] = {1.5, 2.3, 0.0};  // in the occupied row
  r = env.call("PUT", "/api/v1/scenarios/on_tiny", s.dump(), true);
  EXPECT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(first_pointer(r.body), "/vehicles/0/pose") << r.body;
}

}  // namespace
}  // namespace agv
