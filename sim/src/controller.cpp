#include "skylane/sim/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skylane/sim/random.hpp"

namespace skylane::sim {

// std::remainder(x, 2 pi) (2 pi as the double 6.283185307179586, twice the double pi), exactly,
// for the difference of two headings (atan2 values, so |x| <= 2 pi): x itself within [-pi, pi]
// (a tie at +-pi goes to the even quotient, 0), else x -+ 2 pi, which is exact (Sterbenz: x and
// 2 pi within a factor of two) and the quotient's only other choice; a zero result keeps the
// sign of x, as remainder's does. Larger |x| is left to std::remainder.
double wrap_turn_rad(double x) {
  constexpr double kPi = 3.141592653589793, kTwoPi = 6.283185307179586;
  if (x >= -kPi && x <= kPi) return x;
  if (x > kPi && x <= kTwoPi) return x - kTwoPi;
  if (x < -kPi && x >= -kTwoPi) {
    const double r = x + kTwoPi;
    return r == 0 ? -0.0 : r;
  }
  return std::remainder(x, kTwoPi);
}

Controller::Controller(const UavParams& params, const ControllerConfig& config)
    : params_(params),
      config_(config),
      brake_mps2_(0.5 * params.max_accel_mps2),
      lag_mps_(brake_mps2_ / params.velocity_gain_per_s),
      lateral_mps2_(kLateralShare * params.max_accel_mps2) {
  gps_decay_ = config.gps_tau_s > 0 ? std::exp(-config.dt_s / config.gps_tau_s) : 0.0;
  gps_drive_ = std::sqrt(1.0 - gps_decay_ * gps_decay_);
}

Phase Controller::route_phase(std::uint32_t k, std::size_t n) {
  if (k + 1 >= n) return Phase::kLanding;
  if (k <= 1) return Phase::kTakeoff;
  return Phase::kCruise;
}

double Controller::speed_limit(const Eigen::Vector3d& u, double cruise_mps) const {
  double s = params_.max_speed_mps;
  const double h = std::hypot(u.x(), u.y());
  if (h > 1e-12) s = std::min(s, cruise_mps / h);
  if (u.z() > 1e-12) s = std::min(s, params_.max_climb_mps / u.z());
  if (u.z() < -1e-12) s = std::min(s, params_.max_descent_mps / -u.z());
  return std::max(s, 0.0);
}

Eigen::Vector3d Controller::clamp_velocity(const Eigen::Vector3d& v, double cruise_mps) const {
  const double n = v.norm();
  if (n <= 0) return Eigen::Vector3d::Zero();
  return v / n * std::min(n, speed_limit(v / n, cruise_mps));
}

Eigen::Vector3d Controller::wanted_velocity(const Eigen::Vector3d& pos,
                                            const Eigen::Vector3d& target, double cruise_mps,
                                            double end_speed_mps) const {
  const Eigen::Vector3d d = target - pos;
  const double dist = d.norm();
  if (dist <= 1e-9) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d u = d / dist;
  const double brake = 0.5 * params_.max_accel_mps2;
  const double s = std::min(speed_limit(u, cruise_mps),
                            std::sqrt(end_speed_mps * end_speed_mps + 2 * brake * dist));
  return u * s;
}

double Controller::corner_speed(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                                double cruise) const {
  const std::size_t n = route.size();
  if (k + 1 >= n) return 0;  // the destination: stop there
  if (k == 0) return speed_limit(Eigen::Vector3d::UnitZ(), cruise);
  // The legs into and out of the corner, skipping repeated points (planners emit them where an
  // arc meets a straight): a repeat is not a stop, the corner is between the distinct neighbours.
  constexpr double kSame = 1e-6;
  std::size_t b = k + 1;
  while (b < n && (route[b] - route[k]).norm() <= kSame) ++b;
  if (b >= n) return 0;  // only repeats of the destination's column top follow
  const Eigen::Vector3d out = route[b] - route[k];
  const double l_out = out.norm();
  const double v_out = speed_limit(out / l_out, cruise);
  std::size_t a = k;
  while (a > 0 && (route[k] - route[a - 1]).norm() <= kSame) --a;
  if (a == 0) return v_out;  // a route flown from where the UAV is: no incoming leg
  const Eigen::Vector3d in = route[k] - route[a - 1];
  const double l_in = in.norm();
  const double v_in = speed_limit(in / l_in, cruise);
  const double c = std::clamp(in.dot(out) / (l_in * l_out), -1.0, 1.0);
  const double turn = std::acos(c);  // [0, pi]
  if (turn < 1e-3) return std::min(v_in, v_out);
  // The turn at lateral acceleration a_lat on the largest arc that (1) fits the corner, tangent
  // to both legs no farther than half of the shorter one from the corner (so consecutive arc
  // corners of a smoothed route do not overlap: for chords of length L turning theta each this is
  // the arc's own radius L / (2 tan(theta / 2))), and (2) cuts the corner by at most the
  // acceptance radius: r (1 / cos(theta / 2) - 1) <= r_acc. Speed sqrt(a_lat r).
  const double half = 0.5 * turn;
  const double r_fit = 0.5 * std::min(l_in, l_out) / std::tan(half);
  const double cut = 1.0 / std::max(std::cos(half), 1e-9) - 1.0;
  // A quarter of the acceptance radius: the velocity loop's lag (speed / gain) widens the turn
  // by about as much again, and the planners' routes may run 1 m off a wall (downtown-dense's
  // 6 m corridors at 1 m cells). With half (0.75 m at 1.5 m), a UAV there swung 2.4 m inside a
  // smoothed S-bend at 8 m/s and touched a building, avoidance on or off (session 6).
  const double r_cut = 0.25 * params_.acceptance_radius_m / cut;
  const double v_turn = std::sqrt(kLateralShare * params_.max_accel_mps2 * std::min(r_fit, r_cut));
  return std::min({v_in, v_out, v_turn});
}

// The route facts computed on each call.
struct Controller::DirectFacts {
  const Controller& c;
  std::span<const Eigen::Vector3d> route;
  double cruise_mps;
  double corner(std::uint32_t j) const { return c.corner_speed(route, j, cruise_mps); }
  double leg_in(std::uint32_t j) const { return (route[j] - route[j - 1]).norm(); }
  Eigen::Vector3d dir_in(std::uint32_t j) const {
    const Eigen::Vector3d leg = route[j] - route[j - 1];
    return leg / leg.norm();
  }
  TurnGeometry turn(std::uint32_t k) const { return turn_geometry(route, k); }
};

// The route facts memoised in a RouteMemo of this route and cruise speed (filled on first use).
struct Controller::MemoFacts {
  const Controller& c;
  std::span<const Eigen::Vector3d> route;
  double cruise_mps;
  RouteMemo& m;
  double corner(std::uint32_t j) const {
    double& v = m.wp[j].corner_mps;
    if (std::isnan(v)) v = c.corner_speed(route, j, cruise_mps);
    return v;
  }
  double leg_in(std::uint32_t j) const { return leg(j).leg_in_m; }
  const Eigen::Vector3d& dir_in(std::uint32_t j) const { return leg(j).dir_in; }
  const TurnGeometry& turn(std::uint32_t k) const {
    if (m.turn_k != k) {
      m.turn = turn_geometry(route, k);
      m.turn_k = k;
    }
    return m.turn;
  }
  // The leg into j, its length and direction filled together (the direction's division by the
  // length is the one DirectFacts::dir_in does).
  const WaypointMemo& leg(std::uint32_t j) const {
    WaypointMemo& e = m.wp[j];
    if (std::isnan(e.leg_in_m)) {
      const Eigen::Vector3d l = route[j] - route[j - 1];
      e.leg_in_m = l.norm();
      e.dir_in = l / e.leg_in_m;
    }
    return e;
  }
};

double Controller::approach_speed(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                                  const Eigen::Vector3d& pos_m, double cruise_mps,
                                  double limit_mps) const {
  return approach_speed_with(DirectFacts{*this, route, cruise_mps}, route, k,
                             (route[k] - pos_m).norm(), limit_mps);
}

template <class Facts>
double Controller::approach_speed_with(const Facts& f, std::span<const Eigen::Vector3d> route,
                                       std::uint32_t k, double dist_k_m,
                                       double limit_mps) const {
  // Braking at half the max acceleration b: the speed now may be at most sqrt(v_j^2 + 2 b D_j)
  // for every waypoint j ahead (v_j its corner speed, D_j the distance along the route to it).
  // Only waypoints within the braking distance of the limit can bind, so the scan stops there:
  // on a long straight leg it looks at one waypoint.
  // dist_k_m is |route[k] - pos|, the distance to waypoint k (the caller has it).
  const double brake = brake_mps2_;
  const double lag = lag_mps_;
  const double horizon = (limit_mps + lag) * (limit_mps + lag) / (2 * brake);
  double s = limit_mps;
  double d = dist_k_m;
  for (std::uint32_t j = k; j < route.size() && d < horizon; ++j) {
    if (j > k) d += f.leg_in(j);
    const double v = f.corner(j);
    // Braking at b, the velocity loop lags the wanted speed by b / gain: ask that much less.
    s = std::min(s, std::max(v, std::sqrt(v * v + 2 * brake * d) - lag));
    if (j + 1 >= route.size()) break;
  }
  return s;
}

Controller::TurnGeometry Controller::turn_geometry(std::span<const Eigen::Vector3d> route,
                                                   std::uint32_t k) {
  const std::size_t n = route.size();
  // Cruise corners only: the climb top (k = 1) and the descent top (n - 2) are vertical columns
  // the UAV must reach, and the destination has no leg out.
  if (k < 2 || static_cast<std::size_t>(k) + 2 >= n) return {};
  constexpr double kSame = 1e-6;
  std::size_t b = k + 1;
  while (b + 1 < n && (route[b] - route[k]).norm() <= kSame) ++b;
  std::size_t a = k;
  while (a > 0 && (route[k] - route[a - 1]).norm() <= kSame) --a;
  if (a == 0) return {};
  const Eigen::Vector3d in = route[k] - route[a - 1], out = route[b] - route[k];
  const double l_in = in.norm(), l_out = out.norm();
  if (l_in <= kSame || l_out <= kSame) return {};
  const double c = std::clamp(in.dot(out) / (l_in * l_out), -1.0, 1.0);
  const double half = 0.5 * std::acos(c);
  if (half < 1e-3) return {};
  // Turns beyond 120 degrees are flown slowly (corner_speed) and led as a 120-degree one.
  return {static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b), l_in,
          std::tan(std::min(half, 1.0471975511965976)), in / l_in};
}

std::size_t Controller::turn_leg(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                                 const Eigen::Vector3d& pos_m, const Eigen::Vector3d& vel_mps,
                                 double cruise_mps) const {
  return turn_leg_with(DirectFacts{*this, route, cruise_mps}, route, k, pos_m, vel_mps.norm());
}

template <class Facts>
std::size_t Controller::turn_leg_with(const Facts& f, std::span<const Eigen::Vector3d> route,
                                      std::uint32_t k, const Eigen::Vector3d& pos_m,
                                      double speed_mps) const {
  const TurnGeometry& g = f.turn(k);
  if (g.b == 0) return 0;
  const double v = speed_mps;
  if (v < 0.5) return 0;
  // Only from the incoming leg itself (within two acceptance radii of it): the early turn then
  // stays in the corner the planner checked. A UAV off the leg (after a manoeuvre) is first
  // brought back onto it by the cross-track guidance.
  const Eigen::Vector3d& u = g.u_in;
  const Eigen::Vector3d rel = pos_m - route[g.a - 1];
  const double along = rel.dot(u);
  if ((rel - along * u).norm() > 2 * params_.acceptance_radius_m) return 0;
  // At lateral acceleration a_lat the turn is an arc of radius v^2 / a_lat, tangent to the legs
  // r tan(theta / 2) before and after the corner; the velocity loop lags the wanted direction by
  // 1 / gain seconds. Beginning the turn that far before the corner flies it inside the corner
  // (cut by r (1 / cos(theta / 2) - 1), which corner_speed bounds, as it bounds r tan(theta / 2)
  // by half the shorter leg); beginning it at the acceptance radius swings the UAV outward of the
  // corner by metres, into what the outgoing leg runs beside. The speed is the one the UAV will
  // turn at (it is still braking to the corner speed).
  const double v_turn = std::min(v, f.corner(k));
  const double r = v_turn * v_turn / lateral_mps2_;
  const double lead = r * g.tan_lead + v_turn / params_.velocity_gain_per_s;
  return g.l_in_m - along <= lead ? g.b : 0;
}

Eigen::Vector3d Controller::track_velocity(std::span<const Eigen::Vector3d> route, std::uint32_t k,
                                           const Eigen::Vector3d& pos_m,
                                           const Eigen::Vector3d& vel_mps,
                                           double cruise_mps) const {
  return track_velocity_with(DirectFacts{*this, route, cruise_mps}, route, k, pos_m,
                             vel_mps.norm(), (route[k] - pos_m).norm(), cruise_mps);
}

template <class Facts>
Eigen::Vector3d Controller::track_velocity_with(const Facts& f,
                                                std::span<const Eigen::Vector3d> route,
                                                std::uint32_t k, const Eigen::Vector3d& pos_m,
                                                double speed_mps, double dist_k_m,
                                                double cruise_mps) const {
  // The leg flown: the one into waypoint k, or, once the turn at k must begin, the one out of it.
  std::size_t to = k;
  if (const std::size_t b = turn_leg_with(f, route, k, pos_m, speed_mps); b != 0) to = b;
  const Eigen::Vector3d& target = route[to];
  Eigen::Vector3d aim = target;
  if (to > 0) {
    // Cross-track guidance: aim at a carrot on the leg (from the previous waypoint to the next),
    // one second of flight (at least two acceptance radii) ahead of the UAV's projection on it,
    // so the UAV flies the leg the planner checked instead of the chord from wherever it is to
    // the waypoint (which cuts corners towards what the route goes round).
    // From waypoint to - 1 (the leg into k, or out of k onto the next distinct one when that is
    // k + 1) its length and direction are the route's own (memoised); after repeats, computed.
    const Eigen::Vector3d& from = to == k ? route[k - 1] : route[k];
    const bool leg_in_to = to == k || to == k + 1;
    const Eigen::Vector3d leg = target - from;
    const double len = leg_in_to ? f.leg_in(static_cast<std::uint32_t>(to)) : leg.norm();
    if (len > 1e-6) {
      const Eigen::Vector3d u =
          leg_in_to ? Eigen::Vector3d(f.dir_in(static_cast<std::uint32_t>(to))) : leg / len;
      const double along = std::clamp((pos_m - from).dot(u), 0.0, len);
      const double look = std::max(2 * params_.acceptance_radius_m, speed_mps * 1.0);
      aim = along + look >= len ? target : Eigen::Vector3d(from + u * (along + look));
    }
  }
  const Eigen::Vector3d d = aim - pos_m;
  const double dist = d.norm();
  if (dist <= 1e-9) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d dir = d / dist;
  return dir * approach_speed_with(f, route, k, dist_k_m, speed_limit(dir, cruise_mps));
}

void Controller::route_changed(UavId id) {
  if (id < memo_.size()) memo_[id] = RouteMemo{};
}

void Controller::gps(World& w, std::uint32_t s, std::int64_t tick) const {
  Eigen::Vector3d& e = w.gps_error_m[s];
  if (!(w.flags[s] & kFlagGpsError)) {
    w.seen_m[s] = w.pos_m[s];
    return;
  }
  const double sigma[3] = {config_.gps_sigma_h_m, config_.gps_sigma_h_m, config_.gps_sigma_v_m};
  const auto t = static_cast<std::uint64_t>(tick);
  for (int a = 0; a < 3; ++a) {
    const double n = normal01(key64(config_.gps_seed, w.id[s], t, 2 * a),
                              key64(config_.gps_seed, w.id[s], t, 2 * a + 1));
    e[a] = gps_decay_ * e[a] + gps_drive_ * sigma[a] * n;
  }
  w.seen_m[s] = w.pos_m[s] + e;
}

// The attitude is bookkeeping for the published state (roll rate), read far less often than it
// changes: each tick records only the horizontal velocity when the horizontal speed exceeds
// 0.1 m/s (an attitude update), and attitude() computes the heading, bank and roll rate from the
// last three such velocities when asked. |v_h| > 0.1 is decided on the square, with hypot only in
// a band of 1e-9 around the threshold, far beyond the square's rounding: the same decision as
// comparing hypot.
void Controller::track_attitude(World& w, std::uint32_t s) {
  const Eigen::Vector3d& v = w.vel_mps[s];
  const double q = v.x() * v.x() + v.y() * v.y();
  constexpr double kMin = 0.1, kMin2 = kMin * kMin;
  if (q <= kMin2 * (1 - 1e-9) || (q < kMin2 * (1 + 1e-9) && !(std::hypot(v.x(), v.y()) > kMin)))
    return;
  auto& t = w.track_mps[s];
  t[2] = t[1];
  t[1] = t[0];
  t[0] = v.head<2>();
  if (w.track_count[s] < 3) ++w.track_count[s];
}

Attitude attitude(const World& w, std::uint32_t s, double dt_s, double gravity_mps2) {
  // Update i (0 newest) set heading_i = atan2(v_i), bank_i = atan(|v_i| wrap(heading_i -
  // heading_i+1) / dt / g), with heading and bank 0 before the first update, and the roll rate
  // (bank_0 - bank_1) / dt: the arithmetic of a controller updating them every tick.
  const int n = w.track_count[s];
  const auto& t = w.track_mps[s];
  const auto heading = [&](int i) { return i < n ? std::atan2(t[i].y(), t[i].x()) : 0.0; };
  const auto bank = [&](int i) {
    if (i >= n) return 0.0;
    const double vh = std::hypot(t[i].x(), t[i].y());
    const double turn = wrap_turn_rad(heading(i) - heading(i + 1));
    return std::atan(vh * (turn / dt_s) / gravity_mps2);
  };
  Attitude a;
  if (n == 0) return a;
  a.heading_rad = heading(0);
  a.bank_rad = bank(0);
  a.roll_rate_rps = (a.bank_rad - bank(1)) / dt_s;
  return a;
}

void Controller::update(World& w, std::span<const std::vector<Eigen::Vector3d>> routes_m,
                        std::int64_t tick, ControllerEvents& events, traffic::WorkerPool* pool) {
  if (memo_.size() < routes_m.size()) memo_.resize(routes_m.size());
  share_events_.resize(pool ? static_cast<std::size_t>(pool->size()) : 1);
  // Below a few hundred slots per share the hand-over costs more than it saves.
  const int shares = traffic::WorkerPool::for_shares(
      pool, w.size(), 512, [&](int k, std::size_t begin, std::size_t end) {
        ControllerEvents& e = share_events_[static_cast<std::size_t>(k)];
        e.landed.clear();
        e.popped.clear();
        update_slots(w, routes_m, tick, static_cast<std::uint32_t>(begin),
                     static_cast<std::uint32_t>(end), e);
      });
  for (int k = 0; k < shares; ++k) {
    const ControllerEvents& e = share_events_[static_cast<std::size_t>(k)];
    events.landed.insert(events.landed.end(), e.landed.begin(), e.landed.end());
    events.popped.insert(events.popped.end(), e.popped.begin(), e.popped.end());
  }
}

// The per-flight memory a slot's update reads outside the slot arrays, which stream: its route's
// header and memo (by id), then the waypoints about the next one and their memo entries, each a
// separate allocation (measured: these misses were most of the controller's time at 100,000
// UAVs). Two stages, since the second needs the first's pointers: the headers kFar slots ahead,
// the waypoints kNear slots ahead (their headers then in cache).
void Controller::prefetch_route(const World& w,
                                std::span<const std::vector<Eigen::Vector3d>> routes_m,
                                std::uint32_t s, std::uint32_t end) const {
  constexpr std::uint32_t kNear = 6, kFar = 12;
  if (s + kFar < end) {
    const UavId id = w.id[s + kFar];
    __builtin_prefetch(&routes_m[id]);
    const auto* m = reinterpret_cast<const char*>(&memo_[id]);
    __builtin_prefetch(m);
    __builtin_prefetch(m + sizeof(RouteMemo) - 1);
  }
  if (s + kNear < end) {
    const UavId id = w.id[s + kNear];
    const std::vector<Eigen::Vector3d>& route = routes_m[id];
    const std::size_t k = w.waypoint[s + kNear];
    if (k < route.size()) {
      // Waypoints k - 1 to k + 1 (the leg flown and the next corner): 72 bytes.
      const auto* q = reinterpret_cast<const char*>(route.data() + k);
      __builtin_prefetch(q - sizeof(Eigen::Vector3d));
      __builtin_prefetch(q + 2 * sizeof(Eigen::Vector3d) - 1);
    }
    const RouteMemo& m = memo_[id];
    if (k < m.wp.size()) __builtin_prefetch(m.wp.data() + k);
  }
}

void Controller::update_slots(World& w, std::span<const std::vector<Eigen::Vector3d>> routes_m,
                              std::int64_t tick, std::uint32_t begin, std::uint32_t end,
                              ControllerEvents& events) {
  const double dt = config_.dt_s;
  const double m = params_.mass_kg;
  const bool gps_on = config_.gps_sigma_h_m > 0 || config_.gps_sigma_v_m > 0;
  const double acc_r = params_.acceptance_radius_m;
  for (std::uint32_t s = begin; s < end; ++s) {
    prefetch_route(w, routes_m, s, end);
    if (w.flags[s] & kFlagExternal) continue;
    if (gps_on) w.flags[s] |= kFlagGpsError;
    gps(w, s, tick);
    const std::vector<Eigen::Vector3d>& route = routes_m[w.id[s]];
    const std::size_t n = route.size();
    const Eigen::Vector3d& p = w.seen_m[s];
    const double cruise = w.cruise_speed_mps[s];

    // Waypoint stack: pop every waypoint already within the acceptance radius (not the last).
    std::uint32_t& k = w.waypoint[s];
    // A cruise waypoint is also popped once passed (beyond the plane through it normal to the
    // incoming leg) within 3 acceptance radii: at speed, closely spaced arc waypoints can be
    // missed by a metre or two, and turning back to a missed one loops across the turn's inside.
    // Climb top (k = 1) and descent top (k = n - 2) keep the strict rule: vertical columns.
    auto passed = [&](std::uint32_t j) {
      if (j < 2 || j + 2 >= n) return false;
      const Eigen::Vector3d d = route[j] - route[j - 1];
      return (p - route[j]).dot(d) > 0 && (route[j] - p).norm() < 3 * acc_r;
    };
    // dist_k: |route[k] - p| for the final k when the loop computed it (the guidance needs it).
    double dist_k = 0;
    bool have_dist_k = false;
    while (k + 1 < n) {
      const double d = (route[k] - p).norm();
      if (!(d < acc_r) && !passed(k)) {
        dist_k = d;
        have_dist_k = true;
        break;
      }
      ++k;
      events.popped.push_back(w.id[s]);
      // A repeated waypoint is the one just reached: popped with it (else, a metre past the
      // corner, the UAV would turn back to it: the repeat has no leg to be passed along).
      while (k + 1 < n && (route[k] - route[k - 1]).norm() <= 1e-6) {
        ++k;
        events.popped.push_back(w.id[s]);
      }
    }
    // The descent is the vertical column the fleet generator checked (with a ring of two
    // acceptance radii round it). A UAV whose next waypoint is the ground point while it is still
    // at the column top's height but not over the column (it passed the top while circling an
    // obstacle, or a manoeuvre ended there) flies back to the top first: descending on the
    // diagonal from there crosses air nobody checked and has hit buildings beside the column.
    if (k + 1 == n && n >= 2 && !(w.flags[s] & kFlagApproach)) {
      const Eigen::Vector3d& top = route[n - 2];
      const Eigen::Vector3d& ground = route[n - 1];
      const bool column = std::hypot(top.x() - ground.x(), top.y() - ground.y()) <= 1e-6;
      if (column && std::hypot(p.x() - top.x(), p.y() - top.y()) > 2 * acc_r &&
          p.z() > top.z() - 2 * acc_r) {
        k = static_cast<std::uint32_t>(n - 2);
        have_dist_k = false;
      }
    }
    if (w.phase[s] != Phase::kAvoiding) w.phase[s] = route_phase(k, n);
    if (w.phase[s] == Phase::kLanding && n > 0) {
      const Eigen::Vector3d d = route[n - 1] - p;
      if (std::hypot(d.x(), d.y()) < acc_r && -d.z() < params_.radius_m) {
        w.phase[s] = Phase::kLanded;
        w.thrust_N[s].setZero();
        events.landed.push_back(w.id[s]);
        continue;
      }
    }

    const Eigen::Vector3d& v = w.vel_mps[s];
    const double speed = v.norm();
    Eigen::Vector3d v_want;
    if (w.phase[s] == Phase::kAvoiding || (w.flags[s] & kFlagApproach)) {
      v_want =
          clamp_velocity(w.cmd_vel_mps[s], std::max(cruise, w.cmd_vel_mps[s].head<2>().norm()));
    } else {
      RouteMemo& memo = memo_[w.id[s]];
      if (memo.data != route.data() || memo.n != n || memo.cruise_mps != cruise) {
        memo.data = route.data();
        memo.n = n;
        memo.cruise_mps = cruise;
        const double nan = std::numeric_limits<double>::quiet_NaN();
        memo.wp.assign(n, {nan, nan, Eigen::Vector3d::Zero()});
        memo.turn_k = kNoTurn;
      }
      if (!have_dist_k) dist_k = (route[k] - p).norm();
      v_want = track_velocity_with(MemoFacts{*this, route, cruise, memo}, route, k, p, speed,
                                   dist_k, cruise);
    }

    // Disturbance observer: the acceleration measured over the last tick minus the one asked.
    {
      const Eigen::Vector3d a_meas = (v - w.last_vel_mps[s]) / dt;
      const Eigen::Vector3d e = a_meas - w.accel_cmd_mps2[s] + w.disturbance_mps2[s];
      w.disturbance_mps2[s] += params_.observer_gain * (e - w.disturbance_mps2[s]);
    }
    w.last_vel_mps[s] = v;

    // Velocity loop; each step is a fraction (gain dt <= 1) of the way to v_want, so it never
    // overshoots. The acceleration budget goes to the vertical first (holding the echelon matters
    // more than the track), the horizontal gets what is left: |a| <= max_accel always.
    Eigen::Vector3d a = params_.velocity_gain_per_s * (v_want - v);
    const double a_max = params_.max_accel_mps2;
    a.z() = std::clamp(a.z(), -a_max, a_max);
    const double h_budget = std::sqrt(std::max(0.0, a_max * a_max - a.z() * a.z()));
    // |a_h| is needed only when it may exceed the budget: its square, a few ulps off, says when
    // it cannot (with a margin far beyond the rounding), which is the common case in cruise.
    if (a.x() * a.x() + a.y() * a.y() >= h_budget * h_budget * (1 - 1e-9)) {
      const double ah = std::hypot(a.x(), a.y());
      if (ah > h_budget) a.head<2>() *= h_budget / ah;
    }
    w.accel_cmd_mps2[s] = a;
    const Eigen::Vector3d drag_est = -params_.drag_coeff_kg_m * speed * v;
    w.thrust_N[s] = m * (a - w.disturbance_mps2[s]) - drag_est;
    w.thrust_N[s].z() += m * config_.gravity_mps2;

    track_attitude(w, s);
  }
}

}  // namespace skylane::sim
