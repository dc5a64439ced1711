#pragma once
// The step loop. Fixed dt, integer tick; every tick, in this order:
//   1. queued commands whose tick has come, by (tick, sequence number);
//   2. departures due this tick, by (departure tick, id): a slot, a Bullet body, phase TAKEOFF;
//   3. the controller (waypoint stack, phases, thrust); touchdowns leave the air;
//   4. one Bullet step (dynamics) and the exact contact tests; every contact is a collision
//      event and its UAVs are CRASHED and leave the air;
//   5. hooks of stage kTraffic (conflict detection, avoidance: they read the TickView spans and
//      queue commands, applied at the start of the next tick), then kSafety, then kMetrics, each
//      stage in registration order;
//   6. the run checksum folds the quantised state of every slot (id, phase, mm, mm/s).
// Nothing here depends on the thread count: the controller and the per-body loops run on
// SimConfig::threads in fixed contiguous shares of slots, everything else is serial.
//
// Usage (what `skylane run` does):
//   Simulation sim(make_sim_config(scenario), scenario.airspace.buildings);
//   for (each planned route) sim.add_flight({route.waypoints_m, departure_s, speed, echelon, ...});
//   sim.add_hook(HookStage::kTraffic, &detector_hook);
//   install_stop_handler();
//   RunOutcome out = sim.run(scenario.sim.duration_s, &stop_flag());
//   RunReport report = make_report(sim, out, ...);  write_report_atomic(path, report);
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/sim/checksum.hpp"
#include "skylane/sim/controller.hpp"
#include "skylane/sim/dynamics.hpp"
#include "skylane/sim/world.hpp"
#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::sim {

struct Scenario;

struct SimConfig {
  double dt_s = 0.1;
  UavParams uav;
  Eigen::Vector3d wind_mps{0, 0, 0};
  double gravity_mps2 = 9.80665;
  double gps_sigma_h_m = 0;
  double gps_sigma_v_m = 0;
  std::uint64_t seed = 1;
  // A UAV leaving this area (horizontally, or above max_alt_m + 50 m) is ABORTED (left-area).
  std::optional<planner::Area> area;
  // Threads for the controller and the per-body force and state loops (>= 1). The results are
  // bit-identical whatever the count (each share of slots is independent, merged in slot order).
  int threads = 1;
};

// The run parameters of a scenario: dt, UAV model, wind, GPS error, seed, area.
SimConfig make_sim_config(const Scenario& scenario);
UavParams make_uav_params(const traffic::UavModel& model);

// One flight to fly. Ids are given in registration order (0, 1, ...).
struct FlightSpec {
  std::vector<Eigen::Vector3d> waypoints_m;  // ENU, [0] origin on the ground ... [n-1] destination
  double departure_s = 0;
  double cruise_speed_mps = 10;
  int echelon = -1;
  double planned_length_m = -1;  // < 0: the Euclidean length of waypoints_m
  bool external = false;         // state comes from kSetState commands, not the controller
};

// The fate of one flight (indexed by id).
struct FlightRecord {
  Phase phase = Phase::kWaiting;
  AbortReason reason = AbortReason::kNone;
  int echelon = -1;
  double scheduled_departure_s = 0;
  double departure_s = -1;  // actual (tick time of spawn); < 0 not departed
  double end_s = -1;        // landing, crash or abort time; < 0 still flying / waiting
  double planned_length_m = 0;
  double nominal_time_s = 0;  // flying the route at the speed limits of each leg, no waiting
  double flown_m = 0;
  Eigen::Vector3d end_pos_m{0, 0, 0};
  std::uint32_t avoid_ticks = 0;  // ticks spent AVOIDING
  bool external = false;          // FlightSpec::external
};

enum class CommandKind : std::uint8_t {
  kAvoid,     // enter AVOIDING with velocity `vec` (m/s, ENU); again to update it
  kHold,      // AVOIDING with zero velocity (hover in place); on a WAITING flight due to depart
              // by this tick: held on the ground, its departure moves to the next tick
  kRelease,   // leave AVOIDING, resume the route at the current waypoint
  kSetRoute,  // replace the remaining route: fly `route` from its first waypoint (replanning)
  kAbort,     // ABORTED with `reason`; leaves the air where it is
  kSetState,  // external UAV: position `vec`, velocity `vec2` (telemetry)
  kLand,      // external UAV: LANDED
  kCrash,     // CRASHED by a contact the engine does not model (a moving obstacle): recorded as a
              // collision event of kind `contact` with `other`, at position `vec`
  kApproach,  // final approach onto a moving destination: the route's last waypoint moves to
              // `vec` and becomes the next one (phase LANDING unless AVOIDING), the UAV flies
              // velocity `vec2` (m/s, ENU) and lands (LANDED) only within the acceptance radius
              // of that waypoint; kSetRoute ends it
};

struct Command {
  std::int64_t tick = 0;  // applied at the start of this tick (clamped to the next tick)
  std::uint64_t seq = 0;  // set by Simulation::queue: the tie-breaker within a tick
  UavId id = 0;
  CommandKind kind = CommandKind::kAvoid;
  Eigen::Vector3d vec{0, 0, 0};
  Eigen::Vector3d vec2{0, 0, 0};
  AbortReason reason = AbortReason::kCommanded;
  std::vector<Eigen::Vector3d> route;
  ContactKind contact = ContactKind::kObstacle;  // kCrash
  std::uint32_t other = 0;                       // kCrash: obstacle index
  std::int32_t echelon = -1;  // kSetRoute: the layer the new route flies in (-1: unchanged)
};

// A command without a route (all kinds but kSetRoute), for Simulation::queue.
inline Command make_command(std::int64_t tick, UavId id, CommandKind kind,
                            const Eigen::Vector3d& vec = Eigen::Vector3d::Zero(),
                            const Eigen::Vector3d& vec2 = Eigen::Vector3d::Zero()) {
  Command c;
  c.tick = tick;
  c.id = id;
  c.kind = kind;
  c.vec = vec;
  c.vec2 = vec2;
  return c;
}

// A kSetRoute replanning a flying UAV at `from_m` onto `planned_m`, a route the planner made from
// the ground point below it: the UAV flies from where it is onto the new cruise (planned_m[1]
// on), so the planned climb column is skipped.
inline Command make_replan_command(std::int64_t tick, UavId id, const Eigen::Vector3d& from_m,
                                   std::span<const Eigen::Vector3d> planned_m) {
  Command c;
  c.tick = tick;
  c.id = id;
  c.kind = CommandKind::kSetRoute;
  c.route = {from_m, from_m};
  if (planned_m.size() > 1) c.route.insert(c.route.end(), planned_m.begin() + 1, planned_m.end());
  return c;
}

struct CollisionEvent {
  std::int64_t tick = 0;
  double t_s = 0;
  UavId uav = 0;
  ContactKind kind = ContactKind::kBuilding;
  std::uint32_t other = 0;  // kUav: the other id; kBuilding: building index; kObstacle: obstacle
  Eigen::Vector3d where_m{0, 0, 0};
  Phase phase_uav = Phase::kCruise;    // phases just before the crash
  Phase phase_other = Phase::kCruise;  // kUav only
};

// What hooks see: spans over the dense slots, valid during the call only.
struct TickView {
  std::int64_t tick = 0;
  double t_s = 0;  // time at the end of this tick's step
  double dt_s = 0;
  std::span<const UavId> ids;                  // (n)
  std::span<const Eigen::Vector3d> pos_m;      // (n x 3)
  std::span<const Eigen::Vector3d> vel_mps;    // (n x 3)
  std::span<const Phase> phase;                // (n)
  std::span<const std::int32_t> echelon;       // (n)
  std::span<const std::uint32_t> waypoint;     // (n) next waypoint index
  std::span<const CollisionEvent> collisions;  // this tick's collision events
};

enum class HookStage : std::uint8_t { kTraffic, kSafety, kMetrics };

class Simulation;

// The traffic layer, the safety monitor and the metrics plug in here.
class TickHook {
 public:
  virtual ~TickHook() = default;
  // Queue commands through sim.queue(); they apply at the start of the next tick.
  virtual void on_tick(const TickView& view, Simulation& sim) = 0;
};

struct RunOutcome {
  std::int64_t ticks = 0;    // ticks stepped by this call
  bool interrupted = false;  // stopped by the stop flag
  bool finished = false;     // every flight reached a final phase
  double wall_s = 0;         // wall time of the stepping (not deterministic; report only)
};

class Simulation {
 public:
  Simulation(const SimConfig& config, std::span<const planner::Building> buildings);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // Registers a flight; returns its id. A route of fewer than two waypoints is ABORTED (no-route)
  // at once and counted.
  UavId add_flight(const FlightSpec& flight);
  void add_hook(HookStage stage, TickHook* hook);  // not owned; must outlive the run
  // Queues a command (thread-compatible, not thread-safe); returns its sequence number.
  std::uint64_t queue(Command command);

  void step();  // one tick
  // Steps until the time reaches until_s, every flight is final, or *stop becomes true (checked
  // at each tick boundary).
  RunOutcome run(double until_s, const std::atomic<bool>* stop = nullptr);
  // Ends the run: every flight still airborne is ABORTED (timeout) where it is; waiting ones
  // stay WAITING. Idempotent.
  void finish();

  std::int64_t tick() const { return tick_; }
  double time_s() const { return static_cast<double>(tick_) * config_.dt_s; }
  bool all_final() const;
  const SimConfig& config() const { return config_; }
  const World& world() const { return world_; }
  const std::vector<FlightRecord>& records() const { return records_; }
  const std::vector<CollisionEvent>& collisions() const { return collisions_; }
  const std::vector<Eigen::Vector3d>& route(UavId id) const { return routes_[id]; }
  std::uint64_t checksum() const { return checksum_.value(); }
  std::size_t airborne() const { return world_.size(); }
  std::size_t flight_count() const { return records_.size(); }
  Phase phase(UavId id) const;
  const Dynamics& dynamics() const { return *dynamics_; }
  // The step's workers (null with SimConfig::threads <= 1), for the hooks' own parallel stages
  // (GridOptions::pool, TrafficConfig::pool): one pool per run. Hooks run on the stepping thread
  // after the step's own parallel loops, so the pool is never used by two stages at once.
  traffic::WorkerPool* pool() const { return pool_.get(); }

 private:
  void apply_commands();
  void apply_to_waiting(Command& c);
  std::pair<double, double> measure(std::span<const Eigen::Vector3d> route,
                                    double cruise_mps) const;
  void depart();
  void leave(std::uint32_t slot, Phase final_phase, AbortReason reason, double t_s);
  void leave_ids(std::vector<UavId>& ids, Phase final_phase, AbortReason reason, double t_s);
  TickView view() const;

  SimConfig config_;
  World world_;
  std::unique_ptr<Dynamics> dynamics_;
  Controller controller_;
  std::unique_ptr<traffic::WorkerPool> pool_;            // SimConfig::threads > 1 only
  std::vector<std::vector<Eigen::Vector3d>> routes_;     // by id
  std::vector<FlightRecord> records_;                    // by id
  std::vector<double> spec_speed_;                       // by id: cruise speed
  std::vector<bool> spec_external_;                      // by id
  std::vector<std::pair<std::int64_t, UavId>> pending_;  // departures, sorted descending (pop back)
  bool pending_sorted_ = true;
  std::vector<Command> commands_;
  std::uint64_t next_seq_ = 0;
  std::vector<std::pair<HookStage, TickHook*>> hooks_;
  std::vector<CollisionEvent> collisions_;
  std::size_t tick_collisions_begin_ = 0;
  Checksum checksum_;
  std::int64_t tick_ = 0;
  // Scratch, reused every tick.
  ControllerEvents events_;
  std::vector<Contact> contacts_;
  std::vector<UavId> leaving_;
  std::vector<Command> due_;
};

}  // namespace skylane::sim
