// ColumnHeuristic against independent truth: GeographicLib's exact geodesic between the columns'
// exact geodetic positions (LocalFrame, i.e. GeographicLib's LocalCartesian), the ENU distance,
// and the consistency inequality on neighbouring columns.
#include "skylane/planner/column_heuristic.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <random>

#include "skylane/planner/geodesy.hpp"

namespace {

using skylane::planner::ColumnHeuristic;
using skylane::planner::GeoOrigin;
using skylane::planner::LocalFrame;
using skylane::planner::VoxelGrid;

struct Site {
  GeoOrigin origin;
  int n;  // columns per side
  double res_m;
};

class ColumnHeuristicSites : public ::testing::TestWithParam<Site> {};

TEST_P(ColumnHeuristicSites, AdmissibleConsistentAndTight) {
  const Site s = GetParam();
  const LocalFrame frame(s.origin);
  // One layer is enough: the table is per column.
  VoxelGrid grid(s.n, s.n + 7, 1, s.res_m, {-0.5 * s.n * s.res_m, -0.4 * s.n * s.res_m, 0});
  const ColumnHeuristic h(frame, grid);
  ASSERT_TRUE(h.matches(grid));
  const auto& geod = GeographicLib::Geodesic::WGS84();
  std::mt19937_64 rng(42);
  auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<std::uint64_t>(n)); };
  auto centre = [&](int x, int y) {
    const Eigen::Vector3d c = grid.center(x, y, 0);
    return Eigen::Vector3d(c.x(), c.y(), 0.0);
  };
  for (int trial = 0; trial < 400; ++trial) {
    const int ax = pick(grid.nx), ay = pick(grid.ny), bx = pick(grid.nx), by = pick(grid.ny);
    const Eigen::Vector3d pa = centre(ax, ay), pb = centre(bx, by);
    const auto ga = frame.to_geodetic(pa), gb = frame.to_geodetic(pb);
    double s12 = 0;
    geod.Inverse(ga.lat_deg, ga.lon_deg, gb.lat_deg, gb.lon_deg, s12);
    const double enu = (pa - pb).head<2>().norm();
    const double v = h.ground_m(ax, ay, bx, by);
    EXPECT_LE(v, s12) << trial;
    EXPECT_LE(v, enu) << trial;
    // Tight: the reduced-sphere bound is >= b/a of the geodesic, less the table's slack.
    EXPECT_GE(v, (1 - 1 / 298.257223563) * s12 * ColumnHeuristic::kScale - 2e-3) << trial;
    // And within the documented slack of the exact bound at the exact positions.
    const double exact = skylane::planner::geo::geodesic_lower_bound_m(ga.lat_deg, ga.lon_deg,
                                                                       gb.lat_deg, gb.lon_deg);
    EXPECT_NEAR(v, exact, 2e-5 * exact + 1.1e-3) << trial;
  }
  // Consistency: h(a) <= |a - b| + h(b) for every neighbour b of a, towards random goals.
  for (int trial = 0; trial < 300; ++trial) {
    const int gx = pick(grid.nx), gy = pick(grid.ny);
    const int ax = 1 + pick(grid.nx - 2), ay = 1 + pick(grid.ny - 2);
    const double ha = h.ground_m(ax, ay, gx, gy);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const double step = s.res_m * std::hypot(dx, dy);
        EXPECT_LE(ha, step + h.ground_m(ax + dx, ay + dy, gx, gy)) << trial;
      }
  }
}

INSTANTIATE_TEST_SUITE_P(Sites, ColumnHeuristicSites,
                         ::testing::Values(Site{{48.8566, 2.3522, 35.0}, 1000, 2.0},
                                           Site{{64.1466, -21.9426, 0.0}, 600, 5.0},
                                           Site{{-0.5, 179.99, 0.0}, 333, 3.0}));

TEST(ColumnHeuristic, MatchesOnlyTheSameLattice) {
  const LocalFrame frame(GeoOrigin{10, 20, 0});
  VoxelGrid a(50, 40, 3, 2.0, {0, 0, 0});
  const ColumnHeuristic h(frame, a);
  EXPECT_TRUE(h.matches(VoxelGrid(50, 40, 9, 2.0, {0, 0, 30})));  // another echelon's grid
  EXPECT_FALSE(h.matches(VoxelGrid(51, 40, 3, 2.0, {0, 0, 0})));
  EXPECT_FALSE(h.matches(VoxelGrid(50, 40, 3, 2.0, {1, 0, 0})));
  EXPECT_FALSE(ColumnHeuristic().matches(a));
  EXPECT_EQ(h.ground_m(3, 4, 3, 4), 0.0);
}

}  // namespace
