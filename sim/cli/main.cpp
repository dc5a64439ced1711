// skylane: headless multi-UAV traffic simulation server. Subcommands register themselves
// (command.hpp); this file only parses the global options and dispatches.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <map>

#include "command.hpp"

namespace skylane::cli {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}
}  // namespace skylane::cli

int main(int argc, char** argv) {
  using namespace skylane::cli;
  CLI::App app{
      "skylane: headless multi-UAV traffic simulation server (A* over OctoMap, Bullet "
      "dynamics, conflict detection, circular avoidance, Cyclone DDS)",
      "skylane"};
  app.set_version_flag("--version", std::string("skylane ") + SKYLANE_VERSION);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "log level: trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.require_subcommand(1);
  app.fallthrough();

  auto& cmds = registry();
  std::sort(cmds.begin(), cmds.end(), [](const Command& a, const Command& b) {
    return a.order != b.order ? a.order < b.order : a.name < b.name;
  });
  std::map<const CLI::App*, std::function<int()>> runners;
  for (auto& c : cmds) {
    // Each setup adds its own subcommand; find it by name to map the runner.
    auto run = c.setup(app);
    runners[app.get_subcommand(c.name)] = std::move(run);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : kExitBadInput;
  }

  // Logs go to stderr so stdout stays the command's data.
  auto logger = spdlog::stderr_color_mt("skylane");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::flush_on(spdlog::level::warn);

  int rc = kExitFailed;
  for (auto* sub : app.get_subcommands()) {
    auto it = runners.find(sub);
    if (it != runners.end()) rc = it->second();
  }
  spdlog::shutdown();
  return rc;
}
