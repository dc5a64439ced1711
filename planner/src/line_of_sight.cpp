#include "skylane/planner/line_of_sight.hpp"

#include <algorithm>
#include <cmath>

namespace skylane::planner {
namespace {

// Tolerance in cell units: ranges grow by it, so near-touches count as touches.
constexpr double kEps = 1e-9;

// Parameter interval [t0, t1] (within [lo_t, hi_t]) where p + t d stays in [c, c + 1] (closed).
bool slab(double p, double d, double c, double lo_t, double hi_t, double& t0, double& t1) {
  if (d == 0) {
    if (p < c - kEps || p > c + 1 + kEps) return false;
    t0 = lo_t;
    t1 = hi_t;
    return true;
  }
  double ta = (c - p) / d, tb = (c + 1 - p) / d;
  if (ta > tb) std::swap(ta, tb);
  const double pad = kEps / std::abs(d);
  t0 = std::max(lo_t, ta - pad);
  t1 = std::min(hi_t, tb + pad);
  return t0 <= t1;
}

// Closed cells i with [i, i + 1] meeting [v0, v1].
void cell_range(double v0, double v1, int& i0, int& i1) {
  if (v0 > v1) std::swap(v0, v1);
  i0 = static_cast<int>(std::ceil(v0 - kEps)) - 1;
  i1 = static_cast<int>(std::floor(v1 + kEps));
}

}  // namespace

bool segment_free(const VoxelGrid& grid, const Eigen::Vector3d& a_m, const Eigen::Vector3d& b_m) {
  if (grid.size() == 0) return false;
  // Grid units: cell (i, j, k) is [i, i + 1] x [j, j + 1] x [k, k + 1].
  const Eigen::Vector3d p = (a_m - grid.origin_m) / grid.res_m;
  const Eigen::Vector3d d = (b_m - a_m) / grid.res_m;
  if (!p.allFinite() || !d.allFinite()) return false;
  auto at = [&](int axis, double t) { return p[axis] + t * d[axis]; };
  int i0, i1;
  cell_range(p.x(), p.x() + d.x(), i0, i1);
  const int sx = d.x() < 0 ? -1 : 1;
  for (int s = 0; s <= i1 - i0; ++s) {
    const int i = sx > 0 ? i0 + s : i1 - s;
    double tx0, tx1;
    if (!slab(p.x(), d.x(), i, 0.0, 1.0, tx0, tx1)) continue;
    int j0, j1;
    cell_range(at(1, tx0), at(1, tx1), j0, j1);
    const int sy = d.y() < 0 ? -1 : 1;
    for (int u = 0; u <= j1 - j0; ++u) {
      const int j = sy > 0 ? j0 + u : j1 - u;
      double ty0, ty1;
      if (!slab(p.y(), d.y(), j, tx0, tx1, ty0, ty1)) continue;
      int k0, k1;
      cell_range(at(2, ty0), at(2, ty1), k0, k1);
      const int sz = d.z() < 0 ? -1 : 1;
      for (int w = 0; w <= k1 - k0; ++w) {
        const int k = sz > 0 ? k0 + w : k1 - w;
        double tz0, tz1;
        if (!slab(p.z(), d.z(), k, ty0, ty1, tz0, tz1)) continue;
        if (grid.is_blocked(i, j, k)) return false;
      }
    }
  }
  return true;
}

}  // namespace skylane::planner
