#include "skylane/sim/dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace skylane::sim {
namespace {

// A Dynamics with UAVs moving at constant velocity (thrust = weight, no drag), one step at a time.
struct Rig {
  UavParams params;
  DynamicsConfig config;
  World world;
  std::unique_ptr<Dynamics> dyn;
  std::vector<Contact> contacts;

  explicit Rig(double drag = 0, Eigen::Vector3d wind = Eigen::Vector3d::Zero()) {
    params.drag_coeff_kg_m = drag;
    config.wind_mps = wind;
    dyn = std::make_unique<Dynamics>(params, config);
  }
  UavId add(UavId id, Eigen::Vector3d p, Eigen::Vector3d v) {
    const std::uint32_t s = world.add(id);
    world.pos_m[s] = p;
    world.vel_mps[s] = v;
    world.phase[s] = Phase::kCruise;
    dyn->add_body(s, id, p, v);
    return id;
  }
  void hover_all() {
    for (auto& f : world.thrust_N) f = Eigen::Vector3d(0, 0, params.mass_kg * config.gravity_mps2);
  }
  // Steps until a contact or n steps; returns the step index (0-based) of the first contact.
  int run(int n) {
    for (int k = 0; k < n; ++k) {
      hover_all();
      dyn->step(world, contacts);
      if (!contacts.empty()) return k;
    }
    return -1;
  }
};

TEST(Dynamics, FreeFallMatchesSemiImplicitEuler) {
  Rig rig;
  rig.add(0, {0, 0, 100}, {0, 0, 0});
  const double g = rig.config.gravity_mps2, dt = rig.config.dt_s;
  for (int k = 1; k <= 20; ++k) {
    rig.world.thrust_N[0].setZero();
    rig.dyn->step(rig.world, rig.contacts);
    // v_k = -g k dt, z_k = z_0 - g dt^2 k (k + 1) / 2 (velocity first, then position).
    EXPECT_NEAR(rig.world.vel_mps[0].z(), -g * k * dt, 1e-4);
    EXPECT_NEAR(rig.world.pos_m[0].z(), 100 - g * dt * dt * k * (k + 1) / 2, 1e-3);
  }
  EXPECT_TRUE(rig.contacts.empty());
}

TEST(Dynamics, WindPushesAFreeUavAsQuadraticDragPredicts) {
  // du/dt = -(k/m) u^2 for the air speed u = w - v: u(t) = u0 / (1 + (k/m) u0 t).
  const double k = 0.05, w = 4.0;
  Rig rig(k, {w, 0, 0});
  rig.add(0, {0, 0, 50}, {0, 0, 0});
  rig.run(100);  // 10 s
  const double u = w / (1 + k / rig.params.mass_kg * w * 10.0);
  EXPECT_NEAR(w - rig.world.vel_mps[0].x(), u, 0.02 * u);
  EXPECT_GT(rig.world.pos_m[0].x(), 10.0);
  EXPECT_NEAR(rig.world.pos_m[0].y(), 0, 1e-6);
  EXPECT_NEAR(rig.world.pos_m[0].z(), 50, 1e-3);
}

TEST(Dynamics, UavFlownIntoABuildingTouchesItsWall) {
  planner::Building b{"box", {{{100, -20}, {120, -20}, {120, 20}, {100, 20}}, {}}, 40};
  Rig rig;
  rig.dyn->add_buildings(std::span<const planner::Building>(&b, 1));
  EXPECT_EQ(rig.dyn->building_count(), 1u);
  rig.add(3, {90.2, 0, 20}, {15, 0, 0});
  // Touch when the centre reaches x = 99.5: after 9.3 m, in the 7th step (index 6).
  EXPECT_EQ(rig.run(20), 6);
  ASSERT_EQ(rig.contacts.size(), 1u);
  EXPECT_EQ(rig.contacts[0].kind, ContactKind::kBuilding);
  EXPECT_EQ(rig.contacts[0].uav, 3u);
  EXPECT_EQ(rig.contacts[0].other, 0u);
  EXPECT_NEAR(rig.contacts[0].where_m.x(), 99.5, 0.02);
}

TEST(Dynamics, FastUavCannotTunnelThroughAThinWall) {
  planner::Building b{"wall", {{{100, -20}, {100.2, -20}, {100.2, 20}, {100, 20}}, {}}, 40};
  Rig rig;
  rig.dyn->add_buildings(std::span<const planner::Building>(&b, 1));
  rig.add(0, {98.9, 0, 10}, {20, 0, 0});  // 2 m per step: the sphere never overlaps at a tick
  EXPECT_EQ(rig.run(5), 0);
  ASSERT_EQ(rig.contacts.size(), 1u);
  EXPECT_NEAR(rig.contacts[0].where_m.x(), 99.5, 0.02);
}

TEST(Dynamics, ConcaveBuildingIsHitOnlyWhereItsFootprintIs) {
  // L-shaped block (arms 20 m wide) with a 10 m courtyard hole in its corner square.
  planner::Building l{"L", {{{0, 0}, {60, 0}, {60, 20}, {20, 20}, {20, 60}, {0, 60}}, {}}, 30};
  l.footprint.holes.push_back({{5, 5}, {15, 5}, {15, 15}, {5, 15}});
  Rig rig;
  rig.dyn->add_buildings(std::span<const planner::Building>(&l, 1));
  rig.add(0, {40, 58, 10}, {0, -10, 0});  // in the convex hull, outside the L: stops short of y=20
  rig.add(1, {10, 10, 50}, {0, 0, -5});   // down into the courtyard, below the roof
  rig.add(2, {40, 30, 10}, {10, 0, 0});   // through the notch, east: free air all the way
  EXPECT_EQ(rig.run(35), -1);  // 3.5 s: UAV 0 reaches y = 23, UAV 1 z = 32.5, UAV 2 x = 75
  rig.dyn->set_state(0, rig.world.pos_m[0], Eigen::Vector3d::Zero());  // UAV 0 hovers
  EXPECT_EQ(rig.run(40), -1);  // 4 s more: UAV 1 down to z = 12.5, inside the courtyard
  EXPECT_LT(rig.world.pos_m[1].z(), 13);
  EXPECT_GT(rig.world.pos_m[2].x(), 110);
  // Now UAV 0 south into the arm (its y = 20 face) and UAV 1 east into the courtyard wall.
  rig.dyn->set_state(0, rig.world.pos_m[0], {0, -10, 0});
  rig.dyn->set_state(1, rig.world.pos_m[1], {5, 0, 0});
  std::vector<Contact> all;
  for (int k = 0; k < 40 && all.size() < 2; ++k) {
    rig.contacts.clear();
    rig.run(1);
    all.insert(all.end(), rig.contacts.begin(), rig.contacts.end());
  }
  ASSERT_EQ(all.size(), 2u);
  for (const Contact& c : all) {
    EXPECT_EQ(c.kind, ContactKind::kBuilding);
    if (c.uav == 0) {
      EXPECT_NEAR(c.where_m.y(), 20.5, 0.02);
    }
    if (c.uav == 1) {
      EXPECT_NEAR(c.where_m.x(), 14.5, 0.02);
    }
  }
}

TEST(Dynamics, HeadOnUavsCollideBetweenTicks) {
  Rig rig;
  rig.add(5, {0, 0, 30}, {15, 0, 0});
  rig.add(2, {10.5, 0, 30}, {-15, 0, 0});  // gaps at ticks: 10.5, 7.5, 4.5, 1.5, -1.5: never < 1
  EXPECT_EQ(rig.run(6), 3);
  ASSERT_EQ(rig.contacts.size(), 1u);
  const Contact& c = rig.contacts[0];
  EXPECT_EQ(c.kind, ContactKind::kUav);
  EXPECT_EQ(c.uav, 2u);  // the lower id first
  EXPECT_EQ(c.other, 5u);
  // Touch at gap 1 m: 9.5 m closed at 30 m/s = 0.3167 s, fraction 0.1667 of step 4.
  EXPECT_NEAR(c.fraction, (9.5 / 30 - 0.3) / 0.1, 1e-3);
  EXPECT_NEAR(c.where_m.x(), 5.25, 1e-3);
}

// Bodies leave in a batch (every other one of a column 1.2 m apart, whose swept boxes neighbour
// the kept ones' in the UAV broadphase): the kept ones still meet on time, no removed one appears
// in a contact, and a world with bodies that left since its last step is destroyed cleanly.
TEST(Dynamics, BodiesThatLeaveDropTheirPairsAndTheOthersStillCollide) {
  Rig rig;
  for (UavId i = 0; i < 40; ++i) rig.add(10 + i, {0, 1.2 * i, 30}, {15, 0, 0});
  rig.add(5, {10.5, 0, 30}, {-15, 0, 0});  // head-on with id 10: gaps 10.5, 7.5, 4.5, 1.5, -1.5
  EXPECT_EQ(rig.run(1), -1);               // gap 7.5
  for (UavId id = 11; id < 50; id += 2) {
    const std::uint32_t s = rig.world.slot(id);
    rig.dyn->remove_body(s);
    rig.world.remove(s);
  }
  EXPECT_EQ(rig.dyn->body_count(), 21u);
  EXPECT_EQ(rig.run(5), 2);  // touch between gaps 1.5 and -1.5
  ASSERT_EQ(rig.contacts.size(), 1u);
  EXPECT_EQ(rig.contacts[0].uav, 5u);
  EXPECT_EQ(rig.contacts[0].other, 10u);
  for (UavId id : {10u, 12u, 14u}) {  // left with no step after: released by the destructor
    const std::uint32_t s = rig.world.slot(id);
    rig.dyn->remove_body(s);
    rig.world.remove(s);
  }
  EXPECT_EQ(rig.dyn->body_count(), 18u);
}

TEST(Dynamics, NearMissIsNotACollision) {
  Rig rig;
  rig.add(0, {0, 0, 30}, {15, 0, 0});
  rig.add(1, {10, 1.05, 30}, {-15, 0, 0});  // passes 1.05 m apart: spheres of 0.5 m never touch
  EXPECT_EQ(rig.run(10), -1);
}

TEST(Dynamics, GroundIsACrashExceptWhenLanding) {
  Rig rig;
  rig.add(0, {0, 0, 0.2}, {0, 0, -3});
  rig.add(1, {5, 0, 0.2}, {0, 0, -3});
  rig.world.phase[1] = Phase::kLanding;
  EXPECT_EQ(rig.run(5), 2);  // z = 0.2 - 0.3 (k + 1) < -0.5 first at k = 2
  ASSERT_EQ(rig.contacts.size(), 1u);
  EXPECT_EQ(rig.contacts[0].kind, ContactKind::kGround);
  EXPECT_EQ(rig.contacts[0].uav, 0u);
}

// The skyline pre-filter: a UAV whose swept box clears every roof near it is not tested against
// the buildings, one whose box reaches a roof is. The sphere (radius 0.5 m) skims a 10 m roof at
// 10.6 m (0.1 m above it: no touch) and at 10.4 m (touches), then both fly on into a 40 m tower
// in the next block, where both touch its wall.
TEST(Dynamics, RoofsAreSkimmedOrTouchedByTheSphereNotByTheSkylineCells) {
  const std::vector<planner::Building> b = {
      {"low", {{{0, -20}, {40, -20}, {40, 20}, {0, 20}}, {}}, 10},
      {"tower", {{{100, -20}, {120, -20}, {120, 20}, {100, 20}}, {}}, 40},
  };
  Rig rig;
  rig.dyn->add_buildings(b);
  rig.add(0, {-10, -5, 10.6}, {10, 0, 0});
  rig.add(1, {-10, 5, 10.4}, {10, 0, 0});
  std::vector<Contact> all;
  for (int k = 0; k < 120 && all.size() < 3; ++k) {
    rig.contacts.clear();
    rig.run(1);
    for (const Contact& c : rig.contacts) {
      all.push_back(c);
      const std::uint32_t s = rig.world.slot(c.uav);
      rig.dyn->remove_body(s);
      rig.world.remove(s);
    }
  }
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].uav, 1u);  // the roof, when the sphere's edge reaches x = 0
  EXPECT_EQ(all[0].other, 0u);
  EXPECT_NEAR(all[0].where_m.x(), -std::sqrt(0.5 * 0.5 - 0.4 * 0.4), 0.02);
  EXPECT_EQ(all[1].uav, 0u);  // the tower's wall at x = 100
  EXPECT_EQ(all[1].other, 1u);
  EXPECT_NEAR(all[1].where_m.x(), 99.5, 0.02);
}

// A fleet big enough for the parallel shares (3,000 UAVs): head-on pairs 1.2 m apart in y (across
// the UAV broadphase's row borders) and a street of UAVs flying into a wall. With a pool of 2 or
// 3 threads the contacts are the same as on one thread, and they are the expected ones.
TEST(Dynamics, AFleetMeetsTheSameContactsWhateverTheThreads) {
  const planner::Building wall{
      "wall", {{{300, -10}, {301, -10}, {301, 2000}, {300, 2000}}, {}}, 60};
  std::vector<std::vector<Contact>> runs;
  for (const int threads : {1, 2, 3}) {
    Rig rig;
    rig.dyn->add_buildings(std::span<const planner::Building>(&wall, 1));
    UavId id = 0;
    for (int i = 0; i < 1400; ++i) {  // pairs closing 30 m/s from 10.5 m: touch in step 4
      rig.add(id++, {0, 1.2 * i, 30}, {15, 0, 0});
      rig.add(id++, {10.5, 1.2 * i, 30}, {-15, 0, 0});
    }
    for (int i = 0; i < 200; ++i) rig.add(id++, {290.2, 5.0 * i, 20}, {15, 0, 0});  // the wall
    traffic::WorkerPool pool(threads);
    std::vector<Contact> all;
    for (int k = 0; k < 7; ++k) {
      rig.hover_all();
      rig.contacts.clear();
      rig.dyn->step(rig.world, rig.contacts, &pool);
      all.insert(all.end(), rig.contacts.begin(), rig.contacts.end());
    }
    runs.push_back(all);
  }
  std::size_t uav = 0, building = 0;
  for (const Contact& c : runs[0]) (c.kind == ContactKind::kUav ? uav : building) += 1;
  // Each pair touches in step 4 (gap 1.5 -> -1.5 m), each street UAV in step 7 (at x = 299.5,
  // after 9.3 m); UAVs of neighbouring pairs pass 1.2 m apart.
  EXPECT_EQ(uav, 1400u);
  EXPECT_EQ(building, 200u);
  for (std::size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].size(), runs[0].size());
    for (std::size_t i = 0; i < runs[0].size(); ++i) {
      EXPECT_EQ(runs[r][i].uav, runs[0][i].uav);
      EXPECT_EQ(runs[r][i].other, runs[0][i].other);
      EXPECT_EQ(runs[r][i].where_m, runs[0][i].where_m);
    }
  }
}

}  // namespace
}  // namespace skylane::sim
