#pragma once
// Exact, conservative line of sight on a VoxelGrid: a segment is free when every voxel whose
// closed box comes within tol_m of the segment is free (a segment grazing a blocked voxel's
// face, edge or corner counts as blocked). Walks the voxels in order (Amanatides-Woo) and looks
// at the neighbours whose faces the segment approaches, so the cost is O(voxels crossed).
#include <Eigen/Core>

#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

// Segment a -> b in the grid's ENU frame (m). Endpoints outside the grid: blocked.
// tol_m: how close to a blocked voxel still counts as touching it (default 1e-9 * res).
bool segment_free_in_grid(const VoxelGrid& grid, const Eigen::Vector3d& a_m,
                          const Eigen::Vector3d& b_m, double tol_m = -1);

}  // namespace skylane::planner
