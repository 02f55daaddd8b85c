// Run store throughput: batched sample writes (what SampleWriter commits per second), the cost
// of enqueue() on the simulation thread, autocommit inserts for comparison, and streaming reads.
#include <benchmark/benchmark.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <filesystem>
#include <random>

#include "server/store/run_store.hpp"
#include "tests/server/store/sample_rows.hpp"

namespace agv {
namespace {

namespace fs = std::filesystem;

class TempDb {
 public:
  explicit TempDb(const std::string& tag) {
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("agv_bench_" + tag + "_" + std::to_string(rd()));
    fs::create_directories(dir_);
    path_ = (dir_ / "agv.db").string();
    std::string error;
    StoreOptions o;
    store_ = RunStore::open(path_, &error, o);
    if (!store_) throw std::runtime_error(error);
    NewRun nr;
    nr.config = {{"bench", tag}};
    run_id_ = store_->create_run(nr).run.id;
  }
  ~TempDb() {
    store_.reset();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  TempDb(const TempDb&) = delete;
  TempDb& operator=(const TempDb&) = delete;

  const std::string& path() const { return path_; }
  const std::string& run_id() const { return run_id_; }
  RunStore& store() { return *store_; }

 private:
  fs::path dir_;
  std::string path_;
  std::string run_id_;
  std::unique_ptr<RunStore> store_;
};

SampleRow bench_sample(const std::string& run_id, int vehicle, long step) {
  static const char* kVehicles[] = {"leader", "f1", "f2"};
  return test::full_sample(run_id, kVehicles[vehicle % 3],
                           static_cast<double>(step) / 20.0);  // 20 Hz
}

/// A sample writer on `db`; null, with the benchmark skipped and the reason given, if it cannot
/// start.
std::unique_ptr<SampleWriter> start_writer(const TempDb& db, benchmark::State& state) {
  std::string error;
  auto writer = SampleWriter::start(db.path(), &error);
  if (!writer) state.SkipWithError(error.c_str());
  return writer;
}

// Samples committed per second: enqueue a 3-vehicle, 20 Hz stream and flush; everything counted
// is on disk (WAL, synchronous=NORMAL) when an iteration ends.
void BM_RunStore_WriterCommit(benchmark::State& state) {
  TempDb db("writer");
  const auto writer = start_writer(db, state);
  if (!writer) return;
  const long rows = state.range(0);
  long step = 0;
  for (auto _ : state) {
    for (long i = 0; i < rows; ++i)
      writer->enqueue(bench_sample(db.run_id(), static_cast<int>(i % 3), step + i / 3));
    step += rows / 3;
    if (!writer->flush()) state.SkipWithError("flush timed out");
  }
  const WriterStats s = writer->stats();
  state.SetItemsProcessed(static_cast<std::int64_t>(s.samples_written));
  state.counters["dropped"] = static_cast<double>(s.samples_dropped);
  state.counters["failed"] = static_cast<double>(s.rows_failed);
  state.counters["rows_per_batch"] =
      s.batches ? static_cast<double>(s.samples_written) / static_cast<double>(s.batches) : 0.0;
}
BENCHMARK(BM_RunStore_WriterCommit)->Arg(30'000)->Unit(benchmark::kMillisecond)->UseRealTime();

// What the simulation thread pays per sample: enqueue() only (the writer commits concurrently;
// the queue is drained between timed rounds so nothing is dropped).
void BM_RunStore_Enqueue(benchmark::State& state) {
  TempDb db("enqueue");
  const auto writer = start_writer(db, state);
  if (!writer) return;
  const SampleRow proto = bench_sample(db.run_id(), 0, 0);
  long n = 0;
  for (auto _ : state) {
    SampleRow s = proto;  // the caller builds a row per step anyway; its copy is part of the cost
    s.t_s = static_cast<double>(n) / 20.0;
    benchmark::DoNotOptimize(writer->enqueue(std::move(s)));
    if (++n % 30'000 == 0) {
      state.PauseTiming();
      writer->flush();
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["dropped"] = static_cast<double>(writer->stats().samples_dropped);
}
BENCHMARK(BM_RunStore_Enqueue);

// For comparison: one transaction per row (what the writer avoids).
void BM_RunStore_AutocommitInsert(benchmark::State& state) {
  TempDb db("autocommit");
  SQLite::Database conn(db.path(), SQLite::OPEN_READWRITE);
  conn.exec("PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;");
  SQLite::Statement ins(
      conn,
      "INSERT INTO samples (run_id, t_s, vehicle_id, x_m, y_m, theta_rad, v_mps, "
      "omega_radps, wheel_right_radps, wheel_left_radps, vfh_target_rad, "
      "vfh_steering_rad, repulsion_x, repulsion_y, repulsion_magnitude, "
      "formation_error_m, slot_x_m, slot_y_m, nearest_obstacle_m, mode) VALUES "
      "(?, ?, ?, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 'track')");
  long n = 0;
  for (auto _ : state) {
    ins.bind(1, db.run_id());
    ins.bind(2, static_cast<double>(n++) / 20.0);
    ins.bind(3, "leader");
    ins.exec();
    ins.reset();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RunStore_AutocommitInsert);

// Streaming reads over 100,000 stored samples (3 vehicles at 20 Hz, ~1,667 s of simulation).
struct ReadFixture {
  TempDb db{"read"};
  static constexpr long kRows = 100'000;
  ReadFixture() {
    std::string error;
    auto writer = SampleWriter::start(db.path(), &error);
    if (!writer) throw std::runtime_error(error);
    for (long i = 0; i < kRows; ++i) {
      while (!writer->enqueue(bench_sample(db.run_id(), static_cast<int>(i % 3), i / 3))) {
        writer->flush();
      }
    }
    writer->flush();
  }
};
ReadFixture& read_fixture() {
  static ReadFixture f;
  return f;
}

// range(0): 0 = all rows, 1 = one vehicle, 2 = all vehicles decimated 20 Hz → 5 Hz.
void BM_RunStore_ForEachSample(benchmark::State& state) {
  ReadFixture& f = read_fixture();
  SampleQuery q;
  q.run_id = f.db.run_id();
  if (state.range(0) == 1) q.vehicle_id = "f1";
  if (state.range(0) == 2) q.max_rate_hz = 5.0;
  std::int64_t delivered = 0;
  std::int64_t scanned = 0;
  for (auto _ : state) {
    double sum = 0.0;
    f.db.store().for_each_sample(q, [&](const SampleRow& r) {
      sum += r.x_m;
      ++delivered;
      return true;
    });
    benchmark::DoNotOptimize(sum);
    scanned += state.range(0) == 1 ? ReadFixture::kRows / 3 : ReadFixture::kRows;
  }
  state.SetItemsProcessed(scanned);  // rows read from the file per second
  state.counters["delivered_per_pass"] =
      static_cast<double>(delivered) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RunStore_ForEachSample)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace agv
