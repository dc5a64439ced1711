// The full oracle set: 200 random zone layouts (1-10 zones, convex and concave, trips 1-5 km,
// 2 m grid, 20 m clearance): the excess length of lining, lining-smoothed and astar over the
// exact shortest path (tests/planner/plane_oracle.hpp), its distribution, and the times.
// Run: ./build/bench/bench_lining_oracle --benchmark_filter='BM_LiningOracle/200/0/1'
// or the two halves in parallel: filters 'BM_LiningOracle/200/0/2' and 'BM_LiningOracle/200/1/2'.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "../tests/planner/plane_oracle.hpp"
#include "skylane/planner/grid_search.hpp"

namespace {

using namespace skylane;

void print_distribution(const char* name, std::vector<double> v, const char* unit) {
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  auto q = [&](double f) {
    return v[static_cast<std::size_t>(f * static_cast<double>(v.size() - 1))];
  };
  std::printf("| %s | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %s\n", name, v.size(), v.front(),
              q(0.5), q(0.95), q(0.99), v.back(), unit);
}

// Args: layouts, shard, shards. Layout i (the i-th feasible one of the seeded sequence) is run
// by shard i % shards, so two shards in two processes split the set; every layout prints one
// CSV row as it completes (layout,zones,trip_m,oracle_m,lining_excess_m,smoothed_excess_m,
// astar_excess_m,clearance_m,lining_ms,astar_ms).
void BM_LiningOracle(benchmark::State& state) {
  const int layouts = static_cast<int>(state.range(0));
  const int shard = static_cast<int>(state.range(1)), shards = static_cast<int>(state.range(2));
  for (auto _ : state) {
    std::mt19937_64 rng(5150);
    auto lining = planner::make_planner("lining");
    auto astar = planner::make_planner("astar");
    std::vector<double> ex_lin, ex_sm, ex_a, t_lin, t_a, clear;
    int done = 0, over = 0, index = -1;
    while (done < layouts) {
      test::oracle::Layout l = test::oracle::random_layout(rng, 1000, 5000, 20.0);
      const test::oracle::Raster ras = test::oracle::rasterise(l, 20.0, 2.0);
      l.goal = ras.goal;
      const double truth = test::oracle::shortest_path(l, 20.0);
      if (!std::isfinite(truth)) continue;
      if (++index % shards != shard) {
        ++done;
        continue;
      }
      planner::SearchProblem sp;
      sp.grid = &ras.grid;
      sp.connectivity = planner::Connectivity::k8;
      sp.start = {ras.sx, ras.sy, 0};
      sp.goal = {ras.gx, ras.gy, 0};
      sp.coarse_lining = true;  // the planner CLI's setting (docs/planners.md)
      const auto r = lining->solve(sp);
      const auto ra = astar->solve(sp);
      if (r.status != planner::SearchStatus::kFound) continue;
      planner::SmoothingSpec spec;
      spec.turn_radius_m = planner::turn_radius_m(15, 25 * M_PI / 180);
      spec.max_detour_m = planner::kRoundedDetour_m;
      const auto sm = planner::round_corners(ras.grid, r.waypoints_m, spec, M_PI / 2);
      ex_lin.push_back(r.length_m - truth);
      ex_sm.push_back(planner::polyline_length_m(sm) - truth);
      ex_a.push_back(ra.length_m - truth);
      t_lin.push_back(r.time_s * 1e3);
      t_a.push_back(ra.time_s * 1e3);
      double d = 1e300;
      for (const auto& z : l.zones)
        for (std::size_t i = 1; i < sm.size(); ++i)
          d = std::min(
              d, test::oracle::segment_polygon_distance(sm[i - 1].head<2>(), sm[i].head<2>(), z));
      clear.push_back(d);
      over += ex_lin.back() > 15 || ex_sm.back() > 15;
      std::printf("%d,%zu,%.1f,%.3f,%.3f,%.3f,%.3f,%.3f,%.1f,%.1f\n", index, l.zones.size(),
                  l.goal.norm(), truth, ex_lin.back(), ex_sm.back(), ex_a.back(), d, t_lin.back(),
                  t_a.back());
      std::fflush(stdout);
      ++done;
    }
    std::printf(
        "| planner | layouts | min | median | p95 | p99 | max | "
        "unit\n|---|---|---|---|---|---|---|---|\n");
    print_distribution("lining excess", ex_lin, "m");
    print_distribution("lining-smoothed excess", ex_sm, "m");
    print_distribution("astar excess", ex_a, "m");
    print_distribution("lining time", t_lin, "ms");
    print_distribution("astar time", t_a, "ms");
    print_distribution("lining-smoothed clearance", clear, "m");
    std::printf("layouts over 15 m: %d\n", over);
    std::fflush(stdout);
    state.counters["over_15m"] = over;
  }
}
BENCHMARK(BM_LiningOracle)
    ->Args({200, 0, 1})
    ->Args({200, 0, 2})
    ->Args({200, 1, 2})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
