#include "skylane/sim/slot_grid.hpp"

namespace skylane::sim {

void SlotGrid::build(std::span<const Eigen::Vector3d> pos_m,
                     std::span<const Eigen::Vector3d> vel_mps) {
  const std::size_t n = pos_m.size();
  lo_ = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  Eigen::Vector2d hi = -lo_;
  for (const auto& p : pos_m) {
    lo_ = lo_.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  nx_ = ny_ = 0;
  cells_.clear();
  slots_.clear();
  if (n == 0) return;
  nx_ = static_cast<int>(std::floor((hi.x() - lo_.x()) / kCell_m)) + 1;
  ny_ = static_cast<int>(std::floor((hi.y() - lo_.y()) / kCell_m)) + 1;
  cells_.assign(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_), Cell{});
  cell_of_.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t c = index(pos_m[j]);
    cell_of_[j] = static_cast<std::uint32_t>(c);
    Cell& cell = cells_[c];
    ++cell.count;
    cell.lo = cell.lo.cwiseMin(pos_m[j].head<2>());
    cell.hi = cell.hi.cwiseMax(pos_m[j].head<2>());
    cell.max_speed_mps = std::max(cell.max_speed_mps, vel_mps[j].head<2>().norm());
    max_speed_mps_ = j == 0 ? cell.max_speed_mps : std::max(max_speed_mps_, cell.max_speed_mps);
  }
  std::uint32_t at = 0;  // counting sort: each cell's slots, ascending
  for (Cell& cell : cells_) {
    cell.begin = at;
    at += cell.count;
    cell.count = 0;
  }
  slots_.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    Cell& cell = cells_[cell_of_[j]];
    slots_[cell.begin + cell.count++] = static_cast<std::uint32_t>(j);
  }
}

}  // namespace skylane::sim
