// The traffic layer: conflicts and their events, circular avoidance, moving obstacles, rejoin,
// hold and replan. See traffic_hook.hpp.
#include "skylane/sim/traffic_hook.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/line_of_sight.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/conflict_stage.hpp"
#include "skylane/sim/flown_path.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/simulation.hpp"
#include "skylane/sim/slot_grid.hpp"
#include "skylane/traffic/avoidance.hpp"
#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/event_tracker.hpp"

namespace skylane::sim {

namespace {
using planner::Airspace;
using traffic::CircularObstacle;
using traffic::UavKinematics;
}  // namespace

class TrafficHook::Impl {
 public:
  Impl(const TrafficConfig& cfg, const Airspace& air,
       std::span<const traffic::MovingObstacleSpec> obstacles, std::size_t flights,
       std::span<const double> cruise_mps)
      : cfg_(cfg),
        air_(air),
        obstacles_(obstacles),
        detection_(cfg.sep, cfg.threads, cfg.pool),
        state_(flights),
        cruise_mps_(cruise_mps.begin(), cruise_mps.end()),
        replanner_(air) {}

  void on_tick(const TickView& v, Simulation& sim) {
    for (const CollisionEvent& c : v.collisions)
      detection_.tracker().record_collision(
          c.t_s, c.uav, c.kind == ContactKind::kUav ? c.other : traffic::CollisionRecord::kNoUav);
    obstacle_contacts(v, sim);
    if (v.tick % cfg_.detect_every_ticks == 0) {
      const auto conflicts = detection_.run(v);
      if (cfg_.avoid.mode == traffic::AvoidanceMode::kCircular) collect_threats(v, sim, conflicts);
    }
    if (cfg_.avoid.mode == traffic::AvoidanceMode::kCircular) {
      avoid(v, sim);
      hold_departures(v, sim);
      hold_landings(v, sim);
      hold_climbs(v, sim);
    }
  }

  void finish(double t_s) {
    detection_.tracker().finish(t_s);
    if (cfg_.avoid.mode == traffic::AvoidanceMode::kCircular)
      spdlog::info(
          "traffic: {} replans, {} layer changes ({} of jammed flights), {} hold-limit aborts, {} "
          "departures held on the ground ({:.1f} s in all), {} landings held at the column top "
          "({:.1f} s in all), {} climbs held in the column ({:.1f} s in all, {} let go at the "
          "limit)",
          replans_, layer_changes_, jam_layer_changes_, hold_aborts_, ground_held_flights_,
          static_cast<double>(ground_hold_ticks_) * dt_s_, landing_holds_,
          static_cast<double>(landing_hold_ticks_) * dt_s_, climb_holds_,
          static_cast<double>(climb_hold_ticks_) * dt_s_, climb_give_ups_);
  }
  void set_cruise(UavId id, double cruise_mps) {
    if (id >= cruise_mps_.size()) cruise_mps_.resize(id + 1, cfg_.params.max_speed_mps);
    cruise_mps_[id] = cruise_mps;
  }
  // The all-zones airspace and the zone switch times (when zones have windows).
  void set_zone_schedule(const Airspace* all, std::vector<double> changes) {
    air_all_ = all;
    changes_ = std::move(changes);
    if (all != nullptr) replanner_all_ = std::make_unique<planner::RoutePlanner>(*all);
  }
  const traffic::EventTracker& tracker() const { return detection_.tracker(); }
  std::uint64_t replans() const { return replans_; }

 private:
  // What a UAV avoids: another UAV (by id) or a declared moving obstacle (by index).
  struct Target {
    bool uav = true;
    std::uint32_t index = 0;
  };
  struct AvoidState {
    bool active = false;
    bool holding = false;
    Target target;
    traffic::TurnDirection dir = traffic::TurnDirection::kAnticlockwise;
    double hold_since_s = 0;  // start of this hold (reset by each replan attempt)
    double since_s = 0;       // start of the manoeuvre
    // The blocked episode: holds separated by less than kEpisodeGap_s are one episode, however
    // many replans and manoeuvres came between (a UAV that replans into the same blockage is not
    // making progress). Right of way, layer changes and the hold limit count from its start.
    double episode_s = -1;
    double last_hold_s = -1e300;
    double layer_try_s = -1e300;  // last layer-change attempt (one a second at most)
    double replan_try_s = -1e300;
    bool changing_layer = false;  // on the vertical way to a new layer  // last same-layer replan
                                  // attempt (one per hold_replan_s)
    // The way back: where the UAV left its route, then a point every second of the manoeuvre
    // (flown, so free), retraced on resume until the route is in line of sight again.
    std::vector<Eigen::Vector3d> trail_m;
    std::int64_t trail_tick = 0;
    // Progress: the shortest remaining route length seen (m) and when it was last cut by
    // kProgress_m; a flight that has not cut it for no_progress_s is jammed (see unjam).
    double best_left_m = std::numeric_limits<double>::infinity();
    double best_t_s = -1;
  };

  static bool external(const Simulation& sim, std::size_t slot) {
    return (sim.world().flags[slot] & kFlagExternal) != 0;
  }

  UavKinematics kin(const TickView& v, std::size_t s) const {
    return UavKinematics{v.pos_m[s], v.vel_mps[s], cfg_.uav_radius_m, v.ids[s]};
  }

  // The obstacle a target is now; false when it is gone (landed, crashed, inactive).
  bool obstacle_of(const Target& t, const Simulation& sim, double t_s, CircularObstacle& o) const {
    if (t.uav) {
      const std::uint32_t s = sim.world().slot(t.index);
      if (s == kNoSlot) return false;
      o.center_m = sim.world().pos_m[s];
      o.vel_mps = sim.world().vel_mps[s];
      o.radius_m = cfg_.sep.rpz_m - cfg_.uav_radius_m;
      o.half_height_m = cfg_.sep.hpz_m;
      return true;
    }
    const auto& m = obstacles_[t.index];
    if (!m.active.contains(t_s)) return false;
    o = traffic::obstacle_at(m, t_s);
    return true;
  }

  Eigen::Vector3d next_wp(const Simulation& sim, UavId id, std::uint32_t wp) const {
    const auto& r = sim.route(id);
    return r[std::min<std::size_t>(wp, r.size() - 1)];
  }

  // A UAV entering a moving obstacle's sphere (swept over the tick, linear motions) crashes.
  void obstacle_contacts(const TickView& v, Simulation& sim) {
    for (std::uint32_t k = 0; k < obstacles_.size(); ++k) {
      const auto& m = obstacles_[k];
      if (!m.active.contains(v.t_s)) continue;
      const Eigen::Vector3d c1 = traffic::obstacle_position(m, v.t_s);
      const Eigen::Vector3d c0 = traffic::obstacle_position(m, v.t_s - v.dt_s);
      const double r = m.radius_m + cfg_.uav_radius_m;
      for (std::size_t s = 0; s < v.ids.size(); ++s) {
        if (external(sim, s)) continue;  // a real drone: not ours to crash
        const Eigen::Vector3d p1 = v.pos_m[s];
        const Eigen::Vector3d p0 = p1 - v.vel_mps[s] * v.dt_s;
        const Eigen::Vector3d d0 = p0 - c0, dd = (p1 - c1) - d0;
        const double dd2 = dd.squaredNorm();
        const double u = dd2 > 0 ? std::clamp(-d0.dot(dd) / dd2, 0.0, 1.0) : 1.0;
        if ((d0 + u * dd).squaredNorm() >= r * r) continue;
        Command c = make_command(v.tick + 1, v.ids[s], CommandKind::kCrash, p0 + u * (p1 - p0));
        c.contact = ContactKind::kObstacle;
        c.other = k;
        sim.queue(std::move(c));
        detection_.tracker().record_collision(v.t_s, v.ids[s]);
      }
    }
  }

  // Per slot, the most urgent UAV in conflict (smallest t_in, then tcpa, then id).
  void collect_threats(const TickView& v, const Simulation& sim,
                       std::span<const traffic::Conflict> conflicts) {
    const std::size_t n = v.ids.size();
    best_.assign(n, Best{});
    auto offer = [&](std::uint32_t s, std::uint32_t other_id, const traffic::PairGeometry& g) {
      Best& b = best_[s];
      const double t_in = std::max(0.0, g.t_in_s);
      if (!b.any || t_in < b.t_in ||
          (t_in == b.t_in && (g.tcpa_s < b.tcpa || (g.tcpa_s == b.tcpa && other_id < b.id)))) {
        b = Best{true, t_in, g.tcpa_s, other_id};
      }
    };
    // Only UAVs in the layers (cruising or avoiding) manoeuvre; their threats are the other UAVs
    // in conflict, climbing and descending ones included: a UAV in its column cannot leave it,
    // so a cruising UAV about to cross the column at its height must give way (the conflict
    // prediction is 3D: it is a threat only while its climb or descent brings it into the layer).
    // An external UAV is a threat in any phase (its phase is not flown by us) and is never
    // offered one (it is not steered).
    // A climb held in its column (hold_climbs) hovers there AVOIDING but is vertical traffic:
    // it takes no threats (it cannot leave its column) and is one to the layers.
    auto level = [&](std::uint32_t s) {
      return (v.phase[s] == Phase::kCruise || v.phase[s] == Phase::kAvoiding) &&
             !climb_held(v.ids[s]);
    };
    auto vertical = [&](std::uint32_t s) {
      return v.phase[s] == Phase::kTakeoff || v.phase[s] == Phase::kLanding ||
             climb_held(v.ids[s]);
    };
    // A landing held at its column top (hold_landings) takes no UAV of ours in the layers as a
    // threat: those give way to it (it hovers, and to them it is a threat), and its own
    // conflicts with them come from the sink of its braked descent (a conflict with the layer
    // below) or from them closing on it. Circling one ended the hold; back in LANDING a little
    // lower, it was held again, circled again, and so on, until it was 0.5 m below the top, past
    // the hold's test, and descended onto the layer below while blocked (policies `length`,
    // seed 809: a severe LoS, the lander against a UAV crossing 12 m below it).
    auto held = [&](std::uint32_t s) { return landing_held(v.ids[s]); };
    for (const auto& c : conflicts) {
      const bool xa = external(sim, c.slot_a), xb = external(sim, c.slot_b);
      const bool la = level(c.slot_a) && !xa, lb = level(c.slot_b) && !xb;
      if (la && ((lb && !held(c.slot_a)) || xb || vertical(c.slot_b)))
        offer(c.slot_a, c.id_b, c.geo);
      if (lb && ((la && !held(c.slot_b)) || xa || vertical(c.slot_a)))
        offer(c.slot_b, c.id_a, c.geo);
    }
    fresh_ = true;
  }

  // The veto: the arc (and the way onto it) must stay in free cells of the UAV's echelon grid.
  bool arc_blocked(const traffic::AvoidanceArc& arc, const Eigen::Vector3d& from_m,
                   const planner::VoxelGrid& g) const {
    const double z_lo = g.origin_m.z() + 1e-6, z_hi = g.origin_m.z() + g.nz * g.res_m - 1e-6;
    const double z = std::clamp(arc.center_m.z(), z_lo, z_hi);
    auto at = [&](double ang) {
      return Eigen::Vector3d(arc.center_m.x() + arc.radius_m * std::cos(ang),
                             arc.center_m.y() + arc.radius_m * std::sin(ang), z);
    };
    Eigen::Vector3d prev(from_m.x(), from_m.y(), z);
    const double len = std::abs(arc.sweep_rad) * arc.radius_m;
    const int steps = std::max(4, static_cast<int>(std::ceil(len / (4.0 * g.res_m))));
    for (int i = 0; i <= steps; ++i) {
      const Eigen::Vector3d p = at(arc.start_angle_rad + arc.sweep_rad * i / steps);
      if (!planner::segment_free(g, prev, p)) return true;
      prev = p;
    }
    return false;
  }

  // The veto's grid: the zones active now, or every zone when one switches within the next two
  // minutes (a manoeuvre must not leave a UAV inside a zone that is about to switch on).
  const planner::VoxelGrid* grid(int echelon, double t_s) {
    if (grid_tick_t_ != t_s) {
      grids_.clear();
      grid_tick_t_ = t_s;
    }
    for (const auto& [e, gp] : grids_)
      if (e == echelon) return gp.get();
    const bool soon = air_all_ != nullptr &&
                      std::any_of(changes_.begin(), changes_.end(),
                                  [&](double tc) { return tc > t_s && tc <= t_s + 120.0; });
    // The veto uses the routes' own grid (GridRule::kRecord, the default: grown by half a cell
    // for the map of record), cached and shared with the planners. With the plain cell rule a
    // free cell's far corner lies up to half a cell diagonal inside the clearance, and on the
    // merged session-3 traffic that let a holder hover 1.1 m inside default's stadium buffer for
    // 168 s and left 2 crashes in random-fleet-medium (0 with this rule).
    grids_.emplace_back(echelon, soon ? air_all_->grid_for_echelon(echelon, 0.0)
                                      : air_.grid_for_echelon(echelon, t_s));
    return grids_.back().second.get();
  }

  void avoid(const TickView& v, Simulation& sim) {
    const std::size_t n = v.ids.size();
    const double cruise_default = cfg_.params.max_speed_mps;
    for (std::size_t s = 0; s < n; ++s) {
      const UavId id = v.ids[s];
      if (external(sim, s)) continue;
      if (id >= state_.size()) state_.resize(id + 1);  // flights added while running (serve)
      AvoidState& st = state_[id];
      const Phase ph = v.phase[s];
      // A climb held in its column is hold_climbs' (below its layer's band: no arc there).
      if ((ph != Phase::kCruise && ph != Phase::kAvoiding) || climb_held(id)) {
        st.active = false;
        continue;
      }
      if (ph == Phase::kCruise && st.active) st.active = false;  // released or replanned
      const int echelon = v.echelon[s];
      if (echelon < 0) continue;
      const planner::VoxelGrid& g = *grid(echelon, v.t_s);
      const UavKinematics me = kin(v, s);
      const Eigen::Vector3d wp = next_wp(sim, id, v.waypoint[s]);
      const double cruise = id < cruise_mps_.size() ? cruise_mps_[id] : cruise_default;
      auto veto = [&](const traffic::AvoidanceArc& arc) {
        return !in_band(g, me.pos_m) || arc_blocked(arc, me.pos_m, g);
      };

      // A layer change under way flies its checked vertical way to the new layer untouched, as a
      // climb does (no arc, rejoin or hold there: the new layer's grid says nothing of the
      // heights in between).
      if (st.changing_layer) {
        if (!in_band(g, me.pos_m)) continue;
        st.changing_layer = false;
      }
      if (cfg_.no_progress_s > 0 && !progressing(v, s, sim, st) && !st.holding) {
        unjam(v, s, sim, st);
        continue;
      }
      if (st.active) retarget(v, s, sim, st, me, wp, cruise, veto);
      if (st.active) {
        CircularObstacle o;
        if (!obstacle_of(st.target, sim, v.t_s, o) ||
            traffic::should_resume(me, o, wp, cruise, cfg_.params) ||
            v.t_s - st.since_s > cfg_.max_avoid_s) {
          rejoin(v, s, sim, st, g);
          continue;
        }
        if (!st.holding && v.tick - st.trail_tick >= 10) {
          st.trail_m.push_back(me.pos_m);
          st.trail_tick = v.tick;
        }
        if (st.holding) {
          // Leave the hold when the threat has gone: a UAV now vertically separated (one that
          // changed layer), or the way to the next waypoint at cruise speed predicts no approach
          // (it passed). Not merely when no approach is predicted while hovering: a threat that
          // hovers in the way would have it start, brake and hold again and again.
          if (vertically_clear(st.target, me, o) || clear_ahead(me, o, wp, cruise)) {
            rejoin(v, s, sim, st, g);
            continue;
          }
          const auto d = traffic::decide_avoidance(me, o, wp, cfg_.params, veto, st.dir);
          if (d.action == traffic::AvoidanceAction::kCircle) {
            st.holding = false;
            st.dir = d.direction;
          } else {
            stuck(v, s, sim, st, &g, yields_to(sim, id, st.target));
            continue;
          }
        }
        const double r_a = traffic::avoidance_radius(me, o, cfg_.params.margin_m);
        const Circle c = circle_of(st.target, id, sim, o, cruise);
        Eigen::Vector3d vel = traffic::circle_velocity(me.pos_m, c.centre, r_a, c.speed_mps, st.dir,
                                                       cfg_.params.max_speed_mps);
        // The next second of flight must stay in free cells; else the other way round, else hold.
        if (!step_free(g, me, vel)) {
          const auto other = traffic::opposite(st.dir);
          const Eigen::Vector3d v2 = traffic::circle_velocity(me.pos_m, c.centre, r_a, c.speed_mps,
                                                              other, cfg_.params.max_speed_mps);
          if (step_free(g, me, v2)) {
            st.dir = other;
            vel = v2;
          } else {
            hold(v, s, sim, st);
            continue;
          }
        }
        sim.queue(make_command(v.tick + 1, id, CommandKind::kAvoid, vel));
        continue;
      }

      // Not avoiding: the most urgent threat, a UAV in conflict or a moving obstacle.
      Target target;
      bool have = false;
      double best_t = std::numeric_limits<double>::infinity();
      CircularObstacle obs;
      if (fresh_ && s < best_.size() && best_[s].any) {
        target = Target{true, best_[s].id};
        if (obstacle_of(target, sim, v.t_s, obs)) {
          have = true;
          best_t = best_[s].t_in;
        }
      }
      for (std::uint32_t k = 0; k < obstacles_.size(); ++k) {
        CircularObstacle o;
        if (!obstacle_of(Target{false, k}, sim, v.t_s, o)) continue;
        const auto a = traffic::predict_approach(me, o, cfg_.params);
        if (!a.needed) continue;
        const double t_in = std::max(0.0, a.t_in_s);
        if (!have || t_in < best_t) {
          have = true;
          best_t = t_in;
          target = Target{false, k};
          obs = o;
        }
      }
      if (!have) {
        // AVOIDING without a manoeuvre of ours (a hold another hook commanded): never coast on a
        // stale velocity.
        if (ph == Phase::kAvoiding && !sim.world().cmd_vel_mps[sim.world().slot(id)].isZero())
          sim.queue(make_command(v.tick + 1, id, CommandKind::kHold));
        continue;
      }
      // A UAV flying its route starts a manoeuvre only when the way it flies (its velocity
      // turning onto the leg) comes too close: the prediction that ends one (should_resume), so
      // one begun is not ended on the next tick. Just after a rejoin the velocity still runs
      // along the circle, and its straight line alone had 486 of 546 rejoins in
      // random-fleet-medium (session 5) come 0.1 s after the manoeuvre began.
      if (ph == Phase::kCruise &&
          !traffic::predict_leg_approach(me, obs, wp, cruise, cfg_.params).needed)
        continue;
      const traffic::AvoidanceDecision d = decide(sim, target, obs, me, wp, cruise, veto);
      if (d.action == traffic::AvoidanceAction::kNone) continue;
      spdlog::trace("uav {} avoids {} {} at t {:.1f} s from ({:.1f}, {:.1f}): {} {}", id,
                    target.uav ? "uav" : "obstacle", target.index, v.t_s, me.pos_m.x(),
                    me.pos_m.y(), d.action == traffic::AvoidanceAction::kHold ? "hold" : "circle",
                    d.direction == traffic::TurnDirection::kClockwise ? "cw" : "acw");
      st.active = true;
      st.target = target;
      st.dir = d.direction;
      st.trail_m.assign(1, me.pos_m);
      st.since_s = v.t_s;
      st.trail_tick = v.tick;
      st.holding = false;
      if (d.action == traffic::AvoidanceAction::kCircle) {
        const double r_a = traffic::avoidance_radius(me, obs, cfg_.params.margin_m);
        const Circle c = circle_of(target, id, sim, obs, cruise);
        Eigen::Vector3d vel = traffic::circle_velocity(me.pos_m, c.centre, r_a, c.speed_mps, st.dir,
                                                       cfg_.params.max_speed_mps);
        if (!step_free(g, me, vel)) {
          st.dir = traffic::opposite(st.dir);
          vel = traffic::circle_velocity(me.pos_m, c.centre, r_a, c.speed_mps, st.dir,
                                         cfg_.params.max_speed_mps);
        }
        if (step_free(g, me, vel)) {
          sim.queue(make_command(v.tick + 1, id, CommandKind::kAvoid, vel));
          continue;
        }
      }
      hold(v, s, sim, st);
    }
    fresh_ = false;
  }

  // Is the target a UAV of ours circling `me` (not holding) while `me` circles it?
  bool mutual(const Target& t, UavId me, const Simulation& sim) const {
    if (!t.uav || t.index >= state_.size()) return false;
    const std::uint32_t so = sim.world().slot(t.index);
    if (so == kNoSlot || external(sim, so)) return false;
    const AvoidState& o = state_[t.index];
    return o.active && !o.holding && o.target.uav && o.target.index == me;
  }

  // The circle a UAV flies round its target: the target's moving centre at cruise speed
  // (Algorithm 2: the target's velocity is added to the circle's), except for a pair circling
  // each other. There each velocity holds the other's circle, which holds the first velocity:
  // their common velocity is a loop with no fixed point, and each mismatch of the two circles
  // adds to it, so the pair sped up to the 20 m/s limit together and drifted 300-400 m off its
  // routes (session 6); one such pair came in at 18 m/s on a UAV it met on the way (a collision
  // in random-fleet-medium). Each of such a pair circles the other's present position (no
  // velocity added: the common velocity is at most the cruise speed) at half its cruise speed,
  // so their relative velocity, the two circles' sum, is the cruise speed as before. (At the
  // full cruise speed each, their relative circle needed 2.7 m/s^2 x 4 at 10 m/s: more than the
  // 4 m/s^2 budget, and LoS in random-fleet-medium went 155 -> 697.)
  struct Circle {
    CircularObstacle centre;
    double speed_mps;
  };
  Circle circle_of(const Target& t, UavId me, const Simulation& sim, CircularObstacle o,
                   double cruise_mps) const {
    if (!mutual(t, me, sim)) return {o, cruise_mps};
    o.vel_mps.setZero();
    return {o, 0.5 * cruise_mps};
  }

  // Algorithm 2's decision against one target; for a UAV, with the pair rule's direction.
  traffic::AvoidanceDecision decide(const Simulation& sim, const Target& target,
                                    const CircularObstacle& obs, const UavKinematics& me,
                                    const Eigen::Vector3d& wp, double cruise,
                                    const traffic::ArcBlocked& veto) const {
    // An external UAV does not cooperate: it is avoided as an obstacle, without the pair's agreed
    // turn directions.
    if (!target.uav || external(sim, sim.world().slot(target.index)))
      return traffic::decide_avoidance(me, obs, wp, cfg_.params, veto);
    const double cruise_default = cfg_.params.max_speed_mps;
    const std::uint32_t so = sim.world().slot(target.index);
    const UavKinematics other{obs.center_m, obs.vel_mps, cfg_.uav_radius_m, target.index};
    const Eigen::Vector3d wp_o = next_wp(sim, target.index, sim.world().waypoint[so]);
    const double cruise_o =
        target.index < cruise_mps_.size() ? cruise_mps_[target.index] : cruise_default;
    const auto pd = traffic::pair_directions(me, wp, cruise, other, wp_o, cruise_o, obs.radius_m,
                                             obs.half_height_m, cfg_.params);
    return traffic::decide_avoidance(me, obs, wp, cfg_.params, veto, pd.a);
  }

  // A UAV avoiding (or holding for) one target switches to another UAV or to a moving obstacle
  // whose predicted approach starts sooner (circling the first, it would otherwise fly into the
  // second unseen: most UAV-UAV collisions with avoidance on were of that kind, and default's
  // contact with the crane was a UAV circling another UAV straight into it). The trail and the
  // manoeuvre's start are kept.
  void retarget(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st,
                const UavKinematics& me, const Eigen::Vector3d& wp, double cruise,
                const traffic::ArcBlocked& veto) {
    Target cand;
    CircularObstacle o_new, o_cur;
    double t_cand = std::numeric_limits<double>::infinity();
    if (fresh_ && s < best_.size() && best_[s].any &&
        !(st.target.uav && st.target.index == best_[s].id)) {
      const Target t{true, best_[s].id};
      if (obstacle_of(t, sim, v.t_s, o_new)) {
        cand = t;
        t_cand = best_[s].t_in;
      }
    }
    for (std::uint32_t k = 0; k < obstacles_.size(); ++k) {
      if (!st.target.uav && st.target.index == k) continue;
      CircularObstacle o;
      if (!obstacle_of(Target{false, k}, sim, v.t_s, o)) continue;
      const auto a = traffic::predict_approach(me, o, cfg_.params);
      if (!a.needed || !(std::max(0.0, a.t_in_s) < t_cand)) continue;
      t_cand = std::max(0.0, a.t_in_s);
      cand = Target{false, k};
      o_new = o;
    }
    if (!std::isfinite(t_cand)) return;
    double t_cur = std::numeric_limits<double>::infinity();
    if (obstacle_of(st.target, sim, v.t_s, o_cur)) {
      const auto a = traffic::predict_approach(me, o_cur, cfg_.params);
      if (a.needed) t_cur = std::max(0.0, a.t_in_s);
    }
    if (!(t_cand < t_cur)) return;
    const traffic::AvoidanceDecision d = decide(sim, cand, o_new, me, wp, cruise, veto);
    if (d.action == traffic::AvoidanceAction::kNone) return;
    st.target = cand;
    st.dir = d.direction;
    if (d.action == traffic::AvoidanceAction::kHold)
      hold(v, s, sim, st);
    else
      st.holding = false;
    spdlog::trace("uav {} switches to {} {} at t {:.1f} s: {}", v.ids[s],
                  cand.uav ? "uav" : "obstacle", cand.index, v.t_s,
                  d.action == traffic::AvoidanceAction::kHold ? "hold" : "circle");
    ++retargets_;
  }

  // Back to the route: straight to the next waypoint when that leg is clear (horizontally, at
  // the cruise height), else by the trail: to the earliest trail point in sight, then along the
  // trail to where the UAV left the route. Nothing clear (cannot happen while the trail's last
  // point is where the UAV is): keep the manoeuvre and try again next tick.
  void rejoin(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st,
              const planner::VoxelGrid& g) {
    const UavId id = v.ids[s];
    const auto& route = sim.route(id);
    const std::size_t n = route.size();
    const Eigen::Vector3d p = v.pos_m[s];
    // Never aim at the touchdown point itself (the descent stays vertical): at most the top of
    // the descent column, index n - 2.
    const std::size_t last = n >= 2 ? n - 2 : 0;
    const std::size_t k = std::min<std::size_t>(v.waypoint[s], last);
    // Always a new route that starts here, so the controller sees the real approach angle of the
    // first corner and brakes for it (the old route's corner may have been straight).
    auto fly = [&](std::vector<Eigen::Vector3d> head, std::size_t from) {
      Command c;
      c.tick = v.tick + 1;
      c.id = id;
      c.kind = CommandKind::kSetRoute;
      // Two copies of the current position: both pop at once, so the phase is CRUISE (index 2).
      c.route = {p, p};
      c.route.insert(c.route.end(), head.begin(), head.end());
      c.route.insert(c.route.end(), route.begin() + static_cast<std::ptrdiff_t>(from), route.end());
      spdlog::trace(
          "uav {} rejoins at t {:.1f} s from ({:.1f}, {:.1f}) via {} points to waypoint {} "
          "({:.1f}, {:.1f}) after {:.1f} s avoiding {} {}",
          id, v.t_s, p.x(), p.y(), head.size(), from, route[from].x(), route[from].y(),
          v.t_s - st.since_s, st.target.uav ? "uav" : "obstacle", st.target.index);
      sim.queue(std::move(c));
      sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
      st.active = st.holding = false;
      ++rejoins_;
    };
    // From `from_m` at velocity `vel`, flying `head` first: the farthest waypoint ahead reachable
    // in free cells, swing included (shortcuts are flown, a sharp turn back is not); else back
    // along the trail: to the earliest trail point in sight, then from the trail's start to the
    // farthest waypoint it sees (the trail may start off the route when one manoeuvre followed
    // another; the controller may have popped waypoints while circling).
    // The swing onto the way back as the controller will fly it (flown_path.hpp), until it is
    // settled on a leg: the straight-line tests below do not bound the velocity loop's swing at
    // speed. At most kFlownTries predictions per call (each up to a few hundred steps).
    const double cruise = id < cruise_mps_.size() ? cruise_mps_[id] : cfg_.params.max_speed_mps;
    int tries = 0;
    auto flown_free = [&](const std::vector<Eigen::Vector3d>& head, std::size_t from) {
      if (++tries > kFlownTries) return false;
      if (!guide_) guide_ = std::make_unique<Controller>(sim.config().uav, ControllerConfig{});
      std::vector<Eigen::Vector3d>& r = flown_scratch_;
      r.assign({p, p});
      r.insert(r.end(), head.begin(), head.end());
      r.insert(r.end(), route.begin() + static_cast<std::ptrdiff_t>(from), route.end());
      FlownPathCheck check;
      check.dt_s = v.dt_s;
      return flown_path_free(*guide_, g, r, 2, p, v.vel_mps[s], cruise, 2, check);
    };
    auto join_from = [&](const Eigen::Vector3d& from_m, const Eigen::Vector3d& vel,
                         std::vector<Eigen::Vector3d> head) {
      for (std::size_t j = last + 1; j-- > k;)
        if (swing_free(g, from_m, vel, route[j]) &&
            corner_free(g, from_m, route[j], route[j + 1]) && flown_free(head, j)) {
          fly(std::move(head), j);
          return true;
        }
      std::size_t w = last + 1;
      if (!st.trail_m.empty())
        for (std::size_t j = last + 1; j-- > 0;)
          if (level_free(g, st.trail_m.front(), route[j])) {
            w = j;
            break;
          }
      if (w <= last)
        for (std::size_t j = 0; j < st.trail_m.size(); ++j) {
          if (!swing_free(g, from_m, vel, st.trail_m[j])) continue;
          std::vector<Eigen::Vector3d> way = head;
          for (std::size_t i = j + 1; i-- > 0;) way.push_back(st.trail_m[i]);
          if (!flown_free(way, w)) continue;
          fly(std::move(way), w);
          return true;
        }
      return false;
    };
    if (join_from(p, v.vel_mps[s], {})) return;
    // A UAV hovering in clear air whose own cell the grid blocks (see hop_out) sees nothing from
    // there: it rejoins from a hop point, flying the hop first.
    if (v.vel_mps[s].norm() <= kStill_mps && !level_free(g, p, p) &&
        hop_out(p, v.t_s, [&](const Eigen::Vector3d& q) {
          return join_from(q, Eigen::Vector3d::Zero(), {q});
        }))
      return;
    // Nothing reachable at this speed: brake in place (the stopping path was checked free by the
    // manoeuvre's last step) and try again next tick, with a shorter swing; a hold that lasts
    // gets a fresh route.
    hold(v, s, sim, st);
    stuck(v, s, sim, st, nullptr, true);
  }

  // A holding UAV that cannot circle. In order:
  //  - right of way: of two UAVs blocking each other, the one of lower rank (later scheduled
  //    departure, then higher id) yields after yield_after_s by changing layer (a UAV, a moving
  //    obstacle or an external drone blocking it also makes it yield); exactly one of any blocked
  //    pair, so a ring of holders always loses a member;
  //  - after hold_replan_s of holding, a fresh route in its own layer from where it is;
  //  - the one with right of way changes layer too when the blockage lasts 2 * hold_replan_s
  //    (the other could not);
  //  - after max_hold_s of the episode, ABORTED (hold-limit): an emergency landing where it is,
  //    logged with the blocker, rather than hovering to the end of the run.
  // g: the grid to rejoin on when a replan fails (null when called from rejoin itself); yields:
  // the right-of-way verdict (true when the way back, not a UAV, is what is blocked).
  void stuck(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st,
             const planner::VoxelGrid* g, bool yields) {
    const double blocked_s = v.t_s - st.episode_s;
    if (blocked_s >= cfg_.max_hold_s) {
      give_up(v, s, sim, st);
      return;
    }
    // A new route is flown from where it hovers: never while still braking (the turn onto it
    // would be flown at speed, unchecked).
    if (v.vel_mps[s].norm() > kStill_mps) return;
    if (blocked_s >= (yields ? cfg_.yield_after_s : 2.0 * cfg_.hold_replan_s) &&
        v.t_s - st.layer_try_s >= 1.0) {
      st.layer_try_s = v.t_s;
      if (change_layer(v, s, sim, st)) return;
    }
    if (blocked_s >= cfg_.hold_replan_s && v.t_s - st.replan_try_s >= cfg_.hold_replan_s) {
      st.replan_try_s = v.t_s;
      // A fresh route from here, else back along the trail to the route.
      if (!replan(v, s, sim, st) && g != nullptr) rejoin(v, s, sim, st, *g);
    }
  }

  // Must this holder give way to its target? Yes to a UAV of ours that outranks it, to a moving
  // obstacle and to an external drone (neither of which will give way).
  bool yields_to(const Simulation& sim, UavId me, const Target& t) const {
    return !t.uav || external(sim, sim.world().slot(t.index)) || outranks(sim, t.index, me);
  }

  // Right of way between two of our UAVs: the earlier scheduled departure, then the lower id.
  static bool outranks(const Simulation& sim, UavId a, UavId b) {
    const double ta = sim.records()[a].scheduled_departure_s;
    const double tb = sim.records()[b].scheduled_departure_s;
    return ta != tb ? ta < tb : a < b;
  }

  // A UAV target at least hpz above or below: no conflict whatever the horizontal distance.
  bool vertically_clear(const Target& t, const UavKinematics& me, const CircularObstacle& o) const {
    return t.uav && std::abs(o.center_m.z() - me.pos_m.z()) >= cfg_.sep.hpz_m;
  }

  bool clear_ahead(const UavKinematics& me, const CircularObstacle& o, const Eigen::Vector3d& wp,
                   double cruise) const {
    UavKinematics ahead = me;
    const Eigen::Vector2d to = (wp - me.pos_m).head<2>();
    const double n = to.norm();
    ahead.vel_mps = n > 1e-6 ? Eigen::Vector3d(to.x() / n * cruise, to.y() / n * cruise, 0)
                             : Eigen::Vector3d::Zero();
    return !traffic::predict_approach(ahead, o, cfg_.params).needed;
  }

  void give_up(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st) {
    const UavId id = v.ids[s];
    spdlog::debug(
        "uav {} aborted after {:.0f} s held (blocked by {} {}) at ({:.1f}, {:.1f}, {:.1f})", id,
        v.t_s - st.episode_s, st.target.uav ? "uav" : "obstacle", st.target.index, v.pos_m[s].x(),
        v.pos_m[s].y(), v.pos_m[s].z());
    Command c = make_command(v.tick + 1, id, CommandKind::kAbort);
    c.reason = AbortReason::kHoldLimit;
    sim.queue(std::move(c));
    st.active = st.holding = false;
    ++hold_aborts_;
  }

  // The layers a jammed UAV may move to, least crowded round it first: by the number of UAVs
  // of ours flying in the layer (cruising or avoiding) within kLoadRadius_m of it, ties in the
  // order nearest layer, above first (+1, -1, +2, -2: the buildings thin out with height). A jam
  // is a crowd, so the layer next door is no escape when it is as full: in random-fleet-medium
  // (session 4) the first free layer above a jam in the lowest was often the next crowded one.
  // by_load false: the nearest-first order alone (a holder, blocked by one UAV or obstacle, gets
  // away from it soonest in the next layer; ordering holders by load too cost downtown-dense's
  // narrow streets a hold-limit abort).
  std::vector<int> candidate_layers(const TickView& v, std::size_t s, const Simulation& sim,
                                    bool by_load) const {
    const int e = v.echelon[s];
    const int layers = static_cast<int>(air_.spec().echelons.size());
    std::vector<std::pair<int, int>> cand;  // (load, layer), in preference order
    for (const int k : {1, -1, 2, -2})
      if (e + k >= 0 && e + k < layers) cand.emplace_back(0, e + k);
    std::vector<int> out;
    if (!by_load) {
      for (const auto& [load, l] : cand) out.push_back(l);
      return out;
    }
    const double r2 = kLoadRadius_m * kLoadRadius_m;
    for (std::size_t j = 0; j < v.ids.size(); ++j) {
      if (j == s || external(sim, j)) continue;
      if (v.phase[j] != Phase::kCruise && v.phase[j] != Phase::kAvoiding) continue;
      if ((v.pos_m[j] - v.pos_m[s]).head<2>().squaredNorm() > r2) continue;
      for (auto& [load, l] : cand) load += v.echelon[j] == l;
    }
    std::stable_sort(cand.begin(), cand.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [load, l] : cand) out.push_back(l);
    return out;
  }

  // Leaves the blockage vertically: a route to the destination planned in another layer (in the
  // order of candidate_layers: a jammed flight, by_load, the least crowded round it first),
  // flown from here straight up or down onto it. The vertical way must keep every clearance
  // (buildings with the UAV radius, zones with their buffer) and have no other UAV within rpz of
  // it; false when no layer qualifies.
  bool change_layer(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st,
                    bool by_load = false) {
    const UavId id = v.ids[s];
    const int e = v.echelon[s];
    const Eigen::Vector3d p = v.pos_m[s];
    for (const int e2 : candidate_layers(v, s, sim, by_load)) {
      planner::Route r = plan_from_here(v, s, sim, e2);
      if (r.status == planner::PlanStatus::kStartBlocked) r = plan_from_nearby(v, s, sim, e2);
      if (r.status != planner::PlanStatus::kOk || r.waypoints_m.size() < 3) continue;
      if (!vertical_way_free(v, s, sim, r.waypoints_m[1])) continue;
      Command c = make_replan_command(v.tick + 1, id, p, r.waypoints_m);
      c.echelon = e2;
      sim.queue(std::move(c));
      sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
      spdlog::debug(
          "uav {} changes layer {} -> {} at t {:.1f} s after {:.1f} s held (blocked by {} {})", id,
          e, e2, v.t_s, v.t_s - st.episode_s, st.target.uav ? "uav" : "obstacle", st.target.index);
      st.active = st.holding = false;
      st.changing_layer = true;
      ++layer_changes_;
      return true;
    }
    return false;
  }

  // Does x keep every clearance exactly (buildings with the UAV radius, zones with their buffer
  // and margin), in the zones active now and, when zones switch, in every zone?
  bool point_clear(const Eigen::Vector3d& x, double t_s) const {
    return air_.clearance_m(x, t_s) > 0 &&
           (air_all_ == nullptr || air_all_->clearance_m(x, t_s) > 0);
  }
  // Do the points of the segment a -> b, 0.25 m apart, keep every clearance (b included, a not:
  // the caller decides about the point it starts from)?
  bool way_clear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t_s) const {
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.25)));
    for (int i = 1; i <= steps; ++i)
      if (!point_clear(a + (b - a) * (static_cast<double>(i) / steps), t_s)) return false;
    return true;
  }

  // The way from where the UAV hovers to top_m, the new route's climb top (the planner's origin
  // cell may sit a little off the UAV, so the way is a segment, not exactly vertical): every
  // point, 0.25 m apart, keeps every clearance; and no UAV in the way.
  bool vertical_way_free(const TickView& v, std::size_t s, const Simulation& sim,
                         const Eigen::Vector3d& top_m) const {
    const Eigen::Vector3d p = v.pos_m[s];
    const double z2_m = top_m.z();
    const double lo = std::min(p.z(), z2_m), hi = std::max(p.z(), z2_m);
    if (!point_clear(p, v.t_s) || !way_clear(p, top_m, v.t_s)) return false;
    // No other UAV near the way: within rpz horizontally, now or over the next 10 s on its
    // present velocity, on the side it moves to (above it going up, below going down, to hpz
    // past the new height; the blocker beside it at its own height is what it leaves).
    const auto& w = sim.world();
    for (std::size_t j = 0; j < w.size(); ++j) {
      if (j == s) continue;
      const Eigen::Vector3d& q = w.pos_m[j];
      const Eigen::Vector3d& u = w.vel_mps[j];
      for (double t = 0; t <= 10.0; t += 1.0) {
        const Eigen::Vector3d qt = q + u * t;
        const bool up = z2_m > p.z();
        if (up ? (qt.z() <= p.z() + 1.0 || qt.z() > hi + cfg_.sep.hpz_m)
               : (qt.z() >= p.z() - 1.0 || qt.z() < lo - cfg_.sep.hpz_m))
          continue;
        if ((qt.head<2>() - p.head<2>()).norm() < cfg_.sep.rpz_m) return false;
      }
    }
    return true;
  }

  // Joining the route at waypoint `corner_m` from p_m turns there onto the leg to next_m at an
  // angle the planner did not check (the route hugs buildings at its corners): the UAV runs on
  // past the corner by about the velocity loop's lag at corner speed plus the acceptance radius
  // (3 m) before it is on the new leg; that run-on and the way from its end to next_m must be
  // free too.
  bool corner_free(const planner::VoxelGrid& g, const Eigen::Vector3d& p_m,
                   const Eigen::Vector3d& corner_m, const Eigen::Vector3d& next_m) const {
    const Eigen::Vector2d in = (corner_m - p_m).head<2>();
    const double n = in.norm();
    if (n < 1e-6) return true;
    const Eigen::Vector3d over(corner_m.x() + in.x() / n * 3.0, corner_m.y() + in.y() / n * 3.0,
                               corner_m.z());
    return level_free(g, corner_m, over) && level_free(g, over, next_m);
  }

  // Can the UAV, moving at vel_mps, turn onto the straight leg to target_m in free cells? Its
  // velocity turns within about its stopping distance (the velocity loop brakes the old
  // component while it builds the new one), so the swing stays inside the triangle (here, the
  // stop point along the current track, target): its three sides are checked.
  bool swing_free(const planner::VoxelGrid& g, const Eigen::Vector3d& p_m,
                  const Eigen::Vector3d& vel_mps, const Eigen::Vector3d& target_m) const {
    if (!level_free(g, p_m, target_m)) return false;
    const double vh = vel_mps.head<2>().norm();
    if (vh < 0.5) return true;
    const double d_stop = vh * vh / std::max(cfg_.max_accel_mps2, 0.1) + 3.0;
    const Eigen::Vector3d stop(p_m.x() + vel_mps.x() / vh * d_stop,
                               p_m.y() + vel_mps.y() / vh * d_stop, p_m.z());
    if (!level_free(g, p_m, stop) || !level_free(g, stop, target_m)) return false;
    // The inside too, not only the sides (a building can sit wholly inside the triangle: default
    // had a UAV swing from 16 m/s into one): a fan of rays from p_m to the far side, one a grid
    // cell apart there, so every cell the triangle covers is crossed by a ray.
    const double far_m = (target_m - stop).head<2>().norm();
    const int rays = static_cast<int>(std::ceil(far_m / g.res_m));
    for (int k = 1; k < rays; ++k)
      if (!level_free(g, p_m, stop + (target_m - stop) * (static_cast<double>(k) / rays)))
        return false;
    return true;
  }

  // Is the UAV inside its layer's band? Not while it moves up or down to a new layer: the grid
  // says nothing of the buildings at the heights in between, so it flies no arc there (a threat
  // makes it hover in the column, which was checked free).
  static bool in_band(const planner::VoxelGrid& g, const Eigen::Vector3d& p_m) {
    return p_m.z() >= g.origin_m.z() - 0.5 && p_m.z() <= g.origin_m.z() + g.nz * g.res_m + 0.5;
  }

  bool level_free(const planner::VoxelGrid& g, const Eigen::Vector3d& a_m,
                  const Eigen::Vector3d& b_m) const {
    const double z_lo = g.origin_m.z() + 1e-6, z_hi = g.origin_m.z() + g.nz * g.res_m - 1e-6;
    const double z = std::clamp(a_m.z(), z_lo, z_hi);
    return planner::segment_free(g, {a_m.x(), a_m.y(), z}, {b_m.x(), b_m.y(), z});
  }

  // Can the UAV fly `vel` from where it is and still stop in free cells? Both the way it moves
  // now and the commanded way are checked over the stopping distance (braking at half the max
  // acceleration, as the controller does) plus 3 m, at least one second of the commanded velocity.
  bool step_free(const planner::VoxelGrid& g, const UavKinematics& me, const Eigen::Vector3d& vel) {
    if (!in_band(g, me.pos_m)) return false;
    const double v_now = me.vel_mps.head<2>().norm();
    const double d_stop = v_now * v_now / std::max(cfg_.max_accel_mps2, 0.1) + 3.0;
    auto clear = [&](const Eigen::Vector3d& dir, double len) {
      const double n = dir.head<2>().norm();
      if (n < 1e-9) return true;
      const Eigen::Vector3d d(dir.x() / n, dir.y() / n, 0);
      return level_free(g, me.pos_m, me.pos_m + d * len);
    };
    return clear(me.vel_mps, d_stop) && clear(vel, std::max(d_stop, vel.head<2>().norm()));
  }

  // The route still to fly from where the UAV is: to its next waypoint, then along the rest.
  static double route_left_m(const std::vector<Eigen::Vector3d>& r, std::uint32_t k,
                             const Eigen::Vector3d& p_m) {
    if (r.empty()) return 0;
    k = std::min<std::uint32_t>(k, static_cast<std::uint32_t>(r.size() - 1));
    double left = (r[k] - p_m).norm();
    for (std::size_t j = k + 1; j < r.size(); ++j) left += (r[j] - r[j - 1]).norm();
    return left;
  }

  // Has the flight cut its remaining route by kProgress_m within the last no_progress_s? A
  // flight in a crowded layer can resume after every manoeuvre and be caught by the next one at
  // once, for ever: in random-fleet-medium 20 flights did so in the lowest layer (150-200 UAVs,
  // three in four of them avoiding at any time) until the run ended, flying 2-4 km in their
  // last 300 s for a few hundred metres of progress. No single manoeuvre is wrong there; the
  // layer is saturated, so the watchdog (TrafficConfig::no_progress_s, 180 s) gives such a
  // flight what a holder gets: another layer.
  bool progressing(const TickView& v, std::size_t s, const Simulation& sim, AvoidState& st) const {
    const double left = route_left_m(sim.route(v.ids[s]), v.waypoint[s], v.pos_m[s]);
    if (st.best_t_s < 0 || left < st.best_left_m - kProgress_m) {
      st.best_left_m = left;
      st.best_t_s = v.t_s;
    }
    return v.t_s - st.best_t_s < cfg_.no_progress_s;
  }

  // A jammed flight brakes to a hover (no manoeuvre: the UAVs round it see a hovering threat)
  // and changes layer as a holder does (the nearest layer whose route and vertical way are free,
  // above first: in random-fleet-medium the lowest layer holds four times the top two
  // together); then, or when no layer takes it within jam_try_s, it flies on with a fresh
  // no_progress_s.
  void unjam(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st) {
    const UavId id = v.ids[s];
    st.active = st.holding = false;
    if (v.t_s - st.best_t_s >= cfg_.no_progress_s + cfg_.jam_try_s) {
      spdlog::debug(
          "uav {} jammed at ({:.1f}, {:.1f}, {:.1f}) at t {:.1f} s: no layer free, flies on", id,
          v.pos_m[s].x(), v.pos_m[s].y(), v.pos_m[s].z(), v.t_s);
      restart_progress(v, s, sim, st);
      sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
      return;
    }
    if (v.vel_mps[s].norm() <= kStill_mps && v.t_s - st.layer_try_s >= 1.0) {
      st.layer_try_s = v.t_s;
      if (change_layer(v, s, sim, st, true)) {
        restart_progress(v, s, sim, st);
        ++jam_layer_changes_;
        return;
      }
    }
    sim.queue(make_command(v.tick + 1, id, CommandKind::kHold));
  }

  void restart_progress(const TickView& v, std::size_t s, const Simulation& sim,
                        AvoidState& st) const {
    st.best_t_s = v.t_s;
    st.best_left_m = route_left_m(sim.route(v.ids[s]), v.waypoint[s], v.pos_m[s]);
  }

  void hold(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st) {
    if (!st.holding) {
      st.holding = true;
      st.hold_since_s = v.t_s;
      if (v.t_s - st.last_hold_s > kEpisodeGap_s) st.episode_s = v.t_s;
    }
    st.last_hold_s = v.t_s;
    sim.queue(make_command(v.tick + 1, v.ids[s], CommandKind::kHold));
  }

  // The route from where the UAV is (its height above the point below it) to its destination in
  // `echelon`: round every zone first when zones switch (a route through a zone that opens later
  // would need replanning again), else round those active now.
  planner::Route plan_from_here(const TickView& v, std::size_t s, const Simulation& sim,
                                int echelon) {
    return plan_from(v, s, sim, echelon, v.pos_m[s].head<2>());
  }
  planner::Route plan_from(const TickView& v, std::size_t s, const Simulation& sim, int echelon,
                           const Eigen::Vector2d& origin_m) {
    const UavId id = v.ids[s];
    planner::RouteRequest req;
    req.origin_m = origin_m;
    // From the UAV's height: a UAV above a roof lower than the layer (most of downtown-dense's
    // blocks) has no free column from the ground, and planned from there every replan and layer
    // change was kStartBlocked (session 6: UAVs 1 and 25 there held until the hold limit).
    req.origin_alt_m = std::max(0.0, v.pos_m[s].z());
    req.destination_m = sim.route(id).back().head<2>();
    req.echelon = echelon;
    req.planner = cfg_.planner_name;
    req.t_s = v.t_s;
    req.cruise_speed_mps = id < cruise_mps_.size() ? cruise_mps_[id] : 10.0;
    planner::Route r;
    if (replanner_all_) r = replanner_all_->plan(req);
    if (r.status != planner::PlanStatus::kOk) r = replanner_.plan(req);
    return r;
  }

  // A fresh route from where the UAV hovers (planned from its height, RouteRequest::
  // origin_alt_m), flown from the current position onto the new cruise.
  bool replan(const TickView& v, std::size_t s, Simulation& sim, AvoidState& st) {
    st.hold_since_s = v.t_s;  // next attempt after another timeout
    const UavId id = v.ids[s];
    planner::Route r = plan_from_here(v, s, sim, v.echelon[s]);
    if (r.status == planner::PlanStatus::kStartBlocked)
      r = plan_from_nearby(v, s, sim, v.echelon[s]);
    if (r.status != planner::PlanStatus::kOk || r.waypoints_m.size() < 3) return false;
    sim.queue(make_replan_command(v.tick + 1, id, v.pos_m[s], r.waypoints_m));
    sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
    st.active = false;
    st.holding = false;
    ++replans_;
    return true;
  }

  // A UAV can come to hover in air that is free but not plannable: outside every clearance
  // (buildings with the UAV radius, zones with their buffer), yet in a grid cell blocked by the
  // planning map's growth (zone_margin_m, half a cell), where a route along the margin's edge
  // left it after braking. Every route from there is kStartBlocked and every grid check of a way
  // from there fails (default, session 5: a holder 24 m from campus-L aborted after 180 s). The
  // way out, for the replan, the layer change and the rejoin alike: hop points up to two grid
  // cells away (eight directions, nearest first, then counter-clockwise from east) whose level
  // hop from p keeps every clearance exactly (way_clear, sampled every 0.25 m). from_hop(q) is
  // called for each in that order until one returns true (it commands a way out that flies the
  // hop first); false when none does.
  template <class FromHop>
  bool hop_out(const Eigen::Vector3d& p, double t_s, FromHop&& from_hop) const {
    const double res = air_.spec().resolution_m;
    for (const int ring : {1, 2})
      for (int k = 0; k < 8; ++k) {
        const double a = k * (std::numbers::pi / 4);
        const Eigen::Vector3d q(p.x() + ring * res * std::cos(a), p.y() + ring * res * std::sin(a),
                                p.z());
        if (way_clear(p, q, t_s) && from_hop(q)) return true;
      }
    return false;
  }

  // A route in `echelon` from the first hop point (hop_out) that the planner accepts; the UAV
  // flies the hop as its first leg. kStartBlocked when none does.
  planner::Route plan_from_nearby(const TickView& v, std::size_t s, const Simulation& sim,
                                  int echelon) {
    planner::Route r;
    r.status = planner::PlanStatus::kStartBlocked;
    hop_out(v.pos_m[s], v.t_s, [&](const Eigen::Vector3d& q) {
      r = plan_from(v, s, sim, echelon, q.head<2>());
      return r.status == planner::PlanStatus::kOk;
    });
    return r;
  }

  // The simulation's departure tick of a scheduled time (Simulation::add_flight's rounding).
  static std::int64_t departure_tick(double t_s, double dt_s) {
    return std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil(t_s / dt_s - 1e-9)));
  }

  // Departures are held on the ground (WAITING) while their climb column or the first seconds of
  // their first cruise leg are in conflict with a UAV in the air, instead of taking off into it;
  // re-checked every tick, for at most max_ground_hold_s past the scheduled time (then it goes).
  // Departures let go this tick count against the ones after them in the list (the order they
  // fell due): two pads a few metres apart due together otherwise climbed side by side.
  void hold_departures(const TickView& v, Simulation& sim) {
    const auto& rec = sim.records();
    dt_s_ = v.dt_s;
    for (; known_ < rec.size(); ++known_) {
      const FlightRecord& r = rec[known_];
      if (r.phase != Phase::kWaiting || r.external) continue;
      due_.emplace_back(departure_tick(r.scheduled_departure_s, v.dt_s),
                        static_cast<UavId>(known_));
      std::push_heap(due_.begin(), due_.end(), std::greater<>());
    }
    const std::int64_t next = v.tick + 1;
    while (!due_.empty() && due_.front().first <= next) {
      ground_.push_back(due_.front().second);
      std::pop_heap(due_.begin(), due_.end(), std::greater<>());
      due_.pop_back();
    }
    std::size_t keep = 0;
    leaving_.clear();
    for (const UavId id : ground_) {
      const FlightRecord& r = rec[id];
      if (r.phase != Phase::kWaiting) continue;
      const ClimbPath path = departure_path(sim, id);
      if (v.t_s - r.scheduled_departure_s >= cfg_.max_ground_hold_s) {
        spdlog::debug("uav {} departs after {:.0f} s held on the ground", id,
                      v.t_s - r.scheduled_departure_s);
        leaving_.push_back(path);
        continue;
      }
      if (!departure_blocked(v, sim, path)) {
        leaving_.push_back(path);
        continue;
      }
      sim.queue(make_command(next, id, CommandKind::kHold));
      if (id >= ground_held_.size()) ground_held_.resize(id + 1, 0);
      if (ground_held_[id] == 0) ++ground_held_flights_;
      ground_held_[id] = 1;
      ++ground_hold_ticks_;
      ground_[keep++] = id;
    }
    ground_.resize(keep);
  }

  // A nominal vertical start: straight up from `from_m` at the climb rate to the height of
  // `top_m`, then along the first leg (unit direction `dir`, `leg_m` long) at `speed_mps`.
  struct ClimbPath {
    Eigen::Vector3d from_m{0, 0, 0};
    double top_z_m = 0;
    Eigen::Vector2d dir{0, 0};
    double leg_m = 0, speed_mps = 0, climb_s = 0;
    bool valid = false;
    Eigen::Vector3d at(double t) const {
      if (t <= climb_s) {
        const double z = climb_s > 0 ? from_m.z() + (top_z_m - from_m.z()) * (t / climb_s) : top_z_m;
        return {from_m.x(), from_m.y(), z};
      }
      const double d = std::min(leg_m, (t - climb_s) * speed_mps);
      return {from_m.x() + dir.x() * d, from_m.y() + dir.y() * d, top_z_m};
    }
  };
  // The climb of flight `id` from `from_m` up its route's column (route[1]) and onto its first
  // leg (route[1] -> route[2]), flown from from_m's ground point; invalid without a first leg.
  ClimbPath climb_path(const Simulation& sim, UavId id, const Eigen::Vector3d& from_m) const {
    ClimbPath c;
    const auto& r = sim.route(id);
    if (r.size() < 3) return c;
    c.valid = true;
    c.from_m = from_m;
    c.top_z_m = r[1].z();
    const Eigen::Vector2d leg = (r[2] - r[1]).head<2>();
    c.leg_m = leg.norm();
    if (c.leg_m > 1e-9) c.dir = leg / c.leg_m;
    c.speed_mps = id < cruise_mps_.size() ? cruise_mps_[id] : cfg_.params.max_speed_mps;
    c.climb_s = std::max(0.0, c.top_z_m - from_m.z()) / std::max(cfg_.max_climb_mps, 0.1);
    return c;
  }
  // A nominal end of flight: level from `from_m` straight to the column top `top_m` at
  // `speed_mps` (its height reached on the way), then straight down at the descent rate to
  // ground_z_m, and there.
  struct LandPath {
    Eigen::Vector3d from_m{0, 0, 0}, top_m{0, 0, 0};
    double ground_z_m = 0, rate_mps = 1, level_s = 0;
    bool valid = false;
    Eigen::Vector3d at(double t) const {
      if (t <= level_s) return level_s > 0 ? Eigen::Vector3d(from_m + (top_m - from_m) * (t / level_s)) : top_m;
      return {top_m.x(), top_m.y(), std::max(ground_z_m, top_m.z() - rate_mps * (t - level_s))};
    }
  };
  ClimbPath departure_path(const Simulation& sim, UavId id) const {
    const auto& r = sim.route(id);
    return r.empty() ? ClimbPath{} : climb_path(sim, id, r[0]);
  }

  // Would the flight, departing now, meet a UAV in the air or one departing with it? Its nominal
  // path (straight up the climb column at the climb rate, then kDepartureLegS_s along the first
  // leg at its cruise speed) against every airborne UAV (path_meets) and against the nominal
  // paths of the departures let go this tick.
  bool departure_blocked(const TickView& v, const Simulation& sim, const ClimbPath& c) const {
    if (!c.valid) return false;
    const double horizon_s = c.climb_s + kDepartureLegS_s;
    auto at = [&](double t) { return c.at(t); };
    for (const ClimbPath& o : leaving_)
      if (paths_meet(at, [&](double t) { return o.at(t); }, horizon_s)) return true;
    return path_meets(v, sim, c.from_m, cfg_.sep.rpz_m + c.speed_mps * kDepartureLegS_s, horizon_s,
                      at, [](std::size_t) { return false; });
  }

  // Do two nominal paths come within rpz horizontally and hpz vertically at one of the times
  // 0, 0.5, ... horizon_s?
  template <class A, class B>
  bool paths_meet(A&& a, B&& b, double horizon_s) const {
    for (double t = 0; t <= horizon_s; t += 0.5) {
      const Eigen::Vector3d p = a(t), q = b(t);
      if ((p.head<2>() - q.head<2>()).norm() < cfg_.sep.rpz_m &&
          std::abs(p.z() - q.z()) < cfg_.sep.hpz_m)
        return true;
    }
    return false;
  }

  // This tick's slots for the holds' path queries, once per tick (positions do not change within
  // it): the slot grid, and what each slot is predicted to do. A UAV of ours in TAKEOFF flies its
  // route: up its column to the top, then along its first leg (its ClimbPath from where it is).
  // Every other UAV is extrapolated in a straight line at its velocity. (Extrapolated, a
  // climbing UAV kept rising for ever, so a departure 5 m from its pad and 2.4 s behind it was
  // let go and met it at the top as it turned onto its leg: policies `single` and `heading`,
  // seed 29, a severe LoS at 7.6 m.) The grid indexes a climber at its cruise speed, the fastest
  // it can move horizontally in the prediction, so the grid's bound still holds.
  void index_slots(const TickView& v, const Simulation& sim) const {
    if (slot_grid_tick_ == v.tick) return;
    const std::size_t n = v.ids.size();
    intent_.assign(n, ClimbPath{});
    land_.assign(n, LandPath{});
    bound_vel_.assign(v.vel_mps.begin(), v.vel_mps.end());
    for (std::size_t j = 0; j < n; ++j) {
      if (external(sim, j)) continue;
      const UavId id = v.ids[j];
      const double vh = v.vel_mps[j].head<2>().norm();
      const double cruise = id < cruise_mps_.size() ? cruise_mps_[id] : cfg_.params.max_speed_mps;
      if (v.phase[j] == Phase::kCruise) {
        // On the way to its column top, to land: there, then down.
        const auto& r = sim.route(id);
        const std::size_t m = r.size();
        if (m < 2 || v.waypoint[j] + 2 != m || (r[m - 1] - r[m - 2]).head<2>().norm() > 1e-6)
          continue;
        LandPath& l = land_[j];
        l.valid = true;
        l.from_m = v.pos_m[j];
        l.top_m = r[m - 2];
        l.ground_z_m = r[m - 1].z();
        l.rate_mps = std::max(cfg_.max_descent_mps, 0.1);
        l.level_s = (l.top_m - l.from_m).head<2>().norm() / std::max(cruise, 0.1);
        bound_vel_[j] = Eigen::Vector3d(std::max(vh, cruise), 0, v.vel_mps[j].z());
        continue;
      }
      if (v.phase[j] != Phase::kTakeoff || v.waypoint[j] > 1) continue;
      intent_[j] = climb_path(sim, id, v.pos_m[j]);
      if (!intent_[j].valid) continue;
      bound_vel_[j] = Eigen::Vector3d(std::max(vh, intent_[j].speed_mps), 0, v.vel_mps[j].z());
    }
    slot_grid_.build(v.pos_m, bound_vel_);
    slot_grid_tick_ = v.tick;
  }

  // Where slot j is predicted t seconds from now (index_slots).
  Eigen::Vector3d predicted(const TickView& v, std::size_t j, double t) const {
    if (intent_[j].valid) return intent_[j].at(t);
    if (land_[j].valid) return land_[j].at(t);
    return v.pos_m[j] + v.vel_mps[j] * t;
  }

  // Does a nominal path at(t), t in [0, horizon_s] (within reach_m of o_m horizontally), meet
  // another UAV's prediction (predicted), sampled every 0.5 s? Meeting: a horizontal distance
  // under rpz with a vertical one under hpz. skip(j): slots not to count. hit: the first slot
  // met (when not null).
  template <class At, class Skip>
  bool path_meets(const TickView& v, const Simulation& sim, const Eigen::Vector3d& o_m,
                  double reach_m, double horizon_s, At&& at, Skip&& skip,
                  std::size_t* hit = nullptr) const {
    // The slots' grid, once per tick: the queries come from every waiting departure, every
    // landing at its column top and every climb, so a scan of every slot per query grew as N^2.
    index_slots(v, sim);
    return slot_grid_.any_near(o_m, reach_m, horizon_s, [&](std::size_t j) {
      if (skip(j)) return false;
      // Too far to meet it within the horizon at the speeds involved.
      if ((v.pos_m[j].head<2>() - o_m.head<2>()).norm() >
          reach_m + bound_vel_[j].head<2>().norm() * horizon_s)
        return false;
      if (!paths_meet(at, [&](double t) { return predicted(v, j, t); }, horizon_s)) return false;
      if (hit != nullptr) *hit = j;
      return true;
    });
  }

  // Climbs are held in their column (a hover, AVOIDING) while the rest of the climb would meet
  // other traffic, as departures are held on the ground: the departure hold sees the column only
  // from the ground, and a UAV that took off climbed into its layer whatever came over it since
  // (a cruiser that turned, one circling another, a landing: of 14 severe LoS traced in session 8,
  // 10 had a UAV in TAKEOFF). Each tick, a UAV of ours in TAKEOFF checks its climb from where it
  // is (climb_blocked: its ClimbPath, the rest of the column and kDepartureLegS_s of its first
  // leg, against every other UAV's prediction). When it is blocked and the point where it can
  // stop (braking at half its acceleration) is clear for as long (hover_blocked), it hovers there;
  // when it cannot stop clear it climbs on (a UAV in its column is a threat the layers' traffic
  // gives way to). A held climb is let go as soon as its way up is clear again, or after
  // max_climb_hold_s from the flight's first climb hold (logged with its blocker; it then climbs
  // and is not held again). Climbs do not wait for UAVs behind them: climbers lower in the
  // column (or as high and of lower rank), which wait for them instead, nor a landing held at its
  // column top right above them (held for them: they go first, and the lander, in its layer,
  // manoeuvres round a climber as it does round any UAV in a column). So no two of them wait on
  // each other.
  void hold_climbs(const TickView& v, Simulation& sim) {
    if (cfg_.max_climb_hold_s <= 0) return;
    for (std::size_t s = 0; s < v.ids.size(); ++s) {
      if (external(sim, s)) continue;
      const UavId id = v.ids[s];
      climb_.reach(id);
      double& since = climb_.since[id];
      const Phase ph = v.phase[s];
      if (since < 0 && ph != Phase::kTakeoff) continue;
      if (since >= 0) {
        if (ph != Phase::kAvoiding) {
          since = -1;  // something else flies it now (a zone replan, say)
          continue;
        }
        std::size_t hit = s;
        const bool blocked = climb_blocked(v, sim, s, &hit);
        if (blocked && v.t_s - climb_.first[id] >= cfg_.max_climb_hold_s) {
          spdlog::debug(
              "uav {} climbs after {:.0f} s held in its column at ({:.1f}, {:.1f}, {:.1f}): "
              "hold limit, still blocked by uav {}",
              id, v.t_s - climb_.first[id], v.pos_m[s].x(), v.pos_m[s].y(), v.pos_m[s].z(),
              v.ids[hit]);
          ++climb_give_ups_;
        }
        if (!blocked || v.t_s - climb_.first[id] >= cfg_.max_climb_hold_s) {
          sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
          since = -1;
          continue;
        }
        ++climb_hold_ticks_;
        continue;
      }
      if (v.waypoint[s] > 1) continue;
      if (climb_.first[id] >= 0 && v.t_s - climb_.first[id] >= cfg_.max_climb_hold_s) continue;
      std::size_t hit = s;
      if (!climb_blocked(v, sim, s, &hit) || hover_blocked(v, sim, s)) continue;
      spdlog::trace("uav {} holds its climb at ({:.1f}, {:.1f}, {:.1f}) at t {:.1f} s for uav {}",
                    id, v.pos_m[s].x(), v.pos_m[s].y(), v.pos_m[s].z(), v.t_s, v.ids[hit]);
      sim.queue(make_command(v.tick + 1, id, CommandKind::kHold));
      since = v.t_s;
      if (climb_.first[id] < 0) climb_.first[id] = v.t_s;
      ++climb_holds_;
      ++climb_hold_ticks_;
    }
  }

  bool climb_held(UavId id) const { return climb_.held(id); }
  bool landing_held(UavId id) const {
    return landing_.held(id);
  }

  // The UAVs a climb in slot s does not wait for (see hold_climbs): itself; climbers below it in
  // the column (in TAKEOFF or held), or as high and of lower rank; a landing held right above it
  // (within rpz horizontally), whose descent it blocks.
  bool climb_ignores(const TickView& v, const Simulation& sim, std::size_t s,
                     std::size_t j) const {
    if (j == s) return true;
    const Eigen::Vector3d& p = v.pos_m[s];
    const Eigen::Vector3d& q = v.pos_m[j];
    const UavId id = v.ids[j];
    if (intent_[j].valid || climb_held(id))
      return q.z() < p.z() || (q.z() == p.z() && outranks(sim, v.ids[s], id));
    return landing_held(id) && q.z() > p.z() &&
           (q.head<2>() - p.head<2>()).norm() < cfg_.sep.rpz_m;
  }

  // Would slot s, climbing on from where it is (its ClimbPath: the rest of the column and
  // kDepartureLegS_s of its first leg), meet another UAV (path_meets, climb_ignores)?
  bool climb_blocked(const TickView& v, const Simulation& sim, std::size_t s,
                     std::size_t* hit) const {
    const ClimbPath c = climb_path(sim, v.ids[s], v.pos_m[s]);
    if (!c.valid) return false;
    index_slots(v, sim);
    return path_meets(
        v, sim, c.from_m, cfg_.sep.rpz_m + c.speed_mps * kDepartureLegS_s,
        c.climb_s + kDepartureLegS_s, [&](double t) { return c.at(t); },
        [&](std::size_t j) { return climb_ignores(v, sim, s, j); }, hit);
  }

  // Would slot s, braking now to a hover in its column (at half its acceleration), meet another
  // UAV there within the time its climb would take (path_meets, climb_ignores)? Climbers in
  // TAKEOFF do not count: those below wait for it, those above rise away from where it stops
  // (two climbs a few metres apart within hpz of each other are in LoS now, whatever the lower
  // one does; stopping it is what separates them).
  bool hover_blocked(const TickView& v, const Simulation& sim, std::size_t s) const {
    const ClimbPath c = climb_path(sim, v.ids[s], v.pos_m[s]);
    const Eigen::Vector3d p = v.pos_m[s];
    const double vz = std::max(0.0, v.vel_mps[s].z());
    const double stop_z = p.z() + vz * vz / std::max(cfg_.max_accel_mps2, 0.1);
    auto at = [&](double t) -> Eigen::Vector3d {
      return {p.x(), p.y(), std::min(stop_z, p.z() + vz * t)};
    };
    return path_meets(
        v, sim, p, cfg_.sep.rpz_m, c.climb_s + kDepartureLegS_s, at,
        [&](std::size_t j) { return intent_[j].valid || climb_ignores(v, sim, s, j); });
  }

  // Landings are held at the top of their descent column (a hover, AVOIDING) while the descent
  // would meet other traffic below, as departures are held on the ground: a UAV in LANDING does
  // not manoeuvre, so one descending onto a layer that a cruiser is about to cross leaves the
  // cruiser alone to resolve it, often too late (random-fleet-medium, session 6: 11 of 19
  // severe LoS were a landing UAV against a cruising or avoiding one, most at the other's
  // height, e.g. a descent begun 12 m above a cruiser's route 15 m behind it). Re-checked every
  // tick, for at most max_landing_hold_s; a manoeuvre of the traffic layer (a threat met while
  // hovering) ends the hold, and the way back leads to the column top again.
  void hold_landings(const TickView& v, Simulation& sim) {
    for (std::size_t s = 0; s < v.ids.size(); ++s) {
      if (external(sim, s)) continue;
      const UavId id = v.ids[s];
      landing_.reach(id);
      double& since = landing_.since[id];
      const Phase ph = v.phase[s];
      // Neither held nor landing: nothing to look at (most slots, every tick).
      if (since < 0 && ph != Phase::kLanding) continue;
      const auto& r = sim.route(id);
      const std::size_t n = r.size();
      if (n < 2 || (r[n - 1] - r[n - 2]).head<2>().norm() > 1e-6) {
        since = -1;
        continue;
      }
      if (since >= 0) {
        if (ph != Phase::kAvoiding || (id < state_.size() && state_[id].active)) {
          since = -1;  // something else flies it now
          continue;
        }
        if (v.t_s - landing_.first[id] >= cfg_.max_landing_hold_s ||
            !descent_blocked(v, sim, s, r[n - 1])) {
          sim.queue(make_command(v.tick + 1, id, CommandKind::kRelease));
          since = -1;
          continue;
        }
        ++landing_hold_ticks_;
        continue;
      }
      // LANDING, heading for the touchdown point, at the top or still able to stop in its layer.
      if (ph != Phase::kLanding || v.waypoint[s] + 1 != n || !may_hold_descent(v, s, r[n - 2]))
        continue;
      // The limit counts from the flight's first landing hold, however many came between.
      if (landing_.first[id] >= 0 && v.t_s - landing_.first[id] >= cfg_.max_landing_hold_s)
        continue;
      if (!descent_blocked(v, sim, s, r[n - 1])) continue;
      sim.queue(make_command(v.tick + 1, id, CommandKind::kHold));
      since = v.t_s;
      if (landing_.first[id] < 0) landing_.first[id] = v.t_s;
      ++landing_holds_;
      ++landing_hold_ticks_;
    }
  }

  // May a landing in slot s be held where it is? At the top of its column (not yet 0.5 m below
  // it), or lower while it can still stop (braking at half its acceleration) inside its layer's
  // band, where it may manoeuvre. A landing that had begun its descent was never held: one that
  // came back to its column top from a manoeuvre 1 m low descended past a climb held 10 m beside
  // its column (policies `heading`, `length`, `single`, seed 8, a severe LoS at 10.6 m).
  bool may_hold_descent(const TickView& v, std::size_t s, const Eigen::Vector3d& top_m) const {
    const Eigen::Vector3d& p = v.pos_m[s];
    if (p.z() >= top_m.z() - 0.5) return true;
    const int e = v.echelon[s];
    const auto& layers = air_.spec().echelons;
    if (e < 0 || static_cast<std::size_t>(e) >= layers.size()) return false;
    const double vz = std::max(0.0, -v.vel_mps[s].z());
    return p.z() - vz * vz / std::max(cfg_.max_accel_mps2, 0.1) >= layers[e].floor_m;
  }

  // Would the UAV in slot s, descending now straight down its column to ground_m at the descent
  // rate, meet another UAV (path_meets)? UAVs flying level within hpz of its height are not
  // counted: they are its layer's traffic, which the avoidance resolves and which the descent
  // leaves (holding would keep it among them).
  bool descent_blocked(const TickView& v, const Simulation& sim, std::size_t s,
                       const Eigen::Vector3d& ground_m) const {
    const Eigen::Vector3d p = v.pos_m[s];
    const Eigen::Vector3d top(ground_m.x(), ground_m.y(), p.z());
    const double rate = std::max(cfg_.max_descent_mps, 0.1);
    const double descent_s = std::max(0.0, p.z() - ground_m.z()) / rate;
    auto at = [&](double t) -> Eigen::Vector3d {
      return {top.x(), top.y(), std::max(ground_m.z(), top.z() - rate * t)};
    };
    auto skip = [&](std::size_t j) {
      if (j == s) return true;
      const bool level = (v.phase[j] == Phase::kCruise || v.phase[j] == Phase::kAvoiding) &&
                         !climb_held(v.ids[j]);
      return level && std::abs(v.pos_m[j].z() - p.z()) < cfg_.sep.hpz_m;
    };
    return path_meets(v, sim, top, cfg_.sep.rpz_m, descent_s, at, skip);
  }

  struct Best {
    bool any = false;
    double t_in = 0, tcpa = 0;
    std::uint32_t id = 0;
  };

  TrafficConfig cfg_;
  const Airspace& air_;
  std::span<const traffic::MovingObstacleSpec> obstacles_;
  ConflictStage detection_;         // the detector and the event tracker
  std::vector<AvoidState> state_;   // by id
  std::vector<double> cruise_mps_;  // by id
  std::vector<Best> best_;          // by slot, from the last detection
  bool fresh_ = false;
  std::vector<std::pair<int, std::shared_ptr<const planner::VoxelGrid>>> grids_;
  double grid_tick_t_ = -1;
  planner::RoutePlanner replanner_;
  std::unique_ptr<planner::RoutePlanner> replanner_all_;  // round every zone (timed zones only)
  const Airspace* air_all_ = nullptr;
  std::vector<double> changes_;
  std::unique_ptr<Controller> guide_;           // the controller's guidance, for flown_free
  std::vector<Eigen::Vector3d> flown_scratch_;  // the way back flown_free predicts
  static constexpr int kFlownTries = 3;         // flown-path predictions per rejoin attempt
  static constexpr double kEpisodeGap_s = 30.0;
  static constexpr double kStill_mps = 0.5;
  static constexpr double kProgress_m = 50.0;  // a cut in the remaining route that counts
  static constexpr double kDepartureLegS_s = 5.0;
  static constexpr double kLoadRadius_m = 300.0;  // a layer's crowd round a UAV changing layer
  // Ground holds: flights due to depart, as a min-heap of (departure tick, id); those due and
  // being held, in the order they fell due.
  std::vector<std::pair<std::int64_t, UavId>> due_;
  std::vector<UavId> ground_;
  std::size_t known_ = 0;                  // records registered in due_
  std::vector<std::uint8_t> ground_held_;  // by id: held at least once
  std::uint64_t ground_held_flights_ = 0;
  std::uint64_t ground_hold_ticks_ = 0;
  // Per flight (by id) of one kind of hold: the start of its present hold and of its first one,
  // < 0: none. reach(id) makes room for id.
  struct HoldClock {
    std::vector<double> since, first;
    void reach(UavId id) {
      if (id < since.size()) return;
      since.resize(id + 1, -1.0);
      first.resize(id + 1, -1.0);
    }
    bool held(UavId id) const { return id < since.size() && since[id] >= 0; }
  };
  HoldClock landing_;  // landing holds at the column top
  std::uint64_t landing_holds_ = 0;
  std::uint64_t landing_hold_ticks_ = 0;
  HoldClock climb_;  // climb holds in the column
  std::uint64_t climb_holds_ = 0;
  std::uint64_t climb_hold_ticks_ = 0;
  std::uint64_t climb_give_ups_ = 0;
  std::vector<ClimbPath> leaving_;  // departures let go this tick (hold_departures)
  // path_meets' index of this tick's slots, their predictions and speed bounds (index_slots).
  mutable SlotGrid slot_grid_;
  mutable std::int64_t slot_grid_tick_ = -1;
  mutable std::vector<ClimbPath> intent_;          // by slot; valid: a climb of ours
  mutable std::vector<LandPath> land_;             // by slot; valid: ours, to its column top
  mutable std::vector<Eigen::Vector3d> bound_vel_;  // by slot
  double dt_s_ = 0.1;
  std::uint64_t replans_ = 0;
  std::uint64_t layer_changes_ = 0;
  std::uint64_t hold_aborts_ = 0;
  std::uint64_t jam_layer_changes_ = 0;  // of layer_changes_, those of jammed flights
  std::uint64_t rejoins_ = 0;
  std::uint64_t retargets_ = 0;
};

TrafficConfig traffic_config(const Scenario& sc) {
  TrafficConfig tc;
  tc.sep = sc.separation;
  tc.avoid = sc.avoidance;
  tc.params.margin_m = sc.avoidance.margin_m;
  tc.params.lookahead_s = sc.separation.lookahead_s;
  tc.params.max_speed_mps = sc.uav.max_speed_mps;
  // The velocity loop turns at its full acceleration budget (down to its last a_max / gain =
  // 2 m/s of difference, then within 1 / gain = 0.5 s).
  tc.params.turn_accel_mps2 = sc.uav.max_accel_mps2;
  tc.uav_radius_m = sc.uav.radius_m;
  tc.max_accel_mps2 = sc.uav.max_accel_mps2;
  tc.max_climb_mps = sc.uav.max_climb_mps;
  tc.max_descent_mps = sc.uav.max_descent_mps;
  tc.detect_every_ticks =
      sc.separation.interval_s > 0
          ? std::max<std::int64_t>(1, std::llround(sc.separation.interval_s / sc.sim.dt_s))
          : 1;
  tc.planner_name = sc.fleet.planner;
  return tc;
}

TrafficHook::TrafficHook(const TrafficConfig& cfg, const planner::Airspace& air,
                         std::span<const traffic::MovingObstacleSpec> obstacles,
                         std::size_t flights, std::span<const double> cruise_mps)
    : impl_(std::make_unique<Impl>(cfg, air, obstacles, flights, cruise_mps)) {}
TrafficHook::~TrafficHook() = default;
void TrafficHook::on_tick(const TickView& v, Simulation& sim) { impl_->on_tick(v, sim); }
void TrafficHook::finish(double t_s) { impl_->finish(t_s); }
void TrafficHook::set_cruise(UavId id, double cruise_mps) { impl_->set_cruise(id, cruise_mps); }
const traffic::EventTracker& TrafficHook::tracker() const { return impl_->tracker(); }
void TrafficHook::set_zone_schedule(const planner::Airspace* all, std::vector<double> changes) {
  impl_->set_zone_schedule(all, std::move(changes));
}
std::uint64_t TrafficHook::replans() const { return impl_->replans(); }

std::unique_ptr<TrafficLayer> make_traffic_layer(const Scenario& scenario,
                                                 const planner::Airspace& air,
                                                 std::span<const double> cruise_mps) {
  return std::make_unique<TrafficHook>(traffic_config(scenario), air, scenario.obstacles,
                                       cruise_mps.size(), cruise_mps);
}

}  // namespace skylane::sim
