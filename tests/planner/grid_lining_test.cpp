// lining / lining-smoothed held to truth: hand-computed any-angle lengths, and the paper's
// requirement against an exact oracle (plane_oracle.hpp): on random zone layouts every route
// keeps >= 20 m from every zone and is at most 15 m longer than the shortest such route.
#include "skylane/planner/grid_lining.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "plane_oracle.hpp"
#include "skylane/planner/grid_search.hpp"
#include "skylane/planner/line_of_sight.hpp"
#include "skylane/planner/polygon.hpp"

namespace skylane::planner {
namespace {

constexpr double kClearance_m = 20.0;

TEST(GridLining, TurnRadiusOfACoordinatedTurn) {
  // v = 15 m/s, bank 30 deg: 225 / (9.80665 * 0.57735) = 39.74 m.
  EXPECT_NEAR(turn_radius_m(15, M_PI / 6), 225.0 / (9.80665 * std::tan(M_PI / 6)), 1e-12);
  EXPECT_NEAR(segment_pitch_rad({0, 0, 0}, {3, 4, 5}), M_PI / 4, 1e-12);
}

TEST(GridLining, StraightInFreeSpaceAndAroundABlock) {
  // Free 60 x 40 grid: any staircase collapses to the straight segment.
  VoxelGrid g(60, 40, 1, 1.0);
  SearchProblem sp;
  sp.grid = &g;
  sp.connectivity = Connectivity::k8;
  sp.start = {2, 3, 0};
  sp.goal = {55, 31, 0};
  auto lining = make_planner("lining");
  auto r = lining->solve(sp);
  ASSERT_EQ(r.status, SearchStatus::kFound);
  ASSERT_EQ(r.waypoints_m.size(), 2u);
  EXPECT_NEAR(r.length_m, std::hypot(53.0, 28.0), 1e-9);
  // A block x in [20, 40), y in [0, 30): the shortest path from (10.5, 10.5) to (50.5, 10.5)
  // wraps the block's top corners (20, 30) and (40, 30) (taut string, hand computed).
  for (int y = 0; y < 30; ++y)
    for (int x = 20; x < 40; ++x) g.set_blocked(x, y, 0);
  sp.start = {10, 10, 0};
  sp.goal = {50, 10, 0};
  r = lining->solve(sp);
  ASSERT_EQ(r.status, SearchStatus::kFound);
  const double exact = std::hypot(9.5, 19.5) + 20.0 + std::hypot(10.5, 19.5);
  EXPECT_GE(r.length_m, exact - 1e-6);
  EXPECT_LE(r.length_m, exact + 0.05);
  EXPECT_LE(r.length_m, r.grid_length_m + 1e-9);
  for (std::size_t i = 1; i < r.waypoints_m.size(); ++i)
    EXPECT_TRUE(segment_free(g, r.waypoints_m[i - 1], r.waypoints_m[i]));
}

TEST(GridLining, RoundedCornersUseTheTurnRadiusWhereThereIsRoom) {
  // An L-shaped corridor corner in open space: the arc has the full radius, is tangent to both
  // legs, and shortens the path by 2R tan(phi/2) - R phi (phi = 90 deg).
  VoxelGrid g(200, 200, 1, 1.0);
  const std::vector<Eigen::Vector3d> pts{
      {10.5, 10.5, 0.5}, {100.5, 10.5, 0.5}, {100.5, 150.5, 0.5}};
  SmoothingSpec spec;
  spec.turn_radius_m = 30;
  spec.sample_step_m = 1;
  double rmin = 0;
  const auto out = round_corners(g, pts, spec, M_PI / 2, &rmin);
  EXPECT_DOUBLE_EQ(rmin, 30);
  const double expected = polyline_length_m(pts) - (2 * 30 - 30 * M_PI / 2);
  // Chords of a 1 m step under-run the arc by ~ R phi step^2 / (24 R^2).
  EXPECT_NEAR(polyline_length_m(out), expected, 0.01);
  for (const auto& p : out) {
    // Every arc sample lies on the circle of centre (70.5, 40.5), radius 30, or on a leg.
    const double d = std::hypot(p.x() - 70.5, p.y() - 40.5);
    const bool on_leg = std::abs(p.y() - 10.5) < 1e-9 || std::abs(p.x() - 100.5) < 1e-9;
    EXPECT_TRUE(on_leg || std::abs(d - 30) < 1e-9) << p.transpose();
  }
  // A blocked voxel inside the arc: the arc shrinks until its chords clear it.
  g.set_blocked(91, 19, 0);  // straddles the arc near (91.7, 19.3)
  const auto tight = round_corners(g, pts, spec, M_PI / 2, &rmin);
  EXPECT_LT(rmin, 30);
  for (std::size_t i = 1; i < tight.size(); ++i)
    EXPECT_TRUE(segment_free(g, tight[i - 1], tight[i]));
}

struct Excess {
  std::vector<double> lining, smoothed, astar;
};

void summarise(const char* name, std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return;
  auto q = [&](double f) { return v[static_cast<std::size_t>(f * (v.size() - 1))]; };
  std::printf("[oracle] %-16s n=%zu excess m: min %.2f median %.2f p95 %.2f max %.2f\n", name,
              v.size(), v.front(), q(0.5), q(0.95), v.back());
}

// Minimum distance (m) from the route to any zone: exact per segment, and at the vertices
// through planner::distance_to_polygon as an independent cross-check.
double route_clearance(const std::vector<Eigen::Vector3d>& pts, const test::oracle::Layout& l) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& z : l.zones) {
    Polygon poly{z, {}};
    for (std::size_t i = 0; i < pts.size(); ++i) {
      d = std::min(d, distance_to_polygon(poly, pts[i].head<2>()));
      if (i > 0)
        d = std::min(
            d, test::oracle::segment_polygon_distance(pts[i - 1].head<2>(), pts[i].head<2>(), z));
    }
  }
  return d;
}

TEST(GridLining, WithinFifteenMetresOfTheExactOracleAndTwentyMetresClear) {
  // The unit test runs 24 layouts with trips of 1-1.5 km (time); bench_lining_oracle runs the full
  // 1-5 km set.
  constexpr int kLayouts = 24;
  std::mt19937_64 rng(20260101);
  auto lining = make_planner("lining");
  auto smoothed = make_planner("lining-smoothed");
  auto astar = make_planner("astar");
  Excess ex;
  int layouts = 0, skipped = 0;
  RoundingStats total;
  while (layouts < kLayouts) {
    test::oracle::Layout l = test::oracle::random_layout(rng, 1000, 1500, kClearance_m);
    for (const auto& z : l.zones) ASSERT_FALSE(ring_problem(z).has_value()) << *ring_problem(z);
    const test::oracle::Raster ras = test::oracle::rasterise(l, kClearance_m, 2.0);
    l.goal = ras.goal;
    const double truth = test::oracle::shortest_path(l, kClearance_m);
    SearchProblem sp;
    sp.grid = &ras.grid;
    sp.connectivity = Connectivity::k8;
    sp.start = {ras.sx, ras.sy, 0};
    sp.goal = {ras.gx, ras.gy, 0};
    sp.smoothing.turn_radius_m = turn_radius_m(15, 25 * M_PI / 180);  // 49 m
    // The planner CLI's settings: coarse-layer search, arcs through corners (5 m budget). The
    // conformance suite covers the library defaults (fine search, fillets only).
    sp.smoothing.max_detour_m = kRoundedDetour_m;
    sp.coarse_lining = true;
    const auto ra = astar->solve(sp);
    if (!std::isfinite(truth)) {
      // Closed off by zones: the grid (more conservative) must agree.
      EXPECT_EQ(ra.status, SearchStatus::kUnreachable);
      ++skipped;
      continue;
    }
    ++layouts;
    ASSERT_EQ(ra.status, SearchStatus::kFound) << "layout " << layouts;
    ex.astar.push_back(ra.length_m - truth);
    for (auto* p : {lining.get(), smoothed.get()}) {
      const auto r = p->solve(sp);
      ASSERT_EQ(r.status, SearchStatus::kFound) << p->name() << " layout " << layouts;
      const double excess = r.length_m - truth;
      EXPECT_LE(excess, 15.0) << p->name() << " layout " << layouts << " zones " << l.zones.size();
      EXPECT_GE(excess, -0.3) << p->name() << " layout " << layouts;  // the oracle's error bound
      EXPECT_GE(route_clearance(r.waypoints_m, l), kClearance_m)
          << p->name() << " layout " << layouts;
      (p == lining.get() ? ex.lining : ex.smoothed).push_back(excess);
      if (p == lining.get()) {
        // lining-smoothed is round_corners of lining's path: count its rounded corners.
        RoundingStats st;
        const auto rounded =
            round_corners(ras.grid, r.waypoints_m, sp.smoothing, sp.max_pitch_rad, nullptr, &st);
        EXPECT_LE(polyline_length_m(rounded), r.length_m + sp.smoothing.max_detour_m + 1e-9);
        total.corners += st.corners;
        total.rounded += st.rounded;
      }
    }
  }
  summarise("lining", ex.lining);
  summarise("lining-smoothed", ex.smoothed);
  summarise("astar (grid)", ex.astar);
  std::printf("[oracle] %d layouts, %d closed-off layouts skipped, %zu of %zu corners rounded\n",
              layouts, skipped, total.rounded, total.corners);
  // Taut corners touch the inflated zones, so fillets fail there; the arcs through the corners
  // must round most of them (measured 115 of 187; the rest are the close vertex pairs of corner
  // tightening, whose legs leave no room for a 0.25 m arc).
  EXPECT_GE(total.rounded * 5, total.corners * 3) << total.rounded << " of " << total.corners;
}

}  // namespace
}  // namespace skylane::planner
