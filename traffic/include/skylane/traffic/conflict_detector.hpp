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
  double cell_v_m = 0;  // vertical cell edge; 0 = hpz
  std::size_t max_cells = std::size_t{1} << 22;  // the cell edge grows to keep the grid this small
  int threads = 1;  // worker threads for the slice scans (>= 1); the output does not depend on it
};

class BruteForceConflictDetector {
 public:
  explicit BruteForceConflictDetector(SeparationSpec sep) : sep_(sep) {}
  // O(n^2). The returned span stays valid until the next call.
  std::span<const Conflict> detect(const TrafficView& traffic);

 private:
  SeparationSpec sep_;
  std::vector<Conflict> out_;
};

// Broadphase: the look-ahead [0, T] is cut into K slices; in each slice every UAV's swept segment
// has an axis-aligned box (float, rounded outwards) inflated by rpz/2 (horizontal) and hpz/2
// (vertical), so two UAVs that intrude at some t have overlapping boxes in the slice holding t.
// Each slice's boxes are counting-sorted into a dense (z, y, x) grid of that slice. Each pair is
// examined once without any marker: only in the first slice where its boxes overlap, and there
// only in the cell holding the lower corner of the two boxes' intersection (the reference point:
// entries are grouped per cell by the axes on which their box starts in an earlier cell, and
// only groups with no such axis in common are paired). So the slices are independent and scanned
// in parallel; the pairs found are sorted by (slot_a, slot_b) at the end, whatever the thread
// count. Buffers only grow: no allocation once warmed up.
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

 private:
  struct Box {
    float lo[3], hi[3];  // a slice box (ENU m relative to the grid origin, rounded out)
  };
  struct Scan {  // one worker's buffers: the grid of the slice it scans, and what it found
    std::vector<std::uint32_t> cell_begin;  // (cells x 8 + 1) CSR over cell items, by class
    std::vector<float> cell_box[6];         // (entries) box lo x, y, z, hi x, y, z (SoA), by cell
    std::vector<std::uint32_t> cell_uav;    // (entries) UAV index (spatial order), by cell
    std::vector<std::uint32_t> hits;        // overlap flags of one item against a group
    std::vector<std::uint32_t> hit_index;   // the flagged positions, compacted
    std::vector<Conflict> found;
    std::size_t visits = 0, candidates = 0, entries = 0;
  };
  void scan_slice(std::size_t k, const TrafficView& t, Scan& out);

  SeparationSpec sep_;
  GridOptions opt_;
  Stats stats_;
  // Grid geometry of the current call.
  std::size_t nx_ = 0, ny_ = 0, nz_ = 0;
  float inv_cell_h_ = 0, inv_cell_v_ = 0;
  std::vector<std::uint32_t> slots_;        // (m) active slots, in spatial order
  std::vector<std::uint64_t> order_key_;    // (m) (cell << 32) | slot, sorted
  std::vector<Eigen::Vector3d> pos_, vel_;  // (m) states in spatial order
  std::vector<Box> box_;                    // (m x K) slice boxes, UAV-major
  std::unique_ptr<WorkerPool> pool_;        // threads > 1 only
  std::vector<Scan> scans_;                 // (workers)
  std::vector<std::uint32_t> bucket_;       // (n + 1) counting sort on slot_a
  std::vector<std::uint64_t> sorted_;       // (conflicts) sort keys, in slot order
  std::vector<Conflict> out_;
};

}  // namespace skylane::traffic
