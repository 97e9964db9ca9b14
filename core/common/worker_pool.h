#pragma once
// A persistent pool of worker threads for batches of independent items (the
// push rollouts of interactive recognition): the threads start once and wait
// between batches, so a call does not pay for thread creation. Each item is
// run with the index of the worker running it, so that a caller can give
// every worker its own state (a physics world, a render scene) and results
// do not depend on which worker ran which item.
#include <algorithm>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace vantage {

class WorkerPool {
 public:
  // `threads` >= 1 workers (the caller's thread is not one of them).
  explicit WorkerPool(int threads) {
    for (int i = 0; i < std::max(1, threads); ++i) workers_.emplace_back([this, i] { Loop(i); });
  }
  ~WorkerPool() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    for (auto& t : workers_) t.join();
  }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()); }

  // Runs fn(worker, item) for every item in [0, n) and returns when all have
  // run. Once `stop` (optional, called between items) returns true, the
  // remaining items are skipped; returns how many ran. One batch at a time
  // (concurrent callers wait for each other).
  int Run(int n, const std::function<void(int worker, int item)>& fn, const std::function<bool()>& stop = {}) {
    std::lock_guard batch(batch_mutex_);
    std::unique_lock lock(mutex_);
    fn_ = &fn;
    stop_ = stop ? &stop : nullptr;
    n_ = n;
    next_ = 0;
    ran_ = 0;
    busy_ = static_cast<int>(workers_.size());
    ++generation_;
    wake_.notify_all();
    done_.wait(lock, [this] { return busy_ == 0; });
    fn_ = nullptr;
    stop_ = nullptr;
    return ran_;
  }

 private:
  void Loop(int worker) {
    std::uint64_t seen = 0;
    std::unique_lock lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return quit_ || generation_ != seen; });
      if (quit_) return;
      seen = generation_;
      for (;;) {
        if (next_ >= n_ || (stop_ && (*stop_)())) break;
        const int item = next_++;
        lock.unlock();
        (*fn_)(worker, item);
        lock.lock();
        ++ran_;
      }
      if (--busy_ == 0) done_.notify_all();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex batch_mutex_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(int, int)>* fn_ = nullptr;
  const std::function<bool()>* stop_ = nullptr;
  int n_ = 0, next_ = 0, ran_ = 0, busy_ = 0;
  std::uint64_t generation_ = 0;
  bool quit_ = false;
};

}  // namespace vantage
