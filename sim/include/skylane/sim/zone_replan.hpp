#pragma once
// Replanning flights round no-fly zones that appear while they fly: shared by `skylane serve`
// (a zone added by command) and `skylane run` (a zone whose time window opens).
//
//   if (remaining_path_enters(sim.route(id), w.waypoint[s], w.pos_m[s], step, in_zone)) {
//     auto wps = replan_waypoints(air, w.pos_m[s], t_s, plan_from, true);
//     if (!wps.empty()) { Command c; c.kind = CommandKind::kSetRoute; c.route = wps; ... }
//   }
#include <Eigen/Core>
#include <functional>
#include <span>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/route.hpp"

namespace skylane::sim {

using PointTest = std::function<bool(const Eigen::Vector3d& enu_m)>;

// Does the rest of a flight, from pos_m through route[next], route[next + 1], ..., touch a point
// for which `inside` holds? Tested at pos_m and every step_m (> 0) along each leg, ends included.
bool remaining_path_enters(std::span<const Eigen::Vector3d> route, std::size_t next,
                           const Eigen::Vector3d& pos_m, double step_m, const PointTest& inside);

// Plans a route from a ground point (ENU, m) to the flight's destination; any status.
using PlanFrom = std::function<planner::Route(const Eigen::Vector2d& from_m)>;

// The waypoints to fly from pos_m (ENU, m) to the destination: pos_m, then the route planned from
// the ground point below it without that ground point (the first waypoint flown is the cruise
// point above it). When that start is blocked (pos_m inside a zone or its buffer, at t_s) and
// allow_escape, the UAV first leaves by the shortest horizontal way out: the nearest point free
// at t_s, on rings of radius resolution_m, 2 resolution_m, ... up to 2 km at 64 bearings, from
// which a route exists. Empty when there is no route.
std::vector<Eigen::Vector3d> replan_waypoints(const planner::Airspace& air,
                                              const Eigen::Vector3d& pos_m, double t_s,
                                              const PlanFrom& plan, bool allow_escape);

}  // namespace skylane::sim
