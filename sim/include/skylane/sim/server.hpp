#pragma once
// `skylane serve`: a scenario run that is steered over DDS and runs until told to stop.
//
// Every tick boundary, in this order:
//   1. commands received since the last boundary, in arrival order: malformed ones
//      (command_problem) are rejected at once; the rest are checked against the world (unknown
//      UAV id, zone id unknown or already in use, origin outside the area, no route, step while
//      running, ...) and answered, accepted or rejected with the reason, exactly once; accepted
//      ones apply here, in arrival order, and are logged (ServeReport::commands) so that the run
//      can be replayed without DDS;
//   2. telemetry of external UAVs (kSetState), deviation check and replan, LOST timeouts;
//   3. one Simulation::step() unless paused (a step command steps N ticks while paused), with the
//      traffic layer of `skylane run` (traffic_layer.hpp): conflicts, events and circular
//      avoidance, the simulated UAVs avoiding the external ones (LOST ones at their last fix).
// Pacing: `realtime` sleeps so that sim time = wall time x rate; otherwise as fast as possible.
// The server never dies on bad input: every failure is a rejection, a dropped sample or a count.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"
#include "skylane/sim/scenario.hpp"

namespace skylane::sim {

struct ServeOptions {
  bool realtime = true;  // false: --fast
  double rate = 1.0;     // target real-time factor when realtime (sim s per wall s)
  int domain = 0;
  std::string interface;             // empty: loopback only
  std::string partition;             // empty: the default partition
  std::filesystem::path report;      // empty: the scenario's outputs.report
  double telemetry_timeout_s = 5.0;  // wall seconds without a fix -> LOST
  double deviation_m = 10.0;       // cross-track distance of an external UAV that triggers a replan
  double replan_interval_s = 1.0;  // sim seconds between two deviation replans of one UAV
  int state_every_ticks = 1;
  const std::atomic<bool>* stop = nullptr;  // SIGINT / SIGTERM flag
};

// One command as the server applied (or refused) it.
struct CommandLogEntry {
  std::int64_t tick = 0;  // the tick boundary
  std::uint64_t request_id = 0;
  std::string client;
  std::string kind;  // "spawn", "zone-add", ...
  bool accepted = false;
  std::string reason;
  std::uint32_t uav_id = 0;  // spawn: the id given; cancel: the target
  std::string detail;        // what was applied (the spawn's ENU origin/destination, the zone...)
};

struct ServeSummary {
  bool shutdown = false;     // stopped by a shutdown command
  bool interrupted = false;  // stopped by the stop flag (signal)
  std::int64_t ticks = 0;
  std::uint32_t accepted = 0, rejected = 0, replans = 0, lost = 0;
  std::uint64_t dropped_telemetry = 0;  // samples for new ids beyond the external UAV cap
  std::filesystem::path report;
  std::vector<CommandLogEntry> commands;
};

// Runs the server until a shutdown command or *options.stop. The report (the run report plus
// "commands" and "serve" sections) is written atomically before returning. Errors: the airspace
// cannot be built, DDS cannot be opened, the report cannot be written.
Result<ServeSummary> serve(const Scenario& scenario, const ServeOptions& options);

}  // namespace skylane::sim
