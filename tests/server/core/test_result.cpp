#include <gtest/gtest.h>

#include <string>
#include <type_traits>
#include <utility>
#include <vector>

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

// A temporary Result gives its value away, never a reference into itself: `f()->member` and
// `*f()` in a range-for would otherwise refer into a Result destroyed before the loop body.
template <class R>
concept ArrowOnTemporary = requires(R&& r) {
  std::forward<R>(r).operator->();
};

TEST(Result, ATemporaryHasNoArrowAndMovesItsValueOut) {
  static_assert(!ArrowOnTemporary<Result<std::vector<int>>>);
  static_assert(ArrowOnTemporary<Result<std::vector<int>>&>);
  static_assert(
      std::is_same_v<decltype(*std::declval<Result<std::vector<int>>>()), std::vector<int>>);
  static_assert(
      std::is_same_v<decltype(std::declval<Result<std::vector<int>>>().value()), std::vector<int>>);
  auto make = [] { return Result<std::vector<int>>(std::vector<int>{1, 2, 3}); };
  int sum = 0;
  for (int v : *make()) sum += v;  // the loop owns the moved-out vector
  EXPECT_EQ(sum, 6);
}

}  // namespace
}  // namespace agv
