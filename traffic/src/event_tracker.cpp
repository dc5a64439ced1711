#include "skylane/traffic/event_tracker.hpp"

#include <algorithm>
#include <tuple>

namespace skylane::traffic {

namespace {

using Keyed = std::pair<std::uint64_t, std::uint32_t>;

// Stable LSD radix sort of (key, index) pairs by key, 11 bits per pass, skipping the passes
// whose digit is the same for every key.
void radix_sort(std::vector<Keyed>& v, std::vector<Keyed>& tmp) {
  if (v.size() < 64) {
    std::stable_sort(v.begin(), v.end(),
                     [](const Keyed& x, const Keyed& y) { return x.first < y.first; });
    return;
  }
  std::uint64_t all_or = 0, all_and = ~std::uint64_t{0};
  for (const Keyed& k : v) {
    all_or |= k.first;
    all_and &= k.first;
  }
  const std::uint64_t varying = all_or ^ all_and;
  tmp.resize(v.size());
  constexpr int kBits = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kBits;
  std::vector<std::uint32_t> count(kBuckets);
  for (int shift = 0; shift < 64; shift += kBits) {
    if (((varying >> shift) & (kBuckets - 1)) == 0) continue;
    std::fill(count.begin(), count.end(), 0);
    for (const Keyed& k : v) ++count[(k.first >> shift) & (kBuckets - 1)];
    std::uint32_t sum = 0;
    for (auto& c : count) {
      const std::uint32_t n = c;
      c = sum;
      sum += n;
    }
    for (const Keyed& k : v) tmp[count[(k.first >> shift) & (kBuckets - 1)]++] = k;
    v.swap(tmp);
  }
}

}  // namespace

void EventTracker::merge(Table& live, PairEventKind kind, double t_s,
                         std::span<const Conflict> conflicts,
                         std::span<const std::uint8_t> phase_by_slot, bool los_only) {
  // This tick's observations, keyed by id pair (the smaller id is "a" whatever the slot order),
  // in input order within a key.
  obs_.clear();
  for (std::size_t i = 0; i < conflicts.size(); ++i) {
    const Conflict& c = conflicts[i];
    if (los_only && !c.geo.los) continue;
    const std::uint32_t ia = std::min(c.id_a, c.id_b), ib = std::max(c.id_a, c.id_b);
    obs_.emplace_back((static_cast<std::uint64_t>(ia) << 32) | ib, static_cast<std::uint32_t>(i));
  }
  radix_sort(obs_, tmp_);

  next_.clear();
  next_.reserve(live.size() + obs_.size());
  std::size_t li = 0, oi = 0;
  while (li < live.size() || oi < obs_.size()) {
    const std::uint64_t lk = li < live.size() ? live[li].key : ~std::uint64_t{0};
    const std::uint64_t ok = oi < obs_.size() ? obs_[oi].first : ~std::uint64_t{0};
    const std::uint64_t key = std::min(lk, ok);
    bool have = false;
    if (lk == key && li < live.size()) {
      Live& l = live[li++];
      // Expired: the hysteresis ran out while clear; a new onset opens a new event.
      if (l.cleared && t_s - l.ev.end_s > sep_.hysteresis_s) {
        closed_.push_back(l.ev);
      } else {
        next_.push_back(l);
        have = true;
      }
    }
    if (!(ok == key && oi < obs_.size())) {
      // Not seen at this detection time: clear from now on.
      if (have && !next_.back().cleared) {
        next_.back().cleared = true;
        next_.back().ev.end_s = t_s;
      }
      continue;
    }
    for (; oi < obs_.size() && obs_[oi].first == key; ++oi) {
      const Conflict& c = conflicts[obs_[oi].second];
      const bool swap = c.id_b < c.id_a;
      const std::uint8_t pa = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_a];
      const std::uint8_t pb = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_b];
      if (!have) {
        Live fresh;
        fresh.key = key;
        PairEvent& ev = fresh.ev;
        ev.kind = kind;
        ev.id_a = static_cast<std::uint32_t>(key >> 32);
        ev.id_b = static_cast<std::uint32_t>(key & 0xffffffffu);
        ev.start_s = t_s;
        ev.phase_a = swap ? pb : pa;
        ev.phase_b = swap ? pa : pb;
        (kind == PairEventKind::kConflict ? counters_.conflicts : counters_.los) += 1;
        next_.push_back(fresh);
        have = true;
      }
      Live& l = next_.back();
      PairEvent& ev = l.ev;
      l.cleared = false;  // a re-onset inside the hysteresis window continues the event
      ev.end_s = t_s;
      ev.samples += 1;
      ev.min_h_m = std::min(ev.min_h_m, c.geo.dist_h_m);
      ev.min_v_m = std::min(ev.min_v_m, c.geo.dist_v_m);
      ev.min_dcpa_m = std::min(ev.min_dcpa_m, c.geo.dcpa_m);
      if (kind == PairEventKind::kLoS && !ev.severe && ev.min_h_m < 0.5 * sep_.rpz_m) {
        ev.severe = true;
        counters_.severe_los += 1;
      }
    }
  }
  live.swap(next_);
}

void EventTracker::update(double t_s, std::span<const Conflict> conflicts,
                          std::span<const std::uint8_t> phase_by_slot) {
  // Conflicts first, then LoS: each table closes its expired events in key order.
  merge(conflict_, PairEventKind::kConflict, t_s, conflicts, phase_by_slot, false);
  merge(los_, PairEventKind::kLoS, t_s, conflicts, phase_by_slot, true);
}

void EventTracker::record_collision(double t_s, std::uint32_t id_a, std::uint32_t id_b) {
  counters_.collisions += 1;
  collisions_.push_back({t_s, id_a, id_b});
}

void EventTracker::finish(double t_s) {
  for (Table* m : {&conflict_, &los_}) {
    for (Live& live : *m) {
      if (!live.cleared) {
        live.ev.end_s = t_s;
        live.ev.open_at_end = true;
      }
      closed_.push_back(live.ev);
    }
    m->clear();
  }
}

std::vector<PairEvent> EventTracker::events() const {
  std::vector<PairEvent> all(closed_.begin(), closed_.end());
  for (const Table* m : {&conflict_, &los_})
    for (const Live& live : *m) all.push_back(live.ev);
  std::sort(all.begin(), all.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.start_s, x.kind, x.id_a, x.id_b) <
           std::tie(y.start_s, y.kind, y.id_a, y.id_b);
  });
  return all;
}

}  // namespace skylane::traffic
