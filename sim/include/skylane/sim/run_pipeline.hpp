#pragma once
// One whole run of a scenario, as `skylane run`, `skylane regress` and `skylane sweep` do it:
// airspace -> fleet -> echelons -> routes (all cores) -> simulation with the traffic hooks
// (conflict detection and events, circular avoidance, moving obstacles, safety monitor) ->
// report. Deterministic: the same scenario and seed give a bit-identical report (but for the
// wall-time fields) whatever the thread count.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/traffic/fleet_generator.hpp"

namespace skylane::sim {

// Wall times of the stages (not deterministic; for the summary only).
struct RunTimings {
  double airspace_s = 0;  // Airspace::build (+ the all-zones airspace when zones have windows)
  double fleet_s = 0;     // fleet draw + echelon assignment
  double plan_s = 0;      // grid warm-up + route planning on `threads` threads
  double sim_s = 0;       // the stepping
  int threads = 0;        // planning threads used
};

struct RunOptions {
  std::optional<int> uavs;             // overrides fleet.count
  std::optional<std::uint64_t> seed;   // overrides the scenario's seed (and derived streams)
  std::optional<double> duration_s;    // overrides sim.duration_s
  int threads = 0;                     // route planning threads; 0 = all cores
  std::filesystem::path trajectories;  // CSV of UAV states every `every_ticks`; empty = none
  int every_ticks = 10;
  bool dds = false;                    // publish over DDS (the bridge), as configured by scenario.dds
  bool progress = false;               // progress line on stderr
  const std::atomic<bool>* stop = nullptr;  // checked at tick boundaries
  RunTimings* timings = nullptr;            // filled when given
  // Fly these flight intents instead of drawing the scenario's random fleet (crafted encounters,
  // replays); indices must be 0..n-1 in departure order.
  std::optional<std::vector<traffic::FlightIntent>> intents;
};

// Runs the scenario to its end (duration, every flight final, or *stop). The report is returned,
// not written: the caller writes it (write_report_atomic) where it wants.
Result<RunReport> run_scenario(const Scenario& scenario, const RunOptions& options);

}  // namespace skylane::sim
