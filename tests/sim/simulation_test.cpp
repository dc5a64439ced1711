#include "skylane/sim/simulation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "skylane/sim/signals.hpp"

namespace skylane::sim {
namespace {

// Climb to 40 m, an L-shaped cruise (200 m east, 150 m north), descent.
FlightSpec l_route(double speed = 12) {
  FlightSpec f;
  f.waypoints_m = {{0, 0, 0}, {0, 0, 40}, {200, 0, 40}, {200, 150, 40}, {200, 150, 0}};
  f.cruise_speed_mps = speed;
  f.echelon = 0;
  return f;
}

// Records per-tick maxima of the true state for the limit checks.
struct LimitProbe : TickHook {
  double max_speed = 0, max_climb = 0, max_descent = 0, max_h = 0;
  void on_tick(const TickView& v, Simulation&) override {
    for (const auto& vel : v.vel_mps) {
      max_speed = std::max(max_speed, vel.norm());
      max_h = std::max(max_h, std::hypot(vel.x(), vel.y()));
      max_climb = std::max(max_climb, vel.z());
      max_descent = std::max(max_descent, -vel.z());
    }
  }
};

TEST(Simulation, SingleUavFliesLRouteAndLandsWithinAcceptanceRadius) {
  SimConfig cfg;
  Simulation sim(cfg, {});
  const UavId id = sim.add_flight(l_route());
  LimitProbe probe;
  sim.add_hook(HookStage::kMetrics, &probe);
  const RunOutcome out = sim.run(400);
  ASSERT_TRUE(out.finished);
  const FlightRecord& r = sim.records()[id];
  EXPECT_EQ(r.phase, Phase::kLanded);
  const Eigen::Vector3d dest(200, 150, 0);
  EXPECT_LT(std::hypot(r.end_pos_m.x() - dest.x(), r.end_pos_m.y() - dest.y()),
            cfg.uav.acceptance_radius_m);
  EXPECT_LT(std::abs(r.end_pos_m.z()), cfg.uav.radius_m);
  // Limits (true velocity): tolerance only for single-precision Bullet state.
  EXPECT_LE(probe.max_speed, cfg.uav.max_speed_mps + 1e-3);
  EXPECT_LE(probe.max_h, 12 + 1e-3);
  EXPECT_LE(probe.max_climb, cfg.uav.max_climb_mps + 1e-3);
  EXPECT_LE(probe.max_descent, cfg.uav.max_descent_mps + 1e-3);
  EXPECT_GT(probe.max_h, 11.5);  // it did reach cruise speed
  // Flown length close to the planned 430 m (corners are cut inside the acceptance radius).
  EXPECT_NEAR(r.flown_m, 430.0, 8.0);
  // It cannot be faster than the legs at their speed limits.
  EXPECT_GE(r.end_s - r.departure_s, r.nominal_time_s);
  EXPECT_NEAR(r.nominal_time_s, 40.0 / 5 + 350.0 / 12 + 40.0 / 3, 1e-9);
  EXPECT_TRUE(sim.collisions().empty());
}

// A route as the planner gives it (run of nofly-heavy, flight 52): a 178 m leg into a tight arc
// of 2-6 m chords, a corner given three times, then a sharp turn. Braking only for the next
// corner, the UAV met the arc at 14.5 m/s, overshot it by 20 m, missed the corner and looped back
// across the zone it was going round. It must stay within the acceptance radius of the planned
// legs and fly no more than the route.
TEST(Simulation, TightArcAfterALongLegIsFlownWithoutOvershoot) {
  SimConfig cfg;
  Simulation sim(cfg, {});
  FlightSpec f;
  f.waypoints_m = {{178.14, -337.31, 0},  {178.14, -337.31, 97}, {179, -337, 97}, {90, -182, 97},
                   {88, -180, 97},        {82, -178, 97},        {82, -178, 97},  {82, -178, 97},
                   {-326.03, -44.46, 97}, {-326.03, -44.46, 0}};
  f.cruise_speed_mps = 15;
  const UavId id = sim.add_flight(f);
  struct Probe : TickHook {
    std::vector<Eigen::Vector3d> legs;
    double worst_m = 0;
    void on_tick(const TickView& v, Simulation&) override {
      for (const auto& p : v.pos_m) {
        double best = 1e9;
        for (std::size_t i = 1; i < legs.size(); ++i) {
          const Eigen::Vector3d d = legs[i] - legs[i - 1];
          const double l2 = d.squaredNorm();
          const double u = l2 > 0 ? std::clamp((p - legs[i - 1]).dot(d) / l2, 0.0, 1.0) : 0.0;
          best = std::min(best, (legs[i - 1] + u * d - p).norm());
        }
        worst_m = std::max(worst_m, best);
      }
    }
  } probe;
  probe.legs = f.waypoints_m;
  sim.add_hook(HookStage::kMetrics, &probe);
  sim.run(400);
  EXPECT_EQ(sim.phase(id), Phase::kLanded);
  EXPECT_LT(probe.worst_m, sim.config().uav.acceptance_radius_m);
  EXPECT_LT(sim.records()[id].flown_m, sim.records()[id].planned_length_m + 2.0);
}

TEST(Simulation, SameRunTwiceGivesTheSameChecksum) {
  auto run = [](double gps_sigma) {
    SimConfig cfg;
    cfg.wind_mps = {2, -1, 0};
    cfg.gps_sigma_h_m = gps_sigma;
    cfg.gps_sigma_v_m = gps_sigma;
    cfg.seed = 7;
    Simulation sim(cfg, {});
    for (int i = 0; i < 5; ++i) {
      FlightSpec f = l_route(9 + i);
      for (auto& w : f.waypoints_m) w.x() += 30.0 * i;
      f.departure_s = 2.0 * i;
      sim.add_flight(f);
    }
    sim.run(120);
    return sim.checksum();
  };
  EXPECT_EQ(run(0), run(0));
  EXPECT_EQ(run(1.5), run(1.5));
  EXPECT_NE(run(0), run(1.5));
}

TEST(Simulation, ThreadCountDoesNotChangeTheRun) {
  // Enough UAVs for the parallel controller and body loops to split (> 2 x 2048 slots), some
  // crossing in pairs so that contacts and crashes happen on the way, with GPS error on.
  auto run = [](int threads) {
    SimConfig cfg;
    cfg.wind_mps = {1, 0.5, 0};
    cfg.gps_sigma_h_m = cfg.gps_sigma_v_m = 0.5;
    cfg.threads = threads;
    Simulation sim(cfg, {});
    for (int i = 0; i < 4500; ++i) {
      const double x = 3.0 * (i % 90), y = 3.0 * (i / 90);
      FlightSpec f;
      f.waypoints_m = {
          {x, y, 0}, {x, y, 20}, {x + 40, y + (i % 2 ? 3.0 : -3.0), 20}, {x + 40, y, 0}};
      f.cruise_speed_mps = 8 + (i % 5);
      f.departure_s = 0.1 * (i % 7);
      sim.add_flight(f);
    }
    sim.run(8);
    return std::make_pair(sim.checksum(), sim.collisions().size());
  };
  const auto one = run(1), two = run(2);
  EXPECT_EQ(one.first, two.first);
  EXPECT_EQ(one.second, two.second);
  EXPECT_GT(one.second, 0u);
}

// One pool per run: the step's workers are offered to the hooks (null on one thread).
TEST(Simulation, PoolIsSharedWithTheHooksOnlyWithThreads) {
  SimConfig cfg;
  Simulation one(cfg, {});
  EXPECT_EQ(one.pool(), nullptr);
  cfg.threads = 2;
  Simulation two(cfg, {});
  ASSERT_NE(two.pool(), nullptr);
  EXPECT_EQ(two.pool()->size(), 2);
}

TEST(Simulation, WindIsCompensatedAndTheUavStillLands) {
  // A 4 m/s crosswind from the south on the east leg (y = 0) and 3 m/s along it. Uncompensated
  // it would push the UAV north at up to 4 m/s; the observer holds the track within 1 m.
  struct CrossTrack : TickHook {
    double max_dev = 0;
    void on_tick(const TickView& v, Simulation&) override {
      for (std::size_t s = 0; s < v.ids.size(); ++s)
        if (v.phase[s] == Phase::kCruise && v.waypoint[s] == 2 && v.pos_m[s].x() > 20 &&
            v.pos_m[s].x() < 180)
          max_dev = std::max(max_dev, std::abs(v.pos_m[s].y()));
    }
  } probe;
  SimConfig cfg;
  cfg.wind_mps = {3, 4, 0};
  Simulation sim(cfg, {});
  const UavId id = sim.add_flight(l_route());
  sim.add_hook(HookStage::kMetrics, &probe);
  ASSERT_TRUE(sim.run(400).finished);
  EXPECT_LT(probe.max_dev, 1.0);
  const FlightRecord& r = sim.records()[id];
  EXPECT_EQ(r.phase, Phase::kLanded);
  EXPECT_LT(std::hypot(r.end_pos_m.x() - 200, r.end_pos_m.y() - 150), cfg.uav.acceptance_radius_m);
}

TEST(Simulation, TwoUavsFlownIntoEachOtherBothCrash) {
  SimConfig cfg;
  Simulation sim(cfg, {});
  FlightSpec a, b;
  a.waypoints_m = {{0, 0, 0}, {0, 0, 30}, {200, 0, 30}, {200, 0, 0}};
  b.waypoints_m = {{200, 0, 0}, {200, 0, 30}, {0, 0, 30}, {0, 0, 0}};
  a.cruise_speed_mps = b.cruise_speed_mps = 15;
  const UavId ia = sim.add_flight(a), ib = sim.add_flight(b);
  sim.run(100);
  EXPECT_EQ(sim.phase(ia), Phase::kCrashed);
  EXPECT_EQ(sim.phase(ib), Phase::kCrashed);
  ASSERT_EQ(sim.collisions().size(), 1u);
  const CollisionEvent& e = sim.collisions()[0];
  EXPECT_EQ(e.kind, ContactKind::kUav);
  EXPECT_EQ(e.uav, ia);
  EXPECT_EQ(e.other, ib);
  EXPECT_NEAR(e.where_m.x(), 100, 2.0);  // symmetric flights meet half way
  EXPECT_NEAR(e.where_m.z(), 30, 0.5);
  EXPECT_EQ(e.phase_uav, Phase::kCruise);
  EXPECT_EQ(sim.airborne(), 0u);
}

TEST(Simulation, RouteThroughABuildingEndsInACrash) {
  planner::Building wall{"wall", {{{100, -50}, {110, -50}, {110, 50}, {100, 50}}, {}}, 60};
  SimConfig cfg;
  Simulation sim(cfg, std::span<const planner::Building>(&wall, 1));
  FlightSpec f;
  f.waypoints_m = {{0, 0, 0}, {0, 0, 30}, {200, 0, 30}, {200, 0, 0}};
  f.cruise_speed_mps = 15;
  const UavId id = sim.add_flight(f);
  sim.run(100);
  EXPECT_EQ(sim.phase(id), Phase::kCrashed);
  ASSERT_EQ(sim.collisions().size(), 1u);
  EXPECT_EQ(sim.collisions()[0].kind, ContactKind::kBuilding);
  EXPECT_EQ(sim.collisions()[0].other, 0u);
  // The sphere touches the west face: centre one radius before x = 100.
  EXPECT_NEAR(sim.collisions()[0].where_m.x(), 100 - cfg.uav.radius_m, 0.05);
}

TEST(Simulation, AvoidCommandOverridesTheRouteUntilReleased) {
  struct Avoider : TickHook {
    UavId id = 0;
    void on_tick(const TickView& v, Simulation& sim) override {
      if (v.tick == 100)
        sim.queue(make_command(v.tick + 1, id, CommandKind::kAvoid, Eigen::Vector3d{0, 6, 0}));
      if (v.tick == 150) sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
    }
  } avoider;
  SimConfig cfg;
  Simulation sim(cfg, {});
  avoider.id = sim.add_flight(l_route());
  sim.add_hook(HookStage::kTraffic, &avoider);
  sim.run(10.15);  // tick 101 done: the command has been flown for one tick
  EXPECT_EQ(sim.phase(avoider.id), Phase::kAvoiding);
  sim.run(15.05);
  const std::uint32_t s = sim.world().slot(avoider.id);
  EXPECT_NEAR(sim.world().vel_mps[s].y(), 6.0, 0.3);  // north, as commanded
  sim.run(15.25);
  EXPECT_EQ(sim.phase(avoider.id), Phase::kCruise);
  EXPECT_TRUE(sim.run(500).finished);
  EXPECT_EQ(sim.records()[avoider.id].phase, Phase::kLanded);
  EXPECT_GT(sim.records()[avoider.id].avoid_ticks, 45u);
}

// kHold on a flight still WAITING keeps it on the ground: queued for ticks 10..29 on a flight
// due at t = 1 s (tick 10), it departs at tick 30 (t = 3 s), the first tick without one.
TEST(Simulation, HoldOnAWaitingFlightKeepsItOnTheGround) {
  struct GroundHold : TickHook {
    UavId id = 0;
    void on_tick(const TickView& v, Simulation& sim) override {
      if (v.tick >= 9 && v.tick < 29) sim.queue(make_command(v.tick + 1, id, CommandKind::kHold));
    }
  } holder;
  Simulation sim(SimConfig{}, {});
  FlightSpec f = l_route();
  f.departure_s = 1.0;
  holder.id = sim.add_flight(f);
  sim.add_hook(HookStage::kTraffic, &holder);
  sim.run(2.95);
  EXPECT_EQ(sim.phase(holder.id), Phase::kWaiting);
  sim.run(3.05);
  EXPECT_EQ(sim.phase(holder.id), Phase::kTakeoff);
  EXPECT_DOUBLE_EQ(sim.records()[holder.id].departure_s, 3.0);
  EXPECT_DOUBLE_EQ(sim.records()[holder.id].scheduled_departure_s, 1.0);
}

// kSetRoute with an echelon moves the flight to that layer (what the traffic layer's layer change
// does); without one the layer is kept.
TEST(Simulation, SetRouteWithAnEchelonMovesTheFlightToThatLayer) {
  struct Replanner : TickHook {
    UavId id = 0;
    std::int32_t seen_100 = -9, seen_120 = -9;  // the layer right after each replan
    void on_tick(const TickView& v, Simulation& sim) override {
      if (v.tick == 101) seen_100 = v.echelon[0];
      if (v.tick == 121) seen_120 = v.echelon[0];
      if (v.tick != 100 && v.tick != 120) return;
      Command c = make_replan_command(v.tick + 1, id, v.pos_m[0], sim.route(id));
      if (v.tick == 120) c.echelon = 2;
      sim.queue(std::move(c));
    }
  } replanner;
  Simulation sim(SimConfig{}, {});
  FlightSpec f = l_route();
  f.echelon = 0;
  replanner.id = sim.add_flight(f);
  sim.add_hook(HookStage::kTraffic, &replanner);
  sim.run(13);
  EXPECT_EQ(replanner.seen_100, 0);  // no echelon: kept
  EXPECT_EQ(replanner.seen_120, 2);
  EXPECT_EQ(sim.records()[replanner.id].echelon, 2);
}

TEST(Simulation, CommandsOfOneTickApplyInSequenceOrder) {
  // Queued for the same tick: the later sequence number wins, whatever the order in the vector.
  auto final_phase = [](bool release_last) {
    Simulation sim(SimConfig{}, {});
    const UavId id = sim.add_flight(l_route());
    sim.run(20);
    const std::int64_t t = sim.tick() + 3;
    if (release_last) {
      sim.queue(make_command(t, id, CommandKind::kAvoid, Eigen::Vector3d{0, 5, 0}));
      sim.queue(make_command(t, id, CommandKind::kRelease));
    } else {
      sim.queue(make_command(t, id, CommandKind::kRelease));
      sim.queue(make_command(t, id, CommandKind::kAvoid, Eigen::Vector3d{0, 5, 0}));
    }
    sim.queue(make_command(t + 1, id, CommandKind::kHold));  // a later tick: not yet
    sim.run(sim.time_s() + 0.35);  // ticks t-3 .. t-1 and t... (t + 1 not reached)
    EXPECT_EQ(sim.tick(), t + 1);
    return sim.phase(id);
  };
  EXPECT_EQ(final_phase(true), Phase::kCruise);
  EXPECT_EQ(final_phase(false), Phase::kAvoiding);
}

TEST(Simulation, HooksSeeDenseSpansInStageOrder) {
  struct Probe : TickHook {
    std::vector<int>* log;
    int tag;
    std::size_t n = 0;
    void on_tick(const TickView& v, Simulation& sim) override {
      log->push_back(tag);
      n = v.ids.size();
      EXPECT_EQ(v.pos_m.size(), n);
      EXPECT_EQ(v.vel_mps.size(), n);
      EXPECT_EQ(v.phase.size(), n);
      EXPECT_EQ(n, sim.airborne());
      for (std::size_t s = 0; s < n; ++s) EXPECT_EQ(sim.world().slot(v.ids[s]), s);
    }
  };
  std::vector<int> log;
  Probe metrics, safety, traffic;
  metrics.log = safety.log = traffic.log = &log;
  metrics.tag = 3, safety.tag = 2, traffic.tag = 1;
  Simulation sim(SimConfig{}, {});
  for (int i = 0; i < 3; ++i) {
    FlightSpec f = l_route();
    for (auto& w : f.waypoints_m) w.y() += 50.0 * i;
    f.departure_s = 1.0 * i;
    sim.add_flight(f);
  }
  sim.add_hook(HookStage::kMetrics, &metrics);
  sim.add_hook(HookStage::kSafety, &safety);
  sim.add_hook(HookStage::kTraffic, &traffic);
  sim.step();
  EXPECT_EQ(log, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(traffic.n, 1u);  // departures at 0, 1, 2 s
  sim.run(2.05);
  EXPECT_EQ(traffic.n, 3u);
}

TEST(Simulation, StopFlagInterruptsAtATickBoundary) {
  SimConfig cfg;
  Simulation sim(cfg, {});
  sim.add_flight(l_route());
  std::atomic<bool> stop{false};
  struct Stopper : TickHook {
    std::atomic<bool>* flag;
    void on_tick(const TickView& v, Simulation&) override {
      if (v.tick == 41) flag->store(true);
    }
  } stopper;
  stopper.flag = &stop;
  sim.add_hook(HookStage::kMetrics, &stopper);
  const RunOutcome out = sim.run(400, &stop);
  EXPECT_TRUE(out.interrupted);
  EXPECT_EQ(sim.tick(), 42);
  EXPECT_EQ(out.ticks, 42);
  sim.finish();
  EXPECT_EQ(sim.records()[0].phase, Phase::kAborted);
  EXPECT_EQ(sim.records()[0].reason, AbortReason::kTimeout);
}

TEST(Simulation, LeavingTheAreaAborts) {
  SimConfig cfg;
  cfg.area = planner::Area{-50, -50, 100, 100, 120};
  Simulation sim(cfg, {});
  const UavId id = sim.add_flight(l_route());  // the east leg runs to x = 200
  sim.run(400);
  EXPECT_EQ(sim.phase(id), Phase::kAborted);
  EXPECT_EQ(sim.records()[id].reason, AbortReason::kLeftArea);
  EXPECT_NEAR(sim.records()[id].end_pos_m.x(), 100, 1.5);  // one tick past the edge at most
}

TEST(Simulation, ExternalUavCoastsOnItsTelemetry) {
  Simulation sim(SimConfig{}, {});
  FlightSpec f;
  f.external = true;
  f.waypoints_m = {{0, 0, 0}};
  const UavId id = sim.add_flight(f);
  sim.step();  // departs at tick 0, stays where it is (no controller, gravity cancelled)
  EXPECT_NEAR(sim.world().pos_m[sim.world().slot(id)].z(), 0, 1e-6);
  sim.queue(make_command(sim.tick(), id, CommandKind::kSetState, Eigen::Vector3d(10, 20, 30),
                         Eigen::Vector3d(2, 0, 0)));
  for (int k = 0; k < 10; ++k) sim.step();  // 1 s at 2 m/s east
  const Eigen::Vector3d p = sim.world().pos_m[sim.world().slot(id)];
  EXPECT_NEAR(p.x(), 12, 1e-4);
  EXPECT_NEAR(p.y(), 20, 1e-4);
  EXPECT_NEAR(p.z(), 30, 1e-4);
  sim.queue(make_command(sim.tick(), id, CommandKind::kLand));
  sim.step();
  EXPECT_EQ(sim.phase(id), Phase::kLanded);
}

TEST(Simulation, ShortRouteIsAbortedAndCounted) {
  Simulation sim(SimConfig{}, {});
  FlightSpec f;
  f.waypoints_m = {{0, 0, 0}};
  const UavId id = sim.add_flight(f);
  EXPECT_EQ(sim.phase(id), Phase::kAborted);
  EXPECT_EQ(sim.records()[id].reason, AbortReason::kNoRoute);
  EXPECT_TRUE(sim.all_final());
}

}  // namespace
}  // namespace skylane::sim
