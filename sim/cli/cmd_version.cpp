// `skylane version`: the build string recorded in reports.
#include <CLI/CLI.hpp>
#include <iostream>

#include "command.hpp"
#include "skylane/sim/build_info.hpp"

namespace {
std::function<int()> setup(CLI::App& app) {
  app.add_subcommand("version", "print the build (version and compiler) and exit");
  return [] {
    std::cout << skylane::sim::build_info() << "\n";
    return skylane::cli::kExitOk;
  };
}
}  // namespace

SKYLANE_COMMAND("version", 100, setup);
