#include "skylane/sim/footprint_mesh.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <utility>

#include "skylane/planner/polygon.hpp"

namespace skylane::sim {
namespace {

using planner::Polygon;
using planner::Ring;

double tri_area(const Triangulation& t, const std::array<std::uint32_t, 3>& tr) {
  const auto &a = t.vertices_m[tr[0]], &b = t.vertices_m[tr[1]], &c = t.vertices_m[tr[2]];
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

// Independent truth: the shoelace area of the outer ring minus the holes, and every triangle's
// centroid inside the polygon (planner::point_in_polygon).
void check_triangulation(const Polygon& p) {
  const Triangulation t = triangulate(p);
  std::size_t n = p.outer.size();
  double area = std::abs(planner::signed_area(p.outer));
  for (const auto& h : p.holes) {
    n += h.size() + 2;
    area -= std::abs(planner::signed_area(h));
  }
  EXPECT_EQ(t.triangles.size(), n - 2);
  double sum = 0;
  for (const auto& tr : t.triangles) {
    const double a = tri_area(t, tr);
    EXPECT_GT(a, 0) << "triangles are counter-clockwise";
    sum += a;
    const Eigen::Vector2d c =
        (t.vertices_m[tr[0]] + t.vertices_m[tr[1]] + t.vertices_m[tr[2]]) / 3.0;
    EXPECT_TRUE(planner::point_in_polygon(p, c)) << c.transpose();
  }
  EXPECT_NEAR(sum, area, 1e-9 * std::max(1.0, area));
}

TEST(FootprintMesh, ConvexSquare) {
  check_triangulation({{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, {}});
}

TEST(FootprintMesh, ConcaveLShapeClockwise) {
  check_triangulation({{{0, 0}, {0, 60}, {20, 60}, {20, 20}, {60, 20}, {60, 0}}, {}});
}

TEST(FootprintMesh, CourtyardAndTwoHoles) {
  Polygon p{{{0, 0}, {100, 0}, {100, 50}, {0, 50}}, {}};
  p.holes.push_back({{10, 10}, {30, 10}, {30, 40}, {10, 40}});  // counter-clockwise given
  p.holes.push_back({{60, 10}, {60, 40}, {90, 25}});            // clockwise given
  check_triangulation(p);
}

TEST(FootprintMesh, StarShapedRingsOfManyVertices) {
  for (int n : {5, 17, 64}) {
    Ring r;
    for (int i = 0; i < n; ++i) {
      const double a = 2 * M_PI * i / n;
      const double rad = (i % 2 == 0) ? 40.0 : 15.0 + (i % 3);
      r.emplace_back(rad * std::cos(a), rad * std::sin(a));
    }
    SCOPED_TRACE(n);
    check_triangulation({r, {}});
  }
}

TEST(FootprintMesh, PrismIsClosedAndHasTheRightVolume) {
  Polygon p{{{0, 0}, {60, 0}, {60, 20}, {20, 20}, {20, 60}, {0, 60}}, {}};
  p.holes.push_back({{5, 5}, {15, 5}, {15, 15}, {5, 15}});
  const double h = 30;
  const PrismMesh m = extrude(p, 0, h);
  // Closed 2-manifold: every undirected edge shared by exactly two triangles, once each way.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles)
    for (int e = 0; e < 3; ++e) ++directed[{t[e], t[(e + 1) % 3]}];
  for (const auto& [edge, count] : directed) {
    EXPECT_EQ(count, 1);
    EXPECT_EQ(directed.count({edge.second, edge.first}), 1u) << edge.first << "-" << edge.second;
  }
  // Divergence theorem with outward normals: volume = area * height.
  double vol = 0;
  for (const auto& t : m.triangles)
    vol += m.vertices_m[t[0]].dot(m.vertices_m[t[1]].cross(m.vertices_m[t[2]])) / 6.0;
  const double area = 60 * 20 + 20 * 40 - 100;
  EXPECT_NEAR(vol, area * h, 1e-6);
}

}  // namespace
}  // namespace skylane::sim
