// json_nesting_exceeds: counts brackets outside strings, honours escapes.
#include "server/core/json_depth.hpp"

#include <gtest/gtest.h>

#include <string>

namespace agv {
namespace {

TEST(JsonDepth, CountsNestingOutsideStrings) {
  EXPECT_FALSE(json_nesting_exceeds("1", 0));
  EXPECT_TRUE(json_nesting_exceeds("[]", 0));
  EXPECT_FALSE(json_nesting_exceeds("[[{}]]", 3));
  EXPECT_TRUE(json_nesting_exceeds("[[{}]]", 2));
  EXPECT_FALSE(json_nesting_exceeds(R"({"a":"[[[[[[","b":[1]})", 2)) << "brackets in strings";
  EXPECT_FALSE(json_nesting_exceeds(R"({"a":"\"[[[[","b":[]})", 2)) << "escaped quote";
  EXPECT_TRUE(json_nesting_exceeds(R"({"a":"\\",[[[]]]})", 3)) << "escaped backslash ends";
  EXPECT_FALSE(json_nesting_exceeds("[][][][][]", 1)) << "siblings do not add up";
}

TEST(JsonDepth, ADeepDocumentIsRefusedInOnePass) {
  const std::string deep = std::string(200'000, '[') + std::string(200'000, ']');
  EXPECT_TRUE(json_nesting_exceeds(deep, 64));
  EXPECT_FALSE(json_nesting_exceeds(deep, 200'000));
}

}  // namespace
}  // namespace agv
