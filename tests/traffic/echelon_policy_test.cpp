#include "skylane/traffic/echelon_policy.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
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

// The conflict window by hand. a flies east along n = 0 at 10 m/s from t = 0 (at (500, 0) at
// 50 s); b flies north along e = 500 at 10 m/s from t = 10 s (at (500, 0) at 60 s), so at the
// same instant they are never closer than 100 / sqrt(2) = 70.7 m. With times up to w apart the
// squared distance is (10 t - 500)^2 + (10 u - 600)^2 with |t - u| <= w: w >= 10 reaches 0; for
// w = 5 the minimum is on u = t + 5, at 10 t = 525: 25^2 + 25^2, a distance of 35.36 m.
TEST(EchelonPolicy, PredictedConflictWithAWindowByHand) {
  auto a = make_trajectory(flight({0, 0}, {1000, 0}));
  auto b = make_trajectory(flight({500, -500}, {500, 500}, 10));
  EXPECT_FALSE(predicted_conflict(a, b, 70, 0));
  EXPECT_TRUE(predicted_conflict(a, b, 1, 10));
  EXPECT_TRUE(predicted_conflict(a, b, 36, 5));
  EXPECT_FALSE(predicted_conflict(a, b, 35, 5));
  // Symmetric in its arguments.
  EXPECT_TRUE(predicted_conflict(b, a, 36, 5));
  EXPECT_FALSE(predicted_conflict(b, a, 35, 5));
  // A column at (500, 0) from 40 to 45 s: a passes it at 50 s. At the same instant a is 50 m off
  // (at e = 450 at 45 s); 2 s apart, 30 m (e = 470 at 47 s); 5 s apart, 0.
  const auto col = make_column({500, 0}, 40, 45);
  EXPECT_FALSE(predicted_conflict(a, col, 49, 0));
  EXPECT_TRUE(predicted_conflict(a, col, 51, 0));
  EXPECT_TRUE(predicted_conflict(a, col, 31, 2));
  EXPECT_FALSE(predicted_conflict(a, col, 29, 2));
  EXPECT_TRUE(predicted_conflict(col, a, 0.1, 5));
  // Time windows that do not overlap even with the window: a has landed at 100 s.
  EXPECT_FALSE(predicted_conflict(a, make_column({1000, 0}, 111, 120), 1e4, 10));
  EXPECT_TRUE(predicted_conflict(a, make_column({1000, 0}, 109, 120), 1, 10));
}

// Against brute force: random piecewise trajectories, the minimum distance over a fine grid of
// (t, u) with |t - u| <= w. The grid overestimates the true minimum by at most the distance both
// move in half a grid step, so cases that near the threshold are skipped.
TEST(EchelonPolicy, PredictedConflictWithAWindowMatchesBruteForce) {
  std::mt19937_64 rng(7);
  auto uni = [&](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  int checked = 0, hits = 0;
  for (int trial = 0; trial < 300; ++trial) {
    auto random_traj = [&] {
      EchelonInput f =
          flight({uni(0, 400), uni(0, 400)}, {uni(0, 400), uni(0, 400)}, uni(0, 30), uni(5, 15));
      f.track_m = {f.origin_m.head<2>(), {uni(0, 400), uni(0, 400)}, f.destination_m.head<2>()};
      return make_trajectory(f);
    };
    const auto a = random_traj(), b = random_traj();
    const double w = uni(0, 20), r = uni(5, 60);
    auto pos = [](const Trajectory4d& tr, double t) {
      std::size_t k = 0;
      while (k + 2 < tr.t_s.size() && tr.t_s[k + 1] < t) ++k;
      const double dt = tr.t_s[k + 1] - tr.t_s[k];
      const double u = dt > 0 ? std::clamp((t - tr.t_s[k]) / dt, 0.0, 1.0) : 0.0;
      return Vector2d(tr.pos_m[k] + (tr.pos_m[k + 1] - tr.pos_m[k]) * u);
    };
    const double step = 0.1;
    double best = 1e300;
    for (double t = a.start_s(); t <= a.end_s(); t += step)
      for (double u = std::max(b.start_s(), t - w); u <= std::min(b.end_s(), t + w); u += step)
        best = std::min(best, (pos(a, t) - pos(b, u)).norm());
    const double slack = 2 * 15 * step;  // both at up to 15 m/s, a whole step each
    if (std::abs(best - r) < slack) continue;
    ++checked;
    hits += best < r;
    EXPECT_EQ(predicted_conflict(a, b, r, w), best < r) << "trial " << trial;
  }
  EXPECT_GT(checked, 250);
  EXPECT_GT(hits, 20);
  EXPECT_LT(hits, checked - 20);
}

// The airspace model. Two layers, middles 66 and 78 m, climb 5 m/s. Flight 0 (layer 0) cruises
// east along n = 0 from t = 66 / 5 = 13.2 s, over (500, 0) at 63.2 s. Flight 1 departs from
// (500, 0) at 50 s to the north. In the plain model it would cruise from (500, 0) at 50 s, when
// flight 0 is there too: 1 conflict in layer 0, none in layer 1, so layer 1. Modelled, its climb
// crosses layer 0 (66 +- 7.62 m) from 61.7 s to 64.7 s right where flight 0 passes at 63.2 s:
// layer 1 costs that 1 conflict too, and its cruise in layer 0 (from 63.2 s at (500, 0), as flight
// 0 is there) 1: a tie, so the lowest layer. Going up does not escape a flight it must climb
// through.
TEST(EchelonPolicy, ConflictAwareCountsTheClimbThroughLowerLayers) {
  std::vector<EchelonInput> f{flight({0, 0}, {1000, 0}, 0), flight({500, 0}, {500, 800}, 50)};
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2), (std::vector<int>{0, 1}));
  EchelonOptions o;
  o.layers = {{60, 72}, {72, 84}};
  o.climb_mps = 5;
  o.descent_mps = 3;
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2, o), (std::vector<int>{0, 0}));
  // Departing 20 s later (70 s) its climb crosses layer 0 at 81.7-84.7 s, when flight 0 is
  // 185 m on, and its layer-0 cruise starts 200 m behind flight 0: nothing anywhere, the lowest.
  f[1].departure_s = 70;
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2, o), (std::vector<int>{0, 0}));
}

// The window in the policy: b crosses a's track 10 s after a (the hand case above), so at the
// same instant the two never meet and both get the lowest layer; with a 15 s window it is a
// conflict, and b goes up.
TEST(EchelonPolicy, ConflictAwareWithAWindowSeparatesNearMisses) {
  std::vector<EchelonInput> f{flight({0, 0}, {1000, 0}, 0), flight({500, -500}, {500, 500}, 10)};
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2), (std::vector<int>{0, 0}));
  EchelonOptions o;
  o.window_s = 15;
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2, o), (std::vector<int>{0, 1}));
}

// Same-instant conflicts come first; the window only parts layers they tie. a (east along
// n = 0) and c (east along n = 300, never near a) take layer 0. b (south along e = 600 from
// 10 s) is over (600, 0) at 60 s as a is: layer 1. d (north along e = 600 from 25 s) never meets
// a or c at the same instant (106 m and 318 m at the closest) but passes where a was 15 s
// earlier and c 45 s earlier: 2 conflicts within a 60 s window in layer 0; in layer 1 it meets
// b head-on at 67.5 s, 1 conflict at the same instant. Counting the window alone would send it
// up into that head-on meeting; the pair (instant, window) keeps it in layer 0.
TEST(EchelonPolicy, ConflictAwareWindowOnlyBreaksTiesOfTheSameInstantCount) {
  std::vector<EchelonInput> f{flight({0, 0}, {1000, 0}, 0), flight({0, 300}, {1000, 300}, 0),
                              flight({600, 500}, {600, -500}, 10),
                              flight({600, -500}, {600, 500}, 25)};
  const auto a = make_trajectory(f[0]), c = make_trajectory(f[1]), b = make_trajectory(f[2]),
             d = make_trajectory(f[3]);
  ASSERT_TRUE(predicted_conflict(a, b, 32));
  ASSERT_FALSE(predicted_conflict(a, d, 32));
  ASSERT_FALSE(predicted_conflict(c, d, 32));
  ASSERT_TRUE(predicted_conflict(a, d, 32, 60));
  ASSERT_TRUE(predicted_conflict(c, d, 32, 60));
  ASSERT_TRUE(predicted_conflict(b, d, 32));
  EchelonOptions o;
  o.window_s = 60;
  EXPECT_EQ(assign_echelons(EchelonPolicy::kConflictAware, f, 2, o),
            (std::vector<int>{0, 0, 1, 0}));
}
