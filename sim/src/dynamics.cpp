#include "skylane/sim/dynamics.hpp"

#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "skylane/sim/box_overlaps.hpp"
#include "skylane/sim/footprint_mesh.hpp"

namespace skylane::sim {

namespace {

// Collision groups: the broadphase holds only the buildings (the UAVs have no proxy, see
// FlightWorld), and a building never pairs with a building.
constexpr int kGroupUav = 1 << 6;
constexpr int kGroupBuilding = 1 << 7;
// User index 2 says what a collision object is.
constexpr int kTagUav = 1;
constexpr int kTagBuilding = 2;

btVector3 bt(const Eigen::Vector3d& v) {
  return {static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()), static_cast<btScalar>(v.z())};
}
Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

// Bullet's narrowphase is not used: contacts come from the exact swept tests in step().
void no_narrowphase(btBroadphasePair&, btCollisionDispatcher&, const btDispatcherInfo&) {}

struct DiscreteTouch : btCollisionWorld::ContactResultCallback {
  bool hit = false;
  btVector3 where{0, 0, 0};
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper*, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    if (cp.getDistance() <= 0) {
      hit = true;
      where = cp.getPositionWorldOnA();
    }
    return 0;
  }
};

// First s in [0, 1] with |d0 + s dd| <= reach (0 when already touching), or 2 when none.
double first_touch_fraction(const Eigen::Vector3d& d0, const Eigen::Vector3d& dd, double reach) {
  const double c = d0.squaredNorm() - reach * reach;
  if (c <= 0) return 0;
  const double a = dd.squaredNorm();
  const double b = d0.dot(dd);
  if (a <= 0 || b >= 0) return 2;  // not approaching
  const double disc = b * b - a * c;
  if (disc < 0) return 2;  // closest approach stays outside reach
  const double s = (-b - std::sqrt(disc)) / a;
  return s <= 1 ? s : 2;
}

// Bodies per share of the parallel per-body loops (below it the hand-over costs more).
constexpr std::size_t kMinShare = 2048;

// Slots ahead whose body the per-slot pass prefetches.
constexpr std::size_t kPrefetchAhead = 8;

// Bullet's world without the parts a touch-is-a-crash world never needs: no constraint solver
// pass (there are no constraints and no contact manifolds), no islands, no sleeping, no
// narrowphase dispatch, no kinematic or motion-state bookkeeping. Measured: these were ~15% of a
// 10,000-UAV step. Bullet normally applies the forces inside the solver; here the velocities are
// integrated (v += F/m dt, semi-implicit Euler as Bullet does) before the motion is predicted, so
// the predicted transform is exactly this step's motion from start to end. The per-body work runs
// on the pool in contiguous shares of slots (Dynamics::step): each body's arithmetic is the same
// as serial, so the results are bit-identical whatever the thread count.
//
// The UAV bodies have no broadphase proxy (add_flying): the broadphase holds the buildings only.
// A UAV's candidates are found in Dynamics::step from its swept box of the step: the buildings
// among the broadphase's building boxes (BuildingCells, read-only, in parallel), the other UAVs by
// BoxOverlaps. That
// is the pair set Bullet's own dynamic tree gave before (pairs whose swept boxes overlap), without
// its serial leaf re-insertion and per-leaf tree queries (measured: half the rest of a
// 100,000-UAV step) and without a pair cache to keep.
class FlightWorld : public btDiscreteDynamicsWorld {
 public:
  using btDiscreteDynamicsWorld::btDiscreteDynamicsWorld;

  // addRigidBody without the broadphase proxy (btCollisionWorld's removal and destructor skip
  // objects without one): the body is integrated with the others and never paired by Bullet.
  void add_flying(btRigidBody* body) {
    body->setGravity(m_gravity);
    m_nonStaticRigidBodies.push_back(body);
    body->setWorldArrayIndex(m_collisionObjects.size());
    m_collisionObjects.push_back(body);
  }

 protected:
  // Every per-body pass of Bullet's step (gravity, velocity integration and motion prediction,
  // the end transforms, the force clearing) is done in Dynamics::step's one pass over the slots:
  // the same arithmetic per body in the same order, with one hand-over to the pool and one sweep
  // through every body's memory instead of six (measured: most of the physics at 100,000 UAVs
  // was streaming the bodies' memory).
  void applyGravity() override {}
  void clearForces() override {}
  void predictUnconstraintMotion(btScalar) override {}
  void integrateTransforms(btScalar) override {}
  // Nothing in the broadphase moves (the buildings are static and the UAVs have no proxy), and
  // Bullet's narrowphase is not used. The broadphase pass would only re-balance its tree of
  // buildings, a few hundred leaf re-insertions per step at 100,000 UAVs (measured: 0.4 ms
  // serial per step on 12 city tiles), and nothing reads that tree after add_buildings (the
  // candidates come from BuildingCells; the exact tests call the shapes directly).
  void updateAabbs() override {}
  void performDiscreteCollisionDetection() override {}
  void solveConstraints(btContactSolverInfo&) override {}
  // Bullet's CCD is not used (the swept tests in step() replace it); this pass only predicted
  // every body's motion once more.
  void createPredictiveContacts(btScalar) override {}
  void calculateSimulationIslands() override {}
  void updateActivationState(btScalar) override {}
  // No kinematic bodies and no motion states: these passes only looped over every body.
  void saveKinematicState(btScalar) override {}
  void synchronizeMotionStates() override {}

 public:
  // Removes the bodies that left (btCollisionWorld's O(1) removal per object) and sets the
  // rigid-body list to the bodies still flying, `flying` (Bullet's removeRigidBody searches the
  // list linearly per body; compacting it in place read every body's memory, a cache miss per
  // body: 0.8 ms serial per step at 100,000 UAVs). The list's order means nothing here: every
  // pass of Bullet's step that walks it is done per slot in Dynamics::step.
  void remove_left(std::span<const std::unique_ptr<btRigidBody>> left,
                   std::span<const std::unique_ptr<btRigidBody>> flying) {
    for (const auto& b : left) btCollisionWorld::removeCollisionObject(b.get());
    m_nonStaticRigidBodies.resize(static_cast<int>(flying.size()));
    for (std::size_t i = 0; i < flying.size(); ++i)
      m_nonStaticRigidBodies[static_cast<int>(i)] = flying[i].get();
  }
};

// The buildings' broadphase boxes bucketed on a ground grid of 25 m cells (coarser if that would
// take more than 4 M cells): each cell lists the boxes overlapping it and holds the tallest box
// top over it. A UAV's building candidates are the boxes its swept box overlaps (closed boxes, as
// Bullet's TestAabbAgainstAabb2), each reported once: from the cell holding the low corner of the
// two boxes' intersection. A cruising UAV above every roof near it reads one cell's top and stops
// there. This is the candidate set the broadphase's tree query gave (the tree's leaves are these
// boxes), without walking the tree from its root for every UAV (measured: a quarter of the
// per-slot pass at 100,000 UAVs, cache misses in the tree's nodes).
class BuildingCells {
 public:
  struct Box {
    btVector3 lo, hi;
    const btCollisionObject* object;
  };
  void build(std::vector<Box> boxes) {
    cells_.clear();
    entries_.clear();
    nx_ = ny_ = 0;
    if (boxes.empty()) return;
    x0_ = y0_ = std::numeric_limits<double>::max();
    double x1 = -x0_, y1 = -y0_;
    for (const Box& b : boxes) {
      x0_ = std::min<double>(x0_, b.lo.x());
      y0_ = std::min<double>(y0_, b.lo.y());
      x1 = std::max<double>(x1, b.hi.x());
      y1 = std::max<double>(y1, b.hi.y());
    }
    const double cell = std::max(25.0, std::sqrt((x1 - x0_) * (y1 - y0_) / 4e6));
    inv_cell_ = 1.0 / cell;
    nx_ = static_cast<int>((x1 - x0_) * inv_cell_) + 1;
    ny_ = static_cast<int>((y1 - y0_) * inv_cell_) + 1;
    const std::size_t ncells = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
    cells_.assign(ncells + 1, {0, -std::numeric_limits<float>::infinity()});
    // Counting sort of (cell, box) entries by cell, boxes in order within a cell.
    for (const Box& b : boxes)
      each_cell(b.lo, b.hi, [&](std::size_t c) {
        ++cells_[c].begin;
        cells_[c].top = std::max(cells_[c].top, b.hi.z());
      });
    std::uint32_t at = 0;
    for (Cell& c : cells_) {
      const std::uint32_t count = c.begin;
      c.begin = at;
      at += count;
    }
    entries_.resize(at);
    std::vector<std::uint32_t> next(ncells);
    for (std::size_t c = 0; c < ncells; ++c) next[c] = cells_[c].begin;
    for (const Box& b : boxes)
      each_cell(b.lo, b.hi, [&](std::size_t c) { entries_[next[c]++] = b; });
  }
  // f(object) for every building box overlapping [lo, hi], once each.
  template <class F>
  void for_each_overlap(const btVector3& lo, const btVector3& hi, F&& f) const {
    if (nx_ == 0) return;
    const int i0 = ix(lo.x()), i1 = ix(hi.x()), j0 = iy(lo.y()), j1 = iy(hi.y());
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const std::size_t c = index(i, j);
        if (cells_[c].top < lo.z()) continue;  // every box here is below the swept box
        for (std::uint32_t e = cells_[c].begin; e < cells_[c + 1].begin; ++e) {
          const Box& b = entries_[e];
          if (!TestAabbAgainstAabb2(lo, hi, b.lo, b.hi)) continue;
          // Only in the home cell of the intersection's low corner (it lies in both cell ranges).
          if (ix(std::max(lo.x(), b.lo.x())) != i || iy(std::max(lo.y(), b.lo.y())) != j) continue;
          f(b.object);
        }
      }
  }

 private:
  struct Cell {
    std::uint32_t begin;  // first entry; the next cell's begin ends it
    float top;            // tallest box top over the cell, -inf: none
  };
  // The cell of a coordinate, clamped to the grid: non-decreasing in it, so two overlapping boxes
  // share the cell of their intersection's low corner. A negative offset truncates towards 0, the
  // same clamped cell as the floor.
  int ix(double x) const { return std::clamp(static_cast<int>((x - x0_) * inv_cell_), 0, nx_ - 1); }
  int iy(double y) const { return std::clamp(static_cast<int>((y - y0_) * inv_cell_), 0, ny_ - 1); }
  std::size_t index(int i, int j) const {
    return static_cast<std::size_t>(j) * static_cast<std::size_t>(nx_) +
           static_cast<std::size_t>(i);
  }
  template <class F>
  void each_cell(const btVector3& lo, const btVector3& hi, F&& f) const {
    for (int j = iy(lo.y()); j <= iy(hi.y()); ++j)
      for (int i = ix(lo.x()); i <= ix(hi.x()); ++i) f(index(i, j));
  }
  double x0_ = 0, y0_ = 0, inv_cell_ = 1.0 / 25;
  int nx_ = 0, ny_ = 0;
  std::vector<Cell> cells_;   // (ny x nx + 1)
  std::vector<Box> entries_;  // by cell
};

}  // namespace

struct Dynamics::Impl {
  // Declared so that the world is destroyed first: its destructor releases the broadphase
  // proxies of the objects still in it (the buildings), then the objects go.
  btDefaultCollisionConfiguration collision_config;
  btCollisionDispatcher dispatcher{&collision_config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btSphereShape sphere;

  struct BuildingBody {
    std::unique_ptr<btTriangleMesh> mesh;
    std::unique_ptr<btBvhTriangleMeshShape> shape;
    std::unique_ptr<btCollisionObject> object;
  };
  std::vector<BuildingBody> buildings;
  std::vector<std::unique_ptr<btRigidBody>> bodies;  // (n) parallel to World's slots
  std::vector<std::unique_ptr<btRigidBody>> left;    // removed from the slots, still in the world
  std::vector<Eigen::Vector3d> start_m;              // (n) scratch: positions before the step
  std::vector<Eigen::AlignedBox3d> box_m;            // (n) scratch: swept boxes of the step
  // Per share of slots: the (slot, building) candidates in slot order, and the ground contacts.
  struct Share {
    std::vector<std::pair<std::uint32_t, const btCollisionObject*>> near_buildings;
    std::vector<Contact> ground;
  };
  std::vector<Share> shares;
  BoxOverlaps uav_pairs;
  BuildingCells building_cells;
  FlightWorld world{&dispatcher, &broadphase, &solver, &collision_config};

  explicit Impl(double radius_m) : sphere(static_cast<btScalar>(radius_m)) {
    dispatcher.setNearCallback(no_narrowphase);
  }
  // The bodies that left since the last step leave Bullet's world, all at once.
  void flush_left() {
    if (left.empty()) return;
    world.remove_left(left, bodies);
    left.clear();
  }
};

Dynamics::Dynamics(const UavParams& params, const DynamicsConfig& config)
    : impl_(std::make_unique<Impl>(params.radius_m)), params_(params), config_(config) {
  impl_->world.setGravity(btVector3(0, 0, static_cast<btScalar>(-config.gravity_mps2)));
}

Dynamics::~Dynamics() = default;

Eigen::Vector3d Dynamics::drag_N(double k_kg_m, const Eigen::Vector3d& vel_mps,
                                 const Eigen::Vector3d& wind_mps) {
  const Eigen::Vector3d air = vel_mps - wind_mps;
  return -k_kg_m * air.norm() * air;
}

void Dynamics::add_buildings(std::span<const planner::Building> buildings) {
  for (const auto& b : buildings) {
    const PrismMesh prism = extrude(b.footprint, 0.0, b.height_m);
    Impl::BuildingBody body;
    body.mesh = std::make_unique<btTriangleMesh>(true, false);
    for (const auto& t : prism.triangles)
      body.mesh->addTriangle(bt(prism.vertices_m[t[0]]), bt(prism.vertices_m[t[1]]),
                             bt(prism.vertices_m[t[2]]), false);
    if (body.mesh->getNumTriangles() == 0) continue;
    body.shape = std::make_unique<btBvhTriangleMeshShape>(body.mesh.get(), true, true);
    body.object = std::make_unique<btCollisionObject>();
    body.object->setCollisionShape(body.shape.get());
    body.object->setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    body.object->setUserIndex(static_cast<int>(&b - buildings.data()));
    body.object->setUserIndex2(kTagBuilding);
    impl_->world.addCollisionObject(body.object.get(), kGroupBuilding, kGroupUav);
    impl_->buildings.push_back(std::move(body));
  }
  std::vector<BuildingCells::Box> boxes;
  for (const auto& b : impl_->buildings) {
    const btBroadphaseProxy* p = b.object->getBroadphaseHandle();
    boxes.push_back({p->m_aabbMin, p->m_aabbMax, b.object.get()});
  }
  impl_->building_cells.build(std::move(boxes));
}

std::size_t Dynamics::building_count() const { return impl_->buildings.size(); }
std::size_t Dynamics::body_count() const { return impl_->bodies.size(); }

void Dynamics::add_body(std::uint32_t slot, UavId id, const Eigen::Vector3d& pos_m,
                        const Eigen::Vector3d& vel_mps) {
  const auto mass = static_cast<btScalar>(params_.mass_kg);
  btVector3 inertia(0, 0, 0);
  impl_->sphere.calculateLocalInertia(mass, inertia);
  btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, &impl_->sphere, inertia);
  info.m_startWorldTransform.setIdentity();
  info.m_startWorldTransform.setOrigin(bt(pos_m));
  info.m_linearDamping = 0;  // drag is applied explicitly against the wind
  info.m_angularDamping = 0;
  auto body = std::make_unique<btRigidBody>(info);
  body->setLinearVelocity(bt(vel_mps));
  body->setAngularFactor(0);
  body->setActivationState(DISABLE_DEACTIVATION);
  body->setFlags(0);  // no gyroscopic term: the sphere never spins (angular factor 0)
  body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_NO_CONTACT_RESPONSE);
  body->setUserIndex(static_cast<int>(id));
  body->setUserIndex2(kTagUav);
  impl_->world.add_flying(body.get());
  if (slot != impl_->bodies.size()) std::abort();  // slots must mirror World::add
  impl_->bodies.push_back(std::move(body));
}

void Dynamics::remove_body(std::uint32_t slot) {
  auto& bodies = impl_->bodies;
  // Leaves Bullet's world at the start of the next step (flush_left), with every other body that
  // left by then: one pass over the rigid-body list for all of them.
  impl_->left.push_back(std::move(bodies[slot]));
  if (slot + 1 != bodies.size()) bodies[slot] = std::move(bodies.back());
  bodies.pop_back();
}

void Dynamics::set_state(std::uint32_t slot, const Eigen::Vector3d& pos_m,
                         const Eigen::Vector3d& vel_mps) {
  btRigidBody& b = *impl_->bodies[slot];
  btTransform t;
  t.setIdentity();
  t.setOrigin(bt(pos_m));
  b.setWorldTransform(t);
  b.setInterpolationWorldTransform(t);
  b.setLinearVelocity(bt(vel_mps));
  b.setInterpolationLinearVelocity(bt(vel_mps));
}

void Dynamics::step(World& w, std::vector<Contact>& contacts, traffic::WorkerPool* pool) {
  auto& I = *impl_;
  I.flush_left();
  const std::size_t n = w.size();
  I.start_m.resize(n);
  const double dt = config_.dt_s;
  const auto step_s = static_cast<btScalar>(dt);
  // Bullet's step of the world, for its own bookkeeping (its clock); every per-body pass of it is
  // done below, per slot, in one pass, and it has no broadphase pass (FlightWorld).
  I.world.stepSimulation(step_s, 0, step_s);
  // Per slot, in one pass over its body (each body is touched by its own slot only, so the shares
  // are independent): the forces, Bullet's velocity integration and motion prediction, the end
  // transform and force clearing, the state read back, then the swept box of the step and its
  // building candidates. The arithmetic and its order per body are those of Bullet's passes.
  const btScalar thr = gContactBreakingThreshold;
  const btVector3 margin(thr, thr, thr);
  const double r = params_.radius_m;
  I.box_m.resize(n);
  const std::size_t parts = pool ? static_cast<std::size_t>(pool->size()) : 1;
  if (I.shares.size() < parts) I.shares.resize(parts);
  for (auto& sh : I.shares) {
    sh.near_buildings.clear();
    sh.ground.clear();
  }
  const btScalar sphere_margin = I.sphere.getMargin();  // btSphereShape::getAabb's extent
  const btVector3 extent(sphere_margin, sphere_margin, sphere_margin);
  traffic::WorkerPool::for_shares(
      pool, n, kMinShare, [&](int k, std::size_t begin, std::size_t end) {
        Impl::Share& sh = I.shares[static_cast<std::size_t>(k)];
        for (std::size_t s = begin; s < end; ++s) {
          btRigidBody& b = *I.bodies[s];
          // The bodies are separate allocations (744 bytes, 12 cache lines each) and, after
          // swap-removes, not in slot order in memory: fetch a body a few slots ahead.
          if (s + kPrefetchAhead < end) {
            const auto* ahead = reinterpret_cast<const char*>(I.bodies[s + kPrefetchAhead].get());
            for (std::size_t off = 0; off < sizeof(btRigidBody); off += 64)
              __builtin_prefetch(ahead + off, 1);
          }
          I.start_m[s] = w.pos_m[s];
          if (w.flags[s] & kFlagExternal) {
            // Coasting on its telemetry: gravity cancelled, no thrust, no drag.
            b.applyCentralForce(
                btVector3(0, 0, static_cast<btScalar>(params_.mass_kg * config_.gravity_mps2)));
          } else {
            const Eigen::Vector3d f =
                w.thrust_N[s] + drag_N(params_.drag_coeff_kg_m, w.vel_mps[s], config_.wind_mps);
            b.applyCentralForce(bt(f));
          }
          // Bullet's applyGravity pass (every UAV is active: DISABLE_DEACTIVATION), then
          // predictUnconstraintMotion's v += F/m dt.
          if (b.isActive()) b.applyGravity();
          b.integrateVelocities(step_s);
          b.clearForces();
          // The predicted end transform, which is the end of the step (integrateTransforms: no
          // constraint moved it). The spheres never rotate (angular factor 0, no torque), so the
          // basis stays the identity and only the origins of the world and interpolation
          // transforms move, by v dt; that skips Bullet's quaternion integration.
          btVector3& origin = b.getWorldTransform().getOrigin();
          const btVector3 from = origin;
          const btVector3 vel = b.getLinearVelocity();
          origin += vel * step_s;
          b.getInterpolationWorldTransform().setOrigin(origin);
          w.pos_m[s] = eig(origin);
          w.vel_mps[s] = eig(vel);
          w.flown_m[s] += (w.pos_m[s] - I.start_m[s]).norm();
          // The swept box as Bullet's updateSingleAabb makes it (the sphere's boxes at the start
          // and the end of the step, grown by the contact threshold), in Bullet's float arithmetic.
          btVector3 lo = from - extent, hi = from + extent;
          btVector3 lo2 = origin - extent, hi2 = origin + extent;
          lo -= margin;
          hi += margin;
          lo2 -= margin;
          hi2 += margin;
          lo.setMin(lo2);
          hi.setMax(hi2);
          I.box_m[s] = Eigen::AlignedBox3d(eig(lo), eig(hi));
          if (w.pos_m[s].z() < -r && w.phase[s] != Phase::kLanding)
            sh.ground.push_back({w.id[s], ContactKind::kGround, 0, w.pos_m[s], 1});
          I.building_cells.for_each_overlap(lo, hi, [&](const btCollisionObject* o) {
            sh.near_buildings.emplace_back(static_cast<std::uint32_t>(s), o);
          });
        }
      });

  const std::size_t first = contacts.size();
  // UAV vs UAV: closest approach of the two linear motions within the step, for every pair of
  // overlapping swept boxes.
  for (const auto& [sa, sc] : I.uav_pairs.find(I.box_m, pool)) {
    const UavId ida = w.id[sa], idc = w.id[sc];
    const Eigen::Vector3d d0 = I.start_m[sa] - I.start_m[sc];
    const Eigen::Vector3d dd = (w.pos_m[sa] - I.start_m[sa]) - (w.pos_m[sc] - I.start_m[sc]);
    const double f = first_touch_fraction(d0, dd, 2 * r);
    if (f <= 1) {
      const Eigen::Vector3d pa = I.start_m[sa] + f * (w.pos_m[sa] - I.start_m[sa]);
      const Eigen::Vector3d pc = I.start_m[sc] + f * (w.pos_m[sc] - I.start_m[sc]);
      contacts.push_back(
          {std::min(ida, idc), ContactKind::kUav, std::max(ida, idc), 0.5 * (pa + pc), f});
    }
  }
  // UAV vs building: swept sphere, then the end position (covers a touch with no motion). Serial:
  // Bullet's narrowphase allocates from the dispatcher's pools.
  for (std::size_t k = 0; k < parts; ++k)
    for (const auto& [s, c] : I.shares[k].near_buildings) {
      btRigidBody& a = *I.bodies[s];
      btTransform from, to;
      from.setIdentity();
      to.setIdentity();
      from.setOrigin(bt(I.start_m[s]));
      to.setOrigin(bt(w.pos_m[s]));
      bool hit = false;
      Contact ct{w.id[s], ContactKind::kBuilding, static_cast<std::uint32_t>(c->getUserIndex()),
                 w.pos_m[s], 1};
      if ((w.pos_m[s] - I.start_m[s]).squaredNorm() > 1e-12) {
        btCollisionWorld::ClosestConvexResultCallback cb(from.getOrigin(), to.getOrigin());
        btCollisionWorld::objectQuerySingle(&I.sphere, from, to, const_cast<btCollisionObject*>(c),
                                            c->getCollisionShape(), c->getWorldTransform(), cb, 0);
        if (cb.hasHit()) {
          hit = true;
          ct.fraction = cb.m_closestHitFraction;
          ct.where_m = I.start_m[s] + ct.fraction * (w.pos_m[s] - I.start_m[s]);
        }
      }
      if (!hit) {
        DiscreteTouch touch;
        I.world.contactPairTest(&a, const_cast<btCollisionObject*>(c), touch);
        hit = touch.hit;
      }
      if (hit) contacts.push_back(ct);
    }
  for (std::size_t k = 0; k < parts; ++k)
    contacts.insert(contacts.end(), I.shares[k].ground.begin(), I.shares[k].ground.end());
  std::sort(contacts.begin() + static_cast<long>(first), contacts.end(),
            [](const Contact& x, const Contact& y) {
              if (x.uav != y.uav) return x.uav < y.uav;
              if (x.kind != y.kind) return x.kind < y.kind;
              return x.other < y.other;
            });
}

}  // namespace skylane::sim
