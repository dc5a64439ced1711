#include "skylane/planner/airspace.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "airspace_impl.hpp"
#include "skylane/planner/polygon.hpp"

namespace skylane::planner {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kKeyOffset = 32768;  // octomap key of lattice cell 0 (tree depth 16)
constexpr int kTreeCells = 65536;  // cells along one axis of the whole octree

// OcTree whose root and node counter the rasteriser may reach (both protected in OctoMap).
class BuildTree : public octomap::OcTree {
 public:
  explicit BuildTree(double res_m) : octomap::OcTree(res_m) {}
  octomap::OcTreeNode* ensure_root() {
    if (root == nullptr) {
      root = new octomap::OcTreeNode();
      ++tree_size;
      size_changed = true;
    }
    return root;
  }
};

// Writes emitted blocks as occupied octree nodes at their depth, creating the path lazily so no
// empty node is ever made.
struct OctreeSink {
  BuildTree& tree;
  float occupied_log_odds;
  std::array<octomap::OcTreeNode*, 17> node{};  // node[d]: current block at depth d (or null)
  std::array<int, 17> child{};

  explicit OctreeSink(BuildTree& t) : tree(t), occupied_log_odds(t.getClampingThresMaxLog()) {
    node[0] = t.getRoot();
  }
  void enter(int d, int c) {
    child[d] = c;
    // One pass builds the whole tree, so a child exists only on the path made by fill().
    octomap::OcTreeNode* parent = node[d - 1];
    node[d] = parent != nullptr && tree.nodeChildExists(parent, c) ? tree.getNodeChild(parent, c)
                                                                   : nullptr;
  }
  // Collapses a child whose eight children are all occupied leaves, at once, so the freed
  // nodes are reused by the next blocks (a prune at the end would first need them all).
  void leave(int d) {
    octomap::OcTreeNode* n = node[d];
    if (n != nullptr && tree.nodeHasChildren(n) && tree.isNodeCollapsible(n)) tree.pruneNode(n);
  }
  // Every node made is occupied or holds occupied leaves, so every value is the occupied one
  // (the max of the children, as updateInnerOccupancy would set it).
  void fill(const Eigen::Vector3i&, int, int d) {
    if (node[0] == nullptr) {
      node[0] = tree.ensure_root();
      node[0]->setLogOdds(occupied_log_odds);
    }
    for (int j = 1; j <= d; ++j) {
      if (node[j] == nullptr) {
        node[j] = tree.createNodeChild(node[j - 1], child[j]);
        node[j]->setLogOdds(occupied_log_odds);
      }
    }
    node[d]->setLogOdds(occupied_log_odds);
  }
};

struct GridSink {
  VoxelGrid& grid;
  Eigen::Vector3i lo;  // lattice cell of grid cell (0, 0, 0)
  void enter(int, int) {}
  void leave(int) {}
  void fill(const Eigen::Vector3i& c, int size, int) {
    const Eigen::Vector3i a = (c - lo).cwiseMax(Eigen::Vector3i::Zero());
    const Eigen::Vector3i b = (c - lo + Eigen::Vector3i::Constant(size))
                                  .cwiseMin(Eigen::Vector3i(grid.nx, grid.ny, grid.nz));
    for (int z = a.z(); z < b.z(); ++z) {
      for (int y = a.y(); y < b.y(); ++y) {
        std::fill_n(grid.blocked.begin() + static_cast<std::ptrdiff_t>(grid.index(a.x(), y, z)),
                    b.x() - a.x(), std::uint8_t{1});
      }
    }
  }
};

void rasterise_into(BuildTree& tree, const std::vector<detail::Prism>& prisms,
                    const std::vector<int>& which, const Eigen::Vector3i& lo,
                    const Eigen::Vector3i& hi, double res_m) {
  if (which.empty()) return;
  detail::RasterJob job{&prisms, res_m, lo, hi, detail::LeafRule::kCentre};
  OctreeSink sink(tree);
  detail::Rasteriser<OctreeSink> r(job, sink);
  r.run(Eigen::Vector3i::Constant(-kKeyOffset), kTreeCells, which);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int cell_lo(double v_m, double res_m) { return static_cast<int>(std::ceil(v_m / res_m - 0.5)); }
int cell_hi(double v_m, double res_m) {
  return static_cast<int>(std::floor(v_m / res_m - 0.5)) + 1;
}

std::optional<std::string> polygon_problem(const Polygon& p) {
  if (auto e = ring_problem(p.outer)) return "outer ring: " + *e;
  for (std::size_t h = 0; h < p.holes.size(); ++h) {
    if (auto e = ring_problem(p.holes[h])) return "holes[" + std::to_string(h) + "]: " + *e;
    for (const auto& v : p.holes[h]) {
      if (!point_in_ring(p.outer, v)) {
        return "holes[" + std::to_string(h) + "]: a vertex lies outside the outer ring";
      }
    }
  }
  return std::nullopt;
}

bool finite(double v) { return std::isfinite(v); }

std::optional<std::string> zone_problem(const NoFlyZone& z) {
  if (z.shape == NoFlyZone::Shape::kCircle) {
    if (!finite(z.radius_m) || z.radius_m <= 0) return "radius_m must be > 0";
    if (!finite(z.center_m.x()) || !finite(z.center_m.y())) return "center is not finite";
  } else if (auto e = polygon_problem(z.polygon)) {
    return "polygon: " + *e;
  }
  if (!(z.floor_m >= 0)) return "floor_m must be >= 0";
  if (!(z.ceiling_m > z.floor_m)) return "ceiling_m must be above floor_m";
  if (z.active && !(z.active->end_s > z.active->start_s))
    return "active window ends before it starts";
  return std::nullopt;
}

std::string zone_label(const NoFlyZone& z, std::size_t i) {
  return "airspace.zones[" + std::to_string(i) + "]" + (z.id.empty() ? "" : " (" + z.id + ")");
}

std::optional<std::string> spec_problem(const AirspaceSpec& s) {
  if (!finite(s.resolution_m) || s.resolution_m <= 0) return "airspace.resolution_m: must be > 0";
  if (!finite(s.uav_radius_m) || s.uav_radius_m < 0) return "airspace.uav_radius_m: must be >= 0";
  if (!finite(s.zone_buffer_m) || s.zone_buffer_m < 0)
    return "airspace.zone_buffer_m: must be >= 0";
  if (!finite(s.zone_margin_m) || s.zone_margin_m < 0)
    return "airspace.zone_margin_m: must be >= 0";
  if (!finite(s.building_margin_m) || s.building_margin_m < 0)
    return "airspace.building_margin_m: must be >= 0";
  const Area& a = s.area;
  if (!(a.max_e_m > a.min_e_m) || !(a.max_n_m > a.min_n_m) || !(a.max_alt_m > 0) ||
      !finite(a.min_e_m) || !finite(a.max_e_m) || !finite(a.min_n_m) || !finite(a.max_n_m) ||
      !finite(a.max_alt_m)) {
    return "airspace.area: empty or not finite (need min < max and max_alt_m > 0)";
  }
  // Keys are 16-bit around the origin; keep one block of margin for the zone buffers.
  const double limit_m = (kKeyOffset - 2) * s.resolution_m;
  for (double v : {a.min_e_m, a.max_e_m, a.min_n_m, a.max_n_m, a.max_alt_m}) {
    if (std::abs(v) >= limit_m) {
      return "airspace.area: extends beyond the octree's reach of +-" + std::to_string(limit_m) +
             " m at resolution " + std::to_string(s.resolution_m) + " m";
    }
  }
  for (std::size_t i = 0; i < s.buildings.size(); ++i) {
    const Building& b = s.buildings[i];
    const std::string where =
        "airspace.buildings[" + std::to_string(i) + "]" + (b.id.empty() ? "" : " (" + b.id + ")");
    if (!finite(b.height_m) || b.height_m <= 0) return where + ": height_m must be > 0";
    if (auto e = polygon_problem(b.footprint)) return where + ": footprint: " + *e;
  }
  for (std::size_t i = 0; i < s.zones.size(); ++i) {
    if (auto e = zone_problem(s.zones[i])) return zone_label(s.zones[i], i) + ": " + *e;
  }
  for (std::size_t i = 0; i < s.echelons.size(); ++i) {
    const Echelon& e = s.echelons[i];
    if (!(e.floor_m >= 0) || !(e.ceiling_m > e.floor_m) || !(e.ceiling_m <= a.max_alt_m)) {
      return "airspace.echelons[" + std::to_string(i) +
             "]: need 0 <= floor_m < ceiling_m <= area.max_alt_m";
    }
  }
  return std::nullopt;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
bool Airspace::Impl::zone_active(int zone, double t_s) const {
  const NoFlyZone& z = spec.zones[static_cast<std::size_t>(zone)];
  return zone_enabled[static_cast<std::size_t>(zone)] && (!z.active || z.active->contains(t_s));
}

const std::vector<int>* Airspace::Impl::bucket_at(const Eigen::Vector2d& en_m) const {
  if (buckets.empty()) return nullptr;
  const Eigen::Vector2d u = (en_m - bucket_origin_m) / bucket_m;
  const double fx = std::floor(u.x()), fy = std::floor(u.y());
  if (fx < 0 || fy < 0 || fx >= bucket_nx || fy >= bucket_ny) return nullptr;
  return &buckets[static_cast<std::size_t>(fy) * bucket_nx + static_cast<std::size_t>(fx)];
}

std::shared_ptr<const octomap::OcTree> Airspace::Impl::build_tree() const {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<int> which;
  for (int i = 0; i < n_buildings; ++i) which.push_back(i);
  for (int i = 0; i < static_cast<int>(spec.zones.size()); ++i) {
    if (zone_enabled[static_cast<std::size_t>(i)]) which.push_back(n_buildings + i);
  }
  auto t = std::make_shared<BuildTree>(spec.resolution_m);
  rasterise_into(*t, prisms, which, area_lo, area_hi, spec.resolution_m);
  tree_build_s = seconds_since(t0);
  return t;
}

const std::shared_ptr<const octomap::OcTree>& Airspace::Impl::record_locked() const {
  if (!tree || tree_revision != revision) {
    tree = build_tree();
    tree_revision = revision;
  }
  return tree;
}

std::shared_ptr<const octomap::OcTree> Airspace::Impl::snapshot() const {
  std::lock_guard lock(mutex);
  return tree;
}

bool Airspace::Impl::owns_centre(const Eigen::Vector3d& c, double t_s) const {
  if (const auto* bucket = bucket_at(c.head<2>())) {
    for (int i : *bucket) {
      if (detail::contains(prisms[static_cast<std::size_t>(i)], c)) return true;
    }
  }
  for (int i = 0; i < static_cast<int>(spec.zones.size()); ++i) {
    if (zone_active(i, t_s) &&
        detail::contains(prisms[static_cast<std::size_t>(n_buildings + i)], c)) {
      return true;
    }
  }
  return false;
}

VoxelGrid Airspace::Impl::rasterise_grid(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                                         double t_s, GridRule rule) const {
  const Eigen::Vector3i n = (hi - lo).cwiseMax(Eigen::Vector3i::Zero());
  VoxelGrid grid(n.x(), n.y(), n.z(), spec.resolution_m, spec.resolution_m * lo.cast<double>());
  if (grid.size() == 0) return grid;
  std::vector<int> which;
  for (int i = 0; i < n_buildings; ++i) which.push_back(i);
  for (int i = 0; i < static_cast<int>(spec.zones.size()); ++i) {
    if (zone_active(i, t_s)) which.push_back(n_buildings + i);
  }
  if (which.empty()) return grid;
  // Grown by half a cell: the grown box holds the centres of all 26 neighbours, so no voxel that
  // touches a free cell (face, edge or corner) has its centre in an obstacle, i.e. no occupied
  // voxel of the map of record touches a free cell (docs/airspace.md, "conservative with respect
  // to the OctoMap"). Without it a free cell could share a face with an occupied voxel, and a leg
  // along that face met the voxel in the FCL check.
  const double grow_m = rule == GridRule::kRecord ? 0.5 * spec.resolution_m : 0.0;
  detail::RasterJob job{&prisms, spec.resolution_m, lo, hi, detail::LeafRule::kConservative,
                        grow_m};
  GridSink sink{grid, lo};
  detail::Rasteriser<GridSink> r(job, sink);
  r.run(Eigen::Vector3i::Constant(-kKeyOffset), kTreeCells, which);
  return grid;
}

// ---------------------------------------------------------------------------------------------
Result<Airspace> Airspace::build(AirspaceSpec spec) {
  if (auto e = spec_problem(spec)) return Error{*e};
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.spec = std::move(spec);
  const double res = m.spec.resolution_m;
  const Area& a = m.spec.area;
  m.area_lo = {cell_lo(a.min_e_m, res), cell_lo(a.min_n_m, res), cell_lo(0, res)};
  m.area_hi = {cell_hi(a.max_e_m, res), cell_hi(a.max_n_m, res), cell_hi(a.max_alt_m, res)};
  m.n_buildings = static_cast<int>(m.spec.buildings.size());
  for (int i = 0; i < m.n_buildings; ++i) {
    m.prisms.push_back(detail::make_building(m.spec.buildings[static_cast<std::size_t>(i)], i,
                                             m.spec.building_inflate_m()));
  }
  for (int i = 0; i < static_cast<int>(m.spec.zones.size()); ++i) {
    m.prisms.push_back(detail::make_zone(m.spec.zones[static_cast<std::size_t>(i)], i,
                                         m.spec.zone_buffer_m + m.spec.zone_margin_m));
  }
  m.zone_enabled.assign(m.spec.zones.size(), true);

  // Buckets over the buildings' inflated boxes.
  if (m.n_buildings > 0) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(kInf), hi = Eigen::Vector2d::Constant(-kInf);
    const double r = m.spec.building_inflate_m();
    for (int i = 0; i < m.n_buildings; ++i) {
      lo = lo.cwiseMin(m.prisms[i].lo_m - Eigen::Vector2d::Constant(r));
      hi = hi.cwiseMax(m.prisms[i].hi_m + Eigen::Vector2d::Constant(r));
    }
    m.bucket_origin_m = lo;
    m.bucket_nx = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / m.bucket_m)));
    m.bucket_ny = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / m.bucket_m)));
    m.buckets.assign(static_cast<std::size_t>(m.bucket_nx) * m.bucket_ny, {});
    for (int i = 0; i < m.n_buildings; ++i) {
      const Eigen::Vector2d blo =
          (m.prisms[i].lo_m - Eigen::Vector2d::Constant(r) - lo) / m.bucket_m;
      const Eigen::Vector2d bhi =
          (m.prisms[i].hi_m + Eigen::Vector2d::Constant(r) - lo) / m.bucket_m;
      const int x0 = std::clamp(static_cast<int>(std::floor(blo.x())), 0, m.bucket_nx - 1);
      const int x1 = std::clamp(static_cast<int>(std::floor(bhi.x())), 0, m.bucket_nx - 1);
      const int y0 = std::clamp(static_cast<int>(std::floor(blo.y())), 0, m.bucket_ny - 1);
      const int y1 = std::clamp(static_cast<int>(std::floor(bhi.y())), 0, m.bucket_ny - 1);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x)
          m.buckets[static_cast<std::size_t>(y) * m.bucket_nx + x].push_back(i);
      }
    }
  }

  m.tree = m.build_tree();
  m.tree_revision = m.revision;
  return Airspace(std::move(impl));
}

Airspace::Airspace(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Airspace::Airspace(Airspace&&) noexcept = default;
Airspace& Airspace::operator=(Airspace&&) noexcept = default;
Airspace::~Airspace() = default;

const AirspaceSpec& Airspace::spec() const { return impl_->spec; }

Occupant Airspace::occupant(const Eigen::Vector3d& p, double t_s) const {
  const Impl& m = *impl_;
  const Area& a = m.spec.area;
  if (!(p.x() >= a.min_e_m && p.x() <= a.max_e_m && p.y() >= a.min_n_m && p.y() <= a.max_n_m &&
        p.z() >= 0 && p.z() <= a.max_alt_m)) {
    return {Occupant::Kind::kOutside, -1, {}};
  }
  if (const auto* bucket = m.bucket_at(p.head<2>())) {
    for (int i : *bucket) {
      if (detail::contains(m.prisms[static_cast<std::size_t>(i)], p)) {
        return {Occupant::Kind::kBuilding, i, m.spec.buildings[static_cast<std::size_t>(i)].id};
      }
    }
  }
  for (int i = 0; i < static_cast<int>(m.spec.zones.size()); ++i) {
    if (m.zone_active(i, t_s) &&
        detail::contains(m.prisms[static_cast<std::size_t>(m.n_buildings + i)], p)) {
      return {Occupant::Kind::kZone, i, m.spec.zones[static_cast<std::size_t>(i)].id};
    }
  }
  return {};
}

bool Airspace::is_free(const Eigen::Vector3d& p, double t_s) const {
  return occupant(p, t_s).free();
}

double Airspace::clearance_m(const Eigen::Vector3d& p, double t_s) const {
  const Impl& m = *impl_;
  double best = kInf;
  for (int i = 0; i < static_cast<int>(m.spec.zones.size()); ++i) {
    if (m.zone_active(i, t_s)) {
      best =
          std::min(best, detail::margin(m.prisms[static_cast<std::size_t>(m.n_buildings + i)], p));
    }
  }
  if (m.n_buildings == 0) return best;
  // Rings of buckets around the point's (clamped) bucket until no nearer building can remain.
  const Eigen::Vector2d u = (p.head<2>() - m.bucket_origin_m) / m.bucket_m;
  const int cx = std::clamp(static_cast<int>(std::floor(u.x())), 0, m.bucket_nx - 1);
  const int cy = std::clamp(static_cast<int>(std::floor(u.y())), 0, m.bucket_ny - 1);
  const double r = m.spec.building_inflate_m();
  double best_building = kInf;
  const int max_ring = std::max(m.bucket_nx, m.bucket_ny);
  for (int k = 0; k <= max_ring; ++k) {
    // Every building outside rings < k has its inflated box at least (k - 1) buckets away.
    if (k >= 2 && (k - 1) * m.bucket_m - r > best_building + r) break;
    for (int y = cy - k; y <= cy + k; ++y) {
      for (int x = cx - k; x <= cx + k; ++x) {
        if (std::max(std::abs(x - cx), std::abs(y - cy)) != k) continue;
        if (x < 0 || y < 0 || x >= m.bucket_nx || y >= m.bucket_ny) continue;
        for (int i : m.buckets[static_cast<std::size_t>(y) * m.bucket_nx + x]) {
          best_building =
              std::min(best_building, detail::margin(m.prisms[static_cast<std::size_t>(i)], p));
        }
      }
    }
  }
  return std::min(best, best_building);
}

bool Airspace::column_free(const Eigen::Vector2d& en, double z0_m, double z1_m, double t_s) const {
  const Impl& m = *impl_;
  const double lo = std::min(z0_m, z1_m), hi = std::max(z0_m, z1_m);
  const Area& a = m.spec.area;
  if (!(en.x() >= a.min_e_m && en.x() <= a.max_e_m && en.y() >= a.min_n_m && en.y() <= a.max_n_m &&
        lo >= 0 && hi <= a.max_alt_m)) {
    return false;
  }
  // The volume is a grown footprint times an interval, so the column meets it iff its point
  // nearest to the prism's vertical extent [floor, top] is inside.
  auto hits = [&](const detail::Prism& pr) {
    const double z = std::clamp(std::clamp(lo, pr.floor_m, pr.top_m), lo, hi);
    return detail::contains(pr, Eigen::Vector3d(en.x(), en.y(), z));
  };
  if (const auto* bucket = m.bucket_at(en)) {
    for (int i : *bucket) {
      if (hits(m.prisms[static_cast<std::size_t>(i)])) return false;
    }
  }
  for (int i = 0; i < static_cast<int>(m.spec.zones.size()); ++i) {
    if (m.zone_active(i, t_s) && hits(m.prisms[static_cast<std::size_t>(m.n_buildings + i)]))
      return false;
  }
  return true;
}

bool Airspace::zone_active(int zone, double t_s) const {
  if (zone < 0 || zone >= static_cast<int>(impl_->spec.zones.size())) return false;
  return impl_->zone_active(zone, t_s);
}

void Airspace::set_zone_active(int zone, bool enabled) {
  Impl& m = *impl_;
  if (zone < 0 || zone >= static_cast<int>(m.spec.zones.size())) {
    throw std::out_of_range("Airspace::set_zone_active: no zone " + std::to_string(zone));
  }
  std::lock_guard lock(m.mutex);
  if (m.zone_enabled[static_cast<std::size_t>(zone)] == enabled) return;
  m.zone_enabled[static_cast<std::size_t>(zone)] = enabled;
  ++m.revision;
}

Result<int> Airspace::try_add_zone(NoFlyZone zone) {
  Impl& m = *impl_;
  if (auto e = zone_problem(zone)) return Error{zone_label(zone, m.spec.zones.size()) + ": " + *e};
  std::lock_guard lock(m.mutex);
  const int index = static_cast<int>(m.spec.zones.size());
  m.prisms.push_back(detail::make_zone(zone, index, m.spec.zone_buffer_m + m.spec.zone_margin_m));
  m.spec.zones.push_back(std::move(zone));
  m.zone_enabled.push_back(true);
  ++m.revision;
  return index;
}

int Airspace::add_zone(NoFlyZone zone) {
  auto r = try_add_zone(std::move(zone));
  if (!r) throw std::invalid_argument(r.error());
  return *r;
}

void Airspace::remove_zone(int zone) {
  Impl& m = *impl_;
  if (zone < 0 || zone >= static_cast<int>(m.spec.zones.size())) {
    throw std::out_of_range("Airspace::remove_zone: no zone " + std::to_string(zone));
  }
  std::lock_guard lock(m.mutex);
  m.spec.zones.erase(m.spec.zones.begin() + zone);
  m.zone_enabled.erase(m.zone_enabled.begin() + zone);
  m.prisms.erase(m.prisms.begin() + m.n_buildings + zone);
  for (std::size_t i = static_cast<std::size_t>(m.n_buildings); i < m.prisms.size(); ++i) {
    m.prisms[i].index = static_cast<int>(i) - m.n_buildings;
  }
  ++m.revision;
}

std::uint64_t Airspace::revision() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->revision;
}

std::shared_ptr<const VoxelGrid> Airspace::grid_for_echelon(int echelon, double t_s,
                                                            GridRule rule) const {
  const Impl& m = *impl_;
  if (echelon < 0 || echelon >= static_cast<int>(m.spec.echelons.size())) return nullptr;
  const double res = m.spec.resolution_m;
  const Echelon& e = m.spec.echelons[static_cast<std::size_t>(echelon)];
  int z0 = cell_lo(e.floor_m, res), z1 = cell_hi(e.ceiling_m, res);
  if (z1 <= z0) {
    z0 = static_cast<int>(std::floor(0.5 * (e.floor_m + e.ceiling_m) / res));
    z1 = z0 + 1;
  }
  std::lock_guard lock(m.mutex);
  if (m.grids_revision != m.revision) {
    m.grids.clear();
    m.grids_revision = m.revision;
  }
  Impl::GridKey key{echelon, rule, {}};
  for (int i = 0; i < static_cast<int>(m.spec.zones.size()); ++i)
    std::get<2>(key).push_back(m.zone_active(i, t_s));
  auto it = m.grids.find(key);
  if (it != m.grids.end()) return it->second;
  if (m.grids.size() >= 64) m.grids.clear();  // bounded: a run toggling many windows
  auto grid = std::make_shared<const VoxelGrid>(m.rasterise_grid(
      {m.area_lo.x(), m.area_lo.y(), z0}, {m.area_hi.x(), m.area_hi.y(), z1}, t_s, rule));
  m.grids.emplace(std::move(key), grid);
  return grid;
}

std::shared_ptr<const VoxelGrid> Airspace::full_grid(double t_s) const {
  const Impl& m = *impl_;
  std::lock_guard lock(m.mutex);
  if (m.grids_revision != m.revision) {
    m.grids.clear();
    m.grids_revision = m.revision;
  }
  Impl::GridKey key{-1, GridRule::kRecord, {}};
  for (int i = 0; i < static_cast<int>(m.spec.zones.size()); ++i)
    std::get<2>(key).push_back(m.zone_active(i, t_s));
  auto it = m.grids.find(key);
  if (it != m.grids.end()) return it->second;
  if (m.grids.size() >= 64) m.grids.clear();
  auto grid = std::make_shared<const VoxelGrid>(m.rasterise_grid(m.area_lo, m.area_hi, t_s));
  m.grids.emplace(std::move(key), grid);
  return grid;
}

VoxelGrid Airspace::grid_for_cells(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                                   double t_s) const {
  std::lock_guard lock(impl_->mutex);
  return impl_->rasterise_grid(lo, hi, t_s);
}

Result<std::filesystem::path> Airspace::write_bt(const std::filesystem::path& path) const {
  std::lock_guard lock(impl_->mutex);
  const auto& tree = impl_->record_locked();
  if (!tree->writeBinaryConst(path.string())) {
    return Error{path.string() + ": cannot write the OctoMap file"};
  }
  return path;
}

AirspaceStats Airspace::stats() const {
  std::lock_guard lock(impl_->mutex);
  const auto& tree = impl_->record_locked();
  AirspaceStats s;
  for (auto it = tree->begin_leafs(), end = tree->end_leafs(); it != end; ++it) {
    if (tree->isNodeOccupied(*it)) ++s.occupied_leaves;
  }
  s.tree_nodes = tree->size();
  s.memory_bytes = tree->memoryUsage();
  s.build_time_s = impl_->tree_build_s;
  return s;
}

bool Airspace::octree_occupied(const Eigen::Vector3d& p) const {
  std::lock_guard lock(impl_->mutex);
  const auto& tree = impl_->record_locked();
  const octomap::OcTreeNode* n = tree->search(p.x(), p.y(), p.z());
  return n != nullptr && tree->isNodeOccupied(n);
}

}  // namespace skylane::planner
