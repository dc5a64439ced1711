// `skylane echo` and `skylane send` against a real Cyclone DDS participant in another process:
// this test process plays the server side with the DdsBridge; the skylane binary runs as a child.
// Private domain per test process, loopback only (the bridge's default; CYCLONEDDS_URI unset).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "child_process.hpp"
#include "dds_test_util.hpp"
#include "skylane/sim/command_validation.hpp"
#include "skylane/sim/dds_bridge.hpp"

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

using nlohmann::json;
using test::ChildProcess;

constexpr double kWait = 10.0;  // seconds; a loaded 2-core machine

class DdsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv("CYCLONEDDS_URI");  // the loopback-only default, whatever the caller's shell says
    domain_ = test::private_dds_domain();
    auto opts = DdsOptions::server(domain_);
    opts.partition = part();
    auto b = DdsBridge::open(opts);
    ASSERT_TRUE(b.ok()) << b.error();
    server_ = std::move(*b);
  }
  std::string dom() const { return std::to_string(domain_); }
  static std::string part() { return test::private_dds_partition(); }

  int domain_ = 0;
  std::unique_ptr<DdsBridge> server_;
};

std::vector<json> parse_lines(const ChildProcess& c) {
  std::vector<json> v;
  for (const auto& l : c.lines()) v.push_back(json::parse(l));
  return v;
}

TEST_F(DdsCli, EchoPrintsEveryFieldOfTheStatesPublished) {
  ChildProcess echo({"echo", "uav_state", "--count", "3", "--timeout", "20", "--domain", dom(),
                     "--dds-partition", part()});
  ASSERT_TRUE(echo.started());
  ASSERT_TRUE(server_->wait_for_match(Topic::kUavState, 1, kWait)) << "echo never subscribed";
  std::vector<StateMsg> states;
  for (std::uint32_t id = 1; id <= 3; ++id) {
    StateMsg s;
    s.uav_id = id;
    s.tick = 1000 + id;
    s.sim_time_s = 100.5;
    s.lat_deg = 48.85 + id * 1e-3;
    s.lon_deg = 2.35 - id * 1e-3;
    s.alt_m = 60.25;
    s.heading_deg = 90.5f;
    s.ground_speed_mps = 12.25f;
    s.vertical_speed_mps = -0.5f;
    s.roll_rate_dps = 1.75f;
    s.echelon = static_cast<std::uint8_t>(id);
    s.phase = Phase::kCruise;
    s.waypoint_index = 2;
    s.waypoint_count = 6;
    states.push_back(s);
  }
  ASSERT_TRUE(server_->publish_states(states)) << server_->last_error();
  ASSERT_EQ(echo.wait(kWait), 0) << echo.output();
  const auto lines = parse_lines(echo);
  ASSERT_EQ(lines.size(), 3u);
  std::set<std::uint32_t> ids;
  for (const auto& j : lines) {
    const std::uint32_t id = j.at("uav_id");
    ASSERT_GE(id, 1u);
    ASSERT_LE(id, 3u);
    ids.insert(id);
    const StateMsg& s = states[id - 1];
    EXPECT_EQ(j.at("tick"), s.tick);
    EXPECT_EQ(j.at("sim_time_s"), 100.5);
    EXPECT_EQ(j.at("lat_deg").get<double>(), s.lat_deg);
    EXPECT_EQ(j.at("lon_deg").get<double>(), s.lon_deg);
    EXPECT_EQ(j.at("alt_m"), 60.25);
    EXPECT_EQ(j.at("heading_deg"), 90.5);
    EXPECT_EQ(j.at("ground_speed_mps"), 12.25);
    EXPECT_EQ(j.at("vertical_speed_mps"), -0.5);
    EXPECT_EQ(j.at("roll_rate_dps"), 1.75);
    EXPECT_EQ(j.at("echelon"), id);
    EXPECT_EQ(j.at("phase"), "cruise");
    EXPECT_EQ(j.at("waypoint_index"), 2);
    EXPECT_EQ(j.at("waypoint_count"), 6);
    EXPECT_EQ(j.size(), 14u) << j.dump();  // every IDL field, nothing else
  }
  EXPECT_EQ(ids.size(), 3u);
}

TEST_F(DdsCli, LateJoiningEchoGetsTheCurrentRouteZoneAndStatus) {
  RouteMsg r;
  r.uav_id = 12;
  r.revision = 3;
  r.tick = 40;
  r.sim_time_s = 4;
  r.planner = "lining-smoothed";
  r.length_m = 1520.75;
  r.echelon = 2;
  r.waypoints = {{48.85, 2.35, 0}, {48.85, 2.35, 60}, {48.86, 2.36, 60}, {48.86, 2.36, 0}};
  ASSERT_TRUE(server_->publish(r));
  ZoneMsg z;
  z.zone_id = "stadium";
  z.shape = ZoneShape::kPolygon;
  z.vertices = {{48.84, 2.25}, {48.84, 2.26}, {48.85, 2.26}};
  z.floor_m = 0;
  z.ceiling_m = 150;
  z.buffer_m = 20;
  z.has_window = true;
  z.start_s = 60;
  z.end_s = 600;
  ASSERT_TRUE(server_->publish(z));
  StatusMsg old_status;
  old_status.tick = 1;
  ASSERT_TRUE(server_->publish(old_status));
  StatusMsg st;
  st.tick = 40;
  st.sim_time_s = 4;
  st.real_time_factor = 9.5;
  st.airborne = 7;
  st.conflicts = 2;
  st.zones = 1;
  ASSERT_TRUE(server_->publish(st));

  // Started after everything was published.
  ChildProcess routes({"echo", "route", "--count", "1", "--timeout", "20", "--domain", dom(),
                       "--dds-partition", part()});
  ChildProcess zones({"echo", "zone", "--count", "1", "--timeout", "20", "--domain", dom(),
                      "--dds-partition", part()});
  ChildProcess status({"echo", "skylane/status", "--count", "1", "--timeout", "20", "--domain",
                       dom(), "--dds-partition", part()});
  ASSERT_EQ(routes.wait(kWait), 0);
  ASSERT_EQ(zones.wait(kWait), 0);
  ASSERT_EQ(status.wait(kWait), 0);

  const auto jr = parse_lines(routes);
  ASSERT_EQ(jr.size(), 1u);
  EXPECT_EQ(jr[0].at("uav_id"), 12);
  EXPECT_EQ(jr[0].at("revision"), 3);
  EXPECT_EQ(jr[0].at("tick"), 40);
  EXPECT_EQ(jr[0].at("sim_time_s"), 4);
  EXPECT_EQ(jr[0].at("planner"), "lining-smoothed");
  EXPECT_EQ(jr[0].at("length_m"), 1520.75);
  EXPECT_EQ(jr[0].at("echelon"), 2);
  ASSERT_EQ(jr[0].at("waypoints").size(), 4u);
  EXPECT_EQ(jr[0]["waypoints"][2].at("lat_deg"), 48.86);
  EXPECT_EQ(jr[0]["waypoints"][2].at("lon_deg"), 2.36);
  EXPECT_EQ(jr[0]["waypoints"][2].at("alt_m"), 60);

  const auto jz = parse_lines(zones);
  ASSERT_EQ(jz.size(), 1u);
  EXPECT_EQ(jz[0].at("zone_id"), "stadium");
  EXPECT_EQ(jz[0].at("shape"), "polygon");
  ASSERT_EQ(jz[0].at("vertices").size(), 3u);
  EXPECT_EQ(jz[0]["vertices"][1].at("lon_deg"), 2.26);
  EXPECT_EQ(jz[0].at("ceiling_m"), 150);
  EXPECT_EQ(jz[0].at("buffer_m"), 20);
  EXPECT_EQ(jz[0].at("has_window"), true);
  EXPECT_EQ(jz[0].at("start_s"), 60);
  EXPECT_EQ(jz[0].at("end_s"), 600);
  EXPECT_EQ(jz[0].at("removed"), false);

  const auto js = parse_lines(status);
  ASSERT_EQ(js.size(), 1u);
  EXPECT_EQ(js[0].at("tick"), 40);  // the current status, not the superseded one
  EXPECT_EQ(js[0].at("real_time_factor"), 9.5);
  EXPECT_EQ(js[0].at("airborne"), 7);
  EXPECT_EQ(js[0].at("conflicts"), 2);
  EXPECT_EQ(js[0].at("zones"), 1);
}

// A subscriber SIGKILLed mid-stream stays matched until its lease expires; publishing must keep
// succeeding (no blocking timeouts) and a fresh subscriber must still get current states.
// Every wait is on what the other process did (its output, its exit), bounded generously: on a
// loaded machine a child takes seconds to start, discover and print.
TEST_F(DdsCli, KilledSubscriberDoesNotStallPublishing) {
  std::vector<StateMsg> states(2000);
  for (std::uint32_t i = 0; i < states.size(); ++i) states[i].uav_id = i;
  auto tick = [&](std::uint64_t t) {
    for (auto& s : states) s.tick = t;
    return server_->publish_states(states);
  };
  // Publishes ticks from `t` on, every 50 ms, until done() or kLongWait seconds have passed.
  constexpr double kLongWait = 60.0;
  auto publish_until = [&](std::uint64_t& t, auto done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kLongWait);
    while (!done() && std::chrono::steady_clock::now() < end) {
      if (!tick(t++)) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return done();
  };
  std::uint64_t t = 1;
  {
    ChildProcess victim(
        {"echo", "uav_state", "--timeout", "120", "--domain", dom(), "--dds-partition", part()});
    ASSERT_TRUE(server_->wait_for_match(Topic::kUavState, 1, kLongWait));
    // Mid-stream: the victim has printed states (a reader may match a moment after the writer
    // does, so ticks are published until it has).
    ASSERT_TRUE(publish_until(t,
                              [&] {
                                victim.drain();
                                return !victim.lines().empty();
                              }))
        << "the victim received nothing before being killed: " << server_->last_error();
    victim.terminate(SIGKILL);
    ASSERT_EQ(victim.wait(kLongWait), 128 + SIGKILL);
  }
  // The dead reader is still matched (its lease, 10 s by default, has not expired): publishing to
  // it must not block or fail.
  EXPECT_EQ(server_->matched(Topic::kUavState), 1);
  for (const std::uint64_t end = t + 29; t < end; ++t)
    ASSERT_TRUE(tick(t)) << "tick " << t << ": " << server_->last_error();
  EXPECT_EQ(server_->error_count(), 0u);

  // A fresh subscriber gets current states whether or not the dead reader's lease has expired
  // by then (on a loaded machine its start may take longer than the lease): no wait on a matched
  // count that depends on which comes first.
  // States are handed to a writer thread; under load it may still be sending ticks published
  // above when the fresh reader matches, and those would reach it. Wait until everything handed
  // over is written (wait_for_acks with no time for the acks, which the dead reader never sends:
  // false), bounded: a writer stalled by the dead reader would not get there.
  const auto flush0 = std::chrono::steady_clock::now();
  (void)server_->wait_for_acks(Topic::kUavState, 0.0);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - flush0).count(),
            kLongWait)
      << "handing states over stalled on the dead reader";
  EXPECT_EQ(server_->error_count(), 0u);
  const std::uint64_t before_fresh = t;
  ChildProcess fresh({"echo", "uav_state", "--count", "1", "--timeout", "120", "--domain", dom(),
                      "--dds-partition", part()});
  ASSERT_TRUE(publish_until(t,
                            [&] {
                              fresh.drain();
                              return fresh.finished();
                            }))
      << "the fresh subscriber got nothing: " << server_->last_error();
  ASSERT_EQ(fresh.wait(kWait), 0);
  EXPECT_EQ(server_->error_count(), 0u);
  const auto lines = parse_lines(fresh);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_GE(lines[0].at("tick").get<std::uint64_t>(), before_fresh);
}

TEST_F(DdsCli, EchoExitsNonZeroOnTimeoutAndTwoOnUnknownTopic) {
  ChildProcess quiet({"echo", "event", "--count", "1", "--timeout", "0.5", "--domain", dom(),
                      "--dds-partition", part()});
  EXPECT_EQ(quiet.wait(kWait), 1);
  ChildProcess bad({"echo", "no_such_topic", "--domain", dom(), "--dds-partition", part()});
  EXPECT_EQ(bad.wait(kWait), 2);
}

// Serves commands until the child exits: validates each and replies with `decide`'s answer.
template <class Decide>
int serve_until_exit(DdsBridge& server, ChildProcess& child, std::vector<CommandMsg>& seen,
                     Decide decide) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kWait);
  while (!child.finished() && std::chrono::steady_clock::now() < end) {
    server.wait_for_data(0.02);
    for (const auto& c : server.poll_commands()) {
      seen.push_back(c);
      ReplyMsg r;
      r.request_id = c.request_id;
      r.client = c.client;
      r.tick = 77;
      if (auto p = command_problem(c)) {
        r.reason = *p;
      } else {
        decide(c, r);
      }
      EXPECT_TRUE(server.reply(r)) << server.last_error();
    }
    child.drain();
  }
  return child.wait(1);
}

TEST_F(DdsCli, SendPrintsTheReplyAndExitsZeroWhenAccepted) {
  ChildProcess send({"send",      "--domain",   dom(),         "--dds-partition",
                     part(),      "--timeout",  "10",          "--client",
                     "it",        "spawn",      "--from",      "48.85,2.35",
                     "--to",      "48.86,2.36", "--speed",     "12",
                     "--echelon", "1",          "--departure", "30"});
  std::vector<CommandMsg> seen;
  const int rc = serve_until_exit(*server_, send, seen, [](const CommandMsg&, ReplyMsg& r) {
    r.accepted = true;
    r.uav_id = 17;
  });
  EXPECT_EQ(rc, 0) << send.output();
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, CommandKind::kSpawn);
  EXPECT_EQ(seen[0].client, "it");
  EXPECT_EQ(seen[0].origin_lat_deg, 48.85);
  EXPECT_EQ(seen[0].origin_lon_deg, 2.35);
  EXPECT_EQ(seen[0].dest_lat_deg, 48.86);
  EXPECT_EQ(seen[0].dest_lon_deg, 2.36);
  EXPECT_EQ(seen[0].speed_mps, 12);
  EXPECT_EQ(seen[0].echelon, 1);
  EXPECT_EQ(seen[0].departure_s, 30);
  const auto lines = parse_lines(send);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].at("accepted"), true);
  EXPECT_EQ(lines[0].at("uav_id"), 17);
  EXPECT_EQ(lines[0].at("tick"), 77);
  EXPECT_EQ(lines[0].at("request_id"), seen[0].request_id);
}

TEST_F(DdsCli, SendExitsOneWithTheServersReasonWhenRejected) {
  ChildProcess cancel(
      {"send", "--domain", dom(), "--dds-partition", part(), "--timeout", "10", "cancel", "999"});
  std::vector<CommandMsg> seen;
  int rc = serve_until_exit(*server_, cancel, seen, [](const CommandMsg& c, ReplyMsg& r) {
    r.accepted = false;
    r.reason = "cancel: unknown uav_id " + std::to_string(c.uav_id);
  });
  EXPECT_EQ(rc, 1) << cancel.output();
  auto lines = parse_lines(cancel);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].at("accepted"), false);
  EXPECT_EQ(lines[0].at("reason"), "cancel: unknown uav_id 999");

  // --no-check lets a malformed command reach the server, whose validator rejects it.
  ChildProcess rate({"send", "--domain", dom(), "--dds-partition", part(), "--timeout", "10",
                     "--no-check", "rate", "--", "-2"});
  rc = serve_until_exit(*server_, rate, seen,
                        [](const CommandMsg&, ReplyMsg& r) { r.accepted = true; });
  EXPECT_EQ(rc, 1) << rate.output();
  lines = parse_lines(rate);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].at("reason"), "rate: rate = -2 is outside [0, 1000]");
}

TEST_F(DdsCli, SendRejectsBadArgumentsLocallyWithExitTwo) {
  ChildProcess lat({"send", "--domain", dom(), "--dds-partition", part(), "spawn", "--from", "91,0",
                    "--to", "1,1"});
  EXPECT_EQ(lat.wait(kWait), 2);
  ChildProcess junk({"send", "--domain", dom(), "--dds-partition", part(), "spawn", "--from", "abc",
                     "--to", "1,1"});
  EXPECT_EQ(junk.wait(kWait), 2);
  ChildProcess bowtie({"send", "--domain", dom(), "--dds-partition", part(), "zone-add", "z",
                       "--polygon", "48.850,2.350;48.852,2.353;48.852,2.350;48.850,2.353"});
  EXPECT_EQ(bowtie.wait(kWait), 2);
  ChildProcess step({"send", "--domain", dom(), "--dds-partition", part(), "step", "0"});
  EXPECT_EQ(step.wait(kWait), 2);
}

TEST_F(DdsCli, ReplayTelemetrySendsEveryRecordedFixInOrder) {
  const std::string file = ::testing::TempDir() + "skylane_track_" + dom() + ".csv";
  {
    std::ofstream out(file);
    out.precision(17);
    out << "time_s,lat_deg,lon_deg,alt_m,azimuth_deg,ground_speed_mps,vertical_speed_mps,roll_rate_"
           "dps\n";
    for (int i = 0; i < 50; ++i) {
      out << 0.1 * i << "," << 48.85 + 1e-5 * i << ",2.35," << 30 + 0.5 * i << ",45,10,0.5,-2\n";
    }
  }
  ChildProcess replay({"replay-telemetry", file, "--uav-id", "5", "--speedup", "5", "--domain",
                       dom(), "--dds-partition", part()});
  // 20 ms between fixes: well inside the reader's keep-last 8 per UAV while this test polls.
  std::vector<TelemetryMsg> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kWait);
  while (std::chrono::steady_clock::now() < end && got.size() < 50) {
    server_->wait_for_data(0.05);
    for (const auto& t : server_->poll_telemetry()) got.push_back(t);
  }
  EXPECT_EQ(replay.wait(kWait), 0);
  ASSERT_EQ(got.size(), 50u);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(got[i].uav_id, 5u);
    EXPECT_NEAR(got[i].time_s, 0.1 * i, 1e-12);
    EXPECT_NEAR(got[i].lat_deg, 48.85 + 1e-5 * i, 1e-12);
    EXPECT_EQ(got[i].lon_deg, 2.35);
    EXPECT_EQ(got[i].alt_m, 30 + 0.5 * i);
    EXPECT_EQ(got[i].azimuth_deg, 45.0f);
    EXPECT_EQ(got[i].ground_speed_mps, 10.0f);
    EXPECT_EQ(got[i].vertical_speed_mps, 0.5f);
    EXPECT_EQ(got[i].roll_rate_dps, -2.0f);
  }
  std::remove(file.c_str());
}

TEST(DdsCliNoServer, SendExitsTwoWhenNoServerAnswers) {
  unsetenv("CYCLONEDDS_URI");
  ChildProcess send({"send", "--domain", std::to_string(test::private_dds_domain()), "--timeout",
                     "0.5", "pause"});
  EXPECT_EQ(send.wait(kWait), 2);
}

}  // namespace
}  // namespace skylane::sim
