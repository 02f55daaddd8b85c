// The HTTP request limits over a real socket on 127.0.0.1 (docs/server.md, "HTTP"): a header over
// its byte or field limit is answered 431, a request line over its limit 414, both as
// problem+json, and the server goes on answering other connections; a site map upload takes the
// larger upload limit.
// GCC 12 with -fsanitize=address,undefined -O2 reports -Wmaybe-uninitialized inside Beast's
// response parser (boost::optional<std::uint64_t> content length, inlined here): a known false
// positive; silenced for this file only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <string>

#include "server/cli/serve_command.hpp"
#include "server/http/beast.hpp"
#include "tests/server/http/station_env.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;

using test::StationEnv;

/// Writes `raw` on a new connection and reads one response (bounded by a 10 s timeout).
http::response<http::string_body> exchange(unsigned short port, const std::string& raw) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(10s);
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  net::write(stream, net::buffer(raw));
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  return res;
}

std::string request_with(const std::string& target, const std::string& fields) {
  return "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + fields + "\r\n";
}

void expect_problem(const http::response<http::string_body>& res, int status) {
  EXPECT_EQ(res.result_int(), static_cast<unsigned>(status)) << res.body().substr(0, 200);
  EXPECT_EQ(res[http::field::content_type], "application/problem+json");
  const json p = json::parse(res.body(), nullptr, false);
  ASSERT_TRUE(p.is_object()) << res.body();
  EXPECT_EQ(p["status"], status);
  EXPECT_FALSE(p["detail"].get<std::string>().empty());
}

TEST(HttpLimits, AHundredKilobyteHeaderIs431) {
  StationEnv env(0.0);
  ASSERT_TRUE(env.station);
  const auto res =
      exchange(env.station->port(),
               request_with("/api/v1/health", "X-Big: " + std::string(100'000, 'a') + "\r\n"));
  expect_problem(res, 431);
  EXPECT_NE(res.body().find("16384 bytes"), std::string::npos) << res.body();
  EXPECT_EQ(exchange(env.station->port(), request_with("/api/v1/health", "")).result_int(), 200u)
      << "and the server still answers";
}

TEST(HttpLimits, TenThousandHeadersOrAHundredAndOneSmallOnesAre431) {
  StationEnv env(0.0);
  ASSERT_TRUE(env.station);
  std::string many, some;
  for (int i = 0; i < 10'000; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  for (int i = 0; i < 101; ++i) some += "X-H" + std::to_string(i) + ": v\r\n";
  expect_problem(exchange(env.station->port(), request_with("/api/v1/health", many)), 431);
  // 101 fields (with Host: 102) fit in the byte limit but not under the field count.
  const auto res = exchange(env.station->port(), request_with("/api/v1/health", some));
  expect_problem(res, 431);
  EXPECT_NE(res.body().find("100 fields"), std::string::npos) << res.body();
  // 98 fields and Host: within both limits.
  some.clear();
  for (int i = 0; i < 98; ++i) some += "X-H" + std::to_string(i) + ": v\r\n";
  EXPECT_EQ(exchange(env.station->port(), request_with("/api/v1/health", some)).result_int(), 200u);
}

TEST(HttpLimits, ARequestLineOverItsLimitIs414) {
  StationEnv env(0.0);
  ASSERT_TRUE(env.station);
  // Longer than the whole header limit (Beast stops reading) and between the two limits.
  for (const std::size_t n : {std::size_t{40'000}, std::size_t{10'000}}) {
    const auto res =
        exchange(env.station->port(), request_with("/api/v1/runs?x=" + std::string(n, 'a'), ""));
    expect_problem(res, 414);
    EXPECT_NE(res.body().find("8192 bytes"), std::string::npos) << res.body();
  }
  const auto ok =
      exchange(env.station->port(), request_with("/api/v1/runs?x=" + std::string(4'000, 'a'), ""));
  EXPECT_EQ(ok.result_int(), 200u) << ok.body().substr(0, 200);
}

// A site map may be larger than any other request: its route takes the upload limit, read after
// the header names the route; another route refuses the same size with 413 before its body.
TEST(HttpLimits, AMapUploadTakesMoreThanTheBodyLimit) {
  StationEnv env(0.0);
  ASSERT_TRUE(env.station);
  const int w = 2000, h = 1500;  // 3 MB of PGM, free but for a wall on the left column
  std::string pgm = "P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  for (int y = 0; y < h; ++y) pgm += std::string(1, '\x00') + std::string(w - 1, '\xfe');
  const std::string yaml =
      "image: big.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
      "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const std::string body =
      "--bnd\r\nContent-Disposition: form-data; name=\"yaml\"\r\n\r\n" + yaml +
      "\r\n--bnd\r\nContent-Disposition: form-data; name=\"image\"; filename=\"big.pgm\"\r\n\r\n" +
      pgm + "\r\n--bnd--\r\n";
  auto put = [&](const std::string& target) {
    return exchange(env.station->port(),
                    "PUT " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " +
                        test::kTok + "\r\nContent-Type: multipart/form-data; boundary=bnd\r\n" +
                        "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
  };
  const auto stored = put("/api/v1/maps/big");
  ASSERT_EQ(stored.result_int(), 201u) << stored.body().substr(0, 300);
  EXPECT_EQ(json::parse(stored.body())["width"], w);
  expect_problem(put("/api/v1/scenarios/big"), 413);
}

}  // namespace
}  // namespace agv
