#include "skylane/traffic/event_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <tuple>
#include <vector>

#include "skylane/traffic/random_stream.hpp"

using namespace skylane::traffic;

namespace {

Conflict make(std::uint32_t slot_a, std::uint32_t slot_b, double dist_h, double dist_v = 0,
              bool los = false) {
  Conflict c;
  c.slot_a = slot_a;
  c.slot_b = slot_b;
  c.id_a = 100 + slot_a;
  c.id_b = 100 + slot_b;
  c.geo.dist_h_m = dist_h;
  c.geo.dist_v_m = dist_v;
  c.geo.dcpa_m = dist_h / 2;
  c.geo.los = los;
  return c;
}

// Feeds a scripted timeline: at each time, the listed conflicts.
struct Script {
  EventTracker tr{SeparationSpec{}};  // rpz 32 m, hysteresis 5 s
  void at(double t, std::vector<Conflict> cs, std::vector<std::uint8_t> phases = {}) {
    tr.update(t, cs, phases);
  }
};

}  // namespace

TEST(EventTracker, OneConflictFromOnsetToClearance) {
  Script s;
  for (double t = 0; t <= 2.0; t += 0.5) s.at(t, {make(0, 1, 200 - 10 * t)}, {2, 3});
  s.at(2.5, {});
  EXPECT_EQ(s.tr.open_count(), 1u);  // waiting out the hysteresis
  s.at(8.0, {});
  ASSERT_EQ(s.tr.closed_events().size(), 1u);
  const PairEvent& e = s.tr.closed_events()[0];
  EXPECT_EQ(e.kind, PairEventKind::kConflict);
  EXPECT_EQ(e.id_a, 100u);
  EXPECT_EQ(e.id_b, 101u);
  EXPECT_DOUBLE_EQ(e.start_s, 0.0);
  EXPECT_DOUBLE_EQ(e.end_s, 2.5);
  EXPECT_DOUBLE_EQ(e.min_h_m, 180.0);
  EXPECT_DOUBLE_EQ(e.min_dcpa_m, 90.0);
  EXPECT_EQ(e.phase_a, 2);
  EXPECT_EQ(e.phase_b, 3);
  EXPECT_EQ(e.samples, 5u);
  EXPECT_FALSE(e.open_at_end);
  EXPECT_EQ(s.tr.counters().conflicts, 1u);
  EXPECT_EQ(s.tr.counters().los, 0u);
}

TEST(EventTracker, ReOnsetWithinHysteresisContinues) {
  Script s;
  s.at(0, {make(0, 1, 100)});
  s.at(1, {make(0, 1, 90)});
  s.at(1.5, {});  // clear at 1.5
  s.at(3, {});
  s.at(6.5, {make(0, 1, 80)});  // 5.0 s after clearance: still the same event
  s.at(7, {});
  s.tr.finish(20);
  ASSERT_EQ(s.tr.closed_events().size(), 1u);
  EXPECT_DOUBLE_EQ(s.tr.closed_events()[0].start_s, 0);
  EXPECT_DOUBLE_EQ(s.tr.closed_events()[0].end_s, 7);
  EXPECT_DOUBLE_EQ(s.tr.closed_events()[0].min_h_m, 80);
  EXPECT_EQ(s.tr.counters().conflicts, 1u);
}

TEST(EventTracker, ReOnsetAfterHysteresisIsANewEvent) {
  Script s;
  s.at(0, {make(0, 1, 100)});
  s.at(1.5, {});
  s.at(6.6, {make(0, 1, 80)});  // 5.1 s after clearance
  s.tr.finish(7);
  auto ev = s.tr.events();
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_DOUBLE_EQ(ev[0].end_s, 1.5);
  EXPECT_DOUBLE_EQ(ev[1].start_s, 6.6);
  EXPECT_TRUE(ev[1].open_at_end);
  EXPECT_DOUBLE_EQ(ev[1].end_s, 7);
  EXPECT_EQ(s.tr.counters().conflicts, 2u);
}

// A clear pair waits out its hysteresis however many updates that takes: here 5,000 (more than
// the tracker keeps recent update times for) and 1,000. Each closes at the first update whose
// time is more than the hysteresis after its clearance, by the plain rule.
TEST(EventTracker, HysteresisRunsOutAfterManyUpdates) {
  SeparationSpec sep;
  sep.hysteresis_s = 500;
  EventTracker tr(sep);
  const auto time = [](int k) { return 0.1 * k; };
  Conflict late = make(0, 1, 100), early = make(2, 3, 100);
  tr.update(time(1), std::vector<Conflict>{late, early});
  // Pair (2, 3) re-onsets 4,000 updates after clearing, pair (0, 1) never: both expire later.
  int closed_late = -1, closed_early = -1;
  for (int k = 2; k < 12000 && (closed_late < 0 || closed_early < 0); ++k) {
    std::vector<Conflict> cs;
    if (k == 4002) cs.push_back(early);
    tr.update(time(k), cs);
    for (const PairEvent& e : tr.closed_events()) {
      if (e.id_a == 100 && closed_late < 0) closed_late = k;
      if (e.id_a == 102 && closed_early < 0) closed_early = k;
    }
  }
  // The plain rule: cleared at the first update without the pair, closed at the first update k
  // with time(k) - clearance > 500 s.
  int want_late = 2, want_early = 4003;
  while (!(time(want_late) - time(2) > 500)) ++want_late;
  while (!(time(want_early) - time(4003) > 500)) ++want_early;
  EXPECT_EQ(closed_late, want_late);
  EXPECT_EQ(closed_early, want_early);
  ASSERT_EQ(tr.closed_events().size(), 2u);
  EXPECT_DOUBLE_EQ(tr.closed_events()[0].end_s, time(2));
  EXPECT_DOUBLE_EQ(tr.closed_events()[1].end_s, time(4003));
  EXPECT_EQ(tr.closed_events()[1].samples, 2u);
  EXPECT_EQ(tr.counters().conflicts, 2u);
}

TEST(EventTracker, LosAndSevereLos) {
  Script s;
  s.at(0, {make(0, 1, 40)});
  s.at(1, {make(0, 1, 30, 2, true)});
  s.at(2, {make(0, 1, 20, 1, true)});
  s.at(3, {make(0, 1, 15, 3, true), make(2, 3, 31, 0, true)});
  s.at(4, {});
  s.tr.finish(30);
  const auto& k = s.tr.counters();
  EXPECT_EQ(k.conflicts, 2u);
  EXPECT_EQ(k.los, 2u);
  EXPECT_EQ(k.severe_los, 1u);  // 15 m < 16 m; 31 m is not
  auto ev = s.tr.events();
  ASSERT_EQ(ev.size(), 4u);
  // Sorted by start, then kind, then ids.
  EXPECT_EQ(ev[0].kind, PairEventKind::kConflict);
  EXPECT_EQ(ev[1].kind, PairEventKind::kLoS);
  EXPECT_DOUBLE_EQ(ev[1].start_s, 1);
  EXPECT_DOUBLE_EQ(ev[1].end_s, 4);
  EXPECT_DOUBLE_EQ(ev[1].min_h_m, 15);
  EXPECT_DOUBLE_EQ(ev[1].min_v_m, 1);
  EXPECT_TRUE(ev[1].severe);
  EXPECT_EQ(ev[2].id_a, 102u);
  EXPECT_FALSE(ev[3].severe);
}

TEST(EventTracker, PairKeyIgnoresSlotOrder) {
  Script s;
  Conflict c = make(0, 1, 50);
  c.id_a = 7;
  c.id_b = 3;  // slots renumbered by the simulator: ids decide the pair
  s.at(0, {c}, {4, 5});
  c.id_a = 3;
  c.id_b = 7;
  s.at(1, {c}, {5, 4});
  s.tr.finish(2);
  ASSERT_EQ(s.tr.closed_events().size(), 1u);
  EXPECT_EQ(s.tr.closed_events()[0].id_a, 3u);
  EXPECT_EQ(s.tr.closed_events()[0].phase_a, 5);  // phase of id 3 at onset
}

// Two UAVs exchange slots while three pairs among three UAVs are in conflict (in detector order,
// slot_a < slot_b): the tables are keyed by slots and ids in slot order, so every pair is found
// under its new keys, and all three events continue (no new onsets, every sighting counted).
TEST(EventTracker, UavsExchangingSlotsKeepTheirEvents) {
  Script s;
  const auto obs = [](std::uint32_t sa, std::uint32_t sb, std::uint32_t ia, std::uint32_t ib,
                      double h) {
    Conflict c = make(sa, sb, h, 1, h < 32);
    c.id_a = ia;
    c.id_b = ib;
    return c;
  };
  // Slots 0, 1, 2 hold ids 3, 7, 9; then 3 and 7 exchange slots.
  s.at(0, {obs(0, 1, 3, 7, 30), obs(0, 2, 3, 9, 60), obs(1, 2, 7, 9, 70)});
  s.at(0.5, {obs(0, 1, 3, 7, 29), obs(0, 2, 3, 9, 61), obs(1, 2, 7, 9, 71)});
  s.at(1, {obs(0, 1, 7, 3, 28), obs(0, 2, 7, 9, 72), obs(1, 2, 3, 9, 62)});
  s.at(1.5, {obs(0, 1, 7, 3, 27), obs(0, 2, 7, 9, 73), obs(1, 2, 3, 9, 63)});
  EXPECT_EQ(s.tr.counters().conflicts, 3u);
  EXPECT_EQ(s.tr.counters().los, 1u);
  s.tr.finish(2);
  const auto ev = s.tr.events();
  ASSERT_EQ(ev.size(), 4u);
  for (const PairEvent& e : ev) {
    EXPECT_EQ(e.samples, 4u) << e.id_a << "-" << e.id_b;
    EXPECT_EQ(e.start_s, 0.0);
    EXPECT_TRUE(e.open_at_end);
  }
  // (start, kind, ids) order: conflicts 3-7, 3-9, 7-9, then the LoS 3-7.
  EXPECT_EQ(ev[0].min_h_m, 27);
  EXPECT_EQ(ev[1].min_h_m, 60);
  EXPECT_EQ(ev[1].id_b, 9u);
  EXPECT_EQ(ev[2].min_h_m, 70);
  EXPECT_EQ(ev[3].kind, PairEventKind::kLoS);
  EXPECT_EQ(ev[3].min_h_m, 27);
}

TEST(EventTracker, Collisions) {
  EventTracker tr{SeparationSpec{}};
  tr.record_collision(3.0, 5, 9);
  tr.record_collision(4.0, 2);
  EXPECT_EQ(tr.counters().collisions, 2u);
  ASSERT_EQ(tr.collisions().size(), 2u);
  EXPECT_EQ(tr.collisions()[1].id_b, CollisionRecord::kNoUav);
}

// Straight-line traffic moved for a minute: the grid and the all-pairs detector must give the
// same event list.
TEST(EventTracker, GridAndBruteForceGiveTheSameEvents) {
  RandomStream rng(99);
  const int n = 400;
  std::vector<Eigen::Vector3d> pos, vel;
  std::vector<std::uint32_t> ids;
  for (int i = 0; i < n; ++i) {
    const double hdg = rng.uniform(0, 2 * M_PI), spd = rng.uniform(5, 15);
    pos.emplace_back(rng.uniform(-400, 400), rng.uniform(-400, 400),
                     50 + 10 * static_cast<double>(rng.below(3)));
    vel.emplace_back(spd * std::cos(hdg), spd * std::sin(hdg), 0);
    ids.push_back(static_cast<std::uint32_t>(5000 - i));
  }
  SeparationSpec sep;
  GridConflictDetector grid(sep);
  BruteForceConflictDetector brute(sep);
  EventTracker tg(sep), tb(sep);
  for (int tick = 0; tick < 60; ++tick) {
    const double t = tick * 1.0;
    TrafficView v{pos, vel, ids, {}};
    tg.update(t, grid.detect(v));
    tb.update(t, brute.detect(v));
    for (int i = 0; i < n; ++i) {
      pos[i] += vel[i];
      // Turn some UAVs so that events clear and re-onset.
      if ((tick + i) % 17 == 0) vel[i] = Eigen::Vector3d(-vel[i].y(), vel[i].x(), 0);
    }
  }
  tg.finish(60);
  tb.finish(60);
  auto eg = tg.events(), eb = tb.events();
  ASSERT_EQ(eg.size(), eb.size());
  EXPECT_GT(eg.size(), 50u);
  for (std::size_t k = 0; k < eg.size(); ++k) {
    EXPECT_EQ(eg[k].id_a, eb[k].id_a);
    EXPECT_EQ(eg[k].id_b, eb[k].id_b);
    EXPECT_EQ(eg[k].kind, eb[k].kind);
    EXPECT_EQ(eg[k].start_s, eb[k].start_s);
    EXPECT_EQ(eg[k].end_s, eb[k].end_s);
    EXPECT_EQ(eg[k].min_h_m, eb[k].min_h_m);
  }
  EXPECT_EQ(tg.counters().los, tb.counters().los);
  EXPECT_GT(tg.counters().los, 0u);
}

namespace {

// The event rules written out the plain way, as the oracle: one std::map per kind, every pair
// visited at every detection time. An unseen open event clears (end = now); a cleared one whose
// hysteresis ran out closes (in key order within a kind, conflicts before LoS); a sighting
// continues the event (clear or not) unless its hysteresis ran out, which closes it and opens a
// new one.
struct ReferenceTracker {
  SeparationSpec sep;
  struct Entry {
    PairEvent ev;
    bool cleared = false;
  };
  std::map<std::pair<std::uint32_t, std::uint32_t>, Entry> live[2];
  std::vector<PairEvent> closed;
  std::uint64_t onsets[2] = {0, 0};

  void update(double t, const std::vector<Conflict>& cs, const std::vector<std::uint8_t>& ph) {
    for (int k = 0; k < 2; ++k) {
      std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<const Conflict*>> seen;
      for (const Conflict& c : cs)
        if (k == 0 || c.geo.los)
          seen[{std::min(c.id_a, c.id_b), std::max(c.id_a, c.id_b)}].push_back(&c);
      std::set<std::pair<std::uint32_t, std::uint32_t>> keys;
      for (auto& [key, e] : live[k]) keys.insert(key);
      for (auto& [key, v] : seen) keys.insert(key);
      for (const auto& key : keys) {
        auto it = live[k].find(key);
        const bool expired =
            it != live[k].end() && it->second.cleared && t - it->second.ev.end_s > sep.hysteresis_s;
        if (expired) {
          closed.push_back(it->second.ev);
          live[k].erase(it);
          it = live[k].end();
        }
        auto s = seen.find(key);
        if (s == seen.end()) {
          if (it != live[k].end() && !it->second.cleared) {
            it->second.cleared = true;
            it->second.ev.end_s = t;
          }
          continue;
        }
        if (it == live[k].end()) {
          Entry e;
          const Conflict& c = *s->second.front();
          const bool swap = c.id_b < c.id_a;
          e.ev.kind = k == 0 ? PairEventKind::kConflict : PairEventKind::kLoS;
          e.ev.id_a = key.first;
          e.ev.id_b = key.second;
          e.ev.start_s = t;
          e.ev.phase_a = swap ? ph[c.slot_b] : ph[c.slot_a];
          e.ev.phase_b = swap ? ph[c.slot_a] : ph[c.slot_b];
          ++onsets[k];
          it = live[k].emplace(key, e).first;
        }
        for (const Conflict* c : s->second) {
          PairEvent& ev = it->second.ev;
          it->second.cleared = false;
          ev.end_s = t;
          ev.samples += 1;
          ev.min_h_m = std::min(ev.min_h_m, c->geo.dist_h_m);
          ev.min_v_m = std::min(ev.min_v_m, c->geo.dist_v_m);
          ev.min_dcpa_m = std::min(ev.min_dcpa_m, c->geo.dcpa_m);
          if (k == 1 && ev.min_h_m < 0.5 * sep.rpz_m) ev.severe = true;
        }
      }
    }
  }
};

bool same(const PairEvent& x, const PairEvent& y) {
  return x.kind == y.kind && x.id_a == y.id_a && x.id_b == y.id_b && x.start_s == y.start_s &&
         x.end_s == y.end_s && x.min_h_m == y.min_h_m && x.min_v_m == y.min_v_m &&
         x.min_dcpa_m == y.min_dcpa_m && x.phase_a == y.phase_a && x.phase_b == y.phase_b &&
         x.samples == y.samples && x.severe == y.severe;
}

// One tracker per thread count (1 = no pool) fed the same detection times as the plain map
// oracle; each must close the same events, in the same order, with the same counts.
struct OracleRun {
  std::vector<int> thread_counts;
  std::vector<std::unique_ptr<WorkerPool>> pools;
  std::vector<EventTracker> trs;
  ReferenceTracker ref;
  std::size_t peak = 0;  // the largest conflict table seen (open events)

  OracleRun(const SeparationSpec& sep, std::vector<int> threads)
      : thread_counts(std::move(threads)) {
    for (int th : thread_counts) {
      pools.push_back(th > 1 ? std::make_unique<WorkerPool>(th) : nullptr);
      trs.emplace_back(sep);
    }
    ref.sep = sep;
  }
  void update(double t, const std::vector<Conflict>& cs, const std::vector<std::uint8_t>& phase) {
    ref.update(t, cs, phase);
    for (std::size_t i = 0; i < trs.size(); ++i) {
      trs[i].update(t, cs, phase, pools[i].get());
      EXPECT_EQ(trs[i].closed_events().size(), ref.closed.size())
          << "t=" << t << " threads=" << thread_counts[i];
    }
    peak = std::max(peak, ref.live[0].size());
  }
  void check_end() const {
    std::size_t open = 0;
    for (const auto& m : ref.live) open += m.size();
    for (std::size_t i = 0; i < trs.size(); ++i) {
      const EventTracker& tr = trs[i];
      EXPECT_EQ(tr.counters().conflicts, ref.onsets[0]);
      EXPECT_EQ(tr.counters().los, ref.onsets[1]);
      EXPECT_EQ(tr.open_count(), open);
      EXPECT_EQ(tr.events().size(), ref.closed.size() + open);
      if (tr.closed_events().size() != ref.closed.size()) continue;  // reported by update()
      for (std::size_t k = 0; k < ref.closed.size(); ++k)
        if (!same(tr.closed_events()[k], ref.closed[k])) {
          ADD_FAILURE() << "closed event " << k << " threads=" << thread_counts[i];
          break;
        }
    }
  }
};

// Random churn over `ids` UAVs: every pair can appear, vanish, re-onset inside or after the
// hysteresis window, in either slot order, sometimes twice in one detection; bursts make the
// tables both grow and drain (OracleRun's checks). Returns the largest conflict table seen (open
// events), so callers can check the shares were really used.
std::size_t expect_same_as_oracle(std::uint32_t ids, int ticks, std::uint64_t burst,
                                  std::vector<int> thread_counts) {
  RandomStream rng(4242);
  SeparationSpec sep;
  sep.hysteresis_s = 1.0;
  OracleRun run(sep, std::move(thread_counts));
  std::vector<std::uint8_t> phase(ids);
  for (int tick = 0; tick < ticks; ++tick) {
    const double t = 0.25 * tick;
    for (auto& p : phase) p = static_cast<std::uint8_t>(rng.below(7));
    std::vector<Conflict> cs;
    const std::uint64_t count = tick % 37 < 5 ? 0 : rng.below(tick % 11 == 0 ? burst : burst / 6);
    for (std::uint64_t k = 0; k < count; ++k) {
      const auto a = static_cast<std::uint32_t>(rng.below(ids));
      auto b = static_cast<std::uint32_t>(rng.below(ids - 1));
      if (b >= a) ++b;
      Conflict c;
      c.slot_a = std::min(a, b);
      c.slot_b = std::max(a, b);
      // Ids in the opposite order of slots for half of the UAVs.
      c.id_a = c.slot_a % 2 ? 100000 - c.slot_a : 200000 + c.slot_a;
      c.id_b = c.slot_b % 2 ? 100000 - c.slot_b : 200000 + c.slot_b;
      c.geo.dist_h_m = rng.uniform(0, 40);
      c.geo.dist_v_m = rng.uniform(0, 10);
      c.geo.dcpa_m = rng.uniform(0, 30);
      c.geo.los = c.geo.dist_h_m < 32 && c.geo.dist_v_m < 7.62;
      cs.push_back(c);
    }
    run.update(t, cs, phase);
  }
  EXPECT_GT(run.ref.closed.size(), 500u);
  run.check_end();
  return run.peak;
}

}  // namespace

TEST(EventTracker, InPlaceMergeMatchesAPlainMapOracle) { expect_same_as_oracle(60, 400, 400, {1}); }

// Tables of tens of thousands of pairs, merged in 1, 2 and 3 key-range shares (a share takes at
// least 8,192 live entries, so 3 shares need more than 24,576).
TEST(EventTracker, ShareParallelMergeMatchesTheOracle) {
  EXPECT_GT(expect_same_as_oracle(600, 30, 60000, {1, 2, 3}), 3u * 8192u);
}

namespace {

// A fleet whose slots move as the simulation's do: each detection time some UAVs leave
// (swap-remove: the last slot moves into theirs) and new ones arrive at the end, so the same id
// pair shows up under other slots. Conflicts are drawn among pairs of nearby ids, so that pairs
// persist, clear, re-onset inside and after the hysteresis, and re-appear under moved slots.
// `shuffle`: the observations come in a random order with some repeated (the tracker's slow
// path); otherwise in (slot_a, slot_b) order as a detector gives them. Every tracker (one per
// thread count) must match the oracle; returns the peak number of open conflict events.
std::size_t expect_moving_slots_match_oracle(std::size_t uavs, int ticks, bool shuffle,
                                             std::vector<int> thread_counts) {
  RandomStream rng(777);
  SeparationSpec sep;
  sep.hysteresis_s = 1.0;
  OracleRun run(sep, std::move(thread_counts));
  std::vector<std::uint32_t> slot_id;
  std::uint32_t next_id = 0;
  for (std::size_t i = 0; i < uavs; ++i) slot_id.push_back(next_id++);
  std::size_t moves = 0;
  for (int tick = 0; tick < ticks; ++tick) {
    const double t = 0.25 * tick;
    const std::size_t leave = rng.below(4), arrive = rng.below(4);
    for (std::size_t k = 0; k < leave && slot_id.size() > 10; ++k) {
      const std::size_t s = rng.below(slot_id.size());
      moves += s + 1 < slot_id.size();
      slot_id[s] = slot_id.back();
      slot_id.pop_back();
    }
    for (std::size_t k = 0; k < arrive; ++k) slot_id.push_back(next_id++);
    std::vector<std::uint8_t> phase(slot_id.size());
    for (auto& p : phase) p = static_cast<std::uint8_t>(rng.below(7));
    // Pairs (id, id + d) for d in 1..3 that hold now, the slots where they are.
    std::vector<std::uint32_t> slot_of(next_id, ~0u);
    for (std::size_t s = 0; s < slot_id.size(); ++s)
      slot_of[slot_id[s]] = static_cast<std::uint32_t>(s);
    std::vector<Conflict> cs;
    for (std::uint32_t a = 0; a < next_id; ++a)
      for (std::uint32_t d = 1; d <= 3 && a + d < next_id; ++d) {
        const std::uint32_t b = a + d;
        if (slot_of[a] == ~0u || slot_of[b] == ~0u) continue;
        // Most pairs hold for long stretches; some flicker.
        const std::uint64_t phase_of_pair =
            (a * 7 + d * 13 + static_cast<std::uint32_t>(tick) / 9) % 5;
        if (phase_of_pair == 0 || rng.below(10) == 0) continue;
        Conflict c;
        c.slot_a = std::min(slot_of[a], slot_of[b]);
        c.slot_b = std::max(slot_of[a], slot_of[b]);
        c.id_a = slot_id[c.slot_a];
        c.id_b = slot_id[c.slot_b];
        c.geo.dist_h_m = rng.uniform(0, 40);
        c.geo.dist_v_m = rng.uniform(0, 10);
        c.geo.dcpa_m = rng.uniform(0, 30);
        c.geo.los = c.geo.dist_h_m < 32 && c.geo.dist_v_m < 7.62;
        cs.push_back(c);
      }
    if (shuffle) {
      for (std::size_t k = 0; k < cs.size() / 20; ++k) cs.push_back(cs[rng.below(cs.size())]);
      for (std::size_t k = cs.size(); k > 1; --k) std::swap(cs[k - 1], cs[rng.below(k)]);
    } else {
      std::sort(cs.begin(), cs.end(), [](const Conflict& x, const Conflict& y) {
        return std::tie(x.slot_a, x.slot_b) < std::tie(y.slot_a, y.slot_b);
      });
    }
    run.update(t, cs, phase);
  }
  EXPECT_GT(moves, static_cast<std::size_t>(ticks));  // slots really moved
  EXPECT_GT(run.ref.closed.size(), 200u);
  run.check_end();
  return run.peak;
}

}  // namespace

// Slots renumbered by swap-removes while pairs are in conflict: the same events as the oracle,
// in detector order on one thread.
TEST(EventTracker, MovedSlotsKeepTheirEvents) {
  expect_moving_slots_match_oracle(300, 300, false, {1});
}

// The same with the observations shuffled and some repeated (the out-of-order path).
TEST(EventTracker, ShuffledObservationsGiveTheSameEvents) {
  expect_moving_slots_match_oracle(300, 150, true, {1, 2});
}

// Tables of tens of thousands of pairs with moving slots, in 1, 2 and 3 slot-range shares (a
// share takes at least 8,192 observations or live entries).
TEST(EventTracker, MovedSlotsInSharesMatchTheOracle) {
  EXPECT_GT(expect_moving_slots_match_oracle(12000, 40, false, {1, 2, 3}), 3u * 8192u);
}

// A pair whose UAVs both moved while it was clear, seen again within the hysteresis (the same
// event) and after it (a new one), with the ids in either slot order.
TEST(EventTracker, PairReappearingUnderNewSlotsAroundTheHysteresis) {
  SeparationSpec sep;  // hysteresis 5 s
  EventTracker tr(sep);
  auto conflict = [](std::uint32_t sa, std::uint32_t sb, std::uint32_t ia, std::uint32_t ib,
                     double h) {
    Conflict c;
    c.slot_a = sa;
    c.slot_b = sb;
    c.id_a = ia;
    c.id_b = ib;
    c.geo.dist_h_m = h;
    c.geo.dist_v_m = 1;
    c.geo.dcpa_m = h;
    return c;
  };
  const std::vector<std::uint8_t> ph = {1, 2, 3, 4, 5, 6};
  tr.update(0, std::vector{conflict(4, 5, 40, 41, 50), conflict(0, 1, 10, 11, 60)}, ph);
  tr.update(1, std::vector{conflict(0, 1, 10, 11, 61)}, ph);  // 40-41 clear at 1
  // 41 moved to slot 2 and 40 to slot 3 (ids now in the other slot order); 10-11 stay.
  tr.update(2, std::vector{conflict(0, 1, 10, 11, 62), conflict(2, 3, 41, 40, 45)}, ph);
  EXPECT_EQ(tr.counters().conflicts, 2u);                     // the same event continues
  tr.update(3, std::vector{conflict(0, 1, 10, 11, 63)}, ph);  // clear at 3
  // Moved again (40 to slot 0, 10-11's pair now elsewhere), after the hysteresis: a new event.
  tr.update(8.5, std::vector{conflict(0, 5, 40, 41, 30), conflict(1, 4, 11, 10, 64)}, ph);
  tr.finish(9);
  const auto ev = tr.events();
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0].id_a, 10u);    // both start at 0: by ids
  EXPECT_EQ(ev[0].samples, 5u);  // 0, 1, 2, 3 and 8.5 (under other slots, never clear)
  EXPECT_DOUBLE_EQ(ev[0].min_h_m, 60);
  EXPECT_TRUE(ev[0].open_at_end);
  EXPECT_EQ(ev[1].id_a, 40u);
  EXPECT_DOUBLE_EQ(ev[1].end_s, 3);
  EXPECT_DOUBLE_EQ(ev[1].min_h_m, 45);
  EXPECT_EQ(ev[1].samples, 2u);
  EXPECT_FALSE(ev[1].open_at_end);
  EXPECT_EQ(ev[2].id_a, 40u);
  EXPECT_DOUBLE_EQ(ev[2].start_s, 8.5);
  EXPECT_EQ(ev[2].phase_a, 1);  // id 40 in slot 0
  EXPECT_EQ(ev[2].phase_b, 6);  // id 41 in slot 5
  EXPECT_EQ(tr.counters().conflicts, 3u);
}
