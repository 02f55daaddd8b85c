#pragma once
// The run store tests' fixture: a fresh database file per test in its own temporary folder, a
// quiet store, a writer whose log lines are kept, and small row builders.
#include <gtest/gtest.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "server/store/run_store.hpp"
#include "tests/server/store/sample_rows.hpp"

namespace agv::test {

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
inline SampleQuery sq(std::string run_id, std::optional<std::string> vehicle_id = std::nullopt,
                      std::optional<double> from_s = std::nullopt,
                      std::optional<double> to_s = std::nullopt, double max_rate_hz = 0.0) {
  return SampleQuery{std::move(run_id), std::move(vehicle_id), from_s, to_s, max_rate_hz};
}

inline int known_version() { return embedded_migrations().back().number; }

}  // namespace agv::test
