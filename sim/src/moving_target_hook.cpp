#include "skylane/sim/moving_target_hook.hpp"

#include <algorithm>
#include <cmath>

#include "skylane/planner/line_of_sight.hpp"

namespace skylane::sim {

Eigen::Vector2d initial_destination(const traffic::MovingTargetSpec& target,
                                    const Eigen::Vector2d& origin_m, double departure_s,
                                    double cruise_mps, double climb_s) {
  const double t = traffic::intercept_time(target, origin_m, departure_s, cruise_mps, climb_s);
  return target.position(departure_s + climb_s + t);
}

MovingTargetHook::MovingTargetHook(const planner::Airspace& air,
                                   std::span<const traffic::MovingTargetSpec> targets,
                                   const MovingTargetConfig& config)
    : air_(air),
      targets_(targets),
      cfg_(config),
      planner_(air, config.planner_options),
      pos_m_(targets.size(), Eigen::Vector2d::Zero()),
      lander_(targets.size(), kNoLander),
      waiting_(targets.size()) {
  for (std::size_t k = 0; k < targets_.size(); ++k) pos_m_[k] = targets_[k].position(0);
}

void MovingTargetHook::bind(UavId id, std::size_t target, double cruise_mps) {
  if (tracks_.size() <= id) tracks_.resize(id + 1);
  tracks_[id].target = static_cast<int>(target);
  tracks_[id].cruise_mps = cruise_mps;
}

void MovingTargetHook::replan(const TickView& v, std::size_t s, Simulation& sim, Track& tr) {
  const UavId id = v.ids[s];
  const auto& tgt = targets_[static_cast<std::size_t>(tr.target)];
  const Eigen::Vector2d here = v.pos_m[s].head<2>();
  tr.last_replan_s = v.t_s;
  const double t_fly = traffic::intercept_time(tgt, here, v.t_s, tr.cruise_mps / tr.detour);
  planner::RouteRequest req;
  req.origin_m = here;
  // From the UAV's height, as the traffic layer's replans: over a roof lower than the layer the
  // column from the ground is blocked, and every replan there failed (kStartBlocked).
  req.origin_alt_m = std::max(0.0, v.pos_m[s].z());
  req.destination_m = tgt.position(v.t_s + t_fly);
  req.echelon = v.echelon[s];
  req.planner = cfg_.planner_name;
  req.t_s = v.t_s;
  req.cruise_speed_mps = tr.cruise_mps;
  const planner::Route r = planner_.plan(req);
  if (r.status != planner::PlanStatus::kOk || r.waypoints_m.size() < 3) return;
  // The detour of this route (horizontal length over the straight distance) scales the next
  // prediction: the UAV reaches the target later than a straight flight would.
  double h_len = 0;
  for (std::size_t i = 1; i < r.waypoints_m.size(); ++i)
    h_len += (r.waypoints_m[i] - r.waypoints_m[i - 1]).head<2>().norm();
  const double straight = (req.destination_m - here).norm();
  tr.detour = straight > 1 ? std::clamp(h_len / straight, 1.0, 3.0) : 1.0;
  sim.queue(make_replan_command(v.tick + 1, id, v.pos_m[s], r.waypoints_m));
  ++tr.replans;
  ++replans_;
}

void MovingTargetHook::begin_approach(const TickView& v, std::size_t s, Simulation& sim,
                                      Track& tr) {
  const auto& route = sim.route(v.ids[s]);
  tr.mode = Mode::kApproach;
  // Track at the cruise altitude (the top of the route's descent), descend onto the target.
  tr.hold_alt_m =
      route.size() >= 2 ? std::max(route[route.size() - 2].z(), v.pos_m[s].z()) : v.pos_m[s].z();
  tr.ground_z_m = route.empty() ? 0.0 : route.back().z();
  const auto ti = static_cast<std::size_t>(tr.target);
  if (lander_[ti] == kNoLander)
    lander_[ti] = v.ids[s];
  else if (lander_[ti] != v.ids[s])
    waiting_[ti].push_back(v.ids[s]);
}

void MovingTargetHook::release_landers(const Simulation& sim) {
  auto approaching = [&](UavId id, std::size_t k) {
    return sim.world().active(id) && tracks_[id].mode == Mode::kApproach &&
           tracks_[id].target == static_cast<int>(k);
  };
  for (std::size_t k = 0; k < targets_.size(); ++k) {
    auto& w = waiting_[k];
    w.erase(std::remove_if(w.begin(), w.end(), [&](UavId id) { return !approaching(id, k); }),
            w.end());
    if (lander_[k] != kNoLander && !approaching(lander_[k], k)) lander_[k] = kNoLander;
    if (lander_[k] == kNoLander && !w.empty()) {
      lander_[k] = w.front();
      w.erase(w.begin());
    }
  }
}

void MovingTargetHook::place_waiters(const Simulation& sim) {
  const World& w = sim.world();
  for (traffic::RingSlot& sl : slot_) sl.radius_m = 0;  // none but this tick's waiters
  for (std::size_t k = 0; k < targets_.size(); ++k) {
    const auto& ids = waiting_[k];
    if (ids.empty()) continue;
    bearings_.clear();
    for (const UavId id : ids) {
      const Eigen::Vector2d rel = w.pos_m[w.slot(id)].head<2>() - pos_m_[k];
      bearings_.push_back(rel.norm() > 1e-9 ? std::atan2(rel.y(), rel.x()) : 0.0);
    }
    const auto slots = traffic::ring_slots(bearings_, cfg_.standoff_m, cfg_.standoff_m);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (slot_.size() <= ids[i]) slot_.resize(ids[i] + 1);
      slot_[ids[i]] = slots[i];
    }
  }
}

bool MovingTargetHook::way_free(const Eigen::Vector3d& p_m, const Eigen::Vector3d& vel_mps,
                                int echelon, double t_s) const {
  if (echelon < 0) return false;
  const auto g = air_.grid_for_echelon(echelon, t_s);
  const double vh = vel_mps.head<2>().norm();
  if (vh < 1e-9) return true;
  const double len = std::max(vh, vh * vh / std::max(cfg_.max_accel_mps2, 0.1) + 3.0);
  const double z_lo = g->origin_m.z() + 1e-6, z_hi = g->origin_m.z() + g->nz * g->res_m - 1e-6;
  const Eigen::Vector3d a(p_m.x(), p_m.y(), std::clamp(p_m.z(), z_lo, z_hi));
  const Eigen::Vector3d b(a.x() + vel_mps.x() / vh * len, a.y() + vel_mps.y() / vh * len, a.z());
  return planner::segment_free(*g, a, b);
}

void MovingTargetHook::on_tick(const TickView& v, Simulation& sim) {
  for (std::size_t k = 0; k < targets_.size(); ++k) pos_m_[k] = targets_[k].position(v.t_s);
  const double accel = cfg_.approach.max_accel_mps2;
  release_landers(sim);
  place_waiters(sim);
  for (std::size_t s = 0; s < v.ids.size(); ++s) {
    const UavId id = v.ids[s];
    if (id >= tracks_.size() || tracks_[id].target < 0) continue;
    Track& tr = tracks_[id];
    const Phase ph = v.phase[s];
    if (ph == Phase::kAvoiding) continue;  // the avoidance flies it; the approach resumes after
    if (ph == Phase::kTakeoff && tr.mode == Mode::kRoute) continue;  // still climbing
    const auto ti = static_cast<std::size_t>(tr.target);
    const traffic::MovingTargetSpec& tgt = targets_[ti];
    const Eigen::Vector3d& p = v.pos_m[s];
    const double e = (pos_m_[ti] - p.head<2>()).norm();
    const double r_turn = traffic::turn_radius_m(tr.cruise_mps, accel);
    const auto& route = sim.route(id);
    const bool at_end = v.waypoint[s] + 1 >= route.size();
    const UavId lander = lander_[ti];
    // Another flight descends onto the target: this one waits its turn on the standoff ring.
    const bool waits = lander != kNoLander && lander != id;
    if (tr.mode == Mode::kRoute) {
      // Waiting, it begins its final approach where it can still brake onto the ring.
      if (e <= (waits ? cfg_.standoff_m + r_turn : r_turn) || at_end) {
        begin_approach(v, s, sim, tr);
      } else {
        if (ph != Phase::kCruise || v.t_s < tr.next_check_s) continue;
        tr.next_check_s = v.t_s + 1.0;
        const double t_fly =
            traffic::intercept_time(tgt, p.head<2>(), v.t_s, tr.cruise_mps / tr.detour);
        const double moved = (tgt.position(v.t_s + t_fly) - route.back().head<2>()).norm();
        if (v.t_s - tr.last_replan_s >= cfg_.tracking.replan_interval_s ||
            moved > cfg_.tracking.replan_distance_m)
          replan(v, s, sim, tr);
        continue;
      }
    } else if (e > 2 * r_turn + (waits ? cfg_.standoff_m : 0.0) &&
               v.t_s - tr.last_replan_s >= cfg_.tracking.replan_interval_s) {
      // The target got away (it turned off a straight line, say): back to a planned route.
      tr.mode = Mode::kRoute;
      replan(v, s, sim, tr);
      continue;
    }
    const Eigen::Vector3d goal(pos_m_[ti].x(), pos_m_[ti].y(), tr.ground_z_m);
    traffic::ApproachParams ap = cfg_.approach;
    ap.cruise_mps = tr.cruise_mps;
    Eigen::Vector3d vel;
    if (lander_[ti] == id) {
      vel = traffic::approach_velocity(p, tgt, v.t_s, tr.hold_alt_m, tr.ground_z_m, ap);
    } else {
      // Waiting, off the planned route, at its place on the ring (a flight not yet in the queue:
      // on its own side); where the way there is not free, a hover.
      const bool placed = id < slot_.size() && slot_[id].radius_m > 0;
      vel = placed ? traffic::ring_velocity(p, tgt, v.t_s, tr.hold_alt_m, slot_[id], ap)
                   : traffic::standoff_velocity(p, tgt, v.t_s, tr.hold_alt_m, cfg_.standoff_m, ap);
      if (!way_free(p, vel, v.echelon[s], v.t_s)) vel.setZero();
    }
    sim.queue(make_command(v.tick + 1, id, CommandKind::kApproach, goal, vel));
  }
}

std::vector<TargetLanding> MovingTargetHook::landings(const Simulation& sim) const {
  std::vector<TargetLanding> out;
  const auto& recs = sim.records();
  for (std::size_t id = 0; id < tracks_.size() && id < recs.size(); ++id) {
    const Track& tr = tracks_[id];
    if (tr.target < 0) continue;
    const auto& tgt = targets_[static_cast<std::size_t>(tr.target)];
    TargetLanding l;
    l.id = static_cast<UavId>(id);
    l.target = tgt.id;
    l.replans = tr.replans;
    const FlightRecord& r = recs[id];
    if (r.phase == Phase::kLanded) {
      l.landed = true;
      l.t_s = r.end_s;
      l.miss_m = (r.end_pos_m.head<2>() - tgt.position(r.end_s)).norm();
    }
    out.push_back(std::move(l));
  }
  return out;
}

}  // namespace skylane::sim
