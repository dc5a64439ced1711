#include "skylane/planner/grid_components.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <vector>

#include "skylane/planner/grid_search.hpp"

namespace skylane::planner {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Brute-force oracle: flood fill with the public move rule (grid_search.hpp: move_allowed, the
// bounding box free) and the pitch rule written out here (a move is dropped when
// atan(|dz| / horizontal) exceeds the limit), no masks, no shared code with the labeller.
std::vector<int> oracle(const VoxelGrid& g, bool flat, double max_pitch_rad) {
  std::vector<int> comp(g.size(), -1);
  int next = 0;
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        if (g.is_blocked(x, y, z) || comp[g.index(x, y, z)] >= 0) continue;
        std::vector<Cell> todo{{x, y, z}};
        comp[g.index(x, y, z)] = next;
        while (!todo.empty()) {
          const Cell c = todo.back();
          todo.pop_back();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                if (dx == 0 && dy == 0 && dz == 0) continue;
                if (flat && dz != 0) continue;
                const double horiz = std::sqrt(double(dx * dx + dy * dy));
                if (dz != 0 && std::atan2(1.0, horiz) > max_pitch_rad + 1e-12) continue;
                if (!move_allowed(g, c, dx, dy, dz)) continue;
                const Cell n{c.x + dx, c.y + dy, c.z + dz};
                int& cn = comp[g.index(n.x, n.y, n.z)];
                if (cn < 0) {
                  cn = next;
                  todo.push_back(n);
                }
              }
        }
        ++next;
      }
  return comp;
}

VoxelGrid random_grid(std::mt19937_64& rng, int nx, int ny, int nz, double p_blocked) {
  VoxelGrid g(nx, ny, nz, 1.0);
  for (auto& b : g.blocked) b = (rng() >> 11) * 0x1.0p-53 < p_blocked ? 1 : 0;
  return g;
}

// Same partition: label 0 exactly on blocked cells, and label equality <=> oracle equality
// (a bijection between the two numberings over the kept layers).
void expect_same_partition(const VoxelGrid& g, const GridComponents& c,
                           const std::vector<int>& truth, int z_lo, int z_hi) {
  std::map<std::uint32_t, int> fwd;
  std::map<int, std::uint32_t> back;
  for (int z = z_lo; z < z_hi; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        const std::uint32_t l = c.label({x, y, z});
        const int t = truth[g.index(x, y, z)];
        ASSERT_EQ(l == 0, t < 0) << x << "," << y << "," << z;
        if (l == 0) continue;
        auto [fi, fnew] = fwd.emplace(l, t);
        ASSERT_EQ(fi->second, t) << "two true components share label " << l;
        auto [bi, bnew] = back.emplace(t, l);
        ASSERT_EQ(bi->second, l) << "one true component has two labels";
      }
}

TEST(GridComponents, CourtyardEnclosedByBuildingsIsItsOwnComponent) {
  // 12 x 12, one layer: a wall ring x, y in [3, 8] with the courtyard [4, 7]^2 inside. The ring
  // has a diagonal gap only (cells (8, 8) free, (7, 8) and (8, 7) blocked): without corner
  // cutting that does not open it, so the courtyard is cut off.
  VoxelGrid g(12, 12, 1, 2.0);
  for (int i = 3; i <= 8; ++i) {
    g.set_blocked(i, 3, 0);
    g.set_blocked(i, 8, 0);
    g.set_blocked(3, i, 0);
    g.set_blocked(8, i, 0);
  }
  g.set_blocked(8, 8, 0, false);
  const GridComponents c(g, Connectivity::k8, kPi / 2);
  EXPECT_EQ(c.count(), 2u);
  EXPECT_TRUE(c.connected({5, 5, 0}, {7, 7, 0}));
  EXPECT_TRUE(c.connected({0, 0, 0}, {8, 8, 0}));  // the gap cell belongs to the outside
  EXPECT_FALSE(c.connected({0, 0, 0}, {5, 5, 0}));
  EXPECT_FALSE(c.connected({3, 3, 0}, {3, 3, 0}));  // blocked: label 0, never connected
  EXPECT_EQ(c.label({3, 5, 0}), 0u);
  EXPECT_EQ(c.label({-1, 0, 0}), 0u);
  // Opening one face of the ring joins the courtyard to the outside.
  g.set_blocked(5, 8, 0, false);
  const GridComponents open(g, Connectivity::k8, kPi / 2);
  EXPECT_EQ(open.count(), 1u);
  EXPECT_TRUE(open.connected({0, 0, 0}, {5, 5, 0}));
}

TEST(GridComponents, MatchesBruteForceFloodFillOnRandomGrids) {
  std::mt19937_64 rng(20261213);
  // Pitch limits: planar only (30 deg, below the 35.26 deg of the gentlest climb), the
  // (1, 1, 1) diagonals (40 deg), the (1, 0, 1) ones too (50 deg), every move (90 deg).
  const double pitches[] = {kPi / 6, 40 * kPi / 180, 50 * kPi / 180, kPi / 2};
  for (int trial = 0; trial < 24; ++trial) {
    const int nz = 1 + trial % 4;
    const VoxelGrid g =
        random_grid(rng, 9 + trial % 5, 7 + trial % 3, nz, 0.25 + 0.02 * (trial % 8));
    const bool flat = nz == 1;
    const double pitch = pitches[trial % 4];
    const auto truth = oracle(g, flat, pitch);
    const Connectivity conn = flat ? Connectivity::k8 : Connectivity::k26;
    expect_same_partition(g, GridComponents(g, conn, pitch), truth, 0, nz);
    // One kept layer gives the 3D components restricted to it.
    const int z = trial % nz;
    expect_same_partition(g, GridComponents(g, conn, pitch, z, z + 1), truth, z, z + 1);
  }
}

TEST(GridComponents, EveryPlannerFindsAPathExactlyWhenConnected) {
  std::mt19937_64 rng(77);
  const double pitches[] = {kPi / 6, 40 * kPi / 180, kPi / 2};
  for (int trial = 0; trial < 12; ++trial) {
    const int nz = 1 + trial % 3;
    const VoxelGrid g = random_grid(rng, 14, 12, nz, 0.35);
    const double pitch = pitches[trial % 3];
    const Connectivity conn = nz == 1 ? Connectivity::k8 : Connectivity::k26;
    const GridComponents comp(g, conn, pitch);
    for (int q = 0; q < 12; ++q) {
      auto pick = [&] {
        for (;;) {
          const Cell c{static_cast<int>(rng() % g.nx), static_cast<int>(rng() % g.ny),
                       static_cast<int>(rng() % g.nz)};
          if (!g.is_blocked(c.x, c.y, c.z)) return c;
        }
      };
      SearchProblem p;
      p.grid = &g;
      p.start = pick();
      p.goal = pick();
      p.connectivity = conn;
      p.max_pitch_rad = pitch;
      p.coarse_lining = q % 2 == 1;  // lining's 2 x 2 coarse layer first, then the fine grid
      for (const auto& name : planner_names()) {
        const SearchResult r = make_planner(name)->solve(p);
        EXPECT_EQ(r.status == SearchStatus::kFound, comp.connected(p.start, p.goal))
            << name << " trial " << trial << " status " << to_string(r.status);
      }
    }
  }
}

}  // namespace
}  // namespace skylane::planner
