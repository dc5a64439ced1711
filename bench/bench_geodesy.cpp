// ns per call of the geodesy functions, on two fixed, seeded sets of 4096 point pairs:
//   local  - pairs within ~5 km of each other (a city: what the planner and simulator ask),
//   global - uniform on the sphere (Vincenty needs more iterations; a few fall back to Karney).
// Each call's result feeds benchmark::DoNotOptimize so nothing is elided.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "skylane/planner/geodesy.hpp"

namespace geo = skylane::planner::geo;

namespace {

struct Pair {
  double lat1, lon1, lat2, lon2, azi1, s12;
};

// Uniform in [lo, hi) from raw bits (deterministic across standard libraries).
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

std::vector<Pair> make_pairs(bool local) {
  std::mt19937_64 rng(local ? 0x5eedc17eULL : 0x5eed610bULL);
  std::vector<Pair> v(4096);
  for (auto& p : v) {
    // Uniform on the sphere: lat from asin of a uniform sine.
    p.lat1 = std::asin(uniform(rng, -1, 1)) * 180 / M_PI;
    p.lon1 = uniform(rng, -180, 180);
    if (local) {
      p.lat1 = std::clamp(p.lat1, -80.0, 80.0);
      p.lat2 = p.lat1 + uniform(rng, -0.03, 0.03);
      p.lon2 = p.lon1 + uniform(rng, -0.03, 0.03);
    } else {
      p.lat2 = std::asin(uniform(rng, -1, 1)) * 180 / M_PI;
      p.lon2 = uniform(rng, -180, 180);
    }
    auto k = geo::karney_inverse(p.lat1, p.lon1, p.lat2, p.lon2);
    p.azi1 = k.azi1_deg;
    p.s12 = k.s12_m;
  }
  return v;
}

const std::vector<Pair>& pairs(const benchmark::State& state) {
  static const std::vector<Pair> local = make_pairs(true), global = make_pairs(false);
  return state.range(0) == 0 ? local : global;
}

template <class Fn>
void run(benchmark::State& state, Fn&& fn) {
  const auto& v = pairs(state);
  size_t i = 0;
  for (auto _ : state) {
    const Pair& p = v[i++ & (v.size() - 1)];
    benchmark::DoNotOptimize(fn(p));
  }
  state.SetLabel(state.range(0) == 0 ? "local" : "global");
}

void BM_Haversine(benchmark::State& s) {
  run(s, [](const Pair& p) { return geo::haversine_m(p.lat1, p.lon1, p.lat2, p.lon2); });
}
void BM_LowerBound(benchmark::State& s) {
  run(s, [](const Pair& p) { return geo::geodesic_lower_bound_m(p.lat1, p.lon1, p.lat2, p.lon2); });
}
void BM_VincentyInverse(benchmark::State& s) {
  run(s, [](const Pair& p) { return geo::vincenty_inverse(p.lat1, p.lon1, p.lat2, p.lon2).s12_m; });
}
void BM_GeodesicInverse(benchmark::State& s) {  // Vincenty + Karney fallback
  run(s, [](const Pair& p) { return geo::geodesic_inverse(p.lat1, p.lon1, p.lat2, p.lon2).s12_m; });
}
void BM_KarneyInverse(benchmark::State& s) {
  run(s, [](const Pair& p) { return geo::karney_inverse(p.lat1, p.lon1, p.lat2, p.lon2).s12_m; });
}
void BM_VincentyDirect(benchmark::State& s) {
  run(s,
      [](const Pair& p) { return geo::vincenty_direct(p.lat1, p.lon1, p.azi1, p.s12).lat2_deg; });
}
void BM_KarneyDirect(benchmark::State& s) {
  run(s, [](const Pair& p) { return geo::karney_direct(p.lat1, p.lon1, p.azi1, p.s12).lat2_deg; });
}

}  // namespace

BENCHMARK(BM_Haversine)->Arg(0)->Arg(1);
BENCHMARK(BM_LowerBound)->Arg(0)->Arg(1);
BENCHMARK(BM_VincentyInverse)->Arg(0)->Arg(1);
BENCHMARK(BM_GeodesicInverse)->Arg(0)->Arg(1);
BENCHMARK(BM_KarneyInverse)->Arg(0)->Arg(1);
BENCHMARK(BM_VincentyDirect)->Arg(0)->Arg(1);
BENCHMARK(BM_KarneyDirect)->Arg(0)->Arg(1);

BENCHMARK_MAIN();
