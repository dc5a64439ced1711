// `skylane regress [DIR] [--update] [--jobs K] [--only NAME] [--markdown FILE]`: run every
// scenario of DIR that has a golden file DIR/golden/NAME.json, compare its figures and check the
// invariants. Exit 0 all match, 1 a mismatch, a failed invariant or a failed run, 2 bad input.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "skylane/sim/regress.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/run_pipeline.hpp"

namespace {

struct Options {
  std::string dir = "scenarios";
  bool update = false;
  int jobs = 0;
  std::vector<std::string> only;
  std::string markdown;
};

std::function<int()> setup(CLI::App& app) {
  auto opts = std::make_shared<Options>();
  auto* sub = app.add_subcommand(
      "regress",
      "run the scenarios that have golden files (DIR/golden/NAME.json), compare flights, "
      "conflicts, LoS, collisions, intrusions, mean flight time and checksum; check the "
      "invariants (exit 1 on any difference)");
  sub->add_option("dir", opts->dir, "folder of scenarios")->capture_default_str();
  sub->add_flag("--update", opts->update,
                "rewrite the golden files with this run's figures (atomically) and print what "
                "changed; with --only NAME also creates DIR/golden/NAME.json");
  sub->add_option("--jobs,-j", opts->jobs, "parallel runs (0 = one per core)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--only", opts->only,
                  "run only this golden (or scenario: all its variants); repeatable");
  sub->add_option("--markdown", opts->markdown, "also write the table as Markdown to FILE");
  return [opts] {
    skylane::sim::RegressOptions ro;
    ro.dir = opts->dir;
    ro.update = opts->update;
    ro.jobs = opts->jobs;
    ro.only = opts->only;
    auto result = skylane::sim::run_regress(ro, skylane::sim::run_scenario);
    if (!result) {
      std::cerr << "error: " << result.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    if (result->runs.empty()) {
      std::cerr << "error: " << opts->dir << ": no golden files in " << opts->dir
                << "/golden (create one with --update --only NAME)\n";
      return skylane::cli::kExitBadInput;
    }
    for (const auto& r : result->runs) {
      if (r.report) {
        std::fprintf(stderr, "%s: %.1f s\n", r.name.c_str(), r.wall_s);
      } else {
        std::cerr << "RUN FAILED " << r.name << ": " << r.error << "\n";
      }
    }
    std::cout << skylane::sim::figure_table_text(result->rows, result->invariants);
    for (const auto& line : result->updated) std::cout << "updated " << line << "\n";
    if (!opts->markdown.empty()) {
      auto w = skylane::sim::write_text_atomic(
          opts->markdown, skylane::sim::figure_table_markdown(result->rows, result->invariants));
      if (!w) {
        std::cerr << "error: " << w.error() << "\n";
        return skylane::cli::kExitFailed;
      }
    }
    return result->passed() ? skylane::cli::kExitOk : skylane::cli::kExitFailed;
  };
}

}  // namespace

SKYLANE_COMMAND("regress", 40, setup);
