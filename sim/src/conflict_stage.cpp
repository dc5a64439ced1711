#include "skylane/sim/conflict_stage.hpp"

#include <chrono>
#include <ctime>

namespace skylane::sim {

namespace {

// CPU time of the whole process (s), every thread.
double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

traffic::GridOptions grid_options(int threads, traffic::WorkerPool* pool) {
  traffic::GridOptions o;
  o.threads = threads;
  o.pool = pool;
  return o;
}

}  // namespace

ConflictStage::ConflictStage(const traffic::SeparationSpec& sep, int threads,
                             traffic::WorkerPool* pool)
    : detector_(sep, grid_options(threads, pool)), tracker_(sep) {}

std::span<const traffic::Conflict> ConflictStage::run(const TickView& v) {
  const std::size_t n = v.ids.size();
  phase_.resize(n);
  for (std::size_t s = 0; s < n; ++s) phase_[s] = static_cast<std::uint8_t>(v.phase[s]);
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const double c0 = process_cpu_s();
  const auto conflicts = detector_.detect({v.pos_m, v.vel_mps, v.ids, {}});
  const auto t1 = Clock::now();
  const double c1 = process_cpu_s();
  tracker_.update(v.t_s, conflicts, phase_, detector_.pool());
  const auto t2 = Clock::now();
  const double c2 = process_cpu_s();
  times_.detect_s += std::chrono::duration<double>(t1 - t0).count();
  times_.track_s += std::chrono::duration<double>(t2 - t1).count();
  times_.detect_cpu_s += c1 - c0;
  times_.track_cpu_s += c2 - c1;
  return conflicts;
}

}  // namespace skylane::sim
