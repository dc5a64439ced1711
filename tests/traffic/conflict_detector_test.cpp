#include "skylane/traffic/conflict_detector.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <vector>

#include "expect_same_conflicts.hpp"
#include "skylane/traffic/random_stream.hpp"

using namespace skylane::traffic;
using Eigen::Vector3d;

namespace {

struct Fleet {
  std::vector<Vector3d> pos, vel;
  std::vector<std::uint32_t> ids;
  std::vector<std::uint8_t> active;
  TrafficView view() const { return {pos, vel, ids, active}; }
  void add(Vector3d p, Vector3d v, bool on = true) {
    ids.push_back(static_cast<std::uint32_t>(1000 + ids.size()));
    pos.push_back(p);
    vel.push_back(v);
    active.push_back(on ? 1 : 0);
  }
};

SeparationSpec sep_default() { return SeparationSpec{}; }  // 32 m, 7.62 m, 20 s

std::optional<PairGeometry> pair(Vector3d pa, Vector3d va, Vector3d pb, Vector3d vb) {
  return evaluate_pair(pa, va, pb, vb, sep_default());
}

}  // namespace

TEST(ConflictCpa, HeadOnInsideLookahead) {
  // Closing at 20 m/s from 300 m: |300 - 20 t| < 32 for t in (13.4, 16.6); CPA at 15 s, 0 m.
  auto g = pair({0, 0, 50}, {10, 0, 0}, {300, 0, 50}, {-10, 0, 0});
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->t_in_s, 13.4, 1e-12);
  EXPECT_NEAR(g->t_out_s, 16.6, 1e-12);
  EXPECT_NEAR(g->tcpa_s, 15.0, 1e-12);
  EXPECT_NEAR(g->dcpa_m, 0.0, 1e-12);
  EXPECT_FALSE(g->los);
  EXPECT_DOUBLE_EQ(g->dist_h_m, 300.0);
}

TEST(ConflictCpa, HeadOnBeyondLookahead) {
  // Intrusion would start at (1000 - 32) / 20 = 48.4 s > 20 s.
  EXPECT_FALSE(pair({0, 0, 50}, {10, 0, 0}, {1000, 0, 50}, {-10, 0, 0}));
  auto far = evaluate_pair({0, 0, 50}, {10, 0, 0}, {1000, 0, 50}, {-10, 0, 0},
                           SeparationSpec{32, 7.62, 50, 0, 5});
  ASSERT_TRUE(far);
  EXPECT_NEAR(far->t_in_s, 48.4, 1e-12);
}

TEST(ConflictCpa, Crossing) {
  // A east from (-100, 0), B north from (0, -100), both 10 m/s: relative distance
  // sqrt(2) |100 - 10 t|, below 32 for |100 - 10 t| < 16 sqrt(2).
  auto g = pair({-100, 0, 60}, {10, 0, 0}, {0, -100, 60}, {0, 10, 0});
  ASSERT_TRUE(g);
  const double half = 1.6 * std::sqrt(2.0);
  EXPECT_NEAR(g->t_in_s, 10 - half, 1e-12);
  EXPECT_NEAR(g->t_out_s, 10 + half, 1e-12);
  EXPECT_NEAR(g->tcpa_s, 10.0, 1e-12);
  EXPECT_NEAR(g->dcpa_m, 0.0, 1e-9);
  EXPECT_NEAR(g->dist_h_m, 100 * std::sqrt(2.0), 1e-12);
}

TEST(ConflictCpa, ParallelSameVelocity) {
  const double inf = std::numeric_limits<double>::infinity();
  auto in = pair({0, 0, 50}, {12, 3, 0}, {0, 20, 52}, {12, 3, 0});
  ASSERT_TRUE(in);
  EXPECT_TRUE(in->los);
  EXPECT_EQ(in->t_in_s, -inf);
  EXPECT_EQ(in->t_out_s, inf);
  EXPECT_FALSE(pair({0, 0, 50}, {12, 3, 0}, {0, 50, 50}, {12, 3, 0}));
}

TEST(ConflictCpa, VerticalSeparation) {
  // Head-on but 10 m apart vertically (> 7.62 m): no conflict; 5 m apart: conflict.
  EXPECT_FALSE(pair({0, 0, 50}, {10, 0, 0}, {300, 0, 60}, {-10, 0, 0}));
  EXPECT_TRUE(pair({0, 0, 50}, {10, 0, 0}, {300, 0, 55}, {-10, 0, 0}));
  // Same column, B 30 m above descending at 2 m/s: |30 - 2 t| < 7.62 for t in (11.19, 18.81).
  auto g = pair({0, 0, 50}, {0, 0, 0}, {5, 0, 80}, {0, 0, -2});
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->t_in_s, (30 - 7.62) / 2, 1e-12);
  EXPECT_NEAR(g->t_out_s, (30 + 7.62) / 2, 1e-12);
  // Horizontal overlap (11.2 s .. 12.8 s) and vertical overlap (0 .. 1.19 s) never meet.
  EXPECT_FALSE(pair({0, 0, 50}, {10, 0, 0}, {240, 0, 55}, {-10, 0, 2}));
}

TEST(ConflictCpa, Diverging) {
  // In LoS now and separating: the intrusion ends at (32 - 20) / 10 = 1.2 s.
  auto g = pair({0, 0, 50}, {0, 0, 0}, {20, 0, 50}, {10, 0, 0});
  ASSERT_TRUE(g);
  EXPECT_TRUE(g->los);
  EXPECT_NEAR(g->t_out_s, 1.2, 1e-12);
  EXPECT_NEAR(g->tcpa_s, 0.0, 0);
  EXPECT_NEAR(g->dcpa_m, 20.0, 1e-12);
  // Outside and separating: the intrusion lies in the past.
  EXPECT_FALSE(pair({0, 0, 50}, {0, 0, 0}, {40, 0, 50}, {10, 0, 0}));
}

TEST(ConflictCpa, AlreadyInLos) {
  auto g = pair({0, 0, 50}, {10, 0, 0}, {10, 0, 53}, {-10, 0, 0});
  ASSERT_TRUE(g);
  EXPECT_TRUE(g->los);
  EXPECT_NEAR(g->t_in_s, (10 - 32) / 20.0, 1e-12);
  EXPECT_NEAR(g->t_out_s, (10 + 32) / 20.0, 1e-12);
  EXPECT_NEAR(g->tcpa_s, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(g->dist_v_m, 3.0);
}

TEST(ConflictCpa, GrazingTheBoundaryIsNoIntrusion) {
  // Minimum distance exactly rpz: the open interval is empty.
  EXPECT_FALSE(pair({0, 0, 50}, {10, 0, 0}, {200, 32, 50}, {-10, 0, 0}));
  EXPECT_TRUE(pair({0, 0, 50}, {10, 0, 0}, {200, 31.9, 50}, {-10, 0, 0}));
}

namespace {

// Random traffic in echelon-like bands: some cruising (vz = 0), some climbing or descending.
Fleet random_fleet(std::uint64_t seed, int n, double half_extent_m, double vmax_mps) {
  RandomStream rng(seed);
  Fleet f;
  for (int i = 0; i < n; ++i) {
    const double layer = 30 + 15 * static_cast<double>(rng.below(5));
    const bool vertical = rng.uniform() < 0.1;
    const double z = vertical ? rng.uniform(0, 120) : layer + rng.uniform(-2, 2);
    const double hdg = rng.uniform(0, 2 * M_PI), spd = rng.uniform(0, vmax_mps);
    const double vz = vertical ? rng.uniform(-3, 5) : 0.0;
    f.add(
        {rng.uniform(-half_extent_m, half_extent_m), rng.uniform(-half_extent_m, half_extent_m), z},
        {spd * std::cos(hdg), spd * std::sin(hdg), vz}, rng.uniform() < 0.95);
  }
  return f;
}

}  // namespace

TEST(GridConflictDetector, MatchesBruteForceOnRandomTraffic) {
  struct Case {
    std::uint64_t seed;
    int n;
    double half_extent_m, vmax_mps;
  };
  const Case cases[] = {{1, 3000, 1000, 15},
                        {2, 3000, 400, 20},
                        {3, 2000, 5000, 15},
                        {4, 2500, 1000, 40},
                        {5, 1500, 150, 10}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.seed);
    Fleet f = random_fleet(c.seed, c.n, c.half_extent_m, c.vmax_mps);
    GridConflictDetector grid(sep_default());
    BruteForceConflictDetector brute(sep_default());
    auto g = grid.detect(f.view());
    auto b = brute.detect(f.view());
    EXPECT_GT(b.size(), 0u);
    expect_same(g, b);
    EXPECT_LT(grid.stats().candidates, static_cast<std::size_t>(c.n) * c.n / 8);
  }
}

TEST(GridConflictDetector, MatchesBruteForceWithOtherOptions) {
  Fleet f = random_fleet(7, 2000, 800, 15);
  SeparationSpec sep{50, 10, 30, 0, 5};
  BruteForceConflictDetector brute(sep);
  auto b = brute.detect(f.view());
  for (GridOptions opt :
       {GridOptions{1, 0, 0}, GridOptions{8, 0, 0}, GridOptions{3, 17, 4}, GridOptions{4, 0, 0, 64},
        GridOptions{2, 0, 0, 1u << 22, 2}, GridOptions{5, 0, 0, 1u << 22, 3}}) {
    GridConflictDetector grid(sep, opt);
    expect_same(grid.detect(f.view()), b);
  }
}

// Every width of the box scan (8 lanes with AVX2 where the CPU has it, 4 with SSE2, scalar)
// finds the same pairs, on dense traffic with cells much longer than a scan step.
TEST(GridConflictDetector, SameOutputOnEveryScanWidth) {
  Fleet f = random_fleet(21, 3000, 500, 15);
  BruteForceConflictDetector brute(sep_default());
  const auto b = brute.detect(f.view());
  ASSERT_GT(b.size(), 1000u);
  for (int lanes : {0, 8, 4, 1}) {
    SCOPED_TRACE(lanes);
    GridOptions opt;
    opt.scan_lanes = lanes;
    GridConflictDetector grid(sep_default(), opt);
    expect_same(grid.detect(f.view()), b);
  }
}

TEST(GridConflictDetector, DegenerateAndInvalidSlots) {
  Fleet f;
  for (int i = 0; i < 50; ++i) f.add({10, 10, 50}, {5, 0, 0});  // all in one point
  f.add({std::nan(""), 0, 50}, {0, 0, 0});                      // non-finite: skipped
  f.add({10, 10, 50}, {0, 0, 0}, false);                        // inactive: skipped
  GridConflictDetector grid(sep_default());
  BruteForceConflictDetector brute(sep_default());
  auto g = grid.detect(f.view());
  EXPECT_EQ(g.size(), 50u * 49 / 2);
  expect_same(g, brute.detect(f.view()));
  EXPECT_EQ(grid.stats().active, 50u);
  // An empty 'active' span means all slots, and fewer than two slots give nothing.
  Fleet one;
  one.add({0, 0, 0}, {0, 0, 0});
  EXPECT_TRUE(grid.detect({one.pos, one.vel, one.ids, {}}).empty());
}

TEST(GridConflictDetector, NoZoneNoConflicts) {
  Fleet f;
  f.add({0, 0, 50}, {1, 0, 0});
  f.add({0, 0, 50}, {-1, 0, 0});
  SeparationSpec none{0, 7.62, 20, 0, 5};
  EXPECT_TRUE(GridConflictDetector(none).detect(f.view()).empty());
  EXPECT_TRUE(BruteForceConflictDetector(none).detect(f.view()).empty());
}

TEST(GridConflictDetector, ReusesItsBuffers) {
  Fleet f = random_fleet(11, 1000, 500, 15);
  GridConflictDetector grid(sep_default());
  auto first = grid.detect(f.view());
  const Conflict* p = first.data();
  const std::size_t n = first.size();
  auto second = grid.detect(f.view());
  EXPECT_EQ(second.data(), p);
  EXPECT_EQ(second.size(), n);
}

// The branch-free narrow phase at its boundaries, each against a hand computation; and the grid
// and the all-pairs detector agree on a fleet made of exactly these pairs.
TEST(ConflictCpa, BoundariesOfTheDecision) {
  const SeparationSpec sep = sep_default();
  // Exactly rpz apart now, same velocity: touching is no intrusion; just inside is LoS forever.
  EXPECT_FALSE(pair({0, 0, 50}, {5, 0, 0}, {32, 0, 50}, {5, 0, 0}));
  auto in = pair({0, 0, 50}, {5, 0, 0}, {31.999, 0, 50}, {5, 0, 0});
  ASSERT_TRUE(in);
  EXPECT_TRUE(in->los);
  // Exactly hpz apart vertically (dz = 7.62 exactly in doubles), level: no intrusion; just
  // inside: LoS.
  EXPECT_FALSE(pair({0, 0, 0}, {0, 0, 0}, {0, 0, 7.62}, {0, 0, 0}));
  EXPECT_TRUE(pair({0, 0, 0}, {0, 0, 0}, {0, 0, 7.6}, {0, 0, 0}));
  // Zero relative velocity outside the zone (parallel tracks 40 m apart): never a conflict.
  EXPECT_FALSE(pair({0, 0, 50}, {10, 3, 0}, {0, 40, 50}, {10, 3, 0}));
  // Parallel tracks, opposite directions, 31 m apart laterally: the CPA (31 m) is inside; 33 m
  // apart it is outside.
  EXPECT_TRUE(pair({0, 0, 50}, {10, 0, 0}, {200, 31, 50}, {-10, 0, 0}));
  EXPECT_FALSE(pair({0, 0, 50}, {10, 0, 0}, {200, 33, 50}, {-10, 0, 0}));
  // Look-ahead edge: head-on closing at 20 m/s, the intrusion starts at (d - 32) / 20 s.
  // d = 432: t_in = 20 s exactly, not < lookahead; d = 431.9: t_in = 19.995 s.
  EXPECT_FALSE(pair({0, 0, 50}, {10, 0, 0}, {432, 0, 50}, {-10, 0, 0}));
  auto edge = pair({0, 0, 50}, {10, 0, 0}, {431.9, 0, 50}, {-10, 0, 0});
  ASSERT_TRUE(edge);
  EXPECT_NEAR(edge->t_in_s, (431.9 - 32) / 20, 1e-12);
  // Vertical only: B 20 m straight above, descending at 1 m/s: |20 - t| < 7.62 from 12.38 s.
  auto vert = pair({0, 0, 50}, {0, 0, 0}, {0, 0, 70}, {0, 0, -1});
  ASSERT_TRUE(vert);
  EXPECT_NEAR(vert->t_in_s, 20 - 7.62, 1e-12);
  // ... and climbing away: the vertical interval lies in the past.
  EXPECT_FALSE(pair({0, 0, 50}, {0, 0, 0}, {0, 0, 70}, {0, 0, 1}));
  // Outside, not closing (b = 0: moving perpendicular to the line of centres away from CPA 0).
  EXPECT_FALSE(pair({0, 0, 50}, {0, 0, 0}, {40, 0, 50}, {0, 5, 0}));
  // Inside horizontally, vertically separated but closing: the conflict starts when |dz| < hpz.
  auto closing = pair({0, 0, 50}, {0, 0, 0}, {10, 0, 60}, {0, 0, -2});
  ASSERT_TRUE(closing);
  EXPECT_FALSE(closing->los);
  EXPECT_NEAR(closing->t_in_s, (10 - 7.62) / 2, 1e-12);

  Fleet f;
  const auto add_pair = [&](Vector3d pa, Vector3d va, Vector3d pb, Vector3d vb, double shift_m) {
    const Vector3d s{shift_m, 0, 0};
    f.add(pa + s, va);
    f.add(pb + s, vb);
  };
  // The same pairs, 2 km apart from each other along x so that only each pair's two UAVs meet.
  add_pair({0, 0, 50}, {5, 0, 0}, {32, 0, 50}, {5, 0, 0}, 0);
  add_pair({0, 0, 50}, {5, 0, 0}, {31.999, 0, 50}, {5, 0, 0}, 2000);
  add_pair({0, 0, 0}, {0, 0, 0}, {0, 0, 7.62}, {0, 0, 0}, 4000);
  add_pair({0, 0, 0}, {0, 0, 0}, {0, 0, 7.6}, {0, 0, 0}, 6000);
  add_pair({0, 0, 50}, {10, 3, 0}, {0, 40, 50}, {10, 3, 0}, 8000);
  add_pair({0, 0, 50}, {10, 0, 0}, {200, 31, 50}, {-10, 0, 0}, 10000);
  add_pair({0, 0, 50}, {10, 0, 0}, {200, 33, 50}, {-10, 0, 0}, 12000);
  add_pair({0, 0, 50}, {10, 0, 0}, {432, 0, 50}, {-10, 0, 0}, 14000);
  add_pair({0, 0, 50}, {10, 0, 0}, {431.9, 0, 50}, {-10, 0, 0}, 16000);
  add_pair({0, 0, 50}, {0, 0, 0}, {0, 0, 70}, {0, 0, -1}, 18000);
  add_pair({0, 0, 50}, {0, 0, 0}, {0, 0, 70}, {0, 0, 1}, 20000);
  add_pair({0, 0, 50}, {0, 0, 0}, {10, 0, 60}, {0, 0, -2}, 22000);
  BruteForceConflictDetector brute(sep);
  auto b = brute.detect(f.view());
  // Accepted above: pairs 1 (31.999), 3 (7.6), 5 (31 m), 8 (431.9), 9 (descending), 11.
  ASSERT_EQ(b.size(), 6u);
  const std::uint32_t expected_a[] = {2, 6, 10, 16, 18, 22};
  for (std::size_t k = 0; k < b.size(); ++k) {
    EXPECT_EQ(b[k].slot_a, expected_a[k]);
    EXPECT_EQ(b[k].slot_b, expected_a[k] + 1);
  }
  // Every narrow-phase width (4-lane AVX with the 8-lane scan, 2-lane SSE2 otherwise) takes the
  // same decisions at these boundaries.
  for (int lanes : {0, 8, 4, 1}) {
    SCOPED_TRACE(lanes);
    GridOptions opt;
    opt.scan_lanes = lanes;
    GridConflictDetector grid(sep, opt);
    expect_same(grid.detect(f.view()), b);
  }
}

// More UAVs in one cell than a narrow-phase batch holds (600 in one point: 179,700 pairs, every
// one a LoS): the candidate buffers grow past the batch size and nothing is lost.
TEST(GridConflictDetector, MoreHitsThanABatch) {
  Fleet f;
  for (int i = 0; i < 600; ++i) f.add({100, -50, 60}, {0, 7, 0});
  for (int threads : {1, 2}) {
    GridOptions opt;
    opt.threads = threads;
    GridConflictDetector grid(sep_default(), opt);
    auto g = grid.detect(f.view());
    ASSERT_EQ(g.size(), 600u * 599 / 2);
    EXPECT_TRUE(g.front().geo.los);
    EXPECT_EQ(g.back().slot_a, 598u);
    EXPECT_EQ(g.back().slot_b, 599u);
  }
}

// The output does not depend on the thread count, on dense traffic where every phase (slice
// grids, cell scans, output shares) is split between workers.
TEST(GridConflictDetector, SameOutputOnAnyThreadCount) {
  Fleet f = random_fleet(13, 6000, 700, 15);
  GridConflictDetector one(sep_default());
  const auto ref = one.detect(f.view());
  ASSERT_GT(ref.size(), 8192u);  // above the output's share size, so the output is split too
  const std::vector<Conflict> expected(ref.begin(), ref.end());
  for (int threads : {2, 3}) {
    GridOptions opt;
    opt.threads = threads;
    GridConflictDetector grid(sep_default(), opt);
    expect_same(grid.detect(f.view()), expected);
    expect_same(grid.detect(f.view()), expected);  // warm buffers
  }
}

// A pool shared through GridOptions::pool is used (and reported by pool()) instead of one of the
// detector's own, and the output is the same as on one thread; the pool outlives the detector.
TEST(GridConflictDetector, SharedPoolGivesTheSameOutput) {
  Fleet f = random_fleet(13, 6000, 700, 15);
  GridConflictDetector one(sep_default());
  const auto ref = one.detect(f.view());
  const std::vector<Conflict> expected(ref.begin(), ref.end());
  WorkerPool shared(2);
  {
    GridOptions opt;
    opt.threads = 7;  // ignored: the shared pool's size counts
    opt.pool = &shared;
    GridConflictDetector grid(sep_default(), opt);
    EXPECT_EQ(grid.pool(), &shared);
    expect_same(grid.detect(f.view()), expected);
  }
  int calls = 0;  // still alive and usable after the detector is gone
  shared.run([&](int k) {
    if (k == 0) ++calls;
  });
  EXPECT_EQ(calls, 1);
}

// Dense enough (more than 16,384 conflicts) for the parallel two-pass key sort, on 2 and 3
// workers, with the all-pairs detector as the oracle; and on cells much smaller than the boxes
// (every entry class occurs) as well.
TEST(GridConflictDetector, ParallelKeySortMatchesBruteForce) {
  Fleet f = random_fleet(17, 6000, 450, 15);
  BruteForceConflictDetector brute(sep_default());
  const auto b = brute.detect(f.view());
  ASSERT_GT(b.size(), 16384u);
  const std::vector<Conflict> expected(b.begin(), b.end());
  for (GridOptions opt : {GridOptions{2, 0, 0, 1u << 22, 2}, GridOptions{2, 0, 0, 1u << 22, 3},
                          GridOptions{3, 20, 5, 1u << 22, 2}}) {
    GridConflictDetector grid(sep_default(), opt);
    expect_same(grid.detect(f.view()), expected);
    expect_same(grid.detect(f.view()), expected);  // warm buffers
  }
}

// The narrow phase with the 8-lane scan first decides most candidates without a division
// (inside the zone now: accepted; no two horizontal roots, the vertical zone out of reach or not
// closing: rejected) and takes only the rest through the full decision. Pairs placed at each of
// those conditions' boundaries (tangent paths: disc = 0; b = 0; a = 0 inside, outside and on the
// circle; dvz = 0 at |dz| = hpz; LoS at its edges), exactly and a few ulps either side, 1 km
// apart so that each pair meets only itself: every scan width and thread count returns exactly
// the all-pairs detector's list.
TEST(GridConflictDetector, DivisionFreePretestKeepsEveryBoundaryPair) {
  const SeparationSpec sep = sep_default();
  const double r = sep.rpz_m, h = sep.hpz_m;
  RandomStream rng(77);
  Fleet f;
  int placed = 0;
  const auto add = [&](Vector3d pa, Vector3d va, Vector3d pb, Vector3d vb) {
    const Vector3d off{1024.0 * (placed % 64), 1024.0 * (placed / 64), 0};
    f.add(pa + off, va);
    f.add(pb + off, vb);
    ++placed;
  };
  const auto nudge = [&](double x, int ulps) {
    const double to = ulps > 0 ? std::numeric_limits<double>::infinity() : 0.0;
    for (int k = 0; k < std::abs(ulps); ++k) x = std::nextafter(x, to);
    return x;
  };
  for (int ulps = -3; ulps <= 3; ++ulps) {
    // Tangent: B passes A at exactly rpz (head-on offset), level and in the vertical zone.
    add({0, 0, 50}, {10, 0, 0}, {200, nudge(r, ulps), 50}, {-10, 0, 0});
    add({0, 0, 50}, {0, 7, 0}, {nudge(r, ulps), 300, 50}, {0, -8, 0});
    // b = 0 exactly: moving perpendicular to the line of centres, outside, on and inside.
    add({0, 0, 50}, {0, 0, 0}, {nudge(r, ulps), 0, 50}, {0, 5, 0});
    add({0, 0, 50}, {0, 3, 0}, {nudge(r, ulps), 0, nudge(50 + h, ulps)}, {0, 3, -1});
    // a = 0 (same horizontal velocity): c < 0, c = 0, c > 0, level or closing vertically.
    add({0, 0, 50}, {6, 2, 0}, {nudge(r, ulps), 0, 50}, {6, 2, 0});
    add({0, 0, 50}, {6, 2, 0}, {0, nudge(r, ulps), 70}, {6, 2, -2});
    add({0, 0, 50}, {6, 2, 0}, {nudge(0.6 * r, ulps), nudge(0.8 * r, ulps), 50 + 3 * h},
        {6, 2, 0.5});
    // dvz = 0 at |dz| = hpz, inside horizontally and closing horizontally.
    add({0, 0, 50}, {0, 0, 0}, {5, 0, nudge(50 + h, ulps)}, {0, 0, 0});
    add({0, 0, 50}, {4, 0, 0}, {100, 0, nudge(50 - h, ulps)}, {-4, 0, 0});
    // LoS at its edges (the direct test), moving apart.
    add({0, 0, 50}, {-3, 0, 0}, {nudge(r, ulps), 0, nudge(50 + 0.999 * h, ulps)}, {3, 0, 0});
    // Inside horizontally, vertically apart and diverging or closing slowly.
    add({0, 0, 50}, {0, 0, 0}, {3, 4, nudge(50 + 2 * h, ulps)}, {0, 0, 0.5});
    add({0, 0, 50}, {0, 0, 0}, {3, 4, nudge(50 + 2 * h, ulps)}, {0, 0, -nudge(0.381, ulps)});
  }
  // Random pairs near the circle, with velocities on a coarse grid (many exact zeros and ties).
  for (int k = 0; k < 1500; ++k) {
    const double ang = rng.uniform(0, 2 * M_PI), rad = r * (1 + rng.uniform(-1e-3, 1e-3));
    const Vector3d pb{rad * std::cos(ang), rad * std::sin(ang),
                      50 + h * static_cast<double>(rng.below(5)) * 0.5};
    const auto q = [&] { return 0.5 * static_cast<double>(static_cast<int>(rng.below(21)) - 10); };
    add({0, 0, 50}, {q(), q(), 0.5 * q()}, pb, {q(), q(), 0.5 * q()});
  }
  BruteForceConflictDetector brute(sep);
  const auto b = brute.detect(f.view());
  const std::vector<Conflict> expected(b.begin(), b.end());
  ASSERT_GT(expected.size(), 500u);
  ASSERT_LT(expected.size(), static_cast<std::size_t>(placed));  // rejections too
  for (int lanes : {0, 8, 4, 1})
    for (int threads : {1, 2}) {
      SCOPED_TRACE(testing::Message() << "lanes " << lanes << " threads " << threads);
      GridOptions opt;
      opt.scan_lanes = lanes;
      opt.threads = threads;
      GridConflictDetector grid(sep, opt);
      expect_same(grid.detect(f.view()), expected);
    }
}
