// Run store: runs, pagination, idempotency, status, events, deletes, catalog, grids, errors.
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <chrono>
#include <cstdio>
#include <regex>
#include <set>

#include "server/store/run_store.hpp"
#include "tests/server/store/run_store_fixture.hpp"

namespace agv {
namespace {

using namespace test;  // the fixture and its row builders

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
    const Result<RunPage> page = store->list_runs(10, token);
    ASSERT_TRUE(page) << page.problem().detail;
    sizes.push_back(page->runs.size());
    for (const RunRecord& r : page->runs) seen.push_back(r.id);
    token = page->next_page_token;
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
  const Result<RunPage> p1 = store->list_runs(5, "", RunStatus::running);
  ASSERT_EQ(p1->runs.size(), 5u);
  ASSERT_FALSE(p1->next_page_token.empty());
  const Result<RunPage> p2 = store->list_runs(5, p1->next_page_token, RunStatus::running);
  ASSERT_EQ(p2->runs.size(), 2u);
  EXPECT_TRUE(p2->next_page_token.empty());
  std::set<std::string> got;
  for (const auto* p : {&p1, &p2}) {
    for (const RunRecord& r : (*p)->runs) {
      EXPECT_EQ(r.status, RunStatus::running);
      got.insert(r.id);
    }
  }
  EXPECT_EQ(got, running);
  EXPECT_EQ(store->list_runs(500, "", RunStatus::queued).value().runs.size(), 18u);  // 25 - 7
  EXPECT_TRUE(store->list_runs(500, "", RunStatus::failed).value().runs.empty());
}

TEST_F(RunStoreTest, PageSizeIsClampedAndBadTokensRejected) {
  auto store = open_store();
  ASSERT_TRUE(store);
  for (int i = 0; i < 3; ++i) store->create_run(new_run());
  EXPECT_EQ(store->list_runs(0, "").value().runs.size(), 1u);
  EXPECT_EQ(store->list_runs(-5, "").value().runs.size(), 1u);
  EXPECT_EQ(store->list_runs(100000, "").value().runs.size(), 3u);
  EXPECT_EQ(store->list_runs(10, "!!not a token!!").problem().detail, "invalid page_token");
  EXPECT_EQ(store->list_runs(10, "!!not a token!!").problem().kind, Problem::Kind::bad_request);
  EXPECT_EQ(store->list_runs(10, "aGVsbG8").problem().detail,
            "invalid page_token");  // base64url("hello")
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
  EXPECT_EQ(store->list_runs(500, "").value().runs.size(), 2u);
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
  EXPECT_TRUE(store->list_runs(10, "").value().runs.empty());  // nothing half-created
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
    const Result<EventPage> page = store->list_events(a, 10, token);
    ASSERT_TRUE(page) << page.problem().detail;
    sizes.push_back(page->events.size());
    for (const EventRow& e : page->events) seqs.push_back(e.seq);
    token = page->next_page_token;
  } while (!token.empty() && sizes.size() < 10);
  EXPECT_EQ(sizes, (std::vector<std::size_t>{10, 10, 3}));
  for (std::size_t i = 0; i < seqs.size(); ++i)
    EXPECT_EQ(seqs[i], static_cast<std::int64_t>(i) + 1);

  const Result<EventPage> first = store->list_events(a, 2, "");
  ASSERT_EQ(first->events.size(), 2u);
  EXPECT_EQ(first->events[1],
            (EventRow{a, 0.5, "near_miss", "f1", "obstacle-3", "{\"d_m\":0.2}", 2}));

  // Run b has its own numbering, and run a's token is refused for it.
  const Result<EventPage> eb = store->list_events(b, 10, "");
  ASSERT_EQ(eb->events.size(), 4u);
  EXPECT_EQ(eb->events.front().seq, 1);
  EXPECT_EQ(eb->events.back().seq, 4);
  EXPECT_EQ(eb->events.front().vehicle_id, "");  // stored as NULL, read back as ""
  EXPECT_EQ(store->list_events(b, 10, first->next_page_token).problem().detail,
            "invalid page_token");
  EXPECT_EQ(store->list_events(a, 10, "%%%").problem().detail, "invalid page_token");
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
  EXPECT_TRUE(store->list_events(gone, 10, "").value().events.empty());
  EXPECT_FALSE(store->get_grid(gone));
  EXPECT_EQ(raw_count("SELECT count(*) FROM run_vehicles WHERE run_id = '" + gone + "'"), 0);
  // The other run is untouched.
  EXPECT_EQ(store->count_samples(kept), 50);
  EXPECT_EQ(store->list_events(kept, 10, "").value().events.size(), 1u);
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
  EXPECT_TRUE(store->list_events(nope, 10, "").value().events.empty());
  EXPECT_TRUE(store->list_events(nope, 10, "").ok());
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
  EXPECT_EQ(store->list_runs(10, "").problem().detail, "database error");
  EXPECT_EQ(store->list_runs(10, "").problem().kind, Problem::Kind::unavailable);
  EXPECT_GE(store->error_count(), 5u);
  EXPECT_EQ(lines.size(), store->error_count());
}

}  // namespace
}  // namespace agv
