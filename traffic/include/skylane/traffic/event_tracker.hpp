#pragma once
// Conflict and loss-of-separation events per unordered pair of UAVs, built from the detector's
// output at each detection time. One event runs from onset to clearance; a re-onset within the
// hysteresis window (SeparationSpec::hysteresis_s) after clearance continues the same event.
// Sorted tables only (no hashing): the event list and counters are a deterministic function of
// the sequence of update() calls.
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/traffic_spec.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::traffic {

enum class PairEventKind : std::uint8_t { kConflict, kLoS };

struct PairEvent {
  PairEventKind kind = PairEventKind::kConflict;
  std::uint32_t id_a = 0, id_b = 0;  // id_a < id_b
  double start_s = 0;                // first detection time the condition held
  double end_s = 0;                  // first detection time it was clear (or the finish time)
  double min_h_m = std::numeric_limits<double>::infinity();     // min horizontal distance seen
  double min_v_m = std::numeric_limits<double>::infinity();     // min |dz| seen (own minimum)
  double min_dcpa_m = std::numeric_limits<double>::infinity();  // min predicted CPA distance
  std::uint8_t phase_a = 0, phase_b = 0;  // the UAVs' phase codes at onset (caller's encoding)
  std::uint32_t samples = 0;              // detection times at which the condition held
  bool severe = false;                    // LoS whose min_h_m went below rpz / 2
  bool open_at_end = false;               // still in progress when finish() was called
};

struct EventCounters {
  std::uint64_t conflicts = 0;   // conflict events (onsets, re-onsets within hysteresis excluded)
  std::uint64_t los = 0;         // LoS events
  std::uint64_t severe_los = 0;  // LoS events with horizontal distance < rpz / 2
  std::uint64_t collisions = 0;  // record_collision() calls
};

struct CollisionRecord {
  static constexpr std::uint32_t kNoUav = std::numeric_limits<std::uint32_t>::max();
  double t_s = 0;
  std::uint32_t id_a = 0;
  std::uint32_t id_b = kNoUav;  // kNoUav: a building or the ground
};

class EventTracker {
 public:
  explicit EventTracker(SeparationSpec sep) : sep_(sep) {}

  // One detection time, t_s non-decreasing across calls. `conflicts` is a detector's output (any
  // order); `phase_by_slot` the phase code of each slot (empty: all 0). With a pool, the merge
  // runs in key-range shares on its threads (large tables only); the events, their order and the
  // counters do not depend on it.
  void update(double t_s, std::span<const Conflict> conflicts,
              std::span<const std::uint8_t> phase_by_slot = {}, WorkerPool* pool = nullptr);
  void record_collision(double t_s, std::uint32_t id_a,
                        std::uint32_t id_b = CollisionRecord::kNoUav);
  // Closes every event still open or waiting out its hysteresis at t_s.
  void finish(double t_s);

  const EventCounters& counters() const { return counters_; }
  // Events whose hysteresis has expired (or closed by finish()), in the order they were closed.
  std::span<const PairEvent> closed_events() const { return closed_; }
  // All events (closed and in progress) sorted by (start_s, kind, id_a, id_b).
  std::vector<PairEvent> events() const;
  std::span<const CollisionRecord> collisions() const { return collisions_; }
  std::size_t open_count() const { return conflict_.size() + los_.size(); }

 private:
  // One live event, only what the merge needs (56 bytes; the kind is its table's, the ids are in
  // the key): the merge streams every live entry each detection time, so its size is its cost.
  struct Live {
    std::uint64_t key = 0;  // (id_a << 32) | id_b
    double start_s = 0, end_s = 0;
    double min_h_m = std::numeric_limits<double>::infinity();
    double min_v_m = std::numeric_limits<double>::infinity();
    double min_dcpa_m = std::numeric_limits<double>::infinity();
    std::uint32_t samples = 0;
    std::uint8_t phase_a = 0, phase_b = 0;
    bool severe = false;
    bool cleared = false;  // clear since end_s, within the hysteresis window
  };
  using Keyed = std::pair<std::uint64_t, std::uint32_t>;  // (key, conflict index)
  // One share's output of a merge: its part of the new table and its closed events, both in key
  // order; the shares' parts, in share order, are the new table.
  struct Share {
    std::vector<Live> out;
    std::vector<PairEvent> closed;
    std::uint64_t onsets = 0, severe = 0;
  };
  // Live events of one kind, sorted by key (the order a std::map would iterate them in), stored
  // as consecutive segments (the last merge's share outputs, so a merge writes each share's part
  // in parallel and nothing is moved or concatenated afterwards).
  struct Table {
    std::vector<std::vector<Live>> segs;
    std::vector<Share> shares;  // merge scratch, one per share (holds the spare segments)
    std::vector<std::size_t> bounds, obs_bounds;  // merge scratch: the shares' ranges
    std::size_t size() const;
  };
  void merge(Table& live, PairEventKind kind, double t_s, std::span<const Conflict> conflicts,
             std::span<const Keyed> obs, std::span<const std::uint8_t> phase_by_slot,
             WorkerPool* pool);
  static PairEvent event_of(const Live& l, PairEventKind kind);

  SeparationSpec sep_;
  EventCounters counters_;
  Table conflict_, los_;
  std::vector<Keyed> obs_;                         // this tick's observations, key order (scratch)
  std::vector<Keyed> los_obs_;                     // the LoS ones among them, key order (scratch)
  std::vector<Keyed> tmp_;                         // radix sort scratch
  std::vector<std::vector<std::uint32_t>> count_;  // radix sort digit counts, one per share
  std::vector<PairEvent> closed_;
  std::vector<CollisionRecord> collisions_;
};

}  // namespace skylane::traffic
