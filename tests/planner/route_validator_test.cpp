// RouteValidator: a leg through a building, a zone or out of the area is caught (by the exact
// check and, alone, by FCL against the OctoMap); a clear route passes both.
#include "skylane/planner/route_validator.hpp"

#include <gtest/gtest.h>

namespace skylane::planner {
namespace {

Ring rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

Airspace city() {
  AirspaceSpec s;
  s.area = {-500, -500, 500, 500, 150};
  s.echelons = {{60, 72}};
  s.buildings.push_back({"tower", {rect(-20, -20, 20, 20), {}}, 100});
  s.buildings.push_back({"low", {rect(100, -20, 140, 20), {}}, 30});
  NoFlyZone z;
  z.id = "stadium";
  z.shape = NoFlyZone::Shape::kCircle;
  z.center_m = {0, 300};
  z.radius_m = 50;
  z.floor_m = 0;
  z.ceiling_m = 150;
  z.active = TimeWindow{0, 1000};
  s.zones.push_back(z);
  auto r = Airspace::build(s);
  EXPECT_TRUE(r.ok());
  return std::move(*r);
}

using Path = std::vector<Eigen::Vector3d>;

TEST(RouteValidator, AcceptsAClearRoute) {
  const Airspace air = city();
  const RouteValidator v(air);
  // Climb, cruise at 65 m over the low building and between the tower and the zone, descend.
  const Path p{{-300, 150, 0}, {-300, 150, 65}, {300, 150, 65}, {300, 150, 0}};
  EXPECT_FALSE(v.check(p, 10).has_value());
  const Path over_low{{60, 0, 0}, {60, 0, 31}, {180, 0, 31}, {180, 0, 0}};  // 1 m over the roof
  EXPECT_FALSE(v.check(over_low, 10).has_value());
}

TEST(RouteValidator, CatchesALegThroughABuilding) {
  const Airspace air = city();
  const RouteValidator v(air);
  const Path p{{-300, 0, 0}, {-300, 0, 65}, {300, 0, 65}, {300, 0, 0}};
  const auto hit = v.check(p, 10);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->kind, RouteViolation::Kind::kBuilding);
  EXPECT_EQ(hit->leg, 1);
  EXPECT_EQ(hit->index, 0);
  EXPECT_FALSE(air.is_free(hit->point_m, 10));
  EXPECT_NE(hit->what.find("tower"), std::string::npos);
  // Skimming the roof of the low building by 0.3 m: inside its 0.5 m cap.
  const Path skim{{60, 0, 0}, {60, 0, 30.3}, {180, 0, 30.3}, {180, 0, 0}};
  ASSERT_TRUE(v.check(skim, 10).has_value());
  EXPECT_EQ(v.check(skim, 10)->index, 1);
  // A sloped leg through the roof's cap only.
  const Path slope{{60, 0, 30.6}, {120, 0, 30.2}, {180, 0, 30.6}};
  ASSERT_TRUE(v.check(slope, 10).has_value());
}

TEST(RouteValidator, FclAloneCatchesTheBuildingAndPassesTheClearRoute) {
  const Airspace air = city();
  RouteCheckOptions only_fcl;
  only_fcl.exact = false;
  const RouteValidator v(air, only_fcl);
  const Path through{{-300, 0, 0}, {-300, 0, 65}, {300, 0, 65}, {300, 0, 0}};
  const auto hit = v.check(through, 10);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->kind, RouteViolation::Kind::kOctree);
  EXPECT_EQ(hit->leg, 1);
  EXPECT_LE(std::abs(hit->point_m.x()), 22.0);
  const Path clear{{-300, 150, 0}, {-300, 150, 65}, {300, 150, 65}, {300, 150, 0}};
  EXPECT_FALSE(v.check(clear, 10).has_value());
}

TEST(RouteValidator, ZonesFollowTheirWindowAndTheAreaIsAWall) {
  const Airspace air = city();
  const RouteValidator v(air);
  const Path p{{-300, 300, 0}, {-300, 300, 65}, {300, 300, 65}, {300, 300, 0}};
  const auto hit = v.check(p, 10);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->kind, RouteViolation::Kind::kZone);
  EXPECT_EQ(hit->leg, 1);
  EXPECT_NEAR(hit->point_m.norm() > 0 ? std::hypot(hit->point_m.x(), hit->point_m.y() - 300) : 0,
              70, 0.5);
  EXPECT_FALSE(v.check(p, 1000).has_value());  // the window has closed
  // Passing 70.5 m from the centre (20.5 m from the circle) is clear; 69.5 m is not.
  EXPECT_FALSE(v.check(Path{{-300, 229.5, 65}, {300, 229.5, 65}}, 10).has_value());
  EXPECT_TRUE(v.check(Path{{-300, 230.5, 65}, {300, 230.5, 65}}, 10).has_value());
  const auto out = v.check(Path{{400, 0, 65}, {600, 0, 65}}, 10);
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(out->kind, RouteViolation::Kind::kOutside);
}

}  // namespace
}  // namespace skylane::planner
