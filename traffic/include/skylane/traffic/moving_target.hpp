#pragma once
// Moving landing targets (the paper's landing on a moving target): a destination on the ground
// that moves on a straight line or a circle, the interception point a UAV should fly to, and the
// final-approach guidance that tracks the target and descends onto it. Pure functions of state:
// the simulation's hook (sim/moving_target_hook.hpp) calls them every tick.
//
// Frame: ENU metres, horizontal only (a target is a ground vehicle); time in simulation seconds.
#include <Eigen/Core>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace skylane::traffic {

struct MovingTargetSpec {
  std::string id;
  // Straight track: position at t = 0. Circular track: the circle's centre.
  Eigen::Vector2d start_m{0, 0};
  Eigen::Vector2d velocity_mps{0, 0};  // straight track (zero with a circle)
  double circle_radius_m = 0;          // > 0: circular track around start_m
  double angular_rate_rps = 0;         // circular track, signed (counter-clockwise > 0)
  double phase_rad = 0;                // circular track: angle at t = 0 from east, ccw
  // The target stops (parks) at its position at stop_s and stays there; infinity: never.
  double stop_s = std::numeric_limits<double>::infinity();

  bool circular() const { return circle_radius_m > 0; }
  Eigen::Vector2d position(double t_s) const;  // m, at time t_s >= 0
  Eigen::Vector2d velocity(double t_s) const;  // m/s (zero once stopped)
  double speed_mps(double t_s) const { return velocity(t_s).norm(); }
};

// How flights land on moving targets (scenario `target_tracking`).
struct TargetTrackingSpec {
  // A flight replans towards the target's predicted position at this interval (s) ...
  double replan_interval_s = 10;
  // ... or sooner, once the predicted position has moved this far from the route's end (m).
  double replan_distance_m = 15;
  // Validation: a target's track keeps this far from every building footprint (m), so the final
  // descent column over it is free.
  double clearance_m = 4;
};

// The earliest time T >= 0 at which a UAV at `from_m` flying `speed_mps` in a straight line
// (after `delay_s` of time that does not close the distance: climb, descent) meets the target:
// |target(t_s + delay_s + T) - from| = speed * T, with T the flying time; found by bisection on
// [0, horizon_s] after a coarse scan (deterministic; 1e-6 s). Returns horizon_s when the target
// cannot be caught within it (it outruns the UAV): the caller then flies to where it will be.
double intercept_time(const MovingTargetSpec& target, const Eigen::Vector2d& from_m, double t_s,
                      double speed_mps, double delay_s = 0, double horizon_s = 3600);

// Parameters of the final approach (from the UAV model and the acceptance radius).
struct ApproachParams {
  double cruise_mps = 10;      // this flight's cruise speed
  double max_speed_mps = 20;   // UAV horizontal speed limit
  double max_accel_mps2 = 4;   // UAV acceleration limit
  double max_descent_mps = 3;  // UAV descent rate limit
  double acceptance_radius_m = 1.5;
  double lag_s = 0.6;  // the velocity loop's lag plus one tick: the target is led by this much
};

// Turn radius at cruise speed and max acceleration: v^2 / a (m). The final approach begins when
// the UAV is within this horizontal distance of the target.
inline double turn_radius_m(double cruise_mps, double max_accel_mps2) {
  return cruise_mps * cruise_mps / max_accel_mps2;
}

// The wanted velocity (m/s, ENU) of a UAV at pos_m (3D) tracking `target` at time t_s:
// feed-forward of the target's velocity at t_s + lag_s (the velocity loop lags; leading it keeps
// a circling target within reach) plus a closing velocity towards the target's position at t_s
// (0.6 /s times the distance, braking at half the max acceleration to zero relative speed on
// it), within max_speed horizontally. Vertically: within two acceptance radii horizontally,
// descend onto the ground (ground_alt_m), braking to zero at touchdown, within the descent rate;
// between two and four, hover at the current height (slipped off mid-descent); farther, return
// to hold_alt_m (the cruise altitude).
Eigen::Vector3d approach_velocity(const Eigen::Vector3d& pos_m, const MovingTargetSpec& target,
                                  double t_s, double hold_alt_m, double ground_alt_m,
                                  const ApproachParams& p);

// The wanted velocity (m/s, ENU) of a UAV waiting its turn to land on `target` while another one
// descends onto it: approach_velocity's horizontal guidance onto the point standoff_m from the
// target on the UAV's side of it (the target's bearing from the UAV kept; due east of it when
// the UAV is right above), so it follows the target on a ring round it, and no descent: it
// climbs or descends to hold_alt_m (the cruise altitude) at the rate approach_velocity uses.
Eigen::Vector3d standoff_velocity(const Eigen::Vector3d& pos_m, const MovingTargetSpec& target,
                                  double t_s, double hold_alt_m, double standoff_m,
                                  const ApproachParams& p);

// A waiter's place on the rings round a target: radius_m from it, at bearing_rad (from east,
// anticlockwise).
struct RingSlot {
  double radius_m = 0;
  double bearing_rad = 0;
};

// Places for the flights waiting on one target, in their order (bearings_rad: each one's bearing
// from the target now), so that no two are closer than spacing_m: each takes, in that order, the
// angle nearest its own bearing (1 degree steps, the smaller turn first, anticlockwise on a tie)
// at least spacing_m (as a chord) from every place already given on the ring of radius ring_m;
// when that ring is full, the same on the ring of 2 ring_m, and so on. Rings ring_m apart keep
// spacing_m <= ring_m. The first keeps its own bearing; deterministic.
std::vector<RingSlot> ring_slots(std::span<const double> bearings_rad, double ring_m,
                                 double spacing_m);

// standoff_velocity onto a given place on a ring round the target: towards the point on the ring
// radius slot.radius_m round the target at most kRingStepRad round from the UAV's own bearing
// towards slot.bearing_rad, so a waiter moving to its place goes round the ring (a chord of
// 30 degrees keeps 97% of the radius from the target) rather than across the middle, where the
// lander descends.
Eigen::Vector3d ring_velocity(const Eigen::Vector3d& pos_m, const MovingTargetSpec& target,
                              double t_s, double hold_alt_m, const RingSlot& slot,
                              const ApproachParams& p);
inline constexpr double kRingStepRad = 0.5235987755982988;  // 30 degrees

}  // namespace skylane::traffic
