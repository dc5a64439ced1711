#pragma once
// Private to planner/: what an Airspace holds. OctoMap types live here, never in public headers.
#include <octomap/OcTree.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "airspace_geometry.hpp"
#include "skylane/planner/airspace.hpp"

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

  // Buildings only (static; FCL checks legs against it, zones are checked exactly).
  std::shared_ptr<const octomap::OcTree> building_tree;
  double building_build_s = 0;

  mutable std::mutex mutex;                                    // guards everything below
  mutable std::shared_ptr<const octomap::OcTree> record_tree;  // buildings + enabled zones
  mutable std::uint64_t record_revision = ~std::uint64_t{0};
  mutable double zone_build_s = 0;
  using GridKey = std::pair<int, std::vector<bool>>;  // (echelon or -1 for full, active zones)
  mutable std::map<GridKey, std::shared_ptr<const VoxelGrid>> grids;
  mutable std::uint64_t grids_revision = 0;

  bool zone_active(int zone, double t_s) const;
  // Building indices whose bucket holds the point (a superset of those that can contain it).
  const std::vector<int>* bucket_at(const Eigen::Vector2d& en_m) const;
  // The map of record, built when missing or stale. Caller holds `mutex`.
  const std::shared_ptr<const octomap::OcTree>& record_locked() const;
  VoxelGrid rasterise_grid(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, double t_s) const;
};

}  // namespace skylane::planner
