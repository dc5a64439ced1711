// Steps per second of the simulation engine alone (controller + Bullet step + contact tests +
// checksum; no conflict detection) for N UAVs cruising on straight parallel routes 20 m apart,
// reported as the real-time factor at dt = 0.1 s.
//   ./build/bench/bench_sim --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include <cmath>

#include "skylane/sim/simulation.hpp"

namespace {

using skylane::sim::FlightSpec;
using skylane::sim::SimConfig;
using skylane::sim::Simulation;

void BM_SimStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  SimConfig cfg;
  cfg.dt_s = 0.1;
  Simulation sim(cfg, {});
  const int side = static_cast<int>(std::ceil(std::sqrt(n)));
  for (int i = 0; i < n; ++i) {
    const double x = 20.0 * (i % side), y = 20.0 * (i / side);
    FlightSpec f;
    f.waypoints_m = {{x, y, 0}, {x, y, 60}, {x + 50000, y, 60}, {x + 50000, y, 0}};
    f.cruise_speed_mps = 12;
    sim.add_flight(f);
  }
  // Climb out and accelerate outside the timing: every UAV cruising.
  for (int k = 0; k < 200; ++k) sim.step();
  for (auto _ : state) sim.step();
  if (sim.airborne() != static_cast<std::size_t>(n)) state.SkipWithError("a UAV left the air");
  const double steps = static_cast<double>(state.iterations());
  state.counters["steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["rtf"] = benchmark::Counter(steps * cfg.dt_s, benchmark::Counter::kIsRate);
  state.counters["uavs"] = n;
}
BENCHMARK(BM_SimStep)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(100000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
