#include <gtest/gtest.h>

#include <string>

#include "server/core/result.hpp"

namespace agv {
namespace {

Result<int> half(int n) {
  if (n % 2 != 0) return Problem::of(Problem::Kind::invalid, "not even", {{"/n", "must be even"}});
  return n / 2;
}

TEST(Result, HoldsAValueOrAProblem) {
  const Result<int> good = half(8);
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 4);
  const Result<int> bad = half(3);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.problem().kind, Problem::Kind::invalid);
  EXPECT_EQ(bad.problem().detail, "not even");
  ASSERT_EQ(bad.problem().issues.size(), 1u);
  EXPECT_EQ(bad.problem().issues[0], (Issue{"/n", "must be even"}));
}

TEST(Result, KindsMapToHttpStatuses) {
  EXPECT_EQ(status_of(Problem::Kind::bad_request), 400);
  EXPECT_EQ(status_of(Problem::Kind::invalid), 422);
  EXPECT_EQ(status_of(Problem::Kind::not_found), 404);
  EXPECT_EQ(status_of(Problem::Kind::conflict), 409);
  EXPECT_EQ(status_of(Problem::Kind::unavailable), 503);
  EXPECT_EQ(status_of(Problem::Kind::internal), 500);
}

TEST(Result, MovesTheValueOut) {
  Result<std::string> r = std::string(100, 'x');
  const std::string s = std::move(r).value();
  EXPECT_EQ(s.size(), 100u);
}

}  // namespace
}  // namespace agv
