#include "skylane/traffic/coherent_conflict_detector.hpp"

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

// Moving traffic over many ticks, as the simulator keeps it: dense slots, swap-remove when a UAV
// leaves, new slots appended at departures, ids stable per UAV.
struct Traffic {
  std::vector<Vector3d> pos, vel;
  std::vector<std::uint32_t> ids;
  std::vector<std::uint8_t> active;
  std::uint32_t next_id = 7;
  RandomStream rng;
  double half_m, vmax_mps;
  Traffic(std::uint64_t seed, double half_extent_m, double vmax) : rng(seed) {
    half_m = half_extent_m;
    vmax_mps = vmax;
  }
  TrafficView view() const { return {pos, vel, ids, active}; }
  Vector3d random_velocity() {
    const double hdg = rng.uniform(0, 2 * M_PI), spd = rng.uniform(0, vmax_mps);
    const double vz = rng.uniform() < 0.15 ? rng.uniform(-3, 4) : 0.0;
    return {spd * std::cos(hdg), spd * std::sin(hdg), vz};
  }
  void depart() {
    const double layer = 30 + 15 * static_cast<double>(rng.below(4));
    pos.push_back(
        {rng.uniform(-half_m, half_m), rng.uniform(-half_m, half_m), layer + rng.uniform(-2, 2)});
    vel.push_back(random_velocity());
    ids.push_back(next_id);
    next_id += 1 + static_cast<std::uint32_t>(rng.below(3));  // ids with gaps
    active.push_back(1);
  }
  void remove(std::size_t s) {  // swap-remove, as sim::World::remove
    const std::size_t last = ids.size() - 1;
    pos[s] = pos[last];
    vel[s] = vel[last];
    ids[s] = ids[last];
    active[s] = active[last];
    pos.pop_back();
    vel.pop_back();
    ids.pop_back();
    active.pop_back();
  }
  // One tick of dt: straight flight with jitter, a few turns (a sudden new velocity), jumps
  // (teleports, crash impulses), departures and removals, inactive slots.
  // jitter_mps: the largest random velocity change per tick (a controller's corrections).
  void step(double dt_s, double p_turn, double p_jump, int departures, int removals,
            double jitter_mps = 0.005) {
    for (std::size_t s = 0; s < ids.size(); ++s) {
      pos[s] += vel[s] * dt_s;
      vel[s] += Vector3d(rng.uniform(-jitter_mps, jitter_mps), rng.uniform(-jitter_mps, jitter_mps),
                         rng.uniform(-jitter_mps, jitter_mps));
      if (rng.uniform() < p_turn) vel[s] = random_velocity();
      if (rng.uniform() < p_jump) pos[s] += Vector3d(rng.uniform(-80, 80), rng.uniform(-80, 80), 0);
      if (rng.uniform() < 0.002) active[s] = active[s] ? 0 : 1;
    }
    for (int k = 0; k < removals && !ids.empty(); ++k) remove(rng.below(ids.size()));
    for (int k = 0; k < departures; ++k) depart();
  }
};

struct Script {
  int ticks = 60;
  double dt_s = 0.1, p_turn = 0.01, p_jump = 0.002;
  int departures = 3, removals = 3;
  bool waves = false;  // alternately 40 removals and 40 departures (the view shrinks and grows)
};

// Every tick of a run compared with the all-pairs detector; returns the detector's totals.
CoherentConflictDetector::Stats run_against_brute(std::uint64_t seed, int n, double half_m,
                                                  const CoherentOptions& opt, const Script& r) {
  Traffic tr(seed, half_m, 15);
  for (int i = 0; i < n; ++i) tr.depart();
  const SeparationSpec sep{};
  CoherentConflictDetector coherent(sep, opt);
  BruteForceConflictDetector brute(sep);
  std::size_t pairs = 0;
  for (int k = 0; k < r.ticks; ++k) {
    SCOPED_TRACE(k);
    const auto b = brute.detect(tr.view());
    pairs += b.size();
    expect_same(coherent.detect(tr.view(), r.dt_s * k), b);
    if (testing::Test::HasFatalFailure()) break;
    if (r.waves)
      tr.step(r.dt_s, r.p_turn, r.p_jump, k % 2 ? 40 : 0, k % 2 ? 0 : 40);
    else
      tr.step(r.dt_s, r.p_turn, r.p_jump, r.departures, r.removals);
  }
  EXPECT_GT(pairs, 0u);
  return coherent.stats();
}

}  // namespace

TEST(CoherentConflictDetector, MatchesBruteForceEveryTickOfMovingTraffic) {
  const auto st = run_against_brute(1, 1500, 600, {}, {});
  // Most ticks are repairs, not rebuilds (60 ticks of 0.1 s, 2 s period: about 3 rebuilds).
  EXPECT_LE(st.rebuilds, 6u);
  EXPECT_GT(st.repairs, 0u);
}

TEST(CoherentConflictDetector, EveryThreadCountAndScanWidth) {
  for (int threads : {1, 2, 3})
    for (int lanes : {1, 4, 0}) {
      SCOPED_TRACE(threads * 10 + lanes);
      CoherentOptions opt;
      opt.grid.threads = threads;
      opt.grid.scan_lanes = lanes;
      Script r;
      r.ticks = 25;
      run_against_brute(2 + static_cast<std::uint64_t>(threads), 1500, 500, opt, r);
    }
}

TEST(CoherentConflictDetector, SuddenTurnsJumpsAndChurn) {
  // Many turns and teleports each tick, heavy departures and removals, small skins and a long
  // rebuild period: the repairs carry almost everything.
  CoherentOptions opt;
  opt.skin_m = 0.5;
  opt.rebuild_s = 5;
  opt.repair_fraction = 0.5;
  Script r;
  r.ticks = 80;
  r.p_turn = 0.05;
  r.p_jump = 0.02;
  r.departures = 12;
  r.removals = 15;
  const auto st = run_against_brute(4, 1200, 400, opt, r);
  EXPECT_LE(st.rebuilds, 3u);
  EXPECT_GT(st.repairs, 1000u);
}

TEST(CoherentConflictDetector, ViewShrinksAndGrowsAgain) {
  CoherentOptions opt;
  opt.repair_fraction = 0.5;
  Script r;
  r.ticks = 40;
  r.waves = true;
  r.p_turn = 0.03;
  const auto st = run_against_brute(9, 1000, 350, opt, r);
  EXPECT_LE(st.rebuilds, 3u);
}

TEST(CoherentConflictDetector, RebuildsWhenTimeJumpsOrGoesBack) {
  Traffic tr(5, 500, 15);
  for (int i = 0; i < 800; ++i) tr.depart();
  const SeparationSpec sep{};
  CoherentConflictDetector coherent(sep);
  BruteForceConflictDetector brute(sep);
  const double times[] = {0.0, 0.1, 0.2, 0.1, 5.0, 5.1, 100.0, 100.1};
  for (double t : times) {
    SCOPED_TRACE(t);
    expect_same(coherent.detect(tr.view(), t), brute.detect(tr.view()));
    tr.step(0.1, 0.01, 0.0, 1, 1);
  }
  EXPECT_EQ(coherent.stats().rebuilds, 4u);  // 0.0, back to 0.1, 5.0, 100.0
}

TEST(CoherentConflictDetector, IdsOnlyLabelTheOutput) {
  Traffic tr(6, 400, 15);
  for (int i = 0; i < 600; ++i) tr.depart();
  const SeparationSpec sep{};
  CoherentConflictDetector coherent(sep);
  BruteForceConflictDetector brute(sep);
  for (int k = 0; k < 6; ++k) {
    SCOPED_TRACE(k);
    if (k == 2) tr.ids[10] = tr.ids[20];  // the same id twice
    if (k == 4) tr.ids[10] = 0xfffffff0u;
    expect_same(coherent.detect(tr.view(), 0.1 * k), brute.detect(tr.view()));
    tr.step(0.1, 0.01, 0.0, 0, 0);
  }
}

TEST(CoherentConflictDetector, InvalidSlotsAndNoZone) {
  Traffic tr(8, 300, 15);
  for (int i = 0; i < 400; ++i) tr.depart();
  const SeparationSpec sep{};
  CoherentConflictDetector coherent(sep);
  BruteForceConflictDetector brute(sep);
  for (int k = 0; k < 10; ++k) {
    SCOPED_TRACE(k);
    tr.pos[static_cast<std::size_t>(k) * 3].x() = std::numeric_limits<double>::quiet_NaN();
    tr.vel[static_cast<std::size_t>(k) * 5].y() = std::numeric_limits<double>::infinity();
    expect_same(coherent.detect(tr.view(), 0.1 * k), brute.detect(tr.view()));
    tr.pos[static_cast<std::size_t>(k) * 3].x() = 0;  // valid again the next tick
    tr.vel[static_cast<std::size_t>(k) * 5].y() = 0;
    tr.step(0.1, 0.01, 0.0, 1, 1);
  }
  CoherentConflictDetector none(SeparationSpec{0, 7.62, 20, 0, 5});
  EXPECT_TRUE(none.detect(tr.view(), 0).empty());
}
