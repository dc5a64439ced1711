#include "skylane/planner/polygon.hpp"

#include <gtest/gtest.h>

using skylane::planner::Polygon;
using skylane::planner::Ring;

TEST(Polygon, SquareAreaAndContainment) {
  Ring sq{{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  EXPECT_DOUBLE_EQ(skylane::planner::signed_area(sq), 100.0);
  EXPECT_TRUE(skylane::planner::point_in_ring(sq, {5, 5}));
  EXPECT_TRUE(skylane::planner::point_in_ring(sq, {10, 5}));  // on the edge
  EXPECT_FALSE(skylane::planner::point_in_ring(sq, {10.001, 5}));
  EXPECT_NEAR(skylane::planner::distance_to_ring(sq, {13, 14}), 5.0, 1e-12);  // 3-4-5
}

TEST(Polygon, HoleExcludesItsInterior) {
  Polygon p{{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, {{{4, 4}, {6, 4}, {6, 6}, {4, 6}}}};
  EXPECT_FALSE(skylane::planner::point_in_polygon(p, {5, 5}));
  EXPECT_TRUE(skylane::planner::point_in_polygon(p, {2, 2}));
  EXPECT_DOUBLE_EQ(skylane::planner::distance_to_polygon(p, {5, 5}), 1.0);
}

TEST(Polygon, BowTieIsSelfIntersecting) {
  Ring bow{{0, 0}, {10, 10}, {10, 0}, {0, 10}};
  auto why = skylane::planner::ring_problem(bow);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("self-intersecting"), std::string::npos);
  EXPECT_FALSE(skylane::planner::ring_problem({{0, 0}, {10, 0}, {10, 10}, {0, 10}}).has_value());
  EXPECT_TRUE(skylane::planner::ring_problem({{0, 0}, {10, 0}}).has_value());
}
