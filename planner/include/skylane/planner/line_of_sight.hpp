#pragma once
// Line of sight on a dense planning grid, for pruning grid paths into any-angle paths.
#include <Eigen/Core>

#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

// True when every cell whose CLOSED box comes within tol_m of the segment [a_m, b_m] (ENU
// metres) is inside the grid and free. Touching counts: a segment through a cell corner or along
// a cell face needs all the cells that share it, so a diagonal step between two cell centres
// needs its side cells (the grid's no-corner-cutting rule); endpoints outside or on the grid's
// boundary are blocked. tol_m < 0 (default): 1e-9 * res, always on the blocked side.
// The planner's one line of sight (route planner, searches, lining, simulator): Amanatides-Woo
// traversal with a fast test per voxel (is the segment near a face other than its entry and
// exit faces?) and, only then, the exact parameter intervals of nearness to each face; the walk
// stops at the first blocked cell. O(number of cells crossed).
// With the Airspace grid rule (every point of a free cell is clear), a true answer means the
// whole segment keeps every clearance.
bool segment_free(const VoxelGrid& grid, const Eigen::Vector3d& a_m, const Eigen::Vector3d& b_m,
                  double tol_m = -1);

}  // namespace skylane::planner
