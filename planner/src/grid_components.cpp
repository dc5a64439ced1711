#include "skylane/planner/grid_components.hpp"

#include <algorithm>
#include <cstddef>

#include "airspace_impl.hpp"
#include "grid_moves.hpp"

namespace skylane::planner {
namespace {

// Flood fill of the free cells of layers [z0, z1) (moves leaving them are ignored, which is exact
// when `moves` never changes layer, or when [z0, z1) is the whole grid). labels: (nx*ny*(z1-z0)),
// zero on entry; returns the number of components.
std::uint32_t flood(const VoxelGrid& g, const std::vector<detail::UnitMove>& moves, int z0, int z1,
                    std::vector<std::uint32_t>& labels) {
  const std::size_t layer = static_cast<std::size_t>(g.nx) * g.ny;
  std::uint32_t count = 0;
  std::vector<std::uint32_t> stack;
  auto free_in = [&](int x, int y, int z) { return z >= z0 && z < z1 && !g.is_blocked(x, y, z); };
  const bool planar =
      std::none_of(moves.begin(), moves.end(), [](const detail::UnitMove& m) { return m.dz != 0; });
  const int dz_reach = planar ? 0 : 1;  // planar moves need only the cell's own layer
  for (int z = z0; z < z1; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        const std::size_t i0 = (z - z0) * layer + static_cast<std::size_t>(y) * g.nx + x;
        if (labels[i0] != 0 || g.is_blocked(x, y, z)) continue;
        labels[i0] = ++count;
        stack.push_back(static_cast<std::uint32_t>(i0));
        while (!stack.empty()) {
          const std::uint32_t i = stack.back();
          stack.pop_back();
          const int cz = static_cast<int>(i / layer) + z0;
          const int cy = static_cast<int>(i % layer) / g.nx,
                    cx = static_cast<int>(i % layer) % g.nx;
          std::uint32_t mask = 0;
          for (int dz = -dz_reach; dz <= dz_reach; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx)
                if (free_in(cx + dx, cy + dy, cz + dz)) mask |= 1u << detail::nb_bit(dx, dy, dz);
          for (const detail::UnitMove& m : moves) {
            if ((m.need & ~mask) != 0) continue;
            const std::size_t j =
                (cz + m.dz - z0) * layer + static_cast<std::size_t>(cy + m.dy) * g.nx + (cx + m.dx);
            if (labels[j] != 0) continue;
            labels[j] = count;
            stack.push_back(static_cast<std::uint32_t>(j));
          }
        }
      }
  return count;
}

}  // namespace

GridComponents::GridComponents(const VoxelGrid& grid, Connectivity connectivity,
                               double max_pitch_rad, int z_lo, int z_hi) {
  nx_ = grid.nx;
  ny_ = grid.ny;
  z_lo_ = std::clamp(z_lo, 0, grid.nz);
  z_hi_ = std::clamp(z_hi < 0 ? grid.nz : z_hi, z_lo_, grid.nz);
  const auto moves = detail::unit_moves(connectivity, max_pitch_rad);
  const bool planar =
      std::none_of(moves.begin(), moves.end(), [](const detail::UnitMove& m) { return m.dz != 0; });
  const std::size_t layer = static_cast<std::size_t>(nx_) * ny_;
  if (planar || (z_lo_ == 0 && z_hi_ == grid.nz)) {
    labels_.assign(layer * (z_hi_ - z_lo_), 0);
    count_ = flood(grid, moves, z_lo_, z_hi_, labels_);
    return;
  }
  std::vector<std::uint32_t> all(layer * grid.nz, 0);
  count_ = flood(grid, moves, 0, grid.nz, all);
  labels_.assign(all.begin() + static_cast<std::ptrdiff_t>(layer * z_lo_),
                 all.begin() + static_cast<std::ptrdiff_t>(layer * z_hi_));
}

std::uint32_t GridComponents::label(const Cell& c) const {
  if (c.x < 0 || c.y < 0 || c.x >= nx_ || c.y >= ny_ || c.z < z_lo_ || c.z >= z_hi_) return 0;
  return labels_[(static_cast<std::size_t>(c.z - z_lo_) * ny_ + c.y) * nx_ + c.x];
}

bool GridComponents::connected(const Cell& a, const Cell& b) const {
  const std::uint32_t la = label(a);
  return la != 0 && la == label(b);
}

std::shared_ptr<const GridComponents> components_for(const Airspace& airspace,
                                                     const std::shared_ptr<const VoxelGrid>& grid,
                                                     Connectivity connectivity,
                                                     double max_pitch_rad, int layer) {
  const Airspace::Impl& m = airspace.impl();
  // One lock for lookup and labelling: a second thread asking for the same grid waits for the
  // first one's labels instead of computing them again.
  std::lock_guard lock(m.components_mutex);
  auto& cache = m.components;
  // Entries whose grid snapshot is gone (zones changed, grid cache trimmed) are dropped; a live
  // weak pointer proves the address still names the same grid.
  cache.erase(
      std::remove_if(cache.begin(), cache.end(),
                     [](const Airspace::Impl::ComponentsEntry& e) { return e.grid.expired(); }),
      cache.end());
  for (const auto& e : cache)
    if (e.grid.lock() == grid && e.connectivity == connectivity &&
        e.max_pitch_rad == max_pitch_rad && e.layer == layer)
      return e.components;
  auto comp =
      std::make_shared<const GridComponents>(*grid, connectivity, max_pitch_rad, layer, layer + 1);
  cache.push_back({grid, connectivity, max_pitch_rad, layer, comp});
  return comp;
}

}  // namespace skylane::planner
