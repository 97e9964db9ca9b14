#pragma once
// A parallel loop over [0, n): up to `threads` threads (the caller is one of
// them) take the next index from a shared counter, so uneven items balance.
// fn must be safe to call concurrently for different indices.

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace vantage {

template <typename Fn>
void ParallelFor(int n, int threads, Fn&& fn) {
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) fn(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

}  // namespace vantage
