// SampleCursor: batches continue exactly after the last row read, also when many rows share one
// t_s across a batch boundary, and end once every row has been read.
#include "server/store/sample_cursor.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

namespace agv {
namespace {

namespace fs = std::filesystem;

TEST(SampleCursor, BatchesReadEveryRowOnceInOrder) {
  std::random_device rd;
  const fs::path dir = fs::temp_directory_path() / ("agv_cursor_" + std::to_string(rd()));
  fs::create_directories(dir);
  const std::string path = (dir / "agv.db").string();
  std::string error;
  StoreOptions quiet;
  quiet.log = [](const std::string&) {};
  auto store = RunStore::open(path, &error, quiet);
  ASSERT_TRUE(store) << error;
  NewRun run;
  run.config = {{"seed", 1}};
  const std::string id = store->create_run(run).run.id;
  {
    WriterOptions wo;
    wo.log = [](const std::string&) {};
    auto writer = SampleWriter::start(path, &error, wo);
    ASSERT_TRUE(writer) << error;
    // 7 vehicles per step, so batches of 3 and 5 rows cut through steps.
    for (int step = 0; step < 30; ++step)
      for (int v = 0; v < 7; ++v) {
        SampleRow s;
        s.run_id = id;
        s.t_s = step * 0.05;
        s.vehicle_id = "v" + std::to_string(v);
        s.x_m = step * 100 + v;  // identifies the row
        s.mode = "track";
        ASSERT_TRUE(writer->enqueue(s));
      }
    ASSERT_TRUE(writer->flush());
  }
  for (std::size_t batch : {1u, 3u, 5u, 7u, 500u}) {
    SampleQuery q;
    q.run_id = id;
    SampleCursor cursor(*store, q);
    std::vector<double> seen;
    int batches = 0;
    while (!cursor.done()) {
      ASSERT_TRUE(cursor.next_batch(batch, [&](const SampleRow& r) {
        seen.push_back(r.x_m);
        return true;
      }));
      ASSERT_LT(++batches, 1000);
    }
    ASSERT_EQ(seen.size(), 210u) << "batch " << batch;
    for (std::size_t k = 0; k < seen.size(); ++k)
      EXPECT_EQ(seen[k], static_cast<double>((k / 7) * 100 + k % 7)) << "batch " << batch;
  }
  store.reset();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace agv
