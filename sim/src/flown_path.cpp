#include "skylane/sim/flown_path.hpp"

#include <algorithm>
#include <cmath>

#include "skylane/planner/line_of_sight.hpp"

namespace skylane::sim {

namespace {
constexpr double kSettled_mps = 0.5;  // cross-leg speed below which the swing onto a leg is over
}  // namespace

bool flown_path_free(const Controller& controller, const planner::VoxelGrid& g,
                     std::span<const Eigen::Vector3d> route, std::uint32_t k, Eigen::Vector3d pos_m,
                     Eigen::Vector3d vel_mps, double cruise_mps, std::uint32_t until,
                     const FlownPathCheck& check) {
  const std::size_t n = route.size();
  if (n < 2 || until >= n) return false;
  const UavParams& p = controller.params();
  const double acc_r = p.acceptance_radius_m;
  const double z_lo = g.origin_m.z() + 1e-6, z_hi = g.origin_m.z() + g.nz * g.res_m - 1e-6;
  const double z = std::clamp(pos_m.z(), z_lo, z_hi);
  pos_m.z() = z;
  vel_mps.z() = 0;
  // The route at the checked height: the prediction is level, as the grid checks are.
  std::vector<Eigen::Vector3d> level(route.begin(), route.end());
  for (Eigen::Vector3d& w : level) w.z() = z;
  auto passed = [&](std::uint32_t j) {
    if (j < 2 || j + 2 >= n) return false;
    const Eigen::Vector3d d = level[j] - level[j - 1];
    return (pos_m - level[j]).dot(d) > 0 && (level[j] - pos_m).norm() < 3 * acc_r;
  };
  const int steps = static_cast<int>(std::ceil(check.max_s / check.dt_s));
  for (int i = 0; i < steps; ++i) {
    while (k + 1 < n && ((level[k] - pos_m).norm() < acc_r || passed(k))) {
      ++k;
      while (k + 1 < n && (level[k] - level[k - 1]).norm() <= 1e-6) ++k;
    }
    if (k >= until) {
      // On the leg into `until` (the straight way to it) or a later one:
      const Eigen::Vector3d a = level[k - 1], b = level[k];
      const Eigen::Vector3d leg = b - a;
      const double len = leg.norm();
      const double along = len > 1e-9 ? std::clamp((pos_m - a).dot(leg) / len, 0.0, len) : 0.0;
      const Eigen::Vector3d foot = len > 1e-9 ? Eigen::Vector3d(a + leg * (along / len)) : a;
      // ...and settled on it: a UAV crossing the leg at an angle still swings past it.
      const Eigen::Vector3d u = len > 1e-9 ? Eigen::Vector3d(leg / len) : Eigen::Vector3d::Zero();
      const double v_cross = (vel_mps - u * vel_mps.dot(u)).norm();
      if ((pos_m - foot).norm() <= 2 * acc_r && v_cross <= kSettled_mps) return true;
    }
    Eigen::Vector3d v_want = controller.track_velocity(level, k, pos_m, vel_mps, cruise_mps);
    v_want.z() = 0;
    Eigen::Vector3d a = p.velocity_gain_per_s * (v_want - vel_mps);
    const double an = a.norm();
    if (an > p.max_accel_mps2) a *= p.max_accel_mps2 / an;
    vel_mps += a * check.dt_s;
    const Eigen::Vector3d next = pos_m + vel_mps * check.dt_s;
    if (!planner::segment_free(g, pos_m, next)) return false;
    pos_m = next;
  }
  return false;
}

}  // namespace skylane::sim
