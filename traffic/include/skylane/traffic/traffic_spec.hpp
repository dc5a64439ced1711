#pragma once
// Scenario parameters that the traffic layer consumes: the fleet to generate, the UAV model, the
// separation standard, the echelon policy, avoidance and moving obstacles. SI units, ENU metres.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"

namespace skylane::traffic {

struct Region {  // axis-aligned ENU rectangle; empty means "the whole area"
  double min_e_m = 0, min_n_m = 0, max_e_m = 0, max_n_m = 0;
  bool empty() const { return !(max_e_m > min_e_m && max_n_m > min_n_m); }
};

enum class DepartureProcess : std::uint8_t { kUniform, kPoisson };

struct FleetSpec {
  int count = 200;
  std::uint64_t seed = 1;        // fleet stream seed (derived from the scenario's seed
                                 // unless given)
  Region spawn_region;           // origins drawn here
  Region destination_region;     // destinations drawn here
  double departure_start_s = 0;  // departure window [start, end]
  double departure_end_s = 600;
  DepartureProcess departures = DepartureProcess::kUniform;
  double cruise_speed_min_mps = 8;
  double cruise_speed_max_mps = 15;
  double min_trip_m = 500;
  std::string planner = "lining-smoothed";  // one of the planner names of planner/
};

struct UavModel {
  double radius_m = 0.5;
  double mass_kg = 2.0;
  double max_speed_mps = 20.0;
  double max_accel_mps2 = 4.0;
  double max_climb_mps = 5.0;
  double max_descent_mps = 3.0;
  double max_path_pitch_rad = 0.5235987755982988;  // 30 degrees
  double acceptance_radius_m = 1.5;                // waypoint popped within this, [1, 2]
};

struct SeparationSpec {
  double rpz_m = 32.0;  // horizontal protected-zone radius
  double hpz_m = 7.62;  // vertical half-height (25 ft)
  double lookahead_s = 20.0;
  double interval_s = 0.0;    // detection interval; 0 = every tick
  double hysteresis_s = 5.0;  // re-onset within this continues the same event
};

enum class EchelonPolicy : std::uint8_t { kSingle, kHeading, kLength, kConflictAware };

enum class AvoidanceMode : std::uint8_t { kNone, kCircular };

struct AvoidanceSpec {
  AvoidanceMode mode = AvoidanceMode::kCircular;
  double margin_m = 5.0;  // added to R_obs + R_uav
};

// A moving obstacle declared in the scenario: straight-line (velocity) or circular track.
struct MovingObstacleSpec {
  std::string id;
  double radius_m = 10;
  Eigen::Vector3d start_m{0, 0, 80};      // ENU position at t = 0 (straight) or circle centre
  Eigen::Vector3d velocity_mps{0, 0, 0};  // straight-line motion
  double circle_radius_m = 0;             // > 0: circular track around start_m
  double angular_rate_rps = 0;            // circular track rate, signed (counter-clockwise > 0)
  planner::TimeWindow active;
};

}  // namespace skylane::traffic
