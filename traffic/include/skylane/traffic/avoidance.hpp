#pragma once
// Dynamic circular avoidance (the paper's Algorithm 2) as pure functions of state. The UAV flies a
// circle of radius R_a = R_obs + R_uav + margin around the obstacle's moving centre, clockwise or
// anticlockwise from the sign of D = O - phi (bearing to the obstacle minus the UAV's track
// angle), and resumes its route once omega > 90 degrees. Horizontal manoeuvre in the ENU plane
// (angles anticlockwise from east, radians); altitude is held.
#include <Eigen/Core>
#include <cstdint>
#include <functional>

#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::traffic {

// Direction of travel around the obstacle's centre, seen from above.
enum class TurnDirection : std::int8_t { kClockwise = -1, kAnticlockwise = 1 };
constexpr TurnDirection opposite(TurnDirection d) {
  return d == TurnDirection::kClockwise ? TurnDirection::kAnticlockwise : TurnDirection::kClockwise;
}

struct UavKinematics {
  Eigen::Vector3d pos_m{0, 0, 0};    // ENU
  Eigen::Vector3d vel_mps{0, 0, 0};  // ENU
  double radius_m = 0.5;
  std::uint32_t id = 0;  // the pair tie-break (higher id yields)
};

// An obstacle as a vertical cylinder moving at constant velocity: another UAV (radius: what must
// be kept clear, e.g. rpz - R_uav; half-height hpz) or a declared moving obstacle (a sphere:
// half-height = radius).
struct CircularObstacle {
  Eigen::Vector3d center_m{0, 0, 0};
  Eigen::Vector3d vel_mps{0, 0, 0};
  double radius_m = 10;
  double half_height_m = 10;
};

struct AvoidanceParams {
  double margin_m = 5.0;                     // AvoidanceSpec::margin_m
  double lookahead_s = 20.0;                 // prediction horizon
  double tie_tolerance_rad = 1e-6;           // |D| below this is head-on: the tie-break applies
  double arc_sweep_rad = 3.141592653589793;  // arc checked ahead by the veto predicate
  double max_speed_mps = 20.0;               // commanded speed limit (UavModel::max_speed_mps)
  // The acceleration (m/s^2) with which a UAV turns its velocity onto its route leg
  // (predict_leg_approach); 0: at once, the leg's velocity from the start.
  double turn_accel_mps2 = 0.0;
};

// R_a = R_obs + R_uav + margin, and the vertical half-height H = h_obs + R_uav + margin.
double avoidance_radius(const UavKinematics& uav, const CircularObstacle& obs, double margin_m);

struct ApproachPrediction {
  bool needed = false;  // an approach inside R_a (and H) is predicted within the look-ahead
  double t_in_s = 0;    // when the predicted approach starts (< 0: inside now)
  double tcpa_s = 0;    // horizontal closest approach, clamped to [0, lookahead]
  double dcpa_m = 0;    // horizontal distance at tcpa_s
};
// Straight-line prediction of UAV and obstacle. Inside R_a but moving apart (not closing) is
// not an approach: the UAV is already leaving, and re-triggering there would oscillate.
ApproachPrediction predict_approach(const UavKinematics& uav, const CircularObstacle& obs,
                                    const AvoidanceParams& p);

// D = O - phi wrapped to (-pi, pi]: O the bearing from the UAV to the obstacle, phi the UAV's
// track angle (from its horizontal velocity, or towards next_wp when hovering).
double direction_angle(const UavKinematics& uav, const Eigen::Vector3d& obstacle_center_m,
                       const Eigen::Vector3d& next_wp_m);
// D > 0 (obstacle on the left): anticlockwise (the UAV veers right, keeping it on its left);
// D < 0: clockwise. |D| <= tie tolerance (head-on): anticlockwise, so both UAVs of a head-on pair
// turn right and pass each other left side to left side.
TurnDirection preferred_direction(double d_rad, double tie_tolerance_rad);

// The commanded velocity (ENU, vz = 0) of a UAV flying round the obstacle's moving centre at
// radius r_a_m with speed speed_mps relative to it: outside the circle towards the tangent point,
// on it along the tangent, inside it out along a Lyapunov guidance field; the obstacle's
// horizontal velocity is added and the result limited to max_speed_mps.
Eigen::Vector3d circle_velocity(const Eigen::Vector3d& pos_m, const CircularObstacle& obs,
                                double r_a_m, double speed_mps, TurnDirection dir,
                                double max_speed_mps);

// omega: the angle at the UAV between the directions to the obstacle and to the next waypoint,
// [0, pi]. omega > pi/2 means flying to the waypoint increases the distance to the (momentarily
// fixed) obstacle. (Read literally, "obstacle->UAV against UAV->waypoint", the angle would be
// pi - omega and exceed 90 degrees before the manoeuvre starts.)
double omega_angle(const Eigen::Vector3d& pos_m, const Eigen::Vector3d& obstacle_center_m,
                   const Eigen::Vector3d& next_wp_m);
// The approach along the way a UAV flies when it heads for next_wp at cruise_speed_mps from
// where it is: its velocity turns from the present one to the leg's (towards next_wp at cruise
// speed) at p.turn_accel_mps2, then stays there; the obstacle moves on straight. needed: inside
// R_a (and H) within the look-ahead while closing (inside now but moving apart is not an
// approach, as in predict_approach); t_in_s its first such time; tcpa_s, dcpa_m of the straight
// part. The turn is sampled every 0.1 s, the straight part exact. With turn_accel_mps2 0 this
// is predict_approach of the leg's velocity.
ApproachPrediction predict_leg_approach(const UavKinematics& uav, const CircularObstacle& obs,
                                        const Eigen::Vector3d& next_wp_m, double cruise_speed_mps,
                                        const AvoidanceParams& p);
// The same for any new velocity v_new_mps (ENU): the present velocity turns to it at
// p.turn_accel_mps2, then stays there. predict_leg_approach is this with the leg's velocity.
ApproachPrediction predict_turn_approach(const UavKinematics& uav, const CircularObstacle& obs,
                                         const Eigen::Vector3d& v_new_mps,
                                         const AvoidanceParams& p);
// Resume when omega > 90 degrees and the way back to next_wp at cruise_speed_mps
// (predict_leg_approach) predicts no approach to the moving obstacle. Deciding a manoeuvre's
// start on the same prediction (for a UAV flying its route) keeps the two consistent: a UAV that
// has just started one does not resume on the next tick.
bool should_resume(const UavKinematics& uav, const CircularObstacle& obs,
                   const Eigen::Vector3d& next_wp_m, double cruise_speed_mps,
                   const AvoidanceParams& p);

// The arc a decision would fly, handed to the caller's veto (buildings, zones, map edge).
struct AvoidanceArc {
  Eigen::Vector3d center_m;  // obstacle centre now, at the UAV's altitude
  double radius_m;           // R_a
  double start_angle_rad;    // the UAV's angle around the centre now
  double sweep_rad;          // signed: > 0 anticlockwise
};
using ArcBlocked = std::function<bool(const AvoidanceArc&)>;  // true: the arc is not flyable

enum class AvoidanceAction : std::uint8_t { kNone, kCircle, kHold };
struct AvoidanceDecision {
  AvoidanceAction action = AvoidanceAction::kNone;
  TurnDirection direction = TurnDirection::kAnticlockwise;
  double d_rad = 0;                // the direction angle D
  bool preferred_blocked = false;  // the preferred direction was vetoed
  ApproachPrediction approach;
};
// Algorithm 2's decision for one UAV and one obstacle: none when no approach is predicted; else
// circle in the preferred direction (from D), or in `forced` (the pair rule's choice); if that
// arc is blocked, the other one; if both are, hold (the caller stops and replans).
AvoidanceDecision decide_avoidance(const UavKinematics& uav, const CircularObstacle& obs,
                                   const Eigen::Vector3d& next_wp_m, const AvoidanceParams& p,
                                   const ArcBlocked& blocked = {});
AvoidanceDecision decide_avoidance(const UavKinematics& uav, const CircularObstacle& obs,
                                   const Eigen::Vector3d& next_wp_m, const AvoidanceParams& p,
                                   const ArcBlocked& blocked, TurnDirection forced);

// Directions for both UAVs of a conflicting pair. Each takes its preferred direction from D; if
// the two manoeuvres would push the pair's lateral separation in opposite senses (they would turn
// into each other), the UAV with the higher id takes the other direction. Symmetric:
// pair_directions(b, a) returns the same two directions swapped.
struct PairDirections {
  TurnDirection a, b;
};
PairDirections pair_directions(const UavKinematics& a, const Eigen::Vector3d& next_wp_a_m,
                               double cruise_a_mps, const UavKinematics& b,
                               const Eigen::Vector3d& next_wp_b_m, double cruise_b_mps,
                               double obstacle_radius_m, double half_height_m,
                               const AvoidanceParams& p);

// A declared moving obstacle at time t_s: its centre drifts with velocity_mps from start_m; with
// circle_radius_m > 0 it also circles that drifting centre at angular_rate_rps (phase 0 = east at
// t = 0).
Eigen::Vector3d obstacle_position(const MovingObstacleSpec& m, double t_s);
Eigen::Vector3d obstacle_velocity(const MovingObstacleSpec& m, double t_s);
// The obstacle as seen by the avoidance (a sphere: half-height = radius).
CircularObstacle obstacle_at(const MovingObstacleSpec& m, double t_s);

}  // namespace skylane::traffic
