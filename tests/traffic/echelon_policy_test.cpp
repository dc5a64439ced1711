#include "skylane/traffic/echelon_policy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace skylane::traffic;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

EchelonInput flight(Vector2d o, Vector2d d, double dep = 0, double speed = 10) {
  EchelonInput f;
  f.origin_m = {o.x(), o.y(), 0};
  f.destination_m = {d.x(), d.y(), 0};
  f.departure_s = dep;
  f.speed_mps = speed;
  return f;
}

}  // namespace

TEST(EchelonPolicy, Single) {
  std::vector<EchelonInput> f{flight({0, 0}, {100, 0}), flight({0, 0}, {0, 100})};
  EXPECT_EQ(assign_echelons(EchelonPolicy::kSingle, f, 5), (std::vector<int>{0, 0}));
  EchelonOptions o;
  o.single_layer = 2;
  EXPECT_EQ(assign_echelons(EchelonPolicy::kSingle, f, 5, o), (std::vector<int>{2, 2}));
}

TEST(EchelonPolicy, HeadingSectors) {
  // North 0, north-east 45, east 90, south 180, west 270, north-north-west 337.5 degrees with
  // 4 sectors of 90 degrees.
  std::vector<EchelonInput> f{flight({0, 0}, {0, 100}),  flight({0, 0}, {100, 100}),
                              flight({0, 0}, {100, 0}),  flight({0, 0}, {0, -100}),
                              flight({0, 0}, {-100, 0}), flight({0, 0}, {-41.42, 100})};
  EXPECT_NEAR(track_angle_rad(f[1]), M_PI / 4, 1e-12);
  EXPECT_NEAR(track_angle_rad(f[4]), 1.5 * M_PI, 1e-12);
  EXPECT_EQ(assign_echelons(EchelonPolicy::kHeading, f, 4), (std::vector<int>{0, 0, 1, 2, 3, 3}));
}

TEST(EchelonPolicy, LengthQuantiles) {
  std::vector<EchelonInput> f;
  for (double len : {500.0, 100.0, 800.0, 300.0, 200.0, 700.0, 600.0, 400.0})
    f.push_back(flight({0, 0}, {len, 0}));
  // 8 flights in 4 layers: two per layer, shortest lowest.
  EXPECT_EQ(assign_echelons(EchelonPolicy::kLength, f, 4),
            (std::vector<int>{2, 0, 3, 1, 0, 3, 2, 1}));
  // The planned track counts, not the straight line: an L-shaped 150 m track beats 120 m.
  std::vector<EchelonInput> g{flight({0, 0}, {100, 50}), flight({0, 0}, {120, 0})};
  g[0].track_m = {{0, 0}, {100, 0}, {100, 50}};
  EXPECT_DOUBLE_EQ(trip_length_m(g[0]), 150.0);
  EXPECT_EQ(assign_echelons(EchelonPolicy::kLength, g, 2), (std::vector<int>{1, 0}));
}

TEST(EchelonPolicy, PredictedConflictByHand) {
  // Crossing at (500, 0) both at t = 50 s: conflict. b departing 10 s later passes the crossing
  // point 100 m after a: no conflict with rpz 32 m (closest approach 100 / sqrt(2) = 70.7 m).
  auto a = make_trajectory(flight({0, 0}, {1000, 0}));
  auto b = make_trajectory(flight({500, -500}, {500, 500}));
  auto late = make_trajectory(flight({500, -500}, {500, 500}, 10));
  EXPECT_TRUE(predicted_conflict(a, b, 32));
  EXPECT_FALSE(predicted_conflict(a, late, 32));
  EXPECT_TRUE(predicted_conflict(a, late, 71));
  EXPECT_FALSE(predicted_conflict(a, late, 70));
  // Not airborne at the same time: a lands at 100 s.
  EXPECT_FALSE(predicted_conflict(a, make_trajectory(flight({500, -500}, {500, 500}, 101)), 1e4));
  // An L-shaped track, east then north, reaching (500, 0) at t = (400 + 100) / 10 = 50 s, when
  // a is there too; departing 20 s later it passes 200 m behind a.
  EchelonInput l = flight({100, -100}, {500, 300});
  l.track_m = {{100, -100}, {500, -100}, {500, 300}};
  EXPECT_TRUE(predicted_conflict(a, make_trajectory(l), 32));
  l.departure_s = 20;
  EXPECT_FALSE(predicted_conflict(a, make_trajectory(l), 32));
}

TEST(EchelonPolicy, ConflictAware) {
  std::vector<EchelonInput> f{
      flight({0, 0}, {1000, 0}, 0),          // 0: layer 0
      flight({500, -500}, {500, 500}, 0),    // 1: crosses 0 at 50 s: layer 1
      flight({0, 300}, {1000, 300}, 5),      // 2: parallel to 0, 300 m away: layer 0
      flight({1000, 10}, {0, 10}, 1),        // 3: head-on with 0 and crosses 1: layer 2
      flight({500, -500}, {500, 500}, 300),  // 4: after everyone landed: layer 0
  };
  auto e = assign_echelons(EchelonPolicy::kConflictAware, f, 3);
  EXPECT_EQ(e, (std::vector<int>{0, 1, 0, 2, 0}));
  // Two layers only: 3 conflicts with 0 in layer 0 and with 1 in layer 1: tie, lowest layer.
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2),
            (std::vector<int>{0, 1, 0, 0, 0}));
  // A pure function: the same input gives the same layers.
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 3), e);
}
