#include "skylane/planner/route_planner.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "skylane/planner/column_heuristic.hpp"
#include "skylane/planner/geodesy.hpp"
#include "skylane/planner/grid_components.hpp"
#include "skylane/planner/grid_search.hpp"
#include "skylane/planner/line_of_sight.hpp"
#include "skylane/planner/route_validator.hpp"

namespace skylane::planner {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

Cell cell_of(const VoxelGrid& g, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = (p - g.origin_m) / g.res_m;
  return {static_cast<int>(std::floor(q.x())), static_cast<int>(std::floor(q.y())),
          static_cast<int>(std::floor(q.z()))};
}

}  // namespace

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOk:
      return "ok";
    case PlanStatus::kStartBlocked:
      return "start-blocked";
    case PlanStatus::kGoalBlocked:
      return "goal-blocked";
    case PlanStatus::kOutsideMap:
      return "outside-map";
    case PlanStatus::kUnreachable:
      return "unreachable";
    case PlanStatus::kBadEchelon:
      return "bad-echelon";
    case PlanStatus::kSearchLimit:
      return "search-limit";
    case PlanStatus::kInvalid:
      return "invalid";
    case PlanStatus::kUnknownPlanner:
      return "unknown-planner";
    case PlanStatus::kInterrupted:
      return "interrupted";
  }
  return "?";
}

struct RoutePlanner::Impl {
  const Airspace* airspace;
  RoutePlannerOptions opt;
  LocalFrame frame;
  RouteValidator validator;
  std::map<std::string, std::unique_ptr<GridPlanner>, std::less<>> planners;
  ColumnHeuristic columns;

  Impl(const Airspace& a, RoutePlannerOptions o)
      : airspace(&a), opt(o), frame(a.spec().origin), validator(a) {}

  GridPlanner* planner(std::string_view name) {
    auto it = planners.find(name);
    if (it != planners.end()) return it->second.get();
    auto p = make_planner(name);
    if (!p) return nullptr;
    return planners.emplace(std::string(name), std::move(p)).first->second.get();
  }

  // Every echelon grid of one airspace shares the same horizontal lattice: one table serves all.
  const ColumnHeuristic& columns_for(const VoxelGrid& g) {
    if (!columns.matches(g)) columns = ColumnHeuristic(frame, g);
    return columns;
  }
};

RoutePlanner::RoutePlanner(const Airspace& airspace, RoutePlannerOptions options)
    : impl_(std::make_unique<Impl>(airspace, options)) {}
RoutePlanner::RoutePlanner(RoutePlanner&&) noexcept = default;
RoutePlanner::~RoutePlanner() = default;

const LocalFrame& RoutePlanner::frame() const { return impl_->frame; }

Route RoutePlanner::plan(const RouteRequest& req) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  const AirspaceSpec& spec = im.airspace->spec();
  Route route;
  route.planner = req.planner;
  route.echelon = req.echelon;
  auto finish = [&](PlanStatus s, std::string detail) {
    route.status = s;
    route.detail = std::move(detail);
    route.plan_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return route;
  };

  GridPlanner* planner = im.planner(req.planner);
  if (planner == nullptr)
    return finish(PlanStatus::kUnknownPlanner, "unknown planner '" + req.planner + "'");
  if (req.echelon < 0 || req.echelon >= static_cast<int>(spec.echelons.size())) {
    return finish(PlanStatus::kBadEchelon, "echelon " + std::to_string(req.echelon) +
                                               " does not exist (the scenario has " +
                                               std::to_string(spec.echelons.size()) + ")");
  }
  const Area& area = spec.area;
  auto inside = [&](const Eigen::Vector2d& p) {
    return p.x() >= area.min_e_m && p.x() <= area.max_e_m && p.y() >= area.min_n_m &&
           p.y() <= area.max_n_m;
  };
  if (!inside(req.origin_m))
    return finish(PlanStatus::kOutsideMap, "the origin is outside the area");
  if (!inside(req.destination_m)) {
    return finish(PlanStatus::kOutsideMap, "the destination is outside the area");
  }

  const auto grid_hold = im.airspace->grid_for_echelon(req.echelon, req.t_s);
  const VoxelGrid& grid = *grid_hold;
  // Cruise in the grid layer nearest the middle of the band.
  const Echelon& band = spec.echelons[static_cast<std::size_t>(req.echelon)];
  const double mid_m = 0.5 * (band.floor_m + band.ceiling_m);
  const int kz = std::clamp(static_cast<int>(std::floor((mid_m - grid.origin_m.z()) / grid.res_m)),
                            0, grid.nz - 1);
  const double cruise_z = grid.center(0, 0, kz).z();
  const Eigen::Vector3d o_ground(req.origin_m.x(), req.origin_m.y(), req.origin_alt_m);
  const Eigen::Vector3d d_ground(req.destination_m.x(), req.destination_m.y(), 0.0);
  const Eigen::Vector3d o_c(o_ground.x(), o_ground.y(), cruise_z);
  const Eigen::Vector3d d_c(d_ground.x(), d_ground.y(), cruise_z);
  const Cell start = cell_of(grid, o_c);
  const Cell goal = cell_of(grid, d_c);

  if (!im.airspace->column_free(req.origin_m, req.origin_alt_m, cruise_z, req.t_s) ||
      grid.is_blocked(start.x, start.y, start.z)) {
    return finish(PlanStatus::kStartBlocked,
                  "the climb column at the origin is blocked (building, zone or its buffer)");
  }
  if (!im.airspace->column_free(req.destination_m, 0.0, cruise_z, req.t_s) ||
      grid.is_blocked(goal.x, goal.y, goal.z)) {
    return finish(
        PlanStatus::kGoalBlocked,
        "the descent column at the destination is blocked (building, zone or its buffer)");
  }

  std::vector<Eigen::Vector3d> cruise;
  if (im.opt.straight_first && segment_free(grid, o_c, d_c)) {
    cruise = {o_c, d_c};
    route.straight = true;
  } else {
    SearchProblem prob;
    prob.grid = &grid;
    prob.start = start;
    prob.goal = goal;
    prob.connectivity = grid.nz == 1 ? Connectivity::k8 : Connectivity::k26;
    prob.max_expansions = im.opt.max_expansions;
    prob.epsilon = im.opt.epsilon;
    prob.reopen = im.opt.reopen;
    prob.max_pitch_rad = im.opt.max_pitch_rad;
    prob.smoothing.turn_radius_m = turn_radius_m(req.cruise_speed_mps, im.opt.bank_rad);
    prob.smoothing.max_detour_m = im.opt.max_detour_m;
    prob.coarse_lining = im.opt.coarse_lining;
    prob.stop = im.opt.stop;
    // Every planner joins cells by the same moves: different components, no path (without this
    // a failing search explores the whole band: minutes on a 5 km city at 2 m).
    const auto comps =
        components_for(*im.airspace, grid_hold, prob.connectivity, prob.max_pitch_rad, kz);
    if (!comps->connected(start, goal)) {
      return finish(PlanStatus::kUnreachable,
                    "no path inside the echelon's band: the destination's cell is not connected "
                    "to the origin's (enclosed, e.g. a courtyard between tall buildings)");
    }
    if (im.opt.heuristic == HeuristicKind::kHaversine) {
      // The admissible Haversine bound of the ground track (column_heuristic.hpp: a lower bound
      // of the ENU horizontal distance, consistent), combined with the height change: a lower
      // bound of every move's 3D length, and 1-Lipschitz, so admissible and consistent.
      const ColumnHeuristic& cols = im.columns_for(grid);
      const double res = grid.res_m;
      prob.heuristic = [&cols, res](const Cell& a, const Cell& b) {
        const double h = cols.ground_m(a.x, a.y, b.x, b.y);
        const double dz = (a.z - b.z) * res;
        return dz == 0 ? h : std::sqrt(h * h + dz * dz);
      };
    }
    SearchResult res = planner->solve(prob);
    route.expansions = res.expansions;
    switch (res.status) {
      case SearchStatus::kFound:
        break;
      case SearchStatus::kUnreachable:
        return finish(PlanStatus::kUnreachable, "no path inside the echelon's band");
      case SearchStatus::kLimit:
        return finish(PlanStatus::kSearchLimit, "the expansion limit was reached");
      case SearchStatus::kStopped:
        return finish(PlanStatus::kInterrupted, "stopped while searching");
      case SearchStatus::kStartBlocked:
        return finish(PlanStatus::kStartBlocked, "start cell blocked");
      case SearchStatus::kGoalBlocked:
        return finish(PlanStatus::kGoalBlocked, "goal cell blocked");
    }
    // The exact origin and destination at cruise height lie in the start and goal cells, and a
    // segment from any point of a cell to a neighbour's centre stays inside the move's free
    // bounding box: joining them to the path keeps the clearance.
    const auto& w = res.waypoints_m;
    cruise.reserve(w.size() + 2);
    cruise.push_back(o_c);
    for (std::size_t i = 0; i < w.size(); ++i) {
      const bool first = i == 0, last = i + 1 == w.size();
      if (first && w.size() > 1 && segment_free(grid, o_c, w[1])) continue;
      if (last && cruise.size() > 0 && segment_free(grid, cruise.back(), d_c)) continue;
      cruise.push_back(w[i]);
    }
    cruise.push_back(d_c);
  }

  route.waypoints_m.reserve(cruise.size() + 2);
  route.waypoints_m.push_back(o_ground);
  for (const auto& p : cruise) {
    // Waypoint 1 is the top of the climb even when the route starts at the cruise height
    // (origin_alt_m): a zero-length climb, so the route keeps its shape.
    if (route.waypoints_m.back() == p && route.waypoints_m.size() > 1) continue;
    // A grid path is a staircase of cell centres with long straight runs: a waypoint in the
    // middle of a straight run (same direction in and out) adds nothing to the polyline.
    const std::size_t n = route.waypoints_m.size();
    if (n >= 2) {
      const Eigen::Vector3d d1 = route.waypoints_m[n - 1] - route.waypoints_m[n - 2];
      const Eigen::Vector3d d2 = p - route.waypoints_m[n - 1];
      if (d1.dot(d2) > 0 && d1.cross(d2).norm() <= 1e-12 * d1.norm() * d2.norm()) {
        route.waypoints_m.back() = p;
        continue;
      }
    }
    route.waypoints_m.push_back(p);
  }
  route.waypoints_m.push_back(d_ground);
  measure_route(im.frame, route);

  if (im.opt.validate) {
    const auto tv = std::chrono::steady_clock::now();
    const auto v = im.validator.check(route.waypoints_m, req.t_s);
    route.validate_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - tv).count();
    if (v) {
      return finish(PlanStatus::kInvalid, "route failed the clearance check: " + v->what);
    }
  }
  return finish(PlanStatus::kOk, {});
}

void measure_route(const LocalFrame& frame, Route& route) {
  const auto& w = route.waypoints_m;
  route.length_m = 0;
  route.length_enu_m = 0;
  route.max_pitch_deg = 0;
  route.min_pitch_deg = 0;
  std::vector<Geodetic> g(w.size());
  for (std::size_t i = 0; i < w.size(); ++i) g[i] = frame.to_geodetic(w[i]);
  bool any_cruise = false;
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    const auto inv =
        geo::geodesic_inverse(g[i].lat_deg, g[i].lon_deg, g[i + 1].lat_deg, g[i + 1].lon_deg);
    const double dh = g[i + 1].alt_m - g[i].alt_m;
    route.length_m += std::hypot(inv.s12_m, dh);
    route.length_enu_m += (w[i + 1] - w[i]).norm();
    // Cruise legs: between the top of the climb (waypoint 1) and the top of the descent (n-2).
    if (i >= 1 && i + 2 < w.size()) {
      const Eigen::Vector3d d = w[i + 1] - w[i];
      const double pitch = std::atan2(d.z(), std::hypot(d.x(), d.y())) * kRadToDeg;
      if (!any_cruise) {
        route.max_pitch_deg = route.min_pitch_deg = pitch;
        any_cruise = true;
      } else {
        route.max_pitch_deg = std::max(route.max_pitch_deg, pitch);
        route.min_pitch_deg = std::min(route.min_pitch_deg, pitch);
      }
    }
  }
}

}  // namespace skylane::planner
