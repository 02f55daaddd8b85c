// Run store: migrations, connection settings, runs, pagination, samples, events, grids, errors.
#include "server/store/run_store.hpp"

#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <regex>
#include <set>
#include <thread>

#include "tests/server/store/sample_rows.hpp"

namespace agv {
namespace {

namespace fs = std::filesystem;
using test::full_sample;

class RunStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("agv_store_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(rd()));
    fs::create_directories(dir_);
    path_ = (dir_ / "agv.db").string();
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::unique_ptr<RunStore> open_store(const StoreOptions& options = quiet()) {
    std::string error;
    auto store = RunStore::open(path_, &error, options);
    EXPECT_TRUE(store) << error;
    return store;
  }
  std::unique_ptr<SampleWriter> start_writer(WriterOptions options = {}) {
    options.log = [this](const std::string& l) { log_.push_back(l); };
    std::string error;
    auto writer = SampleWriter::start(path_, &error, options);
    EXPECT_TRUE(writer) << error;
    return writer;
  }
  static StoreOptions quiet() {
    StoreOptions o;
    o.log = [](const std::string&) {};
    return o;
  }
  static NewRun new_run(std::int64_t created_at_ms = 0) {
    NewRun r;
    r.config = {{"scenario", "corridor"}, {"seed", 42}};
    if (created_at_ms > 0) r.created_at_ms = created_at_ms;
    return r;
  }
  std::int64_t raw_count(const std::string& sql) {
    SQLite::Database db(path_, SQLite::OPEN_READONLY);
    return db.execAndGet(sql).getInt64();
  }

  fs::path dir_;
  std::string path_;
  std::vector<std::string> log_;
};

// A fully spelled-out query (aggregate initialisation with fields left out warns under -Wextra).
SampleQuery sq(std::string run_id, std::optional<std::string> vehicle_id = std::nullopt,
               std::optional<double> from_s = std::nullopt,
               std::optional<double> to_s = std::nullopt, double max_rate_hz = 0.0) {
  return SampleQuery{std::move(run_id), std::move(vehicle_id), from_s, to_s, max_rate_hz};
}

int known_version() { return embedded_migrations().back().number; }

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

TEST_F(RunStoreTest, CreateAndGetRoundTrip) {
  auto store = open_store();
  ASSERT_TRUE(store);
  NewRun nr = new_run();
  nr.vehicles = {{"f1", "follower", "sim"}, {"leader", "leader", "sim"}};
  const auto before = std::chrono::duration_cast<std::chrono::milliseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  const CreatedRun c = store->create_run(nr);
  ASSERT_TRUE(c.ok()) << c.error;
  EXPECT_FALSE(c.existing);
  EXPECT_TRUE(std::regex_match(c.run.id, std::regex("r-[0-9]{13}-[0-9a-f]{8}"))) << c.run.id;
  EXPECT_GE(c.run.created_at_ms, before);
  char stamp[16];
  std::snprintf(stamp, sizeof stamp, "%013lld", static_cast<long long>(c.run.created_at_ms));
  EXPECT_EQ(c.run.id.substr(2, 13), stamp);  // the id starts with the creation time

  const auto got = store->get_run(c.run.id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, RunStatus::queued);
  EXPECT_EQ(got->config, nr.config);
  EXPECT_TRUE(got->summary.is_null());
  EXPECT_FALSE(got->started_at_ms);
  EXPECT_FALSE(got->ended_at_ms);
  EXPECT_FALSE(got->idempotency_key);
  EXPECT_EQ(got->vehicles, nr.vehicles);
}

TEST_F(RunStoreTest, PaginationOverTwentyFiveRuns) {
  auto store = open_store();
  ASSERT_TRUE(store);
  std::vector<std::string> ids;
  for (int i = 0; i < 25; ++i) ids.push_back(store->create_run(new_run(1'000'000 + i)).run.id);

  std::vector<std::size_t> sizes;
  std::vector<std::string> seen;
  std::string token;
  do {
    RunPage page = store->list_runs(10, token);
    ASSERT_TRUE(page.error.empty()) << page.error;
    sizes.push_back(page.runs.size());
    for (const RunRecord& r : page.runs) seen.push_back(r.id);
    token = page.next_page_token;
  } while (!token.empty() && sizes.size() < 10);
  EXPECT_EQ(sizes, (std::vector<std::size_t>{10, 10, 5}));
  // Newest first: the last created (i = 24) comes first, the first (i = 0) last.
  std::vector<std::string> expected(ids.rbegin(), ids.rend());
  EXPECT_EQ(seen, expected);
  EXPECT_EQ(std::set<std::string>(seen.begin(), seen.end()).size(), 25u);
}

TEST_F(RunStoreTest, StatusFilterPaginates) {
  auto store = open_store();
  ASSERT_TRUE(store);
  std::set<std::string> running;
  for (int i = 0; i < 25; ++i) {
    const std::string id = store->create_run(new_run(2'000'000 + i)).run.id;
    if (i % 4 == 0) {  // i = 0, 4, ..., 24: 7 runs
      ASSERT_TRUE(store->set_status(id, RunStatus::running));
      running.insert(id);
    }
  }
  RunPage p1 = store->list_runs(5, "", RunStatus::running);
  ASSERT_EQ(p1.runs.size(), 5u);
  ASSERT_FALSE(p1.next_page_token.empty());
  RunPage p2 = store->list_runs(5, p1.next_page_token, RunStatus::running);
  ASSERT_EQ(p2.runs.size(), 2u);
  EXPECT_TRUE(p2.next_page_token.empty());
  std::set<std::string> got;
  for (const auto* p : {&p1, &p2}) {
    for (const RunRecord& r : p->runs) {
      EXPECT_EQ(r.status, RunStatus::running);
      got.insert(r.id);
    }
  }
  EXPECT_EQ(got, running);
  EXPECT_EQ(store->list_runs(500, "", RunStatus::queued).runs.size(), 18u);  // 25 - 7
  EXPECT_TRUE(store->list_runs(500, "", RunStatus::failed).runs.empty());
}

TEST_F(RunStoreTest, PageSizeIsClampedAndBadTokensRejected) {
  auto store = open_store();
  ASSERT_TRUE(store);
  for (int i = 0; i < 3; ++i) store->create_run(new_run());
  EXPECT_EQ(store->list_runs(0, "").runs.size(), 1u);
  EXPECT_EQ(store->list_runs(-5, "").runs.size(), 1u);
  EXPECT_EQ(store->list_runs(100000, "").runs.size(), 3u);
  EXPECT_EQ(store->list_runs(10, "!!not a token!!").error, "invalid page_token");
  EXPECT_EQ(store->list_runs(10, "aGVsbG8").error, "invalid page_token");  // base64url("hello")
}

TEST_F(RunStoreTest, IdempotencyKeyReturnsTheSameRun) {
  auto store = open_store();
  ASSERT_TRUE(store);
  NewRun nr = new_run();
  nr.idempotency_key = "key-1";
  const CreatedRun a = store->create_run(nr);
  ASSERT_TRUE(a.ok()) << a.error;
  EXPECT_FALSE(a.existing);
  nr.config["seed"] = 7;  // a retry with the same key gets the first run, whatever it says
  const CreatedRun b = store->create_run(nr);
  ASSERT_TRUE(b.ok()) << b.error;
  EXPECT_TRUE(b.existing);
  EXPECT_EQ(b.run.id, a.run.id);
  EXPECT_EQ(b.run.config["seed"], 42);
  EXPECT_EQ(b.run.idempotency_key, std::optional<std::string>("key-1"));
  nr.idempotency_key = "key-2";
  const CreatedRun c = store->create_run(nr);
  EXPECT_FALSE(c.existing);
  EXPECT_NE(c.run.id, a.run.id);
  EXPECT_EQ(store->list_runs(500, "").runs.size(), 2u);
}

TEST_F(RunStoreTest, RerunOfMustNameAnExistingRun) {
  auto store = open_store();
  ASSERT_TRUE(store);
  NewRun nr = new_run();
  nr.rerun_of = "r-0000000000000-deadbeef";
  const CreatedRun bad = store->create_run(nr);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.error.find("rerun_of"), std::string::npos) << bad.error;
  const std::string first = store->create_run(new_run()).run.id;
  nr.rerun_of = first;
  const CreatedRun ok = store->create_run(nr);
  ASSERT_TRUE(ok.ok()) << ok.error;
  EXPECT_EQ(ok.run.rerun_of, std::optional<std::string>(first));
  // Deleting the original keeps the rerun, with rerun_of cleared.
  ASSERT_TRUE(store->delete_run(first));
  EXPECT_FALSE(store->get_run(ok.run.id)->rerun_of);
}

TEST_F(RunStoreTest, DuplicateVehicleIdsAreAnError) {
  auto store = open_store();
  ASSERT_TRUE(store);
  NewRun nr = new_run();
  nr.vehicles = {{"a", "leader", "sim"}, {"a", "follower", "sim"}};
  const CreatedRun c = store->create_run(nr);
  EXPECT_FALSE(c.ok());
  EXPECT_TRUE(store->list_runs(10, "").runs.empty());  // nothing half-created
}

TEST_F(RunStoreTest, StatusMovesForwardOnly) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  EXPECT_FALSE(store->set_status(id, RunStatus::queued));
  ASSERT_TRUE(store->set_status(id, {RunStatus::running, std::nullopt, 5000, std::nullopt}));
  EXPECT_EQ(store->get_run(id)->started_at_ms, std::optional<std::int64_t>(5000));
  EXPECT_FALSE(store->set_status(id, RunStatus::running));  // already running
  ASSERT_TRUE(
      store->set_status(id, {RunStatus::failed, "controller diverged", std::nullopt, 9000}));
  auto r = store->get_run(id);
  EXPECT_EQ(r->status, RunStatus::failed);
  EXPECT_EQ(r->ended_at_ms, std::optional<std::int64_t>(9000));
  EXPECT_EQ(r->error, std::optional<std::string>("controller diverged"));
  EXPECT_EQ(r->started_at_ms, std::optional<std::int64_t>(5000));  // kept
  EXPECT_FALSE(store->set_status(id, RunStatus::succeeded));       // final is final
  EXPECT_EQ(store->get_run(id)->status, RunStatus::failed);

  // Defaults: started/ended now.
  const std::string id2 = store->create_run(new_run()).run.id;
  ASSERT_TRUE(store->set_status(id2, RunStatus::running));
  ASSERT_TRUE(store->set_status(id2, RunStatus::succeeded));
  r = store->get_run(id2);
  ASSERT_TRUE(r->started_at_ms && r->ended_at_ms);
  EXPECT_GE(*r->started_at_ms, r->created_at_ms);
  EXPECT_GE(*r->ended_at_ms, *r->started_at_ms);
  EXPECT_FALSE(r->error);
}

TEST_F(RunStoreTest, SummaryRoundTrip) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  const nlohmann::json summary = {{"collisions", 0}, {"rms_formation_error_m", 0.031}};
  ASSERT_TRUE(store->set_summary(id, summary, "ab12cd34"));
  const auto r = store->get_run(id);
  EXPECT_EQ(r->summary, summary);
  EXPECT_EQ(r->state_hash, std::optional<std::string>("ab12cd34"));
}

TEST_F(RunStoreTest, MarkUnfinishedRunsAborted) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string queued = store->create_run(new_run()).run.id;
  const std::string running = store->create_run(new_run()).run.id;
  const std::string done = store->create_run(new_run()).run.id;
  ASSERT_TRUE(store->set_status(running, RunStatus::running));
  ASSERT_TRUE(store->set_status(done, RunStatus::running));
  ASSERT_TRUE(store->set_status(done, RunStatus::succeeded));
  store.reset();  // "crash" and restart

  store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(store->mark_unfinished_runs_aborted(), 2);
  auto q = store->get_run(queued), r = store->get_run(running), d = store->get_run(done);
  EXPECT_EQ(q->status, RunStatus::aborted);
  EXPECT_EQ(q->error, std::optional<std::string>("agv-station stopped while the run was queued"));
  EXPECT_EQ(r->status, RunStatus::aborted);
  EXPECT_EQ(r->error, std::optional<std::string>("agv-station stopped while the run was running"));
  EXPECT_TRUE(r->ended_at_ms);
  EXPECT_EQ(d->status, RunStatus::succeeded);
  EXPECT_FALSE(d->error);
  EXPECT_EQ(store->mark_unfinished_runs_aborted(), 0);
}

// --- samples and the writer ---------------------------------------------------------------------

TEST_F(RunStoreTest, WriterCommitsTenThousandSamplesOnFlush) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  WriterOptions wo;
  wo.max_batch_delay = std::chrono::milliseconds(10'000);  // only batch_rows and flush commit
  auto writer = start_writer(wo);
  ASSERT_TRUE(writer);
  for (int k = 0; k < 10'000; ++k) {
    ASSERT_TRUE(writer->enqueue(full_sample(id, k % 2 ? "b" : "a", (k / 2) / 20.0)));
  }
  ASSERT_TRUE(writer->flush());
  EXPECT_EQ(store->count_samples(id), 10'000);
  const WriterStats s = writer->stats();
  EXPECT_EQ(s.samples_enqueued, 10'000u);
  EXPECT_EQ(s.samples_written, 10'000u);
  EXPECT_EQ(s.samples_dropped, 0u);
  EXPECT_EQ(s.rows_failed, 0u);
  EXPECT_GE(s.batches, 1u);
  EXPECT_LE(s.batches, 10'000u / 4096 + 2);  // batched, not a transaction per row

  // The first row comes back field for field (t = 0, vehicle a comes first: insertion order).
  std::vector<SampleRow> rows;
  store->for_each_sample(id, std::nullopt, std::nullopt, std::nullopt, 0.0,
                         [&](const SampleRow& r) {
                           rows.push_back(r);
                           return rows.size() < 2;
                         });
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0], full_sample(id, "a", 0.0));
  EXPECT_EQ(rows[1], full_sample(id, "b", 0.0));
}

TEST_F(RunStoreTest, NullSteeringRoundTrips) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  auto writer = start_writer();
  SampleRow s = full_sample(id, "a", 1.0);
  s.vfh_steering_rad.reset();
  writer->enqueue(s);
  ASSERT_TRUE(writer->flush());
  std::optional<SampleRow> got;
  store->for_each_sample(sq(id), [&](const SampleRow& r) {
    got = r;
    return true;
  });
  ASSERT_TRUE(got);
  EXPECT_FALSE(got->vfh_steering_rad);
  EXPECT_EQ(*got, s);
}

TEST_F(RunStoreTest, FullQueueDropsSamplesAndCountsThem) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  WriterOptions wo;
  wo.sample_capacity = 8;
  wo.start_paused = true;  // the thread takes nothing, so the queue fills deterministically
  auto writer = start_writer(wo);
  ASSERT_TRUE(writer);
  int accepted = 0;
  for (int k = 0; k < 20; ++k) accepted += writer->enqueue(full_sample(id, "a", k * 0.1)) ? 1 : 0;
  EXPECT_EQ(accepted, 8);
  for (int k = 0; k < 5; ++k) {  // events are not subject to the sample capacity
    EXPECT_TRUE(writer->enqueue(EventRow{id, k * 0.1, "mode_change", "a", "", "detail"}));
  }
  WriterStats s = writer->stats();
  EXPECT_EQ(s.samples_enqueued, 8u);
  EXPECT_EQ(s.samples_dropped, 12u);
  EXPECT_EQ(s.events_enqueued, 5u);
  EXPECT_EQ(s.max_event_queue, 5u);
  EXPECT_FALSE(writer->flush(std::chrono::milliseconds(50)));  // paused: times out
  EXPECT_EQ(store->count_samples(id), 0);

  writer->set_paused(false);
  ASSERT_TRUE(writer->flush());
  s = writer->stats();
  EXPECT_EQ(s.samples_written, 8u);
  EXPECT_EQ(s.events_written, 5u);
  EXPECT_EQ(store->count_samples(id), 8);
  // The queue has room again.
  EXPECT_TRUE(writer->enqueue(full_sample(id, "a", 5.0)));
}

TEST_F(RunStoreTest, RowsOfUnknownRunsFailAloneAndAreCounted) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  auto writer = start_writer();
  ASSERT_TRUE(writer);
  writer->enqueue(full_sample(id, "a", 0.0));
  writer->enqueue(full_sample("r-0000000000000-00000000", "a", 0.0));  // no such run
  writer->enqueue(full_sample(id, "a", 0.05));
  ASSERT_TRUE(writer->flush());
  const WriterStats s = writer->stats();
  EXPECT_EQ(s.samples_written, 2u);
  EXPECT_EQ(s.rows_failed, 1u);
  EXPECT_EQ(store->count_samples(id), 2);
  ASSERT_EQ(log_.size(), 1u);
  EXPECT_NE(log_[0].find("FOREIGN KEY"), std::string::npos) << log_[0];
}

TEST_F(RunStoreTest, WriterCommitsOnItsOwnWithinTheBatchDelay) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  WriterOptions wo;
  wo.max_batch_delay = std::chrono::milliseconds(50);
  auto writer = start_writer(wo);
  writer->enqueue(full_sample(id, "a", 0.0));  // far below batch_rows: only the timer commits it
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (store->count_samples(id) == 0 && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(store->count_samples(id), 1);
  EXPECT_EQ(writer->stats().batches, 1u);
}

TEST_F(RunStoreTest, StopDrainsTheQueue) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  {
    WriterOptions wo;
    wo.start_paused = true;  // even a paused writer drains on stop
    auto writer = start_writer(wo);
    for (int k = 0; k < 1000; ++k) writer->enqueue(full_sample(id, "a", k * 0.05));
    writer->enqueue(EventRow{id, 1.0, "goal_reached", "a", "", ""});
  }
  EXPECT_EQ(store->count_samples(id), 1000);
  EXPECT_EQ(store->list_events(id, 10, "").events.size(), 1u);
}

TEST_F(RunStoreTest, EnqueueAfterStopIsRefused) {
  auto store = open_store();
  ASSERT_TRUE(store);
  auto writer = start_writer();
  writer->stop();
  writer->stop();  // idempotent
  EXPECT_FALSE(writer->enqueue(full_sample("x", "a", 0.0)));
  EXPECT_FALSE(writer->enqueue(EventRow{"x", 0.0, "k", "", "", ""}));
  EXPECT_EQ(writer->stats().samples_dropped, 1u);
  EXPECT_FALSE(writer->flush());
}

TEST_F(RunStoreTest, WriterNeedsAMigratedFile) {
  std::string error;
  EXPECT_EQ(SampleWriter::start(path_, &error), nullptr);  // file does not exist
  EXPECT_FALSE(error.empty());
  { SQLite::Database db(path_, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE); }
  EXPECT_EQ(SampleWriter::start(path_, &error), nullptr);
  EXPECT_NE(error.find("schema version 0"), std::string::npos) << error;
}

class SampleQueries : public RunStoreTest {
 protected:
  // 20 Hz for 10 s, two vehicles: t = k / 20 for k = 0..199, rows "a" then "b" at each t.
  void SetUp() override {
    RunStoreTest::SetUp();
    store_ = open_store();
    ASSERT_TRUE(store_);
    id_ = store_->create_run(new_run()).run.id;
    auto writer = start_writer();
    for (int k = 0; k < 200; ++k) {
      writer->enqueue(full_sample(id_, "a", k / 20.0));
      writer->enqueue(full_sample(id_, "b", k / 20.0));
    }
    ASSERT_TRUE(writer->flush());
  }
  std::vector<SampleRow> query(const SampleQuery& q) {
    std::vector<SampleRow> out;
    EXPECT_TRUE(store_->for_each_sample(q, [&](const SampleRow& r) {
      out.push_back(r);
      return true;
    }));
    return out;
  }
  static std::vector<int> steps(const std::vector<SampleRow>& rows, const std::string& vehicle) {
    std::vector<int> k;
    for (const SampleRow& r : rows) {
      if (r.vehicle_id == vehicle) k.push_back(static_cast<int>(std::lround(r.t_s * 20.0)));
    }
    return k;
  }
  std::unique_ptr<RunStore> store_;
  std::string id_;
};

TEST_F(SampleQueries, AllRowsInTimeThenInsertionOrder) {
  const auto rows = query(sq(id_));
  ASSERT_EQ(rows.size(), 400u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].vehicle_id, i % 2 == 0 ? "a" : "b");
    EXPECT_EQ(rows[i].t_s, static_cast<double>(i / 2) / 20.0);
  }
}

TEST_F(SampleQueries, VehicleFilter) {
  const auto rows = query(sq(id_, "b"));
  ASSERT_EQ(rows.size(), 200u);
  EXPECT_EQ(steps(rows, "b").size(), 200u);
  EXPECT_EQ(steps(rows, "a").size(), 0u);
  EXPECT_TRUE(query(sq(id_, "nobody")).empty());
}

TEST_F(SampleQueries, TimeWindowIsInclusive) {
  const auto rows = query(sq(id_, {}, 2.0, 3.0));
  // k = 40..60 → 21 steps per vehicle.
  EXPECT_EQ(rows.size(), 42u);
  const auto ka = steps(rows, "a");
  ASSERT_EQ(ka.size(), 21u);
  EXPECT_EQ(ka.front(), 40);
  EXPECT_EQ(ka.back(), 60);
}

TEST_F(SampleQueries, MaxRateDecimatesPerVehicle) {
  // 20 Hz data at 5 Hz: every 4th step, k = 0, 4, ..., 196 → 50 per vehicle.
  const auto rows = query(sq(id_, {}, {}, {}, 5.0));
  EXPECT_EQ(rows.size(), 100u);
  std::vector<int> expected;
  for (int k = 0; k < 200; k += 4) expected.push_back(k);
  EXPECT_EQ(steps(rows, "a"), expected);
  EXPECT_EQ(steps(rows, "b"), expected);
  // At or above the data rate nothing is dropped.
  EXPECT_EQ(query(sq(id_, {}, {}, {}, 20.0)).size(), 400u);
  // 3 Hz: the gap must be >= 1/3 s, so every 7th step (6/20 = 0.3 < 0.333 <= 7/20 = 0.35).
  const auto k3 = steps(query(sq(id_, "a", {}, {}, 3.0)), "a");
  ASSERT_GE(k3.size(), 3u);
  EXPECT_EQ(k3[1] - k3[0], 7);
  EXPECT_EQ(k3.size(), 29u);  // k = 0, 7, ..., 196: 196 / 7 + 1 = 29
}

TEST_F(SampleQueries, AllFiltersTogether) {
  // Vehicle b, 1 s..2 s (k = 20..40), 5 Hz: k = 20, 24, 28, 32, 36, 40.
  const auto rows = query(sq(id_, "b", 1.0, 2.0, 5.0));
  EXPECT_EQ(steps(rows, "b"), (std::vector<int>{20, 24, 28, 32, 36, 40}));
  EXPECT_EQ(rows.size(), 6u);
}

TEST_F(SampleQueries, CallbackCanStopAndStoreStaysUsableWhileStreaming) {
  int calls = 0;
  EXPECT_TRUE(store_->for_each_sample(sq(id_), [&](const SampleRow&) {
    // The stream has its own connection: other calls on the store do not wait for it.
    EXPECT_TRUE(store_->get_run(id_).has_value());
    return ++calls < 3;
  }));
  EXPECT_EQ(calls, 3);
}

TEST_F(SampleQueries, UnknownRunStreamsNothing) {
  EXPECT_TRUE(query(sq("r-0000000000000-00000000")).empty());
}

// --- events -------------------------------------------------------------------------------------

TEST_F(RunStoreTest, EventsPaginateInSeqOrder) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string a = store->create_run(new_run()).run.id;
  const std::string b = store->create_run(new_run()).run.id;
  auto writer = start_writer();
  for (int i = 0; i < 23; ++i) {
    std::string vehicle = "f";
    vehicle += std::to_string(i);  // not "f" + ...: GCC 12's -Wrestrict false positive (PR 105651)
    writer->enqueue(
        EventRow{a, i * 0.5, "near_miss", vehicle, "obstacle-3", i % 2 ? "{\"d_m\":0.2}" : ""});
    if (i < 4) writer->enqueue(EventRow{b, i * 1.0, "collision", "", "", ""});
  }
  ASSERT_TRUE(writer->flush());

  std::vector<std::size_t> sizes;
  std::vector<std::int64_t> seqs;
  std::string token;
  do {
    EventPage page = store->list_events(a, 10, token);
    ASSERT_TRUE(page.error.empty()) << page.error;
    sizes.push_back(page.events.size());
    for (const EventRow& e : page.events) seqs.push_back(e.seq);
    token = page.next_page_token;
  } while (!token.empty() && sizes.size() < 10);
  EXPECT_EQ(sizes, (std::vector<std::size_t>{10, 10, 3}));
  for (std::size_t i = 0; i < seqs.size(); ++i)
    EXPECT_EQ(seqs[i], static_cast<std::int64_t>(i) + 1);

  const EventPage first = store->list_events(a, 2, "");
  ASSERT_EQ(first.events.size(), 2u);
  EXPECT_EQ(first.events[1],
            (EventRow{a, 0.5, "near_miss", "f1", "obstacle-3", "{\"d_m\":0.2}", 2}));

  // Run b has its own numbering, and run a's token is refused for it.
  const EventPage eb = store->list_events(b, 10, "");
  ASSERT_EQ(eb.events.size(), 4u);
  EXPECT_EQ(eb.events.front().seq, 1);
  EXPECT_EQ(eb.events.back().seq, 4);
  EXPECT_EQ(eb.events.front().vehicle_id, "");  // stored as NULL, read back as ""
  EXPECT_EQ(store->list_events(b, 10, first.next_page_token).error, "invalid page_token");
  EXPECT_EQ(store->list_events(a, 10, "%%%").error, "invalid page_token");
}

// --- delete -------------------------------------------------------------------------------------

TEST_F(RunStoreTest, DeleteCascadesToEverythingOfTheRun) {
  auto store = open_store();
  ASSERT_TRUE(store);
  NewRun nr = new_run();
  nr.vehicles = {{"a", "leader", "sim"}};
  const std::string gone = store->create_run(nr).run.id;
  const std::string kept = store->create_run(nr).run.id;
  auto writer = start_writer();
  for (const std::string& id : {gone, kept}) {
    for (int k = 0; k < 50; ++k) writer->enqueue(full_sample(id, "a", k * 0.05));
    writer->enqueue(EventRow{id, 0.0, "start", "", "", ""});
    ASSERT_TRUE(store->store_grid({id, 0.1, 0.0, 0.0, 2, 2, "u8-certainty", {0, 255, 128, 0}, 0}));
  }
  ASSERT_TRUE(writer->flush());
  ASSERT_EQ(raw_count("SELECT count(*) FROM samples"), 100);

  EXPECT_TRUE(store->delete_run(gone));
  EXPECT_FALSE(store->delete_run(gone));  // already gone
  EXPECT_FALSE(store->get_run(gone));
  EXPECT_EQ(store->count_samples(gone), 0);
  EXPECT_TRUE(store->list_events(gone, 10, "").events.empty());
  EXPECT_FALSE(store->get_grid(gone));
  EXPECT_EQ(raw_count("SELECT count(*) FROM run_vehicles WHERE run_id = '" + gone + "'"), 0);
  // The other run is untouched.
  EXPECT_EQ(store->count_samples(kept), 50);
  EXPECT_EQ(store->list_events(kept, 10, "").events.size(), 1u);
  EXPECT_TRUE(store->get_grid(kept));
  EXPECT_EQ(store->get_run(kept)->vehicles.size(), 1u);
}

// --- missions, scenarios, grids
// -------------------------------------------------------------------

TEST_F(RunStoreTest, MissionsCrud) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const nlohmann::json def = {{"waypoints", {{0, 0}, {5, 0}}}};
  const auto m = store->create_mission("square", def);
  ASSERT_TRUE(m);
  EXPECT_TRUE(std::regex_match(m->id, std::regex("m-[0-9]{13}-[0-9a-f]{8}"))) << m->id;
  const auto got = store->get_mission(m->id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->name, "square");
  EXPECT_EQ(got->definition, def);
  EXPECT_EQ(got->created_at_ms, got->updated_at_ms);

  ASSERT_TRUE(store->update_mission(m->id, "square-2", {{"waypoints", nlohmann::json::array()}}));
  EXPECT_EQ(store->get_mission(m->id)->name, "square-2");
  EXPECT_EQ(store->get_mission(m->id)->definition["waypoints"].size(), 0u);
  EXPECT_FALSE(store->update_mission("m-nope", "x", {}));

  ASSERT_TRUE(store->create_mission("line", def));
  EXPECT_EQ(store->list_missions().size(), 2u);
  EXPECT_TRUE(store->delete_mission(m->id));
  EXPECT_FALSE(store->delete_mission(m->id));
  EXPECT_FALSE(store->get_mission(m->id));
  ASSERT_EQ(store->list_missions().size(), 1u);
  EXPECT_EQ(store->list_missions()[0].name, "line");
}

TEST_F(RunStoreTest, ScenariosPutGetList) {
  auto store = open_store();
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->put_scenario("corridor", {{"width_m", 3.0}}));
  ASSERT_TRUE(store->put_scenario("atrium", {{"width_m", 9.0}}));
  ASSERT_TRUE(store->put_scenario("corridor", {{"width_m", 2.5}}));  // replaces
  EXPECT_FALSE(store->put_scenario("", {}));
  const auto c = store->get_scenario("corridor");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->definition["width_m"], 2.5);
  EXPECT_GT(c->updated_at_ms, 0);
  const auto all = store->list_scenarios();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].name, "atrium");
  EXPECT_EQ(all[1].name, "corridor");
  EXPECT_FALSE(store->get_scenario("nowhere"));
  EXPECT_TRUE(store->delete_scenario("atrium"));
  EXPECT_EQ(store->list_scenarios().size(), 1u);
}

TEST_F(RunStoreTest, GridRoundTripAndReplace) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  GridRecord g{id, 0.05, -1.5, 2.0, 3, 2, "u8-certainty", {0, 1, 2, 253, 254, 255}, 0};
  ASSERT_TRUE(store->store_grid(g));
  auto got = store->get_grid(id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->resolution_m, 0.05);
  EXPECT_EQ(got->origin_x_m, -1.5);
  EXPECT_EQ(got->origin_y_m, 2.0);
  EXPECT_EQ(got->width, 3);
  EXPECT_EQ(got->height, 2);
  EXPECT_EQ(got->encoding, "u8-certainty");
  EXPECT_EQ(got->cells, g.cells);
  EXPECT_GT(got->stored_at_ms, 0);

  g.width = 1;
  g.height = 1;
  g.cells = {42};
  ASSERT_TRUE(store->store_grid(g));
  got = store->get_grid(id);
  EXPECT_EQ(got->width, 1);
  EXPECT_EQ(got->cells, std::vector<std::uint8_t>{42});

  g.run_id = "r-0000000000000-00000000";
  EXPECT_FALSE(store->store_grid(g));
  g.run_id = id;
  g.resolution_m = 0.0;
  EXPECT_FALSE(store->store_grid(g));
  EXPECT_EQ(store->error_count(), 0u);  // caller errors, not database errors
}

// --- errors never escape ------------------------------------------------------------------------

TEST_F(RunStoreTest, UnknownIdsAreNotErrors) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const std::string nope = "r-0000000000000-00000000";
  EXPECT_FALSE(store->get_run(nope));
  EXPECT_FALSE(store->get_run(""));
  EXPECT_FALSE(store->get_run("'; DROP TABLE runs; --"));
  EXPECT_FALSE(store->set_status(nope, RunStatus::running));
  EXPECT_FALSE(store->set_summary(nope, {{"a", 1}}, "h"));
  EXPECT_FALSE(store->delete_run(nope));
  EXPECT_FALSE(store->get_grid(nope));
  EXPECT_FALSE(store->get_mission("m-0"));
  EXPECT_TRUE(store->list_events(nope, 10, "").events.empty());
  EXPECT_TRUE(store->list_events(nope, 10, "").error.empty());
  EXPECT_EQ(store->count_samples(nope), 0);
  EXPECT_EQ(store->error_count(), 0u);
  SQLite::Database db(path_, SQLite::OPEN_READONLY);
  EXPECT_TRUE(db.tableExists("runs"));
}

TEST_F(RunStoreTest, DatabaseErrorsAreReportedNotThrown) {
  std::vector<std::string> lines;
  StoreOptions o;
  o.log = [&](const std::string& l) { lines.push_back(l); };
  auto store = open_store(o);
  ASSERT_TRUE(store);
  const std::string id = store->create_run(new_run()).run.id;
  // Invalid UTF-8 cannot be serialised as JSON: the call fails, it does not throw.
  EXPECT_FALSE(store->set_summary(id, {{"name", std::string("\xff\xfe")}}, "h"));
  EXPECT_EQ(store->error_count(), 1u);
  {
    SQLite::Database db(path_, SQLite::OPEN_READWRITE);  // someone breaks the file
    db.exec("PRAGMA foreign_keys = OFF; DROP TABLE samples; DROP TABLE run_vehicles;");
  }
  EXPECT_FALSE(store->get_run(id));
  EXPECT_NE(store->last_error().find("no such table"), std::string::npos) << store->last_error();
  EXPECT_FALSE(store->create_run(new_run()).ok());
  std::string error;
  EXPECT_FALSE(store->for_each_sample(
      sq(id), [](const SampleRow&) { return true; }, &error));
  EXPECT_NE(error.find("no such table"), std::string::npos) << error;
  EXPECT_EQ(store->count_samples(id), -1);
  EXPECT_EQ(store->list_runs(10, "").error, "database error");
  EXPECT_GE(store->error_count(), 5u);
  EXPECT_EQ(lines.size(), store->error_count());
}

}  // namespace
}  // namespace agv
