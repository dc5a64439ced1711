// One whole run: scenario -> airspace -> fleet -> echelons -> routes (threads) -> simulation with
// the traffic hooks -> report. See run_pipeline.hpp.
#include "skylane/sim/run_pipeline.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/line_of_sight.hpp"
#include "skylane/planner/local_frame.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/dds_publisher.hpp"
#include "skylane/sim/moving_target_hook.hpp"
#include "skylane/sim/safety_monitor.hpp"
#include "skylane/sim/simulation.hpp"
#include "skylane/sim/traffic_hook.hpp"
#include "skylane/sim/zone_watch.hpp"
#include "skylane/traffic/echelon_policy.hpp"
#include "skylane/traffic/event_tracker.hpp"
#include "skylane/traffic/fleet_generator.hpp"

namespace skylane::sim {

namespace {

using Clock = std::chrono::steady_clock;
using planner::Airspace;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Times at which the set of active zones can change: 0 and every window start and end.
std::vector<double> zone_change_times(const planner::AirspaceSpec& spec) {
  std::vector<double> t{0.0};
  for (const auto& z : spec.zones) {
    if (!z.active) continue;
    t.push_back(std::max(0.0, z.active->start_s));
    if (std::isfinite(z.active->end_s)) t.push_back(std::max(0.0, z.active->end_s));
  }
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  return t;
}

bool has_timed_zones(const planner::AirspaceSpec& spec) {
  return std::any_of(spec.zones.begin(), spec.zones.end(),
                     [](const planner::NoFlyZone& z) { return z.active.has_value(); });
}

// --- planning -----------------------------------------------------------------------------------

struct PlanJob {
  traffic::FlightIntent intent;
  int echelon = 0;
  bool changes_in_flight = false;  // a zone switches on or off while this flight may be airborne
};

struct PlanOutcome {
  planner::Route route;
  std::string failure;  // empty: planned
};

// Is the route clear of every zone active at t_s? Cruise legs on the echelon grid of t_s (every
// point of a free cell is clear), climb and descent columns exactly.
bool route_clear_at(const Airspace& air, const planner::Route& r, double t_s) {
  const auto& w = r.waypoints_m;
  if (w.size() < 4) return false;
  const auto grid = air.grid_for_echelon(r.echelon, t_s);
  for (std::size_t i = 1; i + 2 < w.size(); ++i)
    if (!planner::segment_free(*grid, w[i], w[i + 1])) return false;
  return air.column_free(w.front().head<2>(), 0.0, w[1].z(), t_s) &&
         air.column_free(w.back().head<2>(), 0.0, w[w.size() - 2].z(), t_s);
}

PlanOutcome plan_job(const PlanJob& job, const std::string& planner_name, const Airspace& air,
                     planner::RoutePlanner& rp, planner::RoutePlanner* rp_all,
                     const std::vector<double>& changes) {
  planner::RouteRequest req;
  req.origin_m = job.intent.origin_m;
  req.destination_m = job.intent.destination_m;
  req.echelon = job.echelon;
  req.planner = planner_name;
  req.t_s = job.intent.departure_s;
  req.cruise_speed_mps = job.intent.cruise_speed_mps;
  PlanOutcome out;
  if (job.changes_in_flight && rp_all != nullptr) {
    // Zones switch while the flight may be airborne: plan against every zone at once (the
    // all-zones airspace); if that has no route, the time-aware route must be clear at every
    // switch time too.
    out.route = rp_all->plan(req);
    if (out.route.status == planner::PlanStatus::kOk) return out;
    out.route = rp.plan(req);
    if (out.route.status != planner::PlanStatus::kOk) {
      out.failure = planner::to_string(out.route.status);
      return out;
    }
    for (double t : changes)
      if (!route_clear_at(air, out.route, t)) {
        out.failure = "zone-schedule";
        return out;
      }
    return out;
  }
  out.route = rp.plan(req);
  if (out.route.status != planner::PlanStatus::kOk)
    out.failure = planner::to_string(out.route.status);
  return out;
}

// --- trajectories and progress ------------------------------------------------------------------

class TrajectoryWriter final : public TickHook {
 public:
  TrajectoryWriter(std::FILE* f, int every, const planner::LocalFrame& frame)
      : f_(f), every_(std::max(1, every)), frame_(frame) {
    std::fputs("id,tick,t_s,e_m,n_m,u_m,lat_deg,lon_deg,alt_m,phase\n", f_);
  }
  void on_tick(const TickView& v, Simulation&) override {
    if (v.tick % every_ != 0) return;
    for (std::size_t s = 0; s < v.ids.size(); ++s) {
      const Eigen::Vector3d& p = v.pos_m[s];
      const auto g = frame_.to_geodetic(p);
      const std::string_view ph = to_string(v.phase[s]);
      std::fprintf(f_, "%u,%lld,%.2f,%.3f,%.3f,%.3f,%.8f,%.8f,%.3f,%.*s\n", v.ids[s],
                   static_cast<long long>(v.tick), v.t_s, p.x(), p.y(), p.z(), g.lat_deg, g.lon_deg,
                   g.alt_m, static_cast<int>(ph.size()), ph.data());
    }
  }

 private:
  std::FILE* f_;
  int every_;
  const planner::LocalFrame& frame_;
};

class ProgressHook final : public TickHook {
 public:
  explicit ProgressHook(double until_s) : until_s_(until_s), t0_(Clock::now()), last_(t0_) {}
  void on_tick(const TickView& v, Simulation& sim) override {
    if (v.tick % 20 != 0) return;
    const auto now = Clock::now();
    if (std::chrono::duration<double>(now - last_).count() < 1.0) return;
    last_ = now;
    std::size_t landed = 0;
    for (const auto& r : sim.records()) landed += r.phase == Phase::kLanded;
    const double wall = std::chrono::duration<double>(now - t0_).count();
    const double steps = static_cast<double>(v.tick + 1) / std::max(wall, 1e-9);
    const double eta = (until_s_ - v.t_s) / v.dt_s / std::max(steps, 1e-9);
    std::fprintf(stderr,
                 "\r  t %7.1f / %.0f s  airborne %6zu  landed %6zu  %8.0f steps/s  ETA %5.0f s ",
                 v.t_s, until_s_, sim.airborne(), landed, steps, std::max(0.0, eta));
    std::fflush(stderr);
    printed_ = true;
  }
  ~ProgressHook() override {
    if (printed_) std::fputs("\n", stderr);
  }

 private:
  double until_s_;
  Clock::time_point t0_, last_;
  bool printed_ = false;
};

std::string event_type(traffic::PairEventKind k) {
  return k == traffic::PairEventKind::kConflict ? "conflict" : "los";
}

}  // namespace

Result<RunReport> run_scenario(const Scenario& scenario_in, const RunOptions& options) {
  Scenario sc = scenario_in;
  if (options.uavs) {
    if (*options.uavs < 0) return Error{"--uavs: must be >= 0"};
    sc.fleet.count = *options.uavs;
  }
  if (options.seed) {
    // A new traffic sample over the same city: the fleet and GPS streams derive from the seed.
    sc.seed = *options.seed;
    sc.fleet.seed = derive_seed(sc.seed, "fleet");
    sc.sim.gps_seed = derive_seed(sc.seed, "gps");
  }
  if (options.duration_s) {
    if (!(*options.duration_s > 0)) return Error{"--duration: must be > 0 s"};
    sc.sim.duration_s = *options.duration_s;
  }
  RunTimings timings;
  const auto& spec = sc.airspace;
  if (spec.echelons.empty()) return Error{sc.file.string() + ": echelons: at least one is needed"};

  // 1. Airspace (and, when zones switch during the run, the all-zones airspace).
  auto t0 = Clock::now();
  auto air = Airspace::build(spec);
  if (!air) return Error{sc.file.string() + ": " + air.error()};
  std::unique_ptr<Airspace> air_all;
  if (has_timed_zones(spec)) {
    planner::AirspaceSpec all = spec;
    for (auto& z : all.zones) z.active.reset();
    auto a2 = Airspace::build(std::move(all));
    if (!a2) return Error{sc.file.string() + ": " + a2.error()};
    air_all = std::make_unique<Airspace>(std::move(*a2));
  }
  timings.airspace_s = seconds_since(t0);
  const std::vector<double> changes = zone_change_times(spec);

  // 2. Fleet on free ground (climb and descent columns free at every zone schedule), echelons.
  t0 = Clock::now();
  const double top_m = spec.echelons.back().ceiling_m;
  const Airspace& ground_air = air_all ? *air_all : *air;
  // The column and a ring of 3 m round it: a UAV reaching the top of its descent column a metre
  // or two off (braking from the last corner) still descends in free air.
  traffic::GroundFree ground_free = [&](const Eigen::Vector2d& p) {
    if (!ground_air.column_free(p, 0.0, top_m, 0.0)) return false;
    for (int k = 0; k < 8; ++k) {
      const double a = k * 0.7853981633974483;
      if (!ground_air.column_free(p + 3.0 * Eigen::Vector2d(std::cos(a), std::sin(a)), 0.0, top_m,
                                  0.0))
        return false;
    }
    return true;
  };
  Result<traffic::FleetDraw> draw = traffic::FleetDraw{};
  if (options.intents)
    draw->flights = *options.intents;
  else
    draw = traffic::generate_fleet(sc.fleet, spec.area, ground_free);
  if (!draw) return Error{sc.file.string() + ": " + draw.error()};
  // Moving destinations: flight i of the fleet lands on fleet_targets[i % k]; each is planned to
  // where its target will be when it gets there.
  if (!options.intents && !sc.fleet_targets.empty())
    for (auto& f : draw->flights)
      f.target = static_cast<std::int32_t>(sc.fleet_targets[f.index % sc.fleet_targets.size()]);
  for (auto& f : draw->flights) {
    if (f.target < 0) continue;
    if (static_cast<std::size_t>(f.target) >= sc.targets.size())
      return Error{"flight " + std::to_string(f.index) + ": no target " + std::to_string(f.target)};
    const double climb_s = spec.echelons.front().floor_m / sc.uav.max_climb_mps;
    f.destination_m = initial_destination(sc.targets[static_cast<std::size_t>(f.target)],
                                          f.origin_m, f.departure_s, f.cruise_speed_mps, climb_s);
  }
  std::vector<traffic::EchelonInput> inputs;
  inputs.reserve(draw->flights.size());
  for (const auto& f : draw->flights) {
    traffic::EchelonInput in;
    in.origin_m = {f.origin_m.x(), f.origin_m.y(), 0};
    in.destination_m = {f.destination_m.x(), f.destination_m.y(), 0};
    in.departure_s = f.departure_s;
    in.speed_mps = f.cruise_speed_mps;
    inputs.push_back(std::move(in));
  }
  traffic::EchelonOptions eopt;
  eopt.rpz_m = sc.separation.rpz_m;
  eopt.window_s = traffic::kConflictWindow_s;
  const std::vector<int> echelons = traffic::assign_echelons(
      sc.echelon_policy, inputs, static_cast<int>(spec.echelons.size()), eopt);
  timings.fleet_s = seconds_since(t0);

  // 3. Routes on all cores; results by flight index, so the thread count changes nothing.
  t0 = Clock::now();
  std::vector<PlanJob> jobs(draw->flights.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const auto& f = draw->flights[i];
    jobs[i].intent = f;
    jobs[i].echelon = echelons[i];
    // Could a zone switch while it flies? A generous bound of its airborne time.
    const double trip_m = (f.destination_m - f.origin_m).norm();
    const double t_end = f.departure_s + 3.0 * trip_m / f.cruise_speed_mps + 300.0;
    for (double t : changes)
      if (t > f.departure_s && t <= t_end) jobs[i].changes_in_flight = true;
  }
  for (int k = 0; k < static_cast<int>(spec.echelons.size()); ++k) {
    for (double t : changes) (void)air->grid_for_echelon(k, t);
    if (air_all) (void)air_all->grid_for_echelon(k, 0.0);
  }
  int threads =
      options.threads > 0 ? options.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, std::max(1, static_cast<int>(jobs.size())));
  timings.threads = threads;
  planner::RoutePlannerOptions ropt;
  ropt.max_pitch_rad = sc.uav.max_path_pitch_rad;
  ropt.stop = options.stop;  // a signal ends the route search in progress too, not just the loop
  std::vector<PlanOutcome> outcomes(jobs.size());
  std::atomic<std::size_t> next{0};
  spdlog::info("{}: planning {} routes on {} threads", sc.name, jobs.size(), threads);
  auto worker = [&] {
    planner::RoutePlanner rp(*air, ropt);
    std::unique_ptr<planner::RoutePlanner> rp_all;
    if (air_all) rp_all = std::make_unique<planner::RoutePlanner>(*air_all, ropt);
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      // Stopped (SIGINT / SIGTERM) while planning: the rest is counted as not planned.
      if (options.stop != nullptr && options.stop->load()) {
        outcomes[i].failure = "interrupted";
        continue;
      }
      outcomes[i] = plan_job(jobs[i], sc.fleet.planner, *air, rp, rp_all.get(), changes);
    }
  };
  {
    std::vector<std::thread> pool;
    for (int k = 1; k < threads; ++k) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
  }
  timings.plan_s = seconds_since(t0);

  // 4. The simulation.
  SimConfig sim_config = make_sim_config(sc);
  sim_config.threads = threads;  // the results do not depend on it
  Simulation sim(sim_config, spec.buildings);
  std::map<std::string, std::uint64_t> unplanned;
  for (const auto& f : draw->failures)
    ++unplanned[f.reason == traffic::DrawFailure::kNoOrigin ? "no-origin" : "no-destination"];
  std::vector<double> cruise_by_id;
  std::vector<WatchedFlight> watched_by_id;
  std::vector<std::pair<UavId, std::int32_t>> target_by_id;  // flights with a moving destination
  std::uint64_t planned = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (!outcomes[i].failure.empty()) {
      ++unplanned[outcomes[i].failure];
      spdlog::debug("flight {} not planned ({}): {}", i, outcomes[i].failure,
                    outcomes[i].route.detail);
      continue;
    }
    const auto& r = outcomes[i].route;
    FlightSpec fs;
    fs.waypoints_m = r.waypoints_m;
    fs.departure_s = jobs[i].intent.departure_s;
    fs.cruise_speed_mps = jobs[i].intent.cruise_speed_mps;
    fs.echelon = r.echelon;
    fs.planned_length_m = r.length_m;
    const UavId id = sim.add_flight(fs);
    if (spdlog::should_log(spdlog::level::trace)) {
      std::string w;
      for (const auto& p : r.waypoints_m)
        w += fmt::format(" ({:.2f} {:.2f} {:.2f})", p.x(), p.y(), p.z());
      spdlog::trace("flight {} (intent {}): echelon {}, {} waypoints:{}", id, jobs[i].intent.index,
                    r.echelon, r.waypoints_m.size(), w);
    }
    cruise_by_id.push_back(fs.cruise_speed_mps);
    watched_by_id.push_back({jobs[i].intent.destination_m, r.echelon, fs.cruise_speed_mps});
    if (jobs[i].intent.target >= 0) target_by_id.emplace_back(id, jobs[i].intent.target);
    ++planned;
  }
  spdlog::info("{}: {} flights planned, {} not, on {} threads in {:.2f} s", sc.name, planned,
               jobs.size() + draw->failures.size() - planned, threads, timings.plan_s);

  TrafficConfig tc = traffic_config(sc);
  tc.threads = threads;
  tc.pool = sim.pool();  // one pool for the step, the detection and the event merge
  TrafficHook traffic_hook(tc, *air, sc.obstacles, sim.flight_count(), cruise_by_id);
  traffic_hook.set_zone_schedule(air_all.get(), changes);
  SafetyMonitor safety(*air, sim.flight_count());
  sim.add_hook(HookStage::kTraffic, &traffic_hook);
  // Zones that open during the run: the flights they would catch are replanned before they open.
  std::unique_ptr<ZoneWatch> zone_watch;
  if (air_all) {
    ZoneWatchConfig zc;
    zc.planner = sc.fleet.planner;
    zc.options = ropt;
    zone_watch = std::make_unique<ZoneWatch>(*air, air_all.get(), std::move(watched_by_id), zc);
    sim.add_hook(HookStage::kTraffic, zone_watch.get());
  }
  std::unique_ptr<MovingTargetHook> target_hook;
  if (!target_by_id.empty()) {
    MovingTargetConfig mc;
    mc.tracking = sc.target_tracking;
    mc.approach.max_speed_mps = sc.uav.max_speed_mps;
    mc.approach.max_accel_mps2 = sc.uav.max_accel_mps2;
    mc.approach.max_descent_mps = sc.uav.max_descent_mps;
    mc.approach.acceptance_radius_m = sc.uav.acceptance_radius_m;
    mc.planner_name = sc.fleet.planner;
    mc.planner_options = ropt;
    mc.standoff_m = sc.separation.rpz_m + sc.avoidance.margin_m;
    mc.max_accel_mps2 = sc.uav.max_accel_mps2;
    target_hook = std::make_unique<MovingTargetHook>(*air, sc.targets, mc);
    for (const auto& [id, t] : target_by_id)
      target_hook->bind(id, static_cast<std::size_t>(t), cruise_by_id[id]);
    sim.add_hook(HookStage::kTraffic, target_hook.get());
  }
  sim.add_hook(HookStage::kSafety, &safety);

  std::unique_ptr<std::FILE, int (*)(std::FILE*)> traj(nullptr, &std::fclose);
  const planner::LocalFrame frame(spec.origin);
  std::unique_ptr<TrajectoryWriter> traj_hook;
  if (!options.trajectories.empty()) {
    traj.reset(std::fopen(options.trajectories.c_str(), "w"));
    if (!traj) return Error{options.trajectories.string() + ": cannot create the trajectory file"};
    traj_hook = std::make_unique<TrajectoryWriter>(traj.get(), options.every_ticks, frame);
    sim.add_hook(HookStage::kMetrics, traj_hook.get());
  }
  std::unique_ptr<ProgressHook> progress;
  if (options.progress) {
    progress = std::make_unique<ProgressHook>(sc.sim.duration_s);
    sim.add_hook(HookStage::kMetrics, progress.get());
  }

  // DDS: publishing only (a metrics hook reading the state): the run's figures do not depend on it.
  std::unique_ptr<DdsPublisher> dds_pub;
  if (options.dds) {
    auto pub = make_dds_publisher(sc, frame, std::max(1, sc.dds.state_every_ticks));
    if (!pub) return Error{"dds: " + pub.error()};
    dds_pub = std::move(*pub);
    dds_pub->watch(&traffic_hook.tracker());
    dds_pub->watch_safety(&safety);
    sim.add_hook(HookStage::kMetrics, dds_pub.get());
  }

  const RunOutcome out = sim.run(sc.sim.duration_s, options.stop);
  progress.reset();
  timings.sim_s = out.wall_s;
  sim.finish();
  traffic_hook.finish(sim.time_s());
  safety.finish(sim.time_s());

  // 5. The report.
  RunReport rep = make_report(sim, out, sc.name, sc.seed);
  rep.planned = planned;
  rep.unplanned = std::move(unplanned);
  const auto& cnt = traffic_hook.tracker().counters();
  rep.conflicts = cnt.conflicts;
  rep.los = cnt.los;
  rep.severe_los = cnt.severe_los;
  rep.zone_intrusions = safety.zone_intrusions();
  rep.buffer_intrusions = safety.buffer_intrusions();
  for (const auto& e : traffic_hook.tracker().events()) {
    ReportEvent r;
    r.type = event_type(e.kind);
    if (e.kind == traffic::PairEventKind::kLoS && e.severe) r.type = "los-severe";
    r.start_s = e.start_s;
    r.end_s = e.end_s;
    r.a = e.id_a;
    r.b = e.id_b;
    r.min_h_m = std::isfinite(e.min_h_m) ? e.min_h_m : 0;
    r.min_v_m = std::isfinite(e.min_v_m) ? e.min_v_m : 0;
    r.phase_a = to_string(static_cast<Phase>(e.phase_a));
    r.phase_b = to_string(static_cast<Phase>(e.phase_b));
    rep.events.push_back(std::move(r));
  }
  rep.events.insert(rep.events.end(), safety.events().begin(), safety.events().end());
  if (target_hook) rep.target_landings = target_hook->landings(sim);
  if (options.timings) *options.timings = timings;
  return rep;
}

}  // namespace skylane::sim
