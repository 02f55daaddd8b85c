// Sample writer and sample queries: batching, the full queue, stop, filters and decimation.
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <chrono>
#include <thread>

#include "server/store/run_store.hpp"
#include "tests/server/store/run_store_fixture.hpp"

namespace agv {
namespace {

using namespace test;  // the fixture and its row builders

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
  EXPECT_EQ(store->list_events(id, 10, "").value().events.size(), 1u);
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

}  // namespace
}  // namespace agv
