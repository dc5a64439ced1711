#pragma once
// Any-angle post-processing of a grid path, all checks by conservative voxel line of sight
// (line_of_sight.hpp) on the same inflated grid, so clearance is kept by construction.
//   line_path     greedy line-of-sight pruning of the cell-centre polyline, then corner
//                 tightening passes (each corner v between a and c is replaced by the points
//                 v + t (a - v), v + t (c - v) for the largest t whose chord is free), then a
//                 last pruning pass: a locally taut path around the blocked voxels.
//   round_corners every corner of a polyline replaced by a circular arc of radius
//                 spec.turn_radius_m (or the largest that fits half of each leg): first the
//                 fillet tangent to both legs (inside the corner, shorter); when it is not clear
//                 (a taut path touches the obstacles at its corners), the arc through the corner
//                 (apex at the vertex, joined by tangents; outside the legs near the vertex,
//                 longer, within spec.max_detour_m for the whole path); the radius is halved
//                 until one of them has every sampled chord free and within the pitch limit;
//                 below spec.min_radius_m the corner stays sharp.
#include <Eigen/Core>
#include <vector>

#include "skylane/planner/voxel_grid.hpp"

namespace skylane::planner {

struct SmoothingSpec {
  double turn_radius_m = 0;    // arc radius flown at cruise speed; 0 = no rounding
  double sample_step_m = 2.0;  // max arc length between consecutive arc waypoints, > 0
  double min_radius_m = 0.25;  // below this a corner is kept sharp (clearance forbids an arc)
  // Total length (m) the arcs through corners may add to the whole path (fillets only shorten
  // it); 0 = fillets only (session 1's behaviour, the library default, which the simulator's
  // golden runs hold). 5 m (`kRoundedDetour_m`, used by `skylane plan` / `bench planners`) keeps
  // lining-smoothed inside the paper's 15 m over the shortest clear route (lining's measured
  // worst: 8.2 m) and rounds most corners of taut paths.
  double max_detour_m = 0.0;
};

inline constexpr double kRoundedDetour_m = 5.0;

struct RoundingStats {
  std::size_t corners = 0;  // turning vertices of the input
  std::size_t rounded = 0;  // of them, replaced by an arc
};

// Turn radius (m) of a coordinated turn at speed_mps and bank angle bank_rad: v^2 / (g tan bank).
double turn_radius_m(double speed_mps, double bank_rad);

// |pitch| (rad) of the segment a -> b: atan2(|dz|, horizontal length); 0 for a point.
double segment_pitch_rad(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Length (m) of a polyline.
double polyline_length_m(const std::vector<Eigen::Vector3d>& pts);

// pts: a polyline whose every segment is free and within max_pitch_rad (a grid path's cell
// centres). Returns a polyline with the same endpoints, every segment free and within the
// pitch limit, never longer than pts.
std::vector<Eigen::Vector3d> line_path(const VoxelGrid& grid,
                                       const std::vector<Eigen::Vector3d>& pts,
                                       double max_pitch_rad);

// pts: as returned by line_path. Returns the rounded, sampled polyline (same endpoints, every
// chord free and within the pitch limit, at most spec.max_detour_m longer than pts).
// min_radius_used_m, when given, receives the smallest arc radius used (+inf when no corner was
// rounded); stats, when given, the corner counts.
std::vector<Eigen::Vector3d> round_corners(const VoxelGrid& grid,
                                           const std::vector<Eigen::Vector3d>& pts,
                                           const SmoothingSpec& spec, double max_pitch_rad,
                                           double* min_radius_used_m = nullptr,
                                           RoundingStats* stats = nullptr);

}  // namespace skylane::planner
