#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace skylane::sim {

// A 2D index of the slots' horizontal positions, built once per tick for the departure and
// landing holds' path queries (TrafficHook's path_meets): cells of kCell_m, each with its
// slots (ascending), the tight box of their positions and their fastest horizontal speed. A
// query from o visits only the cells whose box is within reach + (their fastest speed) x horizon
// of o, and hands each of their slots to the caller, which applies its own exact test; every
// slot that test can accept is in such a cell (its distance to o is at least its cell box's,
// its speed at most the cell's), so the answer is the one of a scan over every slot.
class SlotGrid {
 public:
  // Indexes the slots (n) at pos_m with their velocities (positions ENU, m; speeds m/s).
  void build(std::span<const Eigen::Vector3d> pos_m, std::span<const Eigen::Vector3d> vel_mps);

  // f(j) for the slots of every cell that may hold one within reach_m + |v_j| * horizon_s of
  // o_m (horizontally), until f returns true; true then.
  template <class F>
  bool any_near(const Eigen::Vector3d& o_m, double reach_m, double horizon_s, F&& f) const {
    if (cells_.empty()) return false;
    const double r = reach_m + max_speed_mps_ * horizon_s;
    // One cell more on each side than the reach needs: rounding of the indices cannot drop one.
    const int x0 = std::max(0, cell_x(o_m.x() - r) - 1),
              x1 = std::min(nx_ - 1, cell_x(o_m.x() + r) + 1);
    const int y0 = std::max(0, cell_y(o_m.y() - r) - 1),
              y1 = std::min(ny_ - 1, cell_y(o_m.y() + r) + 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Cell& c = cells_[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) +
                               static_cast<std::size_t>(x)];
        if (c.count == 0) continue;
        const double dx = o_m.x() - std::clamp(o_m.x(), c.lo.x(), c.hi.x());
        const double dy = o_m.y() - std::clamp(o_m.y(), c.lo.y(), c.hi.y());
        if (Eigen::Vector2d(dx, dy).norm() > reach_m + c.max_speed_mps * horizon_s) continue;
        for (std::uint32_t k = c.begin; k < c.begin + c.count; ++k)
          if (f(static_cast<std::size_t>(slots_[k]))) return true;
      }
    return false;
  }

 private:
  static constexpr double kCell_m = 64.0;
  struct Cell {
    std::uint32_t begin = 0, count = 0;
    Eigen::Vector2d lo{std::numeric_limits<double>::infinity(),
                       std::numeric_limits<double>::infinity()};
    Eigen::Vector2d hi{-std::numeric_limits<double>::infinity(),
                       -std::numeric_limits<double>::infinity()};
    double max_speed_mps = 0;
  };
  int cell_x(double x) const {
    return static_cast<int>(std::clamp(std::floor((x - lo_.x()) / kCell_m), -1.0, 1.0 * nx_));
  }
  int cell_y(double y) const {
    return static_cast<int>(std::clamp(std::floor((y - lo_.y()) / kCell_m), -1.0, 1.0 * ny_));
  }
  std::size_t index(const Eigen::Vector3d& p) const {
    const int x = std::clamp(cell_x(p.x()), 0, nx_ - 1), y = std::clamp(cell_y(p.y()), 0, ny_ - 1);
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) +
           static_cast<std::size_t>(x);
  }
  Eigen::Vector2d lo_{0, 0};
  int nx_ = 0, ny_ = 0;
  double max_speed_mps_ = 0;
  std::vector<Cell> cells_;
  std::vector<std::uint32_t> slots_, cell_of_;
};

}  // namespace skylane::sim
