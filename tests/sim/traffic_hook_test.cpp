// The traffic layer on hand-built scenes of two or three UAVs whose outcome is known by
// construction: a head-on meeting in a street too narrow to circle (right of way: exactly one
// yields by changing layer, both land), a departure whose climb column a cruising UAV crosses
// (held on the ground until it has passed), a UAV blocked for good (ABORTED hold-limit, not a
// timeout), a moving obstacle on the arc of a UAV avoiding another one (never touched), a
// jammed flight leaving for the least crowded layer round it rather than the next one up, and a
// rejoin at speed beside a building checked as flown (never into the building's clearance).
#include "skylane/sim/traffic_hook.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/simulation.hpp"
#include "tower_layer.hpp"

namespace {

using Eigen::Vector3d;
using skylane::planner::Airspace;
using skylane::sim::AbortReason;
using skylane::sim::FlightSpec;
using skylane::sim::HookStage;
using skylane::sim::Phase;
using skylane::sim::Scenario;
using skylane::sim::Simulation;
using skylane::sim::TrafficHook;

// Open ground 1200 m x 600 m, two layers: cruise heights 66 m and 78 m (12 m apart: more than
// hpz = 7.62 m, so one layer change separates a pair).
const char* kOpen = R"(
name: traffic-hook
seed: 1
origin: {lat_deg: 52.0, lon_deg: 4.0, ground_height_m: 0}
area: {size_m: [1200, 600], max_alt_m: 100}
echelons: [[60, 72], [72, 84]]
fleet: {count: 0}
echelon_policy: single
avoidance: {mode: circular, margin_m: 5}
sim: {dt_s: 0.1, duration_s: 300}
dds: {enabled: false}
)";

Scenario load(const std::string& yaml) {
  auto s = skylane::sim::load_scenario_text(yaml, "traffic_hook_test.yaml");
  EXPECT_TRUE(s.ok()) << s.error();
  return *s;
}

skylane::planner::Building wall(const char* id, double e0, double n0, double e1, double n1) {
  skylane::planner::Building b;
  b.id = id;
  b.footprint.outer = {{e0, n0}, {e1, n0}, {e1, n1}, {e0, n1}};
  b.height_m = 95;  // above both layers
  return b;
}

// A straight flight: up at `from`, across at height z_m, down at `to`.
FlightSpec flight(Eigen::Vector2d from, Eigen::Vector2d to, double z_m, double departure_s,
                  int echelon = 0) {
  FlightSpec f;
  f.waypoints_m = {{from.x(), from.y(), 0},
                   {from.x(), from.y(), z_m},
                   {to.x(), to.y(), z_m},
                   {to.x(), to.y(), 0}};
  f.departure_s = departure_s;
  f.cruise_speed_mps = 10;
  f.echelon = echelon;
  return f;
}

struct Scene {
  Scenario sc;
  Airspace air;
  Simulation sim;
  std::unique_ptr<TrafficHook> hook;

  Scene(Scenario s, Airspace a)
      : sc(std::move(s)),
        air(std::move(a)),
        sim(skylane::sim::make_sim_config(sc), sc.airspace.buildings) {}
  void start(skylane::sim::TrafficConfig cfg, double cruise_mps = 10.0) {
    std::vector<double> cruise(sim.flight_count(), cruise_mps);
    hook = std::make_unique<TrafficHook>(cfg, air, sc.obstacles, sim.flight_count(), cruise);
    sim.add_hook(HookStage::kTraffic, hook.get());
  }
  void run() {
    sim.run(sc.sim.duration_s);
    sim.finish();
    hook->finish(sim.time_s());
  }
};

std::unique_ptr<Scene> make_scene(Scenario sc) {
  auto air = Airspace::build(sc.airspace);
  EXPECT_TRUE(air.ok()) << air.error();
  return std::make_unique<Scene>(std::move(sc), std::move(*air));
}

// Two UAVs at 66 m, from e = -450 and e = +450 on the line n = 0 towards each other, departing
// together, flown to the end of the run.
std::unique_ptr<Scene> head_on(Scenario sc) {
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 0));
  s->sim.add_flight(flight({450, 0}, {-450, 0}, 66, 0));
  s->start(skylane::sim::traffic_config(s->sc));
  s->run();
  return s;
}

// Two UAVs meet head-on in a street 30 m wide between walls 500 m long: the avoidance circle
// (radius rpz + margin = 37 m) fits neither way, so both hold. Before right of way they held for
// each other and replanned onto the same street forever (timeouts). Now the one that ranks lower
// (same scheduled departure: the higher id, 1) yields by climbing to the other layer; both land
// and nothing touches.
TEST(TrafficHook, HeadOnInANarrowStreetOneYieldsByLayerAndBothLand) {
  Scenario sc = load(kOpen);
  sc.airspace.buildings = {wall("north", -250, 15, 250, 60), wall("south", -250, -60, 250, -15)};
  auto s = head_on(std::move(sc));
  const auto& r = s->sim.records();
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(r[1].phase, Phase::kLanded);
  EXPECT_EQ(r[0].echelon, 0);  // right of way: kept its layer
  EXPECT_EQ(r[1].echelon, 1);  // yielded: the layer above
  for (const auto& e : s->hook->tracker().events())
    EXPECT_NE(e.kind, skylane::traffic::PairEventKind::kLoS) << "LoS at " << e.start_s << " s";
}

// A UAV cruises east at 66 m and 10 m/s over the origin of a flight due to depart when its
// climb (66 m at 5 m/s: 13.2 s) would bring it into the layer just as the cruiser passes over.
// The departure is held on the ground until the cruiser is past, so no conflict ever involves
// the climbing UAV, and it departs later than scheduled.
TEST(TrafficHook, DepartureIsHeldOnTheGroundWhileTrafficCrossesItsColumn) {
  Scenario sc = load(kOpen);
  auto s = make_scene(std::move(sc));
  // The cruiser reaches the cruise height at about t = 13.5 s at e = -400 and flies east: over
  // e = 0 at about t = 55 s.
  s->sim.add_flight(flight({-400, 0}, {450, 0}, 66, 0));
  s->sim.add_flight(flight({0, 0}, {0, 250}, 66, 55 - 13.2));
  s->start(skylane::sim::traffic_config(s->sc));
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(r[1].phase, Phase::kLanded);
  EXPECT_GT(r[1].departure_s, r[1].scheduled_departure_s + 1.0);
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  for (const auto& e : s->hook->tracker().events()) {
    EXPECT_NE(static_cast<Phase>(e.phase_a), Phase::kTakeoff);
    EXPECT_NE(static_cast<Phase>(e.phase_b), Phase::kTakeoff);
  }
}

// A UAV due to land at (0, 5) from the upper layer (78 m) reaches its column top just as one
// cruising east at 66 m along n = 0 passes under it. Hand timing: the cruiser climbs 66 m at
// 5 m/s (13.2 s), then flies 450 m at 10 m/s: under the column at about t = 59 s; the lander
// climbs 78 m (15.6 s), then flies 421 m: at the top at about t = 59 s too. Descending at 3 m/s
// it is within hpz (7.62 m) of the cruiser's height 1.5 s later, 5 m from its track. A UAV in
// LANDING does not manoeuvre, and the cruiser cannot get 32 m clear in time: before, this was a
// LoS. Now the landing is held at the column top until the cruiser has passed: no LoS, both
// land, the lander later than it would have.
TEST(TrafficHook, ALandingIsHeldAtTheColumnTopWhileTrafficCrossesBelow) {
  Scenario sc = load(kOpen);
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 6));
  s->sim.add_flight(flight({300, 300}, {0, 5}, 78, 0, 1));
  s->start(skylane::sim::traffic_config(s->sc));
  struct Watch final : skylane::sim::TickHook {
    double top_s = -1;  // when UAV 1 first hovered at its column top held (AVOIDING there)
    void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
      const auto s1 = sim.world().slot(1);
      if (top_s < 0 && s1 != skylane::sim::kNoSlot && v.phase[s1] == Phase::kAvoiding &&
          (v.pos_m[s1] - Vector3d(0, 5, 78)).norm() < 5)
        top_s = v.t_s;
    }
  } watch;
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(r[1].phase, Phase::kLanded);
  EXPECT_GT(watch.top_s, 50.0);
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  for (const auto& e : s->hook->tracker().events())
    EXPECT_NE(e.kind, skylane::traffic::PairEventKind::kLoS) << "LoS at " << e.start_s << " s";
}

// The landing of the test above held for a UAV crossing under its column (UAV 0, departing at
// 6 s: under the column at about 65 s) while a second one (UAV 2, departing at 16 s, 100 m
// behind it on the same track) comes on 12 m below. The held UAV's braked descent (0.3 m/s)
// makes a conflict with UAV 2 within the look-ahead (12 m - 0.3 m/s x 20 s < hpz). Before, the
// hold took UAV 2 as a threat to circle: each circle ended the hold, the UAV was back in LANDING
// lower down and held again, four times in a second, until it was 0.5 m below the top (past the
// hold's test) with UAV 0 still blocking its descent. Now a held landing takes no UAV of ours in
// the layers as a threat (they give way to it): one hold, ended once, with the UAV at the top,
// and no LoS.
TEST(TrafficHook, AHeldLandingDoesNotCircleTheLayerBelowOutOfItsHold) {
  Scenario sc = load(kOpen);
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 6));
  s->sim.add_flight(flight({300, 300}, {0, 5}, 78, 0, 1));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 16));
  s->start(skylane::sim::traffic_config(s->sc));
  struct Watch final : skylane::sim::TickHook {
    Phase last = Phase::kWaiting;
    int holds_left = 0;         // AVOIDING over the column, then not
    double min_held_z_m = 1e9;  // its lowest height while AVOIDING over the column
    void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
      const auto s1 = sim.world().slot(1);
      if (s1 == skylane::sim::kNoSlot) return;
      const bool over = (v.pos_m[s1] - Vector3d(0, 5, 78)).head<2>().norm() < 10;
      if (over && v.phase[s1] == Phase::kAvoiding)
        min_held_z_m = std::min(min_held_z_m, v.pos_m[s1].z());
      if (over && last == Phase::kAvoiding && v.phase[s1] != Phase::kAvoiding) ++holds_left;
      last = v.phase[s1];
    }
  } watch;
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  const auto& r = s->sim.records();
  for (int k = 0; k < 3; ++k) EXPECT_EQ(r[k].phase, Phase::kLanded) << "uav " << k;
  EXPECT_EQ(watch.holds_left, 1);
  EXPECT_GT(watch.min_held_z_m, 78 - 0.5);
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  for (const auto& e : s->hook->tracker().events())
    EXPECT_NE(e.kind, skylane::traffic::PairEventKind::kLoS) << "LoS at " << e.start_s << " s";
}

// A balloon that never moves fills the street; the walls run the whole width of the map and the
// scene has one layer, so there is no way round, over or through. The UAV holds, replans onto
// the same street, holds again, and after max_hold_s of that blockage it is ABORTED with reason
// hold-limit instead of hovering until the run ends (a timeout).
TEST(TrafficHook, ABlockageWithNoWayRoundEndsInAHoldLimitAbort) {
  Scenario sc = load(std::string(kOpen) + R"(
obstacles:
  - {id: balloon, radius_m: 10, start_m: [0, 0, 66], velocity_mps: [0, 0, 0]}
)");
  sc.airspace.echelons.resize(1);
  sc.airspace.buildings = {wall("north", -600, 15, 600, 60), wall("south", -600, -60, 600, -15)};
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 0));
  auto cfg = skylane::sim::traffic_config(s->sc);
  cfg.max_hold_s = 60;
  s->start(cfg);
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(r[0].phase, Phase::kAborted);
  EXPECT_EQ(r[0].reason, AbortReason::kHoldLimit);
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  // It stopped short of the balloon (radius 10 m + 0.5 m) and was ended well before the run.
  EXPECT_LT(r[0].end_pos_m.x(), -10.5);
  EXPECT_LT(r[0].end_s, 200.0);
}

// Two UAVs head-on in the open circle round each other, each keeping right (south for the one
// flying east). A balloon sits on that arc. The UAV avoiding the other one must see the balloon
// too (the one contact of default was a UAV circling another one into the crane): no contact,
// both land.
TEST(TrafficHook, AUavAvoidingAnotherAlsoAvoidsAMovingObstacleOnItsArc) {
  Scenario sc = load(std::string(kOpen) + R"(
obstacles:
  - {id: balloon, radius_m: 6, start_m: [-40, -30, 66], velocity_mps: [0.5, 0, 0]}
)");
  auto s = head_on(std::move(sc));
  const auto& r = s->sim.records();
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(r[1].phase, Phase::kLanded);
}

// Counts, per flight, manoeuvres (AVOIDING, then CRUISE again) and those that ended on the tick
// after they began.
struct ManoeuvreWatch final : skylane::sim::TickHook {
  std::vector<std::int64_t> began;
  std::vector<Phase> last;
  int ended = 0, at_once = 0;
  void on_tick(const skylane::sim::TickView& v, Simulation&) override {
    for (std::size_t k = 0; k < v.ids.size(); ++k) {
      const auto id = v.ids[k];
      if (id >= last.size()) {
        last.resize(id + 1, Phase::kWaiting);
        began.resize(id + 1, 0);
      }
      if (v.phase[k] == Phase::kAvoiding && last[id] != Phase::kAvoiding) began[id] = v.tick;
      if (v.phase[k] == Phase::kCruise && last[id] == Phase::kAvoiding) {
        ++ended;
        at_once += v.tick - began[id] <= 1;
      }
      last[id] = v.phase[k];
    }
  }
};

// Commands UAV 0 westward (15 m/s) from t = 30 s to 40 s, then releases it, as an operator's
// manoeuvre would. The traffic layer brakes such a stale command (no threat of its own), so at
// the release the UAV is at about e = -309 m, moving west at 1.6 m/s, its leg east.
struct WestPush final : skylane::sim::TickHook {
  void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
    using skylane::sim::CommandKind;
    if (v.t_s >= 30.0 && v.t_s < 40.0 - 1e-6)
      sim.queue(
          skylane::sim::make_command(v.tick + 1, 0, CommandKind::kAvoid, Vector3d(-15, 0, 0)));
    else if (std::abs(v.t_s - 40.0) < 1e-6)
      sim.queue(skylane::sim::make_command(v.tick + 1, 0, CommandKind::kRelease));
  }
};

// A UAV whose velocity does not yet run along its leg, with an obstacle on the side it moves to
// but behind the leg: a balloon (radius 10 m) appears at t = 40.05 s at e = -330 m, 21 m west of
// the UAV. Its straight line at 1.6 m/s west comes inside R_a (15.5 m) in about 3.4 s; turning
// east at 4 m/s^2 it stops 0.3 m further west, never inside. Before, the start of a manoeuvre
// used the straight line and the resume the leg's velocity: 3 of its 4 manoeuvres ended on the
// tick after they began, over and over. Now both use the way back onto the leg: no manoeuvre
// starts, the UAV turns east, lands, and nothing touches.
TEST(TrafficHook, AManoeuvreIsNotStartedAndEndedOnTheVelocityAndTheLegInTurn) {
  Scenario sc = load(std::string(kOpen) + R"(
obstacles:
  - {id: balloon, radius_m: 10, start_m: [-330, 0, 66], velocity_mps: [0, 0, 0],
     active: {start_s: 40.05}}
)");
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 0));
  WestPush push;
  s->sim.add_hook(HookStage::kTraffic, &push);
  s->start(skylane::sim::traffic_config(s->sc));
  ManoeuvreWatch watch;
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(watch.at_once, 0) << "of " << watch.ended;
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(s->sim.collisions().size(), 0u);
}

// Holds one UAV in the air from t = 30 s for as long as it stays in layer 0, the way an operator's
// hold (or a layer so crowded that it never gets anywhere) would: AVOIDING with no manoeuvre of
// the traffic layer's own.
struct OperatorHold final : skylane::sim::TickHook {
  void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
    if (v.t_s < 30.0 || sim.records()[0].echelon != 0 ||
        sim.world().slot(0) == skylane::sim::kNoSlot)
      return;
    sim.queue(skylane::sim::make_command(v.tick + 1, 0, skylane::sim::CommandKind::kHold));
  }
};

// A flight whose remaining route stops shrinking is jammed after no_progress_s (120 s here): it
// hovers and changes layer, then flies on in the new layer and lands. Hand timing: it cruises
// east at 10 m/s from e = -450 (at the cruise height at about t = 13.5 s); its remaining route is
// last cut by 50 m at most 5 s before the hold at t = 30 s (50 m at 10 m/s) or while it brakes
// (from 10 m/s at up to 4 m/s^2: 2.5 s at least), so the layer change comes between
// 30 - 5 + 120 and 30 + 2.5 + 120 + 1 s (the last second: one layer try a second).
TEST(TrafficHook, AFlightThatMakesNoProgressChangesLayerAfterTheLimit) {
  Scenario sc = load(kOpen);
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 0));
  OperatorHold hold;
  s->sim.add_hook(HookStage::kTraffic, &hold);
  auto cfg = skylane::sim::traffic_config(s->sc);
  EXPECT_DOUBLE_EQ(cfg.no_progress_s, 180.0);  // the default
  cfg.no_progress_s = 120.0;
  s->start(cfg);
  double changed_s = -1;
  struct Watch final : skylane::sim::TickHook {
    double* changed_s;
    explicit Watch(double* c) : changed_s(c) {}
    void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
      if (*changed_s < 0 && sim.records()[0].echelon == 1) *changed_s = v.t_s;
    }
  } watch(&changed_s);
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(r[0].echelon, 1);
  EXPECT_GE(changed_s, 30.0 - 5.0 + 120.0);
  EXPECT_LE(changed_s, 30.0 + 2.5 + 120.0 + 1.0);
}

// Holds the given UAV in the air from `from_s` for as long as it is in layer `layer`.
struct LayerHold final : skylane::sim::TickHook {
  skylane::sim::UavId id;
  int layer;
  double from_s;
  LayerHold(skylane::sim::UavId i, int l, double f) : id(i), layer(l), from_s(f) {}
  void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
    if (v.t_s < from_s || sim.records()[id].echelon != layer ||
        sim.world().slot(id) == skylane::sim::kNoSlot)
      return;
    sim.queue(skylane::sim::make_command(v.tick + 1, id, skylane::sim::CommandKind::kHold));
  }
};

// A jammed flight leaves for the least crowded layer round it, not simply the next one up. UAV 0
// cruises east in the middle layer (78 m) and is held from t = 30 s at about e = -306 (at the
// cruise height at t = 15.6 s, then 10 m/s), so it is jammed at about t = 150 s
// (no_progress_s 120). UAVs 1 and 2 cruise east in the top layer (90 m) 100 m north and south of
// it (no conflict: 100 m > rpz) and hover there from t = 80 s, so at t = 150 s the layer above
// has two UAVs within 300 m of it and the one below none. Before, the first free layer in the
// order +1, -1 took it (the top one); now it goes down to layer 0, and everyone lands.
TEST(TrafficHook, AJammedFlightChangesToTheLeastCrowdedLayerRoundIt) {
  Scenario sc = load(kOpen);  // plus a third layer, cruise height 90 m
  sc.airspace.area.max_alt_m = 120;
  sc.airspace.echelons.push_back({84, 96});
  sc.sim.duration_s = 420;
  auto s = make_scene(std::move(sc));
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 78, 0, 1));
  s->sim.add_flight(flight({-400, 100}, {450, 100}, 90, 50, 2));
  s->sim.add_flight(flight({-400, -100}, {450, -100}, 90, 50, 2));
  LayerHold h0(0, 1, 30), h1(1, 2, 80), h2(2, 2, 80);
  for (auto* h : {&h0, &h1, &h2}) s->sim.add_hook(HookStage::kTraffic, h);
  auto cfg = skylane::sim::traffic_config(s->sc);
  cfg.no_progress_s = 120.0;
  s->start(cfg);
  struct Watch final : skylane::sim::TickHook {
    int first = -1;  // UAV 0's first new layer
    void on_tick(const skylane::sim::TickView&, Simulation& sim) override {
      if (first < 0 && sim.records()[0].echelon != 1) first = sim.records()[0].echelon;
    }
  } watch;
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(watch.first, 0);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(r[i].phase, Phase::kLanded) << "uav " << i;
  EXPECT_EQ(s->sim.collisions().size(), 0u);
}

// The strip scene: a no-fly zone south of n = -22.5 m, so the air at n = 1.5 m is clear (24 m
// from the zone's edge: 2 m outside its 20 m buffer plus the 2 m zone_margin_m, clearance_m 2 m)
// but not plannable: the planning grid blocks the 2 m cell [0, 2] (kRecord tests each cell grown
// by half a cell, to n = -1 m, inside the margin). As in default (session 5: a holder 24 m from
// campus-L). `balloon`: the obstacle line(s) to add; `layers`: the echelons kept. One flight
// east along n = 1.5 m at 66 m from e = -450, then to a destination in plannable air (450, 60).
std::unique_ptr<Scene> strip_scene(const std::string& balloon, std::size_t layers) {
  Scenario sc = load(std::string(kOpen) + R"(
zones:
  - id: strip
    polygon_m: [[-600, -250], [600, -250], [600, -22.5], [-600, -22.5]]
    floor_m: 0
    ceiling_m: 100
obstacles:
)" + balloon);
  sc.airspace.echelons.resize(layers);
  auto s = make_scene(std::move(sc));
  EXPECT_GT(s->air.clearance_m({-200, 1.5, 66}, 0), 1.9);  // clear air, yet not plannable:
  const auto g = s->air.grid_for_echelon(0, 0);
  const Vector3d c = (Vector3d(-200, 1.5, 66) - g->origin_m) / g->res_m;
  const auto cell = [](double u) { return static_cast<int>(std::floor(u)); };
  EXPECT_TRUE(g->is_blocked(cell(c.x()), cell(c.y()), cell(c.z())));
  FlightSpec f = flight({-450, 1.5}, {450, 60}, 66, 0);
  f.waypoints_m.insert(f.waypoints_m.begin() + 2, Vector3d(300, 1.5, 66));
  s->sim.add_flight(f);
  return s;
}

// Flies the strip scene with the given hold limit and replan interval (s): the holder must get
// out and land, touching nothing.
void fly_out(Scene& s, double max_hold_s, double hold_replan_s) {
  auto cfg = skylane::sim::traffic_config(s.sc);
  cfg.max_hold_s = max_hold_s;
  cfg.hold_replan_s = hold_replan_s;
  s.start(cfg);
  s.run();
  const auto& r = s.sim.records();
  EXPECT_EQ(r[0].phase, Phase::kLanded) << "reason " << static_cast<int>(r[0].reason);
  EXPECT_EQ(s.sim.collisions().size(), 0u);
}

// A holder in air that is clear but not plannable replans from the nearest plannable point. A
// balloon sits on the strip scene's route; from a blocked cell no arc checks free, so the UAV
// holds. Before, every replan from there was kStartBlocked and the hold ran into the hold limit
// (ABORTED hold-limit); now the replan starts from a free point a cell away and the flight
// lands, with no contact.
TEST(TrafficHook, AHolderInAirTheGridBlocksReplansFromTheNearestFreePoint) {
  auto s = strip_scene(
      "  - {id: balloon, radius_m: 10, start_m: [0, 1.5, 66], velocity_mps: [0, 0, 0]}\n", 1);
  fly_out(*s, 60, 10);
}

// The same holder's rejoin: the balloon is there only until t = 80 s (the UAV holds before it
// from about t = 50 s), replans are off (hold_replan_s 1000 s) and there is one layer, so once
// the balloon is gone only the rejoin can take the UAV on. Before, every rejoin from the blocked
// cell failed its grid checks and the hold ran into the hold limit (100 s); now it rejoins from
// a hop point and lands.
TEST(TrafficHook, AHolderInAirTheGridBlocksRejoinsFromTheNearestFreePoint) {
  auto s = strip_scene(
      "  - {id: balloon, radius_m: 10, start_m: [0, 1.5, 66], velocity_mps: [0, 0, 0],\n"
      "     active: {start_s: 0, end_s: 80}}\n",
      1);
  fly_out(*s, 100, 1000);
}

// The same holder's layer change: a balloon of radius 5 m stays on the route at 66 m, so the
// UAV (which yields to an obstacle) changes layer after yield_after_s; at 78 m it is 12 m above
// it, outside the balloon's 10.5 m half-height with margin. Replans are off. Before, the route in
// the other layer was kStartBlocked too (the zone's prism spans both) and the hold ran into the
// hold limit; now it is planned from a hop point and the UAV lands from layer 1.
TEST(TrafficHook, AHolderInAirTheGridBlocksChangesLayerFromTheNearestFreePoint) {
  auto s = strip_scene(
      "  - {id: balloon, radius_m: 5, start_m: [0, 1.5, 66], velocity_mps: [0, 0, 0]}\n", 2);
  fly_out(*s, 100, 1000);
  EXPECT_EQ(s->sim.records()[0].echelon, 1);
}

// A holder above a roof lower than its layer changes layer (downtown-dense, session 6: UAVs 1
// and 25 held over 30 m and 72 m roofs until the hold limit). A street 16 m wide between walls
// above both layers, paved with a 40 m building below the layers; a balloon of radius 5 m stays
// on the route at 66 m over it. R_a = 10.5 m does not fit between the walls, so the UAV holds
// and, yielding to an obstacle, changes layer after yield_after_s: at 78 m it is 12 m above the
// balloon, outside its 10.5 m half-height with margin. Replans are off. Before, every route was
// planned from the ground below the UAV, whose column runs through the roof: kStartBlocked in
// both layers (the hop points are on the roof too), and the hold ran into the hold limit.
TEST(TrafficHook, AHolderAboveALowRoofChangesLayer) {
  Scenario sc = load(std::string(kOpen) + R"(
obstacles:
  - {id: balloon, radius_m: 5, start_m: [0, 0, 66], velocity_mps: [0, 0, 0]}
)");
  skylane::planner::Building paving = wall("paving", -250, -8, 250, 8);
  paving.height_m = 40;
  sc.airspace.buildings = {wall("north", -250, 8, 250, 60), wall("south", -250, -60, 250, -8),
                           paving};
  auto s = make_scene(std::move(sc));
  EXPECT_FALSE(s->air.column_free({-20, 0}, 0, 66, 0));  // the roof is under the hold
  s->sim.add_flight(flight({-450, 0}, {450, 0}, 66, 0));
  fly_out(*s, 100, 1000);
  EXPECT_EQ(s->sim.records()[0].echelon, 1);
}

// Per flight: the fastest horizontal speed while AVOIDING and the farthest horizontal distance
// from its planned straight cruise line (from -> to).
struct DriftWatch final : skylane::sim::TickHook {
  std::vector<Eigen::Vector2d> from, to;
  std::vector<double> max_avoid_speed_mps, max_off_m;
  void on_tick(const skylane::sim::TickView& v, Simulation&) override {
    for (std::size_t k = 0; k < v.ids.size(); ++k) {
      const auto id = v.ids[k];
      if (id >= from.size()) continue;
      const Eigen::Vector2d d = (to[id] - from[id]).normalized();
      const Eigen::Vector2d r = v.pos_m[k].head<2>() - from[id];
      max_off_m[id] = std::max(max_off_m[id], std::abs(d.x() * r.y() - d.y() * r.x()));
      if (v.phase[k] == Phase::kAvoiding)
        max_avoid_speed_mps[id] = std::max(max_avoid_speed_mps[id], v.vel_mps[k].head<2>().norm());
    }
  }
};

// Two UAVs of ours that meet circle each other. Before, each added the other's velocity to its
// circle, and the other's velocity holds its own circle round the first: a loop with no fixed
// common velocity, so each mismatch of the two circles added to it (session 6: pairs at the
// 20 m/s limit, 300-400 m off their routes in random-fleet-medium). Here, in open air, one
// flight east along n = 0 and one from (200, -250) to (-200, 250) meet at 129 degrees: before,
// both flew at 20 m/s while avoiding and left their lines by 258 m and 309 m. Now each of such a
// pair circles the other's present position at half its cruise speed: neither flies faster than
// its cruise speed (10 m/s) while avoiding, neither drifts 150 m from its line, and both land
// with no LoS.
TEST(TrafficHook, APairCirclingEachOtherDoesNotSpeedUpOrDrift) {
  Scenario sc = load(kOpen);
  auto s = make_scene(std::move(sc));
  const Eigen::Vector2d a0(-250, 0), a1(250, 0), b0(200, -250), b1(-200, 250);
  s->sim.add_flight(flight(a0, a1, 66, 0));
  s->sim.add_flight(flight(b0, b1, 66, 0));
  s->start(skylane::sim::traffic_config(s->sc));
  DriftWatch watch;
  watch.from = {a0, b0};
  watch.to = {a1, b1};
  watch.max_avoid_speed_mps.assign(2, 0.0);
  watch.max_off_m.assign(2, 0.0);
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  const auto& r = s->sim.records();
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(r[k].phase, Phase::kLanded) << "uav " << k;
    EXPECT_LE(watch.max_avoid_speed_mps[k], 10.5) << "uav " << k;
    EXPECT_LE(watch.max_off_m[k], 150.0) << "uav " << k;
  }
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  for (const auto& e : s->hook->tracker().events())
    EXPECT_NE(e.kind, skylane::traffic::PairEventKind::kLoS) << "LoS at " << e.start_s << " s";
}

// The rejoin's flown-path check (flown_path.hpp) at work in the traffic layer, on the scene of
// flown_path_test.cpp: one layer [40, 50] (cruise 45 m), buildings planned 2 m out (UAV radius
// 0.5 m + margin 1.5 m), a tower E [27, 63] x N [-40, -8] and a block E [100, 120] x N [2, 40],
// both 60 m tall. The UAV flies north along e = 0 at 14 m/s towards A = (0, 30); its route then
// turns back to T = (21, -2.3) and runs east along n = -2.3 between the two buildings. A balloon
// (radius 2 m) at (0, 34) is active only from 33.8 s to 34.4 s, while the UAV passes n = -7 to
// n = 0 (hand timing: at cruise speed from n = -251 at 16.4 s, 14 m/s): a manoeuvre begins, the
// balloon is gone, and the UAV rejoins at speed, still northbound. The block hides the route's
// end from it; T passes every straight-line test (the chord, the swing triangle fanned by rays,
// the run-on past it), yet flown from 14 m/s north the velocity loop's swing onto T carries the
// UAV into the tower. With the check the rejoin takes A instead (the turn at A is flown as a
// corner of the route, braked for). Measured: with the check 4.1 m from the tower's footprint at
// the closest (the route's own corner at T), landed; with flown_free forced true, 0.55-0.65 m,
// a collision and no landing.
const std::string kRejoinScene = std::string(skylane::test::kTowerLayerYaml) + R"(
name: traffic-hook-rejoin
avoidance: {mode: circular, margin_m: 5}
sim: {dt_s: 0.1, duration_s: 120}
obstacles:
  - {id: balloon, radius_m: 2, start_m: [0, 34, 45], velocity_mps: [0, 0, 0],
     active: {start_s: 33.8, end_s: 34.4}}
)";

// Horizontal distance (m) from p to the rectangle E [e0, e1] x N [n0, n1] (exact).
double to_box_m(const Vector3d& p, double e0, double n0, double e1, double n1) {
  return std::hypot(std::max({e0 - p.x(), 0.0, p.x() - e1}),
                    std::max({n0 - p.y(), 0.0, p.y() - n1}));
}

// UAV 0's closest approach to the tower in the layer, and its state when its manoeuvre ended.
struct TowerWatch final : skylane::sim::TickHook {
  double min_tower_m = std::numeric_limits<double>::infinity();
  Phase last = Phase::kWaiting;
  int rejoins = 0;
  Vector3d rejoin_pos_m{0, 0, 0}, rejoin_vel_mps{0, 0, 0};
  void on_tick(const skylane::sim::TickView& v, Simulation&) override {
    if (v.ids.empty()) return;
    const Vector3d p = v.pos_m[0];
    if (p.z() > 40) min_tower_m = std::min(min_tower_m, to_box_m(p, 27, -40, 63, -8));
    if (last == Phase::kAvoiding && v.phase[0] == Phase::kCruise && rejoins++ == 0) {
      rejoin_pos_m = p;
      rejoin_vel_mps = v.vel_mps[0];
    }
    last = v.phase[0];
  }
};

TEST(TrafficHook, ARejoinAtSpeedBesideABuildingKeepsClearOfItAsFlown) {
  Scenario sc = load(kRejoinScene);
  sc.airspace.buildings = {wall("tower", 27, -40, 63, -8), wall("block", 100, 2, 120, 40)};
  for (auto& b : sc.airspace.buildings) b.height_m = 60;
  auto s = make_scene(std::move(sc));
  FlightSpec f;
  f.waypoints_m = {{0, -300, 0},   {0, -300, 45},   {0, 30, 45},
                   {21, -2.3, 45}, {200, -2.3, 45}, {200, -2.3, 0}};
  f.cruise_speed_mps = 14;
  f.echelon = 0;
  s->sim.add_flight(f);
  s->start(skylane::sim::traffic_config(s->sc), 14.0);
  TowerWatch watch;
  s->sim.add_hook(HookStage::kTraffic, &watch);
  s->run();
  // The scene is as staged: one manoeuvre, ended near n = 0 at speed, northbound.
  ASSERT_EQ(watch.rejoins, 1);
  EXPECT_NEAR(watch.rejoin_pos_m.y(), 0.0, 3.0);
  EXPECT_GT(watch.rejoin_vel_mps.y(), 12.0);
  const auto& r = s->sim.records();
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_GT(watch.min_tower_m, 2.0)
      << "closest approach to the tower " << watch.min_tower_m << " m";
  EXPECT_EQ(s->sim.collisions().size(), 0u);
}

}  // namespace

namespace {

// Flies the external drone (id 1) of AClimbIsHeldInItsColumnWhileAUavCrossesOverIt by
// telemetry: at 66 m north along e = -40 from (-40, -150) at t = 40 s, east from (-40, 0) at
// t = 55 s, landed at t = 100 s (e = 410 m).
struct DroneFlight final : skylane::sim::TickHook {
  void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
    using skylane::sim::CommandKind;
    using skylane::sim::make_command;
    const auto k = std::llround(v.t_s / v.dt_s);
    if (k == 400)
      sim.queue(make_command(v.tick + 1, 1, CommandKind::kSetState, Vector3d(-40, -150, 66),
                             Vector3d(0, 10, 0)));
    else if (k == 550)
      sim.queue(make_command(v.tick + 1, 1, CommandKind::kSetState, Vector3d(-40, 0, 66),
                             Vector3d(10, 0, 0)));
    else if (k == 1000)
      sim.queue(make_command(v.tick + 1, 1, CommandKind::kLand));
  }
};

// UAV 0 against UAV 1: the closest horizontal approach while less than hpz apart vertically,
// and its hover in its column (AVOIDING below 60 m): when it began, how long, how high, and
// where UAV 1 was when it ended.
struct ClimbWatch final : skylane::sim::TickHook {
  double min_h_m = std::numeric_limits<double>::infinity();
  double held_s = 0, held_from_s = -1, max_held_z_m = 0;
  double drone_e_at_release_m = -1e9;
  bool was_held = false;
  void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
    const auto s0 = sim.world().slot(0), s1 = sim.world().slot(1);
    if (s0 == skylane::sim::kNoSlot) return;
    const bool held = v.phase[s0] == Phase::kAvoiding && v.pos_m[s0].z() < 60;
    if (held) {
      if (held_from_s < 0) held_from_s = v.t_s;
      held_s += v.dt_s;
      max_held_z_m = std::max(max_held_z_m, v.pos_m[s0].z());
    }
    if (was_held && !held && s1 != skylane::sim::kNoSlot) drone_e_at_release_m = v.pos_m[s1].x();
    was_held = held;
    if (s1 == skylane::sim::kNoSlot) return;
    if (std::abs(v.pos_m[s0].z() - v.pos_m[s1].z()) < 7.62)
      min_h_m = std::min(min_h_m, (v.pos_m[s0] - v.pos_m[s1]).head<2>().norm());
  }
};

}  // namespace

// An external drone (telemetry: it is not ours to steer and does not give way) flies north at
// 66 m along e = -40 from t = 40 s and turns east at (-40, 0) at t = 55 s, straight over the
// pad of UAV 1 at (0, 0), whose climb (to 66 m at 5 m/s) was let go at t = 46 s: the departure
// hold saw the drone on its northbound line, 40 m from the column at its closest. Hand timing:
// the drone is over the column at t = 59 s, when UAV 1 (13.2 s of climb after about 0.5 s
// spinning up) reaches 66 m. Without the climb hold UAV 1 climbs on into the drone's path (a
// severe LoS: it passes right over the column); with it, it stops in its column (the turn is
// seen at about 45 m, and the braking takes it to about 50 m, more than hpz below the layer)
// and climbs once the drone has passed: no LoS, and it lands.
TEST(TrafficHook, AClimbIsHeldInItsColumnWhileAUavCrossesOverIt) {
  for (const bool hold : {false, true}) {
    auto s = make_scene(load(kOpen));
    s->sim.add_flight(flight({0, 0}, {0, 250}, 66, 46));
    FlightSpec drone;
    drone.external = true;
    drone.waypoints_m = {{-40, -150, 66}};
    drone.departure_s = 40;
    s->sim.add_flight(drone);
    auto cfg = skylane::sim::traffic_config(s->sc);
    if (!hold) cfg.max_climb_hold_s = 0;
    s->start(cfg);
    DroneFlight fly;
    s->sim.add_hook(HookStage::kTraffic, &fly);
    ClimbWatch watch;
    s->sim.add_hook(HookStage::kMetrics, &watch);
    s->run();
    const auto& c = s->hook->tracker().counters();
    if (!hold) {
      EXPECT_GE(c.severe_los, 1u);
      EXPECT_LT(watch.min_h_m, 16.0);
      EXPECT_EQ(watch.held_s, 0.0);
      continue;
    }
    EXPECT_EQ(s->sim.records()[0].phase, Phase::kLanded);
    EXPECT_EQ(s->sim.collisions().size(), 0u);
    EXPECT_EQ(c.los, 0u);
    EXPECT_GE(watch.min_h_m, 32.0);
    // Held in its column, more than hpz below the layer, from the turn on, for a few seconds.
    EXPECT_GT(watch.held_from_s, 55.0);
    EXPECT_LT(watch.held_from_s, 58.0);
    EXPECT_LT(watch.max_held_z_m, 66 - 7.62);
    EXPECT_GT(watch.held_s, 2.0);
    EXPECT_LT(watch.held_s, 15.0);
    // It climbed on only once the drone was past the column (east of it, moving away).
    EXPECT_GT(watch.drone_e_at_release_m, 0.0);
  }
}


// Each in the other's way: UAV 1 comes to land at (0, 5) from the upper layer (78 m) while
// UAV 0 climbs to that layer from a pad 10 m away, (10, 5), let go at t = 50 s (UAV 1 still
// 80 m from its column, passing it at the layer's height only after UAV 0's climb). UAV 1 reaches
// its column top at about t = 58 s with UAV 0 at about 40 m below it: its descent is blocked by
// the climb (a landing hold), and the climb by the held UAV 1 hovering 10 m from the top of the
// column. Had each waited for the other (checked without climb_ignores' rule for a landing held
// right above), both hovered for their limits (58.6 s of landing hold, 60 s of climb hold,
// landed at 181 s and 168 s). The climb goes first: the held landing, in its layer, circles
// clear of the climber as of any UAV in a column, and comes back to land once it has gone.
TEST(TrafficHook, AClimbAndALandingInEachOthersWayDoNotWaitForEachOther) {
  auto s = make_scene(load(kOpen));
  s->sim.add_flight(flight({10, 5}, {10, 250}, 78, 50, 1));
  s->sim.add_flight(flight({300, 250}, {0, 5}, 78, 0, 1));
  s->start(skylane::sim::traffic_config(s->sc));
  ClimbWatch watch;
  s->sim.add_hook(HookStage::kMetrics, &watch);
  s->run();
  const auto& r = s->sim.records();
  EXPECT_EQ(r[0].phase, Phase::kLanded);
  EXPECT_EQ(r[1].phase, Phase::kLanded);
  EXPECT_LT(watch.held_s, 10.0);
  EXPECT_LT(r[0].end_s, 140.0);
  EXPECT_LT(r[1].end_s, 140.0);
  EXPECT_EQ(s->sim.collisions().size(), 0u);
  EXPECT_EQ(s->hook->tracker().counters().los, 0u);
  EXPECT_GE(watch.min_h_m, 32.0);
}

// Two pads 7.5 m apart; UAV 1 is due 2.4 s after UAV 0 (policies seed 29, a severe LoS at
// 7.6 m), or at the same tick. Extrapolated in a straight line, UAV 0 climbing kept rising for
// ever, 12 m above UAV 1 all the way, and UAV 1 was let go: it reached the layer 2.4 s after UAV
// 0, which was then turning onto its leg a few metres away. Due together, neither saw the other
// (neither was airborne). Now the departure hold flies UAV 0 up its column and along its leg,
// and a departure let go counts against those after it: UAV 1 waits on the ground until UAV 0
// is clear of the column top (it departs at 14.9 s either way), and no LoS. (With neither, the
// pair due together had a LoS, and UAV 1 left at once in both cases.)
TEST(TrafficHook, ADepartureFromTheNextPadWaitsForTheClimbAhead) {
  for (const double behind_s : {0.0, 2.4}) {
    auto s = make_scene(load(kOpen));
    s->sim.add_flight(flight({0, 0}, {-150, 200}, 66, 10));
    s->sim.add_flight(flight({6.5, 3.7}, {-140, 210}, 66, 10 + behind_s));
    s->start(skylane::sim::traffic_config(s->sc));
    s->run();
    const auto& r = s->sim.records();
    EXPECT_EQ(r[0].phase, Phase::kLanded);
    EXPECT_EQ(r[1].phase, Phase::kLanded);
    EXPECT_EQ(r[0].departure_s, 10.0);
    EXPECT_GT(r[1].departure_s, 10 + behind_s + 1.0) << "behind " << behind_s << " s";
    EXPECT_EQ(s->hook->tracker().counters().los, 0u) << "behind " << behind_s << " s";
    EXPECT_EQ(s->sim.collisions().size(), 0u);
  }
}
