// The event tracker alone (EventTracker::update), fed by the grid detector on synthetic traffic:
//   BM_TrackerUpdate/N/T  N UAVs flying straight at 10 m/s in random headings over a square sized
//                         for about 15 conflict pairs per UAV (the density of BM_FleetStep/10000,
//                         ~150k pairs per tick at 10,000), wrapping round its edges, dt 0.1 s;
//                         each tick 6 UAVs leave (swap-remove, the last slot moves into theirs)
//                         and 6 new ones arrive at the end, as landings and departures do in the
//                         simulation. Only update() is timed (detection and motion are paused),
//                         after 5 warm-up ticks (the first detection opens every pair).
// Counters: pairs_per_tick, open (events in progress at the end), cpu_ms per update (process CPU
// time, all threads).
//   ./build/bench/bench_events --benchmark_filter='BM_TrackerUpdate/10000/2'
#include <benchmark/benchmark.h>

#include <cmath>
#include <ctime>
#include <memory>
#include <vector>

#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/event_tracker.hpp"
#include "skylane/traffic/random_stream.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace {

using namespace skylane::traffic;

constexpr double kDt = 0.1;
constexpr int kTurnover = 6;  // UAVs leaving and arriving per tick
constexpr int kWarmup = 5;

struct Traffic {
  std::vector<Eigen::Vector3d> pos, vel;
  std::vector<std::uint32_t> ids;
  std::uint32_t next_id = 0;
  double side_m = 0;
  RandomStream rng{7};

  void spawn() {
    const double hdg = rng.uniform(0, 2 * M_PI);
    pos.emplace_back(rng.uniform(0, side_m), rng.uniform(0, side_m),
                     60.0 + 1.2 * static_cast<double>(rng.below(9)));
    vel.emplace_back(10 * std::cos(hdg), 10 * std::sin(hdg), 0);
    ids.push_back(next_id++);
  }
  void tick() {
    for (std::size_t i = 0; i < pos.size(); ++i) {
      pos[i] += vel[i] * kDt;
      for (int a = 0; a < 2; ++a) pos[i][a] = std::fmod(pos[i][a] + side_m, side_m);
    }
    for (int k = 0; k < kTurnover; ++k) {
      const std::size_t s = rng.below(pos.size());
      pos[s] = pos.back();
      vel[s] = vel.back();
      ids[s] = ids.back();
      pos.pop_back();
      vel.pop_back();
      ids.pop_back();
    }
    for (int k = 0; k < kTurnover; ++k) spawn();
  }
};

void BM_TrackerUpdate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  Traffic tr;
  // One layer of 9 levels 1.2 m apart (all within hpz): ~15 pairs per UAV at 8.3e-4 UAVs/m^2.
  tr.side_m = std::sqrt(static_cast<double>(n) / 8.3e-4);
  for (std::size_t i = 0; i < n; ++i) tr.spawn();
  SeparationSpec sep;
  std::unique_ptr<WorkerPool> pool = threads > 1 ? std::make_unique<WorkerPool>(threads) : nullptr;
  GridOptions opt;
  opt.pool = pool.get();
  GridConflictDetector det(sep, opt);
  EventTracker events(sep);
  std::vector<std::uint8_t> phase;
  double t = 0;
  std::size_t pairs = 0;
  const auto step = [&] {
    tr.tick();
    t += kDt;
    phase.assign(tr.ids.size(), 3);
    return det.detect({tr.pos, tr.vel, tr.ids, {}});
  };
  for (int k = 0; k < kWarmup; ++k) events.update(t, step(), phase, pool.get());
  double cpu_s = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const auto conflicts = step();
    pairs += conflicts.size();
    const std::clock_t c0 = std::clock();
    state.ResumeTiming();
    events.update(t, conflicts, phase, pool.get());
    state.PauseTiming();
    cpu_s += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    state.ResumeTiming();
  }
  const auto iters = static_cast<double>(state.iterations());
  state.counters["pairs_per_tick"] = static_cast<double>(pairs) / iters;
  state.counters["open"] = static_cast<double>(events.open_count());
  state.counters["cpu_ms"] = 1e3 * cpu_s / iters;
}
BENCHMARK(BM_TrackerUpdate)
    ->Args({1000, 1})
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Args({100000, 2})
    ->Iterations(60)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
