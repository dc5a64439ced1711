#include "skylane/traffic/event_tracker.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <tuple>

namespace skylane::traffic {

namespace {

using Keyed = std::pair<std::uint64_t, std::uint32_t>;

// A live-table key no pair has (id_a < id_b, so a real key is never all ones): marks an expired
// entry until the table is compacted.
constexpr std::uint64_t kDead = ~std::uint64_t{0};

// Stable LSD radix sort of (key, index) pairs by key, where key = (id_a << 32) | id_b with both
// ids below 2^id_bits: it sorts on the packed key (id_a << id_bits) | id_b (same order, no gap
// of always-zero bits), in as few passes as digits of up to 16 bits (11 for short inputs) allow,
// skipping the passes whose digit is the same for every key. `count` is caller-owned scratch.
void radix_sort(std::vector<Keyed>& v, std::vector<Keyed>& tmp, std::vector<std::uint32_t>& count,
                int id_bits) {
  if (v.size() < 64) {
    std::stable_sort(v.begin(), v.end(),
                     [](const Keyed& x, const Keyed& y) { return x.first < y.first; });
    return;
  }
  const auto packed = [id_bits](std::uint64_t key) {
    return ((key >> 32) << id_bits) | (key & 0xffffffffu);
  };
  std::uint64_t all_or = 0, all_and = ~std::uint64_t{0};
  for (const Keyed& k : v) {
    all_or |= packed(k.first);
    all_and &= packed(k.first);
  }
  const std::uint64_t varying = all_or ^ all_and;
  const int top = 64 - std::countl_zero(varying);  // bits above the last varying one are equal
  const int low = varying == 0 ? top : std::countr_zero(varying);
  const int width = top - low;
  if (width == 0) return;
  const int max_digit = v.size() >= 32768 ? 16 : 11;
  const int passes = (width + max_digit - 1) / max_digit;
  const int bits = (width + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << bits;
  const std::uint64_t mask = buckets - 1;
  if (count.size() < buckets) count.resize(buckets);
  tmp.resize(v.size());
  for (int shift = low; shift < top; shift += bits) {
    std::fill(count.begin(), count.begin() + static_cast<std::ptrdiff_t>(buckets), 0u);
    for (const Keyed& k : v) ++count[(packed(k.first) >> shift) & mask];
    std::uint32_t sum = 0;
    for (std::size_t b = 0; b < buckets; ++b) {
      const std::uint32_t n = count[b];
      count[b] = sum;
      sum += n;
    }
    for (const Keyed& k : v) tmp[count[(packed(k.first) >> shift) & mask]++] = k;
    v.swap(tmp);
  }
}

}  // namespace

// Marks a LoS observation in its conflict index while the observations are sorted (so that the
// LoS subset is taken without reading the conflicts again); a span of conflicts is far shorter.
constexpr std::uint32_t kLosBit = std::uint32_t{1} << 31;

// Live entries per share of the parallel merge (below it the hand-over costs more).
constexpr std::size_t kMinShare = 8192;

// One linear pass over the sorted live table and the sorted observations, updating the table in
// place: observed entries take the sample, unobserved ones start (or keep) their clear time,
// entries whose hysteresis ran out are closed (in key order) and marked kDead; an expired entry
// observed again is reopened in its own place. New pairs are collected (in key order) and merged
// in from the back afterwards, so only the part of the table behind the first change moves, and
// nothing moves when the set of pairs is unchanged.
// With a pool the pass runs in contiguous shares of the table, each with the observations of its
// key range and its own closed/new lists, joined in share order (= key order): the result is the
// same whatever the number of shares.
void EventTracker::merge(Table& live, PairEventKind kind, double t_s,
                         std::span<const Conflict> conflicts, std::span<const Keyed> obs,
                         std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  const double hyst_s = sep_.hysteresis_s;
  const std::size_t n = live.size();
  if (pool != nullptr && shares_.size() < static_cast<std::size_t>(pool->size()))
    shares_.resize(static_cast<std::size_t>(pool->size()));
  if (shares_.empty()) shares_.resize(1);

  // Each share's observations obs[ob, oe) (its key range), fixed before any share writes: a
  // share's walk may mark its first entry dead while the share before it would read its bound.
  auto by_key = [](const Keyed& o, std::uint64_t key) { return o.first < key; };
  auto bound = [&](std::size_t i) {
    return static_cast<std::size_t>(std::lower_bound(obs.begin(), obs.end(), live[i].key, by_key) -
                                    obs.begin());
  };
  WorkerPool::for_shares(pool, n, kMinShare, [&](int k, std::size_t lb, std::size_t le) {
    Share& sh = shares_[static_cast<std::size_t>(k)];
    sh.ob = lb == 0 ? 0 : bound(lb);
    sh.oe = le >= n ? obs.size() : bound(le);
  });
  const int used =
      WorkerPool::for_shares(pool, n, kMinShare, [&](int k, std::size_t lb, std::size_t le) {
        Share& sh = shares_[static_cast<std::size_t>(k)];
        sh.fresh.clear();
        sh.closed.clear();
        sh.dead = 0;
        sh.onsets = 0;
        sh.severe = 0;
        const std::size_t ob = sh.ob, oe = sh.oe;

        // Not seen at this detection time: clear from now on, or closed once the hysteresis ran
        // out.
        auto age = [&](Live& l) {
          if (!l.cleared) {
            l.cleared = true;
            l.ev.end_s = t_s;
          } else if (t_s - l.ev.end_s > hyst_s) {
            sh.closed.push_back(l.ev);
            l.key = kDead;
            ++sh.dead;
          }
        };
        auto open = [&](Live& l, std::uint64_t key, const Conflict& c) {
          const bool swap = c.id_b < c.id_a;
          const std::uint8_t pa = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_a];
          const std::uint8_t pb = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_b];
          l = Live{};
          l.key = key;
          PairEvent& ev = l.ev;
          ev.kind = kind;
          ev.id_a = static_cast<std::uint32_t>(key >> 32);
          ev.id_b = static_cast<std::uint32_t>(key & 0xffffffffu);
          ev.start_s = t_s;
          ev.phase_a = swap ? pb : pa;
          ev.phase_b = swap ? pa : pb;
          ++sh.onsets;
        };

        std::size_t li = lb, oi = ob;
        while (oi < oe) {
          const std::uint64_t key = obs[oi].first;
          for (; li < le && live[li].key < key; ++li) age(live[li]);
          Live* l = nullptr;
          if (li < le && live[li].key == key) {
            l = &live[li++];
            // Expired: the hysteresis ran out while clear; this onset opens a new event in its
            // place.
            if (l->cleared && t_s - l->ev.end_s > hyst_s) {
              sh.closed.push_back(l->ev);
              open(*l, key, conflicts[obs[oi].second]);
            }
          } else {
            l = &sh.fresh.emplace_back();
            open(*l, key, conflicts[obs[oi].second]);
          }
          for (; oi < oe && obs[oi].first == key; ++oi) {
            const Conflict& c = conflicts[obs[oi].second];
            PairEvent& ev = l->ev;
            l->cleared = false;  // a re-onset inside the hysteresis window continues the event
            ev.end_s = t_s;
            ev.samples += 1;
            ev.min_h_m = std::min(ev.min_h_m, c.geo.dist_h_m);
            ev.min_v_m = std::min(ev.min_v_m, c.geo.dist_v_m);
            ev.min_dcpa_m = std::min(ev.min_dcpa_m, c.geo.dcpa_m);
            if (kind == PairEventKind::kLoS && !ev.severe && ev.min_h_m < 0.5 * sep_.rpz_m) {
              ev.severe = true;
              ++sh.severe;
            }
          }
        }
        for (; li < le; ++li) age(live[li]);
      });

  std::size_t dead = 0, fresh = 0;
  for (int k = 0; k < used; ++k) {
    const Share& sh = shares_[static_cast<std::size_t>(k)];
    closed_.insert(closed_.end(), sh.closed.begin(), sh.closed.end());
    (kind == PairEventKind::kConflict ? counters_.conflicts : counters_.los) += sh.onsets;
    counters_.severe_los += sh.severe;
    dead += sh.dead;
    fresh += sh.fresh.size();
  }
  if (dead > 0) {
    // Compact from the first dead entry on, keeping the order of the rest.
    std::size_t w = 0;
    while (live[w].key != kDead) ++w;
    for (std::size_t r = w + 1; r < n; ++r)
      if (live[r].key != kDead) live[w++] = live[r];
    live.resize(w);
  }
  if (fresh > 0) {
    // Merge the new pairs in from the back (last share first): each entry moves at most once.
    std::size_t i = live.size(), k = live.size() + fresh;
    live.resize(k);
    for (int sk = used - 1; sk >= 0; --sk) {
      const Table& add = shares_[static_cast<std::size_t>(sk)].fresh;
      for (std::size_t j = add.size(); j > 0;) {
        if (i > 0 && live[i - 1].key > add[j - 1].key)
          live[--k] = live[--i];
        else
          live[--k] = add[--j];
      }
    }
  }
}

void EventTracker::update(double t_s, std::span<const Conflict> conflicts,
                          std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  // This tick's observations, keyed by id pair (the smaller id is "a" whatever the slot order),
  // in input order within a key; sorted once; the LoS table reads the LoS subset of them.
  // Built in contiguous shares on the pool (each writes its own range).
  obs_.resize(conflicts.size());
  std::array<std::uint32_t, 64> share_max{};
  WorkerPool::for_shares(pool != nullptr && pool->size() <= 64 ? pool : nullptr, conflicts.size(),
                         kMinShare, [&](int k, std::size_t b, std::size_t e) {
                           std::uint32_t max_id = 0;
                           for (std::size_t i = b; i < e; ++i) {
                             const Conflict& c = conflicts[i];
                             const std::uint32_t ia = std::min(c.id_a, c.id_b),
                                                 ib = std::max(c.id_a, c.id_b);
                             max_id = std::max(max_id, ib);
                             obs_[i] = {(static_cast<std::uint64_t>(ia) << 32) | ib,
                                        static_cast<std::uint32_t>(i) | (c.geo.los ? kLosBit : 0u)};
                           }
                           share_max[static_cast<std::size_t>(k)] = max_id;
                         });
  const std::uint32_t max_id = *std::max_element(share_max.begin(), share_max.end());
  // A detector's output is in slot order; where the ids grow with the slots (a fleet before
  // its first swap-remove) it is in key order already, and sorting it is the identity.
  const bool sorted = std::is_sorted(
      obs_.begin(), obs_.end(), [](const Keyed& x, const Keyed& y) { return x.first < y.first; });
  if (!sorted) radix_sort(obs_, tmp_, count_, std::bit_width(max_id));
  los_obs_.clear();
  for (Keyed& o : obs_) {
    if (o.second & kLosBit) los_obs_.emplace_back(o.first, o.second & ~kLosBit);
    o.second &= ~kLosBit;
  }
  // Conflicts first, then LoS: each table closes its expired events in key order.
  merge(conflict_, PairEventKind::kConflict, t_s, conflicts, obs_, phase_by_slot, pool);
  merge(los_, PairEventKind::kLoS, t_s, conflicts, los_obs_, phase_by_slot, pool);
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
