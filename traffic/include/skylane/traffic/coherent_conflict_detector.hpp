#pragma once
// Conflict detection for the consecutive ticks of one fleet (sim::ConflictStage), with the same
// output as GridConflictDetector and BruteForceConflictDetector bit for bit (conflict set, order
// (slot_a, slot_b) and geometry), but most ticks without a broadphase: a Verlet list with a skin
// over straight-line trajectories in absolute time.
//
// At a rebuild (time t_ref) every slot's trajectory p + v (tau - t_ref) is stored, and the
// candidate pairs are those whose stored trajectories come within the protected zone inflated by
// two skins (rpz + 2 skin, hpz + 2 skin, plus a rounding margin) at some tau in
// [t_ref, t_ref + rebuild_s + lookahead] (GridConflictDetector with that zone and look-ahead).
// At a later tick t <= t_ref + rebuild_s each slot's current extrapolation p(t) + v(t) (tau - t)
// over [t, t + lookahead] is compared with its stored one: their difference is linear in tau, so
// its largest horizontal and vertical size is at one of the two ends, an exact O(1) test per slot.
// While every slot is within its skin, every pair that the narrow phase can accept now is a
// candidate, so the exact narrow phase over the candidates alone gives the full output. No model
// bound is assumed and the ids are not needed: a slot outside its skin (a turn, an avoidance
// manoeuvre, a crash impulse, a teleport, or another UAV swapped into the slot when one leaves)
// and a slot that became active (a departure) are repaired locally: the stored trajectory is
// reset to the current one (a wider skin after a violation, up to max_skin_m), and the slot is
// queried against every other slot's stored trajectory with the same inflated test (a slice grid
// of the rebuild's trajectories, plus the slots repaired since). Each slot keeps its candidate
// partners of higher slot, sorted, so the output needs no sort; pairs that stopped being
// candidates stay until the next rebuild (they only cost an exact test). A full rebuild happens
// every rebuild_s, when more than repair_fraction of the slots need a repair, or when time goes
// backwards.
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
  double skin_m = 2.0;  // allowed deviation of a UAV from its stored trajectory (m, > 0)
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
    std::size_t candidates = 0;  // candidate pairs evaluated this call
    std::size_t repaired = 0;    // slots repaired this call
    std::size_t scanned = 0;     // query-grid entries the repairs looked at this call
    bool rebuilt = false;        // this call was a full rebuild
    std::size_t rebuilds = 0, repairs = 0, calls = 0;  // totals since construction
  };
  const Stats& stats() const { return stats_; }
  // The workers (null without threads), for the caller's next stage (the event merge).
  WorkerPool* pool() const { return rebuild_.pool(); }

 private:
  struct Stored {  // a slot's stored trajectory: position at t_ref_ (m), velocity (m/s), skin (m)
    double q[3], v[3];
    double skin;
  };
  struct Share {                      // one worker's scratch and findings
    std::vector<double> rel[6];       // (batch + 4) relative states
    std::vector<std::uint64_t> cand;  // (batch) their (slot_a << 32) | slot_b
    std::vector<std::uint32_t> ok;    // (batch) narrow-phase flags
    std::vector<std::uint64_t> keys;  // accepted pairs, in (slot_a, slot_b) order
    std::size_t n_keys = 0, candidates = 0;
    std::vector<std::uint32_t> fresh, off_skin;  // the skin check's slots to repair
    std::size_t present = 0;
    std::size_t scanned = 0;
    std::vector<std::uint32_t> mark;  // (n) query stamps (dedupe)
    std::uint32_t mark_stamp = 0;
    std::vector<std::uint64_t> found;  // (slot_x << 32 | slot_j) pairs found by the repairs
  };
  void full_rebuild(const TrafficView& t, double t_s);
  void build_query_grid();
  void slice_boxes(std::uint32_t s, double start_s, float* box);
  // Checks every skin and repairs; false: too many to repair (a full rebuild is due).
  bool repair(const TrafficView& t, double t_s);
  bool inflated_pair(std::uint32_t x, std::uint32_t j, double t_s) const;
  void flush(Share& sh, std::uint32_t n) const;
  std::span<const Conflict> narrow(const TrafficView& t);

  SeparationSpec sep_;
  CoherentOptions opt_;
  GridConflictDetector rebuild_;  // inflated zone, look-ahead + rebuild period
  int lanes_ = 1;
  double window_s_ = 0;           // the stored window, from t_ref_
  bool valid_ = false;            // a rebuild's state is held
  double t_ref_ = 0, t_exp_ = 0;  // last rebuild's time, and when it expires
  Stats stats_;

  std::vector<Stored> stored_;                  // (n)
  std::vector<std::uint8_t> present_;           // (n) taking part this call
  std::vector<std::uint8_t> dirty_;             // (n) stored trajectory reset since the rebuild
  std::vector<double> state_;                   // (n x 8) this call's px, py, pz, vx, vy, vz
  std::vector<std::vector<std::uint32_t>> up_;  // (n) sorted candidate partners of higher slot
  std::vector<std::uint32_t> repair_, moved_;   // slots repaired this call / since the rebuild
  std::vector<std::uint32_t> slot_mark_;        // (n) stamps of the slots being repaired
  std::uint32_t stamp_ = 0;

  // Query grid over the stored trajectories of the rebuild, K slices of window_s_ / K.
  static constexpr int kSlices = 4;
  std::vector<float> box_;            // (n x K x 6) slice boxes, grid frame
  std::vector<float> span_box_;       // (n x 6) the union of each slot's slice boxes
  std::vector<std::uint32_t> begin_;  // (K x volume + 1) CSR
  std::vector<std::uint32_t> entry_;  // slots
  std::vector<float> entry_box_;      // (entries x 6) their boxes in the entry's slice
  std::size_t nx_ = 0, ny_ = 0, nz_ = 0;
  double lo_[3] = {0, 0, 0};
  float inv_h_ = 0, inv_v_ = 0;

  std::vector<Share> shares_;
  std::vector<Conflict> out_;
};

}  // namespace skylane::traffic
