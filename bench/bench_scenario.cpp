// Scenario loading: the default scenario (procedural 2 km city), a 5 km procedural city alone,
// and the Lower Manhattan OSM import (1,520 buildings) when the shared data is present.
// The loader logs its import notes at info level on stderr: run with 2>/dev/null.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "skylane/sim/procedural_city.hpp"
#include "skylane/sim/scenario.hpp"

namespace {

void BM_LoadDefaultScenario(benchmark::State& state) {
  const auto file = std::filesystem::path(SKYLANE_SOURCE_DIR) / "scenarios/default.yaml";
  for (auto _ : state) {
    auto s = skylane::sim::load_scenario(file);
    if (!s) state.SkipWithError(s.error().c_str());
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_LoadDefaultScenario)->Unit(benchmark::kMillisecond);

void BM_GenerateCity5km(benchmark::State& state) {
  const skylane::sim::ProceduralCity city;
  const skylane::planner::Area area{-2500, -2500, 2500, 2500, 150};
  std::size_t n = 0;
  for (auto _ : state) {
    auto b = skylane::sim::generate_city(city, area);
    n = b.size();
    benchmark::DoNotOptimize(b);
  }
  state.counters["buildings"] = static_cast<double>(n);
}
BENCHMARK(BM_GenerateCity5km)->Unit(benchmark::kMillisecond);

void BM_LoadLowerManhattanOsm(benchmark::State& state) {
  const auto osm =
      std::filesystem::path(SKYLANE_SHARED_DATA) / "osm/nyc_lower_manhattan_valhalla.osm";
  if (!std::filesystem::exists(osm)) {
    state.SkipWithError("shared data absent");
    return;
  }
  const std::string yaml =
      "origin: {lat_deg: 40.7364, lon_deg: -74.0066}\n"
      "area: {size_m: [1400, 900]}\n"
      "city: {osm: " +
      osm.string() + "}\n";
  for (auto _ : state) {
    auto s = skylane::sim::load_scenario_text(yaml, "nyc.yaml");
    if (!s) state.SkipWithError(s.error().c_str());
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_LoadLowerManhattanOsm)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
