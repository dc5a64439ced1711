#pragma once
// Connected components of the free cells of a planning grid under the planners' own moves
// (grid_search.hpp: 26 neighbours, 8 on a flat problem; no corner cutting; no move steeper than
// the pitch limit). Every planner's path (grid, any-angle and coarse lining alike) joins
// neighbouring cells by such moves, so two cells in different components have no path between
// them: the route planner rejects such a trip at once instead of exhausting the echelon grid
// (a courtyard enclosed by tall buildings on a 2,500 x 2,500 cell echelon cost minutes).
//
// The allowed-move relation is symmetric (a move and its reverse need the same bounding box and
// have the same pitch), so components are well defined. Labelling is one flood fill: O(cells x
// moves), about 0.1 s per million free cells on one core.
#include <cstdint>
#include <memory>
#include <vector>

#include "skylane/planner/grid_search.hpp"
#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

class Airspace;

class GridComponents {
 public:
  GridComponents() = default;
  // Labels the free cells of `grid` under the moves of (connectivity, max_pitch_rad) and keeps
  // the labels of the layers [z_lo, z_hi) (z_hi < 0: up to nz). When no move changes layer, only
  // the kept layers are labelled; otherwise the whole grid is (the kept labels are the 3D ones).
  GridComponents(const VoxelGrid& grid, Connectivity connectivity, double max_pitch_rad,
                 int z_lo = 0, int z_hi = -1);

  // 0 when the cell is blocked, outside the grid or in a layer not kept; else its component,
  // numbered from 1 in the order of the lowest cell index of each component.
  std::uint32_t label(const Cell& c) const;
  // Both cells free, kept, and in the same component.
  bool connected(const Cell& a, const Cell& b) const;
  std::uint32_t count() const { return count_; }  // components over the whole labelled volume

 private:
  int nx_ = 0, ny_ = 0, z_lo_ = 0, z_hi_ = 0;
  std::uint32_t count_ = 0;
  std::vector<std::uint32_t> labels_;  // (nx * ny * (z_hi - z_lo)), x fastest
};

// The components of one layer of an airspace's planning grid, computed once per grid snapshot
// (as long as `grid` lives) and shared by every RoutePlanner of that airspace, on every thread.
// Connectivity and pitch as the route planner searches; `layer` the cruise layer.
std::shared_ptr<const GridComponents> components_for(const Airspace& airspace,
                                                     const std::shared_ptr<const VoxelGrid>& grid,
                                                     Connectivity connectivity,
                                                     double max_pitch_rad, int layer);

}  // namespace skylane::planner
