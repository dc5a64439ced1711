#pragma once
// Conflict and loss-of-separation events per unordered pair of UAVs, built from the detector's
// output at each detection time. One event runs from onset to clearance; a re-onset within the
// hysteresis window (SeparationSpec::hysteresis_s) after clearance continues the same event.
// Sorted tables only (no hashing): the event list and counters are a deterministic function of
// the sequence of update() calls, whatever the thread count.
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

  // One detection time, t_s non-decreasing across calls. `conflicts` is a detector's output,
  // fastest in its (slot_a, slot_b) order (any other order gives the same events, slower);
  // `phase_by_slot` the phase code of each slot (empty: all 0). A UAV id names one slot per call
  // (as in a TrafficView). With a pool, the merge runs in slot-range shares on its threads (large
  // tables only); the events, their order and the counters do not depend on it.
  void update(double t_s, std::span<const Conflict> conflicts,
              std::span<const std::uint8_t> phase_by_slot = {}, WorkerPool* pool = nullptr);
  void record_collision(double t_s, std::uint32_t id_a,
                        std::uint32_t id_b = CollisionRecord::kNoUav);
  // Closes every event still open or waiting out its hysteresis at t_s.
  void finish(double t_s);

  const EventCounters& counters() const { return counters_; }
  // Events whose hysteresis has expired (or closed by finish()), in the order they were closed:
  // per detection time the conflict events, then the LoS events, each by (id_a, id_b).
  std::span<const PairEvent> closed_events() const { return closed_; }
  // All events (closed and in progress) sorted by (start_s, kind, id_a, id_b).
  std::vector<PairEvent> events() const;
  std::span<const CollisionRecord> collisions() const { return collisions_; }
  std::size_t open_count() const { return kinds_[0].live() + kinds_[1].live(); }

 private:
  // One live event: the part every update reads (Hot, 48 bytes: its keys, minima and state) and
  // the part read or written only at its onset, clearance and close (Cold). A sighting streak
  // (the consecutive updates it was seen at) is counted from its first update index, so a
  // sighting writes nothing but the minima unless it starts a streak; an event not cleared was
  // seen at the last update, so its end is that update's time.
  struct Hot {
    // Where the pair was last seen, as a detector writes it: slot key (lower slot << 32) |
    // higher slot, and the ids in that slot order (id at the lower slot << 32) | the other's.
    // The tables are in (sk, pk) order.
    std::uint64_t sk = 0, pk = 0;
    double min_h_m = std::numeric_limits<double>::infinity();
    double min_v_m = std::numeric_limits<double>::infinity();
    double min_dcpa_m = std::numeric_limits<double>::infinity();
    std::uint32_t samples = 0;  // sightings before the current streak, and repeats in one update
    std::uint32_t state = 0;    // (streak's first update index, or when cleared the clearance's,
                                // mod 2^29) << 3 | flags
  };
  struct Cold {
    double start_s = 0, end_s = 0;  // end_s: the clearance time (cleared events only)
    std::uint8_t phase_a = 0, phase_b = 0;
  };
  // Live events of one kind in (sk, pk) order, the order of a detector's output, so a detection
  // time's observations merge into it in one pass without sorting, and entries are updated in
  // place. Dead entries (closed or moved) stay until the next compaction.
  struct Table {
    std::vector<Hot> hot;
    std::vector<Cold> cold;
    std::size_t dead = 0;
    std::size_t size() const { return hot.size(); }
    std::size_t live() const { return hot.size() - dead; }
    std::size_t capacity() const { return hot.capacity(); }
    void clear();
    void reserve(std::size_t n);
    void push(const Hot& h, const Cold& c) {
      hot.push_back(h);
      cold.push_back(c);
    }
  };
  // One event kind: a large table updated in place and a small one (the pairs opened or moved
  // since the last compaction) rewritten each update; both are merged with the observations.
  struct Kind {
    Table main, side;
    std::size_t live() const { return main.live() + side.live(); }
  };
  struct Moved {  // an entry whose UAVs changed slots, with its new keys
    Hot hot;
    Cold cold;
  };
  // One share's findings for one kind in a pass, joined in share order.
  struct Found {
    std::vector<std::uint32_t> unmatched;  // observations (conflict indices) with no entry
    std::vector<std::uint32_t> aged[2];    // entries not seen and still live (main, side table)
    std::vector<PairEvent> closed;
    std::uint64_t onsets = 0, severe = 0;
    std::size_t dead_main = 0, dead_side = 0;
    bool unsorted = false;
  };
  struct Share {
    Found kind[2];
    std::vector<Moved> moved;  // rekey()'s
    std::size_t dead_main = 0, dead_side = 0;
  };
  struct Merge;  // one share of pass()
  void pass(double t_s, std::span<const Conflict> conflicts,
            std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool);
  void note_moves(std::span<const Conflict> conflicts);
  void rekey(std::size_t kind, WorkerPool* pool);
  void resolve(std::size_t kind, double t_s, std::span<const Conflict> conflicts,
               std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool);
  PairEvent event_of(const Hot& h, const Cold& c, PairEventKind kind) const;

  SeparationSpec sep_;
  EventCounters counters_;
  Kind kinds_[2];  // conflict events, LoS events
  double last_t_ = 0;
  std::uint32_t tick_ = 0;                   // index of the current (or last) update, mod 2^29
  std::vector<double> times_;                // t_s of the last updates, by index mod its size
  std::vector<Share> shares_;                // pass scratch, one per share
  std::size_t passes_ = 1;                   // shares used by the last pass
  std::vector<std::uint64_t> bound_;         // pass scratch: the shares' first slot keys
  std::vector<std::size_t> range_;           // pass scratch: the shares' index ranges
  Table fresh_;                              // this pass's new and moved entries (scratch)
  bool unsorted_[2] = {false, false};        // per kind: some were set aside out of order
  std::vector<std::uint32_t> unmatched_[2];  // per kind: the pass's set-aside observations
  std::vector<PairEvent> tick_closed_[2];    // per kind: the pass's closed events (scratch)
  std::vector<Moved> moved_;                 // this pass's moved entries (scratch)
  std::vector<std::uint32_t> last_slot_;     // (ids) slot where each id was last seen
  std::vector<std::uint8_t> moved_id_;       // (ids) 1: the id changed slots at this update
  std::vector<std::uint32_t> moved_ids_;     // the ids marked in moved_id_
  std::vector<PairEvent> closed_;
  std::vector<CollisionRecord> collisions_;
};

}  // namespace skylane::traffic
