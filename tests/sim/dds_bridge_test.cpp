// DdsBridge: every message type round-trips through real Cyclone DDS with every field intact
// (two participants in one process, private domain, loopback); the loopback configuration; QoS
// behaviour that the contract promises (late joiners, disposed zones); errors as messages.
#include "skylane/sim/dds_bridge.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <limits>

#include "dds_test_util.hpp"
#include "skylane/sim/command_validation.hpp"

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

constexpr double kWait = 5.0;  // seconds; generous on a loaded 2-core machine

DdsOptions viewer(int domain) {
  DdsOptions o;
  o.domain = domain;
  o.readers = {Topic::kUavState, Topic::kRoute,  Topic::kEvent,
               Topic::kZone,     Topic::kStatus, Topic::kCommandReply};
  o.writers = {Topic::kCommand, Topic::kTelemetry};
  return o;
}

// Every bridge of these tests lives in this process's private partition.
std::unique_ptr<DdsBridge> open_or_die(DdsOptions o) {
  o.partition = test::private_dds_partition();
  auto b = DdsBridge::open(o);
  EXPECT_TRUE(b.ok()) << b.error();
  return b.ok() ? std::move(*b) : nullptr;
}

// Waits until `take` yields at least n items, accumulating them.
template <class Take>
auto collect(DdsBridge& b, std::size_t n, Take take) {
  decltype(take()) all;
  // Up to 10 s: wait_for_data() returns at once while another reader holds samples, and states
  // are written by the bridge's own thread after publish_states() returned.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (all.size() < n && std::chrono::steady_clock::now() < end) {
    b.wait_for_data(0.1);
    auto got = take();
    all.insert(all.end(), got.begin(), got.end());
  }
  return all;
}

TEST(DdsBridge, TopicNamesAreTheFixedContract) {
  EXPECT_STREQ(topic_name(Topic::kUavState), "skylane/uav_state");
  EXPECT_STREQ(topic_name(Topic::kRoute), "skylane/route");
  EXPECT_STREQ(topic_name(Topic::kEvent), "skylane/event");
  EXPECT_STREQ(topic_name(Topic::kZone), "skylane/zone");
  EXPECT_STREQ(topic_name(Topic::kStatus), "skylane/status");
  EXPECT_STREQ(topic_name(Topic::kCommand), "skylane/command");
  EXPECT_STREQ(topic_name(Topic::kCommandReply), "skylane/command_reply");
  EXPECT_STREQ(topic_name(Topic::kTelemetry), "skylane/telemetry");
  EXPECT_EQ(topic_from_name("route"), Topic::kRoute);
  EXPECT_EQ(topic_from_name("skylane/command_reply"), Topic::kCommandReply);
  EXPECT_EQ(topic_from_name("routes"), std::nullopt);
}

TEST(DdsBridge, DefaultConfigIsLoopbackOnlyWithoutMulticast) {
  unsetenv("CYCLONEDDS_URI");
  const std::string xml = dds_config_xml(DdsOptions::server(7));
  EXPECT_NE(xml.find("<NetworkInterface address=\"127.0.0.1\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos);
  auto o = DdsOptions::server(7);
  o.interface = "eth0";
  const std::string net = dds_config_xml(o);
  EXPECT_NE(net.find("<NetworkInterface name=\"eth0\"/>"), std::string::npos) << net;
  EXPECT_EQ(net.find("AllowMulticast"), std::string::npos);
  o.interface = "192.168.1.4";
  EXPECT_NE(dds_config_xml(o).find("address=\"192.168.1.4\""), std::string::npos);
  setenv("CYCLONEDDS_URI", "file:///nonexistent.xml", 1);
  EXPECT_EQ(dds_config_xml(o), "");  // the user's configuration wins
  unsetenv("CYCLONEDDS_URI");
}

TEST(DdsBridge, BadOptionsAndMissingEndpointsAreErrorsNotCrashes) {
  DdsOptions o;
  o.domain = 231;
  auto b = DdsBridge::open(o);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("231"), std::string::npos);

  auto client = open_or_die(DdsOptions::client(test::private_dds_domain()));
  ASSERT_TRUE(client);
  EXPECT_FALSE(client->publish(StatusMsg{}));  // a client has no status writer
  EXPECT_EQ(client->error_count(), 1u);
  EXPECT_NE(client->last_error().find("skylane/status"), std::string::npos) << client->last_error();
  EXPECT_TRUE(client->take_states().empty());
  EXPECT_EQ(client->error_count(), 2u);
}

TEST(DdsBridge, EveryServerOutputRoundTripsWithEveryField) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));
  auto view = open_or_die(viewer(domain));
  ASSERT_TRUE(server && view);
  ASSERT_TRUE(server->wait_for_match(Topic::kUavState, 1, kWait));
  ASSERT_TRUE(server->wait_for_match(Topic::kEvent, 1, kWait));
  ASSERT_TRUE(server->wait_for_match(Topic::kCommandReply, 1, kWait));

  StateMsg s{42,    1234567890123ull, 123.4, 48.8566, 2.3522,           87.5, 271.25f,
             12.5f, -1.25f,           3.5f,  3,       Phase::kAvoiding, 4,    9};
  ASSERT_TRUE(server->publish(s)) << server->last_error();
  const auto states = collect(*view, 1, [&] { return view->take_states(); });
  ASSERT_EQ(states.size(), 1u);
  const StateMsg& g = states[0];
  EXPECT_EQ(g.uav_id, 42u);
  EXPECT_EQ(g.tick, 1234567890123ull);
  EXPECT_EQ(g.sim_time_s, 123.4);
  EXPECT_EQ(g.lat_deg, 48.8566);
  EXPECT_EQ(g.lon_deg, 2.3522);
  EXPECT_EQ(g.alt_m, 87.5);
  EXPECT_EQ(g.heading_deg, 271.25f);
  EXPECT_EQ(g.ground_speed_mps, 12.5f);
  EXPECT_EQ(g.vertical_speed_mps, -1.25f);
  EXPECT_EQ(g.roll_rate_dps, 3.5f);
  EXPECT_EQ(g.echelon, 3);
  EXPECT_EQ(g.phase, Phase::kAvoiding);
  EXPECT_EQ(g.waypoint_index, 4u);
  EXPECT_EQ(g.waypoint_count, 9u);

  EventMsg e;
  e.event_id = 77;
  e.kind = EventKind::kIntrusion;
  e.uav_a = 5;
  e.uav_b = kNoUav;
  e.other_id = "nfz-louvre";
  e.tick = 99;
  e.start_time_s = 9.9;
  e.end_time_s = 12.3;
  e.ongoing = false;
  e.min_distance_m = 1.5;
  e.min_horizontal_m = 1.25;
  e.min_vertical_m = 0.75;
  e.lat_deg = 48.86;
  e.lon_deg = 2.33;
  e.alt_m = 60;
  ASSERT_TRUE(server->publish(e));
  const auto events = collect(*view, 1, [&] { return view->take_events(); });
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].event_id, 77u);
  EXPECT_EQ(events[0].kind, EventKind::kIntrusion);
  EXPECT_EQ(events[0].uav_a, 5u);
  EXPECT_EQ(events[0].uav_b, kNoUav);
  EXPECT_EQ(events[0].other_id, "nfz-louvre");
  EXPECT_EQ(events[0].tick, 99u);
  EXPECT_EQ(events[0].start_time_s, 9.9);
  EXPECT_EQ(events[0].end_time_s, 12.3);
  EXPECT_FALSE(events[0].ongoing);
  EXPECT_EQ(events[0].min_distance_m, 1.5);
  EXPECT_EQ(events[0].min_horizontal_m, 1.25);
  EXPECT_EQ(events[0].min_vertical_m, 0.75);
  EXPECT_EQ(events[0].lat_deg, 48.86);
  EXPECT_EQ(events[0].lon_deg, 2.33);
  EXPECT_EQ(events[0].alt_m, 60);

  ReplyMsg r{0xFEEDFACECAFEBEEFull, "tester", false, "cancel: unknown uav_id 9", 9, 1000};
  ASSERT_TRUE(server->reply(r));
  const auto replies = collect(*view, 1, [&] { return view->take_replies(); });
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].request_id, 0xFEEDFACECAFEBEEFull);
  EXPECT_EQ(replies[0].client, "tester");
  EXPECT_FALSE(replies[0].accepted);
  EXPECT_EQ(replies[0].reason, "cancel: unknown uav_id 9");
  EXPECT_EQ(replies[0].uav_id, 9u);
  EXPECT_EQ(replies[0].tick, 1000u);
}

TEST(DdsBridge, CommandsAndTelemetryReachTheServerWithEveryField) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));
  auto client = open_or_die(DdsOptions::client(domain));
  ASSERT_TRUE(server && client);
  ASSERT_TRUE(client->wait_for_match(Topic::kCommand, 1, kWait));
  ASSERT_TRUE(client->wait_for_match(Topic::kTelemetry, 1, kWait));

  CommandMsg c;
  c.request_id = 31337;
  c.client = "ground-station";
  c.kind = CommandKind::kZoneAdd;
  c.uav_id = 3;
  c.origin_lat_deg = 1;
  c.origin_lon_deg = 2;
  c.dest_lat_deg = 3;
  c.dest_lon_deg = 4;
  c.departure_s = 5;
  c.echelon = 6;
  c.speed_mps = 7;
  c.external = true;
  c.zone.zone_id = "z9";
  c.zone.shape = ZoneShape::kCircle;
  c.zone.vertices = {{10, 11}, {12, 13}};
  c.zone.center_lat_deg = 14;
  c.zone.center_lon_deg = 15;
  c.zone.radius_m = 16;
  c.zone.floor_m = 17;
  c.zone.ceiling_m = 18;
  c.zone.buffer_m = 19;
  c.zone.has_window = true;
  c.zone.start_s = 20;
  c.zone.end_s = 21;
  c.zone_id = "z8";
  c.step_ticks = 22;
  c.rate = 23.5;
  ASSERT_TRUE(client->send(c)) << client->last_error();
  const auto cmds = collect(*server, 1, [&] { return server->poll_commands(); });
  ASSERT_EQ(cmds.size(), 1u);
  const CommandMsg& g = cmds[0];
  EXPECT_EQ(g.request_id, 31337u);
  EXPECT_EQ(g.client, "ground-station");
  EXPECT_EQ(g.kind, CommandKind::kZoneAdd);
  EXPECT_EQ(g.uav_id, 3u);
  EXPECT_EQ(g.origin_lat_deg, 1);
  EXPECT_EQ(g.origin_lon_deg, 2);
  EXPECT_EQ(g.dest_lat_deg, 3);
  EXPECT_EQ(g.dest_lon_deg, 4);
  EXPECT_EQ(g.departure_s, 5);
  EXPECT_EQ(g.echelon, 6);
  EXPECT_EQ(g.speed_mps, 7);
  EXPECT_TRUE(g.external);
  EXPECT_EQ(g.zone.zone_id, "z9");
  EXPECT_EQ(g.zone.shape, ZoneShape::kCircle);
  ASSERT_EQ(g.zone.vertices.size(), 2u);
  EXPECT_EQ(g.zone.vertices[1].lat_deg, 12);
  EXPECT_EQ(g.zone.vertices[1].lon_deg, 13);
  EXPECT_EQ(g.zone.center_lat_deg, 14);
  EXPECT_EQ(g.zone.center_lon_deg, 15);
  EXPECT_EQ(g.zone.radius_m, 16);
  EXPECT_EQ(g.zone.floor_m, 17);
  EXPECT_EQ(g.zone.ceiling_m, 18);
  EXPECT_EQ(g.zone.buffer_m, 19);
  EXPECT_TRUE(g.zone.has_window);
  EXPECT_EQ(g.zone.start_s, 20);
  EXPECT_EQ(g.zone.end_s, 21);
  EXPECT_EQ(g.zone_id, "z8");
  EXPECT_EQ(g.step_ticks, 22u);
  EXPECT_EQ(g.rate, 23.5);

  TelemetryMsg t{1001, 55.5, 48.1, 2.1, 33.3, 90.5f, 11.25f, -0.5f, 2.75f};
  ASSERT_TRUE(client->publish(t));
  const auto tel = collect(*server, 1, [&] { return server->poll_telemetry(); });
  ASSERT_EQ(tel.size(), 1u);
  EXPECT_EQ(tel[0].uav_id, 1001u);
  EXPECT_EQ(tel[0].time_s, 55.5);
  EXPECT_EQ(tel[0].lat_deg, 48.1);
  EXPECT_EQ(tel[0].lon_deg, 2.1);
  EXPECT_EQ(tel[0].alt_m, 33.3);
  EXPECT_EQ(tel[0].azimuth_deg, 90.5f);
  EXPECT_EQ(tel[0].ground_speed_mps, 11.25f);
  EXPECT_EQ(tel[0].vertical_speed_mps, -0.5f);
  EXPECT_EQ(tel[0].roll_rate_dps, 2.75f);
}

TEST(DdsBridge, LateJoinerGetsCurrentRoutesZonesAndStatusButNotRemovedZones) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));
  ASSERT_TRUE(server);
  for (std::uint32_t id = 1; id <= 3; ++id) {
    RouteMsg r;
    r.uav_id = id;
    r.revision = 0;
    r.planner = "astar";
    r.waypoints = {{48.85, 2.35, 0}, {48.85, 2.35, 60}, {48.86, 2.36, 60}, {48.86, 2.36, 0}};
    ASSERT_TRUE(server->publish(r));
  }
  RouteMsg replanned;
  replanned.uav_id = 2;
  replanned.revision = 1;  // supersedes revision 0 for UAV 2
  replanned.planner = "astar";
  replanned.length_m = 1234.5;
  replanned.echelon = 1;
  replanned.tick = 50;
  replanned.sim_time_s = 5;
  replanned.waypoints = {{48.85, 2.35, 0}, {48.855, 2.34, 60}, {48.86, 2.36, 0}};
  ASSERT_TRUE(server->publish(replanned));
  ZoneMsg z;
  z.zone_id = "keep";
  z.shape = ZoneShape::kCircle;
  z.center_lat_deg = 48.85;
  z.center_lon_deg = 2.35;
  z.radius_m = 100;
  z.ceiling_m = 120;
  ASSERT_TRUE(server->publish(z));
  z.zone_id = "gone";
  ASSERT_TRUE(server->publish(z));
  ASSERT_TRUE(server->remove_zone("gone"));
  for (std::uint64_t tick = 1; tick <= 5; ++tick) {
    StatusMsg st;
    st.tick = tick;
    st.airborne = static_cast<std::uint32_t>(tick);
    ASSERT_TRUE(server->publish(st));
  }

  // Joins after everything was published.
  auto view = open_or_die(viewer(domain));
  ASSERT_TRUE(view);
  auto routes = collect(*view, 3, [&] { return view->take_routes(); });
  ASSERT_EQ(routes.size(), 3u);
  std::sort(routes.begin(), routes.end(), [](auto& a, auto& b) { return a.uav_id < b.uav_id; });
  EXPECT_EQ(routes[0].revision, 0u);
  EXPECT_EQ(routes[1].revision, 1u);
  EXPECT_EQ(routes[1].length_m, 1234.5);
  EXPECT_EQ(routes[1].echelon, 1);
  EXPECT_EQ(routes[1].tick, 50u);
  EXPECT_EQ(routes[1].sim_time_s, 5);
  EXPECT_EQ(routes[1].planner, "astar");
  ASSERT_EQ(routes[1].waypoints.size(), 3u);
  EXPECT_EQ(routes[1].waypoints[1].lat_deg, 48.855);
  EXPECT_EQ(routes[1].waypoints[1].lon_deg, 2.34);
  EXPECT_EQ(routes[1].waypoints[1].alt_m, 60);
  EXPECT_EQ(routes[2].waypoints.size(), 4u);

  const auto zones = collect(*view, 1, [&] { return view->take_zones(); });
  ASSERT_EQ(zones.size(), 1u);
  EXPECT_EQ(zones[0].zone_id, "keep");
  EXPECT_FALSE(zones[0].removed);
  EXPECT_EQ(zones[0].radius_m, 100);
  view->wait_for_data(0.3);
  EXPECT_TRUE(view->take_zones().empty());  // nothing about "gone" follows late

  const auto status = collect(*view, 1, [&] { return view->take_status(); });
  ASSERT_EQ(status.size(), 1u);  // keep-last 1: only the current one
  EXPECT_EQ(status[0].tick, 5u);
  EXPECT_EQ(status[0].airborne, 5u);

  // A zone removed while the viewer listens arrives as removed.
  ASSERT_TRUE(server->remove_zone("keep"));
  const auto removed = collect(*view, 1, [&] { return view->take_zones(); });
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_EQ(removed[0].zone_id, "keep");
  EXPECT_TRUE(removed[0].removed);
}

TEST(DdsBridge, StateBatchOfThousandsArrivesComplete) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));
  auto view = open_or_die(viewer(domain));
  ASSERT_TRUE(server && view);
  ASSERT_TRUE(server->wait_for_match(Topic::kUavState, 1, kWait));
  std::vector<StateMsg> batch(2000);
  for (std::uint32_t i = 0; i < batch.size(); ++i) {
    batch[i].uav_id = i;
    batch[i].tick = 1;
    batch[i].alt_m = i;
  }
  ASSERT_TRUE(server->publish_states(batch)) << server->last_error();
  const auto got = collect(*view, batch.size(), [&] { return view->take_states(); });
  ASSERT_EQ(got.size(), batch.size());
  std::vector<bool> seen(batch.size());
  for (const auto& s : got) {
    ASSERT_LT(s.uav_id, batch.size());
    EXPECT_EQ(s.alt_m, static_cast<double>(s.uav_id));
    seen[s.uav_id] = true;
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), true), static_cast<long>(batch.size()));
}

// Local states: the writer thread fills the positions with the owner's geodesy function (here a
// hand-checkable one: lat = e / 1000, lon = n / 1000, alt = u + 1) before writing; a local batch
// without that function, or without three coordinates a state, is refused and counted.
TEST(DdsBridge, LocalStatesAreConvertedByTheGeodesyFunctionOrRefused) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));
  auto view = open_or_die(viewer(domain));
  ASSERT_TRUE(server && view);
  ASSERT_TRUE(server->wait_for_match(Topic::kUavState, 1, kWait));
  std::vector<StateMsg> batch(300);
  std::vector<double> local;
  for (std::uint32_t i = 0; i < batch.size(); ++i) {
    batch[i].uav_id = i;
    batch[i].tick = 7;
    local.insert(local.end(), {1.0 * i, 2.0 * i, 3.0 * i});
  }
  EXPECT_FALSE(server->publish_local_states(batch, local));
  EXPECT_NE(server->last_error().find("no geodesy"), std::string::npos) << server->last_error();
  server->set_state_geodesy([](std::span<const double> l, std::span<StateMsg> out) {
    for (std::size_t i = 0; i < out.size(); ++i) {
      out[i].lat_deg = l[3 * i] / 1000;
      out[i].lon_deg = l[3 * i + 1] / 1000;
      out[i].alt_m = l[3 * i + 2] + 1;
    }
  });
  EXPECT_FALSE(server->publish_local_states(batch, std::span<const double>(local).first(5)));
  EXPECT_EQ(server->error_count(), 2u);
  ASSERT_TRUE(server->publish_local_states(batch, local)) << server->last_error();
  const auto got = collect(*view, batch.size(), [&] { return view->take_states(); });
  ASSERT_EQ(got.size(), batch.size());
  for (const auto& s : got) {
    ASSERT_LT(s.uav_id, batch.size());
    EXPECT_EQ(s.lat_deg, s.uav_id / 1000.0);
    EXPECT_EQ(s.lon_deg, 2.0 * s.uav_id / 1000.0);
    EXPECT_EQ(s.alt_m, 3.0 * s.uav_id + 1);
    EXPECT_EQ(s.tick, 7u);
  }
}

TEST(DdsBridge, PartitionsKeepParticipantsOfOneDomainApart) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));  // the private partition
  auto other = DdsOptions::client(domain);
  other.readers.add(Topic::kStatus);
  other.partition = test::private_dds_partition() + "-other";
  auto b = DdsBridge::open(other);
  ASSERT_TRUE(b.ok()) << b.error();
  auto same = open_or_die(viewer(domain));
  ASSERT_TRUE(server && same);
  StatusMsg st;
  st.tick = 9;
  ASSERT_TRUE(server->publish(st));
  EXPECT_EQ(collect(*same, 1, [&] { return same->take_status(); }).size(), 1u);
  (*b)->wait_for_data(0.3);
  EXPECT_TRUE((*b)->take_status().empty());
  EXPECT_EQ((*b)->matched(Topic::kStatus), 0);
}

// A burst of malformed commands over DDS, larger than any history depth: every one reaches the
// server (keep-all), every one is rejected by the validator, every one gets its reply.
TEST(DdsBridge, FloodOfMalformedCommandsIsAllReceivedRejectedAndAnswered) {
  const int domain = test::private_dds_domain();
  auto server = open_or_die(DdsOptions::server(domain));
  auto client = open_or_die(DdsOptions::client(domain));
  ASSERT_TRUE(server && client);
  ASSERT_TRUE(client->wait_for_match(Topic::kCommand, 1, kWait));
  ASSERT_TRUE(server->wait_for_match(Topic::kCommandReply, 1, kWait));
  constexpr int kCount = 2000;
  for (int i = 0; i < kCount; ++i) {
    CommandMsg c;
    c.request_id = static_cast<std::uint64_t>(i);
    c.client = "flood";
    switch (i % 4) {
      case 0:
        c.kind = CommandKind::kSpawn;
        c.origin_lat_deg = 91;
        break;
      case 1:
        c.kind = CommandKind::kSetRate;
        c.rate = std::numeric_limits<double>::quiet_NaN();
        break;
      case 2:
        c.kind = CommandKind::kZoneAdd;
        c.zone.zone_id = "big";
        c.zone.vertices.resize(1001 + static_cast<std::size_t>(i));
        break;
      default:
        c.kind = CommandKind::kStep;
        c.step_ticks = 0;
        break;
    }
    ASSERT_TRUE(client->send(c)) << client->last_error();
  }
  // Cyclone refuses to serialise an enum value outside the IDL's range: the error is reported,
  // nothing is sent (another vendor's writer might send one; the validator rejects it then).
  CommandMsg unknown;
  unknown.kind = static_cast<CommandKind>(100);
  EXPECT_FALSE(client->send(unknown));
  EXPECT_NE(client->last_error().find("dds_write(skylane/command)"), std::string::npos);
  std::vector<bool> answered(kCount);
  int rejected = 0, replies = 0;
  for (int round = 0; round < 200 && replies < kCount; ++round) {
    server->wait_for_data(0.05);
    for (const auto& c : server->poll_commands()) {
      const auto p = command_problem(c);
      ReplyMsg r{c.request_id, c.client, !p.has_value(), p.value_or(""), 0, 0};
      if (p) ++rejected;
      ASSERT_TRUE(server->reply(r)) << server->last_error();
    }
    for (const auto& r : client->take_replies()) {
      ASSERT_LT(r.request_id, static_cast<std::uint64_t>(kCount));
      EXPECT_FALSE(r.accepted);
      EXPECT_FALSE(r.reason.empty());
      EXPECT_FALSE(answered[r.request_id]) << "two replies to " << r.request_id;
      answered[r.request_id] = true;
      ++replies;
    }
  }
  EXPECT_EQ(rejected, kCount);
  EXPECT_EQ(replies, kCount);
}

}  // namespace
}  // namespace skylane::sim
