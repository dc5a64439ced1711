// `skylane replay-telemetry TRACK.csv --uav-id N [--speedup X] [--domain D]`: plays a recorded
// track (telemetry_track.hpp) on skylane/telemetry as an external drone would, one fix at a time
// with the recorded spacing divided by --speedup (0: as fast as possible). Exit 0 when all fixes
// were sent and acknowledged, 1 when not acknowledged in time, 2 on a bad file or argument, or when
// no server subscribes within --timeout.
#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <thread>

#include "command.hpp"
#include "dds_cli.hpp"
#include "skylane/sim/dds_bridge.hpp"
#include "skylane/sim/telemetry_track.hpp"

namespace {

struct ReplayArgs {
  std::string file;
  std::uint32_t uav_id = 0;
  double speedup = 1;
  double timeout_s = 10;
  skylane::cli::DdsCliOptions dds;
};

int run(const ReplayArgs& a) {
  using namespace skylane;
  auto track = sim::load_telemetry_csv(a.file, a.uav_id);
  if (!track) {
    std::cerr << "skylane replay-telemetry: " << track.error() << "\n";
    return cli::kExitBadInput;
  }
  auto bridge = sim::DdsBridge::open(a.dds.bridge_options({sim::Topic::kTelemetry}, {}));
  if (!bridge) {
    std::cerr << "skylane replay-telemetry: " << bridge.error() << "\n";
    return cli::kExitBadInput;
  }
  auto& b = **bridge;
  if (!b.wait_for_match(sim::Topic::kTelemetry, 1, a.timeout_s)) {
    std::cerr << "skylane replay-telemetry: nothing subscribes to skylane/telemetry on domain "
              << a.dds.domain << " within " << a.timeout_s << " s\n";
    return cli::kExitBadInput;
  }
  const auto start = std::chrono::steady_clock::now();
  const double t0 = track->front().time_s;
  for (const auto& fix : *track) {
    if (a.speedup > 0) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>((fix.time_s - t0) / a.speedup)));
    }
    if (!b.publish(fix)) {
      std::cerr << "skylane replay-telemetry: " << b.last_error() << "\n";
      return cli::kExitBadInput;
    }
  }
  std::cerr << "skylane replay-telemetry: sent " << track->size() << " fixes for UAV " << a.uav_id
            << "\n";
  // Stay until the subscriber acknowledged everything (reliable), bounded by the timeout.
  if (!b.wait_for_acks(sim::Topic::kTelemetry, a.timeout_s)) {
    std::cerr << "skylane replay-telemetry: not all fixes were acknowledged within " << a.timeout_s
              << " s\n";
    return cli::kExitFailed;
  }
  return cli::kExitOk;
}

std::function<int()> setup(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  auto* sub = app.add_subcommand("replay-telemetry",
                                 "play a recorded drone track (CSV) on skylane/telemetry");
  sub->add_option("track", args->file, "CSV: time_s,lat_deg,lon_deg,alt_m[,azimuth_deg,...]")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--uav-id", args->uav_id, "the external UAV's id (from its spawn reply)")
      ->required();
  sub->add_option("--speedup", args->speedup, "replay speed factor, 0: as fast as possible")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--timeout", args->timeout_s, "seconds to wait for a subscriber")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  skylane::cli::add_dds_options(sub, args->dds);
  return [args] { return run(*args); };
}

}  // namespace

SKYLANE_COMMAND("replay-telemetry", 52, setup);
