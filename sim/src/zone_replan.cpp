#include "skylane/sim/zone_replan.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace skylane::sim {

bool remaining_path_enters(std::span<const Eigen::Vector3d> route, std::size_t next,
                           const Eigen::Vector3d& pos_m, double step_m, const PointTest& inside) {
  if (inside(pos_m)) return true;
  Eigen::Vector3d prev = pos_m;
  for (std::size_t i = next; i < route.size(); ++i) {
    const Eigen::Vector3d d = route[i] - prev;
    const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / step_m)));
    for (int k = 1; k <= n; ++k)
      if (inside(prev + d * (static_cast<double>(k) / n))) return true;
    prev = route[i];
  }
  return false;
}

std::vector<Eigen::Vector3d> replan_waypoints(const planner::Airspace& air,
                                              const Eigen::Vector3d& pos_m, double t_s,
                                              const PlanFrom& plan, bool allow_escape) {
  std::vector<Eigen::Vector3d> out{pos_m};
  planner::Route route = plan(pos_m.head<2>());
  if (route.status == planner::PlanStatus::kStartBlocked && allow_escape) {
    const double step = air.spec().resolution_m;
    bool found = false;
    for (double r = step; r <= 2000 && !found; r += step) {
      for (int k = 0; k < 64 && !found; ++k) {
        const double a = 2 * std::numbers::pi * k / 64;
        const Eigen::Vector3d q = pos_m + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0);
        if (!air.is_free(q, t_s)) continue;
        planner::Route rr = plan(q.head<2>());
        if (rr.status != planner::PlanStatus::kOk) continue;
        out.push_back(q);
        route = std::move(rr);
        found = true;
      }
    }
  }
  if (route.status != planner::PlanStatus::kOk || route.waypoints_m.size() < 2) return {};
  out.insert(out.end(), route.waypoints_m.begin() + 1, route.waypoints_m.end());
  return out;
}

}  // namespace skylane::sim
