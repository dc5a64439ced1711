#include "skylane/traffic/worker_pool.hpp"

#include <algorithm>

namespace skylane::traffic {

WorkerPool::WorkerPool(int threads) : claimed_(static_cast<std::size_t>(std::max(threads, 1)), 0) {
  for (int k = 1; k < threads; ++k) workers_.emplace_back([this, k] { loop(k); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void WorkerPool::run(const std::function<void(int)>& f) {
  if (workers_.empty()) {
    f(0);
    return;
  }
  std::size_t gen = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_ = &f;
    gen = ++generation_;
  }
  wake_.notify_all();
  f(0);
  // The shares no worker has started yet are run here: a worker that is slow to wake (the other
  // core busy) then costs nothing, instead of holding up the call until it is scheduled.
  const int parts = size();
  for (int k = 1; k < parts; ++k) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (claimed_[static_cast<std::size_t>(k)] == gen) continue;  // a worker has it
      claimed_[static_cast<std::size_t>(k)] = gen;
    }
    f(k);
  }
  std::unique_lock<std::mutex> lock(mu_);
  done_.wait(lock, [this] { return running_ == 0; });
  job_ = nullptr;
}

int WorkerPool::for_shares(WorkerPool* pool, std::size_t n, std::size_t min_share,
                           const std::function<void(int, std::size_t, std::size_t)>& f) {
  const int parts = pool ? pool->size() : 1;
  if (parts < 2 || n < min_share * static_cast<std::size_t>(parts)) {
    f(0, 0, n);
    return 1;
  }
  const auto p = static_cast<std::size_t>(parts);
  pool->run([&](int k) {
    const auto i = static_cast<std::size_t>(k);
    f(k, n * i / p, n * (i + 1) / p);
  });
  return parts;
}

void WorkerPool::loop(int k) {
  std::size_t seen = 0;
  const auto mine = static_cast<std::size_t>(k);
  for (;;) {
    const std::function<void(int)>* job = nullptr;
    {
      std::unique_lock<std::mutex> lock(mu_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      if (claimed_[mine] == seen) continue;  // the caller ran share k already
      claimed_[mine] = seen;
      ++running_;
      job = job_;
    }
    (*job)(k);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--running_ == 0) done_.notify_one();
    }
  }
}

}  // namespace skylane::traffic
