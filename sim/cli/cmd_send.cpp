// `skylane send KIND ...`: sends one command to a running server, waits for its reply and prints
// it as one JSON line. Exit 0 accepted, 1 rejected, 2 bad arguments / no server / no reply in
// time. The command is checked locally first (the server checks again); --no-check sends it as
// given, to see the server's own answer.
//
//   skylane send spawn --from 48.85,2.35 --to 48.86,2.36 [--departure S] [--echelon E]
//                      [--speed V] [--external] [--uav-id N]
//   skylane send cancel UAV_ID
//   skylane send zone-add ZONE_ID (--polygon "LAT,LON;LAT,LON;..." | --circle LAT,LON,RADIUS_M)
//                      [--floor M] [--ceiling M] [--buffer M] [--window START_S,END_S]
//   skylane send zone-remove ZONE_ID
//   skylane send pause | resume | shutdown
//   skylane send step N
//   skylane send rate FACTOR
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <random>
#include <sstream>
#include <thread>

#include "command.hpp"
#include "dds_cli.hpp"
#include "skylane/sim/command_validation.hpp"
#include "skylane/sim/dds_bridge.hpp"
#include "skylane/sim/message_json.hpp"

namespace {

using skylane::sim::msg::CommandKind;
using skylane::sim::msg::CommandMsg;

struct SendArgs {
  CommandMsg cmd;
  std::string from, to, polygon, circle, window;
  double timeout_s = 5;
  bool no_check = false;
  skylane::cli::DdsCliOptions dds;
};

// Splits "a,b,c" into numbers; false when a part is not a number or the count differs.
bool parse_numbers(const std::string& text, char sep, std::size_t count, std::vector<double>& out) {
  out.clear();
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, sep)) {
    std::size_t used = 0;
    try {
      out.push_back(std::stod(part, &used));
    } catch (const std::exception&) {
      return false;
    }
    while (used < part.size() && part[used] == ' ') ++used;
    if (used != part.size()) return false;
  }
  return count == 0 || out.size() == count;
}

// Fills the command's payload from the textual options; an error message or empty.
std::string build(SendArgs& a) {
  auto& c = a.cmd;
  std::vector<double> v;
  if (c.kind == CommandKind::kSpawn) {
    if (!parse_numbers(a.from, ',', 2, v))
      return "--from must be LAT,LON in degrees, got '" + a.from + "'";
    c.origin_lat_deg = v[0];
    c.origin_lon_deg = v[1];
    if (!parse_numbers(a.to, ',', 2, v))
      return "--to must be LAT,LON in degrees, got '" + a.to + "'";
    c.dest_lat_deg = v[0];
    c.dest_lon_deg = v[1];
  }
  if (c.kind == CommandKind::kZoneAdd) {
    auto& z = c.zone;
    if (a.polygon.empty() == a.circle.empty())
      return "zone-add needs exactly one of --polygon or --circle";
    if (!a.polygon.empty()) {
      z.shape = skylane::sim::msg::ZoneShape::kPolygon;
      std::stringstream ss(a.polygon);
      std::string pt;
      while (std::getline(ss, pt, ';')) {
        if (!parse_numbers(pt, ',', 2, v)) return "--polygon vertex '" + pt + "' is not LAT,LON";
        z.vertices.push_back({v[0], v[1]});
      }
    } else {
      z.shape = skylane::sim::msg::ZoneShape::kCircle;
      if (!parse_numbers(a.circle, ',', 3, v))
        return "--circle must be LAT,LON,RADIUS_M, got '" + a.circle + "'";
      z.center_lat_deg = v[0];
      z.center_lon_deg = v[1];
      z.radius_m = v[2];
    }
    if (!a.window.empty()) {
      if (!parse_numbers(a.window, ',', 2, v))
        return "--window must be START_S,END_S, got '" + a.window + "'";
      z.has_window = true;
      z.start_s = v[0];
      z.end_s = v[1];
    }
  }
  return "";
}

int run(SendArgs& a) {
  using namespace skylane;
  if (const std::string e = build(a); !e.empty()) {
    std::cerr << "skylane send " << sim::msg::command_kind_name(a.cmd.kind) << ": " << e << "\n";
    return cli::kExitBadInput;
  }
  auto& c = a.cmd;
  if (c.client.empty()) c.client = "skylane-send-" + std::to_string(::getpid());
  // Unique enough per sender: the reply is matched on (client, request_id).
  c.request_id =
      std::random_device{}() ^ (static_cast<std::uint64_t>(std::random_device{}()) << 32);
  if (!a.no_check) {
    if (auto p = sim::command_problem(c)) {
      std::cerr << "skylane send: " << *p << "\n";
      return cli::kExitBadInput;
    }
  }
  const auto client = sim::DdsOptions::client(a.dds.domain);
  auto bridge = sim::DdsBridge::open(a.dds.bridge_options(client.writers, client.readers));
  if (!bridge) {
    std::cerr << "skylane send: " << bridge.error() << "\n";
    return cli::kExitBadInput;
  }
  auto& b = **bridge;
  const auto start = std::chrono::steady_clock::now();
  auto remaining = [&] {
    return a.timeout_s -
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  if (!b.wait_for_match(sim::Topic::kCommand, 1, remaining()) ||
      !b.wait_for_match(sim::Topic::kCommandReply, 1, std::max(0.0, remaining()))) {
    std::cerr << "skylane send: no skylane server on DDS domain " << a.dds.domain << " within "
              << a.timeout_s
              << " s (nothing reads skylane/command or writes skylane/command_reply)\n";
    return cli::kExitBadInput;
  }
  // Discovery completes on both sides at slightly different moments; a short grace lets the
  // server's reader learn of this writer so the (volatile) command is not sent before it listens.
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  if (!b.send(c)) {
    std::cerr << "skylane send: " << b.last_error() << "\n";
    return cli::kExitBadInput;
  }
  while (remaining() > 0) {
    if (!b.wait_for_data(std::min(0.2, remaining()))) continue;
    for (const auto& r : b.take_replies()) {
      if (r.request_id != c.request_id || r.client != c.client) continue;  // someone else's
      std::cout << sim::to_json(r).dump() << std::endl;
      return r.accepted ? cli::kExitOk : cli::kExitFailed;
    }
  }
  std::cerr << "skylane send: no reply to request " << c.request_id << " within " << a.timeout_s
            << " s\n";
  return cli::kExitBadInput;
}

std::function<int()> setup(CLI::App& app) {
  auto args = std::make_shared<SendArgs>();
  auto* send =
      app.add_subcommand("send", "send one command to a running server and print its reply");
  send->require_subcommand(1);
  send->add_option("--timeout", args->timeout_s, "seconds to wait for the server and its reply")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  send->add_option("--client", args->cmd.client, "sender name echoed by the reply");
  send->add_flag("--no-check", args->no_check, "send without the local well-formedness check");
  skylane::cli::add_dds_options(send, args->dds);
  send->fallthrough();

  auto kind = [args](CommandKind k) { return [args, k] { args->cmd.kind = k; }; };
  auto* spawn = send->add_subcommand("spawn", "spawn a flight");
  spawn->add_option("--from", args->from, "origin LAT,LON (degrees)")->required();
  spawn->add_option("--to", args->to, "destination LAT,LON (degrees)")->required();
  spawn->add_option("--departure", args->cmd.departure_s,
                    "departure sim time (s); default: next tick");
  spawn->add_option("--echelon", args->cmd.echelon, "echelon index; default: the server's policy");
  spawn->add_option("--speed", args->cmd.speed_mps, "cruise speed (m/s); default: the fleet's");
  spawn->add_option("--uav-id", args->cmd.uav_id, "requested UAV id (0: the server picks)");
  spawn->add_flag("--external", args->cmd.external, "a real drone that will report telemetry");
  spawn->callback(kind(CommandKind::kSpawn));

  auto* cancel = send->add_subcommand("cancel", "cancel a flight");
  cancel->add_option("uav_id", args->cmd.uav_id, "the flight's UAV id")->required();
  cancel->callback(kind(CommandKind::kCancel));

  auto* zadd = send->add_subcommand("zone-add", "add a no-fly zone");
  zadd->add_option("zone_id", args->cmd.zone.zone_id, "the zone's id")->required();
  zadd->add_option("--polygon", args->polygon, "vertices \"LAT,LON;LAT,LON;...\" (degrees)");
  zadd->add_option("--circle", args->circle, "\"LAT,LON,RADIUS_M\"");
  args->cmd.zone.ceiling_m = 10000;
  args->cmd.zone.buffer_m = 20;  // the scenario's default zone buffer
  zadd->add_option("--floor", args->cmd.zone.floor_m, "floor above ground (m)")
      ->capture_default_str();
  zadd->add_option("--ceiling", args->cmd.zone.ceiling_m, "ceiling above ground (m)")
      ->capture_default_str();
  zadd->add_option("--buffer", args->cmd.zone.buffer_m, "horizontal clearance (m)")
      ->capture_default_str();
  zadd->add_option("--window", args->window, "active window \"START_S,END_S\" (default: always)");
  zadd->callback(kind(CommandKind::kZoneAdd));

  auto* zrem = send->add_subcommand("zone-remove", "remove a no-fly zone");
  zrem->add_option("zone_id", args->cmd.zone_id, "the zone's id")->required();
  zrem->callback(kind(CommandKind::kZoneRemove));

  send->add_subcommand("pause", "pause the simulation")->callback(kind(CommandKind::kPause));
  send->add_subcommand("resume", "resume the simulation")->callback(kind(CommandKind::kResume));
  send->add_subcommand("shutdown", "stop the server (report written)")
      ->callback(kind(CommandKind::kShutdown));
  auto* step = send->add_subcommand("step", "advance N ticks while paused");
  step->add_option("ticks", args->cmd.step_ticks, "number of ticks")->required();
  step->callback(kind(CommandKind::kStep));
  auto* rate = send->add_subcommand("rate", "set the target real-time factor");
  rate->add_option("factor", args->cmd.rate, "sim seconds per wall second, > 0")->required();
  rate->callback(kind(CommandKind::kSetRate));

  // `skylane send pause --domain 5` as well as `skylane send --domain 5 pause`.
  for (auto* sub : send->get_subcommands([](CLI::App*) { return true; })) sub->fallthrough();
  return [args] { return run(*args); };
}

}  // namespace

SKYLANE_COMMAND("send", 51, setup);
