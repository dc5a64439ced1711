// Fleet figures on the default city (scenarios/default.yaml):
//   BM_PlanRoutes/T     fleet planning throughput (routes/s) with T threads, one RoutePlanner
//                       each, the scenario's planner, echelon grids warmed up first;
//   BM_FleetStep/N/T    steps/s and real-time factor of the simulation with N UAVs airborne and
//                       conflict detection (GridConflictDetector + EventTracker) every tick,
//                       dt 0.1 s, T threads (controller, Bullet's per-body passes, pair scan, event
//                       merge; results do not depend on T); detection and the merge share the
//                       simulation's worker pool (Simulation::pool()), as in `skylane run`;
//   BM_FleetPhysics/N/T the same fleet and window without detection: controller, Bullet and the
//                       contact tests only (the rest of the step);
//   BM_FleetTiledPhysics/N/T  BM_FleetTiled without detection (controller, Bullet, contacts);
//   BM_FleetTiled/N/T   BM_FleetStep's 10,000-UAV fleet repeated on N / 10,000 copies ("tiles") of
//                       the city side by side (4 x 3 tiles of 2 km x 2 km for 100,000, 10 used),
//                       each tile with the city's buildings, routes and UAV spacing moved with it.
// What the variants mean (traffic density). BM_FleetStep puts all N UAVs on the same 600 routes
// in the one 2 km x 2 km city, so its density grows with N: at 10,000, 500 UAVs per km^2 per
// echelon (5 echelons) and ~15 conflict pairs per UAV per tick (150k pairs); at 100,000, 5,000
// per km^2 per echelon, UAVs ~9 m apart along each route and ~115 pairs per UAV (11.5 M pairs per
// tick: a stress case no detector fits in 100 ms). BM_FleetTiled keeps the 10,000 fleet's
// density at any N (500 per km^2 per echelon in every tile, ~14.6 pairs per UAV at 100,000, 1.46 M
// pairs per tick): the honest 100,000-UAV figure for issue 4's target. BM_FleetTiled/10000 is
// BM_FleetStep/10000 (one tile) except that it runs kDetectWarmupSteps detection ticks before
// the timing (the first detection time opens every pair as a new event; the 2 s window at
// 100,000 would otherwise be dominated by it).
// The fleet step is honest: every UAV is airborne for the whole measured window. Routes are
// precomputed outside the timing (kRoutes planned routes of the scenario's random fleet, in
// their conflict-aware echelons); UAV i starts already in cruise on one of them, part-way along
// its cruise legs and far enough from the descent that it cannot land within the window (see
// place_fleet), with the route's cruise speed. UAVs sharing a route are spaced evenly along it;
// routes cross each other in the echelons as the planned traffic does, each lifted to one of 9
// levels inside its echelon (route_lifts) so that the crossings are not certain crashes. Counters:
// airborne at the start and at the end of the window (crashes in the window show as the
// difference), conflicts (events since detection started), pairs_per_step (conflict pairs per
// detection), and the step's breakdown (see fleet_step).
//   ./build/bench/bench_fleet --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <thread>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/conflict_stage.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/simulation.hpp"
#include "skylane/traffic/echelon_policy.hpp"
#include "skylane/traffic/fleet_generator.hpp"

namespace {

using namespace skylane;

constexpr std::size_t kIntents = 600;     // random flights drawn (the planning pool)
constexpr std::size_t kRoutes = 600;      // routes planned for the fleet step
constexpr int kWarmupSteps = 40;          // accelerate to cruise speed outside the timing (4 s)
constexpr std::size_t kTileUavs = 10000;  // UAVs per city tile in BM_FleetTiled
constexpr int kDetectWarmupSteps = 3;     // BM_FleetTiled: detection ticks before the timing

struct City {
  sim::Scenario scenario;
  std::unique_ptr<planner::Airspace> air;
  std::vector<traffic::FlightIntent> intents;
  std::vector<int> echelons;
};

City& city() {
  static City c = [] {
    City c;
    auto s = sim::load_scenario(std::string(SKYLANE_SOURCE_DIR) + "/scenarios/default.yaml");
    if (!s) std::abort();
    c.scenario = *s;
    c.scenario.fleet.count = kIntents;
    auto a = planner::Airspace::build(c.scenario.airspace);
    if (!a) std::abort();
    c.air = std::make_unique<planner::Airspace>(std::move(*a));
    const double top = c.scenario.airspace.echelons.back().ceiling_m;
    const planner::Airspace& air = *c.air;
    auto d = traffic::generate_fleet(
        c.scenario.fleet, c.scenario.airspace.area, [&](const Eigen::Vector2d& p) {
          return air.column_free(p, 0, top, 0) && air.column_free(p, 0, top, 600);
        });
    if (!d) std::abort();
    c.intents = d->flights;
    std::vector<traffic::EchelonInput> in;
    for (const auto& f : c.intents)
      in.push_back({{f.origin_m.x(), f.origin_m.y(), 0},
                    {f.destination_m.x(), f.destination_m.y(), 0},
                    f.departure_s,
                    f.cruise_speed_mps,
                    {}});
    c.echelons = traffic::assign_echelons(c.scenario.echelon_policy, in,
                                          static_cast<int>(c.scenario.airspace.echelons.size()));
    for (int k = 0; k < static_cast<int>(c.scenario.airspace.echelons.size()); ++k)
      (void)c.air->grid_for_echelon(k, 0);
    return c;
  }();
  return c;
}

std::vector<planner::Route> plan_all(int threads, std::size_t count) {
  City& c = city();
  std::vector<planner::Route> out(count);
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    planner::RoutePlannerOptions o;
    o.max_pitch_rad = c.scenario.uav.max_path_pitch_rad;
    planner::RoutePlanner rp(*c.air, o);
    for (std::size_t i = next++; i < count; i = next++) {
      const auto& f = c.intents[i % c.intents.size()];
      out[i] = rp.plan({f.origin_m, f.destination_m, c.echelons[i % c.intents.size()],
                        c.scenario.fleet.planner, 0.0, f.cruise_speed_mps});
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return out;
}

void BM_PlanRoutes(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const std::size_t count = 200;
  std::size_t ok = 0;
  for (auto _ : state) {
    const auto routes = plan_all(threads, count);
    ok = 0;
    for (const auto& r : routes) ok += r.status == planner::PlanStatus::kOk;
  }
  state.counters["routes_per_s"] = benchmark::Counter(
      static_cast<double>(count * state.iterations()), benchmark::Counter::kIsRate);
  state.counters["ok"] = static_cast<double>(ok);
}
BENCHMARK(BM_PlanRoutes)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

// Conflict detection and events every tick: the traffic hook's detection stage, no avoidance.
class DetectHook final : public sim::TickHook {
 public:
  // pool: the simulation's workers (null on one thread), shared by detection and the merge.
  DetectHook(const traffic::SeparationSpec& sep, traffic::WorkerPool* pool)
      : stage_(sep, 1, pool) {}
  void on_tick(const sim::TickView& v, sim::Simulation&) override {
    pairs_ += stage_.run(v).size();
    const auto& st = stage_.detector_stats();
    candidates_ += st.candidates;
    visits_ += st.visits;
    entries_ += st.entries;
  }
  const traffic::EventTracker& events() const { return stage_.tracker(); }
  const sim::ConflictStage::Times& times() const { return stage_.times(); }
  std::uint64_t pairs() const { return pairs_; }  // conflict pairs detected, summed over ticks
  // The broadphase's unique candidate pairs, box tests and (UAV, cell) entries, summed likewise.
  std::uint64_t candidates() const { return candidates_; }
  std::uint64_t visits() const { return visits_; }
  std::uint64_t entries() const { return entries_; }

 private:
  sim::ConflictStage stage_;
  std::uint64_t pairs_ = 0, candidates_ = 0, visits_ = 0, entries_ = 0;
};

// One UAV to place: a cruise start point on a route and the rest of that route.
struct Placement {
  std::size_t route = 0;
  double s_m = 0;  // arc length along the cruise legs (waypoints 1 .. n-2) of the start point
};

// N start points spread evenly over the usable cruise length of all routes. A route's usable
// part is its cruise length minus `reserve_m` (the distance the fastest UAV can fly in the warm-up
// and the window, plus a margin), so no UAV reaches its descent while measured.
std::vector<Placement> place_fleet(const std::vector<planner::Route>& routes, std::size_t n,
                                   double reserve_m) {
  std::vector<double> usable(routes.size(), 0);
  double total = 0;
  for (std::size_t r = 0; r < routes.size(); ++r) {
    const auto& w = routes[r].waypoints_m;
    if (routes[r].status != planner::PlanStatus::kOk || w.size() < 4) continue;
    double len = 0;
    for (std::size_t i = 2; i + 1 < w.size(); ++i) len += (w[i] - w[i - 1]).norm();
    usable[r] = std::max(0.0, len - reserve_m);
    total += usable[r];
  }
  std::vector<Placement> out;
  if (total <= 0 || n == 0) return out;
  const double spacing = total / static_cast<double>(n);
  double next = 0.5 * spacing, acc = 0;
  for (std::size_t r = 0; r < routes.size() && out.size() < n; ++r) {
    while (next < acc + usable[r] && out.size() < n) {
      out.push_back({r, next - acc});
      next += spacing;
    }
    acc += usable[r];
  }
  return out;
}

// The route from arc length s along the cruise legs: the point there, then the rest.
std::vector<Eigen::Vector3d> route_from(const std::vector<Eigen::Vector3d>& w, double s_m) {
  std::size_t i = 2;
  for (; i + 1 < w.size(); ++i) {
    const double leg = (w[i] - w[i - 1]).norm();
    if (s_m <= leg) break;
    s_m -= leg;
  }
  const Eigen::Vector3d d = w[i] - w[i - 1];
  const double leg = d.norm();
  const Eigen::Vector3d start = leg > 0 ? Eigen::Vector3d(w[i - 1] + d * (s_m / leg)) : w[i - 1];
  // The start three times, as origin, climb top and cruise point: all three are popped on the
  // first tick, so the flight is in cruise (waypoint index 3) from then on.
  std::vector<Eigen::Vector3d> out(3, start);
  out.insert(out.end(), w.begin() + static_cast<long>(i), w.end());
  return out;
}

// Routes of one echelon cross each other at the same planned altitude, and UAVs spawned on them
// at the same time would crash at the crossings within seconds. Each route is lifted or lowered
// by one of 9 levels 1.2 m apart (more than the 1 m of two UAV radii), chosen by route index,
// when the shifted cruise legs stay inside the echelon band and at least 2 m clear of every
// building and zone (sampled every 2 m; the exact contact tests would show any miss as a crash).
std::vector<double> route_lifts(const std::vector<planner::Route>& routes) {
  City& c = city();
  std::vector<double> lift(routes.size(), 0.0);
  for (std::size_t r = 0; r < routes.size(); ++r) {
    const auto& w = routes[r].waypoints_m;
    if (routes[r].status != planner::PlanStatus::kOk || w.size() < 4 || routes[r].echelon < 0)
      continue;
    const auto& band = c.scenario.airspace.echelons[static_cast<std::size_t>(routes[r].echelon)];
    const double dz = 1.2 * (static_cast<double>(r % 9) - 4.0);
    bool ok = true;
    for (std::size_t i = 2; ok && i + 1 < w.size(); ++i) {
      const Eigen::Vector3d a = w[i - 1] + Eigen::Vector3d(0, 0, dz),
                            b = w[i] + Eigen::Vector3d(0, 0, dz);
      if (a.z() < band.floor_m + 0.5 || a.z() > band.ceiling_m - 0.5 ||
          b.z() < band.floor_m + 0.5 || b.z() > band.ceiling_m - 0.5) {
        ok = false;
        break;
      }
      const int samples = 1 + static_cast<int>((b - a).norm() / 2.0);
      for (int k = 0; ok && k <= samples; ++k)
        ok = c.air->clearance_m(a + (b - a) * (static_cast<double>(k) / samples), 0.0) > 2.0;
    }
    if (ok) lift[r] = dz;
  }
  return lift;
}

// The city's buildings, repeated on a cols x rows grid of tiles (tile (i, j) moved by i times the
// area's east-west size and j times its north-south size; tile 0 is the city itself).
std::vector<planner::Building> tiled_buildings(int cols, int rows) {
  const City& c = city();
  const planner::Area& a = c.scenario.airspace.area;
  std::vector<planner::Building> out;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) {
      const Eigen::Vector2d d(i * (a.max_e_m - a.min_e_m), j * (a.max_n_m - a.min_n_m));
      for (planner::Building b : c.scenario.airspace.buildings) {
        for (auto& p : b.footprint.outer) p += d;
        for (auto& h : b.footprint.holes)
          for (auto& p : h) p += d;
        out.push_back(std::move(b));
      }
    }
  return out;
}

// The fleet of BM_FleetStep / BM_FleetTiled, placed and warmed up (kWarmupSteps) for a window of
// `window_s`; null (and the state marked skipped) when the routes are too short for it.
// tiles == 0: all n UAVs on the city's kRoutes routes (BM_FleetStep). tiles >= 1: n / tiles UAVs
// placed as BM_FleetStep places them, repeated in every tile of tiled_buildings (same buildings,
// routes and spacing, moved with the tile), the area grown to hold the tiles.
std::unique_ptr<sim::Simulation> warm_fleet(benchmark::State& state, std::size_t n, int threads,
                                            double window_s, int tiles = 0) {
  static const std::vector<planner::Route> routes = plan_all(2, kRoutes);
  static const std::vector<double> lifts = route_lifts(routes);
  City& c = city();
  const double vmax = c.scenario.uav.max_speed_mps;
  const std::size_t per_tile = tiles > 0 ? n / static_cast<std::size_t>(tiles) : n;
  const auto place = place_fleet(routes, per_tile, vmax * (0.1 * kWarmupSteps + window_s) + 100.0);
  if (place.size() < per_tile) {
    state.SkipWithError("not enough route length for the fleet");
    return nullptr;
  }
  sim::SimConfig cfg = sim::make_sim_config(c.scenario);
  cfg.threads = threads;  // threads
  const int cols = tiles > 0 ? static_cast<int>(std::ceil(std::sqrt(tiles))) : 1;
  const int rows = tiles > 0 ? (tiles + cols - 1) / cols : 1;
  const planner::Area& a = c.scenario.airspace.area;
  const double w_m = a.max_e_m - a.min_e_m, h_m = a.max_n_m - a.min_n_m;
  std::unique_ptr<sim::Simulation> simu;
  if (tiles > 0) {
    cfg.area->max_e_m = a.min_e_m + cols * w_m;
    cfg.area->max_n_m = a.min_n_m + rows * h_m;
    simu = std::make_unique<sim::Simulation>(cfg, tiled_buildings(cols, rows));
  } else {
    simu = std::make_unique<sim::Simulation>(cfg, c.scenario.airspace.buildings);
  }
  for (int t = 0; t < std::max(tiles, 1); ++t) {
    const Eigen::Vector3d d((t % cols) * w_m, (t / cols) * h_m, 0);
    for (const Placement& p : place) {
      const auto& r = routes[p.route];
      const auto& f = c.intents[p.route % c.intents.size()];
      std::vector<Eigen::Vector3d> wp = route_from(r.waypoints_m, p.s_m);
      for (std::size_t i = 0; i + 1 < wp.size(); ++i) wp[i].z() += lifts[p.route];
      for (auto& q : wp) q += d;
      simu->add_flight({std::move(wp), 0.0, f.cruise_speed_mps, r.echelon, r.length_m, false});
    }
  }
  // The warm-up needs no detection (nothing here steers on it).
  for (int k = 0; k < kWarmupSteps; ++k) simu->step();
  return simu;
}

// Steps the warmed-up fleet once per iteration; with detection, DetectHook runs every tick.
// Counters per step (ms): detect_ms (the grid detector), track_ms (the event merge), rest_ms
// (controller, Bullet, contact tests, bookkeeping: the step minus the two), as wall time, and
// the same as process CPU time summed over the threads (*_cpu_ms: on a shared, loaded machine the
// steadier figure for comparing builds). Per step too: pairs_per_step (conflicts),
// cand_per_step, visits_per_step and entries_per_step (the detector's broadphase figures).
void fleet_step(benchmark::State& state, bool detection, int tiles = 0) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  // BM_FleetTiled runs the detection for kDetectWarmupSteps before the timing, so that the first
  // detection time (every pair a new event) is not part of its short window.
  const int detect_warmup = tiles > 0 && detection ? kDetectWarmupSteps : 0;
  auto simu = warm_fleet(state, n, threads,
                         0.1 * static_cast<double>(state.max_iterations + detect_warmup), tiles);
  if (!simu) return;
  std::unique_ptr<DetectHook> hook;
  if (detection) {
    hook = std::make_unique<DetectHook>(city().scenario.separation, simu->pool());
    simu->add_hook(sim::HookStage::kTraffic, hook.get());
  }
  for (int k = 0; k < detect_warmup; ++k) simu->step();
  const sim::ConflictStage::Times before = hook ? hook->times() : sim::ConflictStage::Times{};
  const std::uint64_t pairs_before = hook ? hook->pairs() : 0;
  const std::uint64_t cand_before = hook ? hook->candidates() : 0;
  const std::uint64_t visits_before = hook ? hook->visits() : 0;
  const std::uint64_t entries_before = hook ? hook->entries() : 0;
  const auto airborne_start = static_cast<double>(simu->airborne());
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();  // process CPU time, all threads
  for (auto _ : state) simu->step();
  const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double steps = static_cast<double>(state.iterations());
  state.counters["airborne_start"] = airborne_start;
  state.counters["airborne_end"] = static_cast<double>(simu->airborne());
  state.counters["steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["rtf"] =
      benchmark::Counter(steps * simu->config().dt_s, benchmark::Counter::kIsRate);
  double detect_s = 0, track_s = 0, detect_cpu_s = 0, track_cpu_s = 0;
  if (hook) {
    state.counters["conflicts"] = static_cast<double>(hook->events().counters().conflicts);
    state.counters["pairs_per_step"] = static_cast<double>(hook->pairs() - pairs_before) / steps;
    state.counters["cand_per_step"] = static_cast<double>(hook->candidates() - cand_before) / steps;
    state.counters["visits_per_step"] = static_cast<double>(hook->visits() - visits_before) / steps;
    state.counters["entries_per_step"] =
        static_cast<double>(hook->entries() - entries_before) / steps;
    detect_s = hook->times().detect_s - before.detect_s;
    track_s = hook->times().track_s - before.track_s;
    state.counters["detect_ms"] = 1e3 * detect_s / steps;
    state.counters["track_ms"] = 1e3 * track_s / steps;
    detect_cpu_s = hook->times().detect_cpu_s - before.detect_cpu_s;
    track_cpu_s = hook->times().track_cpu_s - before.track_cpu_s;
    state.counters["detect_cpu_ms"] = 1e3 * detect_cpu_s / steps;
    state.counters["track_cpu_ms"] = 1e3 * track_cpu_s / steps;
  }
  state.counters["rest_ms"] = 1e3 * (wall_s - detect_s - track_s) / steps;
  state.counters["rest_cpu_ms"] = 1e3 * (cpu_s - detect_cpu_s - track_cpu_s) / steps;
}

void BM_FleetStep(benchmark::State& state) { fleet_step(state, true); }
// The same step without the DetectHook: the controller, Bullet and the contact tests only (the
// part of BM_FleetStep that is not conflict detection and events).
void BM_FleetPhysics(benchmark::State& state) { fleet_step(state, false); }
// BM_FleetStep's 10,000-UAV city fleet repeated over N / 10,000 tiles of the city (the density
// of the 10,000 fleet at any N).
void BM_FleetTiled(benchmark::State& state) {
  fleet_step(state, true, static_cast<int>(state.range(0) / kTileUavs));
}
// BM_FleetTiled without the DetectHook (the rest of its step only).
void BM_FleetTiledPhysics(benchmark::State& state) {
  fleet_step(state, false, static_cast<int>(state.range(0) / kTileUavs));
}
// Fixed windows (so the route reserve is known): 30 s at 1,000, 10 s at 10,000, 1 s at 100,000.
BENCHMARK(BM_FleetStep)
    ->Args({1000, 1})
    ->Args({1000, 2})
    ->Iterations(300)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetStep)
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Iterations(100)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetStep)
    ->Args({100000, 1})
    ->Args({100000, 2})
    ->Iterations(10)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetTiled)
    ->Args({10000, 2})
    ->Iterations(100)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetTiled)
    ->Args({100000, 1})
    ->Args({100000, 2})
    ->Iterations(20)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetTiledPhysics)
    ->Args({100000, 1})
    ->Args({100000, 2})
    ->Iterations(20)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetPhysics)
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Iterations(100)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_FleetPhysics)
    ->Args({100000, 1})
    ->Args({100000, 2})
    ->Iterations(10)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
