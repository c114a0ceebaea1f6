// A parallel loop over independent items, for the offline stages (per-view SIFT, per-pair matching
// and refinement): items are handed out one at a time from a shared counter, so uneven items balance.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace ptzmr {

// Runs body(k) for every k in [0, count) on up to num_threads threads (0 = hardware concurrency; the
// calling thread is one of them). The first exception a body throws stops the handing out of further
// items and is rethrown here once every thread has finished.
template <typename Body> void ParallelFor(std::size_t count, int num_threads, const Body& body) {
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto worker = [&] {
    try {
      for (std::size_t k = next++; k < count; k = next++)
        body(k);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure)
        failure = std::current_exception();
      next = count;
    }
  };
  const std::size_t hardware = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t wanted = num_threads > 0 ? static_cast<std::size_t>(num_threads) : hardware;
  std::vector<std::thread> threads;
  for (std::size_t t = 1; t < std::min(wanted, count); ++t)
    threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads)
    t.join();
  if (failure)
    std::rethrow_exception(failure);
}

} // namespace ptzmr
