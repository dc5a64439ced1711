// `skylane map SCENARIO --out city.bt`: build the scenario's airspace OctoMap (buildings inflated
// by the UAV radius, no-fly zones by the clearance buffer) and write it as an OctoMap binary
// file (octovis, binvox2bt and the other octomap tools read it). Prints the counts.
// Exit 0 written, 1 the file could not be written, 2 bad scenario.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "command.hpp"
#include "skylane/planner/airspace.hpp"
#include "skylane/sim/scenario.hpp"

namespace {

struct Options {
  std::string file;
  std::string out = "city.bt";
};

std::function<int()> setup(CLI::App& app) {
  auto opts = std::make_shared<Options>();
  auto* sub = app.add_subcommand(
      "map",
      "build the scenario's airspace OctoMap and write it as .bt (prints occupied leaves, "
      "memory, build time)");
  sub->add_option("scenario", opts->file, "scenario YAML file")->required();
  sub->add_option("--out", opts->out, "output OctoMap binary file")->capture_default_str();
  return [opts] {
    auto sc = skylane::sim::load_scenario(opts->file);
    if (!sc) {
      std::cerr << sc.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    auto air = skylane::planner::Airspace::build(sc->airspace);
    if (!air) {
      std::cerr << opts->file << ": " << air.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    const auto written = air->write_bt(opts->out);
    if (!written) {
      std::cerr << "error: " << written.error() << "\n";
      return skylane::cli::kExitFailed;
    }
    const auto st = air->stats();
    const auto& a = sc->airspace;
    char line[256];
    std::snprintf(
        line, sizeof line,
        "map        %s: %zu buildings (+%.2f m), %zu zones (+%.1f m), resolution %.2f m\n",
        opts->out.c_str(), a.buildings.size(), a.uav_radius_m, a.zones.size(), a.zone_buffer_m,
        a.resolution_m);
    std::cout << line;
    std::snprintf(line, sizeof line,
                  "octree     %zu occupied leaves, %zu nodes, %.1f MiB, built in %.3f s\n",
                  st.occupied_leaves, st.tree_nodes,
                  static_cast<double>(st.memory_bytes) / (1024.0 * 1024.0), st.build_time_s);
    std::cout << line;
    return skylane::cli::kExitOk;
  };
}

}  // namespace

SKYLANE_COMMAND("map", 30, setup);
