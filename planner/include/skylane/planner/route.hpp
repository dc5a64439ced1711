#pragma once
// A planned route for one UAV, in the scenario's ENU frame: the origin on the ground, a vertical
// climb into the assigned echelon, the cruise inside the echelon's band, a vertical descent, the
// destination on the ground. The simulator flies the waypoints in order.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace skylane::planner {

enum class PlanStatus : std::uint8_t {
  kOk,
  kStartBlocked,    // origin (or its climb column) inside a building, zone or buffer
  kGoalBlocked,     // destination (or its descent column) blocked
  kOutsideMap,      // a point outside the area
  kUnreachable,     // no path inside the echelon
  kBadEchelon,      // echelon index out of range
  kSearchLimit,     // the expansion limit was reached
  kInvalid,         // the finished route failed the clearance check (a planner bug)
  kUnknownPlanner,  // no planner of that name
  kInterrupted,     // RoutePlannerOptions::stop was raised during the search
};

struct Route {
  PlanStatus status = PlanStatus::kUnreachable;
  std::vector<Eigen::Vector3d> waypoints_m;  // (n) ENU; [0] origin on the ground, [n-1] destination
  int echelon = -1;
  std::string planner;       // the planner's name
  double length_m = 0;       // sum of the legs' Vincenty inverse lengths (WGS84) + vertical
  double length_enu_m = 0;   // sum of the legs' Euclidean lengths in ENU
  double max_pitch_deg = 0;  // over the cruise legs
  double min_pitch_deg = 0;
  std::uint64_t expansions = 0;  // search nodes expanded (0 when the straight leg was clear)
  double plan_time_s = 0;        // wall time spent planning (not part of any deterministic output)
  double validate_time_s = 0;    // the part of plan_time_s spent in the FCL + exact route check
  bool straight = false;         // the straight cruise leg was clear (no search)
  std::string detail;            // why, when status != kOk
};

}  // namespace skylane::planner
