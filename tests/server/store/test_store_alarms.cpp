// The alarms table: round trip of every field, insert-or-replace on a transition, the open ones,
// keyset pages with the state filters, and the migration of a version-1 database (its runs kept,
// the alarms table added).
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <filesystem>
#include <random>

#include "server/store/run_store.hpp"

namespace agv {
namespace {

namespace fs = std::filesystem;

class StoreAlarmsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("agv_store_alarms_" + std::to_string(rd()));
    fs::create_directories(dir_);
    path_ = (dir_ / "agv.db").string();
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::unique_ptr<RunStore> open_store(std::span<const Migration> migrations = {}) {
    StoreOptions o;
    o.log = [](const std::string&) {};
    o.migrations = migrations;
    std::string error;
    auto store = RunStore::open(path_, &error, o);
    EXPECT_TRUE(store) << error;
    return store;
  }
  static AlarmRecord alarm(std::int64_t id, AlarmKind kind, AlarmState state) {
    AlarmRecord a;
    a.id = id;
    a.kind = kind;
    a.severity = severity_of(kind);
    a.source = {"r-0000000000001-00000001", "agv" + std::to_string(id)};
    a.message = "alarm " + std::to_string(id);
    a.raised_at_ms = 1000 + id;
    a.state = state;
    return a;
  }

  fs::path dir_;
  std::string path_;
};

TEST_F(StoreAlarmsTest, RoundTripOfEveryFieldAndReplaceOnATransition) {
  auto store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(store->max_alarm_id(), 0);
  AlarmRecord a = alarm(1, AlarmKind::link_lost, AlarmState::active);
  ASSERT_TRUE(store->save_alarm(a));
  EXPECT_EQ(store->get_alarm(1), a);
  a.state = AlarmState::cleared;
  a.acknowledged_by = "alice";
  a.acknowledged_at_ms = 2000;
  a.cleared_at_ms = 3000;
  ASSERT_TRUE(store->save_alarm(a));
  EXPECT_EQ(store->get_alarm(1), a);
  AlarmRecord none = alarm(2, AlarmKind::store_error, AlarmState::active);
  none.source = {};
  ASSERT_TRUE(store->save_alarm(none));
  EXPECT_EQ(store->get_alarm(2), none);  // no source: NULLs, read back as ""
  EXPECT_FALSE(store->get_alarm(3));
  EXPECT_EQ(store->max_alarm_id(), 2);
}

TEST_F(StoreAlarmsTest, OpenAlarmsAndFilteredPagesNewestFirst) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const AlarmState states[] = {AlarmState::active, AlarmState::acknowledged,
                               AlarmState::cleared_unacknowledged, AlarmState::cleared,
                               AlarmState::active};
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(store->save_alarm(alarm(i + 1, AlarmKind::collision, states[i])));
  std::vector<std::int64_t> open;
  for (const AlarmRecord& a : store->open_alarms()) open.push_back(a.id);
  EXPECT_EQ(open, (std::vector<std::int64_t>{1, 2, 3, 5}));
  auto ids = [&](AlarmFilter f) {
    std::vector<std::int64_t> out;
    const Result<AlarmPage> page = store->list_alarms(50, "", f);  // outlives the loop
    EXPECT_TRUE(page.ok());
    if (page.ok()) {
      for (const AlarmRecord& a : page->alarms) out.push_back(a.id);
    }
    return out;
  };
  EXPECT_EQ(ids(AlarmFilter::any), (std::vector<std::int64_t>{5, 4, 3, 2, 1}));
  EXPECT_EQ(ids(AlarmFilter::active), (std::vector<std::int64_t>{5, 1}));
  EXPECT_EQ(ids(AlarmFilter::acknowledged), (std::vector<std::int64_t>{2}));
  EXPECT_EQ(ids(AlarmFilter::cleared), (std::vector<std::int64_t>{4, 3}));
  EXPECT_EQ(ids(AlarmFilter::open), (std::vector<std::int64_t>{5, 3, 2, 1}));
  // Pages of two.
  const Result<AlarmPage> p1 = store->list_alarms(2, "");
  ASSERT_EQ(p1->alarms.size(), 2u);
  EXPECT_EQ(p1->next_page_token, "4");
  const Result<AlarmPage> p3 =
      store->list_alarms(2, store->list_alarms(2, p1->next_page_token).value().next_page_token);
  ASSERT_EQ(p3->alarms.size(), 1u);
  EXPECT_EQ(p3->alarms[0].id, 1);
  EXPECT_TRUE(p3->next_page_token.empty());
  EXPECT_EQ(store->list_alarms(2, "x1").problem().detail, "invalid page_token");
  EXPECT_EQ(parse_alarm_filter("open"), AlarmFilter::open);
  EXPECT_FALSE(parse_alarm_filter("closed"));
}

TEST_F(StoreAlarmsTest, AVersionOneDatabaseIsMigratedWithItsRunsKept) {
  const std::span<const Migration> all = embedded_migrations();
  ASSERT_GE(all.size(), 2u);
  EXPECT_EQ(all[1].name, "0002_alarms.sql");
  std::string run_id;
  {
    auto v1 = open_store(all.subspan(0, 1));
    ASSERT_TRUE(v1);
    EXPECT_EQ(v1->schema_version(), 1);
    NewRun nr;
    nr.config = {{"scenario", "paper"}};
    run_id = v1->create_run(nr).run.id;
  }
  {
    SQLite::Database db(path_, SQLite::OPEN_READONLY);
    EXPECT_FALSE(db.tableExists("alarms"));
  }
  auto store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), all.back().number);
  EXPECT_TRUE(store->get_run(run_id));
  EXPECT_TRUE(store->save_alarm(alarm(1, AlarmKind::stop_all, AlarmState::active)));
  EXPECT_EQ(store->open_alarms().size(), 1u);
}

}  // namespace
}  // namespace agv
