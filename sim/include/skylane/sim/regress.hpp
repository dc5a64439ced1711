#pragma once
// `skylane regress`: run the shipped scenarios and compare their figures with golden files.
//
// A golden file `DIR/golden/NAME.json` pins one run (layout, keys in this order):
// {
//   "scenario": "policies.yaml",                  // optional; default NAME.yaml, relative to DIR
//   "overrides": ["echelon_policy=single"],       // optional; --set KEY=VALUE applied on load
//   "tolerance": {"mean_flight_time_s": 0.05},    // optional; absolute, non-integer figures only
//   "figures": {"planned": 50, ..., "mean_flight_time_s": 97.3, "checksum": "0x..."}
// }
// A file with no "figures" is a variant waiting for its first `--update`. Golden figures are
// regression baselines (what this build did), not truth; the truth checks are the invariants
// (check_invariants), judged on every run whatever the golden says.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/run_pipeline.hpp"
#include "skylane/sim/scenario.hpp"

namespace skylane::sim {

// One whole run; the CLI passes run_scenario, kept as a parameter so this logic does not pin the
// pipeline.
using ScenarioRunner = std::function<Result<RunReport>(const Scenario&, const RunOptions&)>;

// The compared figures, in table order. Counts are integers compared exactly;
// mean_flight_time_s is the only real figure (tolerance allowed); checksum is a hex string.
struct Figures {
  std::map<std::string, double> values;  // name -> value, names from figure_names()
  std::string checksum;                  // "0x%016x"
};
const std::vector<std::string>& figure_names();  // without "checksum" (always compared last)
bool is_integer_figure(const std::string& name);
Figures figures_of(const RunReport& report);

struct Golden {
  std::filesystem::path file;               // DIR/golden/NAME.json
  std::string name;                         // NAME (the file's stem)
  std::filesystem::path scenario;           // as written (relative to DIR), default NAME.yaml
  std::vector<std::string> overrides;       // "KEY=VALUE", applied in order
  std::map<std::string, double> tolerance;  // figure -> absolute tolerance (>= 0)
  // Invariants known to fail on this scenario, by the rule's first word (e.g.
  // "building_collisions"), each with the reason and the issue that tracks it. A known violation
  // is printed as such and does not fail the run; any other violation does; a known one that
  // holds again is reported so it can be removed.
  std::map<std::string, std::string> known_violations;
  std::optional<Figures> figures;  // absent: not generated yet
};

// Parses a golden file's text; errors name `file` and the key. Unknown figure names, a tolerance
// on an integer figure or a negative tolerance are errors.
Result<Golden> parse_golden(const std::string& json_text, const std::filesystem::path& file);
std::string golden_to_json(const Golden& golden);  // the layout above, 2 spaces, trailing newline

// One table row: figure of one scenario, golden vs now.
struct FigureRow {
  std::string scenario;
  std::string figure;
  std::string golden;  // "-" when the golden has no figures yet
  std::string now;
  std::string difference;  // now - golden ("0", "+3", "-0.25", "differs" for the checksum)
  bool ok = true;
};

// Golden vs now for every figure; a real figure matches within the golden's tolerance (0 when
// absent: runs are deterministic), integers and the checksum must be equal.
std::vector<FigureRow> compare_figures(const std::string& scenario, const Figures& golden,
                                       const Figures& now,
                                       const std::map<std::string, double>& tolerance);

struct InvariantCheck {
  std::string scenario;
  std::string rule;    // "zone_intrusions == 0", ...
  std::string detail;  // the numbers that were checked
  bool ok = true;
  std::string known;  // non-empty: a known violation listed in the golden file (its reason)
  bool failing() const { return !ok && known.empty(); }
};

// The truth checks on one report:
//  - zone_intrusions == 0; building_collisions == 0
//  - every flight accounted for: intents = planned + unplanned (none dropped silently), where
//    intents is the scenario's fleet.count; airborne = planned - landed - aborted - crashed -
//    still_waiting is >= 0 (planned = landed + aborted + crashed + airborne + still waiting);
//  - the collision events listed match the collision counters.
std::vector<InvariantCheck> check_invariants(const std::string& scenario, const RunReport& report,
                                             std::uint64_t intents);

// Tables: fixed-width text for a terminal, GitHub Markdown for a pull request. Invariants that
// failed are listed after the figures; a summary line ends the text table.
std::string figure_table_text(const std::vector<FigureRow>& rows,
                              const std::vector<InvariantCheck>& invariants);
std::string figure_table_markdown(const std::vector<FigureRow>& rows,
                                  const std::vector<InvariantCheck>& invariants);

struct RegressOptions {
  std::filesystem::path dir = "scenarios";
  std::vector<std::string> only;  // golden names (or scenario stems) to run; empty = all
  bool update = false;            // rewrite golden files with this run's figures
  int jobs = 0;                   // parallel runs; 0 = one per hardware thread
};

struct ScenarioOutcome {
  std::string name;
  std::optional<RunReport> report;  // absent: load or run failed (see error)
  std::string error;
  double wall_s = 0;
};

struct RegressResult {
  std::vector<ScenarioOutcome> runs;  // by golden name
  std::vector<FigureRow> rows;
  std::vector<InvariantCheck> invariants;
  std::vector<std::string> updated;  // --update: one line per golden file written / changed
  bool passed() const;               // every row ok, every invariant ok, no run error
};

// Finds DIR/golden/*.json (by name), filtered by `only`: a golden's name, or a scenario's stem
// (all its variants). With `update`, an `only` NAME that has no golden of its own but a scenario
// DIR/NAME.yaml also gets a fresh DIR/golden/NAME.json. Errors: DIR missing, a
// golden file unreadable or invalid, an `only` name matching nothing.
Result<std::vector<Golden>> find_goldens(const RegressOptions& options);

// Loads and runs every golden's scenario (overrides applied; each run plans on one thread so the
// jobs do not oversubscribe), compares, checks invariants and with `update` rewrites the golden
// files atomically (keeping scenario, overrides and tolerance). Bad scenarios are run errors.
Result<RegressResult> run_regress(const RegressOptions& options, const ScenarioRunner& runner);

}  // namespace skylane::sim
