#include "skylane/traffic/event_tracker.hpp"

#include <algorithm>
#include <tuple>

// How an update works. The tables are kept in the detector's output order, by the slots where
// each pair's UAVs were last seen (slot key), then by id key; from one detection time to the
// next the same pairs are mostly in conflict and the slots mostly stay, so:
//  1. pass(): one merge of the observations (in slot order, read once, sequentially) with the
//     tables (in place): a pair seen at its slot key takes the sample; an entry not seen clears
//     or, its hysteresis run out, closes. An observation with no entry at its slot key is set
//     aside: a new pair, or a pair whose UAVs changed slots (swap-remove when a UAV leaves).
//  2. note_moves(), rekey(): a UAV seen at a slot other than its last one moved (every one of
//     its observations is set aside, as its entries are at its old slots): the entries with a
//     moved UAV (found by one scan of the id keys) take their new slot key.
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

std::uint64_t slot_key(const Conflict& c) {
  return (std::uint64_t{std::min(c.slot_a, c.slot_b)} << 32) | std::max(c.slot_a, c.slot_b);
}
std::uint64_t id_key(const Conflict& c) {
  return (std::uint64_t{std::min(c.id_a, c.id_b)} << 32) | std::max(c.id_a, c.id_b);
}
bool key_less(std::uint64_t s0, std::uint64_t i0, std::uint64_t s1, std::uint64_t i1) {
  return s0 < s1 || (s0 == s1 && i0 < i1);
}

}  // namespace

void EventTracker::Table::clear() {
  sk.clear();
  ik.clear();
  hot.clear();
  cold.clear();
  dead = 0;
}

void EventTracker::Table::resize(std::size_t n) {
  sk.resize(n);
  ik.resize(n);
  hot.resize(n);
  cold.resize(n);
}

void EventTracker::Table::set(std::size_t at, std::uint64_t s, std::uint64_t i, const Hot& h,
                              const Cold& c) {
  sk[at] = s;
  ik[at] = i;
  hot[at] = h;
  cold[at] = c;
}

namespace {

// `out` = the live entries of a and b (both in key order, keys disjoint), in key order.
template <class Table>
void merge_live(Table& out, const Table& a, const Table& b) {
  out.clear();
  out.resize(a.live() + b.live());
  std::size_t i = 0, j = 0, w = 0;
  while (i < a.size() || j < b.size()) {
    if (i < a.size() && (a.hot[i].state & kDead)) {
      ++i;
    } else if (j < b.size() && (b.hot[j].state & kDead)) {
      ++j;
    } else if (j >= b.size() || (i < a.size() && key_less(a.sk[i], a.ik[i], b.sk[j], b.ik[j]))) {
      out.set(w++, a.sk[i], a.ik[i], a.hot[i], a.cold[i]);
      ++i;
    } else {
      out.set(w++, b.sk[j], b.ik[j], b.hot[j], b.cold[j]);
      ++j;
    }
  }
}

std::uint32_t since(std::uint32_t state) { return state >> 3; }
std::uint32_t streak_state(std::uint32_t tick, std::uint32_t flags) {
  return (tick & kTickMask) << 3 | flags;
}

}  // namespace

PairEvent EventTracker::event_of(std::uint64_t ik, const Hot& h, const Cold& c,
                                 PairEventKind kind) const {
  const bool cleared = (h.state & kCleared) != 0;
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
// first), its first sighting's streak begun (the minima still to take).
template <class Hot, class Cold>
void open_event(Hot& h, Cold& k, double t_s, std::uint32_t tick, const Conflict& c,
                std::span<const std::uint8_t> phase_by_slot) {
  const bool swap = c.id_b < c.id_a;
  const std::uint8_t pa = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_a];
  const std::uint8_t pb = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_b];
  h = Hot{};
  h.state = streak_state(tick, 0);
  k = Cold{};
  k.start_s = t_s;
  k.end_s = t_s;
  k.phase_a = swap ? pb : pa;
  k.phase_b = swap ? pa : pb;
}

// The minima of one sighting (written only when lowered).
template <class Hot>
void take_minima(Hot& h, const Conflict& c, bool los_kind, double severe_h_m,
                 std::uint64_t& severe) {
  if (c.geo.dist_h_m < h.min_h_m) {
    h.min_h_m = c.geo.dist_h_m;
    if (los_kind && !(h.state & kSevere) && h.min_h_m < severe_h_m) {
      h.state |= kSevere;
      ++severe;
    }
  }
  if (c.geo.dist_v_m < h.min_v_m) h.min_v_m = c.geo.dist_v_m;
  if (c.geo.dcpa_m < h.min_dcpa_m) h.min_dcpa_m = c.geo.dcpa_m;
}

// The live entry with keys (s, i) in a table in key order, or its size.
template <class Table>
std::size_t find_live(const Table& tb, std::uint64_t s, std::uint64_t i) {
  std::size_t lo = 0, hi = tb.size();
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (key_less(tb.sk[mid], tb.ik[mid], s, i))
      lo = mid + 1;
    else
      hi = mid;
  }
  if (lo < tb.size() && tb.sk[lo] == s && tb.ik[lo] == i && !(tb.hot[lo].state & kDead))
    return lo;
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

// Step 1 for one kind: each share takes a slot-key range, its entries of both tables and the
// observations (the conflict pass: every conflict; the LoS pass: obs) of that range; an
// observation out of order or out of its share's range is set aside as unsorted (step 3 looks
// its entry up). Outputs joined in share order.
void EventTracker::pass(Kind& k, PairEventKind kind, double t_s,
                        std::span<const Conflict> conflicts, std::span<const std::uint32_t> obs,
                        std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  const bool all = kind == PairEventKind::kConflict;
  const bool los_kind = !all;
  const double hyst_s = sep_.hysteresis_s;
  const double severe_h_m = 0.5 * sep_.rpz_m;
  const std::size_t m = all ? conflicts.size() : obs.size();
  const auto at = [&](std::size_t j) {
    return all ? static_cast<std::uint32_t>(j) : obs[j];
  };
  const std::size_t n = k.main.size();
  const std::size_t parts = pool != nullptr ? static_cast<std::size_t>(pool->size()) : 1;
  const std::size_t p = parts > 1 && std::max(m, n) >= kMinShare * parts ? parts : 1;
  if (shares_.size() < p) shares_.resize(p);
  // Share kk: slot keys [bound_[kk], bound_[kk + 1]) (the last one unbounded), main entries
  // range_[3 kk] .., side entries range_[3 kk + 1] .., observations range_[3 kk + 2] .. (each up
  // to the next share's start). The bounds split the larger of the table and the observations.
  bound_.assign(p + 1, 0);
  range_.assign(3 * (p + 1), 0);
  range_[3 * p] = n;
  range_[3 * p + 1] = k.side.size();
  range_[3 * p + 2] = m;
  for (std::size_t kk = 1; kk < p; ++kk) {
    const std::uint64_t key =
        m >= n ? slot_key(conflicts[at(m * kk / p)]) : k.main.sk[n * kk / p];
    bound_[kk] = std::max(bound_[kk - 1], key);
    range_[3 * kk] = split_at(0, n, bound_[kk], [&](std::size_t i) { return k.main.sk[i]; });
    range_[3 * kk + 1] =
        split_at(0, k.side.size(), bound_[kk], [&](std::size_t i) { return k.side.sk[i]; });
    range_[3 * kk + 2] =
        std::max(range_[3 * kk - 1], split_at(0, m, bound_[kk], [&](std::size_t j) {
                   return slot_key(conflicts[at(j)]);
                 }));
  }
  const auto share = [&](int kk_) {
    const auto kk = static_cast<std::size_t>(kk_);
    Share& sh = shares_[kk];
    sh.unmatched.clear();
    sh.los.clear();
    sh.closed.clear();
    sh.onsets = sh.severe = 0;
    sh.dead_main = sh.dead_side = 0;
    sh.unsorted = false;
    const std::uint64_t lo = bound_[kk], hi = bound_[kk + 1];
    const bool last = kk + 1 == p;
    Table& mt = k.main;
    Table& st = k.side;
    std::size_t mi = range_[3 * kk], me = range_[3 * kk + 3];
    std::size_t si = range_[3 * kk + 1], se = range_[3 * kk + 4];
    const std::size_t ob = range_[3 * kk + 2], oe = range_[3 * kk + 5];
    const std::uint32_t tick = tick_;
    // Not seen at this detection time: clear from now on (its streak joins its samples), or
    // closed once the hysteresis ran out.
    const auto age = [&](Table& tb, std::size_t i, std::size_t& dead) {
      Hot& h = tb.hot[i];
      if (h.state & kDead) return;
      if (!(h.state & kCleared)) {
        h.samples += (tick - since(h.state)) & kTickMask;
        h.state = (h.state & kFlags) | kCleared;
        tb.cold[i].end_s = t_s;
      } else if (t_s - tb.cold[i].end_s > hyst_s) {
        sh.closed.push_back(event_of(tb.ik[i], h, tb.cold[i], kind));
        h.state |= kDead;
        ++dead;
      }
    };
    std::uint64_t psk = 0, pik = 0;  // keys of the last observation taken in order
    bool have_prev = false;
    Hot* target = nullptr;  // its entry (null: set aside)
    for (std::size_t j = ob; j < oe; ++j) {
      const std::uint32_t ci = at(j);
      const Conflict& c = conflicts[ci];
      if (all && c.geo.los) sh.los.push_back(ci);
      const std::uint64_t s = slot_key(c), i = id_key(c);
      if (have_prev && s == psk && i == pik) {  // the same pair again in this update
        if (target != nullptr) {
          target->samples += 1;
          take_minima(*target, c, los_kind, severe_h_m, sh.severe);
        } else {
          sh.unmatched.push_back(ci);
        }
        continue;
      }
      if ((have_prev && key_less(s, i, psk, pik)) || s < lo || (!last && s >= hi)) {
        sh.unsorted = true;
        sh.unmatched.push_back(ci);
        continue;
      }
      have_prev = true;
      psk = s;
      pik = i;
      while (mi < me && key_less(mt.sk[mi], mt.ik[mi], s, i)) age(mt, mi++, sh.dead_main);
      while (si < se && key_less(st.sk[si], st.ik[si], s, i)) age(st, si++, sh.dead_side);
      target = nullptr;
      Table* tb = nullptr;
      std::size_t at_i = 0;
      if (mi < me && mt.sk[mi] == s && mt.ik[mi] == i) {
        if (!(mt.hot[mi].state & kDead)) {
          tb = &mt;
          at_i = mi;
        }
        ++mi;
      }
      if (tb == nullptr && si < se && st.sk[si] == s && st.ik[si] == i) {
        if (!(st.hot[si].state & kDead)) {
          tb = &st;
          at_i = si;
        }
        ++si;
      }
      if (tb == nullptr) {
        sh.unmatched.push_back(ci);
        continue;
      }
      Hot& h = tb->hot[at_i];
      target = &h;
      if (h.state & kCleared) {
        Cold& k = tb->cold[at_i];
        if (t_s - k.end_s > hyst_s) {
          // Expired: the hysteresis ran out while clear; this onset opens a new event in its
          // place.
          sh.closed.push_back(event_of(i, h, k, kind));
          open_event(h, k, t_s, tick, c, phase_by_slot);
          ++sh.onsets;
        } else {
          h.state = streak_state(tick, h.state & kFlags & ~kCleared);  // a re-onset continues
        }
      }
      take_minima(h, c, los_kind, severe_h_m, sh.severe);
    }
    while (mi < me) age(mt, mi++, sh.dead_main);
    while (si < se) age(st, si++, sh.dead_side);
  };
  if (p > 1)
    pool->run(share);
  else
    share(0);

  unmatched_.clear();
  tick_closed_.clear();
  if (all) los_obs_.clear();
  bool unsorted = false;
  for (std::size_t kk = 0; kk < p; ++kk) {
    const Share& sh = shares_[kk];
    unmatched_.insert(unmatched_.end(), sh.unmatched.begin(), sh.unmatched.end());
    tick_closed_.insert(tick_closed_.end(), sh.closed.begin(), sh.closed.end());
    if (all) los_obs_.insert(los_obs_.end(), sh.los.begin(), sh.los.end());
    (all ? counters_.conflicts : counters_.los) += sh.onsets;
    counters_.severe_los += sh.severe;
    k.main.dead += sh.dead_main;
    k.side.dead += sh.dead_side;
    unsorted = unsorted || sh.unsorted;
  }
  // Set aside in order, unless some were out of order: then by keys, then input order.
  if (unsorted)
    std::sort(unmatched_.begin(), unmatched_.end(), [&](std::uint32_t x, std::uint32_t y) {
      const std::uint64_t sx = slot_key(conflicts[x]), sy = slot_key(conflicts[y]);
      const std::uint64_t ix = id_key(conflicts[x]), iy = id_key(conflicts[y]);
      return std::tie(sx, ix, x) < std::tie(sy, iy, y);
    });
  unsorted_ = unsorted;
}

// Step 2a: the UAVs of the set-aside observations that are not at their last slot moved (an id
// seen for the first time has no entries yet and only takes its slot).
void EventTracker::note_moves(std::span<const Conflict> conflicts) {
  for (const std::uint32_t ci : unmatched_) {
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
// slot key of its UAVs' current slots; moved_ in key order.
void EventTracker::rekey(Kind& k, WorkerPool* pool) {
  moved_.clear();
  if (moved_ids_.empty()) return;
  const std::size_t n = k.main.size(), total = n + k.side.size();
  const std::size_t parts = pool != nullptr ? static_cast<std::size_t>(pool->size()) : 1;
  if (shares_.size() < parts) shares_.resize(parts);
  const int used = WorkerPool::for_shares(
      pool, total, kMinShare, [&](int kk, std::size_t b, std::size_t e) {
        Share& sh = shares_[static_cast<std::size_t>(kk)];
        sh.moved.clear();
        sh.dead_main = sh.dead_side = 0;
        for (std::size_t g = b; g < e; ++g) {
          Table& tb = g < n ? k.main : k.side;
          const std::size_t i = g < n ? g : g - n;
          const std::uint64_t ik = tb.ik[i];
          const auto ia = static_cast<std::uint32_t>(ik >> 32);
          const auto ib = static_cast<std::uint32_t>(ik & 0xffffffffu);
          if (!moved_id_[ia] && !moved_id_[ib]) continue;
          Hot& h = tb.hot[i];
          if (h.state & kDead) continue;
          const std::uint32_t sa = last_slot_[ia], sb = last_slot_[ib];
          const std::uint64_t sk = (std::uint64_t{std::min(sa, sb)} << 32) | std::max(sa, sb);
          if (sk == tb.sk[i]) continue;
          sh.moved.push_back({sk, ik, h, tb.cold[i]});
          h.state |= kDead;
          ++(g < n ? sh.dead_main : sh.dead_side);
        }
      });
  for (int kk = 0; kk < used; ++kk) {
    const Share& sh = shares_[static_cast<std::size_t>(kk)];
    moved_.insert(moved_.end(), sh.moved.begin(), sh.moved.end());
    k.main.dead += sh.dead_main;
    k.side.dead += sh.dead_side;
  }
  std::sort(moved_.begin(), moved_.end(), [](const Moved& x, const Moved& y) {
    return key_less(x.sk, x.ik, y.sk, y.ik);
  });
}

// Step 3 for one kind: each group of set-aside observations of one pair (in key order) goes to
// its moved entry, or (when some were out of order) to its entry in the tables, or opens a new
// event; the new and moved entries join the side table, which joins the main one when large.
void EventTracker::resolve(Kind& kd, PairEventKind kind, double t_s,
                           std::span<const Conflict> conflicts,
                           std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  const bool los_kind = kind == PairEventKind::kLoS;
  const double hyst_s = sep_.hysteresis_s;
  const double severe_h_m = 0.5 * sep_.rpz_m;
  std::uint64_t& onsets = los_kind ? counters_.los : counters_.conflicts;
  if (!los_kind) note_moves(conflicts);
  rekey(kd, pool);
  // The new and moved entries, in key order, counted first (the pushes are index writes).
  Table& fr = fresh_;
  std::size_t groups = 0;
  for (std::size_t u = 0; u < unmatched_.size(); ++u)
    groups += u == 0 ||
              slot_key(conflicts[unmatched_[u]]) != slot_key(conflicts[unmatched_[u - 1]]) ||
              id_key(conflicts[unmatched_[u]]) != id_key(conflicts[unmatched_[u - 1]]);
  fr.clear();
  fr.resize(groups + moved_.size());
  std::size_t w = 0;
  std::size_t r = 0;  // moved_ cursor
  const std::uint32_t tick = tick_;
  for (std::size_t u = 0; u < unmatched_.size();) {
    const Conflict& c0 = conflicts[unmatched_[u]];
    const std::uint64_t s = slot_key(c0), i = id_key(c0);
    std::size_t u1 = u + 1;
    while (u1 < unmatched_.size() && slot_key(conflicts[unmatched_[u1]]) == s &&
           id_key(conflicts[unmatched_[u1]]) == i)
      ++u1;
    for (; r < moved_.size() && key_less(moved_[r].sk, moved_[r].ik, s, i); ++r)
      fr.set(w++, moved_[r].sk, moved_[r].ik, moved_[r].hot, moved_[r].cold);
    // The pair's entry: moved here, or (observations out of order) in place in a table, or new.
    Hot* h = nullptr;
    Cold* k = nullptr;
    const bool moved = r < moved_.size() && moved_[r].sk == s && moved_[r].ik == i;
    if (moved) {
      h = &moved_[r].hot;
      k = &moved_[r].cold;
    } else if (unsorted_) {
      for (Table* tb : {&kd.main, &kd.side}) {
        const std::size_t at = find_live(*tb, s, i);
        if (h == nullptr && at < tb->size()) {
          h = &tb->hot[at];
          k = &tb->cold[at];
        }
      }
    }
    Hot fresh_hot;
    Cold fresh_cold;
    bool opened = false;
    if (h == nullptr) {
      h = &fresh_hot;
      k = &fresh_cold;
      open_event(*h, *k, t_s, tick, c0, phase_by_slot);
      ++onsets;
      opened = true;
    } else if ((h->state & kCleared) && t_s - k->end_s > hyst_s) {
      // Not reached with step 1 having aged every unseen entry; kept for the rule's sake.
      tick_closed_.push_back(event_of(i, *h, *k, kind));
      open_event(*h, *k, t_s, tick, c0, phase_by_slot);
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
      take_minima(*h, conflicts[unmatched_[u]], los_kind, severe_h_m, counters_.severe_los);
    }
    if (moved) {
      fr.set(w++, s, i, moved_[r].hot, moved_[r].cold);
      ++r;
    } else if (h == &fresh_hot) {
      fr.set(w++, s, i, fresh_hot, fresh_cold);
    }
  }
  for (; r < moved_.size(); ++r)
    fr.set(w++, moved_[r].sk, moved_[r].ik, moved_[r].hot, moved_[r].cold);
  fr.resize(w);

  // This detection time's closed events of the kind, by id key.
  std::sort(tick_closed_.begin(), tick_closed_.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.id_a, x.id_b) < std::tie(y.id_a, y.id_b);
  });
  closed_.insert(closed_.end(), tick_closed_.begin(), tick_closed_.end());

  if (fr.size() > 0 || kd.side.dead > 0) {
    merge_live(kd.spare, kd.side, fr);
    std::swap(kd.side, kd.spare);
  }
  // The main table is rewritten when the side table or the dead entries reach a quarter of it.
  if (4 * (kd.side.size() + kd.main.dead) > kd.main.size()) {
    merge_live(kd.spare, kd.main, kd.side);
    std::swap(kd.main, kd.spare);
    kd.side.clear();
  }
}

void EventTracker::update(double t_s, std::span<const Conflict> conflicts,
                          std::span<const std::uint8_t> phase_by_slot, WorkerPool* pool) {
  tick_ = (tick_ + 1) & kTickMask;
  // Conflicts first, then LoS: each kind closes its expired events in id-key order.
  pass(kinds_[0], PairEventKind::kConflict, t_s, conflicts, {}, phase_by_slot, pool);
  resolve(kinds_[0], PairEventKind::kConflict, t_s, conflicts, phase_by_slot, pool);
  pass(kinds_[1], PairEventKind::kLoS, t_s, conflicts, los_obs_, phase_by_slot, pool);
  resolve(kinds_[1], PairEventKind::kLoS, t_s, conflicts, phase_by_slot, pool);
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
    tick_closed_.clear();
    for (const Table* tb : {&k.main, &k.side})
      for (std::size_t i = 0; i < tb->size(); ++i) {
        const Hot& h = tb->hot[i];
        if (h.state & kDead) continue;
        PairEvent ev = event_of(tb->ik[i], h, tb->cold[i], static_cast<PairEventKind>(kind));
        if (!(h.state & kCleared)) {
          ev.end_s = t_s;
          ev.open_at_end = true;
        }
        tick_closed_.push_back(ev);
      }
    std::sort(tick_closed_.begin(), tick_closed_.end(),
              [](const PairEvent& x, const PairEvent& y) {
                return std::tie(x.id_a, x.id_b) < std::tie(y.id_a, y.id_b);
              });
    closed_.insert(closed_.end(), tick_closed_.begin(), tick_closed_.end());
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
          all.push_back(
              event_of(tb->ik[i], tb->hot[i], tb->cold[i], static_cast<PairEventKind>(kind)));
  std::sort(all.begin(), all.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.start_s, x.kind, x.id_a, x.id_b) <
           std::tie(y.start_s, y.kind, y.id_a, y.id_b);
  });
  return all;
}

}  // namespace skylane::traffic
