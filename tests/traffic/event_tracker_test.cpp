#include "skylane/traffic/event_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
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
