#pragma once
// Private to planner/: the unit moves every grid planner may take, in one place so that the
// searches (grid_search.cpp) and the connected-component labelling (grid_components.cpp) use
// exactly the same rule: 26 neighbours (8 when the problem is flat), a move dropped when it is
// steeper than the pitch limit, and allowed only when every voxel of its bounding box is free.
#include <cmath>
#include <cstdint>
#include <vector>

#include "skylane/planner/grid_search.hpp"

namespace skylane::planner::detail {

// Bit of the neighbour (dx, dy, dz) in a 27-bit 3x3x3 neighbourhood mask, each in [-1, 1].
constexpr int nb_bit(int dx, int dy, int dz) { return (dz + 1) * 9 + (dy + 1) * 3 + (dx + 1); }

struct UnitMove {
  int dx, dy, dz;
  std::uint32_t need;  // bits of the neighbourhood that must be free (the bounding box)
};

// The moves under the connectivity and the pitch limit (rad), in the fixed order dz, dy, dx from
// -1 to 1 (the searches' move indices and tie order depend on it).
inline std::vector<UnitMove> unit_moves(Connectivity connectivity, double max_pitch_rad) {
  const bool flat = connectivity == Connectivity::k8;
  std::vector<UnitMove> moves;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx | dy | dz) == 0 || (flat && dz != 0)) continue;
        const double pitch = std::atan2(std::abs(dz), std::hypot(dx, dy));
        if (dz != 0 && pitch > max_pitch_rad + 1e-12) continue;
        std::uint32_t need = 0;
        for (int az : {0, dz})
          for (int ay : {0, dy})
            for (int ax : {0, dx})
              if ((ax | ay | az) != 0) need |= 1u << nb_bit(ax, ay, az);
        moves.push_back(UnitMove{dx, dy, dz, need});
      }
  return moves;
}

}  // namespace skylane::planner::detail
