// Conflict detection on a dense city: 16,000 UAVs over a 2 km x 2 km area in 5 echelons (30, 45,
// 60, 75, 90 m, +-2 m of altitude noise), 90 % cruising at 8-15 m/s on random headings, 10 %
// climbing or descending between layers. SeparationSpec defaults (32 m, 7.62 m, 20 s).
// BM_Grid/N/K/cell_h/cell_v: GridConflictDetector (0 = default cell); BM_GridThreads/N/T/H:
// default options on T threads over a square of half-extent H m (wall time);
// BM_GridFixedDensity/N: the area grows with N; BM_DetectAndTrack/N/T/H: detection plus the
// EventTracker per tick; BM_BruteForce/N: the all-pairs oracle. Counters:
// conflicts and LoS pairs found, unique candidate pairs, (UAV, cell) entries, cell meetings
// (visits).
//   ./build/bench/bench_conflicts
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/event_tracker.hpp"
#include "skylane/traffic/random_stream.hpp"

using namespace skylane::traffic;

namespace {

struct City {
  std::vector<Eigen::Vector3d> pos, vel;
  std::vector<std::uint32_t> ids;
  std::vector<std::uint8_t> active;
  TrafficView view() const { return {pos, vel, ids, active}; }
};

City make_city(int n, std::uint64_t seed, double half_extent_m = 1000) {
  RandomStream rng(seed);
  City c;
  for (int i = 0; i < n; ++i) {
    const double layer = 30 + 15 * static_cast<double>(rng.below(5));
    const bool vertical = rng.uniform() < 0.1;
    const double hdg = rng.uniform(0, 2 * M_PI);
    const double spd = vertical ? rng.uniform(0, 3) : rng.uniform(8, 15);
    c.pos.emplace_back(rng.uniform(-half_extent_m, half_extent_m),
                       rng.uniform(-half_extent_m, half_extent_m),
                       vertical ? rng.uniform(0, 100) : layer + rng.uniform(-2, 2));
    c.vel.emplace_back(spd * std::cos(hdg), spd * std::sin(hdg),
                       vertical ? (rng.uniform() < 0.5 ? 5.0 : -3.0) : 0.0);
    c.ids.push_back(static_cast<std::uint32_t>(i));
    c.active.push_back(1);
  }
  return c;
}

// The timed loop, after one untimed warm-up call (the simulator keeps one detector, so its
// buffers are warm on every tick; a cold first call also pays page faults on the output, which
// dominate at 100,000 UAVs where a repetition is a single iteration). Returns the number of
// conflicts of the last call.
template <class Detector>
std::size_t time_detect(benchmark::State& st, Detector& det, const City& c) {
  std::size_t pairs = det.detect(c.view()).size();
  for (auto _ : st) {
    auto out = det.detect(c.view());
    pairs = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  return pairs;
}

void BM_Grid(benchmark::State& st) {
  const City c = make_city(static_cast<int>(st.range(0)), 42);
  GridOptions opt;
  opt.time_slices = static_cast<int>(st.range(1));
  opt.cell_h_m = static_cast<double>(st.range(2));
  opt.cell_v_m = static_cast<double>(st.range(3));
  GridConflictDetector det(SeparationSpec{}, opt);
  const std::size_t pairs = time_detect(st, det, c);
  std::size_t los = 0;
  for (const auto& k : det.detect(c.view())) los += k.geo.los;
  st.counters["conflicts"] = static_cast<double>(pairs);
  st.counters["los"] = static_cast<double>(los);
  st.counters["candidates"] = static_cast<double>(det.stats().candidates);
  st.counters["visits"] = static_cast<double>(det.stats().visits);
  st.counters["cells"] = static_cast<double>(det.stats().cells);
  st.counters["entries"] = static_cast<double>(det.stats().entries);
}
BENCHMARK(BM_Grid)
    ->ArgsProduct({{1000, 4000, 16000, 64000}, {2, 4}, {0}, {0}})
    ->ArgsProduct({{16000}, {2, 8}, {0, 96}, {0, 16}})
    ->ArgsProduct({{16000}, {1, 3}, {64, 128}, {0}})
    ->Unit(benchmark::kMillisecond);

// The default options on T worker threads (the output does not depend on T), N UAVs over a
// square of half-extent H m (1000 = the 2 km city; 100,000 UAVs over H = 2200 m give about 1 M
// conflict pairs, as many as bench_fleet's 100k tick).
void BM_GridThreads(benchmark::State& st) {
  const City c = make_city(static_cast<int>(st.range(0)), 42, static_cast<double>(st.range(2)));
  GridOptions opt;
  opt.threads = static_cast<int>(st.range(1));
  GridConflictDetector det(SeparationSpec{}, opt);
  st.counters["conflicts"] = static_cast<double>(time_detect(st, det, c));
}
BENCHMARK(BM_GridThreads)
    ->ArgsProduct({{1000, 16000, 100000}, {1, 2}, {1000}})
    ->ArgsProduct({{100000}, {1, 2}, {2200}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The same traffic density as 1,000 UAVs in the 2 km city (250 per km^2): the area grows with N.
void BM_GridFixedDensity(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const City c = make_city(n, 42, 1000 * std::sqrt(n / 1000.0));
  GridConflictDetector det(SeparationSpec{});
  const std::size_t pairs = time_detect(st, det, c);
  st.counters["conflicts"] = static_cast<double>(pairs);
  st.counters["candidates"] = static_cast<double>(det.stats().candidates);
}
BENCHMARK(BM_GridFixedDensity)
    ->Arg(1000)
    ->Arg(4000)
    ->Arg(16000)
    ->Arg(64000)
    ->Unit(benchmark::kMillisecond);

// Detection plus the event tracker, as the traffic hook runs them every tick: N UAVs in the 2 km
// city, T threads (the tracker's merge runs on the detector's pool), one detection per
// iteration at t += 0.1 s on the same traffic (so every pair stays live: the tracker's steady
// state, every pair observed each tick). Counters: conflict pairs per tick, live events.
void BM_DetectAndTrack(benchmark::State& st) {
  const City c = make_city(static_cast<int>(st.range(0)), 42, static_cast<double>(st.range(2)));
  GridOptions opt;
  opt.threads = static_cast<int>(st.range(1));
  GridConflictDetector det(SeparationSpec{}, opt);
  EventTracker events(SeparationSpec{});
  std::vector<std::uint8_t> phase(c.pos.size());
  for (std::size_t s = 0; s < phase.size(); ++s) phase[s] = static_cast<std::uint8_t>(s % 8);
  double t_s = 0;
  std::size_t pairs = 0;
  for (int k = 0; k < 2; ++k, t_s += 0.1)
    events.update(t_s, det.detect(c.view()), phase, det.pool());
  for (auto _ : st) {
    const auto out = det.detect(c.view());
    events.update(t_s, out, phase, det.pool());
    pairs = out.size();
    t_s += 0.1;
  }
  st.counters["conflicts"] = static_cast<double>(pairs);
  st.counters["live"] = static_cast<double>(events.open_count());
}
BENCHMARK(BM_DetectAndTrack)
    ->ArgsProduct({{16000}, {1, 2}, {1000}})
    ->ArgsProduct({{100000}, {1, 2}, {2200}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_BruteForce(benchmark::State& st) {
  const City c = make_city(static_cast<int>(st.range(0)), 42);
  BruteForceConflictDetector det(SeparationSpec{});
  const std::size_t pairs = time_detect(st, det, c);
  st.counters["conflicts"] = static_cast<double>(pairs);
}
BENCHMARK(BM_BruteForce)
    ->Arg(1000)
    ->Arg(4000)
    ->Arg(16000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
