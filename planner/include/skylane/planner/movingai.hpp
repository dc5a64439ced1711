#pragma once
// Readers for the MovingAI 3D voxel benchmark (Brewer and Sturtevant, "Benchmarks for
// Pathfinding in 3D Voxel Space", SoCS 2018).
//   .3dmap   line 1 "voxel X Y Z", then one "x y z" line per blocked voxel (0-based).
//   .3dscen  line 1 "version 1", line 2 the map's file name, then one problem per line:
//            "sx sy sz gx gy gz optimal_length ratio" (ratio = optimal / octile heuristic).
// Published optima use 26 neighbours, costs 1, sqrt2, sqrt3, no corner cutting: exactly the
// grid_search rules at res_m = 1.
#include <string>
#include <vector>

#include "skylane/planner/grid_search.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

struct MovingAiProblem {
  Cell start, goal;
  double optimal_length = 0;  // in voxel edges
  double ratio = 0;           // optimal / octile
};

struct MovingAiScenario {
  std::string map_name;  // line 2 of the file
  std::vector<MovingAiProblem> problems;
};

// The map as a VoxelGrid with res_m = 1 and origin (0, 0, 0). Errors name file:line and rule.
Result<VoxelGrid> read_movingai_map(const std::string& path);
Result<MovingAiScenario> read_movingai_scenario(const std::string& path);

}  // namespace skylane::planner
