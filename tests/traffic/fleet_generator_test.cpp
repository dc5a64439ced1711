#include "skylane/traffic/fleet_generator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

using namespace skylane::traffic;
using Eigen::Vector2d;

namespace {

skylane::planner::Area city() {
  skylane::planner::Area a;  // [-1000, 1000]^2
  return a;
}

// A round "building" of 300 m radius at the centre.
bool outside_building(const Vector2d& p) { return p.norm() > 300; }

FleetSpec spec(int n, std::uint64_t seed) {
  FleetSpec s;
  s.count = n;
  s.seed = seed;
  s.departure_start_s = 100;
  s.departure_end_s = 700;
  s.cruise_speed_min_mps = 8;
  s.cruise_speed_max_mps = 15;
  s.min_trip_m = 500;
  return s;
}

}  // namespace

TEST(FleetGenerator, DeterministicPerSeed) {
  auto a = generate_fleet(spec(300, 7), city(), outside_building);
  auto b = generate_fleet(spec(300, 7), city(), outside_building);
  auto c = generate_fleet(spec(300, 8), city(), outside_building);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->flights.size(), 300u);
  ASSERT_EQ(b->flights.size(), 300u);
  bool differs = false;
  for (std::size_t i = 0; i < 300; ++i) {
    EXPECT_EQ(a->flights[i].origin_m, b->flights[i].origin_m);
    EXPECT_EQ(a->flights[i].destination_m, b->flights[i].destination_m);
    EXPECT_EQ(a->flights[i].departure_s, b->flights[i].departure_s);
    EXPECT_EQ(a->flights[i].cruise_speed_mps, b->flights[i].cruise_speed_mps);
    differs |= a->flights[i].origin_m != c->flights[i].origin_m;
  }
  EXPECT_TRUE(differs);
  // A flight's points do not depend on the fleet size (own stream per flight).
  auto small = generate_fleet(spec(10, 7), city(), outside_building);
  EXPECT_EQ(small->flights[3].origin_m, a->flights[3].origin_m);
}

TEST(FleetGenerator, UniformStatistics) {
  const int n = 4000;
  auto r = generate_fleet(spec(n, 1), city(), outside_building);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->flights.size(), static_cast<std::size_t>(n));
  EXPECT_TRUE(r->failures.empty());
  double sum_t = 0, sum_v = 0;
  for (std::size_t i = 0; i < r->flights.size(); ++i) {
    const FlightIntent& f = r->flights[i];
    EXPECT_EQ(f.index, i);
    EXPECT_GE(f.departure_s, 100);
    EXPECT_LE(f.departure_s, 700);
    if (i > 0) {
      EXPECT_GE(f.departure_s, r->flights[i - 1].departure_s);
    }
    EXPECT_GE((f.destination_m - f.origin_m).norm(), 500);
    EXPECT_TRUE(outside_building(f.origin_m));
    EXPECT_TRUE(outside_building(f.destination_m));
    EXPECT_LE(std::abs(f.origin_m.x()), 1000);
    EXPECT_GE(f.cruise_speed_mps, 8);
    EXPECT_LT(f.cruise_speed_mps, 15);
    sum_t += f.departure_s;
    sum_v += f.cruise_speed_mps;
  }
  // Means within 4 standard errors: uniform on [100, 700] (sd 600 / sqrt 12) and [8, 15].
  EXPECT_NEAR(sum_t / n, 400, 4 * 600 / std::sqrt(12.0 * n));
  EXPECT_NEAR(sum_v / n, 11.5, 4 * 7 / std::sqrt(12.0 * n));
  EXPECT_GT(r->attempts, 2u * n);  // the building and min trip cause rejections
}

TEST(FleetGenerator, PoissonDepartures) {
  FleetSpec s = spec(3000, 3);
  s.departures = DepartureProcess::kPoisson;
  auto r = generate_fleet(s, city(), outside_building);
  ASSERT_TRUE(r.ok());
  const auto& f = r->flights;
  ASSERT_EQ(f.size(), 3000u);
  std::vector<double> gaps;
  for (std::size_t i = 1; i < f.size(); ++i)
    gaps.push_back(f[i].departure_s - f[i - 1].departure_s);
  EXPECT_GE(f.front().departure_s, 100);
  EXPECT_LT(f.back().departure_s, 700);
  const double mean = std::accumulate(gaps.begin(), gaps.end(), 0.0) / gaps.size();
  double var = 0;
  for (double g : gaps) var += (g - mean) * (g - mean);
  var /= gaps.size() - 1;
  EXPECT_NEAR(mean, 600.0 / 3001, 0.1 * 600.0 / 3001);
  // Exponential gaps: the coefficient of variation is 1.
  EXPECT_NEAR(std::sqrt(var) / mean, 1.0, 0.1);
}

TEST(FleetGenerator, RegionsAreRespected) {
  FleetSpec s = spec(200, 5);
  s.spawn_region = {-1000, -1000, -500, -500};
  s.destination_region = {500, 500, 1000, 1000};
  auto r = generate_fleet(s, city(), outside_building);
  ASSERT_TRUE(r.ok());
  for (const auto& f : r->flights) {
    EXPECT_LE(f.origin_m.x(), -500);
    EXPECT_LE(f.origin_m.y(), -500);
    EXPECT_GE(f.destination_m.x(), 500);
    EXPECT_GE(f.destination_m.y(), 500);
  }
}

TEST(FleetGenerator, ReportsWhatCannotBeDrawn) {
  FleetDrawOptions opt;
  opt.max_attempts = 50;
  auto none = generate_fleet(
      spec(5, 1), city(), [](const Vector2d&) { return false; }, opt);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->flights.empty());
  ASSERT_EQ(none->failures.size(), 5u);
  EXPECT_EQ(none->failures[2].index, 2u);
  EXPECT_EQ(none->failures[2].reason, DrawFailure::kNoOrigin);
  EXPECT_EQ(none->attempts, 250u);
  FleetSpec far = spec(4, 1);
  far.min_trip_m = 5000;  // longer than the area's diagonal
  auto r = generate_fleet(far, city(), outside_building, opt);
  ASSERT_EQ(r->failures.size(), 4u);
  EXPECT_EQ(r->failures[0].reason, DrawFailure::kNoDestination);
  EXPECT_NE(r->failures[0].message.find("5000 m"), std::string::npos);
}

TEST(FleetGenerator, RejectsBadSpecs) {
  FleetSpec s = spec(10, 1);
  s.departure_end_s = 50;
  auto r = generate_fleet(s, city(), outside_building);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("departure_end_s"), std::string::npos);
  s = spec(10, 1);
  s.cruise_speed_max_mps = 1;
  EXPECT_NE(generate_fleet(s, city(), outside_building).error().find("cruise_speed_max_mps"),
            std::string::npos);
  s = spec(-1, 1);
  EXPECT_FALSE(generate_fleet(s, city(), outside_building).ok());
}
