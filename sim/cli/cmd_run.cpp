// `skylane run SCENARIO [--uavs N] [--seed S] [--duration T] [--threads K] [--report FILE]
// [--trajectories FILE --every TICKS] [--no-dds]`: one whole run (run_pipeline.hpp). Progress on
// stderr while a terminal is attached, a summary table on stdout, the report written atomically.
// Exit 0 done, 1 the report could not be written, 2 bad scenario or argument, 130 / 143 stopped
// by SIGINT / SIGTERM (the report is written, marked interrupted).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "command.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/run_pipeline.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/signals.hpp"

namespace {

struct Options {
  std::string file;
  int uavs = -1;
  std::uint64_t seed = 0;
  bool seed_given = false;
  double duration_s = 0;
  int threads = 0;
  std::string report;
  std::string trajectories;
  int every = 0;
  bool no_dds = false;
};

void row(const char* name, const std::string& value) {
  std::printf("  %-22s %s\n", name, value.c_str());
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

void print_summary(const skylane::sim::RunReport& r, const skylane::sim::RunTimings& t,
                   const std::string& report_path) {
  using std::to_string;
  std::printf("skylane run: %s, seed %llu%s\n", r.scenario.c_str(),
              static_cast<unsigned long long>(r.seed), r.interrupted ? " (INTERRUPTED)" : "");
  std::uint64_t unplanned = 0;
  std::string why;
  for (const auto& [k, v] : r.unplanned) {
    unplanned += v;
    why += (why.empty() ? "" : ", ") + k + " " + to_string(v);
  }
  row("planned", to_string(r.planned) + " of " + to_string(r.planned + unplanned) +
                     (why.empty() ? "" : " (not planned: " + why + ")"));
  std::string ab;
  for (const auto& [k, v] : r.aborted_by_reason)
    ab += (ab.empty() ? "" : ", ") + k + " " + to_string(v);
  row("aborted", to_string(r.aborted) + (ab.empty() ? "" : " (" + ab + ")"));
  row("landed", to_string(r.landed));
  row("crashed", to_string(r.crashed));
  row("still waiting", to_string(r.still_waiting));
  row("conflicts", to_string(r.conflicts));
  row("LoS", to_string(r.los));
  row("severe LoS", to_string(r.severe_los));
  row("collisions", to_string(r.collisions) + " (building " + to_string(r.building_collisions) +
                        ", UAV " + to_string(r.uav_collisions) + ", ground " +
                        to_string(r.ground_collisions) + ", obstacle " +
                        to_string(r.obstacle_collisions) + ")");
  row("zone intrusions", to_string(r.zone_intrusions));
  row("buffer intrusions", to_string(r.buffer_intrusions));
  row("mean flight time", fmt("%.1f s", r.mean_flight_time_s));
  row("mean delay", fmt("%.1f s", r.mean_delay_s));
  row("avoidance time", fmt("%.1f s", r.avoidance_time_s));
  row("sim time", fmt("%.1f s", r.sim_time_s) + " (" + to_string(r.ticks) + " ticks)");
  char cs[32];
  std::snprintf(cs, sizeof cs, "0x%016llx", static_cast<unsigned long long>(r.checksum));
  row("checksum", cs);
  row("wall time", fmt("%.2f s stepping", r.wall_s) + fmt(", %.2f s airspace", t.airspace_s) +
                       fmt(", %.2f s planning", t.plan_s) + " on " + to_string(t.threads) +
                       " threads");
  row("real-time factor", fmt("%.1fx", r.real_time_factor));
  row("report", report_path);
}

std::function<int()> setup(CLI::App& app) {
  auto o = std::make_shared<Options>();
  auto* sub = app.add_subcommand(
      "run",
      "run a scenario: random fleet, echelons, routes on all cores, the simulation with conflict "
      "detection, circular avoidance and the safety monitor; writes the report");
  sub->add_option("scenario", o->file, "scenario YAML file")->required();
  sub->add_option("--uavs", o->uavs, "number of flights (overrides fleet.count)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option_function<std::uint64_t>(
      "--seed",
      [o](const std::uint64_t& s) {
        o->seed = s;
        o->seed_given = true;
      },
      "scenario seed: the fleet and GPS streams derive from it (the city stays)");
  sub->add_option("--duration", o->duration_s, "simulated time, s (overrides sim.duration_s)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--threads", o->threads, "route planning threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--report", o->report,
                  "report JSON (default: the scenario's outputs.report, relative to the CWD)");
  sub->add_option("--trajectories", o->trajectories,
                  "CSV of UAV states (id, tick, t, e, n, u, lat, lon, alt, phase)");
  sub->add_option("--every", o->every,
                  "trajectory sampling, ticks (default outputs."
                  "trajectory_every_ticks)")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--no-dds", o->no_dds, "do not publish over DDS");
  return [o] {
    auto sc = skylane::sim::load_scenario(o->file);
    if (!sc) {
      std::cerr << sc.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    skylane::sim::RunOptions ro;
    if (o->uavs >= 0) ro.uavs = o->uavs;
    if (o->seed_given) ro.seed = o->seed;
    if (o->duration_s > 0) ro.duration_s = o->duration_s;
    ro.threads = o->threads;
    ro.trajectories = !o->trajectories.empty() ? std::filesystem::path(o->trajectories)
                                               : sc->outputs.trajectories;
    ro.every_ticks = o->every > 0 ? o->every : sc->outputs.trajectory_every_ticks;
    ro.dds = sc->dds.enabled && !o->no_dds;
    ro.progress = ::isatty(STDERR_FILENO) != 0;
    skylane::sim::RunTimings timings;
    ro.timings = &timings;
    skylane::sim::install_stop_handler();
    ro.stop = &skylane::sim::stop_flag();
    auto rep = skylane::sim::run_scenario(*sc, ro);
    skylane::sim::restore_default_signals();
    if (!rep) {
      std::cerr << "error: " << rep.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    rep->interrupted = rep->interrupted || skylane::sim::stop_requested();
    const std::filesystem::path path =
        !o->report.empty() ? std::filesystem::path(o->report) : sc->outputs.report;
    const auto written = skylane::sim::write_report_atomic(path, *rep);
    print_summary(*rep, timings, written ? path.string() : "(not written)");
    if (!written) {
      std::cerr << "error: " << written.error() << "\n";
      return skylane::cli::kExitFailed;
    }
    if (rep->interrupted) {
      const int code = skylane::sim::interrupted_exit_code();
      return code != 0 ? code : 130;
    }
    return skylane::cli::kExitOk;
  };
}

}  // namespace

SKYLANE_COMMAND("run", 5, setup);
