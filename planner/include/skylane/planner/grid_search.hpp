#pragma once
// The search layer on a VoxelGrid, OMPL-shaped: a problem (grid, start and goal cells, moves,
// cost model, heuristic, limits), planners that solve it, a status for outcomes that are not
// errors, and a registry by name.
//
// Moves: 26-connected (8-connected when the band is one voxel thick); a move is allowed only if
// every voxel of its bounding box is free (no corner cutting); its cost is its metric length,
// res_m * {1, sqrt2, sqrt3}. Moves steeper than max_pitch_rad are not generated.
//
// Planners (see docs/planners.md for the proofs and the measured figures):
//   astar          optimal on the grid (consistent heuristic).
//   improved       Pohl's dynamic weighting, f = g + (1 + e * w(x)) * h, w = 1 - d/N (d <= N),
//                  else 0; with re-opening: cost <= (1 + e) * optimal (admissible h).
//   weighted       f = g + (1 + e) * h; with re-opening: cost <= (1 + e) * optimal.
//   xdp            Chen and Sturtevant's convex downward parabola priority (IJCAI 2019), w = 1 + e:
//                  f = (g + (2w-1) h + sqrt((g-h)^2 + 4wgh)) / 2w; never re-opens; cost <= w *
//                  optimal for a consistent h.
//   xdp-shortcut   xdp, then the octile shortcut post-pass (grid_shortcut.hpp): never longer, so
//   weighted-shortcut  the same bounds hold; weighted-shortcut is weighted + the same pass.
//   bidirectional  bidirectional A*; optimal (stops when either frontier's min f >= best meet).
//   lining         lazy Theta* (any-angle A* on the same moves, parents kept by line of sight,
//                  Euclidean costs; on a 2 x 2 coarsened layer for planar problems, the fine
//                  grid otherwise or when the coarse one has no path), then pruned and its
//                  corners tightened by line of sight on the fine grid: an any-angle path whose
//                  every segment is line-of-sight free.
//   lining-smoothed lining with its corners rounded into arcs of the turn radius (fillets, or
//                  arcs through the corner where a fillet would cut the inflated obstacles;
//                  tighter only where clearance forbids it), sampled into waypoints, every
//                  chord LoS-checked.
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "skylane/planner/grid_lining.hpp"
#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

struct Cell {
  int x = 0, y = 0, z = 0;
  friend bool operator==(const Cell&, const Cell&) = default;
};

enum class SearchStatus : std::uint8_t {
  kFound,
  kUnreachable,   // the open list ran empty: no path exists under the move rules
  kStartBlocked,  // start cell blocked or outside the grid
  kGoalBlocked,   // goal cell blocked or outside the grid
  kLimit,         // max_expansions reached before the goal
  kStopped,       // the problem's stop flag was raised (checked every kStopCheckExpansions)
};
const char* to_string(SearchStatus s);

// Searches look at SearchProblem::stop once every this many expansions (a few hundred
// microseconds of search), so a raised flag ends a solve() well within a millisecond or so.
inline constexpr std::uint64_t kStopCheckExpansions = 4096;

enum class Connectivity : std::uint8_t { k26 = 26, k8 = 8 };

// A lower bound on the remaining metric cost (m) from `from` to `goal`. Must be admissible for
// the bounds above and consistent for astar / bidirectional optimality (the octile default is).
using Heuristic = std::function<double(const Cell& from, const Cell& goal)>;

// Octile distance (m) under the move costs above: the exact free-space cost, consistent.
double octile_distance(const Cell& a, const Cell& b, double res_m);

struct SearchProblem {
  const VoxelGrid* grid = nullptr;
  Cell start, goal;
  Connectivity connectivity = Connectivity::k26;
  Heuristic heuristic;               // empty: octile_distance (inlined, fastest)
  std::uint64_t max_expansions = 0;  // 0: the number of cells (every cell at most once for astar)
  double epsilon = 0.5;  // improved / weighted / xdp (+ -shortcut): cost <= (1 + epsilon) * optimal
  // improved / weighted: re-open closed nodes whose cost drops. With re-opening both bounds hold
  // for any admissible h (Pohl 1973); without, weighted's bound still holds for a consistent h
  // (Likhachev et al. 2003) and improved's is measured, not proven. Off is several times faster.
  bool reopen = true;
  double anticipated_depth = 0;               // improved's N (moves); 0: Chebyshev cell distance
  double max_pitch_rad = 1.5707963267948966;  // |pitch| limit of every move and segment
  SmoothingSpec smoothing;                    // lining-smoothed only
  // lining / lining-smoothed: search a 2 x 2 coarsened layer first on planar problems (4-10x
  // faster on the default city; docs/planners.md). Off by default: the simulator's golden runs
  // were recorded with the fine search; `skylane plan` and `bench planners` turn it on.
  bool coarse_lining = false;
  // Cancellation: when set and it becomes true, the search returns kStopped (a signal handler's
  // flag: only loaded, relaxed). nullptr: never stopped.
  const std::atomic<bool>* stop = nullptr;
};

struct SearchResult {
  SearchStatus status = SearchStatus::kUnreachable;
  std::vector<Cell> cells;  // the search's own path start..goal: unit moves, or (lining) the
                            // lazy Theta* vertices before tightening
  std::vector<Eigen::Vector3d> waypoints_m;  // (n) ENU: cell centres, or the any-angle points
  double length_m = 0;       // length of waypoints_m (for grid planners: the path cost)
  double grid_length_m = 0;  // cost of `cells` (lining: their polyline length)
  // lining-smoothed: the smallest arc radius used (m); below the spec's turn radius the UAV must
  // slow down at that corner. +inf when no corner was rounded (and for every other planner).
  double min_arc_radius_m = std::numeric_limits<double>::infinity();
  std::uint64_t expansions = 0;
  // xdp-shortcut / weighted-shortcut: unit moves whose bounding box the post-pass probed (its
  // work beside the search's expansions; grid_shortcut.hpp). 0 for every other planner.
  std::uint64_t shortcut_moves_checked = 0;
  double time_s = 0;  // wall time of solve()
};

// A planner keeps its scratch memory (dense per-cell arrays with generation stamps) between
// calls: repeated searches on the same grid neither reallocate nor clear it. Not thread-safe:
// one instance per thread.
class GridPlanner {
 public:
  virtual ~GridPlanner() = default;
  virtual std::string_view name() const = 0;
  virtual SearchResult solve(const SearchProblem& problem) = 0;
};

// The registry: "astar", "improved", "weighted", "bidirectional", "lining", "lining-smoothed",
// "xdp", "xdp-shortcut", "weighted-shortcut".
std::unique_ptr<GridPlanner> make_planner(std::string_view name);  // nullptr when unknown
const std::vector<std::string>& planner_names();

// The metric cost of a cell path (m) under the move costs; +inf if a step is not a unit move.
double path_cost_m(const std::vector<Cell>& cells, double res_m);

// Is the move from a to the neighbour a + (dx, dy, dz) allowed (target and every voxel of its
// bounding box free)? |dx|, |dy|, |dz| <= 1.
bool move_allowed(const VoxelGrid& grid, const Cell& a, int dx, int dy, int dz);

}  // namespace skylane::planner
