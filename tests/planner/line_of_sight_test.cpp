// segment_free against an independent oracle: a separating-axis test of the segment against every
// blocked cell's closed box (and the grid's box for leaving it).
#include "skylane/planner/line_of_sight.hpp"

#include <gtest/gtest.h>

#include <random>

namespace skylane::planner {
namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
}

// Does the segment meet the closed box [lo, hi]? Separating axes: the box's three axes and the
// three cross products of the segment with them; touching is meeting.
bool meets(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& lo,
           const Eigen::Vector3d& hi) {
  const Eigen::Vector3d e = 0.5 * (hi - lo);
  const Eigen::Vector3d m = 0.5 * (a + b) - 0.5 * (lo + hi);
  const Eigen::Vector3d d = 0.5 * (b - a);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(m[i]) > e[i] + std::abs(d[i])) return false;
  }
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    if (std::abs(m[j] * d[k] - m[k] * d[j]) > e[j] * std::abs(d[k]) + e[k] * std::abs(d[j])) {
      return false;
    }
  }
  return true;
}

bool oracle(const VoxelGrid& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d glo = g.origin_m;
  const Eigen::Vector3d ghi = g.origin_m + g.res_m * Eigen::Vector3d(g.nx, g.ny, g.nz);
  for (const auto* p : {&a, &b}) {
    if ((p->array() < glo.array()).any() || (p->array() > ghi.array()).any()) return false;
  }
  for (int z = 0; z < g.nz; ++z) {
    for (int y = 0; y < g.ny; ++y) {
      for (int x = 0; x < g.nx; ++x) {
        if (!g.is_blocked(x, y, z)) continue;
        const Eigen::Vector3d lo = g.origin_m + g.res_m * Eigen::Vector3d(x, y, z);
        if (meets(a, b, lo, lo + Eigen::Vector3d::Constant(g.res_m))) return false;
      }
    }
  }
  return true;
}

TEST(LineOfSight, MatchesSeparatingAxesOnRandomGrids) {
  std::mt19937_64 rng(42);
  int agree_free = 0;
  for (int trial = 0; trial < 40; ++trial) {
    VoxelGrid g(12, 10, 4, 2.5, {-7, 3, 60});
    for (auto& c : g.blocked) c = uniform(rng, 0, 1) < 0.06 ? 1 : 0;
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d a =
          g.origin_m +
          Eigen::Vector3d(uniform(rng, 0, 30), uniform(rng, 0, 25), uniform(rng, 0, 10));
      const Eigen::Vector3d b =
          g.origin_m +
          Eigen::Vector3d(uniform(rng, 0, 30), uniform(rng, 0, 25), uniform(rng, 0, 10));
      const bool want = oracle(g, a, b);
      ASSERT_EQ(segment_free(g, a, b), want)
          << trial << " " << a.transpose() << " -> " << b.transpose();
      agree_free += want;
    }
    // Cell centre to cell centre, the planners' case (segments through corners and along faces).
    for (int k = 0; k < 200; ++k) {
      auto cell = [&] {
        return g.center(static_cast<int>(uniform(rng, 0, g.nx)),
                        static_cast<int>(uniform(rng, 0, g.ny)),
                        static_cast<int>(uniform(rng, 0, g.nz)));
      };
      const Eigen::Vector3d a = cell(), b = cell();
      ASSERT_EQ(segment_free(g, a, b), oracle(g, a, b))
          << trial << " " << a.transpose() << " -> " << b.transpose();
    }
  }
  EXPECT_GT(agree_free, 500);
}

TEST(LineOfSight, CornersAndFacesNeedEveryCellThatTouches) {
  VoxelGrid g(3, 3, 1, 1.0);
  // A diagonal step from (0, 0) to (1, 1) passes the corner shared with (1, 0) and (0, 1).
  EXPECT_TRUE(segment_free(g, g.center(0, 0, 0), g.center(1, 1, 0)));
  g.set_blocked(1, 0, 0);
  EXPECT_FALSE(segment_free(g, g.center(0, 0, 0), g.center(1, 1, 0)));
  // Along the face y = 1 between rows 0 and 1: both rows count.
  EXPECT_FALSE(segment_free(g, {0.5, 1.0, 0.5}, {2.5, 1.0, 0.5}));
  EXPECT_TRUE(segment_free(g, {0.5, 2.5, 0.5}, {2.5, 2.5, 0.5}));
  // Leaving the grid is blocked; a point is its own cell.
  EXPECT_FALSE(segment_free(g, g.center(2, 2, 0), {3.5, 2.5, 0.5}));
  EXPECT_TRUE(segment_free(g, g.center(2, 2, 0), g.center(2, 2, 0)));
  EXPECT_FALSE(segment_free(g, g.center(1, 0, 0), g.center(1, 0, 0)));
  // A long shallow line past a blocked cell's corner, missing it by 0.01 cell.
  VoxelGrid h(10, 3, 1, 1.0);
  h.set_blocked(9, 2, 0);
  EXPECT_TRUE(segment_free(h, {0.5, 0.5, 0.5}, {9.5, 1.99, 0.5}));
  EXPECT_FALSE(segment_free(h, {0.5, 0.5, 0.5}, {9.5, 2.4, 0.5}));
}

}  // namespace
}  // namespace skylane::planner
