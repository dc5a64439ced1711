#pragma once
// Echelon (altitude layer) assignment for a fleet, one index per flight, deterministic:
//   single          every flight in one layer (the baseline)
//   heading         by track-angle sector, as in TU Delft's Metropolis layered airspace
//   length          by trip-length quantile: shorter trips in lower layers (the paper's ordering)
//   conflict-aware  flights in departure order, each in the layer whose already-assigned 4D
//                   trajectories give it the fewest predicted conflicts; ties to the lowest layer.
//                   With EchelonOptions::window_s > 0 the cost is the pair (conflicts at the same
//                   instant, conflicts within the window: meetings within rpz at times up to
//                   window_s apart), compared in that order, so the window only parts layers the
//                   same-instant count ties; with EchelonOptions::layers given, both counts also
//                   take in the climb and descent columns through the lower layers.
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

// The conflict window `skylane run` uses for conflict-aware echelons (s); see EchelonOptions.
// On random-fleet-medium it cuts the aborts from 11 to 2 and the LoS from 872 to 373
// (docs/traffic.md).
inline constexpr double kConflictWindow_s = 60.0;

struct EchelonOptions {
  int single_layer = 0;  // kSingle: the layer used
  double rpz_m = 32.0;   // kConflictAware: horizontal separation that makes a conflict
  // kConflictAware, the airspace model (the defaults give the plain same-instant count with every
  // flight in its layer from departure to arrival):
  //  - window_s (>= 0): two planned positions within rpz_m at times up to window_s apart are a
  //    conflict of the second count, which breaks ties of the same-instant count. Flown times
  //    drift from the plan (climb, detours round buildings, avoidance), so a same-instant test
  //    sees a crossing 10 s apart as free when in the air it is not; and most layers tie at 0
  //    same-instant conflicts, which sent those flights to the lowest layer;
  //  - layers (one per echelon, or empty): the flight climbs vertically at its origin at
  //    climb_mps to the middle of its layer, cruises, then descends at descent_mps; its columns
  //    cross every lower layer (within hpz_m of that layer's middle) and count against what flies
  //    there, and the cruise starts after the climb (not used by `skylane run`: measured worse).
  double window_s = 0;
  std::vector<planner::Echelon> layers;
  double climb_mps = 5.0;
  double descent_mps = 3.0;
  double hpz_m = 7.62;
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
// ... at times at most window_s apart: is there a(t), b(u) with |t - u| <= window_s and
// |a(t) - b(u)| < rpz_m? Exact (a convex quadratic minimised over each pair of pieces); window_s 0
// is the same-instant test above.
bool predicted_conflict(const Trajectory4d& a, const Trajectory4d& b, double rpz_m,
                        double window_s);
// A point held from t0_s to t1_s (a climb or descent column seen from one layer).
Trajectory4d make_column(const Eigen::Vector2d& at_m, double t0_s, double t1_s);

double track_angle_rad(const EchelonInput& f);  // origin -> destination, clockwise from north
double trip_length_m(const EchelonInput& f);    // along the track (horizontal)

// One echelon index in [0, n_echelons) per flight; n_echelons >= 1.
std::vector<int> assign_echelons(EchelonPolicy policy, std::span<const EchelonInput> flights,
                                 int n_echelons, const EchelonOptions& opt = {});

}  // namespace skylane::traffic
