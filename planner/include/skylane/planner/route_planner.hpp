#pragma once
// Plans one UAV's route through the airspace, as the paper's Algorithm 1: a vertical climb from
// the origin into the assigned echelon, a cruise inside the echelon's band, a vertical descent
// at the destination. Straight first: when the straight cruise leg is clear it is the route,
// with no search. Otherwise a grid planner (grid_search.hpp) searches the echelon's dense,
// pre-inflated grid with the admissible Haversine heuristic, and the reported length is the sum
// of the legs' Vincenty inverse lengths on WGS84. Every finished route is checked by FCL and
// exact geometry (route_validator.hpp); a route that fails is reported as kInvalid (a bug).
// Before any search, a trip whose start and goal cells lie in different connected components of
// the echelon grid's free cells (grid_components.hpp, computed once per grid) is kUnreachable at
// once: no planner could join them.
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/local_frame.hpp"
#include "skylane/planner/route.hpp"

namespace skylane::planner {

enum class HeuristicKind : std::uint8_t {
  kHaversine,  // the paper's: a guaranteed lower bound of the WGS84 geodesic, plus the climb
  kOctile,     // the grid's exact free-space cost (tighter, cheaper; not geodetic)
};

struct RoutePlannerOptions {
  double max_pitch_rad = 0.5235987755982988;  // 30 degrees: cruise legs never steeper
  double epsilon = 0.5;              // improved / weighted: cost <= (1 + epsilon) * optimal
  bool reopen = true;                // improved / weighted: re-open closed nodes (keeps the bound)
  std::uint64_t max_expansions = 0;  // 0: no limit beyond the grid size
  bool straight_first = true;
  bool validate = true;  // FCL + exact check of every finished route
  HeuristicKind heuristic = HeuristicKind::kHaversine;
  double bank_rad = 0.4363323129985824;  // 25 degrees: lining-smoothed turn radius v^2/(g tan)
  bool coarse_lining = false;  // lining: coarse-layer search first (SearchProblem::coarse_lining)
  double max_detour_m = 0.0;  // lining-smoothed: SmoothingSpec::max_detour_m (arcs through corners)
  // Cancellation (SearchProblem::stop): a raised flag ends the search in progress within a few
  // thousand expansions and the route is kInterrupted. nullptr: never.
  const std::atomic<bool>* stop = nullptr;
};

struct RouteRequest {
  Eigen::Vector2d origin_m{0, 0};       // ENU, on the ground
  Eigen::Vector2d destination_m{0, 0};  // ENU, on the ground
  int echelon = 0;
  std::string planner = "lining-smoothed";
  double t_s = 0;                // zones active at this time are avoided
  double cruise_speed_mps = 10;  // lining-smoothed: sets the turn radius
  // Height (ENU up, m, >= 0) the route starts at above origin_m: its first waypoint, and the
  // bottom of the climb column that must be free. 0: a departure from the ground. A UAV already
  // in the air replans from its own height, so a roof below it does not block the route (the
  // column from the roof's top up is what it flies).
  double origin_alt_m = 0;
};

const char* to_string(PlanStatus s);

// Not thread-safe (it owns the planners' scratch memory): one RoutePlanner per thread. The
// airspace must outlive it. Grids are taken from the airspace's cache at each call.
class RoutePlanner {
 public:
  RoutePlanner(const Airspace& airspace, RoutePlannerOptions options = {});
  RoutePlanner(RoutePlanner&&) noexcept;
  ~RoutePlanner();

  Route plan(const RouteRequest& request);

  const LocalFrame& frame() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Route figures from its waypoints: length_m (Vincenty inverse on WGS84 of each leg's ground
// track, combined with its height change), length_enu_m, and the max / min pitch of the legs
// between the first and the last cruise point (degrees, signed: climbing > 0).
void measure_route(const LocalFrame& frame, Route& route);

}  // namespace skylane::planner
