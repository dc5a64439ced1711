#pragma once
// The traffic layer that `skylane run` and `skylane serve` fly (see traffic_layer.hpp): conflict
// detection and events, circular avoidance of other UAVs and of the scenario's moving obstacles,
// contacts with those obstacles, rejoining the route after a manoeuvre, hold and replan.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "skylane/sim/traffic_layer.hpp"
#include "skylane/traffic/avoidance.hpp"
#include "skylane/traffic/traffic_spec.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::sim {

struct TrafficConfig {
  traffic::SeparationSpec sep;
  traffic::AvoidanceSpec avoid;
  traffic::AvoidanceParams params;
  double uav_radius_m = 0.5;
  std::int64_t detect_every_ticks = 1;
  int threads = 1;  // conflict detection workers (the output does not depend on it)
  // Workers to share instead (Simulation::pool(), not owned; `threads` is then ignored).
  traffic::WorkerPool* pool = nullptr;
  double hold_replan_s = 10.0;   // a UAV holding this long gets a new route from where it is
  double max_avoid_s = 60.0;     // a manoeuvre lasting longer is abandoned: back to the route
  double max_accel_mps2 = 4.0;   // UavModel::max_accel_mps2
  double max_climb_mps = 3.0;    // UavModel::max_climb_mps (ground holds: the climb's duration)
  double max_descent_mps = 3.0;  // UavModel::max_descent_mps (landing holds: the descent's)
  // Right of way: a holder blocked by a UAV that outranks it (earlier scheduled departure, then
  // lower id), by a moving obstacle or by an external drone changes layer after this long (s).
  double yield_after_s = 3.0;
  // A blocked episode (holds less than 30 s apart) lasting this long ends the flight: ABORTED,
  // reason hold-limit (s).
  double max_hold_s = 180.0;
  // A flight in the layers whose remaining route has not shrunk by 50 m for this long is jammed
  // (s): it hovers and changes layer; if no layer takes it within jam_try_s it flies on, and is
  // looked at again after another no_progress_s. 0: off. On random-fleet-medium (session 4) 180 s
  // halves the timeouts (20 -> 10) with 0 crashes; 120 s cut them to 8 but brought 2 UAV-UAV
  // collisions (4 crashed).
  double no_progress_s = 180.0;
  double jam_try_s = 10.0;
  // A departure is held on the ground at most this long past its scheduled time (s).
  double max_ground_hold_s = 300.0;
  // A landing is held at the top of its descent column at most this long (s) while the column
  // below is in conflict with other traffic; then it descends.
  double max_landing_hold_s = 60.0;
  // A climb is held in its column (a hover) at most this long (s) from the flight's first climb
  // hold while the way up is in conflict with other traffic; then it climbs. 0: no climb holds.
  double max_climb_hold_s = 60.0;
  std::string planner_name;
};

// The traffic layer's parameters from the scenario (run and serve alike).
TrafficConfig traffic_config(const Scenario& sc);

class TrafficHook final : public TrafficLayer {
 public:
  // air (and the obstacles) must outlive the hook. flights: ids registered so far; cruise_mps by
  // id, their cruise speeds.
  TrafficHook(const TrafficConfig& cfg, const planner::Airspace& air,
              std::span<const traffic::MovingObstacleSpec> obstacles, std::size_t flights,
              std::span<const double> cruise_mps);
  ~TrafficHook() override;

  void on_tick(const TickView& v, Simulation& sim) override;
  void finish(double t_s) override;
  void set_cruise(UavId id, double cruise_mps) override;
  const traffic::EventTracker& tracker() const override;

  // The all-zones airspace (outliving the hook) and the zone switch times, when zones have
  // windows: manoeuvres near a switch and replans keep clear of every zone.
  void set_zone_schedule(const planner::Airspace* all, std::vector<double> changes);
  std::uint64_t replans() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skylane::sim
