#include "skylane/traffic/event_tracker.hpp"

#include <algorithm>
#include <tuple>

// How an update works. The tables are kept in the detector's output order, by the slots where
// each pair's UAVs were last seen and the ids in that slot order (the keys sk, pk); from one
// detection time to the next the same pairs are mostly in conflict and the slots mostly stay, so:
//  1. pass(): one merge of the observations (in slot order, read once, sequentially) with the
//     tables (in place): a pair seen at its keys takes the sample; an entry not seen clears or,
//     its hysteresis run out, closes. An observation with no entry at its keys is set aside: a
//     new pair, or a pair whose UAVs changed slots (swap-remove when a UAV leaves).
//  2. note_moves(), rekey(): a UAV seen at a slot other than its last one moved (every one of
//     its observations is set aside, as its entries are at its old slots): the entries with a
//     moved UAV (found by one scan of the id keys) take their new keys.
//  3. resolve(): the set-aside observations go to their moved entry, or open a new one.
// Moved and new entries go to a small side table, merged into the main one when it has grown
// (or the main one has many dead entries). Ageing an entry in step 1 that is then claimed in
// step 3 gives the same result as the plain rules: a clear mark is undone by the sighting (an
// open event's end is the last update's time), and an entry that expired is closed either way
// before the sighting opens a new event. Closed events are sorted by id key per kind and
// detection time, which is the order a table in id-key order would close them in.

namespace skylane::traffic {

namespace {

constexpr std::uint8_t kCleared = 1;  // not seen since end_s, within the hysteresis window
constexpr std::uint8_t kSevere = 2;   // LoS whose min_h_m went below rpz / 2
constexpr std::uint8_t kDead = 4;     // closed or moved to the side table: skipped until dropped
constexpr std::uint32_t kFlags = 7;
constexpr std::uint32_t kTickMask = (std::uint32_t{1} << 29) - 1;  // update indices, mod 2^29
constexpr std::uint32_t kNoSlot = 0xffffffffu;

// Items per share of the parallel passes (below it the hand-over costs more).
constexpr std::size_t kMinShare = 8192;

// Recent update times kept (a power of two dividing 2^29).
constexpr std::uint32_t kTimeRing = 4096;

std::uint64_t pack(std::uint32_t hi, std::uint32_t lo) { return (std::uint64_t{hi} << 32) | lo; }

// An entry's or an observation's keys: (sk, pk) as in EventTracker::Hot.
struct Key {
  std::uint64_t sk, pk;
  friend bool operator==(const Key&, const Key&) = default;
  friend bool operator<(const Key& x, const Key& y) {
    return x.sk < y.sk || (x.sk == y.sk && x.pk < y.pk);
  }
};
template <class Hot>
Key key_of(const Hot& h) {
  return {h.sk, h.pk};
}
// An observation's keys, its slots in either order.
Key obs_key(const Conflict& c) {
  if (c.slot_b < c.slot_a) return {pack(c.slot_b, c.slot_a), pack(c.id_b, c.id_a)};
  return {pack(c.slot_a, c.slot_b), pack(c.id_a, c.id_b)};
}
// The event's id key (id_a << 32) | id_b, id_a < id_b, from the ids in slot order.
std::uint64_t id_key(std::uint64_t pk) {
  const auto a = static_cast<std::uint32_t>(pk >> 32), b = static_cast<std::uint32_t>(pk);
  return pack(std::min(a, b), std::max(a, b));
}

}  // namespace

void EventTracker::Table::clear() {
  hot.clear();
  cold.clear();
  dead = 0;
}

void EventTracker::Table::reserve(std::size_t n) {
  hot.reserve(n);
  cold.reserve(n);
}

namespace {

// Room for n items, twice that when it must grow. Fresh memory costs a page fault per 4 KiB on
// first write (about 10 us on the VM measured), and a replaced buffer is written again in full;
// growing by a quarter wrote up to 5 times a table's final size, by doubling at most twice. The
// spare capacity is address space only until written.
template <class Buffer>
void make_room(Buffer& b, std::size_t n) {
  if (b.capacity() < n) b.reserve(2 * n);
}

}  // namespace

namespace {

// `main` = the live entries of main and side (both in key order, live keys disjoint), in place
// (no second buffer, so no fresh pages to fault in): main's dead entries dropped (forward), then
// side's live entries merged in from the back. Also the side table's rewrite with the new ones.
template <class Table>
void absorb(Table& main, const Table& side) {
  std::size_t w = 0;
  for (std::size_t i = 0; i < main.size(); ++i) {
    if (main.hot[i].state & kDead) continue;
    if (w != i) {
      main.hot[w] = main.hot[i];
      main.cold[w] = main.cold[i];
    }
    ++w;
  }
  const std::size_t n = w + side.live();
  make_room(main, n);
  main.hot.resize(n);
  main.cold.resize(n);
  main.dead = 0;
  std::size_t i = w, out = n;
  for (std::size_t j = side.size(); j-- > 0;) {
    if (side.hot[j].state & kDead) continue;
    while (i > 0 && key_of(side.hot[j]) < key_of(main.hot[i - 1])) {
      --i;
      --out;
      main.hot[out] = main.hot[i];
      main.cold[out] = main.cold[i];
    }
    --out;
    main.hot[out] = side.hot[j];
    main.cold[out] = side.cold[j];
  }
}

std::uint32_t since(std::uint32_t state) { return state >> 3; }
std::uint32_t streak_state(std::uint32_t tick, std::uint32_t flags) {
  return (tick & kTickMask) << 3 | flags;
}

}  // namespace

PairEvent EventTracker::event_of(const Hot& h, const Cold& c, PairEventKind kind) const {
  const bool cleared = (h.state & kCleared) != 0;
  const std::uint64_t ik = id_key(h.pk);
  PairEvent ev;
  ev.kind = kind;
  ev.id_a = static_cast<std::uint32_t>(ik >> 32);
  ev.id_b = static_cast<std::uint32_t>(ik & 0xffffffffu);
  ev.start_s = c.start_s;
  ev.end_s = cleared ? c.end_s : last_t_;
  ev.min_h_m = h.min_h_m;
  ev.min_v_m = h.min_v_m;
  ev.min_dcpa_m = h.min_dcpa_m;
  ev.phase_a = c.phase_a;
  ev.phase_b = c.phase_b;
  ev.samples = h.samples + (cleared ? 0 : ((tick_ - since(h.state)) & kTickMask) + 1);
  ev.severe = (h.state & kSevere) != 0;
  return ev;
}

namespace {

// A new event at t_s (update `tick`), its phases those of the UAVs of observation c (id_a's
// first), its first sighting's streak begun (the minima still to take). The keys stay.
template <class Hot, class Cold>
void open_event(Hot& h, Cold& k, double t_s, std::uint32_t tick, const Conflict& c,
                std::span<const std::uint8_t> phase_by_slot) {
  const bool swap = c.id_b < c.id_a;
  const std::uint8_t pa = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_a];
  const std::uint8_t pb = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_b];
  const std::uint64_t sk = h.sk, pk = h.pk;
  h = Hot{};
  h.sk = sk;
  h.pk = pk;
  h.state = streak_state(tick, 0);
  k = Cold{};
  k.start_s = t_s;
  k.end_s = t_s;
  k.phase_a = swap ? pb : pa;
  k.phase_b = swap ? pa : pb;
}

// The minima of one sighting. Branch-free (minsd): whether a sighting lowers a minimum is a coin
// toss for converging pairs, and the mispredicted branches cost more than the stores.
template <class Hot>
[[gnu::always_inline]] inline void take_minima(Hot& h, const Conflict& c, bool los_kind,
                                               double severe_h_m, std::uint64_t& severe) {
  h.min_h_m = std::min(h.min_h_m, c.geo.dist_h_m);
  h.min_v_m = std::min(h.min_v_m, c.geo.dist_v_m);
  h.min_dcpa_m = std::min(h.min_dcpa_m, c.geo.dcpa_m);
  if (los_kind && !(h.state & kSevere) && h.min_h_m < severe_h_m) {
    h.state |= kSevere;
    ++severe;
  }
}

// The live entry with key k in a table in key order, or its size.
template <class Table>
std::size_t find_live(const Table& tb, const Key& k) {
  std::size_t lo = 0, hi = tb.size();
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (key_of(tb.hot[mid]) < k)
      lo = mid + 1;
    else
      hi = mid;
  }
  if (lo < tb.size() && key_of(tb.hot[lo]) == k && !(tb.hot[lo].state & kDead)) return lo;
  return tb.size();
}

// First index in [lo, hi) of `keys` (any order) not below `key` by a binary search; in key order
// it splits them, otherwise it is just some split point.
template <class KeyAt>
std::size_t split_at(std::size_t lo, std::size_t hi, std::uint64_t key, const KeyAt& key_at) {
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (key_at(mid) < key)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

}  // namespace

// Step 1 for one share: slot keys [lo, hi) (hi unbounded in the last share), its entries of the
// four tables and the observations of that range. Both kinds in one pass over the conflicts (the
// LoS ones are a subset, in the same order). An observation out of order or out of the share's
// range is set aside as unsorted (step 3 looks its entry up).
struct EventTracker::Merge {
  // One kind's cursors: entries [mi, me) of the main table, [si, se) of the side one; the last
  // observation taken in order, with its entry (null: set aside); the share's findings.
  struct Cursor {
    Hot* mh;
    Cold* mc;
    Hot* sh;
    Cold* sc;
    std::size_t mi, me, si, se;
    Found* f;
    bool any = false;    // an observation was taken in order
    Key last{0, 0};      // the last one's keys (any)
    Hot* target = nullptr;  // its entry (null: set aside)
  };

  const EventTracker& tr;
  std::span<const Conflict> cs;
  std::span<const std::uint8_t> phase_by_slot;
  double t_s, hyst_s, severe_h_m;
  std::uint32_t tick;
  std::uint64_t lo, hi;
  bool last_share;

  // Not seen at this detection time: clear from now on (its streak joins its samples), or
  // closed once the hysteresis ran out. Entry i of the side table (Side) or the main one; one
  // still live is listed for the re-key (the only entries that may have moved UAVs).
  template <std::size_t Q, bool Side>
  [[gnu::always_inline]] void age(Cursor& cu, std::size_t i) const {
    Hot& h = Side ? cu.sh[i] : cu.mh[i];
    Cold& k = Side ? cu.sc[i] : cu.mc[i];
    Found& f = *cu.f;
    if (h.state & kDead) return;
    if (!(h.state & kCleared)) {
      h.samples += (tick - since(h.state)) & kTickMask;
      // The clearance's update index takes the streak's place (no streak runs while clear).
      h.state = streak_state(tick, (h.state & kFlags) | kCleared);
      k.end_s = t_s;
      f.aged[Side].push_back(static_cast<std::uint32_t>(i));
      return;
    }
    // Its end_s is the time of the update it cleared at: read from the ring of recent update
    // times (so the cold part is not read every update while it waits), from cold when older.
    const std::uint32_t at = since(h.state);
    const double end_s =
        ((tick - at) & kTickMask) < kTimeRing ? tr.times_[at % kTimeRing] : k.end_s;
    if (t_s - end_s > hyst_s)
      close<Q>(h, k, Side ? f.dead_side : f.dead_main, f);
    else
      f.aged[Side].push_back(static_cast<std::uint32_t>(i));
  }
  template <std::size_t Q>
  [[gnu::noinline]] void close(Hot& h, const Cold& k, std::size_t& dead, Found& f) const {
    f.closed.push_back(tr.event_of(h, k, Q == 1 ? PairEventKind::kLoS : PairEventKind::kConflict));
    h.state |= kDead;
    ++dead;
  }

  // One observation for kind Q, keys (sk, pk) when slot_a < slot_b (a detector's output; else
  // they match no entry's). Mostly the next entry of one table is the pair, live and seen at the
  // last update too, or entries not seen lie before it (aged here). New pairs, re-onsets,
  // repeats and disorder take slow().
  template <std::size_t Q>
  [[gnu::always_inline]] void take(Cursor& cu, const Conflict& c, std::size_t j, std::uint64_t sk,
                                   std::uint64_t pk) {
    const Key k{sk, pk};
    const auto seen = [&](Hot& h) {  // the pair's live entry, seen at the last update too
      cu.any = true;
      cu.last = k;
      cu.target = &h;
      take_minima(h, c, Q == 1, severe_h_m, cu.f->severe);
    };
    // The next entries of the two tables below the pair's keys are not seen in this update; the
    // main table's next entry is past the last observation taken in order (so is the pair when
    // it matches it), the side table's may not be.
    while (c.slot_a < c.slot_b) {
      if (cu.mi < cu.me) {
        Hot& h = cu.mh[cu.mi];
        if (h.sk == sk && h.pk == pk) {
          if (h.state & (kCleared | kDead)) break;
          ++cu.mi;
          seen(h);
          return;
        }
        if (key_of(h) < k) {
          age<Q, false>(cu, cu.mi++);
          continue;
        }
      }
      if (cu.si < cu.se) {
        Hot& h = cu.sh[cu.si];
        if (h.sk == sk && h.pk == pk) {
          if ((h.state & (kCleared | kDead)) || !(cu.last < k)) break;
          ++cu.si;
          seen(h);
          return;
        }
        if (key_of(h) < k) {
          age<Q, true>(cu, cu.si++);
          continue;
        }
      }
      break;
    }
    slow<Q>(cu, c, j);
  }

  template <std::size_t Q>
  [[gnu::noinline]] void slow(Cursor& cu, const Conflict& c, std::size_t j) {
    constexpr bool los_kind = Q == 1;
    Found& f = *cu.f;
    const Key k = obs_key(c);
    if (cu.any) {
      const Key prev = cu.last;
      if (k == prev) {  // the same pair again in this update
        if (cu.target != nullptr) {
          cu.target->samples += 1;
          take_minima(*cu.target, c, los_kind, severe_h_m, f.severe);
        } else {
          f.unmatched.push_back(static_cast<std::uint32_t>(j));
        }
        return;
      }
      if (k < prev) {
        f.unsorted = true;
        f.unmatched.push_back(static_cast<std::uint32_t>(j));
        return;
      }
    }
    if (k.sk < lo || (!last_share && k.sk >= hi)) {
      f.unsorted = true;
      f.unmatched.push_back(static_cast<std::uint32_t>(j));
      return;
    }
    cu.any = true;
    cu.last = k;
    cu.target = nullptr;
    // The entries below the pair in either table are not seen; the order entries are aged in
    // does not matter. A live key is in one table only.
    for (; cu.mi < cu.me && key_of(cu.mh[cu.mi]) < k; ++cu.mi) age<Q, false>(cu, cu.mi);
    for (; cu.si < cu.se && key_of(cu.sh[cu.si]) < k; ++cu.si) age<Q, true>(cu, cu.si);
    Hot* h = nullptr;
    Cold* cold = nullptr;
    if (cu.mi < cu.me && key_of(cu.mh[cu.mi]) == k) {
      if (!(cu.mh[cu.mi].state & kDead)) {
        h = &cu.mh[cu.mi];
        cold = &cu.mc[cu.mi];
      }
      ++cu.mi;
    }
    if (h == nullptr && cu.si < cu.se && key_of(cu.sh[cu.si]) == k) {
      if (!(cu.sh[cu.si].state & kDead)) {
        h = &cu.sh[cu.si];
        cold = &cu.sc[cu.si];
      }
      ++cu.si;
    }
    if (h == nullptr) {
      f.unmatched.push_back(static_cast<std::uint32_t>(j));
      return;
    }
    cu.target = h;
    if (h->state & kCleared) {
      if (t_s - cold->end_s > hyst_s) {
        // Expired: the hysteresis ran out while clear; this onset opens a new event in its place.
        f.closed.push_back(
            tr.event_of(*h, *cold, los_kind ? PairEventKind::kLoS : PairEventKind::kConflict));
        open_event(*h, *cold, t_s, tick, c, phase_by_slot);
        ++f.onsets;
      } else {
        h->state = streak_state(tick, h->state & kFlags & ~kCleared);  // a re-onset continues
      }
    }
    take_minima(*h, c, los_kind, severe_h_m, f.severe);
  }

  void run(Cursor (&cur)[2], std::size_t ob, std::size_t oe) {
    for (std::size_t j = ob; j < oe; ++j) {
      const Conflict& c = cs[j];
      const std::uint64_t sk = pack(c.slot_a, c.slot_b), pk = pack(c.id_a, c.id_b);
      take<0>(cur[0], c, j, sk, pk);
      if (c.geo.los) take<1>(cur[1], c, j, sk, pk);
    }
    for (Cursor& cu = cur[0]; cu.mi < cu.me; ++cu.mi) age<0, false>(cu, cu.mi);
    for (Cursor& cu = cur[0]; cu.si < cu.se; ++cu.si) age<0, true>(cu, cu.si);
    for (Cursor& cu = cur[1]; cu.mi < cu.me; ++cu.mi) age<1, false>(cu, cu.mi);
    for (Cursor& cu = cur[1]; cu.si < cu.se; ++cu.si) age<1, true>(cu, cu.si);
  }
};

// Step 1, in shares: each takes a slot-key range (Merge); outputs joined in share order.
void EventTracker::pass(double t_s, std::span<const Conflict> conflicts,
                        std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  const std::size_t m = conflicts.size();
  const std::size_t n = kinds_[0].main.size();
  const std::size_t parts = pool != nullptr ? static_cast<std::size_t>(pool->size()) : 1;
  const std::size_t p = parts > 1 && std::max(m, n) >= kMinShare * parts ? parts : 1;
  if (shares_.size() < p) shares_.resize(p);
  passes_ = p;
  // Share kk: slot keys [bound_[kk], bound_[kk + 1]) (the last one unbounded); its start in the
  // four tables (conflict main, side, LoS main, side) and the observations: range_[5 kk ..]
  // (each up to the next share's start). The bounds split the larger of the conflict table and
  // the observations evenly.
  constexpr std::size_t kR = 5;
  Table* tables[4] = {&kinds_[0].main, &kinds_[0].side, &kinds_[1].main, &kinds_[1].side};
  bound_.assign(p + 1, 0);
  range_.assign(kR * (p + 1), 0);
  for (std::size_t t = 0; t < 4; ++t) range_[kR * p + t] = tables[t]->size();
  range_[kR * p + 4] = m;
  for (std::size_t kk = 1; kk < p; ++kk) {
    const std::uint64_t key =
        m >= n ? obs_key(conflicts[m * kk / p]).sk : kinds_[0].main.hot[n * kk / p].sk;
    bound_[kk] = std::max(bound_[kk - 1], key);
    for (std::size_t t = 0; t < 4; ++t)
      range_[kR * kk + t] = split_at(0, tables[t]->size(), bound_[kk],
                                     [&](std::size_t i) { return tables[t]->hot[i].sk; });
    range_[kR * kk + 4] = std::max(
        range_[kR * kk - 1],
        split_at(0, m, bound_[kk], [&](std::size_t j) { return obs_key(conflicts[j]).sk; }));
  }
  const auto share = [&](int kk_) {
    const auto kk = static_cast<std::size_t>(kk_);
    Share& sh = shares_[kk];
    for (Found& f : sh.kind) {
      f.unmatched.clear();
      f.aged[0].clear();
      f.aged[1].clear();
      f.closed.clear();
      f.onsets = f.severe = 0;
      f.dead_main = f.dead_side = 0;
      f.unsorted = false;
    }
    Merge mg{*this,  conflicts,    phase_by_slot,  t_s, sep_.hysteresis_s, 0.5 * sep_.rpz_m,
             tick_,  bound_[kk],   bound_[kk + 1], kk + 1 == p};
    Merge::Cursor cur[2];
    for (std::size_t q = 0; q < 2; ++q) {
      Table& mt = *tables[2 * q];
      Table& st = *tables[2 * q + 1];
      cur[q] = {mt.hot.data(),
                mt.cold.data(),
                st.hot.data(),
                st.cold.data(),
                range_[kR * kk + 2 * q],
                range_[kR * (kk + 1) + 2 * q],
                range_[kR * kk + 2 * q + 1],
                range_[kR * (kk + 1) + 2 * q + 1],
                &sh.kind[q]};
    }
    mg.run(cur, range_[kR * kk + 4], range_[kR * (kk + 1) + 4]);
  };
  if (p > 1)
    pool->run(share);
  else
    share(0);

  for (std::size_t q = 0; q < 2; ++q) {
    unmatched_[q].clear();
    tick_closed_[q].clear();
    bool unsorted = false;
    for (std::size_t kk = 0; kk < p; ++kk) {
      const Found& f = shares_[kk].kind[q];
      unmatched_[q].insert(unmatched_[q].end(), f.unmatched.begin(), f.unmatched.end());
      tick_closed_[q].insert(tick_closed_[q].end(), f.closed.begin(), f.closed.end());
      (q == 0 ? counters_.conflicts : counters_.los) += f.onsets;
      counters_.severe_los += f.severe;
      kinds_[q].main.dead += f.dead_main;
      kinds_[q].side.dead += f.dead_side;
      unsorted = unsorted || f.unsorted;
    }
    // Set aside in order, unless some were out of order: then by keys, then input order.
    if (unsorted)
      std::sort(unmatched_[q].begin(), unmatched_[q].end(), [&](std::uint32_t x, std::uint32_t y) {
        const Key kx = obs_key(conflicts[x]), ky = obs_key(conflicts[y]);
        return kx < ky || (kx == ky && x < y);
      });
    unsorted_[q] = unsorted;
  }
}

// Step 2a: the UAVs of the set-aside observations that are not at their last slot moved (an id
// seen for the first time has no entries yet and only takes its slot).
void EventTracker::note_moves(std::span<const Conflict> conflicts) {
  for (const std::uint32_t ci : unmatched_[0]) {
    const Conflict& c = conflicts[ci];
    for (const auto& [id, slot] : {std::pair{c.id_a, c.slot_a}, std::pair{c.id_b, c.slot_b}}) {
      if (id >= last_slot_.size()) {
        last_slot_.resize(std::size_t{id} + 1, kNoSlot);
        moved_id_.resize(std::size_t{id} + 1, 0);
      }
      const std::uint32_t old = last_slot_[id];
      if (old == slot) continue;
      last_slot_[id] = slot;
      if (old != kNoSlot && !moved_id_[id]) {
        moved_id_[id] = 1;
        moved_ids_.push_back(id);
      }
    }
  }
}

// Step 2b: every live entry with a moved UAV leaves its table (dead there) for moved_, with the
// keys of its UAVs' current slots; moved_ in key order. Only entries the pass did not see can
// hold a moved UAV at its old slot (a sighting puts both UAVs at the entry's slots), so only the
// pass's aged lists are read, each share's by its thread.
void EventTracker::rekey(std::size_t q, WorkerPool* pool) {
  moved_.clear();
  if (moved_ids_.empty()) return;
  Kind& k = kinds_[q];
  const auto share = [&](int kk_) {
    Share& sh = shares_[static_cast<std::size_t>(kk_)];
    sh.moved.clear();
    sh.dead_main = sh.dead_side = 0;
    for (const bool side : {false, true}) {
      Table& tb = side ? k.side : k.main;
      for (const std::uint32_t i : sh.kind[q].aged[side]) {
        Hot& h = tb.hot[i];
        const auto ia = static_cast<std::uint32_t>(h.pk >> 32);
        const auto ib = static_cast<std::uint32_t>(h.pk & 0xffffffffu);
        if ((!moved_id_[ia] && !moved_id_[ib]) || (h.state & kDead)) continue;
        const std::uint32_t sa = last_slot_[ia], sb = last_slot_[ib];
        const Key nk = sb < sa ? Key{pack(sb, sa), pack(ib, ia)} : Key{pack(sa, sb), h.pk};
        if (nk == key_of(h)) continue;
        Moved mv{h, tb.cold[i]};
        mv.hot.sk = nk.sk;
        mv.hot.pk = nk.pk;
        sh.moved.push_back(mv);
        h.state |= kDead;
        ++(side ? sh.dead_side : sh.dead_main);
      }
    }
  };
  if (passes_ > 1)
    pool->run(share);
  else
    share(0);
  for (std::size_t kk = 0; kk < passes_; ++kk) {
    const Share& sh = shares_[kk];
    moved_.insert(moved_.end(), sh.moved.begin(), sh.moved.end());
    k.main.dead += sh.dead_main;
    k.side.dead += sh.dead_side;
  }
  std::sort(moved_.begin(), moved_.end(),
            [](const Moved& x, const Moved& y) { return key_of(x.hot) < key_of(y.hot); });
}

// Step 3 for one kind: each group of set-aside observations of one pair (in key order) goes to
// its moved entry, or (when some were out of order) to its entry in the tables, or opens a new
// event; the new and moved entries join the side table, which joins the main one when large.
void EventTracker::resolve(std::size_t q, double t_s, std::span<const Conflict> conflicts,
                           std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  Kind& kd = kinds_[q];
  const bool los_kind = q == 1;
  const auto kind = los_kind ? PairEventKind::kLoS : PairEventKind::kConflict;
  std::vector<std::uint32_t>& unmatched = unmatched_[q];
  std::vector<PairEvent>& tick_closed = tick_closed_[q];
  const double hyst_s = sep_.hysteresis_s;
  const double severe_h_m = 0.5 * sep_.rpz_m;
  std::uint64_t& onsets = los_kind ? counters_.los : counters_.conflicts;
  if (!los_kind) note_moves(conflicts);
  rekey(q, pool);
  // The new and moved entries, in key order (counted first, for one reservation).
  Table& fr = fresh_;
  std::size_t groups = 0;
  for (std::size_t u = 0; u < unmatched.size(); ++u)
    groups += u == 0 || obs_key(conflicts[unmatched[u]]) != obs_key(conflicts[unmatched[u - 1]]);
  fr.clear();
  // With empty tables (the first detection time) this becomes the main table: room to grow, so
  // that its compactions do not move it to fresh pages.
  const std::size_t need = groups + moved_.size();
  if (kd.main.live() == 0 && kd.side.live() == 0)
    make_room(fr, need);
  else
    fr.reserve(need);
  std::size_t r = 0;  // moved_ cursor
  const std::uint32_t tick = tick_;
  for (std::size_t u = 0; u < unmatched.size();) {
    const Conflict& c0 = conflicts[unmatched[u]];
    const Key k = obs_key(c0);
    std::size_t u1 = u + 1;
    while (u1 < unmatched.size() && obs_key(conflicts[unmatched[u1]]) == k) ++u1;
    for (; r < moved_.size() && key_of(moved_[r].hot) < k; ++r)
      fr.push(moved_[r].hot, moved_[r].cold);
    // The pair's entry: moved here, or (observations out of order) in place in a table, or new.
    Hot* h = nullptr;
    Cold* cold = nullptr;
    const bool moved = r < moved_.size() && key_of(moved_[r].hot) == k;
    if (moved) {
      h = &moved_[r].hot;
      cold = &moved_[r].cold;
    } else if (unsorted_[q]) {
      for (Table* tb : {&kd.main, &kd.side}) {
        const std::size_t at = find_live(*tb, k);
        if (h == nullptr && at < tb->size()) {
          h = &tb->hot[at];
          cold = &tb->cold[at];
        }
      }
    }
    Hot fresh_hot;
    Cold fresh_cold;
    bool opened = false;
    if (h == nullptr) {
      fresh_hot.sk = k.sk;
      fresh_hot.pk = k.pk;
      h = &fresh_hot;
      cold = &fresh_cold;
      open_event(*h, *cold, t_s, tick, c0, phase_by_slot);
      ++onsets;
      opened = true;
    } else if ((h->state & kCleared) && t_s - cold->end_s > hyst_s) {
      // Not reached with step 1 having aged every unseen entry; kept for the rule's sake.
      tick_closed.push_back(event_of(*h, *cold, kind));
      open_event(*h, *cold, t_s, tick, c0, phase_by_slot);
      ++onsets;
      opened = true;
    }
    for (; u < u1; ++u) {
      if (opened) {
        opened = false;  // the streak just begun counts this sighting
      } else if (h->state & kCleared) {
        h->state = streak_state(tick, h->state & kFlags & ~kCleared);
      } else {
        h->samples += 1;  // already seen in this update (step 1 ages every unseen entry)
      }
      take_minima(*h, conflicts[unmatched[u]], los_kind, severe_h_m, counters_.severe_los);
    }
    if (moved) {
      fr.push(moved_[r].hot, moved_[r].cold);
      ++r;
    } else if (h == &fresh_hot) {
      fr.push(fresh_hot, fresh_cold);
    }
  }
  for (; r < moved_.size(); ++r) fr.push(moved_[r].hot, moved_[r].cold);

  // This detection time's closed events of the kind, by id key.
  std::sort(tick_closed.begin(), tick_closed.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.id_a, x.id_b) < std::tie(y.id_a, y.id_b);
  });
  // The closed events only grow: four times the room when full (a vector's doubling wrote twice
  // their size, this about 4/3; see make_room).
  if (const std::size_t n = closed_.size() + tick_closed.size(); closed_.capacity() < n)
    closed_.reserve(4 * n);
  closed_.insert(closed_.end(), tick_closed.begin(), tick_closed.end());

  if (kd.main.live() == 0 && kd.side.live() == 0) {  // e.g. the first detection time
    std::swap(kd.main, fr);
    kd.side.clear();
    return;
  }
  if (fr.size() > 0 || kd.side.dead > 0) absorb(kd.side, fr);
  // The main table is rewritten when the side table reaches an eighth of it (the side table is
  // rewritten at every update, the main one only here) or its dead entries a quarter.
  if (8 * kd.side.size() > kd.main.size() || 4 * kd.main.dead > kd.main.size()) {
    absorb(kd.main, kd.side);
    kd.side.clear();
  }
}

void EventTracker::update(double t_s, std::span<const Conflict> conflicts,
                          std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  tick_ = (tick_ + 1) & kTickMask;
  if (times_.empty()) times_.assign(kTimeRing, 0.0);
  times_[tick_ % kTimeRing] = t_s;
  // Conflicts first, then LoS: each kind closes its expired events in id-key order.
  pass(t_s, conflicts, phase_by_slot, pool);
  resolve(0, t_s, conflicts, phase_by_slot, pool);
  resolve(1, t_s, conflicts, phase_by_slot, pool);
  for (const std::uint32_t id : moved_ids_) moved_id_[id] = 0;
  moved_ids_.clear();
  last_t_ = t_s;
}

void EventTracker::record_collision(double t_s, std::uint32_t id_a, std::uint32_t id_b) {
  counters_.collisions += 1;
  collisions_.push_back({t_s, id_a, id_b});
}

void EventTracker::finish(double t_s) {
  for (int kind = 0; kind < 2; ++kind) {
    Kind& k = kinds_[kind];
    std::vector<PairEvent>& tick_closed = tick_closed_[0];
    tick_closed.clear();
    for (const Table* tb : {&k.main, &k.side})
      for (std::size_t i = 0; i < tb->size(); ++i) {
        const Hot& h = tb->hot[i];
        if (h.state & kDead) continue;
        PairEvent ev = event_of(h, tb->cold[i], static_cast<PairEventKind>(kind));
        if (!(h.state & kCleared)) {
          ev.end_s = t_s;
          ev.open_at_end = true;
        }
        tick_closed.push_back(ev);
      }
    std::sort(tick_closed.begin(), tick_closed.end(), [](const PairEvent& x, const PairEvent& y) {
      return std::tie(x.id_a, x.id_b) < std::tie(y.id_a, y.id_b);
    });
    closed_.insert(closed_.end(), tick_closed.begin(), tick_closed.end());
    k.main.clear();
    k.side.clear();
  }
}

std::vector<PairEvent> EventTracker::events() const {
  std::vector<PairEvent> all(closed_.begin(), closed_.end());
  for (int kind = 0; kind < 2; ++kind)
    for (const Table* tb : {&kinds_[kind].main, &kinds_[kind].side})
      for (std::size_t i = 0; i < tb->size(); ++i)
        if (!(tb->hot[i].state & kDead))
          all.push_back(event_of(tb->hot[i], tb->cold[i], static_cast<PairEventKind>(kind)));
  std::sort(all.begin(), all.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.start_s, x.kind, x.id_a, x.id_b) <
           std::tie(y.start_s, y.kind, y.id_a, y.id_b);
  });
  return all;
}

}  // namespace skylane::traffic
