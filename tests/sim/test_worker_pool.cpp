#include "sim/worker_pool.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

namespace agv {
namespace {

TEST(WorkerPool, EveryIndexOnceInBlocksOfTheGivenSize) {
  for (unsigned threads : {1u, 2u, 4u}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.size(), threads);
    for (std::size_t n : {0u, 1u, 15u, 16u, 17u, 1000u}) {
      std::vector<int> seen(n, 0);
      std::vector<std::uint8_t> worker_ok(n, 0);
      pool.for_blocks(n, 16, [&](std::size_t b, std::size_t e, unsigned w) {
        EXPECT_EQ(b % 16, 0u);
        EXPECT_EQ(e, std::min(n, b + 16));
        for (std::size_t i = b; i < e; ++i) {
          ++seen[i];  // each index belongs to one block: no two threads write it
          worker_ok[i] = w < threads ? 1 : 0;
        }
      });
      EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; }))
          << threads << " threads, n " << n;
      EXPECT_TRUE(std::all_of(worker_ok.begin(), worker_ok.end(), [](auto c) { return c == 1; }));
    }
  }
}

TEST(WorkerPool, UsesItsThreadsAndIsReusable) {
  WorkerPool pool(2);
  std::atomic<int> on_other{0};
  const auto caller = std::this_thread::get_id();
  for (int round = 0; round < 50; ++round)
    pool.for_blocks(64, 1, [&](std::size_t, std::size_t, unsigned w) {
      if (w != 0) {
        EXPECT_NE(std::this_thread::get_id(), caller);
        ++on_other;
      }
      // Long enough that the second thread gets some blocks.
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    });
  EXPECT_GT(on_other.load(), 0);
}

TEST(WorkerPool, RethrowsABodysExceptionAndStaysUsable) {
  for (unsigned threads : {1u, 3u}) {
    WorkerPool pool(threads);
    EXPECT_THROW(pool.for_blocks(100, 10,
                                 [](std::size_t b, std::size_t, unsigned) {
                                   if (b == 50) throw std::runtime_error("block 50");
                                 }),
                 std::runtime_error);
    std::atomic<int> blocks{0};
    pool.for_blocks(100, 10, [&](std::size_t, std::size_t, unsigned) { ++blocks; });
    EXPECT_EQ(blocks.load(), 10);
  }
}

TEST(WorkerPool, ZeroMeansEveryCore) {
  const WorkerPool pool(0);
  EXPECT_EQ(pool.size(), std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace
}  // namespace agv
