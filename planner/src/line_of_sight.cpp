// The one voxel line of sight of the planner (route planner, searches, lining, simulator).
// Conservative: Amanatides-Woo traversal, and in each crossed voxel the
// neighbours whose faces (or edges, corners: several faces at once) the segment comes within
// tol of over the same parameter interval.
#include "skylane/planner/line_of_sight.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace skylane::planner {
namespace {

struct Interval {
  double lo = 1, hi = 0;  // empty when lo > hi
  bool empty() const { return lo > hi; }
};

Interval intersect(Interval a, Interval b) { return {std::max(a.lo, b.lo), std::min(a.hi, b.hi)}; }

// Parameters t in [t0, t1] where p + t d is within tol of the plane coordinate f.
Interval near_plane(double p, double d, double f, double tol, double t0, double t1) {
  if (d == 0) return std::abs(p - f) <= tol ? Interval{t0, t1} : Interval{};
  double ta = (f - tol - p) / d, tb = (f + tol - p) / d;
  if (ta > tb) std::swap(ta, tb);
  return intersect({ta, tb}, {t0, t1});
}

}  // namespace

bool segment_free(const VoxelGrid& grid, const Eigen::Vector3d& a_m, const Eigen::Vector3d& b_m,
                  double tol_m) {
  const double tol = (tol_m < 0 ? 1e-9 * grid.res_m : tol_m) / grid.res_m;  // in voxels
  const Eigen::Vector3d p = (a_m - grid.origin_m) / grid.res_m;
  const Eigen::Vector3d q = (b_m - grid.origin_m) / grid.res_m;
  const std::array<int, 3> n{grid.nx, grid.ny, grid.nz};
  for (int k = 0; k < 3; ++k) {
    // Touching the box boundary touches the (blocked) outside.
    if (!(p[k] > tol && p[k] < n[k] - tol && q[k] > tol && q[k] < n[k] - tol)) return false;
  }
  const Eigen::Vector3d d = q - p;
  std::array<int, 3> c{}, step{};
  std::array<double, 3> t_max{}, t_delta{};
  for (int k = 0; k < 3; ++k) {
    c[k] = std::clamp(static_cast<int>(std::floor(p[k])), 0, n[k] - 1);
    if (d[k] > 0) {
      step[k] = 1;
      t_max[k] = (c[k] + 1 - p[k]) / d[k];
      t_delta[k] = 1 / d[k];
    } else if (d[k] < 0) {
      step[k] = -1;
      t_max[k] = (c[k] - p[k]) / d[k];
      t_delta[k] = -1 / d[k];
    } else {
      step[k] = 0;
      t_max[k] = std::numeric_limits<double>::infinity();
      t_delta[k] = t_max[k];
    }
  }
  const int max_steps = std::abs(static_cast<int>(std::floor(q[0])) - c[0]) +
                        std::abs(static_cast<int>(std::floor(q[1])) - c[1]) +
                        std::abs(static_cast<int>(std::floor(q[2])) - c[2]) + 4;
  double t0 = 0;
  int entry_axis = -1;  // the axis crossed to enter this voxel (-1: the first voxel)
  for (int s = 0; s <= max_steps; ++s) {
    const double t1 = std::min({t_max[0], t_max[1], t_max[2], 1.0});
    if (grid.is_blocked(c[0], c[1], c[2])) return false;
    const int exit_axis = t1 >= 1.0              ? -1
                          : t_max[0] <= t_max[1] ? (t_max[0] <= t_max[2] ? 0 : 2)
                                                 : (t_max[1] <= t_max[2] ? 1 : 2);
    // Fast test: is the segment, over [t0, t1], within tol of a face other than the one it
    // entered by or leaves by (those neighbours are the previous / next voxel, checked anyway)?
    bool extra = false;
    for (int k = 0; k < 3 && !extra; ++k) {
      const double x0 = p[k] + t0 * d[k], x1 = p[k] + t1 * d[k];
      const double lo = std::min(x0, x1), hi = std::max(x0, x1);
      const bool near_lo = lo - c[k] <= tol, near_hi = c[k] + 1 - hi <= tol;
      const bool entered_lo = entry_axis == k && step[k] > 0,
                 entered_hi = entry_axis == k && step[k] < 0;
      const bool leaves_lo = exit_axis == k && step[k] < 0,
                 leaves_hi = exit_axis == k && step[k] > 0;
      extra = (near_lo && !entered_lo && !leaves_lo) || (near_hi && !entered_hi && !leaves_hi);
    }
    // Exact test, only near edges, corners or faces grazed: the parameter intervals where the
    // segment is near each face, and every neighbour whose faces it is near simultaneously.
    std::array<std::array<Interval, 3>, 3> near{};  // [axis][offset + 1]; [1] = whole interval
    bool any = false;
    for (int k = 0; k < 3 && extra; ++k) {
      near[k][0] = near_plane(p[k], d[k], c[k], tol, t0, t1);
      near[k][1] = {t0, t1};
      near[k][2] = near_plane(p[k], d[k], c[k] + 1, tol, t0, t1);
      any = any || !near[k][0].empty() || !near[k][2].empty();
    }
    if (any) {
      for (int oz = -1; oz <= 1; ++oz) {
        if (near[2][oz + 1].empty()) continue;
        for (int oy = -1; oy <= 1; ++oy) {
          const Interval iyz = intersect(near[2][oz + 1], near[1][oy + 1]);
          if (iyz.empty()) continue;
          for (int ox = -1; ox <= 1; ++ox) {
            if ((ox | oy | oz) == 0) continue;
            if (intersect(iyz, near[0][ox + 1]).empty()) continue;
            if (grid.is_blocked(c[0] + ox, c[1] + oy, c[2] + oz)) return false;
          }
        }
      }
    }
    if (t1 >= 1.0) return true;
    const int k = exit_axis;
    entry_axis = k;
    c[k] += step[k];
    t0 = t_max[k];
    t_max[k] += t_delta[k];
    if (c[k] < 0 || c[k] >= n[k]) return false;
  }
  return false;  // only through rounding past the last voxel: say blocked (conservative)
}

}  // namespace skylane::planner
