// The shared splitmix64 core against the reference generator's published outputs and exact
// conversions.
#include "skylane/traffic/splitmix.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace skylane::traffic;

TEST(SplitMix, ReferenceOutputs) {
  // Vigna's splitmix64.c from state 0: outputs 1..3 are splitmix64 of the state before each
  // advance by the golden gamma.
  EXPECT_EQ(splitmix64(0), 0xe220a8397b1dcdafull);
  EXPECT_EQ(splitmix64(kGoldenGamma), 0x6e789e6aa1b965f4ull);
  EXPECT_EQ(splitmix64(2 * kGoldenGamma), 0x06c45d188009454full);
}

TEST(SplitMix, UnitDoubles) {
  EXPECT_EQ(unit_double(0), 0.0);
  EXPECT_EQ(unit_double(~0ull), 1.0 - 0x1.0p-53);  // largest double below 1
  EXPECT_EQ(unit_double(1ull << 63), 0.5);
  EXPECT_EQ(open_unit_double(0), 0x1.0p-54);
  EXPECT_EQ(open_unit_double(~0ull), 1.0);  // 1 - 2^-54 rounds to even: 1
  EXPECT_EQ(open_unit_double(1ull << 11), 1.5 * 0x1.0p-53);
}

TEST(SplitMix, BoxMuller) {
  // u1 = e^-2: sqrt(-2 ln u1) = 2; u2 = 0 (cos 0 = 1) and 0.5 (cos pi = -1).
  EXPECT_NEAR(box_muller(std::exp(-2.0), 0.0), 2.0, 1e-15);
  EXPECT_NEAR(box_muller(std::exp(-2.0), 0.5), -2.0, 1e-15);
  EXPECT_EQ(box_muller(1.0, 0.3), 0.0);
}

}  // namespace
