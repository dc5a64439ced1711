// run_scenario end to end on small scenarios: every flight accounted for, zero intrusions and
// building collisions, determinism over thread counts, what circular avoidance buys on a crafted
// head-on encounter and against a moving obstacle.
#include "skylane/sim/run_pipeline.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

namespace {

using skylane::sim::run_scenario;
using skylane::sim::RunOptions;
using skylane::sim::RunReport;
using skylane::sim::Scenario;

// A 700 m procedural city with a circular zone and a zone that switches on during the run.
const char* kSmallCity = R"(
name: small-city
seed: 9
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [700, 700], max_alt_m: 120}
city:
  procedural: {seed: 3, block_m: 80, street_m: 20, lots_per_side: 2, setback_m: 2,
               height_min_m: 10, height_max_m: 90, height_median_m: 25, height_sigma: 0.5,
               fill: 0.7}
zones:
  - {id: pad, center_m: [120, -100], radius_m: 50, floor_m: 0, ceiling_m: 120}
  - id: late
    polygon_m: [[-250, 100], [-150, 100], [-150, 200], [-250, 200]]
    floor_m: 0
    ceiling_m: 120
    active: {start_s: 40, end_s: 1000}
zone_buffer_m: 20
resolution_m: 2
echelons: [[60, 72], [72, 84]]
fleet: {count: 30, seed: 4, departure_window_s: [0, 40], cruise_speed_mps: [8, 15],
        min_trip_m: 200, planner: lining-smoothed}
echelon_policy: conflict-aware
avoidance: {mode: circular, margin_m: 5}
sim: {dt_s: 0.1, duration_s: 220}
dds: {enabled: false}
)";

Scenario load(const std::string& yaml, const std::string& name = "test.yaml") {
  auto s = skylane::sim::load_scenario_text(yaml, name);
  EXPECT_TRUE(s.ok()) << s.error();
  return *s;
}

std::string without_wall(RunReport r) {
  r.wall_s = 0;
  r.real_time_factor = 0;
  return skylane::sim::to_json(r);
}

TEST(RunPipeline, SmallCityAccountsForEveryFlightWithoutIntrusions) {
  const Scenario sc = load(kSmallCity);
  RunOptions o;
  o.threads = 2;
  auto r = run_scenario(sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  std::uint64_t unplanned = 0;
  for (const auto& [k, v] : r->unplanned) unplanned += v;
  EXPECT_EQ(r->planned + unplanned, 30u);
  EXPECT_GE(r->planned, 25u);
  EXPECT_EQ(r->flights, r->planned);
  // finish(): the airborne ones are aborted (timeout), so every planned flight has one fate.
  EXPECT_EQ(r->landed + r->aborted + r->crashed + r->still_waiting, r->planned);
  EXPECT_GE(r->landed, r->planned * 8 / 10);
  EXPECT_EQ(r->zone_intrusions, 0u);
  // Buffer intrusions (inside the 20 m buffer, outside the zone) are counted apart; avoidance
  // manoeuvres near a zone can still graze the buffer by a few metres (see docs/run.md).
  EXPECT_LE(r->buffer_intrusions, 2u);
  EXPECT_EQ(r->building_collisions, 0u);
  EXPECT_FALSE(r->interrupted);
  EXPECT_LE(r->ticks, 2200);  // it stops early once every flight is final
}

TEST(RunPipeline, BitIdenticalWhateverTheThreadCountAndRun) {
  Scenario sc = load(kSmallCity);
  sc.sim.duration_s = 90;
  RunOptions one, two;
  one.threads = 1;
  two.threads = 2;
  auto a = run_scenario(sc, one);
  auto b = run_scenario(sc, two);
  auto c = run_scenario(sc, two);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(without_wall(*a), without_wall(*b));
  EXPECT_EQ(without_wall(*b), without_wall(*c));
  EXPECT_NE(a->checksum, 0u);
  // A different seed is a different traffic sample.
  RunOptions other = two;
  other.seed = 12345;
  auto d = run_scenario(sc, other);
  ASSERT_TRUE(d.ok());
  EXPECT_NE(d->checksum, a->checksum);
}

// Open ground, one echelon: two UAVs at the same speed on the same line in opposite directions,
// departing together, meet head-on at the middle.
const char* kHeadOn = R"(
name: head-on
seed: 1
origin: {lat_deg: 52.0, lon_deg: 4.0, ground_height_m: 0}
area: {size_m: [1200, 600], max_alt_m: 100}
echelons: [[60, 72]]
fleet: {count: 2, departure_window_s: [0, 10], cruise_speed_mps: [8, 12], min_trip_m: 200}
echelon_policy: single
avoidance: {mode: circular, margin_m: 5}
sim: {dt_s: 0.1, duration_s: 150}
dds: {enabled: false}
)";

std::vector<skylane::traffic::FlightIntent> head_on_intents() {
  skylane::traffic::FlightIntent a, b;
  a.index = 0;
  a.origin_m = {-400, 0};
  a.destination_m = {400, 0};
  a.cruise_speed_mps = 10;
  b = a;
  b.index = 1;
  b.origin_m = {400, 0};
  b.destination_m = {-400, 0};
  return {a, b};
}

// Flies one intent with the trajectory written every tick; returns the report and fills `track`
// with the flown ENU positions (the CSV's e, n, u columns), the file removed.
skylane::Result<RunReport> fly_one(const Scenario& sc, const skylane::traffic::FlightIntent& a,
                                   const char* csv, std::vector<Eigen::Vector3d>& track) {
  RunOptions o;
  o.intents = std::vector<skylane::traffic::FlightIntent>{a};
  o.trajectories = std::filesystem::temp_directory_path() / csv;
  o.every_ticks = 1;
  auto r = run_scenario(sc, o);
  track.clear();
  std::ifstream in(o.trajectories);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f[6];
    for (auto& x : f) std::getline(ss, x, ',');
    track.emplace_back(std::stod(f[3]), std::stod(f[4]), std::stod(f[5]));
  }
  std::filesystem::remove(o.trajectories);
  return r;
}

TEST(RunPipeline, CircularAvoidanceResolvesAHeadOnEncounter) {
  Scenario sc = load(kHeadOn);
  RunOptions o;
  o.intents = head_on_intents();
  sc.avoidance.mode = skylane::traffic::AvoidanceMode::kNone;
  auto off = run_scenario(sc, o);
  sc.avoidance.mode = skylane::traffic::AvoidanceMode::kCircular;
  auto on = run_scenario(sc, o);
  ASSERT_TRUE(off.ok() && on.ok());
  EXPECT_EQ(off->planned, 2u);
  // Without avoidance they fly into each other: a LoS, and the touch is a collision.
  EXPECT_EQ(off->los, 1u);
  EXPECT_EQ(off->uav_collisions, 1u);
  EXPECT_EQ(off->crashed, 2u);
  // With it they pass: no collision, both land, and they spent time avoiding.
  EXPECT_EQ(on->collisions, 0u);
  EXPECT_EQ(on->landed, 2u);
  EXPECT_GT(on->avoidance_time_s, 0.0);
  EXPECT_EQ(on->los, 0u);
  EXPECT_GT(on->conflicts, 0u);
}

// A triangular zone whose apex, at (0, 0), pokes 5 m across a straight east-west trip at n = 5:
// the route bends round the apex, hugging the zone's buffer there. With the tracking margin
// (zone_margin_m, 2 m by default) the route keeps buffer + margin = 12 m from the zone plus at
// least half a grid cell (1 m: a free cell grown by half a cell is outside the volume), and the
// controller cuts a corner by at most half the acceptance radius (0.75 m): the flown track stays
// at least 10 + 2 + 1 - 0.75 = 12.25 m from the zone (no buffer intrusion). Without the margin the
// same trip's nearest approach is 12.06 m, so the bound needs the margin.
TEST(RunPipeline, RouteHuggingAZoneBufferKeepsTheTrackingMargin) {
  Scenario sc = load(std::string(kHeadOn) + R"(
zone_buffer_m: 10
zones:
  - {id: spike, polygon_m: [[-40, -200], [40, -200], [0, 0]], floor_m: 0, ceiling_m: 100}
)");
  EXPECT_DOUBLE_EQ(sc.airspace.zone_margin_m, 2.0);
  skylane::traffic::FlightIntent a;
  a.origin_m = {-300, 5};
  a.destination_m = {300, 5};
  a.cruise_speed_mps = 12;
  std::vector<Eigen::Vector3d> track;
  auto r = fly_one(sc, a, "route_hugging_buffer.csv", track);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->landed, 1u);
  EXPECT_EQ(r->zone_intrusions, 0u);
  EXPECT_EQ(r->buffer_intrusions, 0u);
  // The flown track's nearest approach to the zone polygon (exact point-segment distances).
  const std::vector<Eigen::Vector2d> poly{{-40, -200}, {40, -200}, {0, 0}};
  double min_d = std::numeric_limits<double>::infinity();
  const int rows = static_cast<int>(track.size());
  for (const Eigen::Vector3d& p : track) {
    const Eigen::Vector2d q = p.head<2>();
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector2d u = poly[i], w = poly[(i + 1) % poly.size()];
      const double t = std::clamp((q - u).dot(w - u) / (w - u).squaredNorm(), 0.0, 1.0);
      min_d = std::min(min_d, (q - (u + t * (w - u))).norm());
    }
  }
  ASSERT_GT(rows, 100);
  EXPECT_GE(min_d, 12.25);
  EXPECT_LT(min_d, 16.0);  // it did go round the apex closely (the margin is not a wide berth)
}

TEST(RunPipeline, MovingObstacleIsAvoidedOrACollision) {
  Scenario sc = load(std::string(kHeadOn) + R"(
obstacles:
  - {id: balloon, radius_m: 8, start_m: [0, 0, 67], velocity_mps: [0, 0, 0]}
)");
  RunOptions o;
  auto intents = head_on_intents();
  intents.resize(1);
  o.intents = intents;
  sc.avoidance.mode = skylane::traffic::AvoidanceMode::kNone;
  auto off = run_scenario(sc, o);
  sc.avoidance.mode = skylane::traffic::AvoidanceMode::kCircular;
  auto on = run_scenario(sc, o);
  ASSERT_TRUE(off.ok() && on.ok());
  EXPECT_EQ(off->obstacle_collisions, 1u);
  EXPECT_EQ(off->crashed, 1u);
  ASSERT_FALSE(off->events.empty());
  EXPECT_EQ(off->events[0].type, "collision-obstacle");
  EXPECT_EQ(on->collisions, 0u);
  EXPECT_EQ(on->landed, 1u);
}

// The head-on pair meets beside a building: a tower just south of the line where they meet, and
// a wall just north of it a little farther east, so the manoeuvre's arc, the swing back onto the
// route and the rejoin leg all pass close to buildings. Nothing may touch them.
TEST(RunPipeline, AvoidanceBesideBuildingsNeverHitsThem) {
  Scenario sc = load(kHeadOn);
  auto box = [](const char* id, double e0, double n0, double e1, double n1) {
    skylane::planner::Building b;
    b.id = id;
    b.footprint.outer = {{e0, n0}, {e1, n0}, {e1, n1}, {e0, n1}};
    b.height_m = 90;
    return b;
  };
  sc.airspace.buildings = {box("tower", -30, -45, 30, -20), box("wall", 60, 25, 140, 32)};
  sc.sim.duration_s = 400;
  RunOptions o;
  o.intents = head_on_intents();
  auto on = run_scenario(sc, o);
  ASSERT_TRUE(on.ok()) << on.error();
  EXPECT_EQ(on->planned, 2u);
  EXPECT_EQ(on->building_collisions, 0u);
  EXPECT_EQ(on->uav_collisions, 0u);
  EXPECT_EQ(on->landed, 2u) << skylane::sim::to_json(*on).substr(0, 1500);
  EXPECT_GT(on->avoidance_time_s, 0.0);
}

// A dog-leg street of single-lane corridors between 90 m walls (2 m grid, cell boundaries on even
// metres): a 6 m corridor x in [-4, 2] for n < 0 (one free lane of cell centres, x = -1, 3 m
// from both walls), an open junction n in [0, 40], and a 6 m corridor x in [24, 30] for n > 40
// (lane x = 27). Grid planners (octile moves) fly north along one lane, turn 45 degrees into the
// diagonal across the junction and 45 degrees back into the other lane, each turn with a wall 3 m
// outside it (the west wall runs on past the first turn, the east wall of the upper corridor
// starts before the second). Flown both ways at 15 m/s with no avoidance (one UAV), nothing may
// touch a wall: the flown track (every tick) keeps more than the UAV radius from every footprint,
// measured exactly (point-to-rectangle distance). At c318a59 every planner's route touched a
// wall here: after the pop at the acceptance radius the UAV sped up towards the far waypoint with
// its velocity still along the old leg and swung 2-3 m outward of the turn (closest approach
// 0.60 m, contact, for xdp-shortcut and astar; 0.76 m for improved).
TEST(RunPipeline, GridRoutesTurnPastWallsWithoutTouchingThem) {
  Scenario base = load(kHeadOn);
  struct Box {
    double e0, n0, e1, n1;
  };
  const std::vector<Box> boxes{{-60, -150, -4, 40},  // west of the lower lane and the junction
                               {2, -150, 80, 0},     // east of the lower lane
                               {-60, 40, 24, 150},   // west of the upper lane
                               {30, 20, 80, 150}};   // east of the upper lane, from n = 20
  base.airspace.buildings.clear();
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    skylane::planner::Building b;
    b.id = "wall-" + std::to_string(i);
    const Box& x = boxes[i];
    b.footprint.outer = {{x.e0, x.n0}, {x.e1, x.n0}, {x.e1, x.n1}, {x.e0, x.n1}};
    b.height_m = 90;
    base.airspace.buildings.push_back(b);
  }
  base.sim.duration_s = 200;
  base.avoidance.mode = skylane::traffic::AvoidanceMode::kNone;
  const double radius_m = base.uav.radius_m;
  for (const char* planner : {"xdp-shortcut", "astar", "improved"}) {
    for (const bool north : {true, false}) {
      SCOPED_TRACE(std::string(planner) + (north ? " northbound" : " southbound"));
      Scenario sc = base;
      sc.fleet.planner = planner;
      skylane::traffic::FlightIntent a;
      a.origin_m = {-1, -190};
      a.destination_m = {27, 190};
      if (!north) std::swap(a.origin_m, a.destination_m);
      a.cruise_speed_mps = 15;
      std::vector<Eigen::Vector3d> track;
      auto r = fly_one(sc, a, "grid_routes_walls.csv", track);
      ASSERT_TRUE(r.ok()) << r.error();
      EXPECT_EQ(r->planned, 1u);
      EXPECT_EQ(r->building_collisions, 0u);
      EXPECT_EQ(r->landed, 1u);
      double min_d = std::numeric_limits<double>::infinity();
      double max_dx = 0;  // how far east it went (the junction was crossed)
      for (const Eigen::Vector3d& p : track) {
        if (p.z() < 0.2) continue;  // on the ground at either end, in the open
        for (const Box& b : boxes) {
          const double de = std::max({b.e0 - p.x(), 0.0, p.x() - b.e1});
          const double dn = std::max({b.n0 - p.y(), 0.0, p.y() - b.n1});
          min_d = std::min(min_d, std::hypot(de, dn));
        }
        max_dx = std::max(max_dx, p.x());
      }
      EXPECT_GT(min_d, radius_m);  // no contact
      // The lanes are 3 m from their walls: the turns are flown within 2 m of the route.
      EXPECT_GT(min_d, 1.0);
      EXPECT_LT(min_d, 3.0);  // it did fly the lanes, 3 m from their walls
      EXPECT_GT(max_dx, 20.0);
      std::printf("%s %s: closest approach to a wall %.2f m\n", planner,
                  north ? "northbound" : "southbound", min_d);
    }
  }
}

}  // namespace

// The shipped 1 m downtown (8 m streets between lattice-aligned walls): every one of its 40
// routes passes the planner's own FCL and exact check (session 2 had 7 rejected as `invalid`:
// grid cells sharing a face with occupied OctoMap voxels). One simulated second: only the
// planning is under test here.
TEST(RunPipeline, DowntownDensePlansEveryFlightThroughTheFclCheck) {
  auto sc = skylane::sim::load_scenario(std::string(SKYLANE_SOURCE_DIR) +
                                        "/scenarios/downtown-dense.yaml");
  ASSERT_TRUE(sc.ok()) << sc.error();
  RunOptions o;
  o.threads = 2;
  o.duration_s = 1.0;
  auto r = run_scenario(*sc, o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->unplanned.count("invalid"), 0u);
  EXPECT_EQ(r->planned, 40u);
}
