#pragma once
// Line of sight on a dense planning grid, for pruning grid paths into any-angle paths.
#include <Eigen/Core>

#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

// True when every cell whose CLOSED box meets the segment [a_m, b_m] (ENU metres) is inside the
// grid and free. Touching counts: a segment through a cell corner or along a cell face needs all
// the cells that share it, so a diagonal step between two cell centres needs its side cells (the
// grid's no-corner-cutting rule). Exact up to a tolerance of 1e-9 cell, always on the blocked
// side. Cells are walked in order along the segment, slab by slab (x, then y, then z, a
// closed-cell form of Amanatides & Woo's traversal), and the walk stops at the first blocked one.
// With the Airspace grid rule (every point of a free cell is clear), a true answer means the
// whole segment keeps every clearance. O(number of cells touched).
bool segment_free(const VoxelGrid& grid, const Eigen::Vector3d& a_m, const Eigen::Vector3d& b_m);

}  // namespace skylane::planner
