#pragma once
// Landing on moving targets (the paper's final use case), as a tick hook beside the traffic hook:
//   - every tick the targets move (traffic::MovingTargetSpec::position at the tick's end time);
//   - a flight bound for a target cruises on a route planned by the scenario's RoutePlanner to the
//     target's predicted position (where the target will be when the UAV gets there, from
//     traffic::intercept_time); it replans from where it is every replan_interval_s, or sooner
//     once that prediction has moved replan_distance_m from the route's end (checked once a
//     second; CRUISE only, never while AVOIDING);
//   - within the turn radius (cruise^2 / max_accel) of the target, or at the route's end, the
//     final approach begins: every tick a kApproach command moves the route's end (now the next
//     waypoint) with the target and flies traffic::approach_velocity (track at the cruise
//     altitude, descend once within two acceptance radii); the controller lands it (LANDED) only
//     within the acceptance radius of the moving target. A target that gets more than two turn
//     radii away sends the flight back to a replanned route.
//   - one flight at a time descends onto a target: the first to begin its final approach holds the
//     target until it has landed (or left the air, or gone back to a route); the others bound
//     for it wait their turn on a ring standoff_m from it (traffic::ring_velocity, at their
//     cruise altitude; a hover where that way is not free of buildings and zones), each at its
//     own place, standoff_m from every other waiter's (traffic::ring_slots: the first keeps its
//     side, the others take the nearest free places, a wider ring when one is full), then
//     approach in the order they began waiting.
// Deterministic: slots in order, the planner single-threaded, commands applied at tick boundaries.
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/simulation.hpp"
#include "skylane/traffic/moving_target.hpp"

namespace skylane::sim {

struct MovingTargetConfig {
  traffic::TargetTrackingSpec tracking;
  traffic::ApproachParams approach;  // cruise_mps is taken per flight
  std::string planner_name = "lining-smoothed";
  planner::RoutePlannerOptions planner_options;
  // A flight waiting for another one to land on its target keeps this far from the target
  // horizontally (m): the protected zone's radius plus the avoidance margin (rpz + margin_m),
  // so the one descending through the layers below never meets it.
  double standoff_m = 37.0;
  double max_accel_mps2 = 4.0;  // UavModel::max_accel_mps2: the waiters' stopping distance
};

// Where a flight departing from origin_m at departure_s should plan to land: the target's
// position when a UAV climbing for climb_s then cruising at cruise_mps in a straight line reaches
// it (traffic::intercept_time).
Eigen::Vector2d initial_destination(const traffic::MovingTargetSpec& target,
                                    const Eigen::Vector2d& origin_m, double departure_s,
                                    double cruise_mps, double climb_s);

class MovingTargetHook final : public TickHook {
 public:
  // The airspace and the targets must outlive the hook.
  MovingTargetHook(const planner::Airspace& air, std::span<const traffic::MovingTargetSpec> targets,
                   const MovingTargetConfig& config);

  // Binds flight `id` (already registered in the simulation) to targets[target], flown at cruise.
  void bind(UavId id, std::size_t target, double cruise_mps);

  void on_tick(const TickView& v, Simulation& sim) override;

  // Target positions at the end of the last tick (m, ENU), by target index.
  const std::vector<Eigen::Vector2d>& target_positions() const { return pos_m_; }
  // Every bound flight, by id, from the simulation's records (call after the run).
  std::vector<TargetLanding> landings(const Simulation& sim) const;
  std::uint64_t replans() const { return replans_; }

 private:
  enum class Mode : std::uint8_t { kRoute, kApproach };
  struct Track {
    int target = -1;
    double cruise_mps = 10;
    Mode mode = Mode::kRoute;
    double last_replan_s = -std::numeric_limits<double>::infinity();
    double next_check_s = 0;
    double detour = 1;  // cruise length of the last route / straight distance (>= 1)
    double hold_alt_m = 0;
    double ground_z_m = 0;
    std::uint32_t replans = 0;
  };

  void replan(const TickView& v, std::size_t s, Simulation& sim, Track& tr);
  void begin_approach(const TickView& v, std::size_t s, Simulation& sim, Track& tr);
  // Frees the targets whose lander has landed, left the air or gone back to a route, and hands
  // each to its first waiter.
  void release_landers(const Simulation& sim);
  // Gives each target's waiters their places on the rings round it (traffic::ring_slots, in the
  // order they began waiting, standoff_m apart).
  void place_waiters(const Simulation& sim);
  // Does the level way from p_m along vel_mps (its stopping distance plus 3 m, at least one
  // second of it) stay in free cells of the echelon's grid?
  bool way_free(const Eigen::Vector3d& p_m, const Eigen::Vector3d& vel_mps, int echelon,
                double t_s) const;

  const planner::Airspace& air_;
  std::span<const traffic::MovingTargetSpec> targets_;
  MovingTargetConfig cfg_;
  planner::RoutePlanner planner_;
  std::vector<Track> tracks_;  // by id
  std::vector<Eigen::Vector2d> pos_m_;
  // By target: the flight descending onto it (kNoLander: none), and those waiting their turn in
  // the order they began to.
  std::vector<UavId> lander_;
  std::vector<std::vector<UavId>> waiting_;
  // By id: a waiter's place on the rings round its target this tick (place_waiters).
  std::vector<traffic::RingSlot> slot_;
  std::vector<double> bearings_;  // scratch
  static constexpr UavId kNoLander = ~UavId{0};
  std::uint64_t replans_ = 0;
};

}  // namespace skylane::sim
