#pragma once
// The flight controller: follows the route's waypoint stack (the paper's scheme: the next
// waypoint is popped once the UAV is within the acceptance radius), turns the wanted velocity
// into a thrust force for the dynamics, and moves the UAV through its phases
//   TAKEOFF (next waypoint index <= 1: the vertical climb) -> CRUISE -> LANDING (the last
//   waypoint is next) -> LANDED (within the acceptance radius horizontally and less than one
//   UAV radius above the destination);
// AVOIDING flies the externally commanded velocity instead of the route until released; so does a
// UAV on the final approach onto a moving destination (kFlagApproach), whose route's last
// waypoint the approach moves with the target every tick.
//
// Limits: the wanted velocity never exceeds the max speed (3D), the cruise speed (horizontal),
// the climb and descent rates; each tick the velocity loop moves the horizontal velocity along a
// straight line towards the wanted one and the vertical monotonically towards it, so the true
// velocity stays in the same limits up to the disturbance the observer has not yet cancelled.
// The commanded acceleration is clamped to max_accel, the vertical served first. The wanted
// velocity points at a carrot on the current leg (cross-track guidance: the UAV flies the leg the
// planner checked, not a chord that cuts the corner), at a speed that can still brake, at half
// the max acceleration, to the corner speed of every waypoint ahead within braking reach (a turn
// at 0.6 a_max on an arc that cuts the corner by at most half the acceptance radius; zero at the
// destination, so it lands inside the acceptance radius). At a cruise corner the carrot moves onto
// the outgoing leg a lead distance before the corner (turn_leg), so the turn is flown inside it.
//
// Thrust = m (a_cmd + g z) - drag(v, no wind) - m d_hat, where d_hat is a disturbance observer's
// low-passed estimate of the unexplained acceleration (wind, drag error): the controller does not
// know the wind, it compensates what it measures.
//
// GPS error model (optional): the controller sees pos + e, with e a first-order Gauss-Markov
// process per axis (time constant gps_tau_s, stationary sigma h / v), drawn from a counter-based
// generator keyed by (seed, UAV id, tick, axis): independent of slot order and thread count.
// Velocity is seen true (GNSS Doppler and the IMU are far better than position).
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "skylane/sim/world.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::sim {

struct ControllerConfig {
  double dt_s = 0.1;
  double gravity_mps2 = 9.80665;
  double gps_sigma_h_m = 0;  // 0: no GPS error
  double gps_sigma_v_m = 0;
  double gps_tau_s = 30;  // correlation time of the GPS error
  std::uint64_t gps_seed = 1;
};

// What the controller reports back for one tick.
struct ControllerEvents {
  std::vector<UavId> landed;  // ids that touched down this tick (phase now kLanded)
  std::vector<UavId> popped;  // ids that popped a waypoint this tick (one entry per pop)
};

// std::remainder(x, 6.283185307179586) bit for bit (the turn between two headings wrapped into
// [-pi, pi]), without the library call for |x| <= 2 pi, the controller's case. Exposed for tests.
double wrap_turn_rad(double x);

// The attitude bookkeeping of a slot (published with its state), from its last attitude
// updates (World::track_mps): the track angle (ENU, 0 = east, counter-clockwise), the bank of a
// coordinated turn at the turn rate between the last two updates, and d(bank)/dt; all 0 before
// the first update. The same values a controller computing them every tick would hold.
struct Attitude {
  double heading_rad = 0;
  double bank_rad = 0;
  double roll_rate_rps = 0;
};
Attitude attitude(const World& w, std::uint32_t slot, double dt_s, double gravity_mps2);

class Controller {
 public:
  Controller(const UavParams& params, const ControllerConfig& config);

  // One tick for every non-external slot: GPS error, waypoint pops, phase changes, the wanted
  // velocity and w.thrust_N. routes_m is indexed by UAV id (the route each UAV flies).
  // With a pool, the slots are split into pool->size() contiguous shares flown in parallel (each
  // slot's update reads and writes only its own slot) and the shares' events are appended in
  // slot order: the result is bit-identical to the serial one.
  void update(World& w, std::span<const std::vector<Eigen::Vector3d>> routes_m, std::int64_t tick,
              ControllerEvents& events, traffic::WorkerPool* pool = nullptr);

  // The wanted velocity towards `target` from `pos`, for a leg whose end has the corner speed
  // `end_speed_mps`, within the UAV's limits and the cruise speed. Pure; exposed for tests.
  Eigen::Vector3d wanted_velocity(const Eigen::Vector3d& pos_m, const Eigen::Vector3d& target_m,
                                  double cruise_mps, double end_speed_mps) const;

  // Largest speed along unit direction u allowed by max speed, cruise (horizontal), climb and
  // descent rates.
  double speed_limit(const Eigen::Vector3d& u, double cruise_mps) const;

  // The velocity clamped into the same limits (used for commanded AVOIDING velocities).
  Eigen::Vector3d clamp_velocity(const Eigen::Vector3d& v_mps, double cruise_mps) const;

  // The phase implied by the next waypoint index on a route of n waypoints.
  static Phase route_phase(std::uint32_t next_waypoint, std::size_t n);

  const UavParams& params() const { return params_; }

  // The route of `id` was replaced or changed in place (a waypoint moved): what update()
  // memoised about it (corner speeds, leg lengths, the turn geometry of the next corner) is
  // dropped, and its memory freed. Simulation calls it wherever it writes a route and when a
  // flight leaves the air. A route found at another address or with another size, or flown at
  // another cruise speed, is also noticed without it; a waypoint changed in place is not.
  void route_changed(UavId id);

  // Share of the max acceleration a corner's turn may use (the rest: braking, tracking errors).
  static constexpr double kLateralShare = 0.6;

  // The speed through waypoint k of a route: limited by the legs' speed limits and by the turn
  // (sqrt(a_lat r) on the largest arc that fits the corner and cuts it by at most half the
  // acceptance radius); 0 at the destination. Repeated waypoints are skipped. Pure; exposed for
  // tests.
  double corner_speed(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                      double cruise_mps) const;
  // The largest speed from pos_m (heading for waypoint k) that can still brake, at half the max
  // acceleration b, to the corner speed of every waypoint ahead, at most limit_mps; b / gain less
  // (the velocity loop's lag while braking), never below the corner speed.
  double approach_speed(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                        const Eigen::Vector3d& pos_m, double cruise_mps, double limit_mps) const;
  // Turn anticipation: the index of the waypoint after cruise corner k (repeats skipped) once
  // the UAV, on the incoming leg (within two acceptance radii of it) and moving at vel_mps, is
  // within the lead distance of k along it, where the turn onto the leg out of k must begin: at
  // v = min(speed, corner speed), the turn radius v^2 / (kLateralShare a_max) times
  // tan(theta / 2), theta the corner's turn angle (at most 120 degrees), plus the velocity loop's
  // lag v / gain; else 0.
  std::size_t turn_leg(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                       const Eigen::Vector3d& pos_m, const Eigen::Vector3d& vel_mps,
                       double cruise_mps) const;
  // The wanted velocity on the route: towards a point on the leg into waypoint k (cross-track
  // guidance), or on the leg out of it once turn_leg says the turn begins, at approach_speed.
  Eigen::Vector3d track_velocity(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                                 const Eigen::Vector3d& pos_m, const Eigen::Vector3d& vel_mps,
                                 double cruise_mps) const;

 private:
  // What the route alone decides, memoised per flight (by id) as update() first needs it: each
  // waypoint's corner speed at the flight's cruise speed and the length of the leg into it
  // (NaN: not yet computed), and the turn geometry of the corner last approached. Each value
  // comes from the same code as the pure functions above, so the memoised step is bit-identical
  // to recomputing everything every tick. Written only by the share that flies the id's slot.
  struct WaypointMemo {
    double corner_mps;
    double leg_in_m;          // length of the leg into the waypoint (from the one before)
    Eigen::Vector3d dir_in;   // that leg divided by its length (filled with leg_in_m)
  };
  struct TurnGeometry {   // of cruise corner k, from turn_leg's route-only part
    std::uint32_t a = 0;  // first index of the incoming leg's end point's run of repeats
    std::uint32_t b = 0;  // the waypoint after the corner (repeats skipped); 0: no turn to lead
    double l_in_m = 0;    // length of the incoming leg
    double tan_lead = 0;  // tan(min(theta / 2, 60 degrees)), theta the turn angle
    Eigen::Vector3d u_in = Eigen::Vector3d::Zero();  // the incoming leg divided by l_in_m
  };
  struct RouteMemo {
    const Eigen::Vector3d* data = nullptr;  // the route the memo is of (address and size)
    std::size_t n = 0;
    double cruise_mps = 0;
    std::vector<WaypointMemo> wp;  // (n)
    std::uint32_t turn_k = kNoTurn;
    TurnGeometry turn;
  };
  static constexpr std::uint32_t kNoTurn = 0xffffffffu;
  static TurnGeometry turn_geometry(std::span<const Eigen::Vector3d> route, std::uint32_t k);
  // The route facts the guidance reads: computed on each call (DirectFacts, the pure public
  // functions) or memoised (MemoFacts, update()); the guidance itself is written once, below.
  struct DirectFacts;
  struct MemoFacts;
  // The same as the public functions, given |vel_mps| (speed_mps) and |route[k] - pos_m|
  // (dist_k_m), which update() has already computed.
  template <class Facts>
  double approach_speed_with(const Facts& f, std::span<const Eigen::Vector3d> route,
                             std::uint32_t k, double dist_k_m, double limit_mps) const;
  template <class Facts>
  std::size_t turn_leg_with(const Facts& f, std::span<const Eigen::Vector3d> route, std::uint32_t k,
                            const Eigen::Vector3d& pos_m, double speed_mps) const;
  template <class Facts>
  Eigen::Vector3d track_velocity_with(const Facts& f, std::span<const Eigen::Vector3d> route,
                                      std::uint32_t k, const Eigen::Vector3d& pos_m,
                                      double speed_mps, double dist_k_m, double cruise_mps) const;

  void gps(World& w, std::uint32_t s, std::int64_t tick) const;
  static void track_attitude(World& w, std::uint32_t s);
  void prefetch_route(const World& w, std::span<const std::vector<Eigen::Vector3d>> routes_m,
                      std::uint32_t s, std::uint32_t end) const;
  void update_slots(World& w, std::span<const std::vector<Eigen::Vector3d>> routes_m,
                    std::int64_t tick, std::uint32_t begin, std::uint32_t end,
                    ControllerEvents& events);

  UavParams params_;
  ControllerConfig config_;
  // Constants of the guidance, computed once as the guidance would each time (the same values).
  double brake_mps2_;    // 0.5 max_accel: the braking deceleration the speed plan assumes
  double lag_mps_;       // brake / velocity gain: the velocity loop's lag while braking
  double lateral_mps2_;  // kLateralShare max_accel: the turns' lateral acceleration
  double gps_decay_ = 0;                        // exp(-dt / tau)
  double gps_drive_ = 0;                        // sqrt(1 - decay^2)
  std::vector<ControllerEvents> share_events_;  // (pool size) scratch of the parallel update
  std::vector<RouteMemo> memo_;                 // by id
};

}  // namespace skylane::sim
