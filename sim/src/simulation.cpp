#include "skylane/sim/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "skylane/sim/scenario.hpp"

namespace skylane::sim {

UavParams make_uav_params(const traffic::UavModel& m) {
  UavParams p;
  p.radius_m = m.radius_m;
  p.mass_kg = m.mass_kg;
  p.max_speed_mps = m.max_speed_mps;
  p.max_accel_mps2 = m.max_accel_mps2;
  p.max_climb_mps = m.max_climb_mps;
  p.max_descent_mps = m.max_descent_mps;
  p.acceptance_radius_m = m.acceptance_radius_m;
  return p;
}

SimConfig make_sim_config(const Scenario& sc) {
  SimConfig c;
  c.dt_s = sc.sim.dt_s;
  c.uav = make_uav_params(sc.uav);
  c.wind_mps = sc.sim.wind_mps;
  c.gps_sigma_h_m = sc.sim.gps_sigma_h_m;
  c.gps_sigma_v_m = sc.sim.gps_sigma_v_m;
  c.seed = sc.seed;
  c.area = sc.airspace.area;
  return c;
}

namespace {

ControllerConfig controller_config(const SimConfig& c) {
  ControllerConfig cc;
  cc.dt_s = c.dt_s;
  cc.gravity_mps2 = c.gravity_mps2;
  cc.gps_sigma_h_m = c.gps_sigma_h_m;
  cc.gps_sigma_v_m = c.gps_sigma_v_m;
  cc.gps_seed = c.seed ^ 0x6770735f6572726full;  // the GPS stream of this run's seed
  return cc;
}

std::int64_t tick_at(double t_s, double dt_s) {
  return std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil(t_s / dt_s - 1e-9)));
}

}  // namespace

Simulation::Simulation(const SimConfig& config, std::span<const planner::Building> buildings)
    : config_(config),
      dynamics_(std::make_unique<Dynamics>(
          config.uav, DynamicsConfig{config.dt_s, config.wind_mps, config.gravity_mps2})),
      controller_(config.uav, controller_config(config)) {
  if (config.threads > 1) pool_ = std::make_unique<traffic::WorkerPool>(config.threads);
  dynamics_->add_buildings(buildings);
}

Simulation::~Simulation() = default;

// A route's ENU length (m) and its nominal time (s): every leg flown at the controller's speed
// limit for its direction at `cruise_mps`, no waiting.
std::pair<double, double> Simulation::measure(std::span<const Eigen::Vector3d> route,
                                              double cruise_mps) const {
  double len = 0, nominal = 0;
  for (std::size_t i = 1; i < route.size(); ++i) {
    const Eigen::Vector3d d = route[i] - route[i - 1];
    const double l = d.norm();
    len += l;
    if (l > 0) nominal += l / controller_.speed_limit(d / l, cruise_mps);
  }
  return {len, nominal};
}

UavId Simulation::add_flight(const FlightSpec& f) {
  const auto id = static_cast<UavId>(records_.size());
  FlightRecord r;
  r.echelon = f.echelon;
  r.scheduled_departure_s = f.departure_s;
  r.external = f.external;
  const auto [len, nominal] = measure(f.waypoints_m, f.cruise_speed_mps);
  r.planned_length_m = f.planned_length_m >= 0 ? f.planned_length_m : len;
  r.nominal_time_s = nominal;
  routes_.push_back(f.waypoints_m);
  spec_speed_.push_back(f.cruise_speed_mps);
  spec_external_.push_back(f.external);
  if (f.waypoints_m.size() < 2 && !f.external) {
    r.phase = Phase::kAborted;
    r.reason = AbortReason::kNoRoute;
    r.end_s = 0;
    records_.push_back(r);
    return id;
  }
  records_.push_back(r);
  pending_.emplace_back(tick_at(f.departure_s, config_.dt_s), id);
  pending_sorted_ = false;
  return id;
}

void Simulation::add_hook(HookStage stage, TickHook* hook) {
  hooks_.emplace_back(stage, hook);
  std::stable_sort(hooks_.begin(), hooks_.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
}

std::uint64_t Simulation::queue(Command c) {
  c.tick = std::max(c.tick, tick_);
  c.seq = next_seq_++;
  commands_.push_back(std::move(c));
  return commands_.back().seq;
}

Phase Simulation::phase(UavId id) const {
  const std::uint32_t s = world_.slot(id);
  return s != kNoSlot ? world_.phase[s] : records_[id].phase;
}

bool Simulation::all_final() const { return world_.size() == 0 && pending_.empty(); }

void Simulation::leave(std::uint32_t s, Phase final_phase, AbortReason reason, double t_s) {
  const UavId id = world_.id[s];
  FlightRecord& r = records_[id];
  r.phase = final_phase;
  r.reason = reason;
  r.end_s = t_s;
  r.flown_m = world_.flown_m[s];
  r.end_pos_m = world_.pos_m[s];
  dynamics_->remove_body(s);
  world_.remove(s);
  controller_.route_changed(id);  // frees what the controller memoised about its route
}

void Simulation::leave_ids(std::vector<UavId>& ids, Phase final_phase, AbortReason reason,
                           double t_s) {
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (UavId id : ids) {
    const std::uint32_t s = world_.slot(id);
    if (s != kNoSlot) leave(s, final_phase, reason, t_s);
  }
  ids.clear();
}

void Simulation::apply_commands() {
  if (commands_.empty()) return;
  due_.clear();
  auto keep = commands_.begin();
  for (auto it = commands_.begin(); it != commands_.end(); ++it) {
    if (it->tick <= tick_)
      due_.push_back(std::move(*it));
    else
      *keep++ = std::move(*it);
  }
  commands_.erase(keep, commands_.end());
  std::sort(due_.begin(), due_.end(), [](const Command& a, const Command& b) {
    return a.tick != b.tick ? a.tick < b.tick : a.seq < b.seq;
  });
  for (Command& c : due_) {
    const std::uint32_t s = world_.slot(c.id);
    if (s == kNoSlot) {
      // Not airborne. A flight still waiting takes a new route (a zone added before it departs)
      // or an abort (cancelled before departure); a final one ignores everything.
      if (c.id < records_.size() && records_[c.id].phase == Phase::kWaiting) apply_to_waiting(c);
      continue;
    }
    switch (c.kind) {
      case CommandKind::kAvoid:
      case CommandKind::kHold:
        world_.phase[s] = Phase::kAvoiding;
        world_.cmd_vel_mps[s] = c.kind == CommandKind::kHold ? Eigen::Vector3d::Zero() : c.vec;
        break;
      case CommandKind::kRelease:
        if (world_.phase[s] == Phase::kAvoiding)
          world_.phase[s] = Controller::route_phase(world_.waypoint[s], routes_[c.id].size());
        break;
      case CommandKind::kSetRoute:
        if (c.route.empty()) break;
        routes_[c.id] = std::move(c.route);
        controller_.route_changed(c.id);
        if (c.echelon >= 0) world_.echelon[s] = records_[c.id].echelon = c.echelon;
        world_.waypoint[s] = 0;
        world_.flags[s] &= static_cast<std::uint8_t>(~kFlagApproach);
        if (world_.phase[s] != Phase::kAvoiding)
          world_.phase[s] = Controller::route_phase(0, routes_[c.id].size());
        // A new route is flown from its first waypoint: skip the climb semantics of index 0/1.
        if (world_.phase[s] == Phase::kTakeoff && routes_[c.id].size() > 2)
          world_.phase[s] = Phase::kCruise;
        break;
      case CommandKind::kAbort:
        leave(s, Phase::kAborted, c.reason, time_s());
        break;
      case CommandKind::kSetState:
        world_.pos_m[s] = c.vec;
        world_.vel_mps[s] = c.vec2;
        dynamics_->set_state(s, c.vec, c.vec2);
        break;
      case CommandKind::kApproach:
        if (routes_[c.id].empty()) break;
        routes_[c.id].back() = c.vec;
        controller_.route_changed(c.id);
        world_.waypoint[s] = static_cast<std::uint32_t>(routes_[c.id].size() - 1);
        if (world_.phase[s] != Phase::kAvoiding) world_.phase[s] = Phase::kLanding;
        world_.cmd_vel_mps[s] = c.vec2;
        world_.flags[s] |= kFlagApproach;
        break;
      case CommandKind::kLand:
        leave(s, Phase::kLanded, AbortReason::kNone, time_s());
        break;
      case CommandKind::kCrash: {
        CollisionEvent e;
        e.tick = tick_;
        e.t_s = time_s();
        e.uav = c.id;
        e.kind = c.contact;
        e.other = c.other;
        e.where_m = c.vec;
        e.phase_uav = world_.phase[s];
        collisions_.push_back(e);
        leave(s, Phase::kCrashed, AbortReason::kNone, time_s());
        break;
      }
    }
  }
}

void Simulation::apply_to_waiting(Command& c) {
  FlightRecord& r = records_[c.id];
  if (c.kind == CommandKind::kSetRoute && c.route.size() >= 2) {
    // The plan it is measured against becomes the new one (the old crossed the zone).
    const auto [len, nominal] = measure(c.route, spec_speed_[c.id]);
    r.planned_length_m = len;
    r.nominal_time_s = nominal;
    routes_[c.id] = std::move(c.route);
    controller_.route_changed(c.id);
  } else if (c.kind == CommandKind::kHold) {
    // Held on the ground: a departure due by now moves to the next tick.
    for (auto& p : pending_)
      if (p.second == c.id && p.first <= tick_) {
        p.first = tick_ + 1;
        pending_sorted_ = false;
      }
  } else if (c.kind == CommandKind::kAbort) {
    r.phase = Phase::kAborted;
    r.reason = c.reason;
    r.end_s = time_s();
    r.end_pos_m = routes_[c.id].empty() ? Eigen::Vector3d::Zero() : routes_[c.id].front();
    pending_.erase(std::remove_if(pending_.begin(), pending_.end(),
                                  [&](const auto& p) { return p.second == c.id; }),
                   pending_.end());
  }
}

void Simulation::depart() {
  if (!pending_sorted_) {
    // Descending so the earliest (tick, id) is at the back.
    std::sort(pending_.begin(), pending_.end(), std::greater<>());
    pending_sorted_ = true;
  }
  while (!pending_.empty() && pending_.back().first <= tick_) {
    const UavId id = pending_.back().second;
    pending_.pop_back();
    const std::vector<Eigen::Vector3d>& route = routes_[id];
    const std::uint32_t s = world_.add(id);
    const Eigen::Vector3d start = route.empty() ? Eigen::Vector3d::Zero() : route.front();
    world_.pos_m[s] = world_.seen_m[s] = start;
    world_.phase[s] = Controller::route_phase(0, route.size());
    world_.echelon[s] = records_[id].echelon;
    world_.departure_s[s] = records_[id].scheduled_departure_s;
    world_.cruise_speed_mps[s] = spec_speed_[id];
    if (spec_external_[id]) world_.flags[s] |= kFlagExternal;
    dynamics_->add_body(s, id, start, Eigen::Vector3d::Zero());
    records_[id].phase = world_.phase[s];
    records_[id].departure_s = time_s();
  }
}

TickView Simulation::view() const {
  TickView v;
  v.tick = tick_;
  v.t_s = static_cast<double>(tick_ + 1) * config_.dt_s;
  v.dt_s = config_.dt_s;
  v.ids = world_.id;
  v.pos_m = world_.pos_m;
  v.vel_mps = world_.vel_mps;
  v.phase = world_.phase;
  v.echelon = world_.echelon;
  v.waypoint = world_.waypoint;
  v.collisions = std::span<const CollisionEvent>(collisions_).subspan(tick_collisions_begin_);
  return v;
}

void Simulation::step() {
  apply_commands();
  depart();

  events_.landed.clear();
  events_.popped.clear();
  controller_.update(world_, routes_, tick_, events_, pool_.get());
  for (UavId id : events_.landed) records_[id].phase = Phase::kLanded;
  leave_ids(events_.landed, Phase::kLanded, AbortReason::kNone, time_s());

  contacts_.clear();
  dynamics_->step(world_, contacts_, pool_.get());
  const double t_end = static_cast<double>(tick_ + 1) * config_.dt_s;
  tick_collisions_begin_ = collisions_.size();
  for (const Contact& c : contacts_) {
    const std::uint32_t sa = world_.slot(c.uav);
    CollisionEvent e;
    e.tick = tick_;
    e.t_s = t_end;
    e.uav = c.uav;
    e.kind = c.kind;
    e.other = c.other;
    e.where_m = c.where_m;
    e.phase_uav = world_.phase[sa];
    leaving_.push_back(c.uav);
    if (c.kind == ContactKind::kUav) {
      e.phase_other = world_.phase[world_.slot(c.other)];
      leaving_.push_back(c.other);
    }
    collisions_.push_back(e);
  }
  for (std::uint32_t s = 0; s < world_.size(); ++s)
    if (world_.phase[s] == Phase::kAvoiding) ++records_[world_.id[s]].avoid_ticks;
  leave_ids(leaving_, Phase::kCrashed, AbortReason::kNone, t_end);
  if (config_.area) {
    const planner::Area& a = *config_.area;
    for (std::uint32_t s = 0; s < world_.size(); ++s) {
      const Eigen::Vector3d& p = world_.pos_m[s];
      if (p.x() < a.min_e_m || p.x() > a.max_e_m || p.y() < a.min_n_m || p.y() > a.max_n_m ||
          p.z() > a.max_alt_m + 50)
        leaving_.push_back(world_.id[s]);
    }
    leave_ids(leaving_, Phase::kAborted, AbortReason::kLeftArea, t_end);
  }

  const TickView v = view();
  for (auto& [stage, hook] : hooks_) hook->on_tick(v, *this);

  // The words of every slot (id, phase, mm, mm/s), folded in slot order. One serial pass:
  // FNV-1a is a single chain of xor-multiply (about 4 cycles a word) and the quantising runs in
  // its shadow (measured: quantising in parallel shares first, into a buffer, cost 0.8 ms of CPU
  // at 100,000 UAVs and saved no time on the chain). A local copy keeps the state in a register.
  Checksum sum = checksum_;
  sum.word(static_cast<std::uint64_t>(tick_));
  for (std::size_t s = 0; s < world_.size(); ++s) {
    sum.word(world_.id[s]);
    sum.word(static_cast<std::uint64_t>(world_.phase[s]));
    sum.vec(world_.pos_m[s]);
    sum.vec(world_.vel_mps[s]);
  }
  sum.seal();
  checksum_ = sum;
  ++tick_;
}

RunOutcome Simulation::run(double until_s, const std::atomic<bool>* stop) {
  RunOutcome out;
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t last = tick_at(until_s, config_.dt_s);
  while (tick_ < last) {
    if (stop && stop->load(std::memory_order_relaxed)) {
      out.interrupted = true;
      break;
    }
    if (all_final()) break;
    step();
    ++out.ticks;
  }
  out.finished = all_final();
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

void Simulation::finish() {
  while (world_.size() > 0)
    leave(static_cast<std::uint32_t>(world_.size() - 1), Phase::kAborted, AbortReason::kTimeout,
          time_s());
}

}  // namespace skylane::sim
