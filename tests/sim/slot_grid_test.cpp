// SlotGrid against a scan of every slot: for random fleets (clustered and spread, hovering and
// at 20 m/s) and random queries, every slot within reach + |v| x horizon of the query point is
// handed to the caller exactly once, and a caller's "found" stops the query.
#include "skylane/sim/slot_grid.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace {

using Eigen::Vector3d;
using skylane::sim::SlotGrid;

// Uniform in [lo, hi) from raw bits (bit-identical across standard libraries).
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

TEST(SlotGrid, HandsOverEverySlotWithinReachOnce) {
  std::mt19937_64 rng(7);
  for (int round = 0; round < 40; ++round) {
    const std::size_t n = round == 0 ? 1 : static_cast<std::size_t>(uniform(rng, 0, 600));
    const double span_m = round % 3 == 0 ? 50.0 : 2500.0;  // one cell, or many
    std::vector<Vector3d> pos(n), vel(n);
    for (std::size_t j = 0; j < n; ++j) {
      pos[j] = {uniform(rng, -span_m, span_m), uniform(rng, -span_m, span_m), uniform(rng, 0, 120)};
      const double v = j % 4 == 0 ? 0.0 : uniform(rng, 0, 20);
      const double a = uniform(rng, 0, 6.283185307179586);
      vel[j] = {v * std::cos(a), v * std::sin(a), uniform(rng, -3, 3)};
    }
    SlotGrid g;
    g.build(pos, vel);
    for (int q = 0; q < 30; ++q) {
      const Vector3d o(uniform(rng, -1.2 * span_m, 1.2 * span_m),
                       uniform(rng, -1.2 * span_m, 1.2 * span_m), 80);
      const double reach = uniform(rng, 0, 120), horizon = uniform(rng, 0, 45);
      std::vector<int> seen(n, 0);
      EXPECT_FALSE(g.any_near(o, reach, horizon, [&](std::size_t j) {
        ++seen[j];
        return false;
      }));
      for (std::size_t j = 0; j < n; ++j) {
        EXPECT_LE(seen[j], 1);
        const bool within =
            (pos[j].head<2>() - o.head<2>()).norm() <= reach + vel[j].head<2>().norm() * horizon;
        if (within) {
          EXPECT_EQ(seen[j], 1) << "round " << round << " slot " << j;
        }
      }
      // Stopping: the first slot handed over that is within reach ends the query with true.
      int calls = 0;
      bool any_within = false;
      const bool found = g.any_near(o, reach, horizon, [&](std::size_t j) {
        ++calls;
        const bool w =
            (pos[j].head<2>() - o.head<2>()).norm() <= reach + vel[j].head<2>().norm() * horizon;
        any_within = any_within || w;
        return w;
      });
      EXPECT_EQ(found, any_within);
    }
  }
}

TEST(SlotGrid, EmptyFleetFindsNothing) {
  SlotGrid g;
  g.build({}, {});
  EXPECT_FALSE(g.any_near(Vector3d(0, 0, 0), 100, 10, [](std::size_t) { return true; }));
}

}  // namespace
