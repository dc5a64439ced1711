#include "skylane/sim/procedural_city.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "skylane/planner/polygon.hpp"

namespace {

using skylane::planner::Area;
using skylane::sim::generate_city;
using skylane::sim::ProceduralCity;

Area area_2km() { return Area{-1000, -1000, 1000, 1000, 150}; }

TEST(ProceduralCity, DeterministicFromItsSeed) {
  ProceduralCity c;
  c.seed = 17;
  const auto a = generate_city(c, area_2km());
  const auto b = generate_city(c, area_2km());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].id, b[i].id);
    EXPECT_EQ(a[i].height_m, b[i].height_m);  // bit-identical
    EXPECT_EQ(a[i].footprint.outer, b[i].footprint.outer);
  }
  c.seed = 18;
  const auto d = generate_city(c, area_2km());
  bool differs = d.size() != a.size();
  for (std::size_t i = 0; !differs && i < a.size(); ++i) differs = a[i].height_m != d[i].height_m;
  EXPECT_TRUE(differs);
}

// Streets stay free: with the grid pitch p = block + street, every footprint lies inside one
// block, and every point of a street (between blocks) is outside every footprint.
TEST(ProceduralCity, StreetsAreFreeAndBlocksHoldTheBuildings) {
  ProceduralCity c;
  c.block_m = 60;
  c.street_m = 15;
  c.fill = 1.0;
  const Area area{0, 0, 750, 600, 150};  // exactly 10 x 8 blocks of pitch 75 m
  const auto city = generate_city(c, area);
  ASSERT_EQ(city.size(), 10u * 8u * 4u);  // fill 1: every one of the 2 x 2 lots
  const double pitch = 75;
  for (const auto& b : city) {
    // Hand computation: the block's interior along each axis is [k*p + s/2, k*p + s/2 + block].
    for (const auto& v : b.footprint.outer) {
      for (double coord : {v.x(), v.y()}) {
        const double in_pitch = std::fmod(coord, pitch);
        EXPECT_GE(in_pitch, 7.5 + c.setback_m - 1e-9) << b.id;
        EXPECT_LE(in_pitch, 67.5 - c.setback_m + 1e-9) << b.id;
      }
    }
    // Lot 30 m, setback 2 m: a 26 m square.
    EXPECT_NEAR(std::abs(skylane::planner::signed_area(b.footprint.outer)), 26.0 * 26.0, 1e-9);
    EXPECT_GT(skylane::planner::signed_area(b.footprint.outer), 0);  // counter-clockwise
  }
  // Street centre lines are outside every building.
  for (double s = 0; s <= 750; s += 75) {
    for (double t = 1; t < 600; t += 7) {
      for (const auto& b : city) {
        ASSERT_FALSE(skylane::planner::point_in_polygon(b.footprint, {s, t})) << b.id;
      }
    }
  }
}

TEST(ProceduralCity, HeightsClippedLognormalWithTheMedianAndFill) {
  ProceduralCity c;
  c.seed = 5;
  c.height_min_m = 10;
  c.height_max_m = 100;
  c.height_median_m = 25;
  c.height_sigma = 0.5;
  c.fill = 0.6;
  const Area area{-2500, -2500, 2500, 2500, 150};
  const auto city = generate_city(c, area);
  const int lots = 50 * 50 * 4;  // 5 km / 100 m pitch = 50 blocks a side
  // Binomial(lots, 0.6): sd = sqrt(10000 * 0.24) = 49; allow 5 sd.
  EXPECT_NEAR(static_cast<double>(city.size()), 0.6 * lots, 5 * 49);
  std::vector<double> h;
  int clipped_low = 0, clipped_high = 0;
  for (const auto& b : city) {
    ASSERT_GE(b.height_m, 10);
    ASSERT_LE(b.height_m, 100);
    clipped_low += b.height_m == 10;
    clipped_high += b.height_m == 100;
    h.push_back(b.height_m);
  }
  std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
  EXPECT_NEAR(h[h.size() / 2], 25, 1.0);
  // P(lognormal < 10) = Phi(ln(10/25) / 0.5) = Phi(-1.833) = 0.0334;
  // P(> 100) = 1 - Phi(ln 4 / 0.5) = 1 - Phi(2.773) = 0.00278.
  const double n = static_cast<double>(city.size());
  EXPECT_NEAR(clipped_low / n, 0.0334, 0.008);
  EXPECT_NEAR(clipped_high / n, 0.00278, 0.002);
}

TEST(ProceduralCity, EmptyWhenNothingFits) {
  ProceduralCity c;
  EXPECT_TRUE(generate_city(c, Area{0, 0, 50, 50, 150}).empty());  // smaller than one pitch
  c.fill = 0;
  EXPECT_TRUE(generate_city(c, area_2km()).empty());
}

}  // namespace
