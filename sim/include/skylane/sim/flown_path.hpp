#pragma once
// The path a UAV will fly on a route, predicted with the controller's own guidance
// (Controller::track_velocity) and velocity loop (a = gain (v_wanted - v), |a| <= max_accel), as a
// level point mass without wind (the controller's thrust cancels gravity and the drag it knows,
// and its observer the rest), stepped at the simulation's dt. Used to check a way back onto the
// route before it is commanded: the rejoin's straight-line tests (the leg, and the triangle of the
// present track's stopping point and the target) do not bound a turn-back at speed. The velocity
// loop lags, so a UAV turning from 14 m/s towards a waypoint 22 m to its side swings metres past
// the target's side of that triangle (random-fleet-large with xdp-shortcut, session 8: UAV 2984
// hit a roof edge 6.5 m outside it), and the cross-track guidance pulls a UAV that swung wide back
// across the chord from where it was to the waypoint, onto the side nobody checked (UAV 1856
// braked to a hover 0.87 m above a roof 13 m off that chord).
#include <Eigen/Core>
#include <cstdint>
#include <span>

#include "skylane/planner/voxel_grid.hpp"
#include "skylane/sim/controller.hpp"

namespace skylane::sim {

struct FlownPathCheck {
  double dt_s = 0.1;
  double max_s = 30.0;  // at most this much flight is predicted
};

// Does the UAV at pos_m moving at vel_mps (ENU, m and m/s), flying `route` from waypoint k on at
// cruise_mps, stay in free cells of the level grid g (at pos_m's height, clamped into the grid's
// band) until it is settled on the leg into waypoint `until` or a later one (within two acceptance
// radii of it, moving across it at 0.5 m/s at most; waypoints popped by the waypoint stack's rule:
// within the acceptance radius, or a cruise waypoint passed within three)? False as soon as a
// step of the predicted path touches a blocked cell, or when the prediction ends (max_s) first.
// Pure, deterministic.
bool flown_path_free(const Controller& controller, const planner::VoxelGrid& g,
                     std::span<const Eigen::Vector3d> route, std::uint32_t k, Eigen::Vector3d pos_m,
                     Eigen::Vector3d vel_mps, double cruise_mps, std::uint32_t until,
                     const FlownPathCheck& check = {});

}  // namespace skylane::sim
