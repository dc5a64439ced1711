#pragma once
// The airspace of one scenario: buildings and no-fly zones as exact inflated volumes, their
// OctoMap (the map of record, written as .bt), and the dense planning grids cut from them.
//
// Frame: the scenario's local ENU frame, metres, z up from the scenario's ground (0).
// Volumes (closed sets; a point on the surface is NOT free):
//   building b: every point whose 3D distance to the extruded footprint (footprint x [0, height])
//               is <= uav_radius_m + building_margin_m (a footprint inflated horizontally,
//               rounded over the roof);
//   zone z:     every point with floor_m <= z <= ceiling_m whose horizontal distance to the zone
//               polygon / circle is <= zone_buffer_m (buffer horizontal only, as specified);
//               only while the zone is active (enabled and inside its time window);
//   outside:    any point outside the area box [min_e, max_e] x [min_n, max_n] x [0, max_alt].
// Octree rule (map of record): a voxel is occupied when its centre lies in a building volume or
// in the volume of an enabled zone (whatever its time window: the file shows all restrictions).
// Grid rule (planning, conservative): see grid_for_echelon().
//
// Threads: every const member may be called from many threads at once (grids and the tree are
// built under a lock and handed out as immutable snapshots). The zone mutators must not run
// concurrently with queries: apply them between ticks, as the simulator applies commands.
//
// OctoMap and FCL stay inside the implementation (pimpl); this header needs only Eigen.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

// What occupies a point (the first obstacle found: buildings before zones, lowest index first).
struct Occupant {
  enum class Kind : std::uint8_t { kFree, kOutside, kBuilding, kZone };
  Kind kind = Kind::kFree;
  int index = -1;  // into spec().buildings or spec().zones; -1 for kFree / kOutside
  std::string id;  // the building's or zone's id
  bool free() const { return kind == Kind::kFree; }
};

struct AirspaceStats {
  std::size_t occupied_leaves = 0;  // occupied leaves of the map of record (after pruning)
  std::size_t tree_nodes = 0;       // all nodes of the map of record
  std::size_t memory_bytes = 0;     // octomap::OcTree::memoryUsage() of the map of record
  double build_time_s = 0;          // wall time: building tree + zones into the map of record
};

// Which blocked set a planning grid holds (both keep every clearance: every point of a free cell
// is outside every volume).
enum class GridRule : std::uint8_t {
  // For routes: the cell grown by half a cell on each side is tested, so no occupied voxel of the
  // map of record touches a free cell (routes pass the validator's FCL check; the default).
  kRecord,
  // The closed cell itself is tested: one cell less margin, but not consistent with the map of
  // record (a free cell may share a face with an occupied voxel). A diagnostic, used by no
  // product code (routes and the avoidance veto both use kRecord): it shows what kRecord's margin
  // costs (the cells only kRecord blocks) and reproduces the grids before kRecord. Its grids are
  // built and cached only when asked for. See docs/airspace.md.
  kExact,
};

class Airspace {
 public:
  // Validates the spec (positive resolution, non-empty area, footprints and zone polygons simple,
  // heights > 0, floor < ceiling, echelons inside [0, max_alt]; the area must fit the OctoMap key
  // range: |coordinate| < 32768 * resolution) and builds the building octree.
  static Result<Airspace> build(AirspaceSpec spec);

  Airspace(Airspace&&) noexcept;
  Airspace& operator=(Airspace&&) noexcept;
  ~Airspace();

  const AirspaceSpec& spec() const;

  // --- exact geometry (no voxel quantisation) ---
  // Is `enu_m` outside every building volume and every zone volume active at t_s, and in the area?
  bool is_free(const Eigen::Vector3d& enu_m, double t_s) const;
  // Which obstacle holds the point (kFree when is_free).
  Occupant occupant(const Eigen::Vector3d& enu_m, double t_s) const;
  // Margin to the nearest obstacle surface, metres: min over buildings of (3D distance to the raw
  // prism - uav_radius_m - building_margin_m) and over active zones whose [floor, ceiling]
  // contains z of (horizontal distance to the raw zone - zone_buffer_m - zone_margin_m). Inside a
  // raw volume the distance counts as 0, so the value is >= -max(building inflation, zone
  // growth). +inf when there is no obstacle. Does not
  // look at the area box. Free (inside the area) <=> clearance_m > 0.
  double clearance_m(const Eigen::Vector3d& enu_m, double t_s) const;
  // Is the vertical column at (e, n) free from z0_m to z1_m at t_s (exact, every height)?
  bool column_free(const Eigen::Vector2d& en_m, double z0_m, double z1_m, double t_s) const;
  // Is zone i active at t_s (enabled and inside its window)?
  bool zone_active(int zone, double t_s) const;

  // --- zones that change during a run (each call bumps revision(); grids are rebuilt lazily) ---
  void set_zone_active(int zone, bool enabled);  // an administrative switch, on top of the window
  int add_zone(NoFlyZone zone);                  // returns its index; the zone is validated
  Result<int> try_add_zone(NoFlyZone zone);      // as add_zone, but bad geometry is an error
  void remove_zone(int zone);                    // later zones move down one index
  std::uint64_t revision() const;

  // --- dense planning grids (cached per revision, per echelon, per set of active zones) ---
  // Grid rule: cells are the octree's voxels (same lattice, edge resolution_m, so cell (i, j, k)
  // is the voxel [i, i+1) * res on the lattice that has a voxel corner at ENU (0, 0, 0)); a cell is
  // BLOCKED when any point of the closed cell (kRecord: grown by res/2 on each side, which holds
  // its 26 neighbours' centres, so no occupied octree voxel touches a free cell) is in a building
  // volume or in the volume of a zone active at t_s, computed with the exact distance from the
  // (grown) cell's rectangle to the footprint. Hence every point of a free cell is free: a path
  // through free cells (and a straight segment whose every touched cell is free, see
  // segment_free) keeps every clearance. full_grid() and grid_for_cells() use kRecord.
  // The echelon grid's z cells are those whose centre lies in [floor_m, ceiling_m] (at least one:
  // the cell holding the band's middle); x/y cells are those whose centre lies in the area.
  std::shared_ptr<const VoxelGrid> grid_for_echelon(int echelon, double t_s,
                                                    GridRule rule = GridRule::kRecord) const;
  // Same rule over the whole height [0, max_alt]: for climb and descent column checks
  // (nx * ny * nz bytes: 75 MB for the default 2 km city at 2 m).
  std::shared_ptr<const VoxelGrid> full_grid(double t_s) const;
  // Any box of lattice cells, same rule: the cells with key ranges [lo, hi) (lattice indices,
  // cell i spans [i, i+1) * res; may be negative). Not cached.
  VoxelGrid grid_for_cells(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, double t_s) const;

  // --- the map of record ---
  // Writes the octree (buildings + every enabled zone) as an OctoMap binary .bt file.
  Result<std::filesystem::path> write_bt(const std::filesystem::path& path) const;
  // Builds the map of record if needed, then counts it.
  AirspaceStats stats() const;
  // Occupancy of the map of record at a point (true: the voxel holding it is occupied).
  bool octree_occupied(const Eigen::Vector3d& enu_m) const;

  struct Impl;  // defined in planner/src/airspace_impl.hpp (OctoMap lives there)
  const Impl& impl() const { return *impl_; }

 private:
  explicit Airspace(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace skylane::planner
