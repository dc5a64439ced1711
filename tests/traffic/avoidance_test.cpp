#include "skylane/traffic/avoidance.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace skylane::traffic;
using Eigen::Vector3d;

namespace {

constexpr double kPi = 3.141592653589793;

UavKinematics uav(Vector3d p, Vector3d v, std::uint32_t id = 1) { return {p, v, 0.5, id}; }

}  // namespace

TEST(Avoidance, DirectionAngleAndPreferredDirection) {
  const auto east = uav({0, 0, 50}, {10, 0, 0});
  // Obstacle ahead-left at 45 degrees: D = +45 degrees, anticlockwise (veer right).
  EXPECT_NEAR(direction_angle(east, {100, 100, 50}, {500, 0, 50}), kPi / 4, 1e-12);
  EXPECT_EQ(preferred_direction(kPi / 4, 1e-6), TurnDirection::kAnticlockwise);
  // Ahead-right: D = -atan(0.5), clockwise.
  EXPECT_NEAR(direction_angle(east, {100, -50, 50}, {500, 0, 50}), -std::atan(0.5), 1e-12);
  EXPECT_EQ(preferred_direction(-std::atan(0.5), 1e-6), TurnDirection::kClockwise);
  // Dead ahead: the tie, anticlockwise.
  EXPECT_EQ(preferred_direction(direction_angle(east, {100, 0, 50}, {500, 0, 50}), 1e-6),
            TurnDirection::kAnticlockwise);
  // Hovering: the track is towards the waypoint (north), obstacle east: D = -90 degrees.
  EXPECT_NEAR(direction_angle(uav({0, 0, 50}, {0, 0, 0}), {50, 0, 50}, {0, 300, 50}), -kPi / 2,
              1e-12);
  // Wrapped into (-pi, pi]: heading north-west, obstacle south-east behind.
  EXPECT_NEAR(direction_angle(uav({0, 0, 0}, {-1, 1, 0}), {1, -1, 0}, {0, 0, 0}), kPi, 1e-12);
}

TEST(Avoidance, PredictApproach) {
  AvoidanceParams p;  // margin 5, look-ahead 20 s
  const CircularObstacle still{{200, 10, 50}, {0, 0, 0}, 10, 10};
  // R_a = 10 + 0.5 + 5 = 15.5; from 200 m at 10 m/s with 10 m offset: |(200 - 10t, 10)| < 15.5
  // for |200 - 10 t| < sqrt(15.5^2 - 10^2).
  auto a = predict_approach(uav({0, 0, 50}, {10, 0, 0}), still, p);
  EXPECT_TRUE(a.needed);
  EXPECT_NEAR(a.t_in_s, (200 - std::sqrt(15.5 * 15.5 - 100)) / 10, 1e-12);
  EXPECT_NEAR(a.tcpa_s, 20.0, 1e-12);
  EXPECT_NEAR(a.dcpa_m, 10.0, 1e-12);
  // 20 m offset: passes outside R_a.
  EXPECT_FALSE(
      predict_approach(uav({0, 0, 50}, {10, 0, 0}), {{200, 20, 50}, Vector3d::Zero(), 10, 10}, p)
          .needed);
  // Vertically clear: 30 m above (H = 10 + 0.5 + 5).
  EXPECT_FALSE(
      predict_approach(uav({0, 0, 50}, {10, 0, 0}), {{200, 0, 80}, Vector3d::Zero(), 10, 10}, p)
          .needed);
  // Beyond the look-ahead.
  EXPECT_FALSE(
      predict_approach(uav({0, 0, 50}, {10, 0, 0}), {{400, 0, 50}, Vector3d::Zero(), 10, 10}, p)
          .needed);
  // Inside R_a but leaving: no new approach; inside and closing: needed.
  EXPECT_FALSE(
      predict_approach(uav({0, 0, 50}, {-5, 0, 0}), {{10, 0, 50}, Vector3d::Zero(), 10, 10}, p)
          .needed);
  EXPECT_TRUE(
      predict_approach(uav({0, 0, 50}, {5, 0, 0}), {{14, 0, 50}, Vector3d::Zero(), 10, 10}, p)
          .needed);
  // A crossing obstacle from the left (moving south) on a collision course.
  const CircularObstacle crossing{{200, 200, 50}, {0, -10, 0}, 10, 10};
  auto c = predict_approach(uav({0, 0, 50}, {10, 0, 0}), crossing, p);
  EXPECT_TRUE(c.needed);
  EXPECT_NEAR(c.tcpa_s, 20.0, 1e-12);
  EXPECT_NEAR(c.dcpa_m, 0.0, 1e-9);
}

TEST(Avoidance, CircleVelocity) {
  const CircularObstacle o{{0, 0, 50}, {0, 0, 0}, 10, 10};
  // On the circle (R = 20) at angle 0: anticlockwise is +y, clockwise is -y.
  Vector3d v = circle_velocity({20, 0, 50}, o, 20, 10, TurnDirection::kAnticlockwise, 30);
  EXPECT_NEAR(v.x(), 0, 1e-12);
  EXPECT_NEAR(v.y(), 10, 1e-12);
  EXPECT_EQ(v.z(), 0);
  v = circle_velocity({20, 0, 50}, o, 20, 10, TurnDirection::kClockwise, 30);
  EXPECT_NEAR(v.y(), -10, 1e-12);
  // Outside at twice the radius, below the centre: the tangent line makes 30 degrees with the
  // line to the centre; anticlockwise passes east of the centre.
  v = circle_velocity({0, -40, 50}, o, 20, 10, TurnDirection::kAnticlockwise, 30);
  EXPECT_NEAR(v.x(), 10 * std::sin(kPi / 6), 1e-12);
  EXPECT_NEAR(v.y(), 10 * std::cos(kPi / 6), 1e-12);
  // Inside at half the radius: outward radial part (d^2 - R^2)/(d^2 + R^2) = -0.6 inward sign
  // flipped, tangential 2 d R / (d^2 + R^2) = 0.8.
  v = circle_velocity({10, 0, 50}, o, 20, 10, TurnDirection::kAnticlockwise, 30);
  EXPECT_NEAR(v.x(), 6, 1e-12);
  EXPECT_NEAR(v.y(), 8, 1e-12);
  // The obstacle's velocity is added, then the speed limit applies.
  const CircularObstacle moving{{0, 0, 50}, {5, 0, 0}, 10, 10};
  v = circle_velocity({20, 0, 50}, moving, 20, 10, TurnDirection::kAnticlockwise, 30);
  EXPECT_NEAR(v.x(), 5, 1e-12);
  EXPECT_NEAR(v.y(), 10, 1e-12);
  v = circle_velocity({20, 0, 50}, moving, 20, 10, TurnDirection::kAnticlockwise, 5);
  EXPECT_NEAR(v.head<2>().norm(), 5, 1e-12);
}

TEST(Avoidance, OmegaAndResume) {
  // Obstacle between the UAV and the waypoint: omega = 0.
  EXPECT_NEAR(omega_angle({0, 0, 50}, {100, 0, 50}, {300, 0, 50}), 0, 1e-12);
  // Beside the obstacle, past it: to_obs (-50, 30), to_wp (150, 30).
  const double expect =
      std::acos((-50.0 * 150 + 30.0 * 30) / (std::hypot(50.0, 30.0) * std::hypot(150.0, 30.0)));
  EXPECT_NEAR(omega_angle({150, -30, 50}, {100, 0, 50}, {300, 0, 50}), expect, 1e-12);
  EXPECT_GT(expect, kPi / 2);
  AvoidanceParams p;
  const CircularObstacle still{{100, 0, 50}, {0, 0, 0}, 10, 10};
  EXPECT_TRUE(should_resume(uav({150, -30, 50}, {0, 10, 0}), still, {300, 0, 50}, 10, p));
  EXPECT_FALSE(should_resume(uav({100, -30, 50}, {10, 0, 0}), still, {300, 0, 50}, 10, p));
  // omega > 90 but the obstacle moves onto the leg: keep avoiding.
  const CircularObstacle chasing{{100, 0, 50}, {15, -3, 0}, 10, 10};
  EXPECT_FALSE(should_resume(uav({150, -30, 50}, {0, 10, 0}), chasing, {300, 0, 50}, 10, p));
}

// The way back to the leg, turned at a finite acceleration. Hand computation: a UAV at the
// origin flying west at 20 m/s, its next waypoint east, cruise 10 m/s, an obstacle of R_a 37 m
// (31.5 + 0.5 + 5) standing 60 m west. Turning at 4 m/s^2 takes 30 / 4 = 7.5 s, its x is
// -20 t + 2 t^2: it stops 50 m west at t = 5 s, 10 m from the obstacle's centre, and comes inside
// R_a when 2 t^2 - 20 t + 23 < 0, from t = (20 - sqrt(216)) / 4 = 1.3258 s. With an instant turn
// (turn_accel_mps2 0, the old should_resume) the leg leads straight away from it.
TEST(Avoidance, LegApproachTurnsTheVelocityAtTheGivenAcceleration) {
  AvoidanceParams p;
  const CircularObstacle west{{-60, 0, 50}, {0, 0, 0}, 31.5, 10};
  const UavKinematics u = uav({0, 0, 50}, {-20, 0, 0});
  const Vector3d wp(300, 0, 50);
  EXPECT_FALSE(predict_leg_approach(u, west, wp, 10, p).needed);
  EXPECT_TRUE(should_resume(u, west, wp, 10, p));
  p.turn_accel_mps2 = 4;
  const ApproachPrediction a = predict_leg_approach(u, west, wp, 10, p);
  EXPECT_TRUE(a.needed);
  EXPECT_NEAR(a.t_in_s, (20 - std::sqrt(216.0)) / 4, 0.1);  // the turn is sampled every 0.1 s
  EXPECT_FALSE(should_resume(u, west, wp, 10, p));
  // Twice as far: it stops 70 m from the centre, outside R_a, and then leaves.
  const CircularObstacle far{{-120, 0, 50}, {0, 0, 0}, 31.5, 10};
  EXPECT_FALSE(predict_leg_approach(u, far, wp, 10, p).needed);
  // Already on the leg: no turn, the straight prediction. East at 10 m/s towards an obstacle
  // 100 m ahead: inside R_a 37 m at (100 - 37) / 10 = 6.3 s.
  const CircularObstacle ahead{{100, 0, 50}, {0, 0, 0}, 31.5, 10};
  const ApproachPrediction b = predict_leg_approach(uav({0, 0, 50}, {10, 0, 0}), ahead, wp, 10, p);
  EXPECT_TRUE(b.needed);
  EXPECT_NEAR(b.t_in_s, 6.3, 1e-9);
}

// Any new velocity, turned at a finite acceleration (the traffic layer's check of a circle
// velocity against the other UAVs). Hand computation: a UAV at the origin flying east at
// 10 m/s, an obstacle standing 50 m east, R_a 16 m (radius 15.5 + 0.5, margin 0). Keeping its
// velocity it is inside at (50 - 16) / 10 = 3.4 s. Turning to north at 10 m/s at 4 m/s^2 takes
// |(-10, 10)| / 4 = 3.54 s; its x is 10 t - (10 / 3.54) t^2 / 2, at most 17.7 m at the turn's
// end, and stays there: never closer than 32.3 m. The leg prediction is this one with the
// leg's velocity.
TEST(Avoidance, TurnApproachOfAnyNewVelocity) {
  AvoidanceParams p;
  p.margin_m = 0;
  p.turn_accel_mps2 = 4;
  const CircularObstacle east{{50, 0, 50}, {0, 0, 0}, 15.5, 7.12};
  const UavKinematics u = uav({0, 0, 50}, {10, 0, 0});
  const ApproachPrediction keep = predict_turn_approach(u, east, {10, 0, 0}, p);
  EXPECT_TRUE(keep.needed);
  EXPECT_NEAR(keep.t_in_s, 3.4, 1e-9);
  EXPECT_FALSE(predict_turn_approach(u, east, {0, 10, 0}, p).needed);
  // The leg prediction is the same with the leg's velocity.
  for (const Vector3d& wp : {Vector3d(0, 300, 50), Vector3d(300, -300, 50)}) {
    const Vector3d v_leg = (wp - u.pos_m).normalized() * 10;
    const ApproachPrediction a = predict_leg_approach(u, east, wp, 10, p);
    const ApproachPrediction b = predict_turn_approach(u, east, v_leg, p);
    EXPECT_EQ(a.needed, b.needed);
    EXPECT_NEAR(a.t_in_s, b.t_in_s, 1e-9);
    EXPECT_NEAR(a.tcpa_s, b.tcpa_s, 1e-9);
  }
}

TEST(Avoidance, DecisionWithVeto) {
  AvoidanceParams p;
  const CircularObstacle ahead{{150, 5, 50}, {0, 0, 0}, 10, 10};  // slightly left: D > 0
  const auto u = uav({0, 0, 50}, {10, 0, 0});
  auto d = decide_avoidance(u, ahead, {400, 0, 50}, p);
  EXPECT_EQ(d.action, AvoidanceAction::kCircle);
  EXPECT_EQ(d.direction, TurnDirection::kAnticlockwise);
  EXPECT_FALSE(d.preferred_blocked);
  AvoidanceArc seen{};
  auto no_acw = [&](const AvoidanceArc& a) {
    seen = a;
    return a.sweep_rad > 0;
  };
  d = decide_avoidance(u, ahead, {400, 0, 50}, p, no_acw);
  EXPECT_EQ(d.action, AvoidanceAction::kCircle);
  EXPECT_EQ(d.direction, TurnDirection::kClockwise);
  EXPECT_TRUE(d.preferred_blocked);
  EXPECT_NEAR(seen.radius_m, 15.5, 1e-12);
  EXPECT_NEAR(seen.start_angle_rad, std::atan2(-5.0, -150.0), 1e-12);
  EXPECT_NEAR(seen.sweep_rad, -kPi, 1e-12);
  d = decide_avoidance(u, ahead, {400, 0, 50}, p, [](const AvoidanceArc&) { return true; });
  EXPECT_EQ(d.action, AvoidanceAction::kHold);
  d = decide_avoidance(u, {{150, 60, 50}, Vector3d::Zero(), 10, 10}, {400, 0, 50}, p);
  EXPECT_EQ(d.action, AvoidanceAction::kNone);
  // The pair rule's forced direction is tried first.
  d = decide_avoidance(u, ahead, {400, 0, 50}, p, {}, TurnDirection::kClockwise);
  EXPECT_EQ(d.direction, TurnDirection::kClockwise);
  EXPECT_FALSE(d.preferred_blocked);
}

TEST(Avoidance, PairHeadOnBothTurnRight) {
  AvoidanceParams p;
  const auto a = uav({-100, 0, 50}, {10, 0, 0}, 1), b = uav({100, 0, 50}, {-10, 0, 0}, 2);
  auto d = pair_directions(a, {500, 0, 50}, 10, b, {-500, 0, 50}, 10, 31.5, 7.62, p);
  EXPECT_EQ(d.a, TurnDirection::kAnticlockwise);
  EXPECT_EQ(d.b, TurnDirection::kAnticlockwise);
  const Vector3d va = circle_velocity(a.pos_m, {b.pos_m, b.vel_mps, 31.5, 7.62}, 37, 10, d.a, 20);
  const Vector3d vb = circle_velocity(b.pos_m, {a.pos_m, a.vel_mps, 31.5, 7.62}, 37, 10, d.b, 20);
  EXPECT_LT(va.y(), 0);  // a (eastbound) veers south: its right
  EXPECT_GT(vb.y(), 0);  // b (westbound) veers north: its right
}

TEST(Avoidance, PairOvertakingHigherIdYields) {
  AvoidanceParams p;
  // a overtakes b: a sees b ahead-left (anticlockwise), b sees a behind-right (clockwise); both
  // manoeuvres would push the pair south together, so b (higher id) flips.
  const auto a = uav({0, 0, 50}, {15, 0, 0}, 1), b = uav({100, 10, 50}, {5, 0, 0}, 2);
  auto d = pair_directions(a, {900, 0, 50}, 15, b, {900, 10, 50}, 5, 31.5, 7.62, p);
  EXPECT_EQ(d.a, TurnDirection::kAnticlockwise);
  EXPECT_EQ(d.b, TurnDirection::kAnticlockwise);
  auto swapped = pair_directions(b, {900, 10, 50}, 5, a, {900, 0, 50}, 15, 31.5, 7.62, p);
  EXPECT_EQ(swapped.a, d.b);
  EXPECT_EQ(swapped.b, d.a);
  // With the ids exchanged, a yields instead.
  auto a2 = a, b2 = b;
  a2.id = 9;
  b2.id = 3;
  auto e = pair_directions(a2, {900, 0, 50}, 15, b2, {900, 10, 50}, 5, 31.5, 7.62, p);
  EXPECT_EQ(e.a, TurnDirection::kClockwise);
  EXPECT_EQ(e.b, TurnDirection::kClockwise);
}

TEST(Avoidance, MovingObstacleTracks) {
  MovingObstacleSpec line;
  line.start_m = Vector3d(10, 20, 80);
  line.velocity_mps = Vector3d(2, -1, 0.5);
  EXPECT_TRUE(obstacle_position(line, 4).isApprox(Vector3d(18, 16, 82)));
  EXPECT_TRUE(obstacle_velocity(line, 4).isApprox(line.velocity_mps));
  MovingObstacleSpec circle;
  circle.start_m = Vector3d(0, 0, 60);
  circle.circle_radius_m = 100;
  circle.angular_rate_rps = kPi / 20;  // a quarter turn in 10 s
  EXPECT_NEAR((obstacle_position(circle, 0) - Vector3d(100, 0, 60)).norm(), 0, 1e-12);
  EXPECT_NEAR((obstacle_position(circle, 10) - Vector3d(0, 100, 60)).norm(), 0, 1e-9);
  EXPECT_NEAR((obstacle_velocity(circle, 10) - Vector3d(-5 * kPi, 0, 0)).norm(), 0, 1e-9);
  auto o = obstacle_at(circle, 10);
  EXPECT_EQ(o.radius_m, circle.radius_m);
  EXPECT_EQ(o.half_height_m, circle.radius_m);
}

namespace {

struct LoopResult {
  double min_clearance_m = 1e9;  // min horizontal distance to the obstacle centre
  bool avoided = false, resumed = false, arrived = false;
  double max_lateral_m = 0;
};

// Kinematic closed loop at dt = 0.1 s: cruise to the waypoint, avoid when predicted, resume when
// allowed. The UAV's velocity is set to the commanded one each step.
LoopResult fly(const MovingObstacleSpec& m, Vector3d start, Vector3d wp, double speed) {
  AvoidanceParams p;
  LoopResult r;
  UavKinematics u{start, Vector3d::Zero(), 0.5, 1};
  bool avoiding = false;
  TurnDirection dir = TurnDirection::kAnticlockwise;
  const double dt = 0.1;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * dt;
    const CircularObstacle o = obstacle_at(m, t);
    const Vector3d to_wp = wp - u.pos_m;
    if (to_wp.norm() < 1.5) {
      r.arrived = true;
      break;
    }
    const Vector3d cruise = to_wp.normalized() * speed;
    if (!avoiding) {
      UavKinematics probe = u;
      probe.vel_mps = cruise;
      auto d = decide_avoidance(probe, o, wp, p);
      if (d.action == AvoidanceAction::kCircle) {
        avoiding = true;
        r.avoided = true;
        dir = d.direction;
      }
    } else if (should_resume(u, o, wp, speed, p)) {
      avoiding = false;
      r.resumed = true;
    }
    u.vel_mps = avoiding ? circle_velocity(u.pos_m, o, avoidance_radius(u, o, p.margin_m), speed,
                                           dir, p.max_speed_mps)
                         : cruise;
    u.pos_m += u.vel_mps * dt;
    const CircularObstacle next = obstacle_at(m, t + dt);
    r.min_clearance_m = std::min(r.min_clearance_m, (u.pos_m - next.center_m).head<2>().norm());
    r.max_lateral_m = std::max(r.max_lateral_m, std::abs(u.pos_m.y()));
  }
  return r;
}

}  // namespace

TEST(Avoidance, ClosedLoopPassesAMovingObstacle) {
  MovingObstacleSpec heli;
  heli.radius_m = 15;
  heli.start_m = Vector3d(300, -150, 50);
  heli.velocity_mps =
      Vector3d(0, 5, 0);  // crosses the route from the right at the moment of passing
  const LoopResult r = fly(heli, {0, 0, 50}, {600, 0, 50}, 10);
  EXPECT_TRUE(r.avoided);
  EXPECT_TRUE(r.resumed);
  EXPECT_TRUE(r.arrived);
  EXPECT_GE(r.min_clearance_m, heli.radius_m + 0.5);  // never inside R_obs + R_uav
}

TEST(Avoidance, ClosedLoopStationaryHeadOnKeepsRight) {
  MovingObstacleSpec crane;
  crane.radius_m = 20;
  crane.start_m = Vector3d(300, 0, 50);
  const LoopResult r = fly(crane, {0, 0, 50}, {600, 0, 50}, 12);
  EXPECT_TRUE(r.avoided);
  EXPECT_TRUE(r.resumed);
  EXPECT_TRUE(r.arrived);
  EXPECT_GE(r.min_clearance_m, 20.5);
  EXPECT_LT(r.min_clearance_m, 20.5 + 5 + 0.5);  // it flew the circle, not a wide detour
}
