// The safety monitor against hand-placed UAVs and hand-computed distances: volume and buffer
// counted apart, closed boundaries, one episode per UAV and kind with its minimum, time windows,
// and zones added or removed while running (a UAV already inside a new zone, index shifts).
#include "skylane/sim/safety_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "skylane/planner/airspace.hpp"

namespace skylane::sim {
namespace {

planner::NoFlyZone square(const std::string& id, double half_m, Eigen::Vector2d c = {0, 0}) {
  planner::NoFlyZone z;
  z.id = id;
  z.polygon.outer = {c + Eigen::Vector2d(-half_m, -half_m), c + Eigen::Vector2d(half_m, -half_m),
                     c + Eigen::Vector2d(half_m, half_m), c + Eigen::Vector2d(-half_m, half_m)};
  z.floor_m = 0;
  z.ceiling_m = 50;
  return z;
}

planner::NoFlyZone circle(const std::string& id, Eigen::Vector2d c, double r_m) {
  planner::NoFlyZone z;
  z.id = id;
  z.shape = planner::NoFlyZone::Shape::kCircle;
  z.center_m = c;
  z.radius_m = r_m;
  z.floor_m = 10;
  z.ceiling_m = 60;
  return z;
}

planner::Airspace airspace(std::vector<planner::NoFlyZone> zones) {
  planner::AirspaceSpec spec;
  spec.area = {-400, -400, 400, 400, 100};
  spec.echelons = {{70, 80}};
  spec.zone_buffer_m = 20;
  spec.zones = std::move(zones);
  auto a = planner::Airspace::build(spec);
  EXPECT_TRUE(a.ok()) << a.error();
  return std::move(*a);
}

// Feeds the monitor one tick of hand-placed UAVs (ids 0..n-1, every one in CRUISE).
struct Feed {
  Simulation sim{SimConfig{}, {}};
  std::vector<UavId> ids;
  std::vector<Eigen::Vector3d> pos;
  std::vector<Phase> phase;
  void tick(SafetyMonitor& m, double t_s, std::vector<Eigen::Vector3d> p) {
    pos = std::move(p);
    ids.resize(pos.size());
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<UavId>(i);
    phase.assign(pos.size(), Phase::kCruise);
    TickView v;
    v.t_s = t_s;
    v.dt_s = 0.1;
    v.ids = ids;
    v.pos_m = pos;
    v.phase = phase;
    m.on_tick(v, sim);
  }
};

const ReportEvent* find(const SafetyMonitor& m, UavId a, const std::string& type) {
  for (const auto& e : m.events())
    if (e.a == a && e.type == type) return &e;
  return nullptr;
}

TEST(SafetyMonitor, VolumeAndBufferCountedApartWithHandDistances) {
  const auto air = airspace({square("sq", 50)});
  SafetyMonitor m(air, 6);
  Feed f;
  const Eigen::Vector3d out{300, 300, 30};
  f.tick(m, 1.0,
         {{0, 0, 30},      // inside: zone
          {60, 0, 30},     // 10 m east of the east edge: buffer
          {53, 54, 30},    // 3 east, 4 north of the corner (50, 50): 5 m, buffer
          {80, 0, 30},     // 30 m: beyond the 20 m buffer
          {0, 0, 50.5},    // above the ceiling
          {50, 10, 50}});  // on the edge and on the ceiling: closed volume, zone
  f.tick(m, 1.1, {out, out, out, out, out, out});
  m.finish(2.0);
  EXPECT_EQ(m.zone_intrusions(), 2u);
  EXPECT_EQ(m.buffer_intrusions(), 2u);
  ASSERT_EQ(m.events().size(), 4u);
  for (UavId a : {0u, 5u}) {
    const ReportEvent* e = find(m, a, "zone-intrusion");
    ASSERT_NE(e, nullptr) << a;
    EXPECT_EQ(e->min_h_m, 0.0);
    EXPECT_EQ(e->start_s, 1.0);
    EXPECT_EQ(e->end_s, 1.1);
    EXPECT_EQ(e->b, 0u);
    EXPECT_EQ(e->phase_a, "cruise");
  }
  const ReportEvent* b1 = find(m, 1, "buffer-intrusion");
  ASSERT_NE(b1, nullptr);
  EXPECT_NEAR(b1->min_h_m, 10.0, 1e-9);
  EXPECT_EQ(b1->where_m, Eigen::Vector3d(60, 0, 30));
  const ReportEvent* b2 = find(m, 2, "buffer-intrusion");
  ASSERT_NE(b2, nullptr);
  EXPECT_NEAR(b2->min_h_m, 5.0, 1e-9);
}

TEST(SafetyMonitor, CircleBandAndOneEpisodeWithItsMinimum) {
  const auto air = airspace({circle("disc", {100, -100}, 30)});
  SafetyMonitor m(air);
  Feed f;
  // UAV 0 moves through the buffer: 15, 5, 12 m from the rim, then out. UAV 1 is below the
  // floor (10 m) right over the centre: nothing.
  const double rim = 30;
  auto at = [&](double d) { return Eigen::Vector3d(100 + rim + d, -100, 20); };
  f.tick(m, 0.1, {at(15), {100, -100, 9.9}});
  f.tick(m, 0.2, {at(5), {100, -100, 9.9}});
  f.tick(m, 0.3, {at(12), {100, -100, 9.9}});
  f.tick(m, 0.4, {at(25), {100, -100, 9.9}});
  m.finish(1.0);
  EXPECT_EQ(m.zone_intrusions(), 0u);
  ASSERT_EQ(m.buffer_intrusions(), 1u);
  ASSERT_EQ(m.events().size(), 1u);
  const ReportEvent& e = m.events()[0];
  EXPECT_EQ(e.a, 0u);
  EXPECT_NEAR(e.min_h_m, 5.0, 1e-9);
  EXPECT_EQ(e.start_s, 0.1);
  EXPECT_EQ(e.end_s, 0.4);
  // The change log: one onset, one end, the same episode.
  ASSERT_EQ(m.changes().size(), 2u);
  EXPECT_TRUE(m.changes()[0].onset);
  EXPECT_FALSE(m.changes()[1].onset);
  EXPECT_EQ(m.changes()[0].episode, m.changes()[1].episode);
  EXPECT_EQ(m.changes()[0].zone_id, "disc");
  EXPECT_EQ(m.changes()[0].kind, IntrusionKind::kBuffer);
  EXPECT_NEAR(m.changes()[1].min_distance_m, 5.0, 1e-9);
}

TEST(SafetyMonitor, ATimedZoneCountsOnlyInItsWindowAndTheRunEndClosesEpisodes) {
  auto z = square("timed", 50);
  z.active = planner::TimeWindow{10.0, 20.0};
  const auto air = airspace({z});
  SafetyMonitor m(air);
  Feed f;
  f.tick(m, 9.9, {{0, 0, 30}});
  EXPECT_EQ(m.zone_intrusions(), 0u);
  f.tick(m, 10.0, {{0, 0, 30}});
  EXPECT_EQ(m.zone_intrusions(), 1u);
  f.tick(m, 19.9, {{0, 0, 30}});
  f.tick(m, 20.0, {{0, 0, 30}});  // the window is [start, end): closed at 20
  f.tick(m, 20.1, {{0, 0, 30}});
  EXPECT_EQ(m.zone_intrusions(), 1u);
  ASSERT_EQ(m.events().size(), 1u);
  EXPECT_EQ(m.events()[0].end_s, 20.0);
  // Still inside something at the end: closed at the end time.
  const auto air2 = airspace({square("sq", 50)});
  SafetyMonitor m2(air2);
  f.tick(m2, 3.0, {{0, 0, 30}});
  m2.finish(7.5);
  ASSERT_EQ(m2.events().size(), 1u);
  EXPECT_EQ(m2.events()[0].end_s, 7.5);
}

TEST(SafetyMonitor, ZoneAddedOverAUavIsAnIntrusionFromTheAddTimeAndRemovalEndsIt) {
  auto air = airspace({});
  SafetyMonitor m(air);
  World w;
  w.add(0);
  w.pos_m[0] = {200, 200, 30};
  w.phase[0] = Phase::kCruise;
  w.add(1);
  w.pos_m[1] = {-200, 0, 30};
  w.phase[1] = Phase::kAvoiding;
  m.zones_changed(w, 1.0);  // nothing there yet
  EXPECT_TRUE(m.changes().empty());
  air.add_zone(square("a", 40, {200, 200}));
  air.add_zone(square("b", 40, {-200, 0}));
  m.zones_changed(w, 12.3);
  ASSERT_EQ(m.changes().size(), 2u);
  EXPECT_EQ(m.changes()[0].uav, 0u);
  EXPECT_EQ(m.changes()[0].zone_id, "a");
  EXPECT_EQ(m.changes()[0].start_s, 12.3);
  EXPECT_EQ(m.changes()[1].uav, 1u);
  EXPECT_EQ(m.changes()[1].zone_id, "b");
  EXPECT_EQ(m.changes()[1].zone, 1);
  EXPECT_EQ(m.changes()[1].phase, Phase::kAvoiding);
  // Zone "a" goes: UAV 0's episode ends at the removal time; "b" moves down to index 0 and UAV
  // 1's episode goes on.
  air.remove_zone(0);
  m.zones_changed(w, 15.0);
  ASSERT_EQ(m.changes().size(), 3u);
  EXPECT_FALSE(m.changes()[2].onset);
  EXPECT_EQ(m.changes()[2].uav, 0u);
  EXPECT_EQ(m.changes()[2].end_s, 15.0);
  Feed f;
  f.tick(m, 15.1, {{300, 300, 30}, {-200, 0, 30}});
  f.tick(m, 15.2, {{300, 300, 30}, {-300, -300, 30}});
  EXPECT_EQ(m.zone_intrusions(), 2u);
  ASSERT_EQ(m.changes().size(), 4u);
  EXPECT_EQ(m.changes()[3].uav, 1u);
  EXPECT_EQ(m.changes()[3].start_s, 12.3);
  EXPECT_EQ(m.changes()[3].end_s, 15.2);
  // A zone added without zones_changed is picked up at the next tick (its time).
  air.add_zone(circle("late", {0, 0}, 10));
  f.tick(m, 16.0, {{300, 300, 30}, {0, 0, 30}});
  EXPECT_EQ(m.zone_intrusions(), 3u);
  EXPECT_EQ(m.changes().back().zone_id, "late");
  EXPECT_EQ(m.changes().back().start_s, 16.0);
}

}  // namespace
}  // namespace skylane::sim
