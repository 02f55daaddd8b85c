// Run store database: embedded migrations, user_version, refusals, connection settings.
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <chrono>

#include "server/store/run_store.hpp"
#include "tests/server/store/run_store_fixture.hpp"

namespace agv {
namespace {

using namespace test;  // the fixture and its row builders

// --- migrations ---------------------------------------------------------------------------------

TEST_F(RunStoreTest, EmbeddedMigrationsAreNumberedFromOne) {
  const auto m = embedded_migrations();
  ASSERT_FALSE(m.empty());
  EXPECT_EQ(m[0].number, 1);
  EXPECT_EQ(m[0].name, "0001_init.sql");
  EXPECT_NE(m[0].sql.find("CREATE TABLE runs"), std::string_view::npos);
  for (std::size_t i = 0; i < m.size(); ++i) EXPECT_EQ(m[i].number, static_cast<int>(i) + 1);
}

TEST_F(RunStoreTest, FreshFileGetsSchemaAndUserVersion) {
  auto store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), known_version());
  SQLite::Database db(path_, SQLite::OPEN_READONLY);
  EXPECT_EQ(db.execAndGet("PRAGMA user_version").getInt(), known_version());
  for (const char* t :
       {"runs", "run_vehicles", "samples", "events", "missions", "scenarios", "run_grids"}) {
    EXPECT_TRUE(db.tableExists(t)) << t;
  }
}

// The samples table of the migrations has exactly the row's keys and the columns of
// kSampleColumns, in that order: the one list the store, the CSV and the JSON follow.
TEST_F(RunStoreTest, SamplesTableHasTheTelemetryColumnsInOrder) {
  auto store = open_store();
  ASSERT_TRUE(store);
  SQLite::Database db(path_, SQLite::OPEN_READONLY);
  SQLite::Statement st(db, "PRAGMA table_info(samples)");
  std::vector<std::string> got;
  while (st.executeStep()) got.push_back(st.getColumn(1).getText());
  std::vector<std::string> want = {"run_id", "t_s", "vehicle_id"};
  for (const SampleColumn& c : kSampleColumns) want.emplace_back(c.name);
  EXPECT_EQ(got, want);
}

TEST_F(RunStoreTest, ReopeningIsIdempotent) {
  std::string id;
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    id = store->create_run(new_run()).run.id;
  }
  for (int i = 0; i < 2; ++i) {
    auto store = open_store();
    ASSERT_TRUE(store);
    EXPECT_EQ(store->schema_version(), known_version());
    EXPECT_TRUE(store->get_run(id).has_value());
  }
}

TEST_F(RunStoreTest, NewerDatabaseIsRefusedWithAClearMessage) {
  {
    SQLite::Database db(path_, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    db.exec("PRAGMA user_version = 999");
  }
  std::string error;
  EXPECT_EQ(RunStore::open(path_, &error, quiet()), nullptr);
  EXPECT_EQ(error, "database schema version 999 is newer than this agv-station (knows up to " +
                       std::to_string(known_version()) + "); upgrade agv-station");
  // The refused file is left alone.
  SQLite::Database db(path_, SQLite::OPEN_READONLY);
  EXPECT_EQ(db.execAndGet("PRAGMA user_version").getInt(), 999);
  EXPECT_FALSE(db.tableExists("runs"));
}

TEST_F(RunStoreTest, MessageNamesBothVersions) {
  {
    SQLite::Database db(path_, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    db.exec("PRAGMA user_version = 7");
  }
  const Migration one[] = {{1, "0001_a.sql", "CREATE TABLE a (x);"}};
  StoreOptions o = quiet();
  o.migrations = one;
  std::string error;
  EXPECT_EQ(RunStore::open(path_, &error, o), nullptr);
  EXPECT_EQ(error,
            "database schema version 7 is newer than this agv-station (knows up to 1); "
            "upgrade agv-station");
}

TEST_F(RunStoreTest, FailingMigrationLeavesTheFileAsItWas) {
  const Migration ms[] = {{1, "0001_a.sql", "CREATE TABLE a (x);"},
                          {2, "0002_bad.sql", "CREATE TABLE b (y); THIS IS NOT SQL;"}};
  StoreOptions o = quiet();
  o.migrations = ms;
  std::string error;
  EXPECT_EQ(RunStore::open(path_, &error, o), nullptr);
  EXPECT_NE(error.find("migration 0002_bad.sql failed"), std::string::npos) << error;
  SQLite::Database db(path_, SQLite::OPEN_READONLY);
  EXPECT_EQ(db.execAndGet("PRAGMA user_version").getInt(), 0);
  EXPECT_FALSE(db.tableExists("a"));  // 0001 ran, but in the same rolled-back transaction
  EXPECT_FALSE(db.tableExists("b"));
}

TEST_F(RunStoreTest, OnlyNewMigrationsAreApplied) {
  const Migration ms[] = {{1, "0001_a.sql", "CREATE TABLE a (x);"},
                          {2, "0002_b.sql", "CREATE TABLE b (y);"}};
  StoreOptions o = quiet();
  o.migrations = std::span<const Migration>(ms, 1);
  ASSERT_TRUE(open_store(o));
  o.migrations = ms;
  auto store = open_store(o);  // would fail if 0001's CREATE TABLE ran again
  ASSERT_TRUE(store);
  EXPECT_EQ(store->schema_version(), 2);
  SQLite::Database db(path_, SQLite::OPEN_READONLY);
  EXPECT_TRUE(db.tableExists("b"));
}

TEST_F(RunStoreTest, MigrationMayNotCommitOnItsOwn) {
  const Migration ms[] = {{1, "0001_commit.sql", "CREATE TABLE a (x); COMMIT;"}};
  StoreOptions o = quiet();
  o.migrations = ms;
  std::string error;
  EXPECT_EQ(RunStore::open(path_, &error, o), nullptr);
  EXPECT_NE(error.find("ended the migration transaction"), std::string::npos) << error;
}

TEST_F(RunStoreTest, MigrationListMustBeContiguous) {
  const Migration ms[] = {{2, "0002_b.sql", "CREATE TABLE b (y);"}};
  StoreOptions o = quiet();
  o.migrations = ms;
  std::string error;
  EXPECT_EQ(RunStore::open(path_, &error, o), nullptr);
  EXPECT_NE(error.find("not numbered"), std::string::npos) << error;
}

TEST_F(RunStoreTest, InMemoryPathIsRefused) {
  std::string error;
  EXPECT_EQ(RunStore::open(":memory:", &error), nullptr);
  EXPECT_NE(error.find("needs a database file"), std::string::npos);
  EXPECT_EQ(RunStore::open((dir_ / "no" / "such" / "dir.db").string(), &error, quiet()), nullptr);
  EXPECT_NE(error.find("cannot open run store"), std::string::npos) << error;
}

// --- connections ----------------------------------------------------------------------------

TEST_F(RunStoreTest, EveryConnectionIsWalNormalWithForeignKeys) {
  StoreOptions o = quiet();
  o.busy_timeout_ms = 1234;
  auto store = open_store(o);
  ASSERT_TRUE(store);
  const ConnectionSettings s = store->connection_settings();
  EXPECT_EQ(s.journal_mode, "wal");
  EXPECT_EQ(s.synchronous, 1);  // NORMAL
  EXPECT_TRUE(s.foreign_keys);
  EXPECT_EQ(s.busy_timeout_ms, 1234);

  WriterOptions wo;
  wo.busy_timeout_ms = 777;
  auto writer = start_writer(wo);
  ASSERT_TRUE(writer);
  const ConnectionSettings w = writer->connection_settings();
  EXPECT_EQ(w.journal_mode, "wal");
  EXPECT_EQ(w.synchronous, 1);
  EXPECT_TRUE(w.foreign_keys);
  EXPECT_EQ(w.busy_timeout_ms, 777);

  // WAL is a property of the file: a plain new connection sees it too.
  SQLite::Database raw(path_, SQLite::OPEN_READONLY);
  EXPECT_EQ(raw.execAndGet("PRAGMA journal_mode").getString(), "wal");
}

// --- runs ---------------------------------------------------------------------------------------

}  // namespace
}  // namespace agv
