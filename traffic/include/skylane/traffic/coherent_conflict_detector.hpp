#pragma once
// Conflict detection for the consecutive ticks of one fleet (sim::ConflictStage), with the same
// output as GridConflictDetector and BruteForceConflictDetector bit for bit (conflict set, order
// (slot_a, slot_b) and geometry), but most ticks without a broadphase: a Verlet list with a skin
// over straight-line trajectories in absolute time.
//
// At a rebuild (time t_ref) every UAV's trajectory p + v (tau - t_ref) is stored, and the
// candidate pairs are those whose stored trajectories come within the protected zone inflated by
// two skins (rpz + 2 skin, hpz + 2 skin, plus a rounding margin) at some tau in
// [t_ref, t_ref + rebuild_s + lookahead] (GridConflictDetector with that zone and look-ahead).
// At a later tick t <= t_ref + rebuild_s each UAV's current extrapolation p(t) + v(t) (tau - t)
// over [t, t + lookahead] is compared with its stored one: their difference is linear in tau, so
// its largest horizontal and vertical size is at one of the two ends, an exact O(1) test per UAV.
// While every UAV is within `skin` of its stored trajectory, every pair that the narrow phase
// can accept now is a candidate, so the exact narrow phase over the candidates alone gives the
// full output. No model bound is assumed: a UAV outside its skin (a turn, an avoidance
// manoeuvre, a crash impulse, a teleport), a new slot (departure) or a slot that moved (swap-
// remove when a UAV leaves) is repaired locally: its pairs are dropped, its stored trajectory is
// reset to the current one, and it is queried against every other UAV's stored trajectory with
// the same inflated test (a slice grid of the rebuild's trajectories plus the UAVs repaired since).
// Slots are matched between ticks by TrafficView::ids (unique per view); the candidate lists are
// kept in slot space, sorted, so the output needs no sort. A full rebuild happens every
// rebuild_s, when more than repair_fraction of the UAVs need a repair, when time goes backwards,
// or when ids are not usable (then the tick is detected statelessly by a GridConflictDetector).
#include <cstdint>
#include <span>
#include <vector>

#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/traffic_spec.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::traffic {

struct CoherentOptions {
  // The rebuilds' grid (GridOptions::pool / threads also serve the per-tick loops, scan_lanes
  // caps the narrow phase's width). The output does not depend on any of these.
  GridOptions grid;
  double skin_m = 2.0;     // allowed deviation of a UAV from its stored trajectory (m, > 0)
  // A repaired UAV's skin grows fourfold per repair up to this (m; turning UAVs then need fewer
  // repairs); back to skin_m at each rebuild.
  double max_skin_m = 16.0;
  double rebuild_s = 2.0;  // sim time between full rebuilds (s, > 0)
  // More UAVs to repair in one tick than this fraction of those present: a full rebuild instead.
  double repair_fraction = 0.125;
};

class CoherentConflictDetector {
 public:
  explicit CoherentConflictDetector(SeparationSpec sep, CoherentOptions opt = {});
  ~CoherentConflictDetector();

  // The conflicts of the view at sim time t_s (s, non-decreasing between calls of one fleet; a
  // decrease or a jump past the rebuild period only costs a rebuild). Same definition and order
  // as GridConflictDetector::detect(). The span stays valid until the next call.
  std::span<const Conflict> detect(const TrafficView& traffic, double t_s);

  struct Stats {
    std::size_t present = 0;     // slots taking part this call
    std::size_t candidates = 0;  // candidate pairs (slot_a < slot_b) evaluated this call
    std::size_t repaired = 0;    // UAVs repaired this call (new, moved away from their skin)
    bool rebuilt = false;        // this call was a full rebuild
    std::size_t rebuilds = 0, repairs = 0, calls = 0;  // totals since construction
  };
  const Stats& stats() const { return stats_; }
  // The workers (null without threads), for the caller's next stage (the event merge).
  WorkerPool* pool() const { return rebuild_.pool(); }

 private:
  struct Stored {  // a UAV's stored trajectory: position at t_ref_ (m), velocity (m/s), skin (m)
    double q[3], v[3];
    double skin = 0;  // 0: not stored yet (a new UAV)
  };
  struct Share {  // one worker's scratch and findings in the narrow phase
    std::vector<double> rel[6];         // (batch + 4) relative states
    std::vector<std::uint64_t> cand;    // (batch) their (slot_a << 32) | slot_b
    std::vector<std::uint32_t> ok;      // (batch) narrow-phase flags
    std::vector<std::uint64_t> keys;    // accepted pairs, in (slot_a, slot_b) order
    std::size_t n_keys = 0, candidates = 0;
    std::vector<std::uint32_t> list;   // the skin check's slots to repair
    std::size_t present = 0;
    std::vector<std::uint32_t> mark;   // (handles) query stamps (dedupe)
    std::uint32_t mark_stamp = 0;
    std::vector<std::uint64_t> found;  // (slot_x << 32 | slot_j) pairs found by the repairs
  };
  // Matches this view's slots to the handles by id and remaps the lists; false: ids unusable.
  bool reconcile(const TrafficView& t);
  // false: ids unusable (too large, or repeated), the state is dropped.
  bool full_rebuild(const TrafficView& t, double t_s);
  void build_query_grid();
  void slice_boxes(std::uint32_t h, double start_s, float* box) const;
  // Checks every skin and repairs; false: too many to repair (a full rebuild is due).
  bool repair(const TrafficView& t, double t_s);
  void flush(Share& sh, std::uint32_t n) const;
  bool inflated_pair(std::uint32_t hx, std::uint32_t hj, double t_s) const;
  std::span<const Conflict> narrow(const TrafficView& t);

  SeparationSpec sep_;
  CoherentOptions opt_;
  GridConflictDetector rebuild_;    // inflated zone, look-ahead + rebuild period
  GridConflictDetector stateless_;  // the fallback for views whose ids are unusable
  int lanes_ = 1;
  double rpz_i_ = 0, hpz_i_ = 0, window_s_ = 0;  // the inflated zone and the stored window
  bool valid_ = false;                           // a rebuild's state is held
  double t_ref_ = 0, t_exp_ = 0;                 // last rebuild's time, and when it expires
  Stats stats_;

  // Handles: one per present UAV, stable while it stays present (slots move, handles do not).
  static constexpr std::uint32_t kNone = 0xffffffffu;
  std::vector<Stored> stored_;           // (handles)
  std::vector<std::uint32_t> h_slot_;    // (handles) current slot, kNone when gone
  std::vector<std::uint32_t> h_id_;      // (handles) the UAV id
  std::vector<std::uint8_t> h_moved_;    // (handles) stored trajectory reset since the rebuild
  std::vector<std::uint32_t> h_of_id_;   // (ids) handle, kNone
  std::vector<std::uint32_t> slot_h_;    // (n) handle of each slot this tick, kNone: not present
  std::vector<std::uint32_t> seen_;      // (handles) stamp of the last call that saw the handle
  std::uint32_t stamp_ = 0;
  std::vector<std::vector<std::uint32_t>> nbr_, nbr_next_;  // (n) sorted candidate partner slots
  std::vector<std::uint32_t> slot_mark_;  // (n) stamps (lists to remap, slots being repaired)
  std::vector<std::uint32_t> prev_slot_h_, fwd_, touched_, fresh_, repair_;

  // Query grid over the stored trajectories of the rebuild, K slices of window_s_ / K.
  static constexpr int kSlices = 4;
  std::vector<float> box_;             // (handles x K x 6) slice boxes, grid frame
  std::vector<std::uint32_t> begin_;   // (K x volume + 1) CSR
  std::vector<std::uint32_t> entry_;   // handles
  std::vector<float> entry_box_;       // (entries x 6) their boxes in the entry's slice
  std::vector<std::uint32_t> moved_;   // handles repaired since the rebuild (tested directly)
  std::size_t nx_ = 0, ny_ = 0, nz_ = 0;
  double lo_[3] = {0, 0, 0};
  float inv_h_ = 0, inv_v_ = 0;

  std::vector<Share> shares_;
  std::vector<Conflict> out_;
};

}  // namespace skylane::traffic
