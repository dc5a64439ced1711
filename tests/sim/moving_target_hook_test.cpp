// Landing on a moving target, end to end (run_scenario with crafted flights): a target on a
// straight line (hand-computed interception time), one on a circle, and the landing rule.
#include "skylane/sim/moving_target_hook.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "skylane/sim/run_pipeline.hpp"

namespace {

using skylane::sim::run_scenario;
using skylane::sim::RunOptions;
using skylane::sim::Scenario;
using skylane::traffic::FlightIntent;

// No buildings: the straight-line figures are then hand-computable. One echelon [40, 50].
const char* kOpen = R"(
name: target-open
seed: 5
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [2000, 800], max_alt_m: 80}
resolution_m: 2
echelons: [[40, 50]]
fleet: {count: 0, cruise_speed_mps: [8, 15]}
uav: {max_speed_mps: 20, max_accel_mps2: 4, max_climb_mps: 5, max_descent_mps: 3,
      acceptance_radius_m: 1.5}
targets:
  - {id: van, start_m: [-200, 0], velocity_mps: [4, 0]}
  - {id: carousel, start_m: [300, 0], circle_radius_m: 60, angular_rate_dps: 4, phase_deg: 90}
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 280}
dds: {enabled: false}
)";

Scenario load() {
  auto s = skylane::sim::load_scenario_text(kOpen, "target-open.yaml");
  EXPECT_TRUE(s.ok()) << s.error();
  return *s;
}

FlightIntent flight(Eigen::Vector2d origin, int target, double cruise_mps) {
  FlightIntent f;
  f.index = 0;
  f.origin_m = origin;
  f.destination_m = origin;  // replaced by the target's predicted position
  f.departure_s = 0;
  f.cruise_speed_mps = cruise_mps;
  f.target = target;
  return f;
}

TEST(MovingTargetHook, LandsOnATargetOnAStraightLine) {
  const Scenario sc = load();
  RunOptions o;
  o.intents = std::vector<FlightIntent>{flight({-700, 0}, 0, 12)};
  auto r = run_scenario(sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->target_landings.size(), 1u);
  const auto& l = r->target_landings[0];
  EXPECT_EQ(l.target, "van");
  ASSERT_TRUE(l.landed);
  EXPECT_EQ(r->landed, 1u);
  EXPECT_EQ(r->collisions, 0u);
  // Landed on the target: within the acceptance radius of where the van is then.
  EXPECT_GE(l.miss_m, 0.0);
  EXPECT_LT(l.miss_m, 1.5);
  // Interception by hand. The cruise altitude h is the middle of the echelon or above its floor
  // (40-50 m); the UAV climbs at <= 5 m/s, chases at <= 12 m/s a van 500 + 4 t m ahead, and
  // descends at <= 3 m/s while tracking it. Fastest possible: climb h/5, then
  // 12 T = 500 + 4 (h/5 + T), then h/3. With h = 40 that is a lower bound; the slack covers
  // acceleration (4 m/s^2), the corner slow-downs and the approach's braking.
  const double h = 40;
  const double t_climb = h / 5, t_chase = (500 + 4 * t_climb) / 8, t_descent = h / 3;
  const double t_min = t_climb + t_chase + t_descent;  // 8 + 66.5 + 13.3 = 87.8 s
  EXPECT_GE(l.t_s, t_min);
  EXPECT_LE(l.t_s, t_min + 30);
  EXPECT_GT(l.replans, 0u);
}

// A low roof (20 m, under the 40-50 m echelon) under most of the chase: the replans there are
// planned from the UAV's height, so the roof below does not block them. Planned from the ground
// point below the UAV, as before, each one was kStartBlocked and the UAV chased a stale
// interception for the 400 m over the roof. The van runs beside the roof (n = 60), so the chase
// is the same flight with or without it: it must replan as often (within one) as in open air.
TEST(MovingTargetHook, ReplansOverALowRoof) {
  Scenario sc = load();
  sc.targets[0].start_m = {-200, 60};
  RunOptions o;
  o.intents = std::vector<FlightIntent>{flight({-700, 0}, 0, 12)};
  auto open_air = run_scenario(sc, o);
  ASSERT_TRUE(open_air.ok()) << open_air.error();
  skylane::planner::Building roof;
  roof.id = "roof";
  roof.footprint.outer = {{-680, -30}, {-150, -30}, {-150, 30}, {-680, 30}};
  roof.height_m = 20;
  sc.airspace.buildings = {roof};
  auto r = run_scenario(sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->target_landings.size(), 1u);
  ASSERT_EQ(open_air->target_landings.size(), 1u);
  const auto& l = r->target_landings[0];
  ASSERT_TRUE(l.landed);
  EXPECT_LT(l.miss_m, 1.5);
  EXPECT_EQ(r->collisions, 0u);
  EXPECT_GE(l.replans + 1, open_air->target_landings[0].replans);
  EXPECT_GE(l.replans, 3u);
}

TEST(MovingTargetHook, LandsOnATargetOnACircle) {
  const Scenario sc = load();
  RunOptions o;
  o.intents = std::vector<FlightIntent>{flight({-500, 100}, 1, 12)};
  auto r = run_scenario(sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->target_landings.size(), 1u);
  const auto& l = r->target_landings[0];
  EXPECT_EQ(l.target, "carousel");
  ASSERT_TRUE(l.landed);
  EXPECT_LT(l.miss_m, 1.5);
  EXPECT_EQ(r->collisions, 0u);
  // 800 m at <= 12 m/s after a climb: not before 40 / 5 + 740 / 12 + 40 / 3 s.
  EXPECT_GE(l.t_s, 8 + 740.0 / 12 + 40.0 / 3);
  EXPECT_LE(l.t_s, 200);
}

// Two flights bound for the van arrive together in two layers (40-50 m, 52-62 m): one chases it
// from 500 m behind (landing at about 104 s alone), one departs at 42 s from 330 m north of its
// track (57 s alone: it would arrive about 3 s earlier). Both flights track the van on its final
// approach, so neither the layers nor the traffic layer (no manoeuvre in LANDING) keep them
// apart: before, they came down onto the van together, met and crashed (at 40 s and 44 s: a
// severe LoS). Now the first to begin its final approach lands first, the other waits its turn
// on the ring 37 m round the van (rpz + margin) and lands after it: no LoS, no contact.
TEST(MovingTargetHook, TwoFlightsForOneTargetLandOneAfterTheOther) {
  Scenario sc = load();
  sc.airspace.echelons = {{40, 50}, {52, 62}};
  sc.echelon_policy = skylane::traffic::EchelonPolicy::kLength;
  RunOptions o;
  FlightIntent north = flight({-100, 330}, 0, 12);
  north.index = 1;
  north.departure_s = 42;
  o.intents = std::vector<FlightIntent>{flight({-700, 0}, 0, 12), north};
  auto r = run_scenario(sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->target_landings.size(), 2u);
  EXPECT_EQ(r->landed, 2u);
  EXPECT_EQ(r->collisions, 0u);
  EXPECT_EQ(r->los, 0u);
  const auto& a = r->target_landings[0];
  const auto& b = r->target_landings[1];
  ASSERT_TRUE(a.landed && b.landed);
  EXPECT_LT(a.miss_m, 1.5);
  EXPECT_LT(b.miss_m, 1.5);
  // One after the other: the second touches down after the first, from the ring (37 m out at
  // 12 m/s, then the descent of 40 m or more at <= 3 m/s: at least 13 s later).
  EXPECT_GT(std::max(a.t_s, b.t_s) - std::min(a.t_s, b.t_s), 13.0);
}

// Three flights for the van from its north side, one layer, departing together 60 m apart 330 m
// north of its track. The first to begin its final approach holds the van; the other two wait
// their turn on the ring 37 m round it, both coming from the north. On their own bearings
// (before) the two waiters were in LoS for 18.1 s (84.9-103.0 s), 24.6 m apart at one height,
// heading for nearly one point of the ring: only the order of the landings kept them apart. Now
// each has its own place, 37 m (rpz + margin) from the other's: the LoS ends as they take their
// places (5.2 s; it begins while the third is still circling the second, before it waits), and
// all three land on the van one after the other.
TEST(MovingTargetHook, WaitersForOneTargetTakeSeparatePlacesOnTheRing) {
  Scenario sc = load();
  RunOptions o;
  std::vector<FlightIntent> f;
  for (int k = 0; k < 3; ++k) {
    FlightIntent i = flight({-100 + 60.0 * k, 330}, 0, 12);
    i.index = static_cast<std::uint32_t>(k);
    i.departure_s = 42;
    f.push_back(i);
  }
  o.intents = f;
  auto r = run_scenario(sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->target_landings.size(), 3u);
  EXPECT_EQ(r->landed, 3u);
  EXPECT_EQ(r->collisions, 0u);
  EXPECT_EQ(r->severe_los, 0u);
  std::vector<double> t;
  for (const auto& l : r->target_landings) {
    ASSERT_TRUE(l.landed);
    EXPECT_LT(l.miss_m, 1.5);
    t.push_back(l.t_s);
  }
  std::sort(t.begin(), t.end());
  EXPECT_GT(t[1] - t[0], 13.0);
  EXPECT_GT(t[2] - t[1], 13.0);
  for (const auto& e : r->events) {
    if (e.type == "los" && e.a == 1 && e.b == 2) {
      EXPECT_LT(e.end_s - e.start_s, 8.0) << "waiters 1 and 2 in LoS from " << e.start_s << " s";
    }
  }
}

TEST(MovingTargetHook, InitialDestinationIsTheInterception) {
  skylane::traffic::MovingTargetSpec t;
  t.start_m = {1000, 0};
  t.velocity_mps = {5, 0};
  // Climb 10 s, then 15 T = 1000 + 5 (10 + T): T = 105 s, the van is then at 1000 + 5 * 115.
  const Eigen::Vector2d d = skylane::sim::initial_destination(t, {0, 0}, 0, 15, 10);
  EXPECT_NEAR(d.x(), 1575, 1e-3);
  EXPECT_NEAR(d.y(), 0, 1e-9);
}

}  // namespace
