#pragma once
// State-based conflict detection (BlueSky's definition): every UAV flies straight at its current
// velocity; a pair is in conflict when the predicted intrusion of the protected zone (horizontal
// distance < rpz AND |dz| < hpz at the same time) begins before the look-ahead ends and ends after
// now; a loss of separation (LoS) is an intrusion now. ENU metres, z up, seconds.
//
// Two detectors with identical output: GridConflictDetector (a space-time grid broadphase,
// near-linear in N) and BruteForceConflictDetector (all pairs, the test oracle and the bench
// baseline). Both examine each unordered pair once, with slot i < j, and return the pairs sorted by
// (slot_a, slot_b). Both run the same narrow-phase, evaluate_pair(). With rpz <= 0 or hpz <= 0
// (no zone) both return nothing.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "skylane/traffic/traffic_spec.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::traffic {

// The simulator's struct-of-arrays state, one dense slot per UAV. All spans have the same length.
// A slot takes part only when active[slot] != 0 and its position and velocity are finite.
struct TrafficView {
  std::span<const Eigen::Vector3d> pos_m;    // (n) ENU position
  std::span<const Eigen::Vector3d> vel_mps;  // (n) ENU velocity
  std::span<const std::uint32_t> ids;        // (n) stable UAV ids (copied into the output)
  std::span<const std::uint8_t> active;      // (n) 0 = skip (waiting, landed, crashed); may be
                                             // empty, meaning every slot is active
  std::size_t size() const { return pos_m.size(); }
};

// The predicted intrusion of one pair (b relative to a).
struct PairGeometry {
  double t_in_s = 0;    // start of the predicted intrusion; < 0 when already in LoS, may be -inf
  double t_out_s = 0;   // end of the predicted intrusion; may be +inf (same velocity, inside)
  double tcpa_s = 0;    // time of horizontal closest approach, clamped to [0, lookahead]
  double dcpa_m = 0;    // horizontal distance at tcpa_s
  double dist_h_m = 0;  // horizontal distance now
  double dist_v_m = 0;  // |dz| now
  bool los = false;     // protected zone violated now (dist_h < rpz and dist_v < hpz)
};

struct Conflict {
  std::uint32_t slot_a = 0, slot_b = 0;  // dense slots, slot_a < slot_b
  std::uint32_t id_a = 0, id_b = 0;      // ids[slot_a], ids[slot_b]
  PairGeometry geo;
};

// Protected-zone intrusion interval of two straight-line motions, if it exists. rpz_m > 0,
// hpz_m > 0. Returns std::nullopt when the zones never overlap; the interval is open (touching
// the boundary is not an intrusion). t_in may be -inf and t_out +inf for parallel motion.
struct IntrusionInterval {
  double t_in_s, t_out_s;
};
std::optional<IntrusionInterval> intrusion_interval(const Eigen::Vector3d& rel_pos_m,
                                                    const Eigen::Vector3d& rel_vel_mps,
                                                    double rpz_m, double hpz_m);

// The narrow phase: the pair's geometry when it is a conflict (LoS now, or an intrusion interval
// meeting [0, lookahead]: t_in < lookahead and t_out > 0), std::nullopt otherwise.
std::optional<PairGeometry> evaluate_pair(const Eigen::Vector3d& pos_a_m,
                                          const Eigen::Vector3d& vel_a_mps,
                                          const Eigen::Vector3d& pos_b_m,
                                          const Eigen::Vector3d& vel_b_mps,
                                          const SeparationSpec& sep);

// Tuning of the grid broadphase; the output does not depend on it (only the speed does).
struct GridOptions {
  int time_slices = 2;  // the look-ahead is cut into this many slices, each with its own boxes
  double cell_h_m = 0;  // horizontal cell edge; 0 = rpz + vmax * lookahead / time_slices
  double cell_v_m = 0;  // vertical cell edge; 0 = 2 hpz (fewer cells per climbing UAV's box)
  std::size_t max_cells = std::size_t{1} << 22;  // the cell edge grows to keep the grid this small
  int threads = 1;  // worker threads for the slice scans (>= 1); the output does not depend on it
  // Widest SIMD box scan to use: 0 = the widest this CPU runs (8 lanes with AVX2, else 4 with
  // SSE2), 4 = at most SSE2, 1 = scalar. The output does not depend on it (tests run them all).
  int scan_lanes = 0;
  // Workers shared with the caller's other stages (e.g. sim::Simulation::pool()), not owned, to
  // outlive the detector; when set, `threads` is ignored and no pool of its own is started.
  WorkerPool* pool = nullptr;
};

class BruteForceConflictDetector {
 public:
  explicit BruteForceConflictDetector(SeparationSpec sep) : sep_(sep) {}
  // O(n^2). The returned span stays valid until the next call.
  std::span<const Conflict> detect(const TrafficView& traffic);

 private:
  SeparationSpec sep_;
  std::vector<Conflict> out_;
  std::vector<double> rel_[6];                   // one batch of relative states
  std::vector<std::uint32_t> other_, accepted_;  // the batch's second slots and flags
};

// Broadphase: the look-ahead [0, T] is cut into K slices; in each slice every UAV's swept segment
// has an axis-aligned box (float, rounded outwards) inflated by rpz/2 (horizontal) and hpz/2
// (vertical), so two UAVs that intrude at some t have overlapping boxes in the slice holding t.
// Each slice's boxes are counting-sorted into a dense (z, y, x) grid of that slice. Each pair is
// examined once without any marker: only in the first slice where its boxes overlap, and there
// only in the cell holding the lower corner of the two boxes' intersection (the reference point:
// each entry records the axes on which its box starts in an earlier cell, and only entries with
// no such axis in common are paired). Every entry carries its UAV's boxes of
// the earlier slices too, so the box tests (this slice overlaps, no earlier slice does) are one
// vectorised pass over a group's struct-of-arrays (8 lanes with AVX2, chosen at run time). The
// pairs the exact narrow phase accepts are kept as (slot_a, slot_b) keys, sorted (LSD counting
// sort), and only then written out with their geometry (branch-free batches), so the output is
// in (slot_a, slot_b) order whatever the thread count. With threads > 1 the slice boxes and
// grids are built in parallel, the (slice, cell-row) scans are cut into runs of about equal
// estimated cost that the workers take in turn (the sorted unique keys make the output
// independent of who scanned what), and the output is written in contiguous shares. Buffers only
// grow: no allocation once warmed up.
class GridConflictDetector {
 public:
  explicit GridConflictDetector(SeparationSpec sep, GridOptions opt = {});
  ~GridConflictDetector();
  // The returned span stays valid until the next call.
  std::span<const Conflict> detect(const TrafficView& traffic);

  struct Stats {
    std::size_t active = 0;      // slots taking part
    std::size_t cells = 0;       // grid cells (all slices)
    std::size_t entries = 0;     // (UAV, cell) entries
    std::size_t visits = 0;      // (UAV, UAV) box tests in a cell
    std::size_t candidates = 0;  // unique pairs passed to the narrow phase
    double cell_h_m = 0, cell_v_m = 0;
  };
  const Stats& stats() const { return stats_; }
  // The detector's workers (null with threads <= 1), for the caller's next stage on the same
  // thread (the event tracker's merge), so a traffic layer runs one pool, not two.
  WorkerPool* pool() const { return pool_.get(); }

 private:
  struct SliceGrid {                   // one slice's grid: entries counting-sorted by (cell, class)
    std::vector<std::uint32_t> begin;  // (cells x 8 + 1) CSR over the entries, by class
    std::vector<float> box;            // (6 (k + 1) x stride) boxes of slices 0..k, SoA:
                                       // [(slice x 6 + lo x, y, z, hi x, y, z) x stride + q]
    std::vector<std::uint32_t> uav;    // (stride) UAV index (spatial order), 0 in the spare columns
    std::vector<std::uint32_t> bins;   // (6 x m) each UAV's cell range, SoA: x0 y0 z0 x1 y1 z1
    std::vector<std::uint32_t> cls;    // (stride) axes on which the box starts in an earlier cell
    std::vector<std::uint32_t> group;  // (>= entries) scratch: each entry's (cell, class) group
    std::vector<std::uint32_t> owner;  // (>= entries) scratch: its UAV, in walk order
    std::size_t entries = 0, stride = 0;  // entries; row length (entries + spare columns)
  };
  struct Scan {                                 // one worker's scratch and findings
    std::vector<std::uint32_t> cand_a, cand_b;  // candidate pairs (UAV indices), either order
    std::vector<std::uint64_t> cand_key;        // (>= the batch) their (slot_lo << 32) | slot_hi
    std::uint32_t n_cand = 0;                   // pending candidates
    std::vector<double> rel[6];                 // (>= kBatch + 4) their relative states
    std::vector<std::uint32_t> accepted;        // (>= kBatch) narrow-phase flags
    std::vector<std::uint64_t> keys;  // (capacity) accepted pairs, (slot_a << 32) | slot_b
    std::size_t n_keys = 0;           // how many of keys are this call's
    std::size_t visits = 0, candidates = 0;
    std::vector<std::uint32_t> hist;    // (n) its keys' slot_b counts, then the sort's offsets
    std::vector<std::uint32_t> hist_a;  // (shares x n) the 2nd sort pass's counts by share
    void reserve_batch(std::size_t n);  // rel, accepted, cand_key: room for n + 4
  };
  static constexpr std::uint32_t kBatch = 256;  // candidates per narrow-phase batch (at least)
  void build_slice(std::size_t k);
  void fill_box_row(std::size_t k, std::size_t c);
  void flush(Scan& out) const;
  static void count_slot_b(Scan& out, std::size_t first_key);
  void scan_cells(std::size_t k, std::size_t c0, std::size_t c1, Scan& out);

  SeparationSpec sep_;
  GridOptions opt_;
  int lanes_ = 1;  // the box scan's width (scan_lanes, capped by the CPU)
  Stats stats_;
  // Grid geometry of the current call.
  std::size_t nx_ = 0, ny_ = 0, nz_ = 0;
  float inv_cell_h_ = 0, inv_cell_v_ = 0;
  std::vector<std::uint32_t> slots_;        // (m) active slots, in spatial order
  std::vector<std::uint32_t> cell_of_;      // (m, in slot order) cell of the current position
  std::vector<std::uint32_t> order_count_;  // (volume + 1) counting sort into spatial order
  std::vector<std::uint32_t> order_;        // (m) its output (the slots in spatial order)
  std::vector<double> state_[6];            // (m) px, py, pz, vx, vy, vz in spatial order
  std::vector<double> state6_;              // (m x 8) the same per UAV and its slot, gathers
  std::vector<float> box_;                  // (K x 6 x m) slice boxes, SoA: [(k x 6 + c) x m + a]
  std::shared_ptr<WorkerPool> pool_;        // threads > 1 or GridOptions::pool only
  std::vector<SliceGrid> grids_;            // (K)
  std::vector<double> cost_;                // (K x volume + 1) prefix of the scan cost
  std::vector<Scan> scans_;                 // (workers)
  std::vector<std::uint32_t> bucket_;       // (n + 1) the one-sorter pass 2 counts (slot_a)
  std::vector<std::uint64_t> by_b_;         // (conflicts) keys in slot_b order
  std::vector<std::uint64_t> sorted_;       // (conflicts) keys in (slot_a, slot_b) order
  std::vector<Conflict> out_;
};

}  // namespace skylane::traffic
