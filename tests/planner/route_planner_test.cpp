#include "skylane/planner/route_planner.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <atomic>
#include <cmath>

#include "skylane/planner/grid_search.hpp"
#include "skylane/planner/polygon.hpp"
#include "skylane/planner/route_validator.hpp"

namespace skylane::planner {
namespace {

Ring square(double cx, double cy, double half) {
  return {{cx - half, cy - half},
          {cx + half, cy - half},
          {cx + half, cy + half},
          {cx - half, cy + half}};
}

// A 1.2 km x 0.8 km area with a wall of tall buildings and a no-fly zone across the straight line
// from (-500, 0) to (500, 0), two echelons.
AirspaceSpec blocked_spec() {
  AirspaceSpec s;
  s.origin = {48.8566, 2.3522, 35.0};
  s.area = {-600, -400, 600, 400, 150};
  s.resolution_m = 4.0;
  s.uav_radius_m = 0.5;
  s.echelons = {{60, 72}, {84, 96}};
  NoFlyZone z;
  z.id = "z1";
  z.polygon.outer = square(0, 0, 60);  // 120 m square on the straight line
  z.floor_m = 0;
  z.ceiling_m = 200;
  s.zones.push_back(z);
  Building b;
  b.id = "tower";
  b.footprint.outer = square(-250, 0, 20);
  b.height_m = 130;  // above every echelon
  s.buildings.push_back(b);
  return s;
}

double min_zone_distance(const AirspaceSpec& s, const std::vector<Eigen::Vector3d>& w) {
  double best = 1e18;
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    for (int k = 0; k <= 200; ++k) {
      const Eigen::Vector3d p = w[i] + (w[i + 1] - w[i]) * (k / 200.0);
      best = std::min(best, distance_to_polygon(s.zones[0].polygon, p.head<2>()));
    }
  }
  return best;
}

TEST(RoutePlanner, StraightLegWhenClear) {
  auto spec = blocked_spec();
  auto air = Airspace::build(spec);
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlanner rp(*air);
  const Route r = rp.plan({{-500, 300}, {500, 300}, 0, "astar", 0, 10});
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.detail;
  EXPECT_TRUE(r.straight);
  EXPECT_EQ(r.expansions, 0u);
  ASSERT_EQ(r.waypoints_m.size(), 4u);  // ground, top of climb, top of descent, ground
  EXPECT_EQ(r.waypoints_m.front().z(), 0.0);
  EXPECT_GE(r.waypoints_m[1].z(), 60.0);
  EXPECT_LE(r.waypoints_m[1].z(), 72.0);
  // Independent truth for the cruise leg: the geodesic between the two cruise points' ground
  // positions (GeographicLib), plus the two vertical legs.
  const auto g1 = rp.frame().to_geodetic(r.waypoints_m[1]);
  const auto g2 = rp.frame().to_geodetic(r.waypoints_m[2]);
  double s12;
  GeographicLib::Geodesic::WGS84().Inverse(g1.lat_deg, g1.lon_deg, g2.lat_deg, g2.lon_deg, s12);
  const double vertical = r.waypoints_m[1].z() + r.waypoints_m[2].z();
  EXPECT_NEAR(r.length_m, std::hypot(s12, g2.alt_m - g1.alt_m) + vertical, 0.05);
  EXPECT_NEAR(r.length_enu_m, 1000.0 + vertical, 1e-6);
}

TEST(RoutePlanner, EveryPlannerGoesAroundTheZoneAndKeepsClearance) {
  auto spec = blocked_spec();
  auto air = Airspace::build(spec);
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlanner rp(*air);
  RouteValidator validator(*air);
  double astar_len = 0;
  for (const auto& name : planner_names()) {
    const Route r = rp.plan({{-500, 0}, {500, 0}, 1, name, 0, 10});
    ASSERT_EQ(r.status, PlanStatus::kOk) << name << ": " << r.detail;
    EXPECT_FALSE(r.straight) << name;
    EXPECT_GT(r.expansions, 0u) << name;
    EXPECT_FALSE(validator.check(r, 0).has_value()) << name;
    EXPECT_GE(min_zone_distance(spec, r.waypoints_m), 20.0 - 1e-6) << name;
    // Never shorter than going around the buffered square: the detour over its corner.
    const double around = 2 * std::hypot(500.0, 80.0);
    EXPECT_GE(r.length_enu_m - r.waypoints_m[1].z() - r.waypoints_m[r.waypoints_m.size() - 2].z(),
              around - 1.0)
        << name;
    for (std::size_t i = 1; i + 2 < r.waypoints_m.size(); ++i) {
      const auto& p = r.waypoints_m[i];
      EXPECT_GE(p.z(), 84.0 - 1e-9) << name;
      EXPECT_LE(p.z(), 96.0 + 1e-9) << name;
    }
    EXPECT_LE(r.max_pitch_deg, 30.0 + 1e-9) << name;
    EXPECT_GE(r.min_pitch_deg, -30.0 - 1e-9) << name;
    if (name == "astar") astar_len = r.length_m;
  }
  ASSERT_GT(astar_len, 0);
  // The any-angle planner is never longer than the grid-optimal path.
  EXPECT_LE(rp.plan({{-500, 0}, {500, 0}, 1, "lining", 0, 10}).length_m, astar_len + 1e-6);
}

TEST(RoutePlanner, HaversineAndOctileHeuristicsGiveTheSameOptimum) {
  auto air = Airspace::build(blocked_spec());
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlannerOptions hav, oct;
  oct.heuristic = HeuristicKind::kOctile;
  RoutePlanner a(*air, hav), b(*air, oct);
  const Route ra = a.plan({{-500, -10}, {500, 15}, 0, "astar", 0, 10});
  const Route rb = b.plan({{-500, -10}, {500, 15}, 0, "astar", 0, 10});
  ASSERT_EQ(ra.status, PlanStatus::kOk);
  ASSERT_EQ(rb.status, PlanStatus::kOk);
  // Both admissible, so both grid paths are optimal; equal-cost paths may differ in where they
  // join the exact origin and destination (at most one cell diagonal at each end).
  EXPECT_NEAR(ra.length_enu_m, rb.length_enu_m, 2 * 4.0 * std::sqrt(3.0));
  EXPECT_GE(ra.expansions, rb.expansions);  // the geodetic bound is a bit looser
}

TEST(RoutePlanner, ClearStatusesForBadRequests) {
  auto air = Airspace::build(blocked_spec());
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlanner rp(*air);
  EXPECT_EQ(rp.plan({{-500, 0}, {0, 0}, 0, "astar", 0, 10}).status, PlanStatus::kGoalBlocked);
  EXPECT_EQ(rp.plan({{-250, 0}, {500, 0}, 0, "astar", 0, 10}).status, PlanStatus::kStartBlocked);
  EXPECT_EQ(rp.plan({{-700, 0}, {500, 0}, 0, "astar", 0, 10}).status, PlanStatus::kOutsideMap);
  EXPECT_EQ(rp.plan({{-500, 0}, {500, 0}, 7, "astar", 0, 10}).status, PlanStatus::kBadEchelon);
  EXPECT_EQ(rp.plan({{-500, 0}, {500, 0}, 0, "nope", 0, 10}).status, PlanStatus::kUnknownPlanner);
}

// A UAV in the air above a roof lower than its echelon replans from its own height: the column
// from there up to the cruise is free, while the one from the ground runs through the building.
TEST(RoutePlanner, AirborneOriginAboveARoof) {
  auto spec = blocked_spec();
  Building low;
  low.id = "low";
  low.footprint.outer = square(-450, 200, 30);  // 60 m square, roof at 40 m (echelon 0: 60-72 m)
  low.height_m = 40;
  spec.buildings.push_back(low);
  auto air = Airspace::build(spec);
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlanner rp(*air);
  RouteRequest req{{-450, 200}, {500, 300}, 0, "astar", 0, 10};
  EXPECT_EQ(rp.plan(req).status, PlanStatus::kStartBlocked);  // from the ground: through the roof
  // From 66 m: the column 66 m -> cruise is 26 m above the roof.
  req.origin_alt_m = 66;
  const Route r = rp.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.detail;
  ASSERT_GE(r.waypoints_m.size(), 4u);
  EXPECT_EQ(r.waypoints_m.front(), Eigen::Vector3d(-450, 200, 66));
  // The cruise is the grid layer at 66 m: waypoint 1, the top of a zero-length climb.
  EXPECT_EQ(r.waypoints_m[1], Eigen::Vector3d(-450, 200, 66));
  EXPECT_EQ(r.waypoints_m.back(), Eigen::Vector3d(500, 300, 0));
  // The whole route keeps every clearance (the validator's check, exact).
  RouteValidator check(*air);
  EXPECT_FALSE(check.check(r.waypoints_m, 0).has_value());
  // From 50 m: a climb of 16 m.
  req.origin_alt_m = 50;
  const Route up = rp.plan(req);
  ASSERT_EQ(up.status, PlanStatus::kOk) << up.detail;
  EXPECT_EQ(up.waypoints_m[0], Eigen::Vector3d(-450, 200, 50));
  EXPECT_EQ(up.waypoints_m[1], Eigen::Vector3d(-450, 200, 66));
  EXPECT_NEAR(up.length_enu_m, r.length_enu_m + 16.0, 1e-9);
  // From 40.3 m the column starts within the UAV radius (0.5 m) of the roof.
  req.origin_alt_m = 40.3;
  EXPECT_EQ(rp.plan(req).status, PlanStatus::kStartBlocked);
}

TEST(RoutePlanner, EnclosedDestinationIsUnreachable) {
  auto spec = blocked_spec();
  // A ring of zone around (400, 200): the destination inside is free but cut off.
  NoFlyZone ring;
  ring.id = "ring";
  ring.polygon.outer = square(400, 200, 150);
  ring.polygon.holes = {square(400, 200, 100)};
  ring.floor_m = 0;
  ring.ceiling_m = 200;
  spec.zones.push_back(ring);
  auto air = Airspace::build(spec);
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlanner rp(*air);
  const Route r = rp.plan({{-500, 300}, {400, 200}, 0, "astar", 0, 10});
  EXPECT_EQ(r.status, PlanStatus::kUnreachable) << to_string(r.status) << " " << r.detail;
}

TEST(RoutePlanner, CourtyardBetweenTallBuildingsFailsWithoutSearching) {
  auto spec = blocked_spec();
  // A courtyard: a 130 m tall block around (400, 200) with a 120 m square hole; the destination
  // in the hole is free at every height below the roofs but cut off inside every echelon.
  Building block;
  block.id = "block";
  block.footprint.outer = square(400, 200, 120);
  block.footprint.holes = {square(400, 200, 60)};
  block.height_m = 130;
  spec.buildings.push_back(block);
  auto air = Airspace::build(spec);
  ASSERT_TRUE(air.ok()) << air.error();
  RoutePlanner rp(*air);
  for (const auto& name : planner_names()) {
    for (int echelon : {0, 1}) {
      const Route r = rp.plan({{-500, 300}, {400, 200}, echelon, name, 0, 10});
      EXPECT_EQ(r.status, PlanStatus::kUnreachable) << name << " " << to_string(r.status);
      EXPECT_EQ(r.expansions, 0u) << name << ": rejected by the components, no search";
      EXPECT_STREQ(to_string(r.status), "unreachable");
    }
    // Inside the courtyard to inside: connected, and planned.
    const Route in = rp.plan({{370, 170}, {430, 230}, 0, name, 0, 10});
    EXPECT_EQ(in.status, PlanStatus::kOk) << name << " " << in.detail;
  }
}

TEST(RoutePlanner, RaisedStopFlagInterruptsTheSearch) {
  auto air = Airspace::build(blocked_spec());
  ASSERT_TRUE(air.ok()) << air.error();
  std::atomic<bool> stop{false};
  RoutePlannerOptions opt;
  opt.stop = &stop;
  RoutePlanner rp(*air, opt);
  for (const auto& name : planner_names()) {
    stop = false;
    const Route ok = rp.plan({{-500, 0}, {500, 0}, 0, name, 0, 10});
    EXPECT_EQ(ok.status, PlanStatus::kOk) << name << " " << ok.detail;
    stop = true;
    const Route r = rp.plan({{-500, 0}, {500, 0}, 0, name, 0, 10});
    EXPECT_EQ(r.status, PlanStatus::kInterrupted) << name << " " << to_string(r.status);
    EXPECT_STREQ(to_string(r.status), "interrupted");
    EXPECT_LT(r.expansions, kStopCheckExpansions) << name;
  }
}

}  // namespace
}  // namespace skylane::planner
