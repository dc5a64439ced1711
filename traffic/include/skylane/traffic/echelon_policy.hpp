#pragma once
// Echelon (altitude layer) assignment for a fleet, one index per flight, deterministic:
//   single          every flight in one layer (the baseline)
//   heading         by track-angle sector, as in TU Delft's Metropolis layered airspace
//   length          by trip-length quantile: shorter trips in lower layers (the paper's ordering)
//   conflict-aware  flights in departure order, each in the layer whose already-assigned 4D
//                   trajectories give it the fewest predicted conflicts; ties to the lowest layer
// ENU metres, seconds; track angle clockwise from north in [0, 2 pi).
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::traffic {

struct EchelonInput {
  Eigen::Vector3d origin_m{0, 0, 0};
  Eigen::Vector3d destination_m{0, 0, 0};
  double departure_s = 0;
  double speed_mps = 10;                 // cruise ground speed, > 0
  std::vector<Eigen::Vector2d> track_m;  // planned 2D track origin..destination; empty: straight
};

struct EchelonOptions {
  int single_layer = 0;  // kSingle: the layer used
  double rpz_m = 32.0;   // kConflictAware: horizontal separation that makes a conflict
};

// A planned 4D trajectory: piecewise-linear horizontal position over time, flown at constant
// speed along the track from the departure time (climb and descent are not modelled: every
// flight is assumed in its layer from departure to arrival).
struct Trajectory4d {
  std::vector<double> t_s;                 // (k) breakpoint times, increasing
  std::vector<Eigen::Vector2d> pos_m;      // (k) positions at the breakpoints
  Eigen::Vector2d lo_m{0, 0}, hi_m{0, 0};  // bounding box
  double start_s() const { return t_s.front(); }
  double end_s() const { return t_s.back(); }
};
Trajectory4d make_trajectory(const EchelonInput& f);
// Do the two trajectories come within rpz_m of each other at the same time (both airborne)?
bool predicted_conflict(const Trajectory4d& a, const Trajectory4d& b, double rpz_m);

double track_angle_rad(const EchelonInput& f);  // origin -> destination, clockwise from north
double trip_length_m(const EchelonInput& f);    // along the track (horizontal)

// One echelon index in [0, n_echelons) per flight; n_echelons >= 1.
std::vector<int> assign_echelons(EchelonPolicy policy, std::span<const EchelonInput> flights,
                                 int n_echelons, const EchelonOptions& opt = {});

}  // namespace skylane::traffic
