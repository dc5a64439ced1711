// Moving targets: the tracks, the interception time, the approach law and the waiting ring's
// law against hand computations.
#include "skylane/traffic/moving_target.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace {

using skylane::traffic::approach_velocity;
using skylane::traffic::ApproachParams;
using skylane::traffic::intercept_time;
using skylane::traffic::MovingTargetSpec;
using skylane::traffic::ring_slots;
using skylane::traffic::ring_velocity;
using skylane::traffic::RingSlot;
using skylane::traffic::standoff_velocity;
using skylane::traffic::turn_radius_m;

constexpr double kPi = 3.141592653589793;

MovingTargetSpec line(Eigen::Vector2d start, Eigen::Vector2d v) {
  MovingTargetSpec t;
  t.id = "line";
  t.start_m = start;
  t.velocity_mps = v;
  return t;
}

TEST(MovingTarget, StraightTrackAndStop) {
  MovingTargetSpec t = line({10, 20}, {3, -4});
  EXPECT_NEAR((t.position(5) - Eigen::Vector2d(25, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((t.velocity(5) - Eigen::Vector2d(3, -4)).norm(), 0, 1e-12);
  EXPECT_DOUBLE_EQ(t.speed_mps(1), 5.0);
  t.stop_s = 2;  // parks at (16, 12)
  EXPECT_NEAR((t.position(5) - Eigen::Vector2d(16, 12)).norm(), 0, 1e-12);
  EXPECT_EQ(t.velocity(5), Eigen::Vector2d::Zero());
}

TEST(MovingTarget, CircularTrack) {
  MovingTargetSpec t;
  t.start_m = {100, 50};
  t.circle_radius_m = 30;
  t.angular_rate_rps = 0.1;
  t.phase_rad = kPi / 2;
  EXPECT_NEAR((t.position(0) - Eigen::Vector2d(100, 80)).norm(), 0, 1e-9);
  // A quarter turn later (5 pi s at 0.1 rad/s) it is due west of the centre, heading south.
  EXPECT_NEAR((t.position(5 * kPi) - Eigen::Vector2d(70, 50)).norm(), 0, 1e-9);
  EXPECT_NEAR((t.velocity(5 * kPi) - Eigen::Vector2d(0, -3)).norm(), 0, 1e-9);
  EXPECT_NEAR(t.speed_mps(1.234), 3.0, 1e-12);  // r * omega
}

TEST(MovingTarget, InterceptTimeOnAStraightLine) {
  const Eigen::Vector2d uav(0, 0);
  // Running away at 5 m/s from 1000 m, chased at 15 m/s: 1000 + 5 T = 15 T, T = 100 s.
  EXPECT_NEAR(intercept_time(line({1000, 0}, {5, 0}), uav, 0, 15), 100, 1e-5);
  // Coming head-on: 1000 - 5 T = 15 T, T = 50 s.
  EXPECT_NEAR(intercept_time(line({1000, 0}, {-5, 0}), uav, 0, 15), 50, 1e-5);
  // 10 s of climb first: 1000 + 5 (10 + T) = 15 T, T = 105 s; starting at t = 20 s adds 100 m.
  EXPECT_NEAR(intercept_time(line({1000, 0}, {5, 0}), uav, 0, 15, 10), 105, 1e-5);
  EXPECT_NEAR(intercept_time(line({1000, 0}, {5, 0}), uav, 20, 15, 10), 115, 1e-5);
  // Crossing: from (0, 600) moving east at 8 m/s, chased from the origin at 10 m/s:
  // 600^2 + (8T)^2 = (10T)^2, T = 100 s.
  EXPECT_NEAR(intercept_time(line({0, 600}, {8, 0}), uav, 0, 10), 100, 1e-5);
  // A faster target is never caught: the horizon comes back.
  EXPECT_DOUBLE_EQ(intercept_time(line({100, 0}, {20, 0}), uav, 0, 10, 0, 500), 500);
  // Already there.
  EXPECT_DOUBLE_EQ(intercept_time(line({0, 0}, {5, 0}), uav, 0, 10), 0);
}

TEST(MovingTarget, InterceptTimeOnACircleFromItsCentre) {
  MovingTargetSpec t;
  t.start_m = {50, -20};
  t.circle_radius_m = 120;
  t.angular_rate_rps = 0.05;
  // From the centre every point of the circle is 120 m away: T = 120 / 12 = 10 s.
  EXPECT_NEAR(intercept_time(t, {50, -20}, 33, 12), 10, 1e-5);
}

TEST(MovingTarget, TurnRadius) { EXPECT_DOUBLE_EQ(turn_radius_m(12, 4), 36); }

// The approach laws' parameters of the tests below (a target on a line east at 5 m/s).
ApproachParams params() {
  ApproachParams p;
  p.max_speed_mps = 20;
  p.max_accel_mps2 = 4;
  p.max_descent_mps = 3;
  p.acceptance_radius_m = 1.5;
  p.lag_s = 0.5;
  return p;
}

TEST(MovingTarget, ApproachFollowsThenDescends) {
  const MovingTargetSpec t = line({0, 0}, {5, 0});
  const ApproachParams p = params();
  // Right above it at 60 m: match its velocity, descend at the full rate (sqrt(2*2*60) > 3).
  Eigen::Vector3d v = approach_velocity({50, 0, 60}, t, 10, 60, 0, p);
  EXPECT_NEAR((v - Eigen::Vector3d(5, 0, -3)).norm(), 0, 1e-12);
  // 0.5 m above the ground: brake the descent, sqrt(2 * 2 * 0.5) = 1.414 m/s.
  v = approach_velocity({50, 0, 0.5}, t, 10, 60, 0, p);
  EXPECT_NEAR(v.z(), -std::sqrt(2.0), 1e-12);
  // 50 m behind it at the cruise altitude: its velocity plus min(0.6 * 50, sqrt(2 * 2 * 50)),
  // altitude held.
  v = approach_velocity({0, 0, 60}, t, 10, 60, 0, p);
  EXPECT_NEAR(v.x(), 5 + std::sqrt(200.0), 1e-12);
  EXPECT_NEAR(v.y(), 0, 1e-12);
  EXPECT_NEAR(v.z(), 0, 1e-12);
  // 200 m behind: the closing speed would exceed the limit; clamped to 20 m/s.
  v = approach_velocity({-150, 0, 55}, t, 10, 60, 0, p);
  EXPECT_NEAR(v.head<2>().norm(), 20, 1e-12);
  EXPECT_NEAR(v.z(), 3, 1e-12);  // 0.6 * 5 m below the hold altitude
}

// Waiting on the ring 37 m round a target at (50, 0) at t = 10 s moving east at 5 m/s.
TEST(MovingTarget, StandoffKeepsToTheRingOnItsSideAndDoesNotDescend) {
  const MovingTargetSpec t = line({0, 0}, {5, 0});
  const ApproachParams p = params();
  // 100 m north of it, 5 m below the hold altitude: the ring point (50, 37), 63 m south. Its
  // velocity plus min(0.6 * 63, sqrt(2 * 2 * 63)) = 15.87 m/s south; climbing at 0.6 * 5 m/s.
  Eigen::Vector3d v = standoff_velocity({50, 100, 55}, t, 10, 60, 37, p);
  EXPECT_NEAR(v.x(), 5, 1e-12);
  EXPECT_NEAR(v.y(), -std::sqrt(252.0), 1e-12);
  EXPECT_NEAR(v.z(), 3, 1e-12);
  // Inside the ring, 10 m west of it: out to (13, 0), 27 m west, at min(16.2, sqrt(108)); the
  // feed-forward 5 m/s east. Right over it, the height held: no descent.
  v = standoff_velocity({40, 0, 60}, t, 10, 60, 37, p);
  EXPECT_NEAR(v.x(), 5 - std::sqrt(108.0), 1e-12);
  EXPECT_NEAR(v.y(), 0, 1e-12);
  EXPECT_NEAR(v.z(), 0, 1e-12);
  // On the ring (37 m south-east of it, at 45 degrees): moves with it.
  const double r = 37 / std::sqrt(2.0);
  v = standoff_velocity({50 + r, -r, 60}, t, 10, 60, 37, p);
  EXPECT_NEAR((v - Eigen::Vector3d(5, 0, 0)).norm(), 0, 1e-9);
  // Right above it: due east of it, (87, 0): 37 m east, min(22.2, sqrt(148)) + 5, within 20 m/s.
  v = standoff_velocity({50, 0, 60}, t, 10, 60, 37, p);
  EXPECT_NEAR(v.x(), 5 + std::sqrt(148.0), 1e-12);
  EXPECT_NEAR(v.y(), 0, 1e-12);
}

// Waiters' places, by hand: on a ring of 37 m a chord of 37 m spans 60 degrees. The first keeps
// its bearing (10 degrees); the second (at 30) is within 60 of it and takes the nearest free
// angle, 70 (50 degrees of turn the other way would be -50: farther); the third (at 20) fits
// neither 10 +- 59 nor 70 +- 59: the nearest free angle is -50 (70 degrees of turn) against 130
// (110). A fourth at 190 keeps it. Seven waiters at one bearing fill the ring's six places
// (0, 60, -60, 120, -120, 180: the smaller turn first, anticlockwise on a tie) and the seventh
// goes to the ring of 74 m at its own bearing. Brute force: every pair on one ring is at least
// 37 m apart as a chord.
TEST(MovingTarget, RingSlotsKeepWaitersApartNearestTheirOwnSide) {
  const double d = kPi / 180;
  const std::vector<double> b = {10 * d, 30 * d, 20 * d, 190 * d};
  const auto s = ring_slots(b, 37, 37);
  ASSERT_EQ(s.size(), 4u);
  const double want[] = {10, 70, -50, -170};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(s[i].radius_m, 37) << i;
    EXPECT_NEAR(s[i].bearing_rad, want[i] * d, 1e-9) << i;
  }
  const std::vector<double> same(7, 0.0);
  const auto f = ring_slots(same, 37, 37);
  ASSERT_EQ(f.size(), 7u);
  const double full[] = {0, 60, -60, 120, -120, 180};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(f[i].radius_m, 37) << i;
    EXPECT_NEAR(std::abs(std::remainder(f[i].bearing_rad - full[i] * d, 2 * kPi)), 0, 1e-9) << i;
  }
  EXPECT_EQ(f[6].radius_m, 74);
  EXPECT_NEAR(f[6].bearing_rad, 0, 1e-12);
  for (std::size_t i = 0; i < f.size(); ++i)
    for (std::size_t j = i + 1; j < f.size(); ++j) {
      const Eigen::Vector2d pi = f[i].radius_m * Eigen::Vector2d(std::cos(f[i].bearing_rad),
                                                                 std::sin(f[i].bearing_rad));
      const Eigen::Vector2d pj = f[j].radius_m * Eigen::Vector2d(std::cos(f[j].bearing_rad),
                                                                 std::sin(f[j].bearing_rad));
      EXPECT_GE((pi - pj).norm(), 37 - 1e-6) << i << " " << j;
    }
}

// The way to a place goes round the ring: a waiter on the ring at bearing 0 bound for 90
// degrees aims at 30 degrees round (kRingStepRad), not straight at its place; one within 30
// degrees of its place aims at the place itself; at its place on the ring of a still target it
// stays put.
TEST(MovingTarget, RingVelocityGoesRoundTheRingToItsPlace) {
  MovingTargetSpec t = line({0, 0}, {0, 0});
  const ApproachParams p = params();
  const double d = kPi / 180;
  // From (37, 0) towards (37 cos 30, 37 sin 30): 2 * 37 sin 15 = 19.15 m away.
  const Eigen::Vector3d v = ring_velocity({37, 0, 60}, t, 10, 60, RingSlot{37, 90 * d}, p);
  const Eigen::Vector2d goal(37 * std::cos(30 * d), 37 * std::sin(30 * d));
  const Eigen::Vector2d dir = (goal - Eigen::Vector2d(37, 0)).normalized();
  EXPECT_NEAR(v.head<2>().normalized().dot(dir), 1, 1e-12);
  const double e = (goal - Eigen::Vector2d(37, 0)).norm();
  EXPECT_NEAR(v.head<2>().norm(), std::min(0.6 * e, std::sqrt(2 * 2 * e)), 1e-9);
  EXPECT_NEAR(v.z(), 0, 1e-12);
  const Eigen::Vector3d w = ring_velocity({37, 0, 60}, t, 10, 60, RingSlot{37, 20 * d}, p);
  const Eigen::Vector2d place(37 * std::cos(20 * d), 37 * std::sin(20 * d));
  EXPECT_NEAR(w.head<2>().normalized().dot((place - Eigen::Vector2d(37, 0)).normalized()), 1,
              1e-12);
  const Eigen::Vector3d still =
      ring_velocity({place.x(), place.y(), 60}, t, 10, 60, RingSlot{37, 20 * d}, p);
  EXPECT_NEAR(still.norm(), 0, 1e-9);
}

}  // namespace
