// Conservative voxel line of sight against a brute-force truth: a segment is blocked iff it
// comes within tol of a blocked voxel's closed box (dense sampling of the segment decides,
// with the sampling step as the margin of the comparison).
#include "skylane/planner/grid_line_of_sight.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace skylane::planner {
namespace {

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

TEST(GridLineOfSight, HandCases) {
  VoxelGrid g(10, 10, 3, 2.0, Eigen::Vector3d(-10, -10, 0));
  g.set_blocked(5, 5, 1);  // spans [0, 2] x [0, 2] x [2, 4] in ENU
  const Eigen::Vector3d z(0, 0, 3);
  EXPECT_TRUE(segment_free_in_grid(g, Eigen::Vector3d(-9, -9, 3), Eigen::Vector3d(9, -9, 3)));
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(-9, 1, 3), Eigen::Vector3d(9, 1, 3)));
  // Grazing the blocked voxel's face y = 0 exactly: touching counts as blocked.
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(-9, 0, 3), Eigen::Vector3d(9, 0, 3)));
  // Passing 1 mm beside it: free.
  EXPECT_TRUE(
      segment_free_in_grid(g, Eigen::Vector3d(-9, -0.001, 3), Eigen::Vector3d(9, -0.001, 3)));
  // Through its corner edge (0, 0) diagonally: blocked.
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(-3, -3, 3),
                                    Eigen::Vector3d(-1e-12, -1e-12, 3) + Eigen::Vector3d(0, 0, 0)));
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(-3, 3, 3), Eigen::Vector3d(3, -3, 3)));
  // Endpoints outside the grid, or on its boundary: blocked.
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(-11, -9, 3), Eigen::Vector3d(9, -9, 3)));
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(-10, -9, 3), Eigen::Vector3d(9, -9, 3)));
  // A point segment.
  EXPECT_TRUE(segment_free_in_grid(g, Eigen::Vector3d(-5, -5, 1), Eigen::Vector3d(-5, -5, 1)));
  EXPECT_FALSE(segment_free_in_grid(g, Eigen::Vector3d(1, 1, 3), Eigen::Vector3d(1, 1, 3)));
}

TEST(GridLineOfSight, AgreesWithBruteForceOnRandomSegments) {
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
    const bool los = segment_free_in_grid(g, a, b);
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
