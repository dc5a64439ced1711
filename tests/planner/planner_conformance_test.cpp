// The conformance suite every registered planner passes: it reaches the goal, every segment of
// its route is line-of-sight free on the inflated grid (clearance kept), the pitch limit holds,
// unreachable / blocked / outside are reported as statuses, and the expansion limit stops it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "skylane/planner/grid_search.hpp"
#include "skylane/planner/line_of_sight.hpp"

namespace skylane::planner {
namespace {

class Conformance : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    planner_ = make_planner(GetParam());
    ASSERT_NE(planner_, nullptr);
  }

  SearchResult solve(SearchProblem sp) {
    sp.smoothing.turn_radius_m = 12;  // only lining-smoothed reads it
    sp.smoothing.sample_step_m = 1;
    return planner_->solve(sp);
  }

  // A route that keeps clearance: starts and ends at the cell centres, every segment free and
  // within the pitch limit; a grid planner's cells are allowed unit moves.
  void expect_route(const VoxelGrid& g, const SearchProblem& sp, const SearchResult& r) {
    ASSERT_EQ(r.status, SearchStatus::kFound);
    ASSERT_GE(r.waypoints_m.size(), 2u);
    EXPECT_TRUE(r.waypoints_m.front().isApprox(g.center(sp.start.x, sp.start.y, sp.start.z)));
    EXPECT_TRUE(r.waypoints_m.back().isApprox(g.center(sp.goal.x, sp.goal.y, sp.goal.z)));
    double len = 0;
    for (std::size_t i = 1; i < r.waypoints_m.size(); ++i) {
      const auto& a = r.waypoints_m[i - 1];
      const auto& b = r.waypoints_m[i];
      EXPECT_TRUE(segment_free(g, a, b)) << GetParam() << " segment " << i;
      EXPECT_LE(segment_pitch_rad(a, b), sp.max_pitch_rad + 1e-9) << GetParam() << " segment " << i;
      if (sp.connectivity == Connectivity::k8) {
        EXPECT_EQ(a.z(), b.z());
      }
      len += (b - a).norm();
    }
    EXPECT_NEAR(len, r.length_m, 1e-6);
    if (GetParam() != "lining-smoothed") {
      EXPECT_TRUE(std::isinf(r.min_arc_radius_m));
    }
    EXPECT_GT(r.expansions, 0u);
    EXPECT_GE(r.time_s, 0);
  }

  std::unique_ptr<GridPlanner> planner_;
};

// A 3D block with a wall across x = 20 pierced by one window, plus scattered voxels.
VoxelGrid walled_grid() {
  VoxelGrid g(40, 30, 10, 2.0, Eigen::Vector3d(100, -50, 30));
  for (int z = 0; z < 10; ++z)
    for (int y = 0; y < 30; ++y)
      if (!(y >= 10 && y <= 12 && z >= 3 && z <= 5)) g.set_blocked(20, y, z);
  std::mt19937_64 rng(42);
  for (int i = 0; i < 300; ++i)
    g.set_blocked(static_cast<int>(rng() % 40), static_cast<int>(rng() % 30),
                  static_cast<int>(rng() % 10));
  for (const Cell c : {Cell{3, 5, 2}, Cell{35, 25, 6}}) g.set_blocked(c.x, c.y, c.z, false);
  return g;
}

// Through the window, without and with a 45-degree pitch limit (on cubic voxels (1, 0, 1) is
// then the steepest move left).
TEST_P(Conformance, ReachesTheGoalKeepingClearanceAndPitch) {
  const VoxelGrid g = walled_grid();
  for (double pitch_deg : {90.0, 45.0}) {
    SearchProblem sp;
    sp.grid = &g;
    sp.start = {3, 5, 2};
    sp.goal = {35, 25, 6};
    sp.max_pitch_rad = pitch_deg * M_PI / 180;
    expect_route(g, sp, solve(sp));
  }
}

TEST_P(Conformance, FlatBandEightConnected) {
  VoxelGrid g(60, 50, 1, 2.0);
  std::mt19937_64 rng(9);
  for (int i = 0; i < 600; ++i)
    g.set_blocked(static_cast<int>(rng() % 60), static_cast<int>(rng() % 50), 0);
  g.set_blocked(1, 1, 0, false);
  g.set_blocked(57, 46, 0, false);
  SearchProblem sp;
  sp.grid = &g;
  sp.connectivity = Connectivity::k8;
  sp.start = {1, 1, 0};
  sp.goal = {57, 46, 0};
  expect_route(g, sp, solve(sp));
}

TEST_P(Conformance, ReportsUnreachableBlockedAndOutside) {
  VoxelGrid g(20, 20, 8, 1.0);
  // A closed shell around the goal (faces, edges and corners).
  for (int z = 2; z <= 6; ++z)
    for (int y = 10; y <= 14; ++y)
      for (int x = 10; x <= 14; ++x)
        if (x == 10 || x == 14 || y == 10 || y == 14 || z == 2 || z == 6) g.set_blocked(x, y, z);
  SearchProblem sp;
  sp.grid = &g;
  sp.start = {1, 1, 1};
  sp.goal = {12, 12, 4};
  EXPECT_EQ(solve(sp).status, SearchStatus::kUnreachable);
  sp.goal = {10, 10, 2};
  EXPECT_EQ(solve(sp).status, SearchStatus::kGoalBlocked);
  sp.goal = {1, 1, 8};  // outside (nz = 8)
  EXPECT_EQ(solve(sp).status, SearchStatus::kGoalBlocked);
  sp.goal = {3, 3, 3};
  sp.start = {14, 14, 6};
  EXPECT_EQ(solve(sp).status, SearchStatus::kStartBlocked);
  sp.start = {0, -1, 0};
  EXPECT_EQ(solve(sp).status, SearchStatus::kStartBlocked);
  SearchProblem none;  // no grid at all: an empty grid, everything outside
  EXPECT_EQ(solve(none).status, SearchStatus::kStartBlocked);
}

TEST_P(Conformance, ExpansionLimitStopsTheSearch) {
  VoxelGrid g(200, 200, 20, 1.0);
  for (int z = 0; z < 20; ++z)
    for (int y = 0; y < 199; ++y) g.set_blocked(100, y, z);
  SearchProblem sp;
  sp.grid = &g;
  sp.start = {1, 1, 1};
  sp.goal = {198, 1, 1};
  sp.max_expansions = 200;
  const auto r = solve(sp);
  EXPECT_EQ(r.status, SearchStatus::kLimit);
  EXPECT_LE(r.expansions, 200u);
  EXPECT_TRUE(r.waypoints_m.empty());
}

INSTANTIATE_TEST_SUITE_P(AllPlanners, Conformance, ::testing::ValuesIn(planner_names()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

}  // namespace
}  // namespace skylane::planner
