#pragma once
// A small fixed pool of threads for the simulator's per-vehicle loops (sim/parallel_step.cpp).
// Work is handed out in blocks of a fixed size, in any order to any thread: a loop that writes
// only its own vehicles' results (and its thread's scratch) gives the same bits whatever the
// thread count, which is what keeps the state hash independent of it (docs/algorithms.md
// "Parallel stepping").
#include <atomic>
#include <barrier>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace agv {

class WorkerPool {
 public:
  /// `threads` in all, the caller's included (0 = std::thread::hardware_concurrency()); 1 runs
  /// every loop on the caller and starts no thread.
  explicit WorkerPool(unsigned threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  unsigned size() const { return threads_; }
  /// Calls body(begin, end, worker) for blocks [begin, end) of [0, n), `block` long (the last
  /// shorter); worker in [0, size()) names the thread, for its scratch. Returns when every block
  /// is done. An exception of a body is rethrown here (the first one; the other blocks still
  /// run). Not reentrant: one loop at a time.
  void for_blocks(std::size_t n, std::size_t block,
                  const std::function<void(std::size_t, std::size_t, unsigned)>& body);

 private:
  void work(unsigned worker);
  void run_blocks(unsigned worker);

  unsigned threads_;
  std::barrier<> start_, done_;
  const std::function<void(std::size_t, std::size_t, unsigned)>* body_ = nullptr;
  std::size_t n_ = 0, block_ = 1;
  std::atomic<std::size_t> next_{0};
  std::atomic<bool> stop_{false};
  std::mutex error_mutex_;
  std::exception_ptr error_;
  std::vector<std::jthread> workers_;
};

}  // namespace agv
