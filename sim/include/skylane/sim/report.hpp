#pragma once
// The run report: what a run did, as JSON, written atomically (FILE.tmp in the same folder,
// fsync, rename over FILE, fsync the folder) so a reader never sees half a report.
//
// Layout (keys in this order; times in s, lengths in m):
// {
//   "scenario": "...", "seed": 1, "build": "skylane 0.1.0 (gcc ...)",
//   "interrupted": false, "checksum": "0x0123456789abcdef",
//   "ticks": 18000, "dt_s": 0.1, "sim_time_s": 1800, "wall_s": 12.3, "real_time_factor": 146.3,
//   "counts": {"flights": .., "planned": .., "unplanned": {"unreachable": 2, ...}, "landed": ..,
//              "crashed": .., "aborted": .., "aborted_by_reason": {"timeout": 3, ...},
//              "still_waiting": .., "collisions": .., "building_collisions": ..,
//              "uav_collisions": .., "ground_collisions": .., "obstacle_collisions": ..,
//              "conflicts": .., "los": ..,
//              "severe_los": .., "zone_intrusions": .., "buffer_intrusions": ..},
//   "flights": {"planned_length_m": .., "flown_length_m": .., "mean_flight_time_s": ..,
//               "mean_delay_s": .., "max_delay_s": .., "avoidance_time_s": ..},
//   "events": [{"type": "collision-building", "start_s": .., "end_s": .., "a": 3, "b": 17,
//               "min_h_m": .., "min_v_m": .., "phase_a": "cruise", "phase_b": "",
//               "where_m": [e, n, u]}, ...],
//   "target_landings": [{"id": 4, "target": "van-1", "landed": true, "t_s": 131.4,
//                        "miss_m": 0.62, "replans": 7}, ...]   (only with moving targets)
// }
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"

namespace skylane::sim {

class Simulation;
struct RunOutcome;

// A flight bound for a moving destination (scenario `targets`): its landing on the target.
struct TargetLanding {
  std::uint32_t id = 0;  // flight id
  std::string target;    // the target's id
  bool landed = false;   // LANDED (within the acceptance radius of the moving target)
  double t_s = -1;       // touchdown time (s); < 0 not landed
  double miss_m = -1;    // horizontal distance from the target at touchdown (m); < 0 not landed
  std::uint32_t replans = 0;  // routes replanned towards the target's predicted position
};

struct ReportEvent {
  std::string type;  // "collision-building", "collision-uav", "collision-ground", "conflict",
                     // "los", "zone-intrusion", "buffer-intrusion", ...
  double start_s = 0;
  double end_s = 0;
  std::uint32_t a = 0;
  std::uint32_t b = 0;  // the other UAV, building or zone index (meaning given by type)
  double min_h_m = 0;   // minimum horizontal / vertical distance (pair events)
  double min_v_m = 0;
  std::string phase_a;
  std::string phase_b;
  Eigen::Vector3d where_m{0, 0, 0};
};

struct RunReport {
  std::string scenario;
  std::uint64_t seed = 0;
  std::string build;
  bool interrupted = false;
  std::uint64_t checksum = 0;
  std::int64_t ticks = 0;
  double dt_s = 0;
  double sim_time_s = 0;
  double wall_s = 0;
  double real_time_factor = 0;  // sim time / wall time

  std::uint64_t flights = 0;                       // flights registered in the simulation
  std::uint64_t planned = 0;                       // of the intents, those the planner gave a route
  std::map<std::string, std::uint64_t> unplanned;  // planner status name -> count
  std::uint64_t landed = 0, crashed = 0, aborted = 0, still_waiting = 0;
  std::map<std::string, std::uint64_t> aborted_by_reason;
  std::uint64_t collisions = 0, building_collisions = 0, uav_collisions = 0, ground_collisions = 0;
  std::uint64_t obstacle_collisions = 0;  // with a declared moving obstacle
  // Filled by the traffic layer / safety monitor (the engine does not compute these).
  std::uint64_t conflicts = 0, los = 0, severe_los = 0, zone_intrusions = 0, buffer_intrusions = 0;

  double planned_length_m = 0;    // sum over flights that departed
  double flown_length_m = 0;      // sum over flights that departed
  double mean_flight_time_s = 0;  // over landed flights
  double mean_delay_s = 0;        // over landed flights: flight time - nominal time of the route
  double max_delay_s = 0;
  double avoidance_time_s = 0;  // total time spent AVOIDING

  std::vector<ReportEvent> events;  // collisions first (by time), then whatever callers append
  std::vector<TargetLanding> target_landings;  // by flight id; empty without moving targets
};

// Everything the engine knows: counts, collisions as events, flight statistics, checksum, time.
// `planned` defaults to the number of flights; callers add the planner's failures and the traffic
// counters and events afterwards.
RunReport make_report(const Simulation& sim, const RunOutcome& outcome, const std::string& scenario,
                      std::uint64_t seed);

// The checksum as the report writes it: "0x" and 16 lower-case hex digits.
std::string checksum_hex(std::uint64_t checksum);

std::string to_json(const RunReport& report);  // pretty-printed, 2 spaces, trailing newline
Result<RunReport> parse_report(const std::string& json_text);

// Writes atomically; returns the final path or an error naming the file and the failing step.
Result<std::filesystem::path> write_report_atomic(const std::filesystem::path& file,
                                                  const RunReport& report);

// The same for any text (golden files, sweep tables): FILE.tmp, fsync, rename, fsync the folder.
Result<std::filesystem::path> write_text_atomic(const std::filesystem::path& file,
                                                const std::string& text);

}  // namespace skylane::sim
