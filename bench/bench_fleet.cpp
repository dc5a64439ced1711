// Fleet figures on the default city (scenarios/default.yaml):
//   BM_PlanRoutes/T   fleet planning throughput (routes/s) with T threads, one RoutePlanner each,
//                     the scenario's planner, echelon grids warmed up first;
//   BM_FleetStep/N    steps/s of the simulation with N UAVs flying planned routes and conflict
//                     detection (GridConflictDetector + EventTracker) every tick, dt 0.1 s.
// Routes are precomputed outside the timing: 500 distinct planned routes, flight i flies route
// i % 500 departing (i / 500) * 4 s later, so N UAVs share the city's streets and echelons.
//   ./build/bench/bench_fleet --benchmark_min_time=1
#include <benchmark/benchmark.h>

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/simulation.hpp"
#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/echelon_policy.hpp"
#include "skylane/traffic/event_tracker.hpp"
#include "skylane/traffic/fleet_generator.hpp"

namespace {

using namespace skylane;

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
    c.scenario.fleet.count = 500;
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
  const std::size_t count = 100;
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

// Conflict detection every tick, as run_scenario's traffic hook does it.
class DetectHook final : public sim::TickHook {
 public:
  explicit DetectHook(const traffic::SeparationSpec& sep) : det_(sep), events_(sep) {}
  void on_tick(const sim::TickView& v, sim::Simulation&) override {
    phase_.resize(v.ids.size());
    for (std::size_t s = 0; s < v.ids.size(); ++s)
      phase_[s] = static_cast<std::uint8_t>(v.phase[s]);
    const auto c = det_.detect({v.pos_m, v.vel_mps, v.ids, {}});
    events_.update(v.t_s, c, phase_);
  }
  traffic::GridConflictDetector det_;
  traffic::EventTracker events_;
  std::vector<std::uint8_t> phase_;
};

void BM_FleetStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  static const std::vector<planner::Route> routes = plan_all(2, 500);
  City& c = city();
  sim::Simulation simu(sim::make_sim_config(c.scenario), c.scenario.airspace.buildings);
  std::size_t added = 0;
  for (int i = 0; added < static_cast<std::size_t>(n); ++i) {
    const auto& r = routes[i % routes.size()];
    if (i > 100 * n) break;
    if (r.status != planner::PlanStatus::kOk) continue;
    const auto& f = c.intents[i % c.intents.size()];
    simu.add_flight({r.waypoints_m, 4.0 * (i / static_cast<int>(routes.size())), f.cruise_speed_mps,
                     r.echelon, r.length_m, false});
    ++added;
  }
  DetectHook hook(c.scenario.separation);
  simu.add_hook(sim::HookStage::kTraffic, &hook);
  // Until every flight has departed (and 30 s more: all climbing or cruising).
  const double t_all = 4.0 * (n / 500 + 1) + 30.0;
  simu.run(t_all);
  for (auto _ : state) simu.step();
  const double steps = static_cast<double>(state.iterations());
  state.counters["airborne"] = static_cast<double>(simu.airborne());
  state.counters["steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["rtf"] = benchmark::Counter(steps * 0.1, benchmark::Counter::kIsRate);
  state.counters["conflicts"] = static_cast<double>(hook.events_.counters().conflicts);
}
BENCHMARK(BM_FleetStep)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
