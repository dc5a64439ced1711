#pragma once
// A dense, pre-inflated occupancy grid: what every search runs on (a lookup is one load).
// Cells are cubes of edge res_m; cell (x, y, z) spans origin + [x, x+1) * res_m, etc.
// Anything outside the box is blocked.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace skylane::planner {

struct VoxelGrid {
  int nx = 0, ny = 0, nz = 0;
  double res_m = 1.0;
  Eigen::Vector3d origin_m{0, 0, 0};  // ENU of the min corner of cell (0, 0, 0)
  std::vector<std::uint8_t> blocked;  // (nx * ny * nz), x fastest, then y, then z; 1 = blocked

  VoxelGrid() = default;
  VoxelGrid(int x, int y, int z, double res, Eigen::Vector3d origin = {0, 0, 0})
      : nx(x),
        ny(y),
        nz(z),
        res_m(res),
        origin_m(origin),
        blocked(static_cast<std::size_t>(x) * y * z, 0) {}

  bool in_bounds(int x, int y, int z) const {
    return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz;
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * ny + y) * nx + x;
  }
  bool is_blocked(int x, int y, int z) const {
    return !in_bounds(x, y, z) || blocked[index(x, y, z)] != 0;
  }
  void set_blocked(int x, int y, int z, bool b = true) { blocked[index(x, y, z)] = b ? 1 : 0; }
  Eigen::Vector3d center(int x, int y, int z) const {
    return origin_m + res_m * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
  }
  std::size_t size() const { return blocked.size(); }
};

}  // namespace skylane::planner
