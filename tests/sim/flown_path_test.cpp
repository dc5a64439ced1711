// The rejoin's flown-path check against the real engine (Bullet world, the controller): a UAV
// moving north at 14 m/s is sent onto a way back whose target lies 21 m to its east, beside a
// tall building. Every straight-line test the rejoin made before (the chord to the target, the
// triangle of the stopping point along the present track and the target, fanned by rays, and the
// run-on past the target) finds only free cells, yet flown, the velocity loop's swing carries
// the UAV east into the building's clearance (random-fleet-large with xdp-shortcut, session 8:
// UAV 2984 hit a roof edge that way after a rejoin). flown_path_free predicts it; from a hover at
// the same point the same way back is free, predicted and flown.
#include "skylane/sim/flown_path.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/line_of_sight.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/simulation.hpp"
#include "tower_layer.hpp"

namespace {

using Eigen::Vector3d;
using skylane::sim::Command;
using skylane::sim::CommandKind;
using skylane::sim::Simulation;

// One layer [40, 50] (cruise 45 m), buildings planned 2 m out (radius 0.5 + margin 1.5), one
// building E [27, 63] x N [-40, -8], 60 m tall: south of the way back's leg on (n = -2.3, 5.7 m
// from its wall).
const std::string kScene = std::string(skylane::test::kTowerLayerYaml) + R"(
name: flown-path
avoidance: {mode: none}
sim: {dt_s: 0.1, duration_s: 60}
)";

constexpr double kZ = 45;
const Vector3d kTarget(21, -2.3, kZ);  // the way back's target (in a free cell, x in [20, 22])
const Vector3d kNext(200, -2.3, kZ);   // the leg on from it, straight on east past the building

double to_tower_m(const Vector3d& p) {  // horizontal distance to the raw footprint (exact)
  const double de = std::max({27 - p.x(), 0.0, p.x() - 63});
  const double dn = std::max({-40 - p.y(), 0.0, p.y() + 8});
  return std::hypot(de, dn);
}

// At the first tick the UAV is north of n = 0 (moving north), it is sent onto the way back from
// where it is (as the traffic layer's rejoin sends it: two copies of the position, then the
// target and the rest); its track from then on is kept.
struct Rejoin final : skylane::sim::TickHook {
  bool sent = false;
  Vector3d at{0, 0, 0}, vel{0, 0, 0};
  std::vector<Vector3d> track;
  void on_tick(const skylane::sim::TickView& v, Simulation& sim) override {
    if (v.ids.empty()) return;
    const Vector3d p = v.pos_m[0];
    if (!sent && p.z() > kZ - 0.5 && p.y() >= 0) {
      sent = true;
      at = p;
      vel = v.vel_mps[0];
      Command c;
      c.tick = v.tick + 1;
      c.id = v.ids[0];
      c.kind = CommandKind::kSetRoute;
      c.route = {p, p, kTarget, kNext, {kNext.x(), kNext.y(), 0}};
      sim.queue(std::move(c));
    }
    if (sent) track.push_back(p);
  }
};

struct Scene {
  skylane::sim::Scenario sc;
  std::shared_ptr<const skylane::planner::VoxelGrid> grid;
  std::unique_ptr<skylane::planner::Airspace> air;
};

Scene make_scene() {
  auto sc = skylane::sim::load_scenario_text(kScene, "flown_path_test.yaml");
  EXPECT_TRUE(sc.ok()) << sc.error();
  Scene s{*sc, nullptr, nullptr};
  skylane::planner::Building b;
  b.id = "tower";
  b.footprint.outer = {{27, -40}, {63, -40}, {63, -8}, {27, -8}};
  b.height_m = 60;
  s.sc.airspace.buildings = {b};
  auto air = skylane::planner::Airspace::build(s.sc.airspace);
  EXPECT_TRUE(air.ok()) << air.error();
  s.air = std::make_unique<skylane::planner::Airspace>(std::move(*air));
  s.grid = s.air->grid_for_echelon(0, 0.0);
  return s;
}

double min_distance(const std::vector<Vector3d>& track) {
  double d = std::numeric_limits<double>::infinity();
  for (const Vector3d& p : track) d = std::min(d, to_tower_m(p));
  return d;
}

TEST(FlownPath, ATurnBackAtSpeedThatTheStraightLineTestsPassIsFlownIntoTheClearance) {
  Scene s = make_scene();
  const auto& g = *s.grid;
  Simulation sim(skylane::sim::make_sim_config(s.sc), s.sc.airspace.buildings);
  skylane::sim::FlightSpec f;  // north along e = 0 at 14 m/s
  f.waypoints_m = {{0, -300, 0}, {0, -300, kZ}, {0, 300, kZ}, {0, 300, 0}};
  f.cruise_speed_mps = 14;
  sim.add_flight(f);
  Rejoin hook;
  sim.add_hook(skylane::sim::HookStage::kTraffic, &hook);
  sim.run(60.0);
  ASSERT_TRUE(hook.sent);
  EXPECT_GT(hook.vel.y(), 13.0);  // at cruise speed, northbound, when sent back

  // The straight-line tests the rejoin made (traffic_hook.cpp, swing_free and corner_free), done
  // here with the same grid primitive: all pass.
  namespace pl = skylane::planner;
  const Vector3d p = hook.at;
  EXPECT_TRUE(pl::segment_free(g, p, kTarget));
  const double vh = hook.vel.head<2>().norm();
  const double d_stop = vh * vh / 4.0 + 3.0;  // max accel 4 m/s^2
  const Vector3d stop = p + Vector3d(hook.vel.x() / vh, hook.vel.y() / vh, 0) * d_stop;
  EXPECT_TRUE(pl::segment_free(g, p, stop));
  EXPECT_TRUE(pl::segment_free(g, stop, kTarget));
  const int rays = static_cast<int>(std::ceil((kTarget - stop).head<2>().norm() / g.res_m));
  for (int k = 1; k < rays; ++k)
    EXPECT_TRUE(pl::segment_free(g, p, stop + (kTarget - stop) * (double(k) / rays))) << k;
  const Vector3d in = (kTarget - p).normalized();
  const Vector3d over = kTarget + Vector3d(in.x(), in.y(), 0) * 3.0;
  EXPECT_TRUE(pl::segment_free(g, kTarget, over));
  EXPECT_TRUE(pl::segment_free(g, over, kNext));

  // Flown by the engine, the swing goes into the building's 2 m planning clearance.
  const double flown = min_distance(hook.track);
  EXPECT_LT(flown, 2.0) << "closest approach " << flown << " m";
  std::printf("from %.1f m/s north: closest approach to the building %.2f m\n", vh, flown);

  // The prediction says so before the way back is commanded.
  skylane::sim::Controller c(sim.config().uav, {});
  const std::vector<Vector3d> way = {p, p, kTarget, kNext, {kNext.x(), kNext.y(), 0}};
  EXPECT_FALSE(skylane::sim::flown_path_free(c, g, way, 2, p, hook.vel, 14.0, 2));
}

TEST(FlownPath, TheSameWayBackFromAHoverIsPredictedAndFlownFree) {
  Scene s = make_scene();
  const auto& g = *s.grid;
  const Vector3d p(0, 0, kZ);
  Simulation sim(skylane::sim::make_sim_config(s.sc), s.sc.airspace.buildings);
  skylane::sim::FlightSpec f;  // up at p, then the same way back, from rest
  f.waypoints_m = {{0, 0, 0}, p, kTarget, kNext, {kNext.x(), kNext.y(), 0}};
  f.cruise_speed_mps = 14;
  sim.add_flight(f);
  struct Track final : skylane::sim::TickHook {
    std::vector<Vector3d> pts;
    void on_tick(const skylane::sim::TickView& v, Simulation&) override {
      if (!v.ids.empty() && v.pos_m[0].z() > kZ - 1) pts.push_back(v.pos_m[0]);
    }
  } track;
  sim.add_hook(skylane::sim::HookStage::kTraffic, &track);
  sim.run(40.0);
  ASSERT_FALSE(track.pts.empty());
  EXPECT_GT(min_distance(track.pts), 3.0);  // the chord's cells keep 3 m
  skylane::sim::Controller c(sim.config().uav, {});
  const std::vector<Vector3d> way = {p, p, kTarget, kNext, {kNext.x(), kNext.y(), 0}};
  EXPECT_TRUE(skylane::sim::flown_path_free(c, g, way, 2, p, Vector3d::Zero(), 14.0, 2));
}

}  // namespace
