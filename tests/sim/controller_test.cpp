#include "skylane/sim/controller.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>

namespace skylane::sim {
namespace {

// A world with one flight in slot 0 at pos_m, cruising at 10 m/s towards waypoint k.
World one_flight(const Eigen::Vector3d& pos_m, std::uint32_t k) {
  World w;
  const std::uint32_t s = w.add(0);
  w.pos_m[s] = pos_m;
  w.cruise_speed_mps[s] = 10;
  w.waypoint[s] = k;
  return w;
}

TEST(Controller, SpeedLimitIsTheTightestOfTheFourLimits) {
  UavParams p;  // max 20 m/s, climb 5, descent 3
  Controller c(p, {});
  // (3, 0, 4) / 5 at cruise 12: horizontal allows 12 / 0.6 = 20, climb 5 / 0.8 = 6.25.
  EXPECT_DOUBLE_EQ(c.speed_limit(Eigen::Vector3d(3, 0, 4) / 5, 12), 6.25);
  // Descending at the same slope: 3 / 0.8.
  EXPECT_DOUBLE_EQ(c.speed_limit(Eigen::Vector3d(3, 0, -4) / 5, 12), 3.75);
  // Level: the cruise speed; the max speed when the cruise asks for more.
  EXPECT_DOUBLE_EQ(c.speed_limit(Eigen::Vector3d(0, 1, 0), 12), 12);
  EXPECT_DOUBLE_EQ(c.speed_limit(Eigen::Vector3d(0, 1, 0), 30), 20);
  EXPECT_DOUBLE_EQ(c.speed_limit(Eigen::Vector3d(0, 0, 1), 12), 5);
  const Eigen::Vector3d v = c.clamp_velocity({30, 0, -10}, 12);
  EXPECT_NEAR(v.z() / v.x(), -10.0 / 30, 1e-12);     // direction kept
  EXPECT_NEAR(std::hypot(v.x(), v.y()), 9.0, 1e-9);  // descent 3 m/s binds: 3 * 3 horizontally
}

TEST(Controller, WantedVelocityBrakesToTheCornerSpeed) {
  UavParams p;
  Controller c(p, {});
  const Eigen::Vector3d pos(0, 0, 50);
  // Far away: the limit. 2 m before a stop: sqrt(2 * (a/2) * 2) = sqrt(8).
  EXPECT_NEAR(c.wanted_velocity(pos, {1000, 0, 50}, 12, 0).norm(), 12, 1e-12);
  EXPECT_NEAR(c.wanted_velocity(pos, {2, 0, 50}, 12, 0).norm(), std::sqrt(8.0), 1e-12);
  EXPECT_NEAR(c.wanted_velocity(pos, {2, 0, 50}, 12, 3).norm(), std::sqrt(9.0 + 8.0), 1e-12);
  EXPECT_TRUE(c.wanted_velocity(pos, pos, 12, 0).isZero());
  const Eigen::Vector3d v = c.wanted_velocity(pos, {0, 100, 50}, 12, 0);
  EXPECT_NEAR(v.y(), 12, 1e-12);
  EXPECT_NEAR(v.x(), 0, 1e-12);
}

TEST(Controller, CornerSpeedComesFromTheTurnThatFitsAndSkipsRepeatedPoints) {
  UavParams p;  // max accel 4, acceptance radius 1.5
  Controller c(p, {});
  const double a_lat = Controller::kLateralShare * p.max_accel_mps2;  // 2.4 m/s^2
  // 90 degrees between two 100 m legs: the arc that cuts the corner by a quarter of the
  // acceptance radius, 0.375 m, has r = 0.375 / (sqrt(2) - 1) = 0.9053 m.
  const std::vector<Eigen::Vector3d> l = {
      {0, 0, 0}, {0, 0, 50}, {100, 0, 50}, {100, 100, 50}, {100, 100, 0}};
  const double v90 = std::sqrt(a_lat * 0.375 / (std::sqrt(2.0) - 1));
  EXPECT_NEAR(c.corner_speed(l, 2, 12), v90, 1e-9);
  // The same corner given twice (as planners emit it): both copies are that corner, not a stop.
  const std::vector<Eigen::Vector3d> rep = {{0, 0, 0},    {0, 0, 50},     {100, 0, 50},
                                            {100, 0, 50}, {100, 100, 50}, {100, 100, 0}};
  EXPECT_NEAR(c.corner_speed(rep, 2, 12), v90, 1e-9);
  EXPECT_NEAR(c.corner_speed(rep, 3, 12), v90, 1e-9);
  // An arc of 2 m chords turning 15 degrees each: its own radius 1 / tan(7.5 deg) = 7.5958 m.
  const double th = 15.0 * 3.141592653589793 / 180;
  const std::vector<Eigen::Vector3d> arc = {{0, 0, 0},
                                            {0, 0, 50},
                                            {10, 0, 50},
                                            {12, 0, 50},
                                            {12 + 2 * std::cos(th), 2 * std::sin(th), 50},
                                            {50, 30, 50},
                                            {50, 30, 0}};
  EXPECT_NEAR(c.corner_speed(arc, 3, 12), std::sqrt(a_lat / std::tan(th / 2)), 1e-9);
  // Straight through: the leg limits; the destination: a stop.
  const std::vector<Eigen::Vector3d> line = {
      {0, 0, 0}, {0, 0, 50}, {50, 0, 50}, {100, 0, 50}, {100, 0, 0}};
  EXPECT_NEAR(c.corner_speed(line, 2, 12), 12, 1e-12);
  EXPECT_EQ(c.corner_speed(line, 4, 12), 0.0);
}

TEST(Controller, ApproachSpeedBrakesForEveryCornerWithinReach) {
  UavParams p;
  Controller c(p, {});
  // Heading for a straight-through waypoint 10 m ahead; 2 m past it the route turns 90 degrees
  // down into the descent column. That turn fits an arc of r = 0.5 * 2 m (half the 2 m leg) but
  // cuts the corner by at most 0.375 m on r = 0.375 / (sqrt(2) - 1) = 0.9053 m, so its speed is
  // sqrt(2.4 * 0.9053); 12 m away, braking at 2 m/s^2: sqrt(2.4 * 0.9053 + 2 * 2 * 12), less
  // the velocity loop's lag 2 / 2 = 1 m/s.
  const std::vector<Eigen::Vector3d> r = {
      {0, 0, 0}, {0, 0, 50}, {100, 0, 50}, {102, 0, 50}, {102, 0, 0}};
  const double v_col = 2.4 * 0.375 / (std::sqrt(2.0) - 1);  // its square
  EXPECT_NEAR(c.approach_speed(r, 2, {90, 0, 50}, 12, 12), std::sqrt(v_col + 48.0) - 1, 1e-9);
  // Far away the cruise limit holds.
  EXPECT_NEAR(c.approach_speed(r, 2, {10, 0, 50}, 12, 12), 12.0, 1e-12);
}

TEST(Controller, TrackVelocityAimsBackAtTheLegNotStraightAtTheWaypoint) {
  UavParams p;
  Controller c(p, {});
  // 3 m north of an eastward leg, at rest: the carrot is 2 acceptance radii (3 m) ahead on the
  // leg, so the UAV heads 45 degrees back towards the leg at the cruise speed.
  const std::vector<Eigen::Vector3d> r = {{0, 0, 0}, {0, 0, 50}, {100, 0, 50}, {100, 0, 0}};
  const Eigen::Vector3d v = c.track_velocity(r, 2, {20, 3, 50}, Eigen::Vector3d::Zero(), 12);
  EXPECT_NEAR(v.x(), 12 / std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(v.y(), -12 / std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(v.z(), 0, 1e-12);
}

// A 45-degree cruise corner at (100, 0) between two 100 m legs. The turn onto the outgoing leg
// begins r tan(22.5 deg) + v / gain before the corner, at the speed the UAV will turn at: its own
// when slower than the corner speed, else the corner speed (the arc that cuts the corner by a
// quarter of the acceptance radius: r = 0.375 / (1 / cos(22.5 deg) - 1)). Hand-computed with a_lat
// = 2.4 m/s^2 and gain 2 / s.
TEST(Controller, TurnBeginsTheLeadDistanceBeforeACruiseCorner) {
  UavParams p;
  Controller c(p, {});
  const double half = 22.5 * 3.141592653589793 / 180;
  const Eigen::Vector3d corner(100, 0, 50),
      next(100 + 100 * std::cos(2 * half), 100 * std::sin(2 * half), 50);
  const std::vector<Eigen::Vector3d> r = {
      {0, 0, 0}, {0, 0, 50}, corner, next, {next.x(), next.y(), 0}};
  auto at = [&](double before_m) { return Eigen::Vector3d(100 - before_m, 0, 50); };
  // Slow (3 m/s along the incoming leg): r = 9 / 2.4 = 3.75 m, lead 3.75 tan(22.5) + 1.5.
  const Eigen::Vector3d slow(3, 0, 0);
  const double lead_slow = 3.75 * std::tan(half) + 1.5;  // 3.053 m
  EXPECT_EQ(c.turn_leg(r, 2, at(lead_slow - 0.05), slow, 12), 3u);
  EXPECT_EQ(c.turn_leg(r, 2, at(lead_slow + 0.05), slow, 12), 0u);
  // Fast (10 m/s): it turns at the corner speed sqrt(2.4 r_cut).
  const double r_cut = 0.375 / (1 / std::cos(half) - 1);  // 4.552 m
  const double v_c = std::sqrt(2.4 * r_cut);              // 3.305 m/s
  EXPECT_NEAR(c.corner_speed(r, 2, 12), v_c, 1e-9);
  const double lead_fast = r_cut * std::tan(half) + v_c / 2;  // 3.538 m
  const Eigen::Vector3d fast(10, 0, 0);
  EXPECT_EQ(c.turn_leg(r, 2, at(lead_fast - 0.05), fast, 12), 3u);
  EXPECT_EQ(c.turn_leg(r, 2, at(lead_fast + 0.05), fast, 12), 0u);
  // Off the incoming leg (5 m aside, after a manoeuvre): not led, the cross-track guidance
  // brings it back first. Climb top (k = 1): never led.
  EXPECT_EQ(c.turn_leg(r, 2, at(1) + Eigen::Vector3d(0, -5, 0), slow, 12), 0u);
  EXPECT_EQ(c.turn_leg(r, 1, {0, 0, 49}, {0, 0, 3}, 12), 0u);
  // While led, the wanted velocity points at the outgoing leg's carrot, left of the incoming leg.
  const Eigen::Vector3d v = c.track_velocity(r, 2, at(3), slow, 12);
  EXPECT_GT(v.y(), 0.5);
}

TEST(Controller, PhaseFollowsTheWaypointStack) {
  EXPECT_EQ(Controller::route_phase(0, 5), Phase::kTakeoff);
  EXPECT_EQ(Controller::route_phase(1, 5), Phase::kTakeoff);
  EXPECT_EQ(Controller::route_phase(2, 5), Phase::kCruise);
  EXPECT_EQ(Controller::route_phase(3, 5), Phase::kCruise);
  EXPECT_EQ(Controller::route_phase(4, 5), Phase::kLanding);
}

TEST(Controller, HoverThrustBalancesGravityAndPopsWithinTheAcceptanceRadius) {
  UavParams p;
  ControllerConfig cfg;
  Controller c(p, cfg);
  World w = one_flight({0.9, 0, 40}, 1);
  const std::uint32_t s = 0;
  std::vector<std::vector<Eigen::Vector3d>> routes = {
      {{0, 0, 0}, {0, 0, 40}, {100, 0, 40}, {100, 0, 0}}};
  ControllerEvents ev;
  c.update(w, routes, 0, ev);
  // 0.9 m past waypoint 1 (< 1.5 m): popped, cruising to waypoint 2 along the level leg.
  EXPECT_EQ(w.waypoint[s], 2u);
  ASSERT_EQ(ev.popped.size(), 1u);
  EXPECT_EQ(w.phase[s], Phase::kCruise);
  // At rest, asking for +x: thrust = m (a + g z) with |a| = max_accel along +x (gain 2 * 10
  // m/s exceeds 4 m/s^2), nothing vertical (on the leg's height).
  EXPECT_NEAR(w.thrust_N[s].z() / p.mass_kg, cfg.gravity_mps2 + w.accel_cmd_mps2[s].z(), 1e-12);
  EXPECT_NEAR(w.accel_cmd_mps2[s].norm(), p.max_accel_mps2, 1e-12);
  EXPECT_GT(w.accel_cmd_mps2[s].x(), 3.9);
}

TEST(Controller, NeverDescendsOnTheDiagonalFromOffTheColumn) {
  // A UAV left at cruise height 30 m from its descent column with the ground point as its next
  // waypoint (a manoeuvre ended past the column top): it goes back to the top, level, and only
  // descends once over the column.
  UavParams p;
  ControllerConfig cfg;
  Controller c(p, cfg);
  World w = one_flight({70, 0, 40}, 3);
  const std::uint32_t s = 0;
  std::vector<std::vector<Eigen::Vector3d>> routes = {
      {{0, 0, 0}, {0, 0, 40}, {100, 0, 40}, {100, 0, 0}}};
  ControllerEvents ev;
  c.update(w, routes, 0, ev);
  EXPECT_EQ(w.waypoint[s], 2u);
  EXPECT_EQ(w.phase[s], Phase::kCruise);
  EXPECT_NEAR(w.accel_cmd_mps2[s].z(), 0.0, 1e-9);  // level: towards the top at 40 m
  EXPECT_GT(w.accel_cmd_mps2[s].x(), 3.9);          // along +x, to the column
  // Over the column (within the acceptance radius of its top): the descent goes on.
  w.pos_m[s] = {99.5, 0.5, 40};
  w.vel_mps[s].setZero();
  c.update(w, routes, 1, ev);
  EXPECT_EQ(w.waypoint[s], 3u);
  EXPECT_EQ(w.phase[s], Phase::kLanding);
  // Already descending and drifted 4 m off: the descent is not undone (no climb back).
  w.pos_m[s] = {104, 0, 20};
  c.update(w, routes, 2, ev);
  EXPECT_EQ(w.waypoint[s], 3u);
  EXPECT_EQ(w.phase[s], Phase::kLanding);
}

// A point mass flown by the controller's thrust (gravity and the controller's own drag model
// cancel what it adds), so two controllers can be compared tick by tick.
struct PointMassFlight {
  World w;
  std::vector<std::vector<Eigen::Vector3d>> routes;
  explicit PointMassFlight(std::vector<Eigen::Vector3d> route) : routes{std::move(route)} {
    const std::uint32_t s = w.add(0);
    w.pos_m[s] = w.seen_m[s] = routes[0][2];
    w.cruise_speed_mps[s] = 10;
    w.waypoint[s] = 3;
    w.phase[s] = Phase::kCruise;
  }
  void step(Controller& c, std::int64_t tick, const UavParams& p, const ControllerConfig& cfg) {
    ControllerEvents ev;
    c.update(w, routes, tick, ev);
    move(p, cfg);
  }
  // The thrust applied to a point mass for one tick (drag without wind, as the controller
  // expects).
  void move(const UavParams& p, const ControllerConfig& cfg) {
    Eigen::Vector3d a = w.thrust_N[0] / p.mass_kg;
    a.z() -= cfg.gravity_mps2;
    a += p.drag_coeff_kg_m / p.mass_kg * (-w.vel_mps[0].norm() * w.vel_mps[0]);
    w.vel_mps[0] += a * cfg.dt_s;
    w.pos_m[0] += w.vel_mps[0] * cfg.dt_s;
  }
  bool same_as(const PointMassFlight& o) const {
    return w.pos_m[0] == o.w.pos_m[0] && w.vel_mps[0] == o.w.vel_mps[0] &&
           w.thrust_N[0] == o.w.thrust_N[0] && w.waypoint[0] == o.w.waypoint[0];
  }
};

// The controller memoises each route's corner speeds, leg lengths and the next corner's turn
// geometry. The reference drops the memo before every tick (everything recomputed, as before the
// memo); a route changed in place mid-flight, with route_changed(), must give the same flight bit
// for bit, and without it the memo would fly the old corner (shown by a third flight).
TEST(Controller, MemoisedRouteFactsFollowARouteChangedMidFlight) {
  UavParams p;
  ControllerConfig cfg;
  // Cruise legs with 90-degree corners every 40 m, then the descent column.
  const std::vector<Eigen::Vector3d> zigzag = {{0, 0, 0},    {0, 0, 40},    {0, 0, 40},
                                               {40, 0, 40},  {40, 40, 40},  {80, 40, 40},
                                               {80, 80, 40}, {120, 80, 40}, {120, 80, 0}};
  Controller memo(p, cfg), reference(p, cfg), stale(p, cfg);
  PointMassFlight a(zigzag), b(zigzag), c(zigzag);
  int changed_at = -1;
  bool stale_differs = false;
  for (int t = 0; t < 400; ++t) {
    // Once 15 m before the corner at waypoint 4 (within braking reach, its corner speed already
    // memoised), that corner becomes a 45-degree one: the leg out of it now runs to (70, 70).
    if (changed_at < 0 && a.w.waypoint[0] == 4 && (a.w.pos_m[0] - zigzag[4]).norm() < 15) {
      changed_at = t;
      for (PointMassFlight* f : {&a, &b, &c}) f->routes[0][5] = {70, 70, 40};
      memo.route_changed(0);
    }
    reference.route_changed(0);
    a.step(memo, t, p, cfg);
    b.step(reference, t, p, cfg);
    c.step(stale, t, p, cfg);
    ASSERT_TRUE(a.same_as(b)) << "tick " << t;
    stale_differs = stale_differs || !c.same_as(b);
  }
  ASSERT_GT(changed_at, 0);
  EXPECT_TRUE(stale_differs);
  EXPECT_GE(a.w.waypoint[0], 6u);  // it flew on past the changed corner
  // The changed corner's speed, by hand: level legs of 40 m and 42.4 m turning theta = 45
  // degrees; r_fit = 0.5 * 40 / tan(22.5 deg) = 48.3 m, r_cut = 0.375 / (1 / cos(22.5 deg) - 1)
  // = 4.55 m (a quarter of the acceptance radius), so sqrt(2.4 * 4.55) = 3.30 m/s (under the
  // cruise speed), the speed the reference and the memoised flight both braked to.
  const double half = 3.141592653589793 / 8;
  const double r_cut = 0.375 / (1 / std::cos(half) - 1);
  ASSERT_LT(r_cut, 20.0 / std::tan(half));
  const double v = std::sqrt(Controller::kLateralShare * p.max_accel_mps2 * r_cut);
  EXPECT_NEAR(v, 3.30, 0.01);
  EXPECT_NEAR(memo.corner_speed(a.routes[0], 4, 10), v, 1e-9);
}

// A route replaced by another (a kSetRoute: a new vector) is noticed by the memo even without
// route_changed(), as is a change of cruise speed.
TEST(Controller, MemoNoticesAReplacedRouteAndAnotherCruiseSpeed) {
  UavParams p;
  ControllerConfig cfg;
  const std::vector<Eigen::Vector3d> first = {{0, 0, 0},    {0, 0, 40},   {0, 0, 40}, {40, 0, 40},
                                              {40, 40, 40}, {80, 40, 40}, {80, 40, 0}};
  const std::vector<Eigen::Vector3d> second = {{0, 0, 0},     {0, 0, 40},   {0, 0, 40},
                                               {40, 0, 40},   {60, 30, 40}, {60, 60, 40},
                                               {100, 60, 40}, {100, 60, 0}};
  Controller memo(p, cfg), reference(p, cfg);
  PointMassFlight a(first), b(first);
  for (int t = 0; t < 300; ++t) {
    if (t == 40) {
      for (PointMassFlight* f : {&a, &b}) {
        f->routes[0] = second;
        f->w.waypoint[0] = 3;
      }
    }
    if (t == 120)
      for (PointMassFlight* f : {&a, &b}) f->w.cruise_speed_mps[0] = 7;
    reference.route_changed(0);
    a.step(memo, t, p, cfg);
    b.step(reference, t, p, cfg);
    ASSERT_TRUE(a.same_as(b)) << "tick " << t;
  }
}

// update() flies the guidance from memoised route facts and from the distances and speed it has
// already computed; the public track_velocity() computes everything afresh. Wherever the velocity
// loop does not clamp, update()'s commanded acceleration must be gain * (track_velocity - v) bit
// for bit, over a route with cruise corners, a repeated corner point (the turn leg skipping it)
// and the descent.
TEST(Controller, UpdateCommandsTheVelocityLoopOnTheFreshlyComputedTrackVelocity) {
  UavParams p;
  ControllerConfig cfg;
  const std::vector<Eigen::Vector3d> route = {
      {0, 0, 0},     {0, 0, 40},    {0, 0, 40},   {40, 0, 40}, {40, 40, 40}, {40, 40, 40},
      {80, 40, 40},  {110, 70, 40}, {150, 70, 40}, {150, 70, 0}};
  Controller c(p, cfg);
  PointMassFlight f(route);
  int compared = 0, turning = 0;
  for (int t = 0; t < 600 && f.w.phase[0] != Phase::kLanded; ++t) {
    const Eigen::Vector3d v = f.w.vel_mps[0];
    ControllerEvents ev;
    c.update(f.w, f.routes, t, ev);
    if (f.w.phase[0] == Phase::kLanded) break;
    const std::uint32_t k = f.w.waypoint[0];
    const Eigen::Vector3d want = c.track_velocity(route, k, f.w.seen_m[0], v, 10);
    const Eigen::Vector3d a = p.velocity_gain_per_s * (want - v);
    const double h_budget2 = p.max_accel_mps2 * p.max_accel_mps2 - a.z() * a.z();
    if (std::abs(a.z()) < p.max_accel_mps2 && a.x() * a.x() + a.y() * a.y() < 0.99 * h_budget2) {
      ++compared;
      EXPECT_EQ(f.w.accel_cmd_mps2[0], a) << "tick " << t;
      turning += c.turn_leg(route, k, f.w.seen_m[0], v, 10) != 0;
    }
    f.move(p, cfg);
  }
  EXPECT_EQ(f.w.phase[0], Phase::kLanded);
  EXPECT_GT(compared, 200);
  EXPECT_GT(turning, 5);  // the turn lead was flown, not only the legs
}

// The heading difference wrap is std::remainder's result, bit for bit (sign of zero included),
// at the ties, the ends and the zeros, and over random headings.
TEST(Controller, TurnWrapIsTheLibraryRemainderBitForBit) {
  const double pi = 3.141592653589793, two_pi = 6.283185307179586;
  std::vector<double> xs = {0.0,
                            -0.0,
                            pi,
                            -pi,
                            two_pi,
                            -two_pi,
                            1.0,
                            -1.0,
                            4.0,
                            -4.0,
                            std::nextafter(pi, 10.0),
                            std::nextafter(-pi, -10.0),
                            std::nextafter(two_pi, 0.0),
                            std::nextafter(-two_pi, 0.0),
                            7.0,
                            -7.0,
                            100.0,
                            std::nan("")};
  std::uint64_t z = 12345;
  for (int i = 0; i < 20000; ++i) {
    const auto u = [&] {
      z = z * 6364136223846793005ull + 1442695040888963407ull;
      return static_cast<double>(z >> 11) * 0x1.0p-53;
    };
    xs.push_back(std::atan2(u() - 0.5, u() - 0.5) - std::atan2(u() - 0.5, u() - 0.5));
  }
  for (const double x : xs) {
    const double want = std::remainder(x, two_pi), got = wrap_turn_rad(x);
    if (std::isnan(want)) {
      EXPECT_TRUE(std::isnan(got));
      continue;
    }
    EXPECT_EQ(std::bit_cast<std::uint64_t>(got), std::bit_cast<std::uint64_t>(want)) << x;
  }
}

TEST(Controller, GpsErrorHasTheGivenSigmaAndIsSeeded) {
  UavParams p;
  ControllerConfig cfg;
  cfg.gps_sigma_h_m = 2.0;
  cfg.gps_sigma_v_m = 0.5;
  cfg.gps_tau_s = 1.0;  // short correlation: many independent samples in a short run
  auto sample = [&](std::uint64_t seed) {
    cfg.gps_seed = seed;
    Controller c(p, cfg);
    World w;
    std::vector<std::vector<Eigen::Vector3d>> routes;
    for (UavId i = 0; i < 100; ++i) {
      const std::uint32_t s = w.add(i);
      w.pos_m[s] = {10.0 * i, 0, 30};
      w.cruise_speed_mps[s] = 10;
      w.waypoint[s] = 2;
      routes.push_back(
          {{10.0 * i, 0, 0}, {10.0 * i, 0, 30}, {10.0 * i + 500, 0, 30}, {10.0 * i + 500, 0, 0}});
    }
    ControllerEvents ev;
    double sxx = 0, szz = 0, sx = 0;
    int n = 0;
    for (int t = 0; t < 400; ++t) {
      c.update(w, routes, t, ev);
      if (t < 50) continue;  // let the process reach its stationary spread
      for (std::uint32_t s = 0; s < w.size(); ++s) {
        const Eigen::Vector3d e = w.seen_m[s] - w.pos_m[s];
        sx += e.x();
        sxx += e.x() * e.x();
        szz += e.z() * e.z();
        ++n;
      }
    }
    return std::tuple(std::sqrt(sxx / n), std::sqrt(szz / n), sx / n, w.seen_m[7]);
  };
  const auto [sh, sv, mean, seen] = sample(3);
  EXPECT_NEAR(sh, 2.0, 0.1);
  EXPECT_NEAR(sv, 0.5, 0.025);
  EXPECT_NEAR(mean, 0.0, 0.1);
  EXPECT_EQ(std::get<3>(sample(3)), seen);  // same seed, same draws
  EXPECT_NE(std::get<3>(sample(4)), seen);
}

// The attitude computed when asked equals the bookkeeping of a controller that updates it every
// tick (heading = atan2 of the velocity when the horizontal speed exceeds 0.1 m/s, bank of the
// coordinated turn from the heading change, roll rate its difference), bit for bit, over a
// velocity history that turns both ways, stops below 0.1 m/s, crosses +-pi and sits at exactly
// 0.1 m/s; and a hand-computed quarter turn.
TEST(Controller, AttitudeWhenAskedIsTheEveryTickBookkeeping) {
  UavParams p;
  ControllerConfig cfg;
  Controller c(p, cfg);
  World w = one_flight({0, 0, 40}, 2);
  const std::uint32_t s = 0;
  std::vector<std::vector<Eigen::Vector3d>> routes = {
      {{0, 0, 0}, {0, 0, 40}, {1000, 0, 40}, {1000, 0, 0}}};
  ControllerEvents ev;
  const Attitude none = attitude(w, s, cfg.dt_s, cfg.gravity_mps2);
  EXPECT_EQ(none.heading_rad, 0.0);
  EXPECT_EQ(none.roll_rate_rps, 0.0);
  double heading = 0, bank = 0, roll = 0;  // the every-tick oracle
  std::uint64_t state = 12345;
  for (int tick = 0; tick < 400; ++tick) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = static_cast<double>(state >> 11) / 9007199254740992.0;  // [0, 1)
    const double ang = 7 * std::sin(0.05 * tick) + u;                        // wraps past +-pi
    double speed = tick % 50 < 5 ? 0.05 : 5 + 5 * u;                         // stops sometimes
    if (tick % 97 == 3) speed = 0.1;  // exactly at the threshold: not an update
    w.vel_mps[s] = {speed * std::cos(ang), speed * std::sin(ang), 0.5 - u};
    c.update(w, routes, tick, ev);
    const Eigen::Vector3d& v = w.vel_mps[s];
    const double vh = std::hypot(v.x(), v.y());
    if (vh > 0.1) {
      const double h = std::atan2(v.y(), v.x());
      const double b =
          std::atan(vh * (std::remainder(h - heading, 2 * M_PI) / cfg.dt_s) / cfg.gravity_mps2);
      roll = (b - bank) / cfg.dt_s;
      bank = b;
      heading = h;
    }
    const Attitude a = attitude(w, s, cfg.dt_s, cfg.gravity_mps2);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a.heading_rad), std::bit_cast<std::uint64_t>(heading))
        << tick;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a.bank_rad), std::bit_cast<std::uint64_t>(bank)) << tick;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(a.roll_rate_rps), std::bit_cast<std::uint64_t>(roll))
        << tick;
  }
  // A quarter turn left in one tick at 1 m/s: bank atan(1 * (pi/2 / 0.1) / g) = 1.01269 rad.
  World q;
  const std::uint32_t t = q.add(1);
  q.cruise_speed_mps[t] = 10;
  q.waypoint[t] = 2;
  routes.push_back(routes[0]);
  q.pos_m[t] = {0, 0, 40};
  q.vel_mps[t] = {1, 0, 0};
  c.update(q, routes, 0, ev);
  q.vel_mps[t] = {0, 1, 0};
  c.update(q, routes, 1, ev);
  const Attitude a = attitude(q, t, cfg.dt_s, cfg.gravity_mps2);
  EXPECT_NEAR(a.heading_rad, M_PI / 2, 1e-15);
  EXPECT_NEAR(a.bank_rad, std::atan(M_PI / 2 / 0.1 / 9.80665), 1e-15);
  EXPECT_NEAR(a.bank_rad, 1.01269, 1e-5);
  EXPECT_NEAR(a.roll_rate_rps, a.bank_rad / 0.1, 1e-12);  // from level (bank 0 heading east)
}

}  // namespace
}  // namespace skylane::sim
