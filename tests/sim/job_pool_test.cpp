#include "skylane/sim/job_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

namespace {

TEST(JobPool, CountIsBoundedByWorkAndDefaultsToTheCores) {
  EXPECT_EQ(skylane::sim::job_count(4, 0), 0);
  EXPECT_EQ(skylane::sim::job_count(4, 2), 2);
  EXPECT_EQ(skylane::sim::job_count(3, 100), 3);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(skylane::sim::job_count(0, 1000), std::min(cores, 1000));
}

TEST(JobPool, EveryIndexRunsExactlyOnce) {
  for (int jobs : {1, 2, 3}) {
    std::vector<std::atomic<int>> hits(50);
    std::mutex m;
    std::set<std::thread::id> threads;
    skylane::sim::run_jobs(hits.size(), jobs, [&](std::size_t i) {
      hits[i].fetch_add(1);
      const std::lock_guard<std::mutex> lock(m);
      threads.insert(std::this_thread::get_id());
    });
    for (std::size_t i = 0; i < hits.size(); ++i) EXPECT_EQ(hits[i].load(), 1) << i;
    EXPECT_LE(threads.size(), static_cast<std::size_t>(jobs));
  }
}

TEST(JobPool, AThrowingJobDoesNotStopTheOthersAndIsRethrown) {
  std::atomic<int> done{0};
  EXPECT_THROW(skylane::sim::run_jobs(10, 2,
                                      [&](std::size_t i) {
                                        if (i == 3) throw std::runtime_error("job 3");
                                        done.fetch_add(1);
                                      }),
               std::runtime_error);
  EXPECT_EQ(done.load(), 9);
}

}  // namespace
