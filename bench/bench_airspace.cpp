// Airspace build time and memory for the default scenario's procedural city (2 km x 2 km) and the
// same city at 5 km x 5 km, at 2 m, the planning grids, and the per-call costs of the queries
// planners and the validator make. Run: build/bench/bench_airspace [--benchmark_filter=Build]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/line_of_sight.hpp"
#include "skylane/planner/route_validator.hpp"
#include "skylane/sim/scenario.hpp"

namespace {
using namespace skylane::planner;
using skylane::Result;

double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Resident set (bytes) of this process, now (VmRSS) or at its peak (VmHWM), from /proc.
double rss_bytes(const std::string& which = "VmHWM:") {
  std::ifstream f("/proc/self/status");
  std::string key;
  while (f >> key) {
    if (key == which) {
      double kb = 0;
      f >> kb;
      return kb * 1024;
    }
    f.ignore(1 << 12, '\n');
  }
  return 0;
}

// The shipped default scenario (procedural 2 km x 2 km city, 3 zones, 2 m), or the same city
// grown to size_m x size_m.
AirspaceSpec city(double size_m) {
  skylane::sim::Overrides o;
  if (size_m != 2000) o.emplace_back("area.size_m", std::to_string(static_cast<int>(size_m)));
  auto sc =
      skylane::sim::load_scenario(std::string(SKYLANE_SOURCE_DIR) + "/scenarios/default.yaml", o);
  if (!sc) throw std::runtime_error(sc.error());
  return sc->airspace;
}

void BM_BuildCity(benchmark::State& state) {
  const double size_m = static_cast<double>(state.range(0));
  const AirspaceSpec spec = city(size_m);
  std::optional<Result<Airspace>> air;
  for (auto _ : state) {
    state.PauseTiming();
    air.reset();  // freeing the previous tree is not part of a build
    state.ResumeTiming();
    air.emplace(Airspace::build(spec));
    benchmark::DoNotOptimize(air->ok());
  }
  state.counters["rss_after_build_MiB"] = rss_bytes("VmRSS:") / (1 << 20);
  const AirspaceStats st = (*air)->stats();
  state.counters["buildings"] = static_cast<double>(spec.buildings.size());
  state.counters["occupied_leaves"] = static_cast<double>(st.occupied_leaves);
  state.counters["tree_MiB"] = static_cast<double>(st.memory_bytes) / (1 << 20);
  state.counters["build_s"] = st.build_time_s;
  state.counters["tree_nodes"] = static_cast<double>(st.tree_nodes);
  state.counters["peak_rss_MiB"] = rss_bytes() / (1 << 20);
}
BENCHMARK(BM_BuildCity)->Arg(2000)->Arg(5000)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_EchelonGrid(benchmark::State& state) {
  const auto air = Airspace::build(city(static_cast<double>(state.range(0))));
  double t = 0;
  for (auto _ : state) {
    // A new time key each round would hit the cache; rasterise directly.
    const auto g = air->grid_for_cells({-500, -500, 30}, {500, 500, 36}, t);
    benchmark::DoNotOptimize(g.blocked.data());
    t += 1;
  }
  state.counters["cells"] = 1000.0 * 1000 * 6;
}
BENCHMARK(BM_EchelonGrid)->Arg(2000)->Unit(benchmark::kMillisecond);

struct Fixture {
  Airspace air = std::move(*Airspace::build(city(2000)));
};
Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_IsFree(benchmark::State& state) {
  const Airspace& air = fixture().air;
  std::mt19937_64 rng(3);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 4096; ++i)
    pts.emplace_back(2000 * uniform01(rng) - 1000, 2000 * uniform01(rng) - 1000,
                     150 * uniform01(rng));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(air.is_free(pts[i++ & 4095], 0));
}
BENCHMARK(BM_IsFree);

void BM_SegmentFree(benchmark::State& state) {
  const auto g = fixture().air.grid_for_echelon(0, 0);
  std::mt19937_64 rng(5);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segs;
  for (int i = 0; i < 1024; ++i) {
    const Eigen::Vector3d a(1800 * uniform01(rng) - 900, 1800 * uniform01(rng) - 900, 65);
    const Eigen::Vector3d d(200 * uniform01(rng) - 100, 200 * uniform01(rng) - 100, 0);
    segs.emplace_back(a, a + d);
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& s = segs[i++ & 1023];
    benchmark::DoNotOptimize(segment_free(*g, s.first, s.second));
  }
}
BENCHMARK(BM_SegmentFree);

// A 2 km route (climb in a street, cruise at 130 m, descend in a street) through the checks;
// the first street whose route is clear, so that every leg is checked.
void BM_ValidateRoute(benchmark::State& state) {
  const Airspace& air = fixture().air;
  RouteCheckOptions opt;
  opt.exact = state.range(0) & 1;
  opt.fcl = state.range(0) & 2;
  const RouteValidator v(air, opt);
  std::vector<Eigen::Vector3d> route;
  for (double y = -900; y <= 900; y += 100) {  // street centre lines
    route = {{-900, y, 0}, {-900, y, 130}, {100, y, 130}, {900, y, 130}, {900, y, 0}};
    if (!RouteValidator(air).check(route, 0)) break;
  }
  for (auto _ : state) benchmark::DoNotOptimize(v.check(route, 0));
  state.counters["clear"] = v.check(route, 0).has_value() ? 0 : 1;  // 1: every leg was checked
  double len = 0;
  for (std::size_t i = 0; i + 1 < route.size(); ++i) len += (route[i + 1] - route[i]).norm();
  state.counters["route_m"] = len;
}
BENCHMARK(BM_ValidateRoute)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
