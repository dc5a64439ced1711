// `skylane serve SCENARIO [--realtime | --fast] [--rate R] [--domain D] [--dds-interface NAME]
// [--report FILE]`: the scenario's airspace served over DDS until a shutdown command or
// SIGINT / SIGTERM; flights come in by spawn command (docs/dds.md).
#include <CLI/CLI.hpp>
#include <iostream>
#include <memory>

#include "command.hpp"
#include "dds_cli.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/sim/server.hpp"
#include "skylane/sim/signals.hpp"

namespace {

struct ServeArgs {
  std::string file;
  bool fast = false;
  bool realtime = false;
  double rate = 1.0;
  std::string report;
  double telemetry_timeout_s = 5.0;
  double deviation_m = 10.0;
  skylane::cli::DdsCliOptions dds;
};

std::function<int()> setup(CLI::App& app) {
  auto a = std::make_shared<ServeArgs>();
  auto* sub = app.add_subcommand(
      "serve", "run a scenario as a DDS server steered by commands, until shutdown or Ctrl-C");
  sub->add_option("scenario", a->file, "scenario YAML file")->required();
  auto* rt = sub->add_flag("--realtime", a->realtime, "pace ticks to wall time x rate (default)");
  sub->add_flag("--fast", a->fast, "step as fast as possible")->excludes(rt);
  sub->add_option("--rate", a->rate, "target real-time factor with --realtime")
      ->check(CLI::Range(1e-3, 1000.0))
      ->capture_default_str();
  sub->add_option("--report", a->report, "report file (default: the scenario's outputs.report)");
  sub->add_option("--telemetry-timeout", a->telemetry_timeout_s,
                  "wall seconds without telemetry before an external UAV is LOST")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--deviation", a->deviation_m,
                  "cross-track metres of an external UAV off its route that trigger a replan")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  skylane::cli::add_dds_options(sub, a->dds);
  return [a, sub] {
    auto sc = skylane::sim::load_scenario(a->file);
    if (!sc) {
      std::cerr << sc.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    skylane::sim::ServeOptions o;
    o.realtime = !a->fast;
    o.rate = a->rate;
    o.domain = sub->count("--domain") > 0 ? a->dds.domain : sc->dds.domain;
    o.interface = a->dds.interface.empty() ? sc->dds.interface : a->dds.interface;
    o.partition = a->dds.partition;
    o.report = a->report;
    o.telemetry_timeout_s = a->telemetry_timeout_s;
    o.deviation_m = a->deviation_m;
    skylane::sim::install_stop_handler();
    o.stop = &skylane::sim::stop_flag();
    std::cerr << "skylane serve: " << sc->name << " on DDS domain " << o.domain
              << (o.realtime ? ", real time" : ", as fast as possible") << std::endl;
    auto result = skylane::sim::serve(*sc, o);
    skylane::sim::restore_default_signals();
    if (!result) {
      std::cerr << "skylane serve: " << result.error() << "\n";
      return skylane::cli::kExitFailed;
    }
    std::cerr << "skylane serve: " << result->ticks << " ticks, " << result->accepted
              << " commands accepted, " << result->rejected << " rejected; report "
              << result->report.string() << std::endl;
    return result->shutdown ? skylane::cli::kExitOk : skylane::sim::interrupted_exit_code();
  };
}

}  // namespace

SKYLANE_COMMAND("serve", 45, setup);
