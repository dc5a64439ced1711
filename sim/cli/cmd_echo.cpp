// `skylane echo TOPIC [--count N] [--timeout S] [--domain D]`: prints one JSON object per sample
// on stdout, every field, in the manner of `ros2 topic echo`. Exit 0 after N samples (or at the
// timeout when N is 0), 1 when the timeout comes first, 2 on bad arguments or a DDS error,
// 130/143 on SIGINT/SIGTERM.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>

#include "command.hpp"
#include "dds_cli.hpp"
#include "skylane/sim/dds_bridge.hpp"
#include "skylane/sim/message_json.hpp"

namespace {

std::atomic<int> g_signal{0};
void on_signal(int sig) { g_signal = sig; }

struct EchoArgs {
  std::string topic;
  long count = 0;        // 0: unlimited
  double timeout_s = 0;  // 0: none
  skylane::cli::DdsCliOptions dds;
};

// Takes whatever the topic's reader holds and prints it; returns how many samples.
long print_available(skylane::sim::DdsBridge& bridge, skylane::sim::Topic t, long budget) {
  using skylane::sim::Topic;
  long printed = 0;
  auto emit = [&](const auto& samples) {
    for (const auto& s : samples) {
      if (budget > 0 && printed >= budget) break;
      std::cout << skylane::sim::to_json(s).dump() << "\n";
      ++printed;
    }
  };
  switch (t) {
    case Topic::kUavState:
      emit(bridge.take_states());
      break;
    case Topic::kRoute:
      emit(bridge.take_routes());
      break;
    case Topic::kEvent:
      emit(bridge.take_events());
      break;
    case Topic::kZone:
      emit(bridge.take_zones());
      break;
    case Topic::kStatus:
      emit(bridge.take_status());
      break;
    case Topic::kCommand:
      emit(bridge.take_commands());
      break;
    case Topic::kCommandReply:
      emit(bridge.take_replies());
      break;
    case Topic::kTelemetry:
      emit(bridge.take_telemetry());
      break;
  }
  std::cout.flush();
  return printed;
}

int run(const EchoArgs& a) {
  using namespace skylane;
  const auto topic = sim::topic_from_name(a.topic);
  if (!topic) {
    std::cerr << "skylane echo: unknown topic '" << a.topic
              << "' (one of uav_state, route, event, zone, status, command, command_reply, "
                 "telemetry, with or without the skylane/ prefix)\n";
    return cli::kExitBadInput;
  }
  auto bridge = sim::DdsBridge::open(a.dds.bridge_options({}, {*topic}));
  if (!bridge) {
    std::cerr << "skylane echo: " << bridge.error() << "\n";
    return cli::kExitBadInput;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  const auto start = std::chrono::steady_clock::now();
  long received = 0;
  for (;;) {
    if (g_signal != 0) return 128 + g_signal;
    double wait_s = 0.2;  // short slices so signals are seen promptly
    if (a.timeout_s > 0) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (elapsed >= a.timeout_s) {
        if (a.count == 0) return cli::kExitOk;
        std::cerr << "skylane echo: timeout after " << a.timeout_s << " s with " << received
                  << " of " << a.count << " samples on " << sim::topic_name(*topic) << "\n";
        return cli::kExitFailed;
      }
      wait_s = std::min(wait_s, a.timeout_s - elapsed);
    }
    if ((*bridge)->wait_for_data(wait_s)) {
      received += print_available(**bridge, *topic, a.count > 0 ? a.count - received : 0);
      if ((*bridge)->error_count() > 0) {
        std::cerr << "skylane echo: " << (*bridge)->last_error() << "\n";
        return cli::kExitBadInput;
      }
      if (a.count > 0 && received >= a.count) return cli::kExitOk;
    }
  }
}

std::function<int()> setup(CLI::App& app) {
  auto args = std::make_shared<EchoArgs>();
  auto* sub = app.add_subcommand("echo", "print the samples of a skylane DDS topic as JSON lines");
  sub->add_option("topic", args->topic,
                  "uav_state, route, event, zone, status, command, "
                  "command_reply or telemetry")
      ->required();
  sub->add_option("--count", args->count, "exit 0 after this many samples (0: no limit)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--timeout", args->timeout_s,
                  "give up after this many seconds (exit 1; exit 0 when --count is 0)")
      ->check(CLI::NonNegativeNumber);
  skylane::cli::add_dds_options(sub, args->dds);
  return [args] { return run(*args); };
}

}  // namespace

SKYLANE_COMMAND("echo", 50, setup);
