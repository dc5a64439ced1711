// The octile shortcut post-pass: hand-computed shortcuts (free space, corner cutting, pitch),
// never longer and always valid on random grids, and on the MovingAI Complex map the bounded
// planners that use it stay within (1 + e) of the published optimal lengths (Brewer and
// Sturtevant 2018).
#include "skylane/planner/grid_shortcut.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "movingai_data.hpp"

namespace skylane::planner {
namespace {

const double kSqrt2 = std::sqrt(2.0), kSqrt3 = std::sqrt(3.0);

void expect_unit_moves(const VoxelGrid& g, const std::vector<Cell>& cells) {
  for (std::size_t i = 1; i < cells.size(); ++i) {
    const Cell& a = cells[i - 1];
    const Cell& b = cells[i];
    ASSERT_TRUE(move_allowed(g, a, b.x - a.x, b.y - a.y, b.z - a.z)) << "step " << i;
  }
}

TEST(GridShortcut, FreeSpaceStaircaseBecomesOctileShortest) {
  // (0,0,0) -> (6,3,0) by straight moves only: 9 unit moves; the octile-shortest path is three
  // sqrt2 moves and three unit moves.
  VoxelGrid g(10, 10, 3, 2.0);
  std::vector<Cell> path{{0, 0, 1}};
  for (int k = 0; k < 3; ++k) {
    path.push_back({path.back().x + 1, path.back().y, 1});
    path.push_back({path.back().x + 1, path.back().y, 1});
    path.push_back({path.back().x, path.back().y + 1, 1});
  }
  ASSERT_NEAR(path_cost_m(path, g.res_m), 18.0, 1e-12);
  const auto out = shortcut_cell_path(g, path, ShortcutSpec{});
  EXPECT_EQ(out.front(), path.front());
  EXPECT_EQ(out.back(), path.back());
  expect_unit_moves(g, out);
  EXPECT_NEAR(path_cost_m(out, g.res_m), 2.0 * (3 * kSqrt2 + 3), 1e-12);
}

TEST(GridShortcut, NeverCutsACorner) {
  // (0,0) -> (1,0) -> (1,1): the diagonal needs (0,1) free as well.
  VoxelGrid g(3, 3, 1, 1.0);
  const std::vector<Cell> path{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  ShortcutSpec flat;
  flat.connectivity = Connectivity::k8;
  EXPECT_NEAR(path_cost_m(shortcut_cell_path(g, path, flat), 1.0), kSqrt2, 1e-12);
  g.set_blocked(0, 1, 0);
  const auto out = shortcut_cell_path(g, path, flat);
  EXPECT_EQ(out.size(), 3u);
  EXPECT_NEAR(path_cost_m(out, 1.0), 2.0, 1e-12);
}

TEST(GridShortcut, HonoursThePitchLimit) {
  // (0,0,0) -> (1,1,1) -> (2,0,2): 2 sqrt3. The octile-shortest path is two (1,0,1) moves
  // (2 sqrt2), pitched 45 degrees: taken at 90, refused at 40 (where only the 35.26-degree
  // triple diagonals may climb).
  VoxelGrid g(4, 4, 4, 1.0);
  const std::vector<Cell> path{{0, 0, 0}, {1, 1, 1}, {2, 0, 2}};
  ShortcutSpec spec;
  EXPECT_NEAR(path_cost_m(shortcut_cell_path(g, path, spec), 1.0), 2 * kSqrt2, 1e-12);
  spec.max_pitch_rad = 40 * M_PI / 180;
  EXPECT_NEAR(path_cost_m(shortcut_cell_path(g, path, spec), 1.0), 2 * kSqrt3, 1e-12);
}

TEST(GridShortcut, GoesAroundAWallNeverThroughIt) {
  // A wall at x = 5 for y <= 7 on a 12 x 12 layer; (0,0) -> (10,0). A path that hugs the wall
  // up to its end and back down (26 m) is pulled taut to the shortest path: (0,0) -> (4,8) ->
  // (6,8) -> (10,0) = 2 (4 sqrt2 + 4) + 2. It cannot be the octile (0,0) -> (5,8) leg: that
  // enters x = 5 on a diagonal, which would cut the wall's corner (5,7).
  VoxelGrid g(12, 12, 1, 1.0);
  for (int y = 0; y <= 7; ++y) g.set_blocked(5, y, 0);
  std::vector<Cell> path{{0, 0, 0}};
  auto step = [&](int dx, int dy) { path.push_back({path.back().x + dx, path.back().y + dy, 0}); };
  for (int k = 0; k < 4; ++k) step(1, 0);   // (4,0)
  for (int k = 0; k < 8; ++k) step(0, 1);   // (4,8)
  step(1, 0);                               // (5,8)
  step(1, 0);                               // (6,8)
  for (int k = 0; k < 8; ++k) step(0, -1);  // (6,0)
  for (int k = 0; k < 4; ++k) step(1, 0);   // (10,0)
  ShortcutSpec flat;
  flat.connectivity = Connectivity::k8;
  ShortcutStats st;
  const auto out = shortcut_cell_path(g, path, flat, &st);
  expect_unit_moves(g, out);
  EXPECT_NEAR(path_cost_m(out, 1.0), 8 * kSqrt2 + 10, 1e-12);
  EXPECT_GT(st.moves_checked, 0u);
  EXPECT_GE(st.passes, 2);  // the last pass confirms nothing is left to shorten
}

TEST(GridShortcut, RandomGridsNeverLongerAlwaysValid) {
  std::mt19937_64 rng(5);
  auto weighted = make_planner("weighted");
  auto astar = make_planner("astar");
  int shortened = 0;
  for (int trial = 0; trial < 80; ++trial) {
    const bool flat = trial % 2 == 1;
    VoxelGrid g(24, 20, flat ? 1 : 12, 1.0);
    for (auto& b : g.blocked) b = rng() % 100 < 22 ? 1 : 0;
    SearchProblem sp;
    sp.grid = &g;
    sp.connectivity = flat ? Connectivity::k8 : Connectivity::k26;
    sp.epsilon = 2.0;
    sp.reopen = false;
    sp.start = {0, 0, 0};
    sp.goal = {23, 19, flat ? 0 : 11};
    g.set_blocked(0, 0, 0, false);
    g.set_blocked(sp.goal.x, sp.goal.y, sp.goal.z, false);
    const auto w = weighted->solve(sp);
    if (w.status != SearchStatus::kFound) continue;
    const double optimal = astar->solve(sp).length_m;
    ShortcutSpec spec;
    spec.connectivity = sp.connectivity;
    const auto out = shortcut_cell_path(g, w.cells, spec);
    EXPECT_EQ(out.front(), sp.start);
    EXPECT_EQ(out.back(), sp.goal);
    expect_unit_moves(g, out);
    if (flat) {
      for (const Cell& c : out) EXPECT_EQ(c.z, 0);
    }
    const double before = path_cost_m(w.cells, 1.0), after = path_cost_m(out, 1.0);
    EXPECT_LE(after, before + 1e-9);
    EXPECT_GE(after, optimal - 1e-9);
    shortened += after < before - 1e-9;
    // An optimal path stays optimal.
    EXPECT_NEAR(path_cost_m(shortcut_cell_path(g, astar->solve(sp).cells, spec), 1.0), optimal,
                1e-9);
  }
  EXPECT_GT(shortened, 10);
}

// Every 40th Complex problem (250): each bounded planner's length is within [optimal,
// (1 + e) optimal] of the published optimum, and the shortcut variants are never longer than
// the planner they wrap.
TEST(GridShortcut, MovingAiComplexBoundHolds) {
  SKYLANE_LOAD_MOVINGAI("Complex", g, s);
  auto xdp = make_planner("xdp");
  auto xdp_sc = make_planner("xdp-shortcut");
  auto weighted = make_planner("weighted");
  auto weighted_sc = make_planner("weighted-shortcut");
  const double e = 0.5;
  double sum_ratio = 0;
  int n = 0;
  for (std::size_t i = 0; i < s->problems.size(); i += 40) {
    const auto& pr = s->problems[i];
    SearchProblem sp = test::movingai_search(*g, pr);
    sp.epsilon = e;
    const double opt = pr.optimal_length;
    const auto a = xdp->solve(sp), b = xdp_sc->solve(sp);
    const auto c = weighted->solve(sp), d = weighted_sc->solve(sp);
    for (const SearchResult* r : {&a, &b, &c, &d}) {
      ASSERT_EQ(r->status, SearchStatus::kFound) << "problem " << i;
      EXPECT_GE(r->length_m, opt - 1e-6) << "problem " << i;
      EXPECT_LE(r->length_m, (1 + e) * opt + 1e-6) << "problem " << i;
    }
    expect_unit_moves(*g, b.cells);
    EXPECT_EQ(a.expansions, b.expansions);
    EXPECT_LE(b.length_m, a.length_m + 1e-9) << "problem " << i;
    EXPECT_LE(d.length_m, c.length_m + 1e-9) << "problem " << i;
    sum_ratio += opt > 0 ? b.length_m / opt : 1.0;
    ++n;
  }
  EXPECT_EQ(n, 250);
  std::printf("[movingai complex 1/40] xdp-shortcut mean ratio %.5f\n", sum_ratio / n);
}

}  // namespace
}  // namespace skylane::planner
