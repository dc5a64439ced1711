// DdsPublisher as a hook of a real Simulation in this process, read by `skylane echo` children
// (real Cyclone participants, private domain and partition, loopback): the subscriber is another
// process, as a user's would be.
#include "skylane/sim/dds_publisher.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <thread>

#include "dds_test_util.hpp"
#include "integration/child_process.hpp"
#include "skylane/planner/airspace.hpp"
#include "skylane/sim/dds_bridge.hpp"
#include "skylane/sim/safety_monitor.hpp"
#include "skylane/sim/scenario.hpp"

namespace skylane::sim {
namespace {

using nlohmann::json;

constexpr const char* kScenario = R"(name: publisher-test
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [600, 600], max_alt_m: 80}
zone_buffer_m: 10
echelons:
  - [30, 40]
zones:
  - id: pad
    center_m: [150, 150]
    radius_m: 30
    floor_m: 0
    ceiling_m: 80
fleet:
  count: 0
)";

std::vector<json> lines_of(const test::ChildProcess& c) {
  std::vector<json> v;
  for (const auto& l : c.lines()) v.push_back(json::parse(l));
  return v;
}

class Publisher : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv("CYCLONEDDS_URI");
    dom_ = std::to_string(test::private_dds_domain());
    auto sc = load_scenario_text(kScenario, "publisher.yaml", {{"dds.domain", dom_}});
    ASSERT_TRUE(sc.ok()) << sc.error();
    sc_ = std::move(*sc);
    frame_ = std::make_unique<planner::LocalFrame>(sc_.airspace.origin);
    auto pub = make_dds_publisher(sc_, *frame_, 5, test::private_dds_partition());
    ASSERT_TRUE(pub.ok()) << pub.error();
    pub_ = std::move(*pub);
  }
  test::ChildProcess echo(const std::string& topic, int count) {
    return test::ChildProcess({"echo", topic, "--count", std::to_string(count), "--timeout", "20",
                               "--domain", dom_, "--dds-partition", test::private_dds_partition()});
  }

  std::string dom_;
  Scenario sc_;
  std::unique_ptr<planner::LocalFrame> frame_;
  std::unique_ptr<DdsPublisher> pub_;
};

FlightSpec straight_flight() {
  FlightSpec f;
  f.waypoints_m = {{-100, 0, 0}, {-100, 0, 35}, {100, 0, 35}, {100, 0, 0}};
  f.cruise_speed_mps = 10;
  f.echelon = 0;
  return f;
}

TEST_F(Publisher, StatesEveryNTicksMatchTheWorldInDegrees) {
  Simulation sim(make_sim_config(sc_), {});
  sim.add_hook(HookStage::kMetrics, pub_.get());
  sim.add_flight(straight_flight());
  auto states = echo("uav_state", 5);
  std::map<std::int64_t, std::pair<Eigen::Vector3d, Eigen::Vector3d>> truth;  // tick -> pos, vel
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (!states.finished() && std::chrono::steady_clock::now() < end) {
    sim.step();
    const World& w = sim.world();
    if (w.size() == 1) truth[sim.tick() - 1] = {w.pos_m[0], w.vel_mps[0]};
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    states.drain();
  }
  ASSERT_EQ(states.wait(5), 0) << states.output();
  const auto js = lines_of(states);
  ASSERT_EQ(js.size(), 5u);
  for (const auto& j : js) {
    const std::int64_t tick = j.at("tick");
    EXPECT_EQ(tick % 5, 0) << "states go out every 5 ticks";
    ASSERT_TRUE(truth.count(tick)) << tick;
    const auto& [pos, vel] = truth.at(tick);
    const Eigen::Vector3d got = frame_->to_enu(j.at("lat_deg"), j.at("lon_deg"), j.at("alt_m"));
    EXPECT_LT((got - pos).norm(), 1e-6);
    EXPECT_NEAR(j.at("ground_speed_mps").get<double>(), vel.head<2>().norm(), 1e-5);
    EXPECT_NEAR(j.at("vertical_speed_mps").get<double>(), vel.z(), 1e-5);
    if (vel.head<2>().norm() > 0.5) {
      double course = std::atan2(vel.x(), vel.y()) * 180 / std::numbers::pi;
      if (course < 0) course += 360;
      EXPECT_NEAR(j.at("heading_deg").get<double>(), course, 1e-3);
    }
    EXPECT_EQ(j.at("waypoint_count"), 4);
    EXPECT_EQ(j.at("echelon"), 0);
  }
}

// The states' ENU -> WGS84 conversion runs on the bridge's writer thread, not the tick's: every
// sample a reader (another participant, loopback) receives carries exactly, bit for bit, what
// GeographicLib's LocalCartesian gives for that UAV's true position at that tick, over many UAVs
// and ticks (the writer thread a batch behind at times, its buffers swapping).
TEST_F(Publisher, StatesConvertedOffTheTickAreGeographicLibsBitForBit) {
  DdsOptions o;
  o.domain = std::stoi(dom_);
  o.partition = test::private_dds_partition();
  o.readers = {Topic::kUavState};
  auto reader = DdsBridge::open(o);
  ASSERT_TRUE(reader.ok()) << reader.error();
  ASSERT_TRUE((*reader)->wait_for_match(Topic::kUavState, 1, 15));
  Simulation sim(make_sim_config(sc_), {});
  sim.add_hook(HookStage::kMetrics, pub_.get());
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    FlightSpec f = straight_flight();
    const double y = -200.0 + k;
    for (auto& w : f.waypoints_m) w.y() = y;
    f.departure_s = 0.1 * (k % 7);
    sim.add_flight(f);
  }
  std::map<std::pair<std::uint64_t, std::uint32_t>, Eigen::Vector3d> truth;  // (tick, id) -> ENU
  std::vector<msg::StateMsg> got;
  for (int i = 0; i < 150; ++i) {
    const std::uint64_t tick = static_cast<std::uint64_t>(sim.tick());
    sim.step();
    const World& w = sim.world();
    if (tick % 5 == 0)
      for (std::size_t s = 0; s < w.size(); ++s) truth[{tick, w.id[s]}] = w.pos_m[s];
    for (auto& m : (*reader)->take_states()) got.push_back(m);
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < end && (*reader)->wait_for_data(0.5))
    for (auto& m : (*reader)->take_states()) got.push_back(m);
  ASSERT_GT(got.size(), static_cast<std::size_t>(n));
  const auto& origin = sc_.airspace.origin;
  const GeographicLib::LocalCartesian lc(origin.lat_deg, origin.lon_deg, origin.ground_height_m);
  std::size_t checked = 0;
  for (const auto& m : got) {
    auto it = truth.find({m.tick, m.uav_id});
    if (it == truth.end()) continue;  // a final state (where it ended), not a tick's
    double lat = 0, lon = 0, h = 0;
    lc.Reverse(it->second.x(), it->second.y(), it->second.z(), lat, lon, h);
    ASSERT_EQ(m.lat_deg, lat) << "uav " << m.uav_id << " tick " << m.tick;
    ASSERT_EQ(m.lon_deg, lon) << "uav " << m.uav_id << " tick " << m.tick;
    ASSERT_EQ(m.alt_m, h - origin.ground_height_m) << "uav " << m.uav_id << " tick " << m.tick;
    ++checked;
  }
  EXPECT_GT(checked, static_cast<std::size_t>(n));
}

// A watched safety monitor's intrusions go out on skylane/event as they begin and end: a flight
// straight through the scenario's zone "pad" (radius 30 m round (150, 150), buffer 10 m) is a
// buffer intrusion (in), a zone intrusion, a buffer intrusion (out), each an onset (ongoing) and
// an end with the same id, the times and distances the monitor recorded; the status counts all.
TEST_F(Publisher, WatchedIntrusionsArePublishedAtOnsetAndEnd) {
  DdsOptions o;
  o.domain = std::stoi(dom_);
  o.partition = test::private_dds_partition();
  o.readers = {Topic::kEvent, Topic::kStatus};
  auto reader = DdsBridge::open(o);
  ASSERT_TRUE(reader.ok()) << reader.error();
  ASSERT_TRUE((*reader)->wait_for_match(Topic::kEvent, 1, 15));
  auto air = planner::Airspace::build(sc_.airspace);
  ASSERT_TRUE(air.ok()) << air.error();
  SafetyMonitor safety(*air);
  Simulation sim(make_sim_config(sc_), {});
  sim.add_hook(HookStage::kSafety, &safety);
  sim.add_hook(HookStage::kMetrics, pub_.get());
  pub_->watch_safety(&safety);
  FlightSpec f;
  f.waypoints_m = {{60, 150, 0}, {60, 150, 35}, {240, 150, 35}, {240, 150, 0}};
  f.cruise_speed_mps = 10;
  f.echelon = 0;
  sim.add_flight(f);
  sim.run(60);
  ASSERT_EQ(safety.zone_intrusions(), 1u);
  ASSERT_EQ(safety.buffer_intrusions(), 2u);
  std::vector<msg::EventMsg> events;
  std::vector<msg::StatusMsg> status;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (events.size() < 6 && std::chrono::steady_clock::now() < end) {
    (*reader)->wait_for_data(0.2);
    for (auto& e : (*reader)->take_events())
      if (e.kind == msg::EventKind::kIntrusion) events.push_back(e);
    for (auto& st : (*reader)->take_status()) status.push_back(st);
  }
  ASSERT_EQ(events.size(), 6u);
  std::vector<IntrusionChange> log = safety.changes();
  ASSERT_EQ(log.size(), 6u);
  // A reader takes samples instance by instance (event ids are given in onset order): both sides
  // in (episode, onset before end) order.
  std::sort(events.begin(), events.end(), [](const auto& a, const auto& b) {
    return a.event_id != b.event_id ? a.event_id < b.event_id : a.ongoing > b.ongoing;
  });
  std::stable_sort(log.begin(), log.end(), [](const auto& a, const auto& b) {
    return a.episode != b.episode ? a.episode < b.episode : a.onset > b.onset;
  });
  std::vector<double> onset_x;  // east coordinate of each onset
  for (std::size_t i = 0; i < log.size(); ++i) {
    const msg::EventMsg& e = events[i];
    EXPECT_EQ(e.other_id, "pad");
    EXPECT_EQ(e.uav_a, 0u);
    EXPECT_EQ(e.uav_b, msg::kNoUav);
    EXPECT_EQ(e.ongoing, log[i].onset);
    EXPECT_EQ(e.start_time_s, log[i].start_s);
    EXPECT_EQ(e.end_time_s, log[i].onset ? -1.0 : log[i].end_s);
    EXPECT_EQ(e.min_horizontal_m, log[i].min_distance_m);
    EXPECT_EQ(e.min_horizontal_m == 0, log[i].kind == IntrusionKind::kZone);
    const Eigen::Vector3d at = frame_->to_enu(e.lat_deg, e.lon_deg, e.alt_m);
    EXPECT_LT((at - log[i].where_m).norm(), 1e-6);
    if (e.ongoing) onset_x.push_back(at.x());
  }
  // The buffer 10 m out from the rim (x = 110), the rim (x = 120), the buffer on the way out
  // (x = 180); 10 m/s at dt 0.1 s: within a metre.
  ASSERT_EQ(onset_x.size(), 3u);
  EXPECT_NEAR(onset_x[0], 110, 1.0);
  EXPECT_NEAR(onset_x[1], 120, 1.0);
  EXPECT_NEAR(onset_x[2], 180, 1.0);
  std::set<std::uint64_t> ids;
  for (const auto& e : events) ids.insert(e.event_id);
  EXPECT_EQ(ids.size(), 3u) << "an onset and its end share an event id";
  pub_->publish_status(sim, 0, 0);
  const auto end2 = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((status.empty() || status.back().intrusions != 3) &&
         std::chrono::steady_clock::now() < end2) {
    (*reader)->wait_for_data(0.2);
    for (auto& st : (*reader)->take_status()) status.push_back(st);
  }
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(status.back().intrusions, 3u);
}

TEST_F(Publisher, ReplacedRouteIsANewRevisionAndZonesAreInForce) {
  Simulation sim(make_sim_config(sc_), {});
  sim.add_hook(HookStage::kMetrics, pub_.get());
  const UavId id = sim.add_flight(straight_flight());
  pub_->note_route(id, "lining-smoothed", 270.0);
  for (int i = 0; i < 50; ++i) sim.step();
  EXPECT_EQ(pub_->route_revision(id), 0u);
  Command c;
  c.tick = sim.tick();
  c.id = id;
  c.kind = CommandKind::kSetRoute;
  c.route = {sim.world().pos_m[0], {0, 50, 35}, {100, 0, 35}, {100, 0, 0}};
  sim.queue(c);
  sim.step();
  sim.step();
  EXPECT_EQ(pub_->route_revision(id), 1u);
  EXPECT_EQ(pub_->routes_published(), 2u);
  // Late joiners (transient-local): the current revision and the scenario's zone.
  auto routes = echo("route", 1);
  auto zones = echo("zone", 1);
  ASSERT_EQ(routes.wait(15), 0) << routes.output();
  ASSERT_EQ(zones.wait(15), 0) << zones.output();
  const auto jr = lines_of(routes);
  ASSERT_EQ(jr.size(), 1u);
  EXPECT_EQ(jr[0].at("revision"), 1);
  EXPECT_EQ(jr[0].at("planner"), "replan");
  ASSERT_EQ(jr[0].at("waypoints").size(), 4u);
  const auto& w1 = jr[0]["waypoints"][1];
  const Eigen::Vector3d p1 = frame_->to_enu(w1.at("lat_deg"), w1.at("lon_deg"), w1.at("alt_m"));
  EXPECT_LT((p1 - Eigen::Vector3d(0, 50, 35)).norm(), 1e-6);
  const auto jz = lines_of(zones);
  ASSERT_EQ(jz.size(), 1u);
  EXPECT_EQ(jz[0].at("zone_id"), "pad");
  EXPECT_EQ(jz[0].at("radius_m"), 30);
  EXPECT_EQ(jz[0].at("buffer_m"), 10);
}

}  // namespace
}  // namespace skylane::sim
