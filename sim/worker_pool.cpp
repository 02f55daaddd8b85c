#include "sim/worker_pool.hpp"

#include <algorithm>
#include <utility>

namespace agv {

namespace {

unsigned resolve(unsigned threads) {
  if (threads != 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace

WorkerPool::WorkerPool(unsigned threads)
    : threads_(resolve(threads)),
      start_(static_cast<std::ptrdiff_t>(threads_)),
      done_(static_cast<std::ptrdiff_t>(threads_)) {
  workers_.reserve(threads_ - 1);
  for (unsigned w = 1; w < threads_; ++w) workers_.emplace_back([this, w] { work(w); });
}

WorkerPool::~WorkerPool() {
  if (workers_.empty()) return;
  stop_.store(true, std::memory_order_relaxed);
  start_.arrive_and_wait();  // the workers see stop_ after the barrier and return
  workers_.clear();          // joins
}

void WorkerPool::work(unsigned worker) {
  for (;;) {
    start_.arrive_and_wait();
    if (stop_.load(std::memory_order_relaxed)) return;
    run_blocks(worker);
    done_.arrive_and_wait();
  }
}

void WorkerPool::run_blocks(unsigned worker) {
  for (;;) {
    const std::size_t b = next_.fetch_add(1, std::memory_order_relaxed);
    const std::size_t begin = b * block_;
    if (begin >= n_) return;
    try {
      (*body_)(begin, std::min(n_, begin + block_), worker);
    } catch (...) {
      const std::lock_guard lock(error_mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }
}

void WorkerPool::for_blocks(std::size_t n, std::size_t block,
                            const std::function<void(std::size_t, std::size_t, unsigned)>& body) {
  if (n == 0) return;
  block = std::max<std::size_t>(block, 1);
  if (workers_.empty() || n <= block) {
    for (std::size_t b = 0; b < n; b += block) body(b, std::min(n, b + block), 0);
    return;
  }
  body_ = &body;
  n_ = n;
  block_ = block;
  next_.store(0, std::memory_order_relaxed);
  error_ = nullptr;
  start_.arrive_and_wait();  // publishes the job (the barrier orders the writes above)
  run_blocks(0);
  done_.arrive_and_wait();
  body_ = nullptr;
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

}  // namespace agv
