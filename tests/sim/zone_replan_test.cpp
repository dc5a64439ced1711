// remaining_path_enters against hand geometry; replan_waypoints from free air and from inside a
// zone (the shortest way out first).
#include "skylane/sim/zone_replan.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "skylane/planner/route_planner.hpp"

namespace skylane::sim {
namespace {

TEST(ZoneReplan, RemainingPathIsTestedFromThePositionThroughTheWaypointsNotReached) {
  // A disc of radius 10 round (50, 0): the leg (0, 0) -> (100, 0) crosses it, (0, 20) -> (100,
  // 20) does not; waypoints already reached (before `next`) do not count.
  const PointTest disc = [](const Eigen::Vector3d& p) {
    return std::hypot(p.x() - 50, p.y()) <= 10;
  };
  const std::vector<Eigen::Vector3d> r = {{0, 0, 0}, {100, 0, 0}, {100, 20, 0}, {0, 20, 0}};
  EXPECT_TRUE(remaining_path_enters(r, 1, {0, 0, 0}, 1.0, disc));
  EXPECT_FALSE(remaining_path_enters(r, 2, {100, 0, 0}, 1.0, disc));
  // From a position beside the disc straight to waypoint 3: the chord (100, 10) -> (0, 20)
  // passes (50, 15), 15 m from the centre: clear.
  EXPECT_FALSE(remaining_path_enters(r, 3, {100, 10, 0}, 1.0, disc));
  EXPECT_TRUE(remaining_path_enters(r, 3, {50, 5, 0}, 1.0, disc));  // starts inside
}

TEST(ZoneReplan, FromInsideAZoneTheUavFirstLeavesByTheNearestFreePoint) {
  planner::AirspaceSpec spec;
  spec.area = {-400, -400, 400, 400, 100};
  spec.echelons = {{60, 72}};
  spec.zone_buffer_m = 10;
  planner::NoFlyZone z;
  z.id = "box";
  // 100 m east-west, 40 m north-south: from (0, 10) the nearest way out is north, 10 m to the
  // side plus the 10 m buffer.
  z.polygon.outer = {{-50, -20}, {50, -20}, {50, 20}, {-50, 20}};
  spec.zones.push_back(z);
  auto air = planner::Airspace::build(spec);
  ASSERT_TRUE(air.ok()) << air.error();
  planner::RoutePlanner rp(*air);
  const PlanFrom plan = [&](const Eigen::Vector2d& from) {
    planner::RouteRequest req;
    req.origin_m = from;
    req.destination_m = {300, 300};
    req.echelon = 0;
    return rp.plan(req);
  };
  const Eigen::Vector3d inside(0, 10, 66);
  EXPECT_TRUE(replan_waypoints(*air, inside, 0, plan, false).empty());
  const auto w = replan_waypoints(*air, inside, 0, plan, true);
  ASSERT_GE(w.size(), 3u);
  EXPECT_EQ(w[0], inside);
  // The escape point: due north, first ring (2 m steps) outside zone + buffer: y just over 30.
  EXPECT_NEAR(w[1].x(), 0, 1e-9);
  EXPECT_GT(w[1].y(), 30);
  EXPECT_LE(w[1].y(), 32 + 1e-9);
  EXPECT_TRUE(air->is_free(w[1], 0));
  EXPECT_NEAR(w.back().x(), 300, 1e-6);
  EXPECT_NEAR(w.back().y(), 300, 1e-6);
  // From free air: the position, then the planned route without its ground point.
  const auto f = replan_waypoints(*air, {-200, -200, 66}, 0, plan, true);
  ASSERT_GE(f.size(), 3u);
  EXPECT_NEAR(f[1].x(), -200, 1e-6);
  EXPECT_NEAR(f[1].y(), -200, 1e-6);
  EXPECT_GT(f[1].z(), 59);
}

}  // namespace
}  // namespace skylane::sim
