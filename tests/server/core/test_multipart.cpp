#include <gtest/gtest.h>

#include <string>

using namespace std::string_literals;

#include "server/core/multipart.hpp"

namespace agv {
namespace {

// The body a browser's FormData or `curl -F yaml=@map.yaml -F image=@map.png` sends.
const std::string kBody =
    "--XyZ\r\n"
    "Content-Disposition: form-data; name=\"yaml\"; filename=\"map.yaml\"\r\n"
    "Content-Type: application/x-yaml\r\n"
    "\r\n"
    "resolution: 0.05\r\n"
    "--XyZ\r\n"
    "content-disposition: form-data; name=image; filename=\"a;b.png\"\r\n"
    "\r\n"
    "\x89PNG\r\n\x00\x01--X\r\n"
    "--XyZ--\r\n"s;

TEST(Multipart, BoundaryFromContentType) {
  EXPECT_EQ(multipart_boundary("multipart/form-data; boundary=XyZ").value(), "XyZ");
  EXPECT_EQ(multipart_boundary("Multipart/Form-Data;boundary=\"a b:c\"").value(), "a b:c");
  EXPECT_EQ(multipart_boundary("multipart/form-data; charset=utf-8; boundary=q").value(), "q");
}

TEST(Multipart, BoundaryRefusals) {
  for (const char* ct :
       {"application/json", "multipart/form-data", "multipart/form-data; boundary=",
        "multipart/form-data; boundary=\"unterminated", "multipart/mixed; boundary=a"}) {
    const auto b = multipart_boundary(ct);
    ASSERT_FALSE(b.ok()) << ct;
    EXPECT_EQ(b.problem().kind, Problem::Kind::bad_request) << ct;
  }
  EXPECT_FALSE(multipart_boundary("multipart/form-data; boundary=" + std::string(71, 'a')).ok());
  EXPECT_TRUE(multipart_boundary("multipart/form-data; boundary=" + std::string(70, 'a')).ok());
}

TEST(Multipart, PartsNamesFilesTypesAndBytes) {
  const auto parts = parse_multipart(kBody, "XyZ");
  ASSERT_TRUE(parts.ok()) << parts.problem().detail;
  ASSERT_EQ(parts->size(), 2U);
  EXPECT_EQ((*parts)[0].name, "yaml");
  EXPECT_EQ((*parts)[0].filename, "map.yaml");
  EXPECT_EQ((*parts)[0].content_type, "application/x-yaml");
  EXPECT_EQ((*parts)[0].data, "resolution: 0.05");
  EXPECT_EQ((*parts)[1].name, "image");
  EXPECT_EQ((*parts)[1].filename, "a;b.png");  // a ';' inside quotes is part of the value
  EXPECT_EQ((*parts)[1].content_type, "");
  // Binary bytes, a NUL, a CRLF and a "--X" that is not the delimiter all stay in the data.
  EXPECT_EQ((*parts)[1].data, std::string("\x89PNG\r\n\x00\x01--X", 11));
  EXPECT_EQ(find_part(*parts, "image"), &(*parts)[1]);
  EXPECT_EQ(find_part(*parts, "other"), nullptr);
}

TEST(Multipart, PreambleEpilogueAndTransportPadding) {
  const std::string b =
      "preamble to ignore\r\n--q  \r\nContent-Disposition: form-data; name=a\r\n\r\n1\r\n--q--"
      "\r\nepilogue";
  const auto parts = parse_multipart(b, "q");
  ASSERT_TRUE(parts.ok()) << parts.problem().detail;
  ASSERT_EQ(parts->size(), 1U);
  EXPECT_EQ((*parts)[0].data, "1");
}

TEST(Multipart, EmptyPartData) {
  const auto parts =
      parse_multipart("--q\r\nContent-Disposition: form-data; name=a\r\n\r\n\r\n--q--", "q");
  ASSERT_TRUE(parts.ok()) << parts.problem().detail;
  EXPECT_EQ((*parts)[0].data, "");
}

// Each refusal is `malformed` with the 1-based byte where reading stopped.
TEST(Multipart, MalformedBodiesArePositioned) {
  struct Case {
    std::string body;
    std::size_t position;
  };
  const Case cases[] = {
      {"no boundary at all", 1},
      {"--q\r\nContent-Disposition: form-data; name=a\r\n\r\nnever closed", 48},
      {"--q\r\nContent-Type: text/plain\r\n\r\nx\r\n--q--", 6},                  // no disposition
      {"--q\r\nContent-Disposition: attachment; name=a\r\n\r\nx\r\n--q--", 6},   // not form-data
      {"--q\r\nContent-Disposition: form-data\r\n\r\nx\r\n--q--", 6},            // no name
      {"--q\r\nContent-Disposition: form-data; name=\"a\r\n\r\nx\r\n--q--", 6},  // open quote
      {"--q\r\nno colon here\r\n\r\nx\r\n--q--", 6},
      {"--qx\r\n", 4},  // a boundary line that does not end in CRLF
      {"--q\r\nContent-Disposition: form-data; name=a", 6},  // header block never ends
  };
  for (const Case& c : cases) {
    const auto parts = parse_multipart(c.body, "q");
    ASSERT_FALSE(parts.ok()) << c.body;
    EXPECT_EQ(parts.problem().kind, Problem::Kind::malformed) << c.body;
    EXPECT_EQ(parts.problem().position, c.position) << c.body << ": " << parts.problem().detail;
    EXPECT_FALSE(parts.problem().detail.empty());
  }
}

TEST(Multipart, LimitsOnPartsAndHeaderBytes) {
  std::string many;
  for (int i = 0; i < 3; ++i) many += "--q\r\nContent-Disposition: form-data; name=p\r\n\r\nx\r\n";
  many += "--q--";
  EXPECT_TRUE(parse_multipart(many, "q", {.max_parts = 3}).ok());
  const auto over = parse_multipart(many, "q", {.max_parts = 2});
  ASSERT_FALSE(over.ok());
  EXPECT_NE(over.problem().detail.find("more than 2 parts"), std::string::npos);

  const std::string long_header =
      "--q\r\nContent-Disposition: form-data; name=a\r\nX-Pad: " + std::string(200, 'p') +
      "\r\n\r\nx\r\n--q--";
  EXPECT_TRUE(parse_multipart(long_header, "q").ok());
  EXPECT_FALSE(parse_multipart(long_header, "q", {.max_part_header_bytes = 100}).ok());
}

}  // namespace
}  // namespace agv
