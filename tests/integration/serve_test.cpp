// `skylane serve` as a child process, steered and observed by this test process over real Cyclone
// DDS (private domain and partition per test process, loopback only). Geometry is checked in the
// scenario's ENU frame, converted from the published degrees with planner::LocalFrame
// (GeographicLib), against positions this test chose.
#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "child_process.hpp"
#include "dds_test_util.hpp"
#include "skylane/planner/local_frame.hpp"
#include "skylane/sim/command_validation.hpp"
#include "skylane/sim/dds_bridge.hpp"

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

using test::ChildProcess;

// A published route's length by GeographicLib (the independent judge): the WGS84 geodesic of
// each leg's ground track combined with its height change, as docs/dds.md defines `length_m`.
double geodesic_length_m(const RouteMsg& r) {
  const auto& g = GeographicLib::Geodesic::WGS84();
  double len = 0;
  for (std::size_t i = 1; i < r.waypoints.size(); ++i) {
    const auto& a = r.waypoints[i - 1];
    const auto& b = r.waypoints[i];
    double s12 = 0;
    g.Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, s12);
    len += std::hypot(s12, b.alt_m - a.alt_m);
  }
  return len;
}
constexpr double kWait = 15.0;  // seconds; a loaded 2-core machine

constexpr const char* kScenario = R"(name: serve-test
seed: 1
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [600, 600], max_alt_m: 80}
zone_buffer_m: 10
resolution_m: 2
echelons:
  - [30, 40]
fleet:
  count: 0
sim:
  dt_s: 0.1
  duration_s: 100000
)";

constexpr const char* kZoneScenario = R"(zones:
  - id: pad
    center_m: [150, 150]
    radius_m: 30
    floor_m: 0
    ceiling_m: 80
)";

double dist_to_polyline(const std::vector<Eigen::Vector3d>& w, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < w.size(); ++i) {
    const Eigen::Vector3d d = w[i] - w[i - 1];
    const double u = std::clamp((p - w[i - 1]).dot(d) / std::max(d.squaredNorm(), 1e-12), 0.0, 1.0);
    best = std::min(best, (w[i - 1] + u * d - p).norm());
  }
  return best;
}

class Serve : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv("CYCLONEDDS_URI");
    domain_ = test::private_dds_domain();
    dir_ = std::filesystem::temp_directory_path() /
           ("skylane-serve-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    frame_ = std::make_unique<planner::LocalFrame>(planner::GeoOrigin{52.0116, 4.3571, 45});
  }
  void TearDown() override {
    client_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Starts the server on `yaml` with extra arguments, and this test's client bridge.
  void start(const std::string& yaml, std::vector<std::string> extra) {
    const auto file = dir_ / "scenario.yaml";
    std::ofstream(file) << yaml;
    std::vector<std::string> args{"serve",           file.string(),
                                  "--domain",        std::to_string(domain_),
                                  "--dds-partition", test::private_dds_partition(),
                                  "--report",        report().string()};
    args.insert(args.end(), extra.begin(), extra.end());
    server_ = std::make_unique<ChildProcess>(args);
    ASSERT_TRUE(server_->started());
    client_ = open_client();
    ASSERT_TRUE(client_->wait_for_match(Topic::kCommand, 1, kWait)) << "serve never subscribed";
    // And this client's readers know the server's writers: discovery runs per topic, so on a
    // loaded machine the command topic can match while the event writer is still unknown here,
    // and a --fast flight's events published before then are lost to this volatile reader.
    for (Topic t : {Topic::kUavState, Topic::kRoute, Topic::kEvent, Topic::kCommandReply})
      ASSERT_TRUE(client_->wait_for_match(t, 1, kWait))
          << "serve never published topic " << static_cast<int>(t);
  }
  std::unique_ptr<DdsBridge> open_client() {
    DdsOptions o;
    o.domain = domain_;
    o.partition = test::private_dds_partition();
    o.writers = {Topic::kCommand, Topic::kTelemetry};
    o.readers = {Topic::kUavState, Topic::kRoute,  Topic::kEvent,
                 Topic::kZone,     Topic::kStatus, Topic::kCommandReply};
    auto b = DdsBridge::open(o);
    EXPECT_TRUE(b.ok()) << b.error();
    return b.ok() ? std::move(*b) : nullptr;
  }
  std::filesystem::path report() const { return dir_ / "report.json"; }

  // Drains every reader into the stores.
  void drain(double wait_s = 0.05) {
    client_->wait_for_data(wait_s);
    for (auto& s : client_->take_states()) states_.push_back(s);
    for (auto& r : client_->take_routes()) routes_.push_back(r);
    for (auto& e : client_->take_events()) events_.push_back(e);
    for (auto& z : client_->take_zones()) zones_.push_back(z);
    for (auto& s : client_->take_status()) status_.push_back(s);
    for (auto& r : client_->take_replies()) replies_[r.request_id] = r;
  }
  ReplyMsg send(CommandMsg c) {
    c.request_id = next_request_++;
    c.client = "serve-test";
    EXPECT_TRUE(client_->send(c)) << client_->last_error();
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kWait);
    while (std::chrono::steady_clock::now() < end) {
      drain();
      auto it = replies_.find(c.request_id);
      if (it != replies_.end()) return it->second;
    }
    ADD_FAILURE() << "no reply to request " << c.request_id;
    return {};
  }
  template <class Pred>
  bool wait_until(Pred pred, double timeout_s = kWait) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      drain();
      if (pred()) return true;
    }
    return false;
  }
  CommandMsg spawn(const Eigen::Vector2d& from, const Eigen::Vector2d& to, bool external = false) {
    CommandMsg c;
    c.kind = CommandKind::kSpawn;
    const auto a = frame_->to_geodetic({from.x(), from.y(), 0});
    const auto b = frame_->to_geodetic({to.x(), to.y(), 0});
    c.origin_lat_deg = a.lat_deg;
    c.origin_lon_deg = a.lon_deg;
    c.dest_lat_deg = b.lat_deg;
    c.dest_lon_deg = b.lon_deg;
    c.speed_mps = 10;
    c.external = external;
    return c;
  }
  // Zone "closure": a circle of 40 m (buffer 10 m, up to 80 m) on the ENU origin, across the
  // (-250, 0) -> (250, 0) test flight.
  CommandMsg closure_zone() const {
    CommandMsg z;
    z.kind = CommandKind::kZoneAdd;
    z.zone.zone_id = "closure";
    z.zone.shape = ZoneShape::kCircle;
    const auto c = frame_->to_geodetic({0, 0, 0});
    z.zone.center_lat_deg = c.lat_deg;
    z.zone.center_lon_deg = c.lon_deg;
    z.zone.radius_m = 40;
    z.zone.floor_m = 0;
    z.zone.ceiling_m = 80;
    z.zone.buffer_m = 10;
    return z;
  }
  Eigen::Vector3d enu(const StateMsg& s) const {
    return frame_->to_enu(s.lat_deg, s.lon_deg, s.alt_m);
  }
  std::vector<Eigen::Vector3d> enu(const RouteMsg& r) const {
    std::vector<Eigen::Vector3d> w;
    for (const auto& p : r.waypoints) w.push_back(frame_->to_enu(p.lat_deg, p.lon_deg, p.alt_m));
    return w;
  }
  // Shutdown command -> accepted, exit 0, the report on disk.
  nlohmann::json shutdown() {
    CommandMsg c;
    c.kind = CommandKind::kShutdown;
    EXPECT_TRUE(send(c).accepted);
    EXPECT_EQ(server_->wait(kWait), 0) << server_->output();
    std::ifstream in(report());
    EXPECT_TRUE(in.good()) << report();
    return in.good() ? nlohmann::json::parse(in) : nlohmann::json{};
  }

  int domain_ = 0;
  std::filesystem::path dir_;
  std::unique_ptr<planner::LocalFrame> frame_;
  std::unique_ptr<ChildProcess> server_;
  std::unique_ptr<DdsBridge> client_;
  std::uint64_t next_request_ = 1;
  std::vector<StateMsg> states_;
  std::vector<RouteMsg> routes_;
  std::vector<EventMsg> events_;
  std::vector<ZoneMsg> zones_;
  std::vector<StatusMsg> status_;
  std::map<std::uint64_t, ReplyMsg> replies_;
};

TEST_F(Serve, SpawnPublishesARouteStatesAlongItAndLanded) {
  // Paced at 25x real time (the 68 s flight takes under 3 s) rather than --fast (0.3 s): the
  // keep-last-1 state reader then sees its cruise even when this process is descheduled for a
  // few hundred milliseconds on a loaded machine. The states are the same either way.
  start(kScenario, {"--realtime", "--rate", "25"});
  const Eigen::Vector2d from{-200, -100}, to{200, 100};
  const ReplyMsg r = send(spawn(from, to));
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(r.uav_id, 0u);
  auto landed = [&] {
    for (const auto& s : states_)
      if (s.uav_id == 0 && s.phase == Phase::kLanded) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(landed, 120.0)) << states_.size() << " states, no LANDED";
  ASSERT_FALSE(routes_.empty());
  const RouteMsg& route = routes_.front();
  EXPECT_EQ(route.uav_id, 0u);
  EXPECT_EQ(route.revision, 0u);
  const auto w = enu(route);
  ASSERT_GE(w.size(), 4u);
  EXPECT_LT((w.front().head<2>() - from).norm(), 0.01);
  EXPECT_LT((w.back().head<2>() - to).norm(), 0.01);
  EXPECT_NEAR(w[1].z(), 35.0, 0.01);  // the echelon's middle
  int airborne = 0;
  for (const auto& s : states_) {
    if (s.uav_id != 0) continue;
    // The route is straight (ground, climb top, descent top, ground: no cruise corner, so
    // neither the turn lead nor the passed-waypoint pop applies). The climb and descent tops are
    // popped only within the acceptance radius (1.5 m), and the cross-track guidance holds the
    // leg after them, so the UAV stays within the acceptance radius of the route (0.6 m at most
    // here, at the climb top). Which states the keep-last-1 reader sees varies from run to run.
    EXPECT_LT(dist_to_polyline(w, enu(s)), 1.5) << "state off its route";
    if (s.phase == Phase::kCruise) ++airborne;
    if (s.phase == Phase::kLanded) {
      EXPECT_LT((enu(s).head<2>() - to).norm(), 2.0);
    }
  }
  EXPECT_GT(airborne, 0);
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("landed"), 1);
  ASSERT_EQ(rep.at("commands").size(), 2u);  // spawn, shutdown: what a replay needs
  EXPECT_EQ(rep["commands"][0].at("kind"), "spawn");
  EXPECT_EQ(rep["commands"][1].at("kind"), "shutdown");
  EXPECT_EQ(rep.at("serve").at("shutdown"), true);
}

TEST_F(Serve, HeadOnFlightsAreAConflictEvent) {
  start(kScenario, {"--fast"});
  ASSERT_TRUE(send(spawn({-200, 0}, {200, 0})).accepted);
  ASSERT_TRUE(send(spawn({200, 0}, {-200, 0})).accepted);
  auto conflict = [&] {
    for (const auto& e : events_)
      if (e.kind == EventKind::kConflict && e.uav_a == 0 && e.uav_b == 1) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(conflict)) << events_.size() << " events";
  const auto rep = shutdown();
  EXPECT_GE(rep.at("counts").at("conflicts"), 1);
}

TEST_F(Serve, LateJoinerGetsCurrentRoutesZonesAndStatus) {
  start(std::string(kScenario) + kZoneScenario, {"--fast"});
  // An external flight: it stays in the air (no telemetry moves it), so its route stays current.
  const ReplyMsg r = send(spawn({-200, -200}, {200, -200}, true));
  ASSERT_TRUE(r.accepted) << r.reason;
  client_.reset();
  client_ = open_client();  // joins after everything was published
  states_.clear();
  routes_.clear();
  zones_.clear();
  status_.clear();
  ASSERT_TRUE(wait_until([&] { return !routes_.empty() && !zones_.empty() && !status_.empty(); }))
      << routes_.size() << " routes, " << zones_.size() << " zones, " << status_.size()
      << " status";
  EXPECT_EQ(routes_.front().uav_id, r.uav_id);
  EXPECT_EQ(zones_.front().zone_id, "pad");
  EXPECT_EQ(zones_.front().shape, ZoneShape::kCircle);
  EXPECT_NEAR(zones_.front().radius_m, 30, 1e-9);
  const auto c = frame_->to_enu(zones_.front().center_lat_deg, zones_.front().center_lon_deg, 0);
  EXPECT_LT((c.head<2>() - Eigen::Vector2d(150, 150)).norm(), 0.01);
  EXPECT_EQ(status_.back().uavs_total, 1u);
  EXPECT_EQ(status_.back().zones, 1u);
  EXPECT_EQ(status_.back().commands_accepted, 1u);
  shutdown();
}

TEST_F(Serve, ZoneAddedMidFlightReplansAroundIt) {
  start(kScenario, {"--realtime", "--rate", "10"});
  ASSERT_TRUE(send(spawn({-250, 0}, {250, 0})).accepted);
  ASSERT_TRUE(wait_until([&] {
    for (const auto& s : states_)
      if (s.phase == Phase::kCruise && enu(s).x() > -220) return true;
    return false;
  }));
  const ReplyMsg zr = send(closure_zone());
  ASSERT_TRUE(zr.accepted) << zr.reason;
  const std::size_t from_state = states_.size();
  auto landed = [&] {
    for (const auto& s : states_)
      if (s.phase == Phase::kLanded) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(landed, 30.0));
  const RouteMsg* rev1 = nullptr;
  for (const auto& r : routes_)
    if (r.revision >= 1) rev1 = &r;
  ASSERT_NE(rev1, nullptr) << "no new route revision after the zone";
  for (const auto& p : enu(*rev1)) EXPECT_GT(p.head<2>().norm(), 40.0 + 10.0 - 1e-6);
  // The spawn's route and the replan's both carry the geodesic length of what they publish.
  EXPECT_NEAR(routes_.front().length_m, geodesic_length_m(routes_.front()), 1e-3);
  EXPECT_NEAR(rev1->length_m, geodesic_length_m(*rev1), 1e-3);
  double closest = std::numeric_limits<double>::infinity();
  for (std::size_t i = from_state; i < states_.size(); ++i)
    closest = std::min(closest, enu(states_[i]).head<2>().norm());
  EXPECT_GT(closest, 40.0) << "the flight entered the zone";
  EXPECT_GT(closest, 40.0 + 10.0 - 3.0) << "the flight cut deep into the zone's buffer";
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("landed"), 1);
  EXPECT_GE(rep.at("serve").at("replans"), 1);
  EXPECT_EQ(rep.at("counts").at("zone_intrusions"), 0);
}

// The safety monitor of `run`, in serve: a zone added over a UAV (an external one, which stays
// where it is) is an intrusion from the tick boundary the zone-add applied at, with the zone's id
// and where; removing the zone ends it then. Published on skylane/event, counted in the status
// and in the report.
TEST_F(Serve, ZoneAddedOverAUavIsAnIntrusionUntilTheZoneGoes) {
  start(kScenario, {"--fast"});
  const ReplyMsg sr = send(spawn({100, 100}, {200, 100}, true));
  ASSERT_TRUE(sr.accepted) << sr.reason;
  Eigen::Vector3d where{0, 0, -1};
  ASSERT_TRUE(wait_until([&] {
    for (const auto& s : states_)
      if (s.uav_id == sr.uav_id && s.phase == Phase::kExternal) where = enu(s);
    return where.z() >= 0;
  })) << "the external UAV never appeared";
  CommandMsg z = closure_zone();
  z.zone.zone_id = "cover";
  const auto c = frame_->to_geodetic({where.x() + 10, where.y(), 0});  // 10 m off its centre
  z.zone.center_lat_deg = c.lat_deg;
  z.zone.center_lon_deg = c.lon_deg;
  z.zone.radius_m = 30;
  const ReplyMsg zr = send(z);
  ASSERT_TRUE(zr.accepted) << zr.reason;
  const double dt_s = 0.1;
  auto intrusion = [&](bool ongoing) -> const EventMsg* {
    for (const auto& e : events_)
      if (e.kind == EventKind::kIntrusion && e.uav_a == sr.uav_id && e.ongoing == ongoing)
        return &e;
    return nullptr;
  };
  ASSERT_TRUE(wait_until([&] { return intrusion(true) != nullptr; }))
      << events_.size() << " events";
  const EventMsg onset = *intrusion(true);
  EXPECT_EQ(onset.other_id, "cover");
  EXPECT_EQ(onset.uav_b, kNoUav);
  EXPECT_NEAR(onset.start_time_s, static_cast<double>(zr.tick) * dt_s, 1e-9);
  EXPECT_LT(onset.end_time_s, 0);
  EXPECT_EQ(onset.min_horizontal_m, 0.0) << "inside the volume, not only the buffer";
  EXPECT_LT((frame_->to_enu(onset.lat_deg, onset.lon_deg, onset.alt_m) - where).norm(), 0.01);
  ASSERT_TRUE(wait_until([&] { return !status_.empty() && status_.back().intrusions == 1; }));
  CommandMsg rm;
  rm.kind = CommandKind::kZoneRemove;
  rm.zone_id = "cover";
  const ReplyMsg rr = send(rm);
  ASSERT_TRUE(rr.accepted) << rr.reason;
  ASSERT_TRUE(wait_until([&] { return intrusion(false) != nullptr; }));
  const EventMsg end = *intrusion(false);
  EXPECT_EQ(end.event_id, onset.event_id);
  EXPECT_NEAR(end.start_time_s, onset.start_time_s, 1e-12);
  EXPECT_NEAR(end.end_time_s, static_cast<double>(rr.tick) * dt_s, 1e-9);
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("zone_intrusions"), 1);
  EXPECT_EQ(rep.at("counts").at("buffer_intrusions"), 0);
  int found = 0;
  for (const auto& e : rep.at("events")) {
    if (e.at("type") != "zone-intrusion") continue;
    ++found;
    EXPECT_EQ(e.at("a"), sr.uav_id);
    EXPECT_NEAR(e.at("start_s").get<double>(), static_cast<double>(zr.tick) * dt_s, 1e-9);
    EXPECT_NEAR(e.at("end_s").get<double>(), static_cast<double>(rr.tick) * dt_s, 1e-9);
  }
  EXPECT_EQ(found, 1);
}

// A zone added on top of a flying UAV: the intrusion starts at the add, the UAV leaves the zone
// by the shortest way out (the intrusion ends) and still lands.
TEST_F(Serve, ZoneAddedOnAFlyingUavIsAnIntrusionThatEndsWhenItLeaves) {
  start(kScenario, {"--realtime", "--rate", "10"});
  ASSERT_TRUE(send(spawn({-250, 0}, {250, 0})).accepted);
  ASSERT_TRUE(wait_until([&] {
    for (const auto& s : states_)
      if (s.phase == Phase::kCruise && enu(s).x() > -30) return true;
    return false;
  }));
  const ReplyMsg zr = send(closure_zone());  // 40 m round the origin: the UAV is inside
  ASSERT_TRUE(zr.accepted) << zr.reason;
  auto zone_event = [&](bool ongoing) -> const EventMsg* {
    for (const auto& e : events_)
      if (e.kind == EventKind::kIntrusion && e.min_horizontal_m == 0 && e.ongoing == ongoing)
        return &e;
    return nullptr;
  };
  ASSERT_TRUE(wait_until([&] { return zone_event(false) != nullptr; }, 30.0))
      << "the zone intrusion never ended";
  const EventMsg end = *zone_event(false);
  EXPECT_EQ(end.other_id, "closure");
  EXPECT_EQ(end.uav_a, 0u);
  EXPECT_NEAR(end.start_time_s, static_cast<double>(zr.tick) * 0.1, 1e-9);
  EXPECT_GT(end.end_time_s, end.start_time_s);
  EXPECT_LT(frame_->to_enu(end.lat_deg, end.lon_deg, end.alt_m).head<2>().norm(), 40.0)
      << "where the intrusion began is inside the zone";
  ASSERT_TRUE(wait_until(
      [&] {
        for (const auto& s : states_)
          if (s.phase == Phase::kLanded) return true;
        return false;
      },
      40.0));
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("zone_intrusions"), 1);
  EXPECT_EQ(rep.at("counts").at("landed"), 1);
}

TEST_F(Serve, ZoneAddedBeforeDepartureReplansTheWaitingFlight) {
  start(kScenario, {"--realtime", "--rate", "10"});
  CommandMsg sp = spawn({-250, 0}, {250, 0});
  sp.departure_s = 20;  // sim seconds: the zone comes first
  ASSERT_TRUE(send(sp).accepted);
  ASSERT_TRUE(wait_until([&] { return !routes_.empty(); }));
  const ReplyMsg zr = send(closure_zone());
  ASSERT_TRUE(zr.accepted) << zr.reason;
  auto landed = [&] {
    for (const auto& s : states_)
      if (s.phase == Phase::kLanded) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(landed, 40.0));
  const RouteMsg* rev1 = nullptr;
  for (const auto& r : routes_)
    if (r.revision >= 1) rev1 = &r;
  ASSERT_NE(rev1, nullptr) << "the waiting flight kept its route through the new zone";
  for (const auto& p : enu(*rev1)) EXPECT_GT(p.head<2>().norm(), 40.0 + 10.0 - 1e-6);
  // The planner's own route, published with the length the planner measured: the geodesic one.
  EXPECT_NEAR(rev1->length_m, geodesic_length_m(*rev1), 1e-3);
  double closest = std::numeric_limits<double>::infinity();
  for (const auto& s : states_) closest = std::min(closest, enu(s).head<2>().norm());
  EXPECT_GT(closest, 40.0 + 10.0 - 3.0) << "the flight flew into the zone or deep in its buffer";
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("landed"), 1);
}

TEST_F(Serve, CancelBeforeDepartureAbortsTheFlight) {
  start(kScenario, {"--realtime", "--rate", "10"});
  CommandMsg sp = spawn({-250, 0}, {250, 0});
  sp.departure_s = 30;
  const ReplyMsg sr = send(sp);
  ASSERT_TRUE(sr.accepted) << sr.reason;
  CommandMsg cancel;
  cancel.kind = CommandKind::kCancel;
  cancel.uav_id = sr.uav_id;
  const ReplyMsg cr = send(cancel);
  ASSERT_TRUE(cr.accepted) << cr.reason;
  // A second cancel is rejected: the flight is final (aborted) by then.
  ASSERT_TRUE(wait_until([&] {
    const ReplyMsg again = send(cancel);
    return !again.accepted && again.reason.find("already") != std::string::npos;
  }));
  for (const auto& s : states_) EXPECT_NE(s.uav_id, sr.uav_id) << "a cancelled flight took off";
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("aborted"), 1);
  EXPECT_EQ(rep.at("counts").at("landed"), 0);
}

TEST_F(Serve, MalformedCommandsAreAllRejectedAndChangeNothing) {
  start(kScenario, {"--fast"});
  std::mt19937_64 rng(20261213);
  auto u = [&](double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int n = 2000;
  std::set<std::uint64_t> ids;
  for (int i = 0; i < n; ++i) {
    CommandMsg c = spawn({0, 0}, {100, 100});
    switch (rng() % 10) {
      case 0:  // more vertices than a zone may have
        c.kind = CommandKind::kZoneAdd;
        c.zone.zone_id = "huge";
        for (int k = 0; k < 1001 + static_cast<int>(rng() % 100); ++k)
          c.zone.vertices.push_back(
              {52.0 + 1e-3 * std::cos(k * 1e-3), 4.3 + 1e-3 * std::sin(k * 1e-3)});
        c.zone.ceiling_m = 50;
        break;
      case 1:
        c.origin_lat_deg = 91 + u(0, 100);
        break;
      case 2:
        c.dest_lon_deg = nan;
        break;
      case 3:
        c.speed_mps = -u(0.1, 50);
        break;
      case 4:  // a bow tie
        c.kind = CommandKind::kZoneAdd;
        c.zone.zone_id = "bow";
        c.zone.vertices = {{52.01, 4.35}, {52.02, 4.36}, {52.01, 4.36}, {52.02, 4.35}};
        c.zone.ceiling_m = 50;
        break;
      case 5:
        c.kind = CommandKind::kSetRate;
        c.rate = rng() % 2 ? -u(0, 10) : nan;
        break;
      case 6:
        c.kind = CommandKind::kCancel;
        c.uav_id = 1 + static_cast<std::uint32_t>(rng() % 1000);
        break;
      case 7:
        c.kind = CommandKind::kZoneRemove;
        c.zone_id = "no-such-zone";
        break;
      case 8:
        c.kind = CommandKind::kResume;
        break;  // not paused
      case 9:
        c.kind = CommandKind::kStep;
        c.step_ticks = 5;
        break;  // not paused
    }
    c.request_id = next_request_++;
    c.client = "fuzz";
    ids.insert(c.request_id);
    ASSERT_TRUE(command_problem(c).has_value() || c.kind == CommandKind::kCancel ||
                c.kind == CommandKind::kZoneRemove || c.kind == CommandKind::kResume ||
                c.kind == CommandKind::kStep)
        << "the generator made a well-formed command";
    ASSERT_TRUE(client_->send(c)) << client_->last_error();
  }
  ASSERT_TRUE(wait_until([&] { return replies_.size() >= ids.size(); }, 40.0))
      << replies_.size() << " replies of " << n;
  for (std::uint64_t id : ids) {
    const ReplyMsg& r = replies_.at(id);
    EXPECT_FALSE(r.accepted);
    EXPECT_FALSE(r.reason.empty());
  }
  EXPECT_EQ(replies_.size(), ids.size());  // exactly one reply each
  CommandMsg pause;
  pause.kind = CommandKind::kPause;
  ASSERT_TRUE(send(pause).accepted);  // still running and answering
  status_.clear();
  ASSERT_TRUE(wait_until([&] { return !status_.empty() && status_.back().paused; }));
  EXPECT_EQ(status_.back().uavs_total, 0u);
  EXPECT_EQ(status_.back().zones, 0u);
  EXPECT_EQ(status_.back().commands_rejected, static_cast<std::uint32_t>(n));
  EXPECT_EQ(status_.back().commands_accepted, 1u);
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("flights"), 0);
}

TEST_F(Serve, ReplayedTelemetryIsAnExternalUavAndADeviationReplans) {
  start(kScenario, {"--fast", "--telemetry-timeout", "1"});
  const ReplyMsg r = send(spawn({-200, 0}, {200, 0}, true));
  ASSERT_TRUE(r.accepted) << r.reason;
  // A recorded track: on the route's cruise for 10 fixes, then 30 m to the north of it.
  const auto csv = dir_ / "track.csv";
  {
    std::ofstream out(csv);
    out << "time_s,lat_deg,lon_deg,alt_m,heading_deg,ground_speed_mps,vertical_speed_mps\n";
    out.precision(12);
    for (int k = 0; k < 16; ++k) {
      const Eigen::Vector3d p{-190.0 + 10.0 * k, k < 10 ? 0.0 : 30.0, 35.0};
      const auto g = frame_->to_geodetic(p);
      out << k << "," << g.lat_deg << "," << g.lon_deg << "," << g.alt_m << ",90,10,0\n";
    }
  }
  ChildProcess replay({"replay-telemetry", csv.string(), "--uav-id", std::to_string(r.uav_id),
                       "--speedup", "10", "--domain", std::to_string(domain_), "--dds-partition",
                       test::private_dds_partition()});
  ASSERT_EQ(replay.wait(kWait), 0) << replay.output();
  auto revised = [&] {
    for (const auto& rt : routes_)
      if (rt.uav_id == r.uav_id && rt.revision >= 1) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(revised))
      << "no new route revision after the deviation; routes " << routes_.size() << ", states "
      << states_.size() << ", " << (states_.empty() ? "" : phase_name(states_.back().phase));
  // Before the first fix the external UAV waits at its origin on the ground; once the track
  // plays, the states are where the fixes put it (35 m up, on the track's line).
  bool external_seen = false;
  for (const auto& s : states_) {
    if (s.uav_id != r.uav_id || s.phase != Phase::kExternal) continue;
    const Eigen::Vector3d p = enu(s);
    if (std::abs(p.z() - 35.0) > 0.5) continue;
    external_seen = true;
    EXPECT_TRUE(std::abs(p.y()) < 0.5 || std::abs(p.y() - 30.0) < 0.5) << p.transpose();
  }
  EXPECT_TRUE(external_seen);
  const RouteMsg* rev = nullptr;
  for (const auto& rt : routes_)
    if (rt.revision >= 1) rev = &rt;
  ASSERT_NE(rev, nullptr);
  const auto w = enu(*rev);
  EXPECT_NEAR(w.front().y(), 30.0, 0.5) << "the replan starts where the drone is";
  EXPECT_LT((w.back().head<2>() - Eigen::Vector2d(200, 0)).norm(), 0.01);
  // No fix for more than the timeout: LOST, an event.
  auto lost = [&] {
    for (const auto& e : events_)
      if (e.kind == EventKind::kLost && e.uav_a == r.uav_id) return true;
    return false;
  };
  EXPECT_TRUE(wait_until(lost));
  shutdown();
}

TEST_F(Serve, SimulatedFlightAvoidsAnExternalUavOnItsReplayedTrack) {
  // Paced at 10x, the telemetry replayed at 10x: the external drone's track time runs with the
  // sim's time.
  start(kScenario, {"--realtime", "--rate", "10", "--telemetry-timeout", "2"});
  // A recorded track: a drone at the cruise height (35 m) crossing the line y = 0 at x = 0 from
  // the north at 0.4 m/s for 150 s, a fix a second (then LOST, an obstacle where it stopped).
  const auto csv = dir_ / "crossing.csv";
  {
    std::ofstream out(csv);
    out << "time_s,lat_deg,lon_deg,alt_m,heading_deg,ground_speed_mps,vertical_speed_mps\n";
    out.precision(12);
    for (int k = 0; k <= 150; ++k) {
      const auto g = frame_->to_geodetic({0.0, 20.0 - 0.4 * k, 35.0});
      out << k << "," << g.lat_deg << "," << g.lon_deg << "," << g.alt_m << ",180,0.4,0\n";
    }
  }
  ChildProcess replay({"replay-telemetry", csv.string(), "--uav-id", "77", "--speedup", "10",
                       "--domain", std::to_string(domain_), "--dds-partition",
                       test::private_dds_partition()});
  ASSERT_TRUE(replay.started());
  // The drone is in the server's sky before the simulated flight departs.
  std::uint32_t ext = 0xFFFFFFFFu;
  ASSERT_TRUE(wait_until([&] {
    for (const auto& s : states_)
      if (s.phase == Phase::kExternal) ext = s.uav_id;
    return ext != 0xFFFFFFFFu;
  })) << "the replayed drone never appeared";
  // A simulated flight along y = 0 from west to east: its route crosses the drone's track.
  const ReplyMsg r = send(spawn({-200, 0}, {200, 0}));
  ASSERT_TRUE(r.accepted) << r.reason;
  auto landed = [&] {
    for (const auto& s : states_)
      if (s.uav_id == r.uav_id && s.phase == Phase::kLanded) return true;
    return false;
  };
  ASSERT_TRUE(wait_until(landed, 60.0)) << states_.size() << " states, no LANDED";
  // AVOIDING seen on skylane/uav_state; the distance between the two at every tick both were
  // seen stays above the collision distance (two UAV radii, 0.5 m each: the scenario's model).
  bool avoiding = false;
  std::map<std::uint64_t, Eigen::Vector3d> own, other;
  for (const auto& s : states_) {
    if (s.uav_id == r.uav_id) {
      avoiding = avoiding || s.phase == Phase::kAvoiding;
      own[s.tick] = enu(s);
    } else if (s.uav_id == ext) {
      other[s.tick] = enu(s);
    }
  }
  EXPECT_TRUE(avoiding) << "the flight never entered AVOIDING";
  double closest = std::numeric_limits<double>::infinity();
  int pairs = 0;
  for (const auto& [tick, p] : own) {
    auto it = other.find(tick);
    if (it == other.end()) continue;
    ++pairs;
    closest = std::min(closest, (p - it->second).norm());
  }
  EXPECT_GT(pairs, 10) << "too few ticks with both states";
  EXPECT_GT(closest, 2 * 0.5);
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("landed"), 1);
  EXPECT_EQ(rep.at("counts").at("crashed"), 0);
}

// A reliable subscriber SIGKILLed mid-run stays matched until its lease expires (Cyclone's
// default: 10 s); all that time the server must keep its pace (status ticks advancing at the
// target rate) and still shut down cleanly.
TEST_F(Serve, KilledSubscriberDoesNotSlowOrStallTheServer) {
  const double rate = 5, dt_s = 0.1;  // 50 ticks a wall second
  start(kScenario, {"--realtime", "--rate", "5"});
  // External flights without telemetry stay in the air: 20 states published every tick.
  for (int k = 0; k < 20; ++k)
    ASSERT_TRUE(send(spawn({-250.0 + 25 * k, -100}, {-250.0 + 25 * k, 100}, true)).accepted);
  // Ticks a wall second over `window_s`, from the status samples.
  auto tick_rate = [&](double window_s) {
    drain();
    const std::uint64_t t0 = status_.empty() ? 0 : status_.back().tick;
    const auto w0 = std::chrono::steady_clock::now();
    wait_until([] { return false; }, window_s);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    return static_cast<double>(status_.back().tick - t0) / wall;
  };
  ChildProcess victim({"echo", "uav_state", "--timeout", "60", "--domain", std::to_string(domain_),
                       "--dds-partition", test::private_dds_partition()});
  ASSERT_TRUE(victim.started());
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(kWait);
  while (victim.lines().empty() && std::chrono::steady_clock::now() < end) victim.drain(50);
  ASSERT_FALSE(victim.lines().empty()) << "the subscriber received nothing before being killed";
  const double before = tick_rate(1.5);
  victim.terminate(SIGKILL);
  ASSERT_EQ(victim.wait(kWait), 128 + SIGKILL);
  const double after = tick_rate(3.0);  // well inside the dead reader's lease
  const double expected = rate / dt_s;
  // Paced: never faster than the target; a loaded 2-core machine may lag a little, a writer
  // blocked on the dead reader would lag by its whole blocking time (seconds).
  EXPECT_GT(after, 0.6 * expected) << "before the kill " << before << " ticks/s";
  EXPECT_GT(after, 0.6 * before);
  EXPECT_LT(after, 1.1 * expected);
  const auto rep = shutdown();
  EXPECT_EQ(rep.at("counts").at("flights"), 20);
}

}  // namespace
}  // namespace skylane::sim
