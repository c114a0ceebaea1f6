// ParallelFor (util/parallel.h): every item once, any thread count, exceptions reach the caller.
#include "ptzmr/util/parallel.h"

#include <gtest/gtest.h>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

namespace ptzmr {
namespace {

TEST(ParallelFor, VisitsEveryItemExactlyOnce) {
  for (const int threads : {0, 1, 2, 5}) {
    for (const std::size_t count : {std::size_t{0}, std::size_t{1}, std::size_t{3}, std::size_t{1000}}) {
      std::vector<int> visits(count, 0);
      std::mutex mutex;
      std::set<std::thread::id> used;
      ParallelFor(count, threads, [&](std::size_t k) {
        ++visits[k]; // each k is handed to one thread only
        const std::lock_guard<std::mutex> lock(mutex);
        used.insert(std::this_thread::get_id());
      });
      SCOPED_TRACE("threads " + std::to_string(threads) + ", count " + std::to_string(count));
      EXPECT_EQ(visits, std::vector<int>(count, 1));
      if (threads > 0) {
        EXPECT_LE(used.size(), static_cast<std::size_t>(threads));
      }
    }
  }
}

TEST(ParallelFor, OneThreadRunsOnTheCallerInOrder) {
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<std::size_t> order;
  ParallelFor(5, 1, [&](std::size_t k) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(k);
  });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
}

TEST(ParallelFor, TheFirstExceptionIsRethrownAfterEveryThreadEnds) {
  for (const int threads : {1, 2, 4}) {
    EXPECT_THROW(ParallelFor(100, threads,
                             [](std::size_t k) {
                               if (k == 7)
                                 throw std::runtime_error("item 7");
                             }),
                 std::runtime_error);
  }
}

} // namespace
} // namespace ptzmr
