#pragma once
// A small persistent pool for the per-tick parallel loops (the conflict detector's pair scan, the
// simulator's controller and force loops): size() - 1 worker threads sleep between calls, the
// calling thread is worker 0. run(f) calls f(k) once for every k in [0, size()) and returns when
// all are done: f(0) on the calling thread, f(k) on worker thread k, or on the calling thread
// after f(0) when worker k has not started it by then (so f(k) must not wait for another share).
// Callers give share k a fixed part of the work (contiguous slots or cells) and merge the shares
// in k order, so results never depend on scheduling or on the thread count.
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace skylane::traffic {

class WorkerPool {
 public:
  explicit WorkerPool(int threads);  // threads < 1 is taken as 1 (no worker thread)
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Not reentrant; one caller at a time. An exception thrown by f terminates (f must not throw).
  void run(const std::function<void(int)>& f);

  // Splits [0, n) into contiguous shares and calls f(k, begin, end) for share k: one share per
  // worker when every share gets at least min_share items (or pool is null / single), else one
  // share f(0, 0, n) on this thread. Returns the number of shares used (callers merge per-share
  // outputs in share order).
  static int for_shares(WorkerPool* pool, std::size_t n, std::size_t min_share,
                        const std::function<void(int, std::size_t, std::size_t)>& f);

 private:
  void loop(int k);

  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* job_ = nullptr;
  std::size_t generation_ = 0;
  std::vector<std::size_t> claimed_;  // (size()) the last generation whose share k was started
  int running_ = 0;                   // shares started by workers and not finished
  bool stop_ = false;
};

}  // namespace skylane::traffic
