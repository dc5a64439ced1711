#include "skylane/traffic/worker_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

using namespace skylane::traffic;

// run() calls every share exactly once and returns only when all are done, whichever thread runs
// them: with near-empty shares the calling thread usually runs the workers' shares itself
// (they have not woken yet); with a slow share 0 the workers run theirs.
TEST(WorkerPool, EveryShareRunsOnceAndIsDoneWhenRunReturns) {
  for (int threads : {2, 3, 4}) {
    SCOPED_TRACE(threads);
    WorkerPool pool(threads);
    const std::thread::id caller = std::this_thread::get_id();
    std::vector<std::atomic<int>> calls(static_cast<std::size_t>(threads));
    std::atomic<int> by_caller{0}, by_worker{0};
    const auto share = [&](int k, bool slow_caller) {
      if (slow_caller && k == 0) std::this_thread::sleep_for(std::chrono::milliseconds(30));
      calls[static_cast<std::size_t>(k)].fetch_add(1);
      if (k > 0) (std::this_thread::get_id() == caller ? by_caller : by_worker).fetch_add(1);
    };
    for (int round = 0; round < 2000; ++round) {
      const bool slow = round % 200 == 0;
      pool.run([&](int k) { share(k, slow); });
      for (int k = 0; k < threads; ++k)
        ASSERT_EQ(calls[static_cast<std::size_t>(k)].load(), round + 1) << "share " << k;
    }
    EXPECT_EQ(by_caller.load() + by_worker.load(), 2000 * (threads - 1));
    EXPECT_GT(by_worker.load(), 0);  // the slow rounds at least
  }
}

// Shares run by the caller for a late worker see the same share index, so per-share outputs
// merge to the same result as on one thread.
TEST(WorkerPool, ForSharesCoversTheRangeOnce) {
  WorkerPool pool(2);
  std::vector<int> hit(100000, 0);
  for (int round = 0; round < 50; ++round) {
    const int parts =
        WorkerPool::for_shares(&pool, hit.size(), 1000, [&](int, std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) ++hit[i];
        });
    EXPECT_EQ(parts, 2);
  }
  for (int h : hit) ASSERT_EQ(h, 50);
}
