#include <gtest/gtest.h>

#include "server/runs/event_log.hpp"

namespace agv {
namespace {

LiveEvent event(const std::string& kind) { return {0, "run-1", 0.5, 0, kind, "v1", "", "detail"}; }

TEST(EventLog, NumbersEventsFromOneAndStampsTheWallTime) {
  EventLog log(8);
  EXPECT_EQ(log.last_id(), 0u);
  log.push(event("a"));
  log.push(event("b"));
  std::uint64_t gap = 99;
  const std::vector<LiveEvent> all = log.since(0, 100, &gap);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, 1u);
  EXPECT_EQ(all[1].id, 2u);
  EXPECT_EQ(all[1].kind, "b");
  EXPECT_GT(all[0].wall_ms, 0);
  EXPECT_EQ(gap, 0u);
  EXPECT_EQ(log.last_id(), 2u);
  EXPECT_EQ(log.since(1, 100, nullptr).size(), 1u);
  EXPECT_EQ(log.since(0, 1, nullptr).size(), 1u);
}

TEST(EventLog, KeepsTheLastCapacityEventsAndReportsTheGap) {
  EventLog log(3);
  for (int i = 0; i < 5; ++i) log.push(event("e"));
  std::uint64_t gap = 0;
  const std::vector<LiveEvent> kept = log.since(0, 100, &gap);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept.front().id, 3u);
  EXPECT_EQ(gap, 2u);
  EXPECT_EQ(log.last_id(), 5u);
}

TEST(EventLog, StoreRowHasTheSameFields) {
  const LiveEvent e{7, "run-1", 1.5, 123, "link_lost", "v2", "v3", "ok->lost"};
  const EventRow r = event_row(e);
  EXPECT_EQ(r, (EventRow{"run-1", 1.5, "link_lost", "v2", "v3", "ok->lost", 0}));
}

}  // namespace
}  // namespace agv
