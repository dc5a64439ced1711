#pragma once
// The simulated UAVs as a struct of arrays (MuJoCo-style model/data split):
//   - UavParams: the constant parameters of the fleet (one model for every UAV, from the scenario);
//   - World: the per-step state, one dense slot per active UAV, swap-remove on leave;
//   - stable uint32 ids outside: id -> slot through a dense vector (never a hash map), so every
//     iteration is in slot order and slot order is a pure function of the arrival/leave sequence.
// Every array has the same length: size() active UAVs. Positions in the scenario's ENU frame.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

namespace skylane::sim {

using UavId = std::uint32_t;
inline constexpr std::uint32_t kNoSlot = 0xffffffffu;

enum class Phase : std::uint8_t {
  kWaiting,   // registered, not departed yet (no slot)
  kTakeoff,   // vertical climb from the origin into the echelon
  kCruise,    // inside the echelon, following the route
  kAvoiding,  // an external commanded velocity overrides the route until released
  kLanding,   // vertical descent onto the destination
  kLanded,    // final: within the acceptance radius of the destination (slot freed)
  kAborted,   // final: see AbortReason (slot freed)
  kCrashed,   // final: touched a building, another UAV or the ground (slot freed)
};

enum class AbortReason : std::uint8_t {
  kNone,
  kCommanded,  // an external abort command (operator, DDS, traffic layer)
  kNoRoute,    // the route had fewer than two waypoints
  kTimeout,    // the run ended while it was still airborne
  kLeftArea,   // flew outside the simulated area
  kHoldLimit,  // held (blocked by traffic) longer than the traffic layer's limit: landed where it
               // is
};

std::string_view to_string(Phase p);
std::string_view to_string(AbortReason r);
inline bool is_final(Phase p) {
  return p == Phase::kLanded || p == Phase::kAborted || p == Phase::kCrashed;
}

// Flags (bit set per UAV).
inline constexpr std::uint8_t kFlagExternal = 1u << 0;  // state supplied from outside (telemetry),
                                                        // not flown by the controller
inline constexpr std::uint8_t kFlagGpsError = 1u << 1;  // the controller sees a perturbed position
inline constexpr std::uint8_t kFlagApproach = 1u << 2;  // final approach onto a moving destination:
                                                        // fly cmd_vel_mps, land on the route's end

// Constant parameters, shared by every UAV of a run (the "model").
struct UavParams {
  double radius_m = 0.5;  // collision sphere
  double mass_kg = 2.0;
  double max_speed_mps = 20.0;       // |v| limit, 3D
  double max_accel_mps2 = 4.0;       // |commanded acceleration| limit
  double max_climb_mps = 5.0;        // vertical speed limit up
  double max_descent_mps = 3.0;      // vertical speed limit down (positive number)
  double acceptance_radius_m = 1.5;  // a waypoint is popped within this, [1, 2]
  double drag_coeff_kg_m = 0.05;     // quadratic drag F = -k |v_air| v_air (N with v in m/s)
  double velocity_gain_per_s = 2.0;  // velocity loop bandwidth (1/s); gain * dt must stay < 1
  double observer_gain = 0.2;        // disturbance observer low-pass (per tick, (0, 1])
};

// The per-step state (the "data"). Arrays indexed by slot, each of length size().
struct World {
  std::vector<UavId> id;                 // (n) stable id of the UAV in this slot
  std::vector<Eigen::Vector3d> pos_m;    // (n x 3) true ENU position
  std::vector<Eigen::Vector3d> vel_mps;  // (n x 3) true ENU velocity
  std::vector<Eigen::Vector3d> seen_m;   // (n x 3) position the controller sees (truth + GPS error)
  std::vector<Eigen::Vector3d> cmd_vel_mps;       // (n x 3) AVOIDING: commanded velocity
  std::vector<Eigen::Vector3d> accel_cmd_mps2;    // (n x 3) last commanded acceleration (observer)
  std::vector<Eigen::Vector3d> disturbance_mps2;  // (n x 3) observer's estimate (wind, drag error)
  std::vector<Eigen::Vector3d> last_vel_mps;      // (n x 3) velocity the observer saw last tick
  std::vector<Eigen::Vector3d> gps_error_m;       // (n x 3) current GPS error (Gauss-Markov state)
  std::vector<Eigen::Vector3d> thrust_N;          // (n x 3) controller output for the coming step
  // (n x 3 x 2) horizontal velocity at the last three attitude updates (ticks with a horizontal
  // speed above 0.1 m/s), newest first; the heading, bank and roll rate are computed from them
  // when asked (sim::attitude in controller.hpp), not every tick.
  std::vector<std::array<Eigen::Vector2d, 3>> track_mps;
  std::vector<std::uint8_t> track_count;  // (n) attitude updates so far, at most 3
  std::vector<Phase> phase;               // (n) never kWaiting or final while in a slot
  std::vector<std::uint32_t> waypoint;    // (n) index of the next waypoint (the stack top)
  std::vector<std::int32_t> echelon;      // (n) assigned echelon index, -1 none
  std::vector<double> departure_s;        // (n) scheduled departure
  std::vector<double> cruise_speed_mps;   // (n) planned cruise speed
  std::vector<double> flown_m;            // (n) path length flown so far (truth)
  std::vector<std::uint8_t> flags;        // (n) kFlag* bits

  std::vector<std::uint32_t> slot_of_id;  // (ids) dense id -> slot, kNoSlot when not active

  std::size_t size() const { return id.size(); }
  bool active(UavId uid) const { return uid < slot_of_id.size() && slot_of_id[uid] != kNoSlot; }
  std::uint32_t slot(UavId uid) const {
    return uid < slot_of_id.size() ? slot_of_id[uid] : kNoSlot;
  }

  // Appends a slot for `uid` (not yet active) with zeroed state; returns the slot.
  std::uint32_t add(UavId uid);
  // Swap-remove: the last slot moves into `slot`; returns the id that moved (or the removed id
  // when `slot` was last), so parallel arrays elsewhere can mirror the move.
  UavId remove(std::uint32_t slot);
  void reserve(std::size_t n);
};

}  // namespace skylane::sim
