// kill -9 in the middle of each kind of write leaves nothing half-stored. A forked child writes
// one kind of record in a loop (a run with its vehicles, a mission saved then renamed, a
// scenario PUT, a site map, a batch of samples); the parent waits until some are committed,
// kills the child with SIGKILL at a varying moment, reopens the database and checks that it
// passes PRAGMA integrity_check and that every record it holds is whole. Each kind's invariant
// is one that a torn write would break (a run without all its vehicles, a mission whose name
// and definition come from different saves, a sample count that is not whole batches).
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <functional>
#include <string>
#include <thread>

#include "server/store/run_store.hpp"
#include "tests/server/store/run_store_fixture.hpp"

namespace agv {
namespace {

using namespace test;  // the fixture and its row builders
using json = nlohmann::json;

constexpr int kVehiclesPerRun = 3;
constexpr int kBatchRows = 500;
constexpr int kRounds = 4;  // kills per kind, each on the database the previous one left

/// Padding that makes each write span several pages, so that a kill can land inside it.
std::string pad() { return std::string(12'000, 'p'); }

class StoreCrashTest : public RunStoreTest {
 protected:
  // The writers, each run in a forked child until it is killed.
  [[noreturn]] static void write_runs(const std::string& path) {
    auto store = RunStore::open(path, nullptr, quiet());
    for (int i = 0;; ++i) {
      NewRun r;
      r.config = {{"i", i}, {"pad", pad()}};
      for (int v = 0; v < kVehiclesPerRun; ++v)
        r.vehicles.push_back({"agv" + std::to_string(v), v == 0 ? "leader" : "follower", "sim"});
      (void)store->create_run(r);
    }
  }

  [[noreturn]] static void write_missions(const std::string& path) {
    auto store = RunStore::open(path, nullptr, quiet());
    for (int i = 0;; ++i) {
      const auto m = store->create_mission("m" + std::to_string(i), {{"i", i}, {"pad", pad()}});
      if (m)
        (void)store->update_mission(m->id, "u" + std::to_string(i),
                                    {{"i", i}, {"updated", true}, {"pad", pad()}});
    }
  }

  [[noreturn]] static void write_scenarios(const std::string& path) {
    auto store = RunStore::open(path, nullptr, quiet());
    for (int i = 0;; ++i) {
      const std::string name = "s" + std::to_string(i % 7);
      (void)store->put_scenario(name, {{"name", name}, {"i", i}, {"pad", pad()}});
    }
  }

  [[noreturn]] static void write_maps(const std::string& path) {
    auto store = RunStore::open(path, nullptr, quiet());
    for (int i = 0;; ++i) {
      MapRecord m;
      m.name = "map" + std::to_string(i % 5);
      m.width = 100 + i % 50;
      m.height = 200;
      m.yaml = "resolution: 0.05\n";
      m.image.assign(static_cast<std::size_t>(m.width * m.height), static_cast<std::uint8_t>(i));
      m.resolution_m = 0.05;
      (void)store->put_map(m);
    }
  }

  [[noreturn]] static void write_samples(const std::string& path) {
    auto store = RunStore::open(path, nullptr, quiet());
    const std::string id = store->create_run(new_run()).run.id;
    WriterOptions o;
    o.batch_rows = kBatchRows;
    o.max_batch_delay = std::chrono::milliseconds(60'000);  // only whole batches commit
    o.log = [](const std::string&) {};
    auto writer = SampleWriter::start(path, nullptr, o);
    for (int batch = 0;; ++batch) {
      for (int k = 0; k < kBatchRows; ++k)
        (void)writer->enqueue(full_sample(id, "agv" + std::to_string(k % 3), batch + k * 1e-3));
      (void)writer->flush();
    }
  }

  /// Runs `writer` in a child until `committed` (a count or time that grows with each commit)
  /// grows, then SIGKILLs it after `delay`; false when the child died by itself or never
  /// committed within 20 s.
  bool kill_mid_write(const std::function<void(const std::string&)>& writer,
                      const std::function<std::int64_t()>& committed,
                      std::chrono::milliseconds delay) {
    const std::int64_t before = committed();
    const pid_t child = fork();
    if (child == 0) {
      writer(path_);  // never returns
      _exit(0);
    }
    if (child < 0) return false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (committed() <= before && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    std::this_thread::sleep_for(delay);
    const bool progressed = committed() > before;
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    return progressed && WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  }

  std::int64_t count(const std::string& sql) {
    try {
      return raw_count(sql);
    } catch (const std::exception&) {
      return 0;  // the child has not created the schema yet
    }
  }

  /// After the kills: the store reopens and integrity_check passes.
  void expect_intact() {
    auto store = open_store();
    ASSERT_TRUE(store);
    SQLite::Database db(path_, SQLite::OPEN_READONLY);
    EXPECT_EQ(db.execAndGet("PRAGMA integrity_check").getString(), "ok");
  }

  void crash_rounds(const std::function<void(const std::string&)>& writer,
                    const std::string& committed_sql) {
    for (int round = 0; round < kRounds; ++round) {
      const auto delay = std::chrono::milliseconds(1 + round * 7);
      ASSERT_TRUE(kill_mid_write(
          writer, [&] { return count(committed_sql); }, delay))
          << "round " << round;
    }
    expect_intact();
  }
};

TEST_F(StoreCrashTest, ARunStartIsWholeOrAbsent) {
  crash_rounds(write_runs, "SELECT count(*) FROM runs");
  EXPECT_GE(raw_count("SELECT count(*) FROM runs"), kRounds);
  EXPECT_EQ(raw_count("SELECT count(*) FROM runs WHERE (SELECT count(*) FROM run_vehicles v "
                      "WHERE v.run_id = runs.id) != " +
                      std::to_string(kVehiclesPerRun)),
            0);
  auto store = open_store();
  const Result<RunPage> page = store->list_runs(500, "");
  ASSERT_TRUE(page.ok());
  for (const RunRecord& r : page->runs) {
    EXPECT_EQ(r.vehicles.size(), static_cast<std::size_t>(kVehiclesPerRun)) << r.id;
    EXPECT_EQ(r.config["pad"], pad()) << r.id;
  }
}

TEST_F(StoreCrashTest, AMissionSaveIsWholeOrAbsent) {
  crash_rounds(write_missions, "SELECT count(*) FROM missions");
  auto store = open_store();
  const auto missions = store->list_missions();
  EXPECT_GE(missions.size(), static_cast<std::size_t>(kRounds));
  for (const MissionRecord& m : missions) {
    const int i = m.definition["i"].get<int>();
    const bool updated = m.definition.value("updated", false);
    EXPECT_EQ(m.name, (updated ? "u" : "m") + std::to_string(i)) << m.definition.dump(0);
    EXPECT_EQ(m.definition["pad"], pad());
  }
}

TEST_F(StoreCrashTest, AScenarioPutIsWholeOrAbsent) {
  crash_rounds(write_scenarios, "SELECT coalesce(max(updated_at_ms), 0) FROM scenarios");
  auto store = open_store();
  const auto scenarios = store->list_scenarios();
  EXPECT_GE(scenarios.size(), 1U);
  for (const ScenarioRecord& s : scenarios) {
    EXPECT_EQ(s.definition["name"], s.name);
    EXPECT_EQ(s.definition["pad"], pad());
  }
}

TEST_F(StoreCrashTest, AMapPutIsWholeOrAbsent) {
  crash_rounds(write_maps, "SELECT coalesce(max(updated_at_ms), 0) FROM maps");
  auto store = open_store();
  const auto maps = store->list_maps();
  ASSERT_TRUE(maps.ok());
  EXPECT_GE(maps->size(), 1U);
  for (const MapRecord& listed : *maps) {
    const auto m = store->get_map(listed.name);
    ASSERT_TRUE(m.ok() && m->has_value()) << listed.name;
    const MapRecord& r = **m;
    EXPECT_EQ(r.image.size(), static_cast<std::size_t>(r.width * r.height)) << r.name;
    EXPECT_EQ(r.image.front(), r.image.back()) << r.name;  // one save's bytes throughout
  }
}

TEST_F(StoreCrashTest, ASampleBatchIsWholeOrAbsent) {
  crash_rounds(write_samples, "SELECT count(*) FROM samples");
  const std::int64_t samples = raw_count("SELECT count(*) FROM samples");
  EXPECT_GE(samples, kBatchRows);
  // Each child's run holds whole batches only.
  EXPECT_EQ(raw_count("SELECT count(*) FROM (SELECT run_id FROM samples GROUP BY run_id "
                      "HAVING count(*) % " +
                      std::to_string(kBatchRows) + " != 0)"),
            0);
}

}  // namespace
}  // namespace agv
