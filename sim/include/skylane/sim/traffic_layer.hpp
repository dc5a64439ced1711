#pragma once
// The traffic layer of a run as one kTraffic hook: conflict detection and its events, circular
// avoidance of other UAVs and of the scenario's moving obstacles, contacts with those obstacles,
// hold-and-replan when a manoeuvre is stuck. `skylane run` and `skylane serve` fly the same one.
//
// External UAVs (kFlagExternal: telemetry, LOST ones included) are threats wherever they are and
// whatever their phase, seen at the position and velocity the server last set (kSetState); they
// are never steered: the simulated UAVs avoid them, as they would an uncooperative obstacle.
#include <memory>
#include <span>

#include "skylane/sim/simulation.hpp"
#include "skylane/traffic/event_tracker.hpp"

namespace skylane::planner {
class Airspace;
}

namespace skylane::sim {

struct Scenario;

class TrafficLayer : public TickHook {
 public:
  // The conflict, LoS and collision events and counts (a DdsPublisher may watch it).
  virtual const traffic::EventTracker& tracker() const = 0;
  // A flight registered after the layer was made (serve: spawn, telemetry): its cruise speed
  // (m/s), which avoidance flies its circles at. Ids without one fly at the model's max speed.
  virtual void set_cruise(UavId id, double cruise_mps) = 0;
  // Closes the open events at t_s (end of the run).
  virtual void finish(double t_s) = 0;
};

// The layer for `scenario` (separation, avoidance, UAV model, moving obstacles, planner) over
// `air`, which must outlive it; zone changes made to `air` later (zone-add) are seen from the
// next tick on. cruise_mps: by id, the flights registered so far.
std::unique_ptr<TrafficLayer> make_traffic_layer(const Scenario& scenario,
                                                 const planner::Airspace& air,
                                                 std::span<const double> cruise_mps);

}  // namespace skylane::sim
