// segment_free against independent oracles: a separating-axis test of the segment against every
// blocked cell's closed box (and the grid's box for leaving it), and dense sampling of the
// segment's distance to every blocked voxel (tolerance cases).
#include "skylane/planner/line_of_sight.hpp"

#include <gtest/gtest.h>

#include <cmath>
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

// From the former grid_line_of_sight_test.cpp: tolerance and hand cases, brute-force sampling.

// Distance from p to the closed box of voxel (x, y, z), in voxels.
double box_distance(const Eigen::Vector3d& p, int x, int y, int z) {
  const Eigen::Vector3d lo(x, y, z), hi(x + 1, y + 1, z + 1);
  return (p.cwiseMax(lo).cwiseMin(hi) - p).norm();
}

// Min distance (voxels) from the sampled segment to any blocked voxel or to the outside.
double sampled_clearance(const VoxelGrid& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  double best = 1e9;
  const int n = 1500;
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / n);
    for (int k = 0; k < 3; ++k)
      best = std::min({best, p[k], (k == 0 ? g.nx : k == 1 ? g.ny : g.nz) - p[k]});
    for (int z = 0; z < g.nz; ++z)
      for (int y = 0; y < g.ny; ++y)
        for (int x = 0; x < g.nx; ++x)
          if (g.is_blocked(x, y, z)) best = std::min(best, box_distance(p, x, y, z));
  }
  return best;
}

TEST(LineOfSight, HandCases) {
  VoxelGrid g(10, 10, 3, 2.0, Eigen::Vector3d(-10, -10, 0));
  g.set_blocked(5, 5, 1);  // spans [0, 2] x [0, 2] x [2, 4] in ENU
  const Eigen::Vector3d z(0, 0, 3);
  EXPECT_TRUE(segment_free(g, Eigen::Vector3d(-9, -9, 3), Eigen::Vector3d(9, -9, 3)));
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(-9, 1, 3), Eigen::Vector3d(9, 1, 3)));
  // Grazing the blocked voxel's face y = 0 exactly: touching counts as blocked.
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(-9, 0, 3), Eigen::Vector3d(9, 0, 3)));
  // Passing 1 mm beside it: free.
  EXPECT_TRUE(segment_free(g, Eigen::Vector3d(-9, -0.001, 3), Eigen::Vector3d(9, -0.001, 3)));
  // Through its corner edge (0, 0) diagonally: blocked.
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(-3, -3, 3),
                            Eigen::Vector3d(-1e-12, -1e-12, 3) + Eigen::Vector3d(0, 0, 0)));
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(-3, 3, 3), Eigen::Vector3d(3, -3, 3)));
  // Endpoints outside the grid, or on its boundary: blocked.
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(-11, -9, 3), Eigen::Vector3d(9, -9, 3)));
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(-10, -9, 3), Eigen::Vector3d(9, -9, 3)));
  // A point segment.
  EXPECT_TRUE(segment_free(g, Eigen::Vector3d(-5, -5, 1), Eigen::Vector3d(-5, -5, 1)));
  EXPECT_FALSE(segment_free(g, Eigen::Vector3d(1, 1, 3), Eigen::Vector3d(1, 1, 3)));
}

TEST(LineOfSight, AgreesWithBruteForceOnRandomSegments) {
  std::mt19937_64 rng(77);
  auto u = [&](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1p-53;
  };
  VoxelGrid g(8, 7, 5, 1.0);
  for (auto& b : g.blocked) b = rng() % 100 < 12;
  int free = 0, blocked = 0;
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d a(u(0, 8), u(0, 7), u(0, 5)), b(u(0, 8), u(0, 7), u(0, 5));
    if (i % 3 == 0) {  // axis-aligned and grid-plane segments: the hard cases
      a.x() = std::round(a.x());
      b.x() = a.x();
      a.z() = std::round(a.z() * 2) / 2;
      b.z() = a.z();
    }
    const bool los = segment_free(g, a, b);
    const double clear = sampled_clearance(g, a, b);
    const double step = (b - a).norm() / 1500;
    if (clear > step + 1e-9) {
      EXPECT_TRUE(los) << a.transpose() << " -> " << b.transpose() << " clear " << clear;
    } else if (clear == 0) {
      EXPECT_FALSE(los) << a.transpose() << " -> " << b.transpose();
    }
    (los ? free : blocked)++;
  }
  EXPECT_GT(free, 20);
  EXPECT_GT(blocked, 20);
}

}  // namespace
}  // namespace skylane::planner
