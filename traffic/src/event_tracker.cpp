#include "skylane/traffic/event_tracker.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <tuple>

namespace skylane::traffic {

namespace {

using Keyed = std::pair<std::uint64_t, std::uint32_t>;

// Marks a LoS observation in its conflict index while the observations are sorted (so that the
// LoS subset is taken without reading the conflicts again); a span of conflicts is far shorter.
constexpr std::uint32_t kLosBit = std::uint32_t{1} << 31;

// Items per share of the parallel passes (below it the hand-over costs more).
constexpr std::size_t kMinShare = 8192;

// Observations ahead of the merge whose conflict is prefetched.
constexpr std::size_t kAhead = 16;

// Stable LSD radix sort of (key, index) pairs by key, where key = (id_a << 32) | id_b with both
// ids below 2^id_bits: it sorts on the packed key (id_a << id_bits) | id_b (same order, no gap
// of always-zero bits), in as few passes as digits of up to 16 bits (11 for short inputs) allow,
// only over the bits that vary between keys (`varying`, of the packed keys). Each pass counts
// the digits per share of the input (in parallel), takes the prefix sums bucket by bucket over
// the shares in share order, then scatters each share (in parallel): share k's items go after
// share k-1's in every bucket, so the order is the serial stable sort's whatever the shares.
// `count` is caller-owned scratch (one table per share).
void radix_sort(std::vector<Keyed>& v, std::vector<Keyed>& tmp,
                std::vector<std::vector<std::uint32_t>>& count, int id_bits, std::uint64_t varying,
                WorkerPool* pool) {
  if (v.size() < 64) {
    std::stable_sort(v.begin(), v.end(),
                     [](const Keyed& x, const Keyed& y) { return x.first < y.first; });
    return;
  }
  const auto packed = [id_bits](std::uint64_t key) {
    return ((key >> 32) << id_bits) | (key & 0xffffffffu);
  };
  const int top = 64 - std::countl_zero(varying);  // bits above the last varying one are equal
  const int low = varying == 0 ? top : std::countr_zero(varying);
  const int width = top - low;
  if (width == 0) return;
  const int max_digit = v.size() >= 32768 ? 16 : 11;
  const int passes = (width + max_digit - 1) / max_digit;
  const int bits = (width + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << bits;
  const std::uint64_t mask = buckets - 1;
  const std::size_t parts = pool != nullptr ? static_cast<std::size_t>(pool->size()) : 1;
  if (count.size() < parts) count.resize(parts);
  tmp.resize(v.size());
  for (int shift = low; shift < top; shift += bits) {
    const int used =
        WorkerPool::for_shares(pool, v.size(), kMinShare, [&](int k, std::size_t b, std::size_t e) {
          auto& c = count[static_cast<std::size_t>(k)];
          c.assign(buckets, 0u);
          for (std::size_t i = b; i < e; ++i) ++c[(packed(v[i].first) >> shift) & mask];
        });
    std::uint32_t sum = 0;
    for (std::size_t d = 0; d < buckets; ++d)
      for (int k = 0; k < used; ++k) {
        std::uint32_t& c = count[static_cast<std::size_t>(k)][d];
        const std::uint32_t n = c;
        c = sum;
        sum += n;
      }
    WorkerPool::for_shares(pool, v.size(), kMinShare, [&](int k, std::size_t b, std::size_t e) {
      auto& c = count[static_cast<std::size_t>(k)];
      for (std::size_t i = b; i < e; ++i) tmp[c[(packed(v[i].first) >> shift) & mask]++] = v[i];
    });
    v.swap(tmp);
  }
}

}  // namespace

std::size_t EventTracker::Table::size() const {
  std::size_t n = 0;
  for (const auto& s : segs) n += s.size();
  return n;
}

PairEvent EventTracker::event_of(const Live& l, PairEventKind kind) {
  PairEvent ev;
  ev.kind = kind;
  ev.id_a = static_cast<std::uint32_t>(l.key >> 32);
  ev.id_b = static_cast<std::uint32_t>(l.key & 0xffffffffu);
  ev.start_s = l.start_s;
  ev.end_s = l.end_s;
  ev.min_h_m = l.min_h_m;
  ev.min_v_m = l.min_v_m;
  ev.min_dcpa_m = l.min_dcpa_m;
  ev.phase_a = l.phase_a;
  ev.phase_b = l.phase_b;
  ev.samples = l.samples;
  ev.severe = l.severe;
  return ev;
}

// One linear pass over the sorted live table and the sorted observations: observed entries take
// the sample, unobserved ones start (or keep) their clear time, entries whose hysteresis ran out
// are closed (in key order) and dropped; an expired entry observed again is closed and reopened
// in its own place, new pairs are opened in key order. Each share reads a contiguous part of the
// table (with the observations of its key range) and writes its part of the new table into its
// own segment, which becomes the table's segment k: the table is rewritten once, in parallel,
// and its segments joined in share order are in key order. Closed events and counters are joined
// in share order (= key order): the result is the same whatever the number of shares.
void EventTracker::merge(Table& live, PairEventKind kind, double t_s,
                         std::span<const Conflict> conflicts, std::span<const Keyed> obs,
                         std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  const double hyst_s = sep_.hysteresis_s;
  const double severe_h_m = 0.5 * sep_.rpz_m;
  const std::size_t n = live.size();
  const std::size_t parts = pool != nullptr ? static_cast<std::size_t>(pool->size()) : 1;
  if (live.shares.size() < parts) live.shares.resize(parts);

  // Segment starts (global index of each segment's first entry) for the share cursors.
  std::vector<std::size_t> seg_start(live.segs.size() + 1, 0);
  for (std::size_t s = 0; s < live.segs.size(); ++s)
    seg_start[s + 1] = seg_start[s] + live.segs[s].size();
  // The entry at global index i (i < n).
  auto locate = [&](std::size_t i) {
    std::size_t s =
        static_cast<std::size_t>(std::upper_bound(seg_start.begin(), seg_start.end(), i) -
                                 seg_start.begin()) -
        1;
    return std::pair<std::size_t, std::size_t>{s, i - seg_start[s]};
  };
  auto key_at = [&](std::size_t i) {
    const auto [s, o] = locate(i);
    return live.segs[s][o].key;
  };
  // Share k owns the keys [K_k, K_k+1): table entries live[lbs[k], lbs[k+1]) and observations
  // obs[obs_at[k], obs_at[k+1]). The boundary keys split the larger of the table and the
  // observations evenly, so that a first detection time (empty table, every pair new) is split as
  // well as a steady one. Fixed before any share runs.
  const std::size_t m = obs.size();
  const std::size_t p =
      parts > 1 && std::max(n, m) >= kMinShare * parts ? parts : 1;  // shares used
  auto& lbs = live.bounds;
  auto& obs_at = live.obs_bounds;
  lbs.assign(p + 1, n);
  obs_at.assign(p + 1, m);
  lbs[0] = obs_at[0] = 0;
  for (std::size_t k = 1; k < p; ++k) {
    const std::uint64_t key = n >= m ? key_at(n * k / p) : obs[m * k / p].first;
    std::size_t lo = 0, hi = n;  // first table entry with a key >= key
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (key_at(mid) < key)
        lo = mid + 1;
      else
        hi = mid;
    }
    lbs[k] = lo;
    obs_at[k] = static_cast<std::size_t>(
        std::lower_bound(obs.begin(), obs.end(), key,
                         [](const Keyed& o, std::uint64_t x) { return o.first < x; }) -
        obs.begin());
  }
  const auto share = [&](int k) {
    const auto ku = static_cast<std::size_t>(k);
    Share& sh = live.shares[ku];
    sh.out.clear();
    sh.closed.clear();
    sh.onsets = 0;
    sh.severe = 0;
    const std::size_t lb = lbs[ku], le = lbs[ku + 1];
    const std::size_t ob = obs_at[ku], oe = obs_at[ku + 1];
    // Room for every entry the share can write (its entries and all its observations new):
    // the buffer never grows during the pass. With a quarter more when it must grow, so that
    // buffers are rarely replaced: fresh memory costs a page fault per 4 KiB on first write
    // (measured: most of the merge at 100,000 UAVs when every tick reserved the exact size).
    const std::size_t need = le - lb + oe - ob;
    if (sh.out.capacity() < need) sh.out.reserve(need + need / 4);

    // The share's table entries, in order, across segments.
    auto [seg, off] = lb < n ? locate(lb) : std::pair<std::size_t, std::size_t>{0, 0};
    std::size_t li = lb;
    auto next = [&]() -> const Live& {
      while (off >= live.segs[seg].size()) {
        ++seg;
        off = 0;
      }
      ++li;
      return live.segs[seg][off++];
    };
    auto peek_key = [&] {
      while (off >= live.segs[seg].size()) {
        ++seg;
        off = 0;
      }
      return live.segs[seg][off].key;
    };
    // Not seen at this detection time: clear from now on, or closed once the hysteresis ran
    // out.
    auto age = [&](const Live& l) {
      if (!l.cleared) {
        Live& c = sh.out.emplace_back(l);
        c.cleared = true;
        c.end_s = t_s;
      } else if (t_s - l.end_s > hyst_s) {
        sh.closed.push_back(event_of(l, kind));
      } else {
        sh.out.push_back(l);
      }
    };
    auto open = [&](Live& l, std::uint64_t key, const Conflict& c) {
      const bool swap = c.id_b < c.id_a;
      const std::uint8_t pa = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_a];
      const std::uint8_t pb = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_b];
      l = Live{};
      l.key = key;
      l.start_s = t_s;
      l.phase_a = swap ? pb : pa;
      l.phase_b = swap ? pa : pb;
      ++sh.onsets;
    };

    std::size_t oi = ob;
    while (oi < oe) {
      // The observations are in key order, their conflicts in slot order: each read of a
      // conflict is a cache miss on large fleets, so it is fetched well ahead.
      if (oi + kAhead < oe) {
        const PairGeometry& g = conflicts[obs[oi + kAhead].second].geo;
        __builtin_prefetch(&g.dcpa_m);  // the three fields read, maybe two cache lines
        __builtin_prefetch(&g.dist_v_m);
      }
      const std::uint64_t key = obs[oi].first;
      while (li < le && peek_key() < key) age(next());
      Live& l = sh.out.emplace_back();
      if (li < le && peek_key() == key) {
        l = next();
        // Expired: the hysteresis ran out while clear; this onset opens a new event in its
        // place.
        if (l.cleared && t_s - l.end_s > hyst_s) {
          sh.closed.push_back(event_of(l, kind));
          open(l, key, conflicts[obs[oi].second]);
        }
      } else {
        open(l, key, conflicts[obs[oi].second]);
      }
      for (; oi < oe && obs[oi].first == key; ++oi) {
        const Conflict& c = conflicts[obs[oi].second];
        l.cleared = false;  // a re-onset inside the hysteresis window continues the event
        l.end_s = t_s;
        l.samples += 1;
        l.min_h_m = std::min(l.min_h_m, c.geo.dist_h_m);
        l.min_v_m = std::min(l.min_v_m, c.geo.dist_v_m);
        l.min_dcpa_m = std::min(l.min_dcpa_m, c.geo.dcpa_m);
        if (kind == PairEventKind::kLoS && !l.severe && l.min_h_m < severe_h_m) {
          l.severe = true;
          ++sh.severe;
        }
      }
    }
    while (li < le) age(next());
  };
  if (p > 1)
    pool->run(share);
  else
    share(0);
  const int used = static_cast<int>(p);

  // The shares' outputs become the table's segments; the old segments are the next merge's
  // output buffers (their capacity is kept).
  live.segs.resize(std::max(live.segs.size(), static_cast<std::size_t>(used)));
  for (int k = 0; k < used; ++k) {
    Share& sh = live.shares[static_cast<std::size_t>(k)];
    live.segs[static_cast<std::size_t>(k)].swap(sh.out);
    closed_.insert(closed_.end(), sh.closed.begin(), sh.closed.end());
    (kind == PairEventKind::kConflict ? counters_.conflicts : counters_.los) += sh.onsets;
    counters_.severe_los += sh.severe;
  }
  live.segs.resize(static_cast<std::size_t>(used));
}

void EventTracker::update(double t_s, std::span<const Conflict> conflicts,
                          std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  // This tick's observations, keyed by id pair (the smaller id is "a" whatever the slot order),
  // in input order within a key; sorted once; the LoS table reads the LoS subset of them.
  // Built in contiguous shares on the pool (each writes its own range), each share also noting
  // whether its part is in key order, its largest id and which id bits vary.
  if (pool != nullptr && pool->size() > 64) pool = nullptr;
  const std::size_t m = conflicts.size();
  obs_.resize(m);
  struct Summary {
    std::uint32_t max_id = 0, or_a = 0, and_a = ~0u, or_b = 0, and_b = ~0u;
    std::uint64_t first = 0, last = 0;
    bool sorted = true;
    std::size_t los = 0;
  };
  std::array<Summary, 64> sum{};
  const int used =
      WorkerPool::for_shares(pool, m, kMinShare, [&](int k, std::size_t b, std::size_t e) {
        Summary& su = sum[static_cast<std::size_t>(k)];
        std::uint64_t prev = 0;
        for (std::size_t i = b; i < e; ++i) {
          const Conflict& c = conflicts[i];
          const std::uint32_t ia = std::min(c.id_a, c.id_b), ib = std::max(c.id_a, c.id_b);
          su.max_id = std::max(su.max_id, ib);
          su.or_a |= ia;
          su.and_a &= ia;
          su.or_b |= ib;
          su.and_b &= ib;
          const std::uint64_t key = (static_cast<std::uint64_t>(ia) << 32) | ib;
          if (i > b && key < prev) su.sorted = false;
          prev = key;
          su.los += c.geo.los ? 1 : 0;
          obs_[i] = {key, static_cast<std::uint32_t>(i) | (c.geo.los ? kLosBit : 0u)};
        }
        if (e > b) {
          su.first = obs_[b].first;
          su.last = prev;
        }
      });
  std::uint32_t max_id = 0, or_a = 0, and_a = ~0u, or_b = 0, and_b = ~0u;
  // A detector's output is in slot order; where the ids grow with the slots (a fleet before
  // its first swap-remove) it is in key order already, and sorting it is the identity.
  bool sorted = true;
  std::size_t los = 0;
  for (int k = 0; k < used; ++k) {
    const Summary& su = sum[static_cast<std::size_t>(k)];
    max_id = std::max(max_id, su.max_id);
    or_a |= su.or_a;
    and_a &= su.and_a;
    or_b |= su.or_b;
    and_b &= su.and_b;
    sorted =
        sorted && su.sorted && (k == 0 || sum[static_cast<std::size_t>(k - 1)].last <= su.first);
    los += su.los;
  }
  if (!sorted) {
    const int id_bits = std::bit_width(max_id);
    const std::uint64_t varying =
        (static_cast<std::uint64_t>(or_a ^ and_a) << id_bits) | (or_b ^ and_b);
    radix_sort(obs_, tmp_, count_, id_bits, varying, pool);
  }
  // The LoS subset, in order: each share counts its own, then writes them at its offset.
  los_obs_.resize(los);
  std::array<std::size_t, 65> at{};
  WorkerPool::for_shares(pool, m, kMinShare, [&](int k, std::size_t b, std::size_t e) {
    std::size_t c = 0;
    for (std::size_t i = b; i < e; ++i) c += (obs_[i].second & kLosBit) != 0;
    at[static_cast<std::size_t>(k) + 1] = c;
  });
  for (std::size_t k = 1; k < at.size(); ++k) at[k] += at[k - 1];
  WorkerPool::for_shares(pool, m, kMinShare, [&](int k, std::size_t b, std::size_t e) {
    std::size_t w = at[static_cast<std::size_t>(k)];
    for (std::size_t i = b; i < e; ++i) {
      Keyed& o = obs_[i];
      if (o.second & kLosBit) los_obs_[w++] = {o.first, o.second & ~kLosBit};
      o.second &= ~kLosBit;
    }
  });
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
    const auto kind = m == &conflict_ ? PairEventKind::kConflict : PairEventKind::kLoS;
    for (const auto& seg : m->segs)
      for (const Live& live : seg) {
        PairEvent ev = event_of(live, kind);
        if (!live.cleared) {
          ev.end_s = t_s;
          ev.open_at_end = true;
        }
        closed_.push_back(ev);
      }
    m->segs.clear();
  }
}

std::vector<PairEvent> EventTracker::events() const {
  std::vector<PairEvent> all(closed_.begin(), closed_.end());
  for (const Table* m : {&conflict_, &los_}) {
    const auto kind = m == &conflict_ ? PairEventKind::kConflict : PairEventKind::kLoS;
    for (const auto& seg : m->segs)
      for (const Live& live : seg) all.push_back(event_of(live, kind));
  }
  std::sort(all.begin(), all.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.start_s, x.kind, x.id_a, x.id_b) <
           std::tie(y.start_s, y.kind, y.id_a, y.id_b);
  });
  return all;
}

}  // namespace skylane::traffic
