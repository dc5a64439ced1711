#pragma once
// The physical world, in Bullet: each airborne UAV is a btRigidBody sphere (radius and mass from
// UavParams) driven by the controller's thrust plus quadratic aerodynamic drag against the wind,
// under gravity; the buildings are static btBvhTriangleMeshShape prisms extruded from their real
// footprints. One fixed Bullet step of exactly dt per tick (stepSimulation(dt, 0)).
//
// Contacts: the candidates are the pairs whose swept AABBs for the step (start to end position)
// overlap: a UAV's building candidates from the boxes Bullet's btDbvtBroadphase gives the buildings
// (bucketed once on a ground grid; the UAV bodies have no proxy), UAV pairs from BoxOverlaps.
// Every candidate is then tested exactly over the whole step, so a fast UAV cannot tunnel through
// a wall or through another UAV between two ticks:
//   - UAV vs building: Bullet's swept-sphere cast (objectQuerySingle) from the start to the end
//     position, plus a discrete contact test at the end position;
//   - UAV vs UAV: closest approach of the two linear motions within the step <= r_a + r_b;
//   - UAV vs ground: the centre below z = -radius (a crash unless it was landing).
// Bullet's own narrowphase and contact response are switched off: a touch is a crash, not a
// bounce. Bullet types stay inside dynamics.cpp.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/sim/world.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::sim {

struct DynamicsConfig {
  double dt_s = 0.1;
  Eigen::Vector3d wind_mps{0, 0, 0};  // ENU air velocity, constant over the run
  double gravity_mps2 = 9.80665;
};

// kObstacle: a declared moving obstacle (never produced by Dynamics: the traffic layer reports it
// through CommandKind::kCrash).
enum class ContactKind : std::uint8_t { kBuilding, kUav, kGround, kObstacle };

struct Contact {
  UavId uav = 0;
  ContactKind kind = ContactKind::kBuilding;
  std::uint32_t other = 0;           // kUav: the other UAV's id (> uav); kBuilding: building index
  Eigen::Vector3d where_m{0, 0, 0};  // ENU point of first touch (UAV centre at impact)
  double fraction = 1;               // of the step at which the touch happened, [0, 1]
};

class Dynamics {
 public:
  Dynamics(const UavParams& params, const DynamicsConfig& config);
  ~Dynamics();
  Dynamics(const Dynamics&) = delete;
  Dynamics& operator=(const Dynamics&) = delete;

  // Static prisms, one Bullet object per building (so the broadphase only pairs a UAV with the
  // buildings near it). Contacts name the building by its index in this span.
  void add_buildings(std::span<const planner::Building> buildings);
  std::size_t building_count() const;

  // Mirror World's slots: add_body for the slot World::add just made (slot == body count),
  // remove_body with the same slot right before World::remove (swap-remove as well).
  void add_body(std::uint32_t slot, UavId id, const Eigen::Vector3d& pos_m,
                const Eigen::Vector3d& vel_mps);
  void remove_body(std::uint32_t slot);
  // Teleports a body (telemetry of an external UAV, tests): position and velocity now.
  void set_state(std::uint32_t slot, const Eigen::Vector3d& pos_m, const Eigen::Vector3d& vel_mps);
  std::size_t body_count() const;

  // Applies w.thrust_N and the drag to every body, steps Bullet once by dt, writes the new
  // w.pos_m / w.vel_mps / w.flown_m, and appends this step's contacts to `contacts`, sorted by
  // (uav, kind, other). External slots (kFlagExternal) coast at their given velocity (gravity
  // cancelled, no thrust, no drag) until the next set_state.
  // With a pool, the per-body pass (forces, integration, state, swept boxes, building
  // candidates) and the UAV pair search run in contiguous shares (the result does not depend on
  // it); the exact building tests stay serial (Bullet's narrowphase allocates from shared pools).
  void step(World& w, std::vector<Contact>& contacts, traffic::WorkerPool* pool = nullptr);

  // Drag force (N) on a UAV flying at ground velocity v in wind w: -k |v - w| (v - w).
  static Eigen::Vector3d drag_N(double k_kg_m, const Eigen::Vector3d& vel_mps,
                                const Eigen::Vector3d& wind_mps);

  const DynamicsConfig& config() const { return config_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  UavParams params_;
  DynamicsConfig config_;
};

}  // namespace skylane::sim
