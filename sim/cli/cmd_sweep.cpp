// `skylane sweep SCENARIO --set KEY=V1,V2,... [--set ...] [--seeds N] [--seed-base S] [--jobs K]
// [--out FILE.csv] [--markdown FILE]`: the cross product of the settings over N seeds, in
// parallel; one CSV row per run and a summary (mean ± standard deviation per setting).
// Exit 0 every run completed, 1 some run failed, 2 bad input.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/run_pipeline.hpp"
#include "skylane/sim/sweep.hpp"

namespace {

struct Options {
  std::string scenario;
  std::vector<std::string> sets;
  int seeds = 1;
  std::uint64_t seed_base = 0;
  int jobs = 0;
  std::string out;
  std::string markdown;
};

std::function<int()> setup(CLI::App& app) {
  auto opts = std::make_shared<Options>();
  auto* sub = app.add_subcommand(
      "sweep",
      "run a scenario over the cross product of settings and N seeds, in parallel; one CSV "
      "row per run, a summary of mean and standard deviation per setting");
  sub->add_option("scenario", opts->scenario, "scenario YAML file")->required();
  sub->add_option("--set", opts->sets,
                  "KEY=V1,V2,...: a dotted scenario key and its values (YAML; commas inside "
                  "brackets stay), e.g. echelon_policy=single,heading (repeatable)");
  sub->add_option("--seeds", opts->seeds,
                  "runs per combination, seeds base, base+1, ...; seed N is exactly `run --seed "
                  "N` (fleet and GPS streams from N, the city as the scenario has it)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  auto* base =
      sub->add_option("--seed-base", opts->seed_base, "first seed (default: the scenario's seed)");
  sub->add_option("--jobs,-j", opts->jobs, "parallel runs (0 = one per core)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--out", opts->out, "write the per-run CSV to FILE (default: stdout)");
  sub->add_option("--markdown", opts->markdown, "also write the summary as Markdown to FILE");
  return [opts, base] {
    skylane::sim::SweepOptions so;
    so.scenario = opts->scenario;
    so.seeds = opts->seeds;
    so.jobs = opts->jobs;
    if (base->count()) so.seed_base = opts->seed_base;
    for (const auto& s : opts->sets) {
      auto axis = skylane::sim::parse_sweep_axis(s);
      if (!axis) {
        std::cerr << "error: " << axis.error() << "\n";
        return skylane::cli::kExitBadInput;
      }
      so.axes.push_back(std::move(*axis));
    }
    auto runs = skylane::sim::run_sweep(so, skylane::sim::run_scenario);
    if (!runs) {
      std::cerr << runs.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    const std::string csv = skylane::sim::sweep_csv(so.axes, *runs);
    if (opts->out.empty()) {
      std::cout << csv;
    } else {
      auto w = skylane::sim::write_text_atomic(opts->out, csv);
      if (!w) {
        std::cerr << "error: " << w.error() << "\n";
        return skylane::cli::kExitFailed;
      }
    }
    const auto summary = skylane::sim::summarise_sweep(*runs);
    // The summary goes to stderr when the CSV takes stdout.
    (opts->out.empty() ? std::cerr : std::cout)
        << skylane::sim::sweep_summary_text(so.axes, summary);
    if (!opts->markdown.empty()) {
      auto w = skylane::sim::write_text_atomic(
          opts->markdown, skylane::sim::sweep_summary_markdown(so.axes, summary));
      if (!w) {
        std::cerr << "error: " << w.error() << "\n";
        return skylane::cli::kExitFailed;
      }
    }
    bool all_ok = true;
    for (const auto& r : *runs) {
      if (r.report) continue;
      all_ok = false;
      std::cerr << "RUN FAILED";
      for (const auto& [k, v] : r.settings) std::cerr << " " << k << "=" << v;
      std::cerr << " seed " << r.seed << ": " << r.error << "\n";
    }
    return all_ok ? skylane::cli::kExitOk : skylane::cli::kExitFailed;
  };
}

}  // namespace

SKYLANE_COMMAND("sweep", 41, setup);
