// The alarm model: the kinds' table, every transition of the state machine and the refused ones,
// the registry (dedupe by kind and source, clear, acknowledge, blocking, the write-through and its
// failure, the change ring) and the condition timer.
#include <gtest/gtest.h>

#include <vector>

#include "server/alarms/alarm.hpp"
#include "server/alarms/alarm_registry.hpp"
#include "server/alarms/condition_timer.hpp"

namespace agv {
namespace {

using Result = AlarmStateMachine::Result;

TEST(AlarmKinds, EveryKindHasANameThatParsesBack) {
  for (const AlarmKindInfo& k : kAlarmKinds) {
    EXPECT_EQ(parse_alarm_kind(k.name), k.kind) << k.name;
    EXPECT_STREQ(to_string(k.kind), k.name);
    EXPECT_EQ(severity_of(k.kind), k.severity);
  }
  EXPECT_FALSE(parse_alarm_kind("zone"));
  EXPECT_TRUE(blocks_resume(AlarmKind::zone_breach));
  EXPECT_FALSE(blocks_resume(AlarmKind::zone_overspeed));
  EXPECT_FALSE(blocks_resume(AlarmKind::fence_upload_failed));  // the station's zone check guards
  EXPECT_EQ(severity_of(AlarmKind::fence_upload_failed), AlarmSeverity::warning);
  EXPECT_TRUE(blocks_resume(AlarmKind::link_lost));
  EXPECT_TRUE(blocks_resume(AlarmKind::collision));
  EXPECT_TRUE(blocks_resume(AlarmKind::stop_all));
  EXPECT_FALSE(blocks_resume(AlarmKind::link_stale));
  EXPECT_EQ(severity_of(AlarmKind::stop_all), AlarmSeverity::critical);
  for (const auto& s : kAlarmStateNames) EXPECT_EQ(parse_alarm_state(s.name), s.value);
}

TEST(AlarmStateMachine, ActiveAcknowledgedCleared) {
  AlarmStateMachine m;
  EXPECT_EQ(m.state(), AlarmState::active);
  EXPECT_TRUE(m.condition_present() && m.needs_acknowledgement() && m.open());
  EXPECT_EQ(m.acknowledge(), Result::done);
  EXPECT_EQ(m.state(), AlarmState::acknowledged);
  EXPECT_TRUE(m.condition_present() && !m.needs_acknowledgement() && m.open());
  EXPECT_EQ(m.clear(), Result::done);
  EXPECT_EQ(m.state(), AlarmState::cleared);
  EXPECT_FALSE(m.condition_present() || m.needs_acknowledgement() || m.open());
}

TEST(AlarmStateMachine, ActiveClearedUnacknowledgedAcknowledged) {
  AlarmStateMachine m;
  EXPECT_EQ(m.clear(), Result::done);
  EXPECT_EQ(m.state(), AlarmState::cleared_unacknowledged);
  EXPECT_TRUE(!m.condition_present() && m.needs_acknowledgement() && m.open());
  EXPECT_EQ(m.acknowledge(), Result::done);
  EXPECT_EQ(m.state(), AlarmState::cleared);
}

TEST(AlarmStateMachine, RefusedTransitionsLeaveTheStateAsItWas) {
  AlarmStateMachine acked(AlarmState::acknowledged);
  EXPECT_EQ(acked.acknowledge(), Result::already_acknowledged);  // twice
  EXPECT_EQ(acked.state(), AlarmState::acknowledged);
  AlarmStateMachine cu(AlarmState::cleared_unacknowledged);
  EXPECT_EQ(cu.clear(), Result::already_cleared);
  EXPECT_EQ(cu.state(), AlarmState::cleared_unacknowledged);
  AlarmStateMachine done(AlarmState::cleared);
  EXPECT_EQ(done.acknowledge(), Result::already_acknowledged);
  EXPECT_EQ(done.clear(), Result::already_cleared);
  EXPECT_EQ(done.state(), AlarmState::cleared);
}

struct Saved {
  std::vector<AlarmRecord> rows;
  bool fail = false;
  AlarmRegistry::Save fn() {
    return [this](const AlarmRecord& a) {
      if (fail && a.kind != AlarmKind::store_error) return false;
      rows.push_back(a);
      return !fail;
    };
  }
};

const AlarmSource kLost{"r-1", "agv3"};

TEST(AlarmRegistry, TheSameConditionRaisedAgainIsTheSameAlarm) {
  Saved saved;
  AlarmRegistry reg({}, 1, saved.fn());
  const auto a = reg.raise(AlarmKind::link_lost, kLost, "lost", 100);
  EXPECT_TRUE(a.created);
  EXPECT_EQ(a.alarm.id, 1);
  EXPECT_EQ(a.alarm.severity, AlarmSeverity::critical);
  EXPECT_EQ(a.alarm.raised_at_ms, 100);
  const auto again = reg.raise(AlarmKind::link_lost, kLost, "lost again", 200);
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.alarm.id, 1);
  EXPECT_EQ(again.alarm.message, "lost");
  // Acknowledged, the condition still present: still the same alarm.
  ASSERT_EQ(reg.acknowledge(1, "alice", 300).kind, AckOutcome::Kind::acknowledged);
  EXPECT_FALSE(reg.raise(AlarmKind::link_lost, kLost, "", 400).created);
  // Another vehicle or another kind is another alarm.
  EXPECT_TRUE(reg.raise(AlarmKind::link_lost, {"r-1", "agv2"}, "", 500).created);
  EXPECT_TRUE(reg.raise(AlarmKind::link_stale, kLost, "", 500).created);
  EXPECT_EQ(reg.open_count(), 3u);
  EXPECT_EQ(saved.rows.size(), 4u);  // raise, acknowledge, raise, raise
}

TEST(AlarmRegistry, ClearedThenRaisedAgainIsANewAlarm) {
  AlarmRegistry reg({}, 7, {});
  EXPECT_EQ(reg.raise(AlarmKind::collision, kLost, "", 1).alarm.id, 7);
  const auto cleared = reg.clear(AlarmKind::collision, kLost, 2);
  ASSERT_TRUE(cleared);
  EXPECT_EQ(cleared->state, AlarmState::cleared_unacknowledged);
  EXPECT_EQ(cleared->cleared_at_ms, 2);
  EXPECT_FALSE(reg.clear(AlarmKind::collision, kLost, 3));  // nothing present
  EXPECT_EQ(reg.raise(AlarmKind::collision, kLost, "", 4).alarm.id, 8);
  EXPECT_EQ(reg.open_count(), 2u);
}

TEST(AlarmRegistry, ConditionsOfOneKindAndSourceAreAlarmsOfTheirOwnWithTheirSeverity) {
  AlarmRegistry reg({}, 1, {});
  const AlarmSource agv2{"r1", "agv2"};
  const auto a = reg.raise(AlarmKind::vehicle_error, agv2, "WARNING orderError", 1,
                           {"orderError", std::nullopt});
  const auto b = reg.raise(AlarmKind::vehicle_error, agv2, "FATAL batteryLowError", 2,
                           {"batteryLowError", AlarmSeverity::critical});
  EXPECT_TRUE(a.created);
  EXPECT_TRUE(b.created);
  EXPECT_NE(a.alarm.id, b.alarm.id);
  EXPECT_EQ(a.alarm.severity, AlarmSeverity::warning);  // the kind's
  EXPECT_EQ(b.alarm.severity, AlarmSeverity::critical);
  EXPECT_EQ(b.alarm.condition, "batteryLowError");
  EXPECT_FALSE(
      reg.raise(AlarmKind::vehicle_error, agv2, "again", 3, {"orderError", std::nullopt}).created);
  EXPECT_FALSE(reg.clear(AlarmKind::vehicle_error, agv2, 4));  // no alarm of the kind alone
  ASSERT_TRUE(reg.clear(AlarmKind::vehicle_error, agv2, 4, "orderError"));
  EXPECT_FALSE(reg.clear(AlarmKind::vehicle_error, agv2, 5, "orderError"));
  EXPECT_EQ(reg.blocking("r1").size(), 0u);  // vehicle_error does not block a resumption
  ASSERT_TRUE(reg.clear(AlarmKind::vehicle_error, agv2, 6, "batteryLowError"));
}

TEST(AlarmRegistry, AcknowledgeRecordsWhoAndWhenAndRefusesTwice) {
  AlarmRegistry reg({}, 1, {});
  reg.raise(AlarmKind::stop_all, {"r-1", ""}, "", 1);
  const AckOutcome ok = reg.acknowledge(1, "operator", 5);
  ASSERT_EQ(ok.kind, AckOutcome::Kind::acknowledged);
  EXPECT_EQ(ok.alarm->acknowledged_by, "operator");
  EXPECT_EQ(ok.alarm->acknowledged_at_ms, 5);
  EXPECT_EQ(reg.acknowledge(1, "operator", 6).kind, AckOutcome::Kind::already_acknowledged);
  EXPECT_EQ(reg.acknowledge(99, "operator", 6).kind, AckOutcome::Kind::not_open);
  // Cleared after the acknowledgement: closed, gone from the open set.
  EXPECT_EQ(reg.clear(AlarmKind::stop_all, {"r-1", ""}, 7)->state, AlarmState::cleared);
  EXPECT_EQ(reg.open_count(), 0u);
  EXPECT_EQ(reg.acknowledge(1, "operator", 8).kind, AckOutcome::Kind::not_open);
}

TEST(AlarmRegistry, BlockingAreTheUnacknowledgedAlarmsOfBlockingKindsOfTheRun) {
  AlarmRegistry reg({}, 1, {});
  reg.raise(AlarmKind::link_stale, kLost, "", 1);           // 1: not blocking
  reg.raise(AlarmKind::link_lost, kLost, "", 1);            // 2
  reg.raise(AlarmKind::collision, {"r-1", "agv1"}, "", 1);  // 3
  reg.raise(AlarmKind::link_lost, {"r-2", "agv9"}, "", 1);  // 4: another run
  reg.clear(AlarmKind::link_lost, kLost, 2);                // cleared, unacknowledged: blocks
  reg.acknowledge(3, "operator", 3);                        // acknowledged: does not
  std::vector<std::int64_t> ids;
  for (const AlarmRecord& a : reg.blocking("r-1")) ids.push_back(a.id);
  EXPECT_EQ(ids, (std::vector<std::int64_t>{2}));
  reg.acknowledge(2, "operator", 4);
  EXPECT_TRUE(reg.blocking("r-1").empty());
}

TEST(AlarmRegistry, ClearRunClearsThePresentAlarmsOfThatRunOnly) {
  AlarmRegistry reg({}, 1, {});
  reg.raise(AlarmKind::collision, {"r-1", "agv1"}, "", 1);
  reg.raise(AlarmKind::link_lost, {"r-2", "agv9"}, "", 1);
  reg.raise(AlarmKind::stop_all, {}, "", 1);
  EXPECT_EQ(reg.clear_run("r-1", 2).size(), 1u);
  EXPECT_EQ(reg.clear_run("r-1", 3).size(), 0u);  // already cleared
  EXPECT_EQ(reg.clear_run("", 4).size(), 1u);     // every run's: r-2, not the one of none
  std::size_t present = 0;
  for (const AlarmRecord& a : reg.open_alarms())
    if (AlarmStateMachine(a.state).condition_present()) ++present;
  EXPECT_EQ(present, 1u);
}

TEST(AlarmRegistry, StartsFromTheStoredOpenAlarms) {
  AlarmRecord stored;
  stored.id = 41;
  stored.kind = AlarmKind::link_lost;
  stored.source = kLost;
  AlarmRecord closed = stored;
  closed.id = 40;
  closed.state = AlarmState::cleared;
  AlarmRegistry reg({closed, stored}, 1, {});
  EXPECT_EQ(reg.open_count(), 1u);
  EXPECT_FALSE(reg.raise(AlarmKind::link_lost, kLost, "", 1).created);  // deduped against it
  EXPECT_EQ(reg.raise(AlarmKind::collision, kLost, "", 1).alarm.id, 42);
}

TEST(AlarmRegistry, AFailedSaveRaisesAStoreErrorClearedByTheNextSaveThatWorks) {
  Saved saved;
  saved.fail = true;
  AlarmRegistry reg({}, 1, saved.fn());
  reg.raise(AlarmKind::collision, kLost, "", 1);
  bool store_error = false;
  for (const AlarmRecord& a : reg.open_alarms())
    store_error = store_error || (a.kind == AlarmKind::store_error && a.source == AlarmSource{});
  EXPECT_TRUE(store_error);
  saved.fail = false;
  reg.raise(AlarmKind::link_stale, kLost, "", 2);
  for (const AlarmRecord& a : reg.open_alarms())
    if (a.kind == AlarmKind::store_error) {
      EXPECT_EQ(a.state, AlarmState::cleared_unacknowledged);
    }
}

TEST(AlarmRegistry, ChangesAreNumberedAndKeptInARing) {
  AlarmRegistry reg({}, 1, {}, 2);
  reg.raise(AlarmKind::collision, kLost, "", 1);
  reg.acknowledge(1, "operator", 2);
  reg.clear(AlarmKind::collision, kLost, 3);
  EXPECT_EQ(reg.last_change(), 3u);
  const std::vector<AlarmChange> c = reg.changes_since(0, 10);
  ASSERT_EQ(c.size(), 2u);  // the oldest was dropped
  EXPECT_EQ(c[0].seq, 2u);
  EXPECT_EQ(c[0].what, AlarmChange::What::acknowledged);
  EXPECT_EQ(c[1].what, AlarmChange::What::cleared);
  EXPECT_EQ(c[1].alarm.state, AlarmState::cleared);
  EXPECT_EQ(reg.changes_since(3, 10).size(), 0u);
}

TEST(ConditionTimer, RaisesAfterTheThresholdWithoutABreakAndClearsOnce) {
  using Change = ConditionTimer::Change;
  ConditionTimer t(3.0);
  EXPECT_EQ(t.update(1, true, 0.0), Change::none);
  EXPECT_EQ(t.update(1, true, 2.9), Change::none);
  EXPECT_EQ(t.update(1, false, 3.0), Change::none);  // a break restarts the time
  EXPECT_EQ(t.update(1, true, 3.1), Change::none);
  EXPECT_EQ(t.update(1, true, 6.2), Change::raise);
  EXPECT_EQ(t.update(1, true, 9.0), Change::none);  // raised once
  EXPECT_EQ(t.update(0, false, 9.0), Change::none);
  EXPECT_EQ(t.update(1, false, 9.1), Change::clear);
  EXPECT_EQ(t.update(1, false, 9.2), Change::none);
}

}  // namespace
}  // namespace agv
