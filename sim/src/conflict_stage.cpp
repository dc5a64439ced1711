#include "skylane/sim/conflict_stage.hpp"

namespace skylane::sim {

namespace {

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
  const auto conflicts = detector_.detect({v.pos_m, v.vel_mps, v.ids, {}});
  tracker_.update(v.t_s, conflicts, phase_, detector_.pool());
  return conflicts;
}

}  // namespace skylane::sim
