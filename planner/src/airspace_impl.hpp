#pragma once
// Private to planner/: what an Airspace holds. OctoMap types live here, never in public headers.
#include <octomap/OcTree.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <utility>
#include <vector>

#include "airspace_geometry.hpp"
#include "skylane/planner/airspace.hpp"
#include "skylane/planner/grid_components.hpp"

namespace skylane::planner {

struct Airspace::Impl {
  AirspaceSpec spec;
  // Buildings first ([0, n_buildings)), then zones in spec.zones order.
  std::vector<detail::Prism> prisms;
  int n_buildings = 0;
  std::vector<bool> zone_enabled;  // (spec.zones.size())
  std::uint64_t revision = 0;

  // Lattice cells (cell i spans [i, i+1) * res) whose centres lie in the area box: [lo, hi).
  Eigen::Vector3i area_lo = Eigen::Vector3i::Zero(), area_hi = Eigen::Vector3i::Zero();

  // Uniform buckets over the buildings' inflated bounding boxes, for point queries.
  double bucket_m = 32;
  Eigen::Vector2d bucket_origin_m{0, 0};
  int bucket_nx = 0, bucket_ny = 0;
  std::vector<std::vector<int>> buckets;  // (bucket_nx * bucket_ny) building indices

  mutable std::mutex mutex;  // guards everything below
  // The map of record: buildings + the zones enabled at `tree_revision`. Never modified once
  // built (readers hold a snapshot); replaced by a rebuild when the zones changed.
  mutable std::shared_ptr<const octomap::OcTree> tree;
  mutable std::uint64_t tree_revision = 0;
  mutable double tree_build_s = 0;
  // (echelon or -1 for full, the rule, active zones)
  using GridKey = std::tuple<int, GridRule, std::vector<bool>>;
  mutable std::map<GridKey, std::shared_ptr<const VoxelGrid>> grids;
  mutable std::uint64_t grids_revision = 0;

  // Connected components of planning-grid layers (grid_components.hpp: components_for), keyed by
  // the grid snapshot they were computed on; guarded by its own mutex (labelling takes a while and
  // must not hold up grid lookups).
  struct ComponentsEntry {
    std::weak_ptr<const VoxelGrid> grid;
    Connectivity connectivity;
    double max_pitch_rad;
    int layer;
    std::shared_ptr<const GridComponents> components;
  };
  mutable std::mutex components_mutex;
  mutable std::vector<ComponentsEntry> components;

  bool zone_active(int zone, double t_s) const;
  // Building indices whose bucket holds the point (a superset of those that can contain it).
  const std::vector<int>* bucket_at(const Eigen::Vector2d& en_m) const;
  // The map of record, rebuilt when stale. Caller holds `mutex`.
  const std::shared_ptr<const octomap::OcTree>& record_locked() const;
  // The tree as it is (possibly older than the zones: FCL users filter hits by exact ownership).
  std::shared_ptr<const octomap::OcTree> snapshot() const;
  // Does an obstacle active at t_s own the voxel centre c (the octree's rule)?
  bool owns_centre(const Eigen::Vector3d& c, double t_s) const;
  // Rasterises buildings and enabled zones into a new tree; returns it, sets tree_build_s.
  std::shared_ptr<const octomap::OcTree> build_tree() const;
  VoxelGrid rasterise_grid(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, double t_s,
                           GridRule rule = GridRule::kRecord) const;
};

}  // namespace skylane::planner
