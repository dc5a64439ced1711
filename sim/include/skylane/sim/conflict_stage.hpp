#pragma once
// The detection stage of a tick, as the traffic hook runs it (and bench_fleet, without the
// avoidance that follows): the grid conflict detector over the tick's true states, then the
// event tracker's merge of its output, both on one worker pool (the simulation's: see
// Simulation::pool()). Avoidance and the other traffic rules read the returned conflicts.
#include <cstdint>
#include <span>
#include <vector>

#include "skylane/sim/simulation.hpp"
#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/event_tracker.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::sim {

class ConflictStage {
 public:
  // pool: shared workers (not owned, outliving the stage; null: `threads` of the detector's own).
  // The output does not depend on either.
  ConflictStage(const traffic::SeparationSpec& sep, int threads, traffic::WorkerPool* pool);

  // Detects the conflicts among every slot of the view (state-based, see GridConflictDetector)
  // and merges them into the events at v.t_s with the slots' phases. The span is valid until the
  // next call.
  std::span<const traffic::Conflict> run(const TickView& v);

  traffic::EventTracker& tracker() { return tracker_; }
  const traffic::EventTracker& tracker() const { return tracker_; }

  // Time spent in run() so far (s): the detector's part and the event merge's part, as wall
  // time and as the process's CPU time (all threads; steadier than wall time on a loaded
  // machine). A few clock reads per tick, for breakdowns (bench_fleet); nothing steers on them.
  struct Times {
    double detect_s = 0, track_s = 0;
    double detect_cpu_s = 0, track_cpu_s = 0;
  };
  const Times& times() const { return times_; }
  // The detector's broadphase figures of the last run() (bench_fleet's counters).
  const traffic::GridConflictDetector::Stats& detector_stats() const { return detector_.stats(); }

 private:
  traffic::GridConflictDetector detector_;
  traffic::EventTracker tracker_;
  std::vector<std::uint8_t> phase_;  // (n) scratch: the view's phases as the tracker's codes
  Times times_;
};

}  // namespace skylane::sim
