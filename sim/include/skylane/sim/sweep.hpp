#pragma once
// `skylane sweep`: the experiment runner. The cross product of settings (dotted scenario keys,
// applied as loader overrides) over N seeds, run in parallel, one CSV row per run and a summary
// of mean and standard deviation per setting.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"
#include "skylane/sim/regress.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/scenario.hpp"

namespace skylane::sim {

// One --set KEY=V1,V2,...: the values are split at commas outside brackets, braces and quotes,
// so YAML lists stay whole (`echelons=[[60, 90]],[[60, 75], [75, 90]]` is two values).
struct SweepAxis {
  std::string key;
  std::vector<std::string> values;
};
Result<SweepAxis> parse_sweep_axis(const std::string& set);

// Every combination of one value per axis, the first axis varying slowest (as nested loops in
// --set order); no axes give one empty combination.
std::vector<Overrides> cross_product(const std::vector<SweepAxis>& axes);

struct SweepOptions {
  std::filesystem::path scenario;
  std::vector<SweepAxis> axes;
  // Runs per combination, seeds base, base+1, ...; each run gets RunOptions::seed (what
  // `run --seed` sets: fleet and GPS streams from it, the scenario's city unchanged).
  int seeds = 1;
  std::optional<std::uint64_t> seed_base;  // default: the scenario's own seed
  int jobs = 0;                            // parallel runs; 0 = one per hardware thread
};

struct SweepRun {
  Overrides settings;  // one value per axis, in axis order
  std::uint64_t seed = 0;
  std::optional<RunReport> report;  // absent: the run failed (see error)
  std::string error;
  double wall_s = 0;  // load + run, measured here
};

// Runs combination x seed, combination-major, seeds inner. Every combination is loaded once
// before anything runs, so a bad key or value fails fast (the loader's message, naming the
// override). A `seed` axis is refused (use seeds / seed_base). Each run plans on one thread.
Result<std::vector<SweepRun>> run_sweep(const SweepOptions& options, const ScenarioRunner& runner);

// One header line and one row per run: the axis keys, seed, status, every count of the report,
// the flight statistics (lengths, mean flight time, mean and max delay, avoidance time),
// checksum, sim time and wall time. Fields holding commas or quotes are quoted (RFC 4180).
std::string sweep_csv(const std::vector<SweepAxis>& axes, const std::vector<SweepRun>& runs);

// Per combination (in run order): runs that succeeded, and mean ± sample standard deviation over
// the seeds of landed, conflicts, los, severe_los, collisions, mean_flight_time_s, mean_delay_s
// and wall_s.
struct SweepSummaryRow {
  Overrides settings;
  int runs = 0;
  int failed = 0;
  std::vector<double> mean;  // per summary_metric_names()
  std::vector<double> sd;    // 0 when fewer than two runs
};
const std::vector<std::string>& summary_metric_names();
std::vector<SweepSummaryRow> summarise_sweep(const std::vector<SweepRun>& runs);
std::string sweep_summary_text(const std::vector<SweepAxis>& axes,
                               const std::vector<SweepSummaryRow>& rows);
std::string sweep_summary_markdown(const std::vector<SweepAxis>& axes,
                                   const std::vector<SweepSummaryRow>& rows);

}  // namespace skylane::sim
